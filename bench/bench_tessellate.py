"""Benchmark: cparma tessellation of a large B-spline surface beside OCCT's BRepMesh.

Not a test. Run::

    python bench/bench_tessellate.py [--n 40] [--res 2] [--repeat 3] [--case both]
    python bench/bench_tessellate.py --case curv [--fine] [--repeat 2]
    python bench/bench_tessellate.py --case cspace

Builds one bicubic B-spline surface with n x n control points (a wavy sheet),
tessellates it with ``stech cparma res res`` (wfbridge: points, normals and
texture coordinates evaluated with wfbridge.freeform), then meshes the same
surface (exact conversion, ``Geom_BSplineSurface`` face) with OCCT's
``BRepMesh_IncrementalMesh`` at the linear deflection that gives the closest
triangle count, and prints triangles/second of both and their ratio. The best
of ``--repeat`` runs is taken for each.

``--case curv`` / ``--case cspace`` are the adaptive techniques on the 12 x 12 sheet
(81 patches, waves 1.25 high; ``bench/adaptive_cases.py``): per maxdist (1e-2, 1e-3 and
1e-5 of the diagonal; with ``--fine`` also 1e-4 and 1e-6 of the diagonal) wfbridge's
triangles, time, triangles/s and measured error (the worst distance between a point of
a triangle and the surface at the interpolated (u, v), at 12 points inside every
triangle), OCCT BRepMesh_IncrementalMesh at the same deflection and 10 degrees
(triangles, time, measured error), and BRepMesh at the deflection that gives the same
measured error as wfbridge.

``--case plain`` is the untrimmed surface: wfbridge's structured grid (no
triangulation library involved). ``--case trimmed`` is the same surface trimmed
to an annulus (exact circles: a rational quadratic ``curv2`` as ``trim`` and one as
``hole``): wfbridge's constrained Delaunay path (pythoncdt), and the B-rep face of
``wfbridge.converters.cadexport.brep.build`` for OCCT. ``both`` (the default) runs the two.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np


def make_surface(n: int, amp: float = 5.0):
    import wfbridge

    doc = wfbridge.Document()
    x, y = np.meshgrid(np.linspace(0, 100, n), np.linspace(0, 100, n), indexing="xy")
    z = amp * np.sin(x / 7.0) * np.cos(y / 11.0)
    doc.add_vertices("v", np.stack([x.ravel(), y.ravel(), z.ravel()], 1))
    knots = np.concatenate([[0, 0, 0], np.arange(n - 2), [n - 3] * 3]).astype(float)
    doc.set("stech", "cparma", 1, 1)
    surf = doc.add_surface("bspline", (3, 3), np.arange(n * n), knots, knots,
                           (0, n - 3, 0, n - 3))
    return surf


def circle_text(cx: float, cy: float, r: float, first_vp: int, clockwise: bool) -> str:
    """``vp`` lines and a rational quadratic ``curv2`` (9 points, exact circle)."""
    w = math.sqrt(0.5)
    pts = [(1, 0, 1), (1, 1, w), (0, 1, 1), (-1, 1, w), (-1, 0, 1), (-1, -1, w), (0, -1, 1),
           (1, -1, w), (1, 0, 1)]
    if clockwise:
        pts = [(x, -y, ww) for x, y, ww in pts]
    lines = [f"vp {cx + r * x!r} {cy + r * y!r} {ww!r}" for x, y, ww in pts]
    refs = " ".join(str(first_vp + k) for k in range(len(pts)))
    lines += ["cstype rat bspline", "deg 2", f"curv2 {refs}",
              "parm u 0 0 0 1 1 2 2 3 3 4 4 4", "end"]
    return "\n".join(lines) + "\n"


def make_trimmed_surface(n: int):
    """The surface of :func:`make_surface` trimmed to an annulus around its centre."""
    import wfbridge

    x, y = np.meshgrid(np.linspace(0, 100, n), np.linspace(0, 100, n), indexing="xy")
    z = 5 * np.sin(x / 7.0) * np.cos(y / 11.0)
    m = n - 3                       # the parameter range is [0, m] x [0, m]
    c = 0.5 * m
    text = [circle_text(c, c, 0.45 * m, 1, False), circle_text(c, c, 0.15 * m, 10, True)]
    xyz = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).tolist()
    text += [f"v {a!r} {b!r} {h!r}" for a, b, h in xyz]
    knots = " ".join(f"{k:g}" for k in np.concatenate([[0, 0, 0], np.arange(m + 1),
                                                         [m] * 3]))
    refs = " ".join(str(k + 1) for k in range(n * n))
    text += ["stech cparma 1 1", "cstype bspline", "deg 3 3", f"surf 0 {m} 0 {m} {refs}",
             f"parm u {knots}", f"parm v {knots}", "trim 0 4 1", "hole 0 4 2", "end"]
    doc = wfbridge.loads("\n".join(text) + "\n")
    return doc.surfaces[0]


def bench_wfbridge(surf, res: float, repeat: int):
    from wfbridge.converters.mesh.tessellate import tessellate_surface

    best = np.inf
    mesh = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        mesh = tessellate_surface(surf, stech=f"cparma {res} {res}")
        best = min(best, time.perf_counter() - t0)
    return mesh.n_triangles, best


def occt_mesh(face, deflection: float):
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopLoc import TopLoc_Location

    BRepTools.Clean_s(face)
    t0 = time.perf_counter()
    BRepMesh_IncrementalMesh(face, deflection, False, 0.5, False)
    dt = time.perf_counter() - t0
    tri = BRep_Tool.Triangulation_s(face, TopLoc_Location())
    return (0 if tri is None else tri.NbTriangles()), dt


def occt_face(surf, trimmed: bool):
    if trimmed:
        from wfbridge.converters.cadexport.brep import build

        model = build(surf.doc, polygons=False)
        (rec,) = model.faces
        return rec.face
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

    from wfbridge.converters.cadexport.brep import surface_to_occ

    gs = surface_to_occ(surf.geometry().to_nurbs())
    return BRepBuilderAPI_MakeFace(gs, 1e-7).Face()


def bench_occt(surf, target: int, repeat: int, trimmed: bool = False):
    face = occt_face(surf, trimmed)
    # find a deflection with about the target triangle count (the count goes roughly
    # with 1 / deflection); a few trials, the closest one is timed
    d = 0.1
    best_d, best_n = d, 0
    for _ in range(6):
        n, _ = occt_mesh(face, d)
        if abs(n - target) < abs(best_n - target):
            best_d, best_n = d, n
        if n and abs(n - target) <= 0.05 * target:
            break
        d = d * max(n, 1) / target
    best = np.inf
    for _ in range(repeat):
        n, dt = occt_mesh(face, best_d)
        best = min(best, dt)
    return n, best, best_d


def run_case(a, trimmed: bool, out) -> None:
    surf = make_trimmed_surface(a.n) if trimmed else make_surface(a.n, a.amp)
    n_w, t_w = bench_wfbridge(surf, a.res, a.repeat)
    what = ("trimmed to an annulus (constrained Delaunay, pythoncdt)" if trimmed
            else "untrimmed (structured grid)")
    out.write(f"surface: bicubic B-spline, {a.n} x {a.n} control points, "
              f"{(a.n - 3) ** 2} patches, {what}\n")
    out.write(f"wfbridge cparma {a.res:g} {a.res:g}: {n_w} triangles in {t_w:.3f} s = "
              f"{n_w / t_w:,.0f} triangles/s (points, normals, texture coordinates)\n")
    try:
        n_o, t_o, d = bench_occt(surf, n_w, a.repeat, trimmed)
    except ImportError as exc:
        out.write(f"OCCT not available: {exc}\n")
        return
    out.write(f"OCCT BRepMesh deflection {d:.3g}: {n_o} triangles in {t_o:.3f} s = "
              f"{n_o / t_o:,.0f} triangles/s\n")
    out.write(f"ratio wfbridge / OCCT (triangles per second): {(n_w / t_w) / (n_o / t_o):.2f}\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None,
                    help="control points per direction (40 for cparma, 12 for curv/cspace)")
    ap.add_argument("--res", type=float, default=2.0, help="cparma ures = vres")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", choices=("plain", "trimmed", "both", "curv", "cspace"),
                    default="both")
    ap.add_argument("--amp", type=float, default=None,
                    help="height of the waves (5 for cparma, 1.25 for curv/cspace)")
    ap.add_argument("--fine", action="store_true",
                    help="curv: also maxdist 1e-4 and 1e-6 of the diagonal (minutes)")
    ap.add_argument("--no-occt", action="store_true", help="curv: wfbridge only")
    a = ap.parse_args(argv)
    out = sys.stdout
    if a.case in ("curv", "cspace"):
        from adaptive_cases import run_adaptive

        a.n = a.n or 12
        a.amp = 1.25 if a.amp is None else a.amp
        run_adaptive(a, make_surface(a.n, a.amp), out)
        return 0
    a.n = a.n or 40
    a.amp = 5.0 if a.amp is None else a.amp
    for trimmed in {"plain": (False,), "trimmed": (True,), "both": (False, True)}[a.case]:
        run_case(a, trimmed, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
