"""The adaptive cases of ``bench_tessellate.py`` (``--case curv`` / ``--case cspace``).

Not a test. wfbridge's ``stech curv`` / ``cspace`` on one surface beside OCCT's
``BRepMesh_IncrementalMesh`` on the exact face (same deflection, 10 degrees), with the
error of both meshes measured the same way: the worst distance between a point of a
triangle and the surface at the interpolated (u, v), at 12 points of every triangle
(the barycentric points i/4, j/4, k/4 other than the vertices). BRepMesh's (u, v) are
those of the exact B-spline face, which has the surface's own global parameters.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np

#: barycentric sample points of every triangle: (i, j, k) / 4 without the vertices
PATTERN = np.array([(i, j, 4 - i - j) for i in range(5) for j in range(5 - i)
                    if max(i, j, 4 - i - j) < 4], dtype=np.float64) / 4.0


#: the surface's range, for the closest-point search (set by run_adaptive)
RANGE: list = [(0.0, 1.0, 0.0, 1.0)]


def measured_error(ev, uv: np.ndarray, pts: np.ndarray, tris: np.ndarray,
                   chunk: int = 100_000) -> tuple[float, tuple[float, float]]:
    """(worst distance |L(x) - S(uv(x))| over the sample points, its (u, v))."""
    worst, where = 0.0, (math.nan, math.nan)
    for s in range(0, len(tris), chunk):
        t = tris[s:s + chunk]
        q = np.einsum("pk,tkd->tpd", PATTERN, uv[t]).reshape(-1, 2)
        lin = np.einsum("pk,tkd->tpd", PATTERN, pts[t]).reshape(-1, 3)
        d = np.linalg.norm(ev.evaluate(q[:, 0], q[:, 1]) - lin, axis=1)
        k = int(np.argmax(d))
        if d[k] > worst:
            worst, where = float(d[k]), (float(q[k, 0]), float(q[k, 1]))
    return worst, where


def _project(ev, rng, q: np.ndarray, p: np.ndarray, steps: int = 6) -> np.ndarray:
    """Distances from points ``p`` to the surface: Gauss-Newton from the parameters ``q``
    (the interpolated (u, v)), clamped to the range."""
    s0, s1, t0, t1 = rng
    uv = q.copy()
    for _ in range(steps):
        s, su, sv = ev.derivatives(uv[:, 0], uv[:, 1])
        r = s - p
        a = np.einsum("ij,ij->i", su, su)
        b = np.einsum("ij,ij->i", su, sv)
        c = np.einsum("ij,ij->i", sv, sv)
        gu = np.einsum("ij,ij->i", su, r)
        gv = np.einsum("ij,ij->i", sv, r)
        det = a * c - b * b
        ok = det > 0
        du = np.where(ok, (c * gu - b * gv) / np.where(ok, det, 1), 0.0)
        dv = np.where(ok, (a * gv - b * gu) / np.where(ok, det, 1), 0.0)
        uv[:, 0] = np.clip(uv[:, 0] - du, s0, s1)
        uv[:, 1] = np.clip(uv[:, 1] - dv, t0, t1)
    return np.linalg.norm(ev.evaluate(uv[:, 0], uv[:, 1]) - p, axis=1)


def geometric_error(ev, rng, uv: np.ndarray, pts: np.ndarray, tris: np.ndarray,
                    chunk: int = 20_000) -> float:
    """The worst distance between a point of a triangle (the 12 pattern points) and the
    surface (closest point). The distance at the interpolated (u, v) bounds it from
    above, so triangles are visited in decreasing order of that bound until it is below
    the worst distance found."""
    q = np.einsum("pk,tkd->tpd", PATTERN, uv[tris])
    lin = np.einsum("pk,tkd->tpd", PATTERN, pts[tris])
    bound = np.linalg.norm(ev.evaluate(q[..., 0].ravel(), q[..., 1].ravel())
                           .reshape(lin.shape) - lin, axis=2).max(axis=1)
    order = np.argsort(-bound)
    worst = 0.0
    for s in range(0, len(order), chunk):
        k = order[s:s + chunk]
        if bound[k[0]] <= worst:
            break
        d = _project(ev, rng, q[k].reshape(-1, 2), lin[k].reshape(-1, 3))
        worst = max(worst, float(d.max()))
    return worst


def occt_face(surf):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

    from wfbridge.converters.cadexport.brep import surface_to_occ

    gs = surface_to_occ(surf.geometry().to_nurbs())
    return BRepBuilderAPI_MakeFace(gs, 1e-7).Face()


def occt_mesh(face, deflection: float):
    """(uv, points, triangles, seconds) of BRepMesh at ``deflection`` and 10 degrees."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopLoc import TopLoc_Location

    BRepTools.Clean_s(face)
    t0 = time.perf_counter()
    BRepMesh_IncrementalMesh(face, deflection, False, math.radians(10.0), False)
    dt = time.perf_counter() - t0
    tri = BRep_Tool.Triangulation_s(face, TopLoc_Location())
    n = tri.NbNodes()
    pts = np.empty((n, 3))
    uv = np.empty((n, 2))
    for i in range(1, n + 1):
        p = tri.Node(i)
        q = tri.UVNode(i)
        pts[i - 1] = (p.X(), p.Y(), p.Z())
        uv[i - 1] = (q.X(), q.Y())
    m = tri.NbTriangles()
    tris = np.empty((m, 3), dtype=np.int64)
    for i in range(1, m + 1):
        tris[i - 1] = tri.Triangle(i).Get()
    return uv, pts, tris - 1, dt


def wfbridge_mesh(surf, stech: str, limits, repeat: int):
    """(mesh, best seconds, warnings) of ``tessellate_surface`` with ``stech``."""
    from wfbridge.converters.mesh.tessellate import tessellate_surface
    from wfbridge.diagnostics import Report

    best, mesh, rep = math.inf, None, Report()
    for _ in range(max(1, repeat)):
        rep = Report()
        t0 = time.perf_counter()
        mesh = tessellate_surface(surf, stech=stech, limits=limits, report=rep)
        best = min(best, time.perf_counter() - t0)
    return mesh, best, [str(d) for d in rep]


def equal_error(face, ev, target: float, d0: float, e0: float, tries: int = 3):
    """BRepMesh at the deflection whose measured error comes closest to ``target`` from
    below: (deflection, triangles, seconds, error); the error is taken as proportional
    to the deflection between tries."""
    best = None
    d, e = d0, e0
    for _ in range(tries):
        # never below 1/30 of the first deflection (BRepMesh's time and memory grow fast)
        d = max(d * 0.97 * target / max(e, 1e-300), d0 / 30)
        uv, pts, tris, dt = occt_mesh(face, d)
        e = geometric_error(ev, RANGE[0], uv, pts, tris)
        row = (d, len(tris), dt, e)
        print(f"    (BRepMesh deflection {d:.3g}: {len(tris):,} triangles, {dt:.2f} s, "
              f"error {e:.3g})", file=sys.stderr, flush=True)
        if e <= target and (best is None or row[3] > best[3]):
            best = row
        if best is not None and e <= target and e >= 0.8 * target:
            break
    return best if best is not None else row


def run_adaptive(a, surf, out) -> None:
    from wfbridge.converters.mesh.tessellate.techniques import bbox_diagonal
    from wfbridge.freeform.tensor import SurfaceEvaluator
    from wfbridge.limits import DEFAULT_LIMITS

    geom = surf.geometry()
    ev = SurfaceEvaluator(geom)
    RANGE[0] = geom.range
    diag = bbox_diagonal(geom.points)
    # the per-surface caps raised, so that the fine tolerances can be reached
    limits = dataclasses.replace(DEFAULT_LIMITS, max_surface_points=20_000_000,
                                 max_quadtree_leaves=20_000_000)
    ub, vb = geom.patches
    out.write(f"surface: bicubic B-spline, {a.n} x {a.n} control points, "
              f"{(len(ub) - 1) * (len(vb) - 1)} patches, waves {a.amp:g} high, "
              f"diagonal {diag:.4g}; per-surface caps raised to 20M points\n")
    if a.case == "cspace":
        wfbridge_mesh(surf, "cspace 20.0", limits, 1)        # warm-up
        rows = [(f"{x:g}", x) for x in (10.0, 4.0, 0.01 * diag)]
        out.write("| cspace maxlength | triangles | time s | triangles/s | error |\n"
                  "|---|---|---|---|---|\n")
        for label, x in rows:
            mesh, dt, _ = wfbridge_mesh(surf, f"cspace {x!r}", limits, a.repeat)
            err, _ = measured_error(ev, mesh.uv, mesh.points, mesh.triangles)
            out.write(f"| {label} | {mesh.n_triangles:,} | {dt:.3f} | "
                      f"{mesh.n_triangles / dt:,.0f} | {err:.2e} |\n")
        return
    rows = [("1e-2", 1e-2), ("1e-3", 1e-3), (f"1e-5 diag = {1e-5 * diag:.3g}", 1e-5 * diag)]
    if a.fine:
        rows += [("1e-4", 1e-4), (f"1e-6 diag = {1e-6 * diag:.3g}", 1e-6 * diag)]
    face = None if a.no_occt else occt_face(surf)
    # warm up both (imports, first-call set-up) outside the timings
    wfbridge_mesh(surf, "curv 1.0 10", limits, 1)
    if face is not None:
        occt_mesh(face, 1.0)
    out.write("errors: at the interpolated (u, v) / to the closest surface point\n"
              "| maxdist | wfbridge triangles | time s | triangles/s | error | "
              "BRepMesh triangles | time s | error | BRepMesh at equal closest-point "
              "error: deflection, triangles, time s, error |\n"
              "|---|---|---|---|---|---|---|---|---|\n")
    for label, d in rows:
        mesh, dt, warns = wfbridge_mesh(surf, f"curv {d!r} 10", limits, a.repeat)
        err, _ = measured_error(ev, mesh.uv, mesh.points, mesh.triangles)
        gerr = geometric_error(ev, RANGE[0], mesh.uv, mesh.points, mesh.triangles)
        line = (f"| {label} | {mesh.n_triangles:,} | {dt:.3f} | "
                f"{mesh.n_triangles / dt:,.0f} | {err:.2e} / {gerr:.2e} |")
        if face is not None:
            best_t = math.inf
            for _ in range(max(1, a.repeat)):
                uv, pts, tris, t_o = occt_mesh(face, d)
                best_t = min(best_t, t_o)
            e_o, _ = measured_error(ev, uv, pts, tris)
            g_o = geometric_error(ev, RANGE[0], uv, pts, tris)
            line += f" {len(tris):,} | {best_t:.3f} | {e_o:.2e} / {g_o:.2e} |"
            dd, n_e, t_e, e_e = equal_error(face, ev, gerr, d, g_o)
            line += f" {dd:.3g}, {n_e:,}, {t_e:.3f}, {e_e:.2e} |"
        out.write(line + "\n")
        for w in warns:
            out.write(f"    wfbridge: {w}\n")
        out.flush()
