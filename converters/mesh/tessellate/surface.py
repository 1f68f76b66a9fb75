"""One ``surf`` to triangles: techniques, the technique's grid, the constraint polylines,
special points, the interior grid, constrained triangulation and refinement.

``cparma`` on an untrimmed surface without special curves or points is a structured
grid; everything else is a constrained Delaunay triangulation in (u, v) with the trim,
hole and special-curve polylines as constraint segments, special points as vertices,
and the grid or quadtree of the technique inside; ``cparmb``, ``cspace`` and ``curv``
then refine it until their criterion holds on every edge that is not a constraint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    MissingExtraError,
    Report,
    make_error,
)
from wfbridge.freeform.tensor import SurfaceEvaluator
from wfbridge.geometry import numpy_quiet, points_near_segments
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .boundary import Polyline, insert_forced, loop_polyline, range_polyline
from .cdt import cdt, dedupe_points, unique_sorted
from .grids import Region, cparma_lines, crossing, in_domain, leaf_graph, quadtree, structured
from .job import SurfaceJob
from .jumps import cross_jump_lines, surface_jumps
from .refine import finish, jump_sides, refine_points
from .results import SurfaceMesh
from .sampling import element_location, geometry_or_fail
from .seamloops import SeamLoop, loop_shape
from .splits import split_locally
from .techniques import cap_surface_techniques, parse_technique, surface_techniques

Forced = Sequence[tuple[np.ndarray, object]]

#: ``curv`` refinement points are put in where they are while they are at most this share
#: of the triangles (more: the triangulation is made again, Delaunay, which also moves
#: the edges that a few splits in place would not)
LOCAL_SHARE = 0.02


def _fail(job_or_loc, message: str, code: Code = Code.MESH_TESSELLATION_FAILED
          ) -> ConversionError:
    loc = job_or_loc.location if isinstance(job_or_loc, SurfaceJob) else job_or_loc
    err = make_error(code, message, loc, cls=ConversionError)
    assert isinstance(err, ConversionError)
    return err


def _techniques_for(surface, loc: Location, stech, ctech, default_stech, default_ctech,
                    report: Report | None, tol: Tolerance, limits: Limits,
                    budget=None, budget_field: str | None = None) -> SurfaceJob:
    """The job of one surface: its geometry and its (capped) techniques.

    Raises:
        ConversionError: the surface cannot be evaluated, has a pole, an invalid
            technique in its file or an empty range (MESH_TESSELLATION_FAILED).
    """
    geom = geometry_or_fail(surface, loc)
    w = getattr(geom, "weights", None)
    if w is not None and len(np.ravel(w)):
        w = np.asarray(w, dtype=np.float64)
        if not (np.all(w > 0) or np.all(w < 0)):
            # the denominator reaches 0 on the surface: a pole, no finite tessellation
            raise _fail(loc, "rational weights are 0 or of mixed sign (the surface has a "
                        "pole); not tessellated")
    try:
        stech_t, ctech_t, explicit = surface_techniques(surface, geom, stech, ctech,
                                                        default_stech, default_ctech, tol)
    except ValueError as exc:       # a technique of the file
        raise _fail(loc, f"invalid technique: {exc}") from exc
    if budget_field is None or budget is None:
        stech_t, ctech_t = cap_surface_techniques(stech_t, ctech_t, geom, report, loc,
                                                  explicit, limits)
    else:
        # the file's own excess is reported against the per-surface caps, then the
        # document's share, when it cuts further, with the budget field to raise
        base = cap_surface_techniques(stech_t, ctech_t, geom, report, loc, explicit,
                                      budget.limits)
        stech_t, ctech_t = cap_surface_techniques(stech_t, ctech_t, geom, None, loc,
                                                  explicit, limits)
        if (stech_t, ctech_t) != base and report is not None:
            report.warning(Code.MESH_BUDGET_EXCEEDED,
                           f"this surface's share of the document's budget "
                           f"(Limits.{budget_field}) is {limits.max_surface_points:,} "
                           f"points: stech {' '.join(f'{x:g}' for x in base[0][1:])} cut "
                           f"to {' '.join(f'{x:g}' for x in stech_t[1:])}", loc)
    s0, s1, t0, t1 = geom.range
    if not (s1 > s0 and t1 > t0):
        raise _fail(loc, f"empty range {geom.range}")
    job = SurfaceJob(surface, surface.doc, geom, loc, stech_t, ctech_t, explicit, report,
                     tol, limits, budget=budget, evaluator=SurfaceEvaluator(geom, limits))
    job.jumps = surface_jumps(geom, job.evaluator, tol)
    ub, vb = (np.asarray(b, dtype=np.float64) for b in geom.patches)
    if stech_t[0] == "cparmb":
        n = max(1.0, stech_t[1] * max(geom.degrees))
        job.uv_scale = (float(np.min(np.diff(ub))) / n, float(np.min(np.diff(vb))) / n)
    elif stech_t[0] == "cspace":
        job.extra_len = stech_t[1]
    return job


@dataclass
class _Grid:
    """The technique's grid: lines (cparma, cparmb) or quadtree leaves (cspace, curv)."""

    ulines: np.ndarray | None = None
    vlines: np.ndarray | None = None
    leaves: np.ndarray | None = None

    def cells(self) -> np.ndarray:
        """The leaves, or the cells of the lines."""
        if self.leaves is not None:
            return self.leaves
        assert self.ulines is not None and self.vlines is not None
        u0, v0 = np.meshgrid(self.ulines[:-1], self.vlines[:-1], indexing="ij")
        u1, v1 = np.meshgrid(self.ulines[1:], self.vlines[1:], indexing="ij")
        return np.stack([u0.ravel(), u1.ravel(), v0.ravel(), v1.ravel()], axis=1)


def _technique_grid(job: SurfaceJob) -> _Grid:
    """The lines of ``cparma`` (every grid line) and ``cparmb`` (the patches)."""
    ub, vb = (np.asarray(b, dtype=np.float64) for b in job.geom.patches)
    du, dv = job.geom.degrees
    if job.stech[0] == "cparma":
        return _Grid(cparma_lines(ub, job.stech[1], du, job.limits),
                     cparma_lines(vb, job.stech[2], dv, job.limits))
    if job.stech[0] == "cparmb":
        return _Grid(ub, vb)
    return _Grid()


def _boundary_polylines(job: SurfaceJob, grid: _Grid, regions, forced: Forced
                        ) -> tuple[list[Polyline], list[Region]]:
    """The constraint polylines (the range loop first when a region needs it or a loop
    crosses the seam) and the regions (outer loop and holes, in (u, v)) that decide
    which triangles are kept; sets ``grid.leaves`` for the adaptive techniques."""
    geom = job.geom
    s0, s1, t0, t1 = geom.range
    need_range = any(o is None for o, _ in regions)

    def constraint_uv(got) -> np.ndarray:
        return np.concatenate([c.uv for c in got.chains]) if isinstance(got, SeamLoop) \
            else got.uv

    if job.stech[0] in ("cspace", "curv"):
        bbox = None
        if not need_range:
            # refine only where the trims are
            allp = np.concatenate([constraint_uv(loop_shape(job, o, quiet=True))
                                   for o, _ in regions])
            bbox = (allp[:, 0].min(), allp[:, 0].max(), allp[:, 1].min(), allp[:, 1].max())
        ub, vb = (np.asarray(b, dtype=np.float64) for b in geom.patches)
        leaves = grid.leaves = quadtree(job, ub, vb, bbox)
        border = (
            np.unique(leaves[leaves[:, 2] == t0][:, :2].ravel()),
            np.unique(leaves[leaves[:, 1] == s1][:, 2:].ravel()),
            np.unique(leaves[leaves[:, 3] == t1][:, :2].ravel()),
            np.unique(leaves[leaves[:, 0] == s0][:, 2:].ravel()),
        )
    else:
        assert grid.ulines is not None and grid.vlines is not None
        border = (grid.ulines, grid.vlines, grid.ulines, grid.vlines)
    polys: list[Polyline] = []
    region_loops: list[Region] = []
    loop_polys: list[Polyline] = []
    seam_ends: tuple[list[float], ...] = ([], [], [], [])

    def add(loop) -> np.ndarray:
        got = loop_shape(job, loop)
        if isinstance(got, SeamLoop):
            loop_polys.extend(got.chains)
            for side, vals in zip(seam_ends, got.ends, strict=True):
                side.extend(vals)
            return got.region
        loop_polys.append(got)
        return got.uv

    outers = [(None if o is None else add(o), [add(h) for h in hs]) for o, hs in regions]
    if need_range or any(seam_ends):
        b = [np.concatenate([np.asarray(x, dtype=np.float64), e])
             for x, e in zip(border, seam_ends, strict=True)]
        for lo, hi in ((0, 2), (1, 3)):  # both sides of a seam get the same points
            if seam_ends[lo] or seam_ends[hi]:
                b[lo] = b[hi] = np.unique(np.concatenate([b[lo], b[hi]]))
        polys.append(range_polyline(job, tuple(b)))
    for o, hs in outers:
        region_loops.append((polys[0].uv if o is None else o, hs))
    polys += loop_polys
    for sc in job.surface.special_curves:
        polys.append(loop_polyline(job, sc))
    polys += _jump_polylines(job, grid, cross_jump_lines(polys, *job.jumps))
    if forced:
        insert_forced(job, polys, list(forced))
    if job.capped:
        job.warn(Code.MESH_TESSELLATION_FAILED, "curve sampling stopped at the point limit")
    return polys, region_loops


def _jump_polylines(job: SurfaceJob, grid: _Grid, crossings) -> list[Polyline]:
    """The jump lines as open constraint polylines through the grid's points on them
    (``cparmb``: pieces no longer than its parameter length) and the ``crossings`` of
    the other constraints (per u jump, per v jump), so that no triangle crosses a
    jump."""
    ju, jv = job.jumps
    if len(ju) == 0 and len(jv) == 0:
        return []
    s0, s1, t0, t1 = job.geom.range
    out = []
    for jumps, is_u in ((ju, True), (jv, False)):
        lo, hi = (t0, t1) if is_u else (s0, s1)
        for j, cross in zip(jumps, crossings[0 if is_u else 1], strict=True):
            if grid.leaves is not None:
                lv = grid.leaves
                a, b = (lv[:, 0], lv[:, 1]) if is_u else (lv[:, 2], lv[:, 3])
                on = lv[(a == j) | (b == j)]
                ts = np.concatenate([on[:, 2], on[:, 3]] if is_u else [on[:, 0], on[:, 1]])
            elif grid.ulines is not None and grid.vlines is not None:
                ts = grid.vlines if is_u else grid.ulines
            else:
                step = job.uv_scale[1 if is_u else 0] if job.uv_scale else hi - lo
                ts = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / step)) + 1))
            ts = np.unique(np.concatenate([[lo, hi], ts, cross]))
            ts = ts[(ts >= lo) & (ts <= hi)]
            fixed = np.full_like(ts, j)
            uv = np.stack([fixed, ts] if is_u else [ts, fixed], axis=1)
            out.append(Polyline(uv, False, "jump", [None] * len(uv)))
    return out


def _special_points(job: SurfaceJob, region_loops: list[Region]) -> np.ndarray:
    """The (u, v) of the surface's special points inside the trimmed surface."""
    sp_refs = job.surface.special_points
    if not len(sp_refs):
        return np.zeros((0, 2))
    sp_uv = np.asarray(job.doc.vp[sp_refs, :2], dtype=np.float64)
    ok = in_domain(sp_uv, region_loops, job.limits)
    if not ok.all():
        job.warn(Code.MESH_TRIM_FAILED, f"{int((~ok).sum())} special point(s) outside the "
                 "trimmed surface were left out")
    return sp_uv[ok]


def _constraint_segments(polys: list[Polyline]) -> tuple[np.ndarray, np.ndarray, list]:
    """All polyline points, their segments (closed loops wrap) and their seam tags."""
    bpts, bsegs, btags = [], [], []
    off = 0
    for pl in polys:
        k = len(pl.uv)
        if k == 0:
            continue
        bpts.append(pl.uv)
        btags.extend(pl.tags)
        idx = np.arange(k) + off
        if pl.closed:
            bsegs.append(np.stack([idx, np.roll(idx, -1)], 1))
        elif k > 1:
            bsegs.append(np.stack([idx[:-1], idx[1:]], 1))
        off += k
    bpts_a = np.concatenate(bpts) if bpts else np.zeros((0, 2))
    bsegs_a = np.concatenate(bsegs) if bsegs else np.zeros((0, 2), dtype=np.int64)
    return bpts_a, bsegs_a, btags


def _interior_grid(job: SurfaceJob, grid: _Grid, region_loops: list[Region],
                   bpts: np.ndarray, bsegs: np.ndarray, sp_uv: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Grid points and grid segments inside the domain, off the range border, not too
    near a constraint or special point, and not crossing a constraint."""
    if job.stech[0] not in ("cparma", "cspace", "curv"):
        return np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64)
    s0, s1, t0, t1 = job.geom.range
    gpts, gsegs, gscale = leaf_graph(grid.cells())
    inside = in_domain(gpts, region_loops, job.limits)
    # not on the range border (the range polyline has those points)
    eps_u = job.tol.sample_merge * max(1.0, abs(s0), abs(s1))
    eps_v = job.tol.sample_merge * max(1.0, abs(t0), abs(t1))
    border = ((np.abs(gpts[:, 0] - s0) <= eps_u) | (np.abs(gpts[:, 0] - s1) <= eps_u)
              | (np.abs(gpts[:, 1] - t0) <= eps_v) | (np.abs(gpts[:, 1] - t1) <= eps_v))
    keep = inside & ~border
    cand = np.nonzero(keep)[0]
    if len(cand) and (len(bsegs) or len(sp_uv)):
        a = np.concatenate([bpts[bsegs[:, 0]], sp_uv])
        b = np.concatenate([bpts[bsegs[:, 1]], sp_uv])
        near = points_near_segments(gpts[cand], gscale[cand], a, b, job.tol.grid_gap,
                                    budget=job.limits.pair_budget // 2)
        keep[cand[near]] = False
    newidx = np.full(len(gpts), -1, dtype=np.int64)
    newidx[keep] = np.arange(int(keep.sum()))
    if len(gsegs):
        m = keep[gsegs[:, 0]] & keep[gsegs[:, 1]]
        gsegs = gsegs[m]
        if len(gsegs) and len(bsegs):
            gsegs = gsegs[~crossing(gpts, gsegs, bpts[bsegs[:, 0]], bpts[bsegs[:, 1]])]
        gsegs = newidx[gsegs]
    return gpts[keep], gsegs


def _metric_scale(job: SurfaceJob, uv: np.ndarray) -> np.ndarray:
    """(su, sv) / max: the surface's mean speeds |S_u| and |S_v| at the points, so that
    the Delaunay triangulation is made in (su u, sv v), closer to the 3D lengths than
    (u, v) (a cylinder's u runs around it, its v along it); (1, 1) where a speed is
    not finite or positive."""
    if len(uv) == 0:
        return np.ones(2)
    step = max(1, len(uv) // 256)
    with np.errstate(all="ignore"):
        _, su, sv = job.geom.derivatives(uv[::step, 0], uv[::step, 1])
        speed = np.array([np.mean(np.linalg.norm(su, axis=1)),
                          np.mean(np.linalg.norm(sv, axis=1))])
    if not np.all(np.isfinite(speed)) or not np.all(speed > 0):
        return np.ones(2)
    return speed / speed.max()


def _triangulate_and_refine(job: SurfaceJob, upts: np.ndarray, segs: np.ndarray,
                            region_loops: list[Region]) -> tuple[np.ndarray, np.ndarray]:
    """Constrained triangulation of the points, triangles kept by region, refined by
    Steiner points until the technique holds (or a budget is spent)."""
    limits = job.limits
    steiner = np.zeros((0, 2))
    vv = upts
    tris = np.zeros((0, 3), dtype=np.int64)
    metric = _metric_scale(job, upts)
    # curv without jump lines: after the first triangulation the points go in where they
    # are (their edges halved, their triangles cut in three), and only the triangles that
    # changed are checked again
    local = job.stech[0] == "curv" and not len(job.jumps[0]) and not len(job.jumps[1])
    check = None
    fresh = False
    osegs = np.zeros((0, 2), dtype=np.int64)
    for _pass in range(limits.max_refine_passes + 1):
        job.check_time()
        if check is None:
            verts = np.concatenate([upts, steiner])
            try:
                vv, tris, osegs = cdt(verts * metric, segs, tol=job.tol,
                                      location=job.location)
            except (ConversionError, MissingExtraError):
                raise
            except Exception as exc:  # CDT failures (RuntimeError from the C++ side)
                raise _fail(job, f"triangulation failed: {exc}") from exc
            vv = np.concatenate([verts, vv[len(verts):] / metric])
            if len(tris) == 0:
                break
            cen = vv[tris].mean(axis=1)
            tris = tris[in_domain(cen, region_loops, limits)]
            if job.stech[0] == "cparma" or len(tris) == 0:
                break
            check = np.arange(len(tris))
            fresh = True
        where: list = [np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)]
        if fresh:
            # the whole triangulation, its diagonals flipped first
            add, tris = refine_points(job, vv, tris, osegs, where, flip=True)
            fresh = False
        else:
            add, _ = refine_points(job, vv, tris[check], osegs, where)
        if len(add) == 0:
            break
        if len(vv) + len(add) > limits.max_surface_points:
            job.stopped("refinement stopped at the size limit", "max_surface_points")
            break
        if local and len(add) <= LOCAL_SHARE * len(tris):
            e_pts, t_pts = where[0], check[where[1]]
            cen = vv[tris[t_pts]].mean(axis=1)
            tris, ins_e, ins_c, check = split_locally(tris, len(vv), e_pts, t_pts)
            mids = 0.5 * (vv[e_pts[ins_e, 0]] + vv[e_pts[ins_e, 1]])
            vv = np.concatenate([vv, mids, cen[ins_c]])
            continue
        # points CDT added (segment intersections) become explicit Steiner points
        steiner = np.concatenate([vv[len(upts):], add])
        check = None
    else:
        job.stopped("refinement stopped after the maximum number of passes",
                    "max_refine_passes")
    return vv, tris


def surface_mesh(surface, location: Location, *, stech=None, ctech=None, default_stech=None,
                 default_ctech=None, forced: Forced = (), report: Report | None = None,
                 tol: Tolerance = DEFAULT, limits: Limits = DEFAULT_LIMITS, budget=None,
                 budget_field: str | None = None) -> SurfaceMesh:
    """:func:`tessellate_surface` with the surface's location given (``element`` named);
    ``budget`` the document's :class:`~.budget.Budget` (deadline), ``budget_field`` the
    document field that lowered ``limits`` to this surface's share (for the warning)."""
    job = _techniques_for(surface, location, stech, ctech, default_stech, default_ctech,
                          report, tol, limits, budget, budget_field)
    regions = surface.regions()
    trimmed = any(o is not None or h for o, h in regions)
    grid = _technique_grid(job)
    if (job.stech[0] == "cparma" and not trimmed and not surface.special_curves
            and len(surface.special_points) == 0 and not forced and not job.explicit_ctech):
        assert grid.ulines is not None and grid.vlines is not None
        if len(grid.ulines) * len(grid.vlines) > limits.max_surface_points:
            raise _fail(job, f"{len(grid.ulines) * len(grid.vlines):,} grid points exceed "
                        f"Limits.max_surface_points = {limits.max_surface_points:,}")
        uv, tris = structured(grid.ulines, grid.vlines)
        return _finish_with_jumps(job, uv, tris, True, {}, [], [])
    polys, region_loops = _boundary_polylines(job, grid, regions, forced)
    sp_uv = _special_points(job, region_loops)
    bpts, bsegs, btags = _constraint_segments(polys)
    job.check_time()
    gpts, gsegs = _interior_grid(job, grid, region_loops, bpts, bsegs, sp_uv)
    s0, s1, t0, t1 = job.geom.range
    n_b = len(bpts)
    allpts = np.concatenate([bpts, sp_uv, gpts])
    segs = np.concatenate([bsegs, gsegs + n_b + len(sp_uv)]) if len(gsegs) else bsegs
    upts, inv = dedupe_points(allpts, max(s1 - s0, t1 - t0), tol)
    segs = inv[segs] if len(segs) else segs
    if len(segs):
        segs = segs[segs[:, 0] != segs[:, 1]]
        segs = np.sort(segs, axis=1)
        m = np.int64(len(upts))
        keys = unique_sorted(segs[:, 0] * m + segs[:, 1])
        segs = np.stack([keys // m, keys % m], axis=1)
    tags = {tg: int(inv[i]) for i, tg in enumerate(btags) if tg is not None}
    vv, tris = _triangulate_and_refine(job, upts, segs, region_loops)
    if len(tris) == 0:
        raise _fail(job, "the trimmed region is empty",
                    Code.MESH_TRIM_FAILED if trimmed else Code.MESH_TESSELLATION_FAILED)
    return _finish_with_jumps(job, vv, tris, False, tags, [p.uv for p in polys],
                              [p.kind for p in polys])


def _finish_with_jumps(job: SurfaceJob, uv, tris, structured_: bool, tags: dict,
                       boundary: list, kinds: list) -> SurfaceMesh:
    """:func:`~.refine.finish` after the vertices on jump lines got one copy per side
    (each evaluated with its own one-sided limit)."""
    uv, tris, _, (left_u, left_v) = jump_sides(job, uv, tris)
    return finish(job, uv, tris, structured_, tags, boundary, kinds, left_u, left_v)


@numpy_quiet
def tessellate_surface(
    surface,
    *,
    stech=None,
    ctech=None,
    default_stech=None,
    default_ctech=None,
    forced: Forced = (),
    report: Report | None = None,
    tol: Tolerance = DEFAULT,
    limits: Limits = DEFAULT_LIMITS,
) -> SurfaceMesh:
    """Triangulate one ``surf`` with its approximation technique.

    Args:
        surface: a :class:`wfbridge.Surface` that belongs to a document.
        stech, ctech: override the technique in force (string or tuple, see
            :func:`parse_technique`).
        default_stech, default_ctech: used when no technique is in force; by default
            ``curv`` with maxdist = ``tol.default_chord`` (1e-3) x the control points'
            bounding-box diagonal and maxangle ``tol.default_angle`` (10 degrees), and a
            ctech that follows the stech.
        forced: (uv, tag) seam points that must be boundary vertices (``con``).
        report: collects warnings.
        tol, limits: the tolerances and budgets (mesh sections).

    Returns:
        SurfaceMesh.

    Raises:
        ValueError: an override or default technique is not valid.
        ConversionError: the surface cannot be evaluated or triangulated (MESH_* code,
            located at the surface, ``element="surf N"``).
        MissingExtraError: ``pythoncdt`` is not installed.
    """
    for value, kind in ((stech, "stech"), (default_stech, "stech"), (ctech, "ctech"),
                        (default_ctech, "ctech")):
        parse_technique(value, kind)
    return surface_mesh(surface, element_location(surface), stech=stech, ctech=ctech,
                        default_stech=default_stech, default_ctech=default_ctech,
                        forced=forced, report=report, tol=tol, limits=limits)
