"""Benchmark: 1 against 2 worker processes for ``wfbridge export`` and ``batch export``.

    python bench/bench_parallel.py                  # 1000 surfaces; 8 files of 150
    python bench/bench_parallel.py -n 2000 --files 8 --per-file 200 --repeat 3

Two cases, each a whole command line in a fresh process (``python -m wfbridge``),
1 and 2 workers interleaved in the same run (so machine load hits both alike), best
of ``--repeat``:

* single file: ``wfbridge export IN.obj OUT.step -j W`` of one OBJ with ``-n``
  trimmed rational surfaces (``bench_brep.generate``) in many parts (a ``g`` group
  every 10 surfaces, three materials);
* polygons: ``wfbridge export`` of one OBJ of ``--objects`` objects (``o``), each a
  wavy ``--side`` x ``--side`` grid of quads (the non-planar ones are triangulated)
  in two groups, sewn per object;
* batch: ``wfbridge batch export DIR -o OUT -j W`` over ``--files`` such files of
  ``--per-file`` surfaces.

Prints the wall time of each and the speed-up (time with 1 worker / time with 2),
and checks that both outputs hold the same faces (same count and total area, same
part names) so that the speed-up is not bought with a different result. Not a
test; the machine's other load shows in the absolute times, the ratio is what
counts.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_brep import generate  # noqa: E402


def parts_text(n: int, seed: int = 7, group_every: int = 10) -> str:
    """bench_brep's file of ``n`` surfaces with a ``g`` group every ``group_every``
    surfaces and ``usemtl`` cycling over three materials."""
    text, _ = generate(n, seed)
    out, k = [], 0
    for line in text.splitlines():
        if line.startswith("cstype rat bspline"):
            if k % group_every == 0:
                out.append(f"g part{k // group_every}")
            out.append(f"usemtl m{k % 3}")
            k += 1
        out.append(line)
    return "\n".join(out) + "\n"


def objects_text(n: int, side: int) -> str:
    """``n`` objects, each a wavy grid of side x side quads in two groups."""
    out, nv = [], 0
    for o in range(n):
        out.append(f"o obj{o}")
        for j in range(side + 1):
            for i in range(side + 1):
                x, y = i / side, j / side
                out.append(f"v {x + 2 * o!r} {y!r} {0.1 * ((i * j + o) % 3) / side!r}")
        for j in range(side):
            if j in (0, side // 2):
                out += [f"g g{o}_{j}", f"usemtl m{(o + j) % 3}"]
            for i in range(side):
                a = nv + j * (side + 1) + i + 1
                out.append(f"f {a} {a + 1} {a + side + 2} {a + side + 1}")
        nv += (side + 1) ** 2
    return "\n".join(out) + "\n"


def run(args: list[str]) -> float:
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "wfbridge", *args], capture_output=True,
                          text=True)
    dt = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"wfbridge {' '.join(args)} failed ({proc.returncode}):\n"
                         f"{proc.stdout}{proc.stderr}")
    return dt


def step_summary(path: Path) -> tuple[int, float, list[str]]:
    """(faces, total area, sorted product names) of a STEP file, read back with OCP."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    r = STEPControl_Reader()
    r.ReadFile(str(path))
    r.TransferRoots()
    shape = r.OneShape()
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props)
    faces = 0
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        faces += 1
        ex.Next()
    names = sorted(re.findall(r"PRODUCT\('([^']*)'", path.read_text(errors="replace")))
    return faces, props.Mass(), names


def same(a: tuple, b: tuple) -> bool:
    return a[0] == b[0] and a[2] == b[2] and abs(a[1] - b[1]) <= 1e-9 * max(1.0, abs(a[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="surfaces of the single file")
    ap.add_argument("--files", type=int, default=8, help="files of the batch")
    ap.add_argument("--per-file", type=int, default=150, help="surfaces per batch file")
    ap.add_argument("--objects", type=int, default=16, help="objects of the polygon file")
    ap.add_argument("--side", type=int, default=8, help="quads per side of each object")
    ap.add_argument("--repeat", type=int, default=3, help="runs; the best is reported")
    ns = ap.parse_args(argv)
    if ns.repeat < 1:
        ap.error("--repeat must be at least 1")
    tmp = Path(tempfile.mkdtemp(prefix="wfbridge-par-"))
    try:
        single = tmp / "parts.obj"
        single.write_text(parts_text(ns.n))
        poly = tmp / "objects.obj"
        poly.write_text(objects_text(ns.objects, ns.side))
        folder = tmp / "many"
        folder.mkdir()
        for k in range(ns.files):
            (folder / f"f{k}.obj").write_text(parts_text(ns.per_file, seed=100 + k))
        times: dict[tuple[str, int], list[float]] = {}
        for _ in range(ns.repeat):
            for w in (1, 2):
                out = tmp / f"single{w}.step"
                times.setdefault(("single", w), []).append(
                    run(["export", str(single), str(out), "-j", str(w)]))
                times.setdefault(("poly", w), []).append(
                    run(["export", str(poly), str(tmp / f"poly{w}.step"), "-j", str(w)]))
                outdir = tmp / f"batch{w}"
                shutil.rmtree(outdir, ignore_errors=True)
                times.setdefault(("batch", w), []).append(
                    run(["batch", "export", str(folder), "-o", str(outdir), "-j", str(w),
                         "--no-progress"]))
        s1, s2 = step_summary(tmp / "single1.step"), step_summary(tmp / "single2.step")
        p1, p2 = step_summary(tmp / "poly1.step"), step_summary(tmp / "poly2.step")
        b_same = all(same(step_summary(tmp / "batch1" / f"f{k}.step"),
                          step_summary(tmp / "batch2" / f"f{k}.step"))
                     for k in range(ns.files))
        w = sys.stdout.write
        w(f"best of {ns.repeat}, 1 and 2 workers interleaved, cores usable: "
          f"{len(os.sched_getaffinity(0))}\n")
        w(f"{'case':<44}{'1 worker (s)':>14}{'2 workers (s)':>15}{'speed-up':>10}"
          f"{'same result':>13}\n")
        rows = (("single", f"export, 1 file, {ns.n} surfaces, {s1[0]} faces, "
                           f"{len(set(s1[2]))} names", same(s1, s2)),
                ("poly", f"export, 1 file, {ns.objects} objects, {p1[0]} polygon faces",
                 same(p1, p2)),
                ("batch", f"batch export, {ns.files} files x {ns.per_file} surfaces",
                 b_same))
        for key, label, ok in rows:
            t1, t2 = min(times[(key, 1)]), min(times[(key, 2)])
            w(f"{label:<44}{t1:>14.2f}{t2:>15.2f}{t1 / t2:>9.2f}x{'yes' if ok else 'NO':>13}\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
