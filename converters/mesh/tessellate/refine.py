"""Delaunay refinement of a surface's triangulation, and the finished :class:`SurfaceMesh`."""

from __future__ import annotations

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, make_error

from .cdt import edge_keys, edges, unique_sorted
from .curvcheck import curv_check
from .job import SurfaceJob
from .jumps import split_at_jumps
from .results import SurfaceMesh


def refine_points(job: SurfaceJob, uv, tris, osegs, where: list | None = None,
                  flip: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(Steiner points (uv) for edges and triangles that break the technique's criterion,
    the triangles): judged with one vertex per side of a jump line, each with its own
    limit; ``curv`` flips diagonals first when ``flip`` and the surface has no jump line,
    and then ``where``, when given, gets [the edges (k, 2) whose midpoints, the
    triangles (indices) whose centroids the points are] (:func:`~.curvcheck.curv_check`)."""
    n0 = len(uv)
    uv, tris2, base, sides = jump_sides(job, uv, tris)
    n = len(uv)
    name = job.stech[0]
    if name == "curv":
        jumps = sides[0] is not None
        out, add = curv_check(job, uv, tris2, osegs, base, sides, flip and not jumps,
                              None if jumps else where)
        return add, (tris if jumps else out)
    free = edges(tris2)
    if len(osegs):
        free = free[~np.isin(edge_keys(base[free], n0), edge_keys(osegs, n0))]
    if len(free) == 0:
        return np.zeros((0, 2)), tris
    a, b = uv[free[:, 0]], uv[free[:, 1]]
    mid = 0.5 * (a + b)
    if name == "cparmb":
        d = np.linalg.norm((b - a) / np.asarray(job.uv_scale)[None, :], axis=1)
        return mid[d > 1.0 + job.tol.length_slack], tris
    used = unique_sorted(tris2)
    pts = np.zeros((n, 3))
    lu, lv = (None, None) if sides[0] is None else (sides[0][used], sides[1][used])
    pts[used] = job.evaluator.evaluate(uv[used, 0], uv[used, 1], lu, lv)
    d = np.linalg.norm(pts[free[:, 0]] - pts[free[:, 1]], axis=1)
    return mid[d > job.stech[1]], tris


def jump_sides(job: SurfaceJob, uv, tris):
    """(uv, triangles, original vertex per row, (from below in u, in v)) with one vertex
    per side of each jump line (:func:`~.jumps.split_at_jumps`); the flags are None
    when the surface has no jump."""
    ju, jv = job.jumps
    s0, s1, t0, t1 = job.geom.range
    eps = (job.tol.sample_merge * max(1.0, abs(s0), abs(s1)),
           job.tol.sample_merge * max(1.0, abs(t0), abs(t1)))
    uv2, tris2, lu, lv, base = split_at_jumps(uv, tris, ju, jv, eps)
    return uv2, tris2, base, (lu, lv)


def fill_normals(points, tris, normals):
    """Replace zero normals (degenerate points) by the mean of adjacent face normals."""
    bad = np.linalg.norm(normals, axis=1) < 0.5
    if not bad.any() or len(tris) == 0:
        return normals
    p = points[tris]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    acc = np.zeros_like(points)
    for k in range(3):
        np.add.at(acc, tris[:, k], fn)
    ln = np.linalg.norm(acc, axis=1)
    fix = bad & (ln > 0)
    normals = normals.copy()
    normals[fix] = acc[fix] / ln[fix, None]
    return normals


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), 0.0)


def vertex_values(job: SurfaceJob, u, v, left_u=None, left_v=None):
    """(points, texture coordinates, unit normals) at (u, v), as ``geom.evaluate``,
    ``geom.texture`` and ``geom.vertex_normals`` give them (through the job's evaluator,
    with the limits from below where ``left_u`` / ``left_v`` say so)."""
    geom, ev = job.geom, job.evaluator
    p, su, sv = ev.derivatives(u, v, left_u, left_v)
    if geom.control_texcoords is None:
        tex = np.stack([u, v, np.zeros_like(u)], axis=1)
    else:
        tex = ev.interpolate(geom.control_texcoords, u, v, left_u, left_v)
        if tex.shape[1] < 3:
            tex = np.concatenate([tex, np.zeros((len(tex), 3 - tex.shape[1]))], axis=1)
    if geom.control_normals is None:
        nrm = _unit(np.cross(su, sv))
    else:
        nrm = _unit(ev.interpolate(geom.control_normals, u, v, left_u, left_v))
    return p, tex, nrm


#: where the reached error of a stopped refinement is measured: the 12 points (i, j, k) / 4
#: of every triangle other than its corners (barycentric coordinates), as the check does
_PROBES = np.array([(i, j, 4 - i - j) for i in range(5) for j in range(5 - i)
                    if max(i, j, 4 - i - j) < 4], dtype=np.float64) / 4.0


def _report_reached(job: SurfaceJob, uv, pts, tris, left_u, left_v) -> None:
    """A refinement stopped at a limit: say what the mesh reaches (``curv``: the worst
    distance from the surface at the edge midpoints and centroids and where it is;
    ``cspace``: the longest edge), so that a tolerance is never missed silently."""
    name = job.stech[0]
    limits = ", ".join(f"Limits.{f}" for f in dict.fromkeys(job.stops))
    if name == "curv":
        q = np.einsum("pk,tkd->tpd", _PROBES, uv[tris]).reshape(-1, 2)
        lin = np.einsum("pk,tkd->tpd", _PROBES, pts[tris]).reshape(-1, 3)
        d = np.linalg.norm(job.evaluator.evaluate(q[:, 0], q[:, 1]) - lin, axis=1)
        k = int(np.argmax(d)) if len(d) else 0
        if len(d) and d[k] > job.stech[1]:
            job.warn(Code.MESH_TESSELLATION_FAILED,
                     f"stech curv maxdist {job.stech[1]:g} not reached (stopped at {limits}): "
                     f"the mesh is up to {d[k]:.3g} off the surface, at (u, v) = "
                     f"({q[k, 0]:.6g}, {q[k, 1]:.6g})")
    elif name == "cspace":
        e = edges(tris)
        ln = np.linalg.norm(pts[e[:, 0]] - pts[e[:, 1]], axis=1)
        k = int(np.argmax(ln)) if len(ln) else 0
        if len(ln) and ln[k] > job.stech[1]:
            m = 0.5 * (uv[e[k, 0]] + uv[e[k, 1]])
            job.warn(Code.MESH_TESSELLATION_FAILED,
                     f"stech cspace maxlength {job.stech[1]:g} not reached (stopped at "
                     f"{limits}): an edge is {ln[k]:.3g} long, at (u, v) = "
                     f"({m[0]:.6g}, {m[1]:.6g})")


def finish(job: SurfaceJob, uv, tris, structured: bool, tags: dict, boundary: list,
           kinds: list, left_u=None, left_v=None) -> SurfaceMesh:
    """The mesh of the used vertices, with points, texture coordinates and normals.

    Raises:
        ConversionError: the surface does not evaluate to finite points
            (MESH_TESSELLATION_FAILED).
    """
    geom = job.geom
    used = unique_sorted(tris)
    remap = np.full(len(uv), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    uv = uv[used]
    tris = remap[tris]
    left_u = None if left_u is None else left_u[used]
    left_v = None if left_v is None else left_v[used]
    tags = {k: int(remap[v]) for k, v in tags.items() if remap[v] >= 0}
    u, v = uv[:, 0], uv[:, 1]
    pts, tex, nrm = vertex_values(job, u, v, left_u, left_v)
    if not np.isfinite(pts).all():
        raise make_error(Code.MESH_TESSELLATION_FAILED, "the surface does not evaluate to "
                         "finite points (rational weights 0 or of mixed sign?)", job.location,
                         cls=ConversionError)
    nrm = fill_normals(pts, tris, nrm)
    if job.stops:
        _report_reached(job, uv, pts, tris, left_u, left_v)
    return SurfaceMesh(uv, pts, tex, nrm, tris.astype(np.int64), job.stech, job.ctech,
                       structured, tags, boundary, kinds, job.surface, geom)
