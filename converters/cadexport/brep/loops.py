"""Trim loops to wires: validated, split and oriented pieces of curv2, and the edges with
p-curves on the surface that they become."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import ocp
from wfbridge.diagnostics import Code, ConversionError, FreeformError

from .compose import compose, surface_patches
from .context import BuildContext, LoopError, SurfaceGeom, TrimPiece, take_made
from .kernel import bspline_curve, curve_to_occ, is_kernel_error, plain, xyz
from .reparam import (
    corner_params,
    normalise_end_weights,
    refine_knots,
    restrict_curve,
    restrict_many,
)
from .samples import sample_many

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Loop

__all__ = ["exact_curve3d", "exact_degree", "loop_pieces", "loop_wire", "piece_edge",
           "pieces_wire", "prepare_normal", "prepare_pieces", "prepare_pieces_many",
           "restrict_ahead"]


def _split_pieces(ctx: BuildContext, index: int, loop: Loop) -> list[TrimPiece]:
    """The loop's pieces clamped to their curves' ranges and split at special points,
    ``con`` ends and C0 corners (knots of multiplicity >= degree); empty pieces are
    skipped with a warning (given every time the loop is asked for, as it is computed or
    taken from what :func:`prepare_pieces` computed ahead)."""
    hit = ctx.split_cache.get((index, id(loop)))
    warnings: list[str] = []
    try:
        if hit is not None:
            warnings = hit[1]
            return list(hit[0])
        return _compute_pieces(ctx, index, loop, warnings)
    finally:
        for message in warnings:
            ctx.report.warning(Code.BREP_TRIM_FAILED, message, loop.location)


def prepare_pieces(ctx: BuildContext, index: int, loop: Loop) -> list[TrimPiece] | None:
    """:func:`_split_pieces` ahead of the build, kept for it (its warnings are given when
    the build asks); None, nothing kept, when the loop has a problem (the build finds
    and reports it again)."""
    return prepare_pieces_many(ctx, [(index, loop)])[0]


def prepare_pieces_many(ctx: BuildContext, loops: list[tuple[int, Loop]]
                        ) -> list[list[TrimPiece] | None]:
    """:func:`prepare_pieces` of every (surface, loop), the samples of all their pieces
    evaluated together (:func:`.samples.sample_many`: the same points)."""
    planned: list[tuple[list[_Plan], list[str]] | None] = []
    for index, loop in loops:
        warnings: list[str] = []
        try:
            planned.append((_plan_pieces(ctx, index, loop, warnings), warnings))
        except (LoopError, ConversionError, FreeformError):
            planned.append(None)
    fewest = ctx.limits.brep_piece_samples
    plans = [pl for got in planned if got is not None for pl in got[0]]
    try:
        sampled = sample_many([(pl.nc, pl.ends, pl.written) for pl in plans], fewest)
    except NUMERIC_ERRORS:             # one loop piece at a time, as the build would
        sampled = None
    out: list[list[TrimPiece] | None] = []
    at = 0
    for (index, loop), got in zip(loops, planned, strict=True):
        if got is None:
            out.append(None)
            continue
        mine, warnings = got
        try:
            pieces = _pieces_of(ctx, mine, sampled[at:at + len(mine)] if sampled is not None
                                else _sampled(ctx, mine))
        except (LoopError, ConversionError, FreeformError):
            out.append(None)
            continue
        finally:
            at += len(mine)
        ctx.split_cache[(index, id(loop))] = (pieces, warnings)
        out.append(pieces)
    return out


@dataclass
class _Plan:
    """One loop piece, validated: its curv2, the (a, b) of its sub-pieces and the
    parameters as written (for ``ctx.ends_cache``; empty when not finite)."""

    curve: int
    nc: Any
    ends: list[tuple[float, float]]
    written: tuple[float, ...]


def _compute_pieces(ctx: BuildContext, index: int, loop: Loop, warnings: list[str]
                    ) -> list[TrimPiece]:
    plans = _plan_pieces(ctx, index, loop, warnings)
    return _pieces_of(ctx, plans, _sampled(ctx, plans))


def _sampled(ctx: BuildContext, plans: list[_Plan]) -> list[tuple[list[np.ndarray], np.ndarray]]:
    """The samples of each planned loop piece, one at a time."""
    fewest = ctx.limits.brep_piece_samples
    return [sample_many([(pl.nc, pl.ends, pl.written)], fewest)[0] for pl in plans]


def _pieces_of(ctx: BuildContext, plans: list[_Plan],
               sampled: list[tuple[list[np.ndarray], np.ndarray]]) -> list[TrimPiece]:
    """The pieces of planned loop pieces from their samples; the ends as written kept."""
    pieces: list[TrimPiece] = []
    for pl, (uvs, at_ends) in zip(plans, sampled, strict=True):
        if pl.written:
            ctx.ends_cache[(pl.curve, pl.written[0], pl.written[1])] = at_ends
        for (c0, c1), uv in zip(pl.ends, uvs, strict=True):
            pieces.append(TrimPiece(pl.curve, c0, c1, pl.nc, uv))
    return pieces


def _plan_pieces(ctx: BuildContext, index: int, loop: Loop, warnings: list[str]
                 ) -> list[_Plan]:
    """The loop's pieces clamped to their curves' ranges and cut (see
    :func:`_split_pieces`), before sampling; raises LoopError."""
    tol = ctx.tol
    plans: list[_Plan] = []
    for p in loop.pieces:
        nc, _ = ctx.curve2d(p.curve)
        lo, hi = nc.range
        span = max(abs(hi - lo), tol.brep_tiny)
        eps = tol.brep_parameter * max(1.0, abs(lo), abs(hi))
        a, b = float(p.u0), float(p.u1)
        if min(a, b) < lo - eps or max(a, b) > hi + eps:
            raise LoopError(
                f"piece {a:g} {b:g} of curv2 {p.curve + 1} leaves the curve's range "
                f"{lo:g}..{hi:g}")
        a = min(max(a, lo), hi)
        b = min(max(b, lo), hi)
        if abs(b - a) <= eps:
            warnings.append(f"empty piece {p.u0:g} {p.u1:g} of curv2 {p.curve + 1} skipped")
            continue
        corners = ctx.corner_cache.get(p.curve)
        if corners is None:
            corners = ctx.corner_cache[p.curve] = corner_params(nc, tol, every_c0=True)
        splits = (ctx.curve2d_special_params(p.curve) + ctx.con_splits.get((index, p.curve), [])
                  + corners)
        margin = tol.brep_parameter * span
        inner = sorted({s for s in splits if min(a, b) + margin < s < max(a, b) - margin},
                       reverse=a > b)
        cuts = [a, *inner, b]
        # the piece's ends as written too, for .seam (the same evaluation, point by point)
        written = (float(p.u0), float(p.u1))
        plans.append(_Plan(p.curve, nc, list(zip(cuts[:-1], cuts[1:], strict=False)),
                           written if all(map(math.isfinite, written)) else ()))
    return plans


def loop_pieces(ctx: BuildContext, index: int, rec: SurfaceGeom, loop: Loop,
                hole: bool | None) -> list[TrimPiece]:
    """Validated pieces of a loop, split at special points, oriented as wanted.

    hole: False for an outer loop (made CCW), True for a hole (made CW), None for
    a special curve (kept as written, need not be closed).
    """
    pieces = _split_pieces(ctx, index, loop)
    if not pieces:
        raise LoopError(f"{loop.kind} loop has no usable pieces")
    s0, s1, t0, t1 = rec.ns.range
    diag = math.hypot(s1 - s0, t1 - t0)
    close_tol = ctx.tol.closure * max(diag, ctx.tol.brep_tiny)
    closed = hole is not None
    n = len(pieces)
    m = n if closed else n - 1
    if m:                              # every junction's gap at once (np.hypot: the same)
        d = (np.array([p.uv[-1] for p in pieces[:m]])
             - np.array([pieces[(i + 1) % n].uv[0] for i in range(m)]))
        gaps = np.hypot(d[:, 0], d[:, 1])
        for i in np.flatnonzero(gaps > close_tol)[:1].tolist():
            gap = float(gaps[i])
            where = ("between its last and first piece" if i == n - 1 else
                     f"after piece {i + 1}")
            raise LoopError(f"{loop.kind} loop is open: gap {gap:.3g} {where} "
                            f"(tolerance {close_tol:.3g})")
    allp = np.concatenate([p.uv for p in pieces])
    out = ((allp[:, 0] < s0 - close_tol) | (allp[:, 0] > s1 + close_tol)
           | (allp[:, 1] < t0 - close_tol) | (allp[:, 1] > t1 + close_tol))
    if np.any(out):
        u, v = allp[np.argmax(out)]
        raise LoopError(f"{loop.kind} loop leaves the surface range {s0:g}..{s1:g}, "
                        f"{t0:g}..{t1:g} (at u={u:.6g} v={v:.6g})")
    if closed:
        area = _signed_area(np.concatenate([p.uv[:-1] for p in pieces]))
        if abs(area) <= ctx.tol.brep_loop_area * diag * diag:
            raise LoopError(f"{loop.kind} loop encloses no area")
        want_ccw = not hole
        if (area > 0) != want_ccw:
            pieces = [TrimPiece(p.curve, p.b, p.a, p.nc, p.uv[::-1]) for p in reversed(pieces)]
    return pieces


def _signed_area(uv: np.ndarray) -> float:
    """``wfbridge.geometry.signed_area`` (the same products, summed the same way) with the
    shifted coordinates made by slicing, not ``np.roll``."""
    x, y = uv[:, 0], uv[:, 1]
    return 0.5 * float(np.sum(x * np.concatenate([y[1:], y[:1]])
                              - np.concatenate([x[1:], x[:1]]) * y))


def loop_wire(ctx: BuildContext, index: int, rec: SurfaceGeom, loop: Loop, hole: bool) -> Any:
    """The wire of a trim (``hole`` False) or hole loop; LoopError names the loop."""
    try:
        pieces = loop_pieces(ctx, index, rec, loop, hole)
        return pieces_wire(ctx, rec, pieces, closed=True)
    except LoopError as exc:
        exc.location = loop.location
        raise
    except ConversionError as exc:
        err = LoopError(plain(exc))
        err.location = loop.location
        raise err from exc


def _surface_ends(rec: SurfaceGeom, pieces: list[TrimPiece]) -> np.ndarray:
    """The surface points (n, 3, 3) at the first, middle and last (u, v) of each piece."""
    uv = np.concatenate([p.uv[[0, len(p.uv) // 2, -1]] for p in pieces]).tolist()
    value = rec.geom.Value
    return np.array([xyz(value(a, b)) for a, b in uv]).reshape(len(pieces), 3, 3)


def _junction_vertices(ctx: BuildContext, rec: SurfaceGeom, pieces: list[TrimPiece],
                       closed: bool, ends: np.ndarray | None = None) -> list[Any]:
    """One vertex per junction (end of piece j-1 and start of piece j), at the mean of
    the surface points, its tolerance covering both. ``ends``: the pieces'
    :func:`_surface_ends`, when known (the same points, not evaluated again)."""
    k = ocp()
    b = k.BRep_Builder()
    n = len(pieces)
    if ends is None:
        ends = _surface_ends(rec, pieces)
    conf = ctx.tol.confusion
    if closed:                         # every junction at once: two points each
        prev = np.concatenate([ends[-1:, 2], ends[:-1, 2]])       # piece j - 1's end
        p3 = np.stack([prev, ends[:, 0]], axis=1)                 # (n, 2, 3)
        mids = p3.mean(axis=1)
        spreads = np.max(np.linalg.norm(p3 - mids[:, None], axis=2), axis=1).tolist()
        junctions = list(zip(mids.tolist(), spreads, strict=True))
    else:
        junctions = []
        for j in range(n + 1):
            p3 = np.array(([ends[j - 1, 2]] if j > 0 else []) + ([ends[j, 0]] if j < n else []))
            mid = p3.mean(axis=0)
            spread = float(np.max(np.linalg.norm(p3 - mid, axis=1))) if len(p3) > 1 else 0.0
            junctions.append((mid.tolist(), spread))
    verts = []
    for mid, spread in junctions:
        v = k.TopoDS_Vertex()
        b.MakeVertex(v, k.gp_Pnt(*mid), max(conf, 1.01 * spread + conf))
        verts.append(v)
    return verts


def pieces_wire(ctx: BuildContext, rec: SurfaceGeom, pieces: list[TrimPiece], closed: bool,
                orientation: Any = None) -> Any:
    """A wire of edges with p-curves on ``rec.geom``; vertices shared at junctions."""
    k = ocp()
    b = k.BRep_Builder()
    # the surface at each piece's ends and middle, once: for the junction vertices and
    # for which pieces are collapsed (:func:`_collapsed_all`)
    ends = _surface_ends(rec, pieces)
    near = np.max(np.linalg.norm(ends - ends[:, :1], axis=2), axis=1) <= ctx.tol.confusion
    collapsed = [bool(c) and _collapsed(ctx, rec, p.uv)
                 for p, c in zip(pieces, near, strict=True)]
    verts = _junction_vertices(ctx, rec, pieces, closed, ends)
    # a piece along a pole (a collapsed row of control points) starts and ends at one
    # vertex: its edge is degenerate
    for i in range(len(pieces)):
        if len(pieces) > 1 and collapsed[i]:
            verts[(i + 1) % len(verts)] = verts[i]
    wire = k.TopoDS_Wire()
    b.MakeWire(wire)
    for i, p in enumerate(pieces):
        edge = piece_edge(ctx, rec, p, verts[i], verts[(i + 1) % len(verts)],
                          collapsed=collapsed[i])
        if orientation is not None:
            edge = edge.Oriented(orientation)
        b.Add(wire, edge)
    if closed:
        wire.Closed(True)
    return wire


def piece_edge(ctx: BuildContext, rec: SurfaceGeom, p: TrimPiece, v_start: Any,
               v_end: Any, *, collapsed: bool | None = None) -> Any:
    """The edge of one piece, its p-curve the curv2 restricted to the piece (rational:
    with end weights 1, see :mod:`.reparam`; the ends keep their parameters), refined by
    ``limits.brep_pcurve_refine`` exact knot insertions per span. ``collapsed``: the
    piece's :func:`_collapsed_all`, when known."""
    k = ocp()
    if collapsed is None:
        collapsed = _collapsed_all(ctx, rec, p.uv)
    lo, hi = min(p.a, p.b), max(p.a, p.b)
    _, full = ctx.curve2d(p.curve)
    try:
        normal = ctx.normal_cache.get((p.curve, lo, hi))
        if normal is None:
            nc, whole = _piece_nurbs(ctx, p, lo, hi)
            normal = normalise_end_weights(nc, ctx.tol)
        else:
            whole = piece_is_whole(ctx, p, lo, hi)
            nc = p.nc if whole else None
        refine = ctx.limits.brep_pcurve_refine
        if whole and normal is nc:     # the curv2's own curve (a copy when refined)
            pc = full.Copy() if refine else full
        else:
            pc = take_made(ctx.pcurves_made, (p.curve, lo, hi))   # made ahead (batch.py)
            if pc is None:
                pc = curve_to_occ(normal, ctx.tol, dim=2)
    except FreeformError as exc:
        raise LoopError(f"piece {p.a:g} {p.b:g} of curv2 {p.curve + 1}: {exc}") from exc
    refine_knots(pc, refine, ctx.tol)
    forward = p.a < p.b
    v1, v2 = (v_start, v_end) if forward else (v_end, v_start)
    if v1.IsSame(v2) and collapsed:
        return _degenerate_edge(ctx, rec, pc, v1, lo, hi, forward)
    me = k.BRepBuilderAPI_MakeEdge(pc, rec.geom, v1, v2, lo, hi)
    if not me.IsDone():
        raise LoopError(f"piece {p.a:g} {p.b:g} of curv2 {p.curve + 1}: edge not built "
                        f"({me.Error().name})")
    edge = me.Edge()
    # degenerate piece (collapsed surface side): no 3D extent
    if collapsed:
        k.BRep_Builder().Degenerated(edge, True)
    else:
        exact_curve3d(ctx, rec, normal, lo, hi, edge)
    return edge if forward else edge.Reversed()


def _piece_nurbs(ctx: BuildContext, p: TrimPiece, lo: float, hi: float) -> tuple[Any, bool]:
    """(the curv2 restricted to [lo, hi], whether that is all of it)."""
    whole = piece_is_whole(ctx, p, lo, hi)
    return (p.nc if whole else restrict_curve(p.nc, lo, hi, ctx.tol)), whole


def piece_is_whole(ctx: BuildContext, p: TrimPiece, lo: float, hi: float) -> bool:
    c_lo, c_hi = p.nc.range
    eps = ctx.tol.brep_parameter_exact * max(1.0, abs(c_lo), abs(c_hi))
    return abs(lo - c_lo) <= eps and abs(hi - c_hi) <= eps


def prepare_normal(ctx: BuildContext, p: TrimPiece,
                   ahead: dict[tuple[int, float, float], Any] | None = None
                   ) -> tuple[Any, float, float] | None:
    """The p-curve NURBS of a piece as :func:`piece_edge` makes it (restricted, end
    weights 1), ahead of the build and kept for it: (nurbs, lo, hi), or None. ``ahead``:
    restricted curves by (curv2, lo, hi) (:func:`restrict_ahead`)."""
    lo, hi = min(p.a, p.b), max(p.a, p.b)
    key = (p.curve, lo, hi)
    got = ctx.normal_cache.get(key)
    if got is None:
        try:
            made = ahead.get(key) if ahead is not None else None
            if made is None:
                made = _piece_nurbs(ctx, p, lo, hi)[0]
            got = normalise_end_weights(made, ctx.tol)
        except FreeformError:
            return None
        ctx.normal_cache[key] = got
    return got, lo, hi


def restrict_ahead(ctx: BuildContext, pieces: list[TrimPiece]
                   ) -> dict[tuple[int, float, float], Any]:
    """The restricted curv2 of every piece that is not all of its curve (nor known yet),
    by (curv2, lo, hi), those alike restricted together (:func:`.reparam.restrict_many`:
    the numbers of :func:`_piece_nurbs`); a piece left out is restricted on its own."""
    want: dict[tuple[int, float, float], tuple[Any, float, float]] = {}
    for p in pieces:
        lo, hi = min(p.a, p.b), max(p.a, p.b)
        key = (p.curve, lo, hi)
        if key not in want and key not in ctx.normal_cache and \
                not piece_is_whole(ctx, p, lo, hi):
            want[key] = (p.nc, lo, hi)
    made = restrict_many(list(want.values()), ctx.tol)
    return {key: c for key, c in zip(want, made, strict=True) if c is not None}


#: OCCT's highest B-spline degree (``Geom_BSplineCurve::MaxDegree``)
OCCT_MAX_DEGREE = 25
#: what numpy may raise on data the exact composition cannot take (the 3D curve is then
#: approximated, as before the composition existed)
NUMERIC_ERRORS = (ValueError, IndexError, ArithmeticError, np.linalg.LinAlgError)


def exact_degree(ctx: BuildContext) -> int:
    """The highest composed degree of an exact 3D curve."""
    return min(ctx.limits.brep_curve3d_exact_degree, OCCT_MAX_DEGREE)


def exact_curve3d(ctx: BuildContext, rec: SurfaceGeom, nc: Any, lo: float, hi: float,
                  edge: Any) -> bool:
    """Give ``edge`` (p-curve ``nc`` on ``rec``, range [lo, hi]) its exact 3D curve
    S(C(t)) (:mod:`.compose`, same parameter and range as the p-curve, the edge
    tolerance covering the measured deviation). False, the edge unchanged (its 3D
    curve is then approximated by ``faces.curves3d``), when the composed degree is above
    ``limits.brep_curve3d_exact_degree`` or OCCT's 25, a composed weight is not
    positive, or the deviation is above the approximation's tolerance."""
    k = ocp()
    if rec.patches is None:
        try:
            rec.patches = surface_patches(rec.ns, ctx.tol)
        except NUMERIC_ERRORS:
            return False
    key = (id(rec.patches), id(nc), lo, hi)
    if key in ctx.exact_cache:
        comp = ctx.exact_cache[key]
    else:
        try:
            comp = compose(rec.patches, nc, lo, hi, exact_degree(ctx), ctx.tol)
        except NUMERIC_ERRORS:
            comp = None
    tol3d = max(ctx.tol.confusion, ctx.tol.brep_curve3d * rec.size)
    if comp is None or not comp.deviation <= tol3d:
        return False
    curve = take_made(ctx.curves3d_made, key)      # made ahead (batch.py)
    if curve is None:
        try:
            curve = bspline_curve(comp.degree, comp.knots, comp.mults, comp.poles,
                                  comp.weights)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            return False
    b = k.BRep_Builder()
    b.UpdateEdge(edge, curve, k.TopLoc_Location(), max(ctx.tol.confusion, comp.deviation))
    b.SameRange(edge, True)
    b.SameParameter(edge, True)
    return True


def _degenerate_edge(ctx: BuildContext, rec: SurfaceGeom, pc: Any, vertex: Any, lo: float,
                     hi: float, forward: bool) -> Any:
    """A degenerate edge (no 3D curve) with p-curve ``pc`` on [lo, hi], starting and
    ending at ``vertex``."""
    k = ocp()
    b = k.BRep_Builder()
    edge = k.TopoDS_Edge()
    b.MakeEdge(edge)
    b.UpdateEdge(edge, pc, rec.geom, k.TopLoc_Location(), ctx.tol.confusion)
    b.Range(edge, lo, hi)
    b.Add(edge, vertex.Oriented(k.TopAbs_FORWARD))
    b.Add(edge, vertex.Oriented(k.TopAbs_REVERSED))
    b.Degenerated(edge, True)
    return edge if forward else edge.Reversed()


def _collapsed_all(ctx: BuildContext, rec: SurfaceGeom, uv: np.ndarray) -> bool:
    """:func:`_collapsed` of all the points, looking at the first, middle and last first
    (the same answer: when those are not within confusion of the first, all are not)."""
    return (_collapsed(ctx, rec, uv[[0, len(uv) // 2, -1]])
            and _collapsed(ctx, rec, uv))


def _collapsed(ctx: BuildContext, rec: SurfaceGeom, uv: np.ndarray) -> bool:
    """True when the surface maps all these (u, v) points within confusion of one point."""
    pts = np.array([xyz(rec.geom.Value(float(a), float(b))) for a, b in uv])
    return float(np.max(np.linalg.norm(pts - pts[0], axis=1))) <= ctx.tol.confusion
