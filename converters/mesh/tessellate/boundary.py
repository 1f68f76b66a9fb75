"""The constraint polylines of a surface in (u, v): trim, hole and special curves, the
implicit loop along the range, and the ``con`` seam points inserted into them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, make_error
from wfbridge.geometry import point_segment_distance
from wfbridge.model import Curve2D

from .job import SurfaceJob
from .sampling import CurveFuncs, geometry_or_fail, sample


def surface_curve_funcs(geom, g2) -> CurveFuncs:
    """The curve S(c(t)) of a parameter-space curve ``g2`` on the surface ``geom``."""
    def uvf(t):
        return g2.evaluate(t)[:, :2]

    def evalf(t):
        uv = uvf(t)
        return geom.evaluate(uv[:, 0], uv[:, 1])

    def tanf(t):
        _, d = g2.derivatives(t)
        uv = uvf(t)
        _, su, sv = geom.derivatives(uv[:, 0], uv[:, 1])
        return su * d[:, :1] + sv * d[:, 1:2]

    return CurveFuncs(evalf, tanf, uvf, geom.evaluate)


@dataclass
class Polyline:
    """A constraint polyline: points (k, 2), closed or not, its kind ("trim", "hole",
    "range", "scrv") and a seam tag (or None) per point."""

    uv: np.ndarray
    closed: bool
    kind: str
    tags: list


def curve_sp_params(doc, curve2d) -> np.ndarray:
    """The parameters of a ``curv2``'s special points."""
    refs = curve2d.special_points
    if len(refs) == 0:
        return np.zeros(0)
    return np.asarray(doc.vp[refs, 0], dtype=np.float64)


def piece_points(job: SurfaceJob, loop, *, quiet: bool = False) -> list[np.ndarray]:
    """The (u, v) samples of each piece of a loop, from its u0 to its u1 (both ends).

    Raises:
        ConversionError: a curve of the loop is missing or cannot be evaluated
            (MESH_TRIM_FAILED).
    """
    geom, doc = job.geom, job.doc
    loc = job.at(loop)
    pts: list[np.ndarray] = []
    curves2d = doc.shared(Curve2D)  # no copy per loop (O(curves) each)
    for piece in loop.pieces:
        if not 0 <= piece.curve < len(curves2d):
            raise make_error(Code.MESH_TRIM_FAILED, f"{loop.kind}: curv2 {piece.curve + 1} "
                             "does not exist", loc, cls=ConversionError)
        c2 = curves2d[piece.curve]
        g2 = geometry_or_fail(c2, loc, Code.MESH_TRIM_FAILED)
        breaks = g2.direction.segment_breaks((piece.u0, piece.u1))
        funcs = surface_curve_funcs(geom, g2)
        t, capped = sample(breaks, g2.degree, job.ctech, funcs,
                           extra=curve_sp_params(doc, c2), uv_scale=job.uv_scale,
                           length=job.extra_len, tol=job.tol, limits=job.limits)
        if not quiet:
            job.capped |= capped
        pts.append(funcs.uvf(t) if funcs.uvf is not None else np.zeros((0, 2)))
    return pts


def loop_polyline(job: SurfaceJob, loop, *, quiet: bool = False) -> Polyline:
    """The polyline of a ``scrv``, or of a ``trim``/``hole`` loop whose pieces join
    inside the range; ``quiet`` gives no warnings and does not mark the job capped.
    Trim and hole loops go through :func:`~.seamloops.loop_shape`, which gives a loop
    across the seam of a closed surface to :func:`~.seamloops.seam_loop` instead.

    Raises:
        ConversionError: a curve of the loop is missing or cannot be evaluated, or the
            loop collapses (MESH_TRIM_FAILED).
    """
    geom, tol = job.geom, job.tol
    loc = job.at(loop)
    pts = piece_points(job, loop, quiet=quiet)
    pts = [pts[0], *(p[1:] for p in pts[1:])] if pts else []
    uv = np.concatenate(pts) if pts else np.zeros((0, 2))
    closed = loop.kind != "scrv"
    warn = (lambda code, msg: None) if quiet else (lambda code, msg: job.warn(code, msg, loc))
    if closed and len(uv) > 1:
        scale = max(float(np.finfo(np.float64).tiny), float(np.ptp(uv, axis=0).max()))
        if np.linalg.norm(uv[-1] - uv[0]) <= tol.loop_close * scale:
            uv = uv[:-1]
        else:
            warn(Code.MESH_TRIM_FAILED,
                 f"{loop.kind} loop does not close; closed with a straight edge")
    s0, s1, t0, t1 = geom.range
    slack = tol.range_slack * max(1.0, s1 - s0, t1 - t0)
    if len(uv) and ((uv[:, 0] < s0 - slack).any() or (uv[:, 0] > s1 + slack).any()
                    or (uv[:, 1] < t0 - slack).any() or (uv[:, 1] > t1 + slack).any()):
        warn(Code.MESH_TRIM_FAILED,
             f"{loop.kind} loop leaves the surface's range "
             f"u {s0:g}..{s1:g}, v {t0:g}..{t1:g}; clipped to the range")
        uv = clip_to_range(uv, (s0, s1, t0, t1), closed)
    if closed and len(uv) < 3:
        raise make_error(Code.MESH_TRIM_FAILED, f"{loop.kind}: its approximation has only "
                         f"{len(uv)} point(s); use a finer ctech", loc, cls=ConversionError)
    return Polyline(uv, closed, loop.kind, [None] * len(uv))


def clip_to_range(uv: np.ndarray, rng, closed: bool) -> np.ndarray:
    """A polyline clipped to the range rectangle: Sutherland-Hodgman for a closed loop,
    clamping for an open one; consecutive duplicates removed."""
    s0, s1, t0, t1 = rng
    if not closed:
        out = np.stack([np.clip(uv[:, 0], s0, s1), np.clip(uv[:, 1], t0, t1)], axis=1)
    else:
        pts = [tuple(p) for p in uv]
        for axis, bound, keep_ge in ((0, s0, True), (0, s1, False), (1, t0, True),
                                     (1, t1, False)):
            if not pts:
                break
            res = []
            for i, cur in enumerate(pts):
                prev = pts[i - 1]
                cin = cur[axis] >= bound if keep_ge else cur[axis] <= bound
                pin = prev[axis] >= bound if keep_ge else prev[axis] <= bound
                if cin != pin:
                    d = cur[axis] - prev[axis]
                    f = (bound - prev[axis]) / d if d != 0 else 0.0
                    x = (prev[0] + f * (cur[0] - prev[0]), prev[1] + f * (cur[1] - prev[1]))
                    x = (bound, x[1]) if axis == 0 else (x[0], bound)
                    res.append(x)
                if cin:
                    res.append(cur)
            pts = res
        out = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if len(out) > 1:
        keep = np.concatenate([[True], np.any(np.diff(out, axis=0) != 0, axis=1)])
        out = out[keep]
        if closed and len(out) > 1 and np.all(out[-1] == out[0]):
            out = out[:-1]
    return out


def _range_side(job: SurfaceJob, fixed_is_u: bool, fixed: float, a: float, b: float,
                lines, deg: int) -> np.ndarray:
    """One side of the range loop, from (a) to (b) along the free parameter."""
    geom = job.geom
    lines = np.asarray(lines, dtype=np.float64)
    lo, hi = min(a, b), max(a, b)
    inner = lines[(lines > lo) & (lines < hi)]
    if fixed_is_u:
        breaks = geom.direction_v.segment_breaks((a, b))

        def evalf(t):
            return geom.evaluate(np.full_like(t, fixed), t)

        def tanf(t):
            return geom.derivatives(np.full_like(t, fixed), t)[2]

        def uvf(t):
            return np.stack([np.full_like(t, fixed), t], axis=1)
    else:
        breaks = geom.direction_u.segment_breaks((a, b))

        def evalf(t):
            return geom.evaluate(t, np.full_like(t, fixed))

        def tanf(t):
            return geom.derivatives(t, np.full_like(t, fixed))[1]

        def uvf(t):
            return np.stack([t, np.full_like(t, fixed)], axis=1)
    tech = job.ctech if job.explicit_ctech else None
    t, capped = sample(breaks, deg, tech, CurveFuncs(evalf, tanf, uvf, geom.evaluate),
                       extra=inner, uv_scale=job.uv_scale, length=job.extra_len,
                       tol=job.tol, limits=job.limits)
    job.capped |= capped
    return uvf(t)[:-1]


def range_polyline(job: SurfaceJob, border) -> Polyline:
    """The implicit loop along the range, counter-clockwise, through the grid's border
    points (and, when a ctech is in force, its samples of the border iso-curves)."""
    s0, s1, t0, t1 = job.geom.range
    du, dv = job.geom.degrees
    bottom, right, top, left = border
    uv = np.concatenate([
        _range_side(job, False, t0, s0, s1, bottom, du),   # bottom, u increasing
        _range_side(job, True, s1, t0, t1, right, dv),     # right, v increasing
        _range_side(job, False, t1, s1, s0, top, du),      # top, u decreasing
        _range_side(job, True, s0, t1, t0, left, dv),      # left, v decreasing
    ])
    return Polyline(uv, True, "range", [None] * len(uv))


def insert_forced(job: SurfaceJob, polys: list[Polyline],
                  forced: list[tuple[np.ndarray, object]]) -> None:
    """Insert seam points (uv, tag) into the polyline they lie on (nearest segment)."""
    tol = job.tol
    for uv, tag in forced:
        best = None
        for pi, pl in enumerate(polys):
            k = len(pl.uv)
            if k < 2:
                continue
            a = pl.uv
            b = np.roll(pl.uv, -1, axis=0) if pl.closed else pl.uv[1:]
            a = a[: len(b)]
            d = point_segment_distance(uv[None, :], a, b)
            seg_len = np.linalg.norm(b - a, axis=1)
            j = int(np.argmin(d))
            if d[j] <= 0.25 * seg_len[j] + tol.seam_reach and (best is None or d[j] < best[0]):
                best = (float(d[j]), pi, j, float(seg_len[j]))
        if best is None:
            job.warn(Code.MESH_TESSELLATION_FAILED,
                     "a con seam point is not on the surface's boundary")
            continue
        _, pi, j, seg_len = best
        pl = polys[pi]
        a = pl.uv[j]
        b = pl.uv[(j + 1) % len(pl.uv)]
        snap = max(tol.seam_snap * seg_len, tol.snap_floor)
        if np.linalg.norm(uv - a) <= snap and pl.tags[j] is None:
            pl.uv[j] = uv
            pl.tags[j] = tag
        elif np.linalg.norm(uv - b) <= snap and pl.tags[(j + 1) % len(pl.uv)] is None:
            jj = (j + 1) % len(pl.uv)
            pl.uv[jj] = uv
            pl.tags[jj] = tag
        else:
            pl.uv = np.insert(pl.uv, j + 1, uv, axis=0)
            pl.tags.insert(j + 1, tag)
    for pl in polys:
        _drop_between_seam_points(job, pl)


def _seam_neighbours(t1, t2) -> bool:
    """Tags of consecutive seam points of one side of one ``con``."""
    return (isinstance(t1, tuple) and isinstance(t2, tuple) and t1[:1] == ("con",)
            and t2[:1] == ("con",) and t1[1] == t2[1] and t1[3] == t2[3]
            and abs(t1[2] - t2[2]) == 1)


def _tag_clusters(job: SurfaceJob, pl: Polyline) -> list[list[int]]:
    """The polyline's seam points, in order, grouped where several lie at one place (the
    end of one ``con`` and the start of the next one)."""
    clusters: list[list[int]] = []
    for i in range(len(pl.uv)):
        if pl.tags[i] is None:
            continue
        last = clusters[-1][-1] if clusters else None
        if (last == i - 1 and last is not None
                and np.linalg.norm(pl.uv[i] - pl.uv[last]) <= job.tol.snap_floor):
            clusters[-1].append(i)
        else:
            clusters.append([i])
    return clusters


def _drop_between_seam_points(job: SurfaceJob, pl: Polyline) -> None:
    """Remove the polyline's own points between two consecutive seam points of one ``con``
    (e.g. a range side's grid points): the seam is sampled once, so that both sides of it
    have the same points (a point the other side lacks would leave the seam open)."""
    k = len(pl.uv)
    clusters = _tag_clusters(job, pl)
    if len(clusters) < 2:
        return
    drop = np.zeros(k, dtype=bool)
    ends = [(c1[-1], c2[0], c1, c2) for c1, c2 in zip(clusters, clusters[1:], strict=False)]
    if pl.closed:
        ends.append((clusters[-1][-1], clusters[0][0] + k, clusters[-1], clusters[0]))
    for i, j, c1, c2 in ends:
        if j - i < 2 or not any(_seam_neighbours(pl.tags[x], pl.tags[y])
                                for x in c1 for y in c2):
            continue
        a, b = pl.uv[i], pl.uv[j % k]
        ab = b - a
        L2 = float(ab @ ab)
        if L2 == 0.0:
            continue
        run = np.arange(i + 1, j) % k
        p = pl.uv[run]
        s = np.clip((p - a) @ ab / L2, 0.0, 1.0)
        d = np.linalg.norm(p - (a + s[:, None] * ab), axis=1)
        # only points on that seam segment (insert_forced's reach), never another way round
        if np.all(d <= 0.25 * np.sqrt(L2) + job.tol.seam_reach):
            drop[run] = True
    if drop.any():
        pl.uv = pl.uv[~drop]
        pl.tags = [t for t, x in zip(pl.tags, drop, strict=True) if not x]
