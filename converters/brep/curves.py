"""``curv`` to B-spline edges (a wire when its ``sp`` split it)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from wfbridge.diagnostics import Code, ConversionError, FreeformError

from .context import BuildContext
from .kernel import at, curve_to_occ, kernel_call, ocp, plain, reemit

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Curve

__all__ = ["space_curve"]


def space_curve(ctx: BuildContext, idx: int, el: Curve) -> None:
    """Curve ``idx`` as an edge (or a wire of edges split at its special points) in
    its part."""
    k = ocp()
    what = f"curv {idx + 1}"
    where = at(el.location, what)
    try:
        nc = el.to_nurbs()
        geom = kernel_call(f"{what}: Geom_BSplineCurve", where, curve_to_occ, nc, ctx.tol,
                           code=Code.BREP_CURVE_FAILED)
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
    cuts = [lo, *[s for s in sps if lo < s < hi], hi]
    b = k.BRep_Builder()
    verts = []
    for t in cuts:
        v = k.TopoDS_Vertex()
        b.MakeVertex(v, geom.Value(t), ctx.tol.confusion)
        verts.append(v)
    if len(cuts) == 2 and geom.Value(lo).Distance(geom.Value(hi)) <= ctx.tol.confusion:
        verts[1] = verts[0]
    edges: list[Any] = []
    for i in range(len(cuts) - 1):
        try:
            me = kernel_call(f"{what}: edge", where, k.BRepBuilderAPI_MakeEdge,
                             geom, verts[i], verts[i + 1], cuts[i], cuts[i + 1],
                             code=Code.BREP_CURVE_FAILED)
        except ConversionError as exc:
            reemit(ctx.report, exc, Code.BREP_CURVE_FAILED, el.location)
            return
        if not me.IsDone():
            ctx.report.error(Code.BREP_CURVE_FAILED,
                             f"{what}: edge not built ({me.Error().name})", el.location)
            return
        edges.append(me.Edge())
    part = ctx.parts[ctx.part_for(el.state)]
    if len(edges) == 1:
        shape = edges[0]
    else:
        shape = k.TopoDS_Wire()
        b.MakeWire(shape)
        for e in edges:
            b.Add(shape, e)
    part.add(shape, el.state.material)
