"""``curv`` to B-spline edges (a wire when its ``sp`` or its discontinuities split it)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import ocp
from wfbridge.diagnostics import Code, ConversionError, FreeformError

from .context import BuildContext
from .jumps import jump_gaps, split_curve
from .kernel import at, curve_to_occ, kernel_call, plain, reemit
from .reparam import corner_params, normalise_end_weights

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Curve

__all__ = ["space_curve"]


def space_curve(ctx: BuildContext, idx: int, el: Curve) -> None:
    """Curve ``idx`` as an edge, or a wire of edges split at its special points and at
    its discontinuities (one wire per run of pieces that meet), in its part."""
    k = ocp()
    what = f"curv {idx + 1}"
    where = at(el.location, what)
    try:
        nc = el.to_nurbs()
        pieces = split_curve(nc, ctx.tol)
        geoms = [kernel_call(f"{what}: Geom_BSplineCurve", where, curve_to_occ, p, ctx.tol,
                             code=Code.BREP_CURVE_FAILED) for p in pieces]
    except (FreeformError, ConversionError) as exc:
        ctx.report.error(Code.BREP_CURVE_FAILED,
                         f"{what} cannot become a B-spline curve: {plain(exc)}", el.location)
        return
    u0, u1 = nc.range
    lo, hi = min(u0, u1), max(u0, u1)
    vp = ctx.doc.vp
    sps = sorted({float(vp[r, 0]) for r in el.special_points if 0 <= r < len(vp)})
    skipped = [s for s in sps if not lo < s < hi]
    if skipped:
        ctx.report.warning(Code.BREP_CURVE_FAILED,
                           f"{what}: special points {skipped} are outside its range "
                           f"{u0:g}..{u1:g}; skipped", el.location)
    poles = np.asarray(nc.poles, dtype=np.float64)[:, :3]
    join = ctx.tol.merge * max(1.0, float(np.linalg.norm(np.ptp(poles, axis=0))))
    gaps = jump_gaps(pieces)
    if gaps:
        ctx.report.warning(
            Code.BREP_DISCONTINUOUS,
            f"{what}: discontinuous at " + ", ".join(
                f"u={t:.17g} ({'joined, gap' if d <= join else 'gap'} {d:.3g})"
                for t, d in gaps) + f"; written as {len(pieces)} exact pieces", el.location)
    edges = _piece_edges(ctx, what, where, el, pieces, geoms, sps, gaps, join)
    if edges is None:
        return
    runs: list[list[Any]] = [[]]
    for i, run_edges in enumerate(edges):
        if i and gaps[i - 1][1] > join:
            runs.append([])
        runs[-1].extend(run_edges)
    b = k.BRep_Builder()
    shapes = []
    for run in runs:
        if len(run) == 1:
            shapes.append(run[0])
            continue
        wire = k.TopoDS_Wire()
        b.MakeWire(wire)
        for e in run:
            b.Add(wire, e)
        shapes.append(wire)
    part = ctx.parts[ctx.part_for(el.state)]
    for shape in shapes:
        part.add(shape, el.state.material)


def _piece_edges(ctx: BuildContext, what: str, where: Any, el: Curve, pieces: list[Any],
                 geoms: list[Any], sps: list[float], gaps: list[tuple[float, float]],
                 join: float) -> list[list[Any]] | None:
    """The edges of every piece (split at the special points and the C0 corners inside
    it; a rational piece's edges each with their own curve, end weights 1); consecutive
    pieces whose ends meet within ``join`` share their vertex. None after an error."""
    k = ocp()
    b = k.BRep_Builder()
    out: list[list[Any]] = []
    prev_end: Any = None
    for i, (piece, geom) in enumerate(zip(pieces, geoms, strict=True)):
        a, c = float(piece.range[0]), float(piece.range[1])
        inner = sorted({*[s for s in sps if a < s < c], *corner_params(piece, ctx.tol)})
        cuts = [a, *inner, c]
        verts = []
        for j, t in enumerate(cuts):
            if j == 0 and prev_end is not None and gaps[i - 1][1] <= join:
                d = gaps[i - 1][1]
                b.UpdateVertex(prev_end, max(k.BRep_Tool.Tolerance_s(prev_end), d))
                verts.append(prev_end)
                continue
            v = k.TopoDS_Vertex()
            b.MakeVertex(v, geom.Value(t), ctx.tol.confusion)
            verts.append(v)
        if len(pieces) == 1 and len(cuts) == 2 and \
                geom.Value(a).Distance(geom.Value(c)) <= ctx.tol.confusion:
            verts[1] = verts[0]
        edges = []
        for j in range(len(cuts) - 1):
            try:
                g = geom
                if piece.rational:     # own curve with end weights 1 (see .reparam)
                    sub = normalise_end_weights(piece.restrict(cuts[j], cuts[j + 1], ctx.tol),
                                                ctx.tol)
                    g = kernel_call(f"{what}: Geom_BSplineCurve", where, curve_to_occ, sub,
                                    ctx.tol, code=Code.BREP_CURVE_FAILED)
                me = kernel_call(f"{what}: edge", where, k.BRepBuilderAPI_MakeEdge,
                                 g, verts[j], verts[j + 1], cuts[j], cuts[j + 1],
                                 code=Code.BREP_CURVE_FAILED)
            except (ConversionError, FreeformError) as exc:
                reemit(ctx.report, exc, Code.BREP_CURVE_FAILED, el.location)
                return None
            if not me.IsDone():
                ctx.report.error(Code.BREP_CURVE_FAILED,
                                 f"{what}: edge not built ({me.Error().name})", el.location)
                return None
            edges.append(me.Edge())
        out.append(edges)
        prev_end = verts[-1]
    return out
