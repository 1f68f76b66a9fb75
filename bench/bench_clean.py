"""Clean-up speed: ``wfbridge.converters.mesh.meshlab.clean`` against the same pymeshlab
filter chain called directly, on one generated mesh, in the same run.

    python bench/bench_clean.py [--size 1001] [--repeat 1]

The mesh is a wavy sheet of ``(size - 1)**2 * 2`` triangles (size 1001: 2,000,000),
written once as OBJ. The peer loads it with pymeshlab, runs the eight filters of
``CLEAN_STEPS`` (``meshing_close_holes`` with ``maxholesize=30``) and saves OBJ;
wfbridge reads it, runs its pipeline (its own ``close_holes``, which keeps outer
boundaries open), inspects the mesh before and after with manifold3d and writes OBJ
with groups kept. Prints both times, the ratio, and wfbridge's progress lines.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def make_mesh(path: Path, size: int) -> int:
    u, v = np.meshgrid(np.linspace(0, 1, size), np.linspace(0, 1, size), indexing="ij")
    z = 0.1 * np.sin(6 * u) * np.cos(5 * v)
    pts = np.stack([u.ravel(), v.ravel(), z.ravel()], 1)
    i, j = np.meshgrid(np.arange(size - 1), np.arange(size - 1), indexing="ij")
    a = (i * size + j).ravel()
    b, d = a + size, a + 1
    c = b + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + 1
    with open(path, "w") as fh:
        fh.write("g sheet\n")
        np.savetxt(fh, pts, fmt="v %.6f %.6f %.6f")
        np.savetxt(fh, faces, fmt="f %d %d %d")
    return len(faces)


def peer(src: Path, dst: Path) -> float:
    import pymeshlab as pm

    from wfbridge.converters.mesh.meshlab import CLEAN_STEPS

    t = time.perf_counter()
    ms = pm.MeshSet()
    ms.load_new_mesh(str(src))
    m = ms.current_mesh()
    diag = m.bounding_box().diagonal()
    args = {"meshing_merge_close_vertices": {"threshold": pm.PureValue(1e-6 * diag)},
            "meshing_close_holes": {"maxholesize": 30},
            "meshing_repair_non_manifold_edges": {"method": "Remove Faces"}}
    for _, filt in CLEAN_STEPS:
        getattr(ms, filt)(**args.get(filt, {}))
    ms.meshing_remove_unreferenced_vertices()
    ms.save_current_mesh(str(dst))
    return time.perf_counter() - t


def ours(src: Path, dst: Path, quiet: bool) -> float:
    from wfbridge.converters.mesh.meshlab import clean

    t = time.perf_counter()

    def progress(step: str, nv: int, nf: int) -> None:
        if not quiet:
            print(f"  wfbridge {time.perf_counter() - t:6.1f} s  {step} ({nv} v, {nf} f)")

    clean(src, dst, progress=progress)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1001)
    ap.add_argument("--repeat", type=int, default=1)
    ns = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "sheet.obj"
        n = make_mesh(src, ns.size)
        print(f"mesh: {n:,} triangles")
        t_peer = min(peer(src, Path(tmp) / "peer.obj") for _ in range(ns.repeat))
        t_ours = min(ours(src, Path(tmp) / "ours.obj", k > 0) for k in range(ns.repeat))
    print(f"pymeshlab chain: {t_peer:.2f} s")
    print(f"wfbridge clean:  {t_ours:.2f} s")
    print(f"ratio: {t_ours / t_peer:.2f} (goal <= 1.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
