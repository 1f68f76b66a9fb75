"""Trims across a jump of a discontinuous surface: the region's loops, drawn in the
(u, v) plane as exact curves (the p-curves carried to the plane z = 0 by
``GeomAPI.To3d_s``), are cut by each cell of the split surface with a boolean common
(``BRepAlgoAPI_Common``) and the pieces brought back as p-curves on that cell's exact
B-spline piece (``GeomAPI.To2d_s``): the trims are split along the cut, the new edges
along the jump line are straight lines in (u, v).

The pieces get what every trim edge gets for the clients' fixed-order integration
(``BRepGProp`` without a tolerance integrates one Gauss rule over a whole edge): an edge
ends at every C0 knot of its p-curve (multiplicity >= degree, also where the curve is
only G1: the integrand's kink there costs 4e-4 on a curved trim), and each p-curve,
cut where the boolean cut it, is re-parametrised to end weights 1
(:func:`.reparam.normalise_end_weights`, exact)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.freeform.knots import merge_knots
from wfbridge.freeform.nurbs import NurbsCurve

from .context import BuildContext, SurfaceGeom, TrimPiece
from .kernel import check_shape, curve_to_occ, shape_key
from .loops import loop_pieces
from .reparam import normalise_end_weights, refine_knots

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Loop

__all__ = ["clipped_faces", "cut_by_cells", "plane_wire"]


def _plane_wire(ctx: BuildContext, index: int, rec: SurfaceGeom, loop: Loop,
                hole: bool) -> Any:
    """The loop as a wire of the (u, v) plane z = 0 (exact curves)."""
    pieces = loop_pieces(ctx, index, rec, loop, hole)
    return plane_wire(ctx, pieces, [(0.0, 0.0)] * len(pieces))


def plane_wire(ctx: BuildContext, pieces: list[TrimPiece],
               shifts: list[tuple[float, float]]) -> Any:
    """Trim pieces, each moved by its (du, dv) (exact: a translation of the poles), as a
    wire of the (u, v) plane z = 0; an edge ends at every C0 knot, end weights 1."""
    k = ocp()
    mw = k.BRepBuilderAPI_MakeWire()
    for p, (du, dv) in zip(pieces, shifts, strict=True):
        lo, hi = min(p.a, p.b), max(p.a, p.b)
        cuts = [lo, *_c0_knots(p.nc, lo, hi, ctx), hi]
        edges = []
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            nc = normalise_end_weights(p.nc.restrict(a, b, ctx.tol), ctx.tol)
            if du or dv:
                nc = NurbsCurve(nc.degree, nc.knots, np.asarray(nc.poles)[:, :2] + (du, dv),
                                nc.weights, nc.range)
            c3 = k.GeomAPI.To3d_s(curve_to_occ(nc, ctx.tol, dim=2), k.gp_Pln())
            edges.append(k.BRepBuilderAPI_MakeEdge(c3, a, b).Edge())
        for e in (edges if p.a < p.b else
                  [k.TopoDS.Edge_s(e.Reversed()) for e in reversed(edges)]):
            mw.Add(e)
    if not mw.IsDone():
        raise ValueError("loop wire in the (u, v) plane not built")
    return mw.Wire()


def _c0_knots(nc: NurbsCurve, lo: float, hi: float, ctx: BuildContext) -> list[float]:
    """The knots strictly inside (lo, hi) where the curve is at most C0 (multiplicity
    >= degree), ascending."""
    kn, mult = merge_knots(np.asarray(nc.knots, dtype=np.float64), ctx.tol.knot)
    margin = ctx.tol.brep_parameter * max(hi - lo, ctx.tol.brep_tiny)
    return [float(t) for t, m in zip(kn, mult, strict=True)
            if m >= nc.degree and lo + margin < t < hi - margin]


def _occ_nurbs(c2: Any) -> NurbsCurve:
    """A ``Geom2d_BSplineCurve`` as a :class:`NurbsCurve` (same knots, poles, weights)."""
    n = c2.NbPoles()
    poles = np.array([(c2.Pole(i).X(), c2.Pole(i).Y()) for i in range(1, n + 1)])
    weights = np.array([c2.Weight(i) for i in range(1, n + 1)]) if c2.IsRational() \
        else None
    knots = np.concatenate([[c2.Knot(i)] * c2.Multiplicity(i)
                            for i in range(1, c2.NbKnots() + 1)])
    return NurbsCurve(int(c2.Degree()), knots, poles, weights,
                      (float(c2.FirstParameter()), float(c2.LastParameter())))


def _region_plane_face(ctx: BuildContext, index: int, rec: SurfaceGeom,
                       outer: Loop | None, holes: list[Loop]) -> Any:
    k = ocp()
    if outer is None:
        s0, s1, t0, t1 = rec.ns.range
        mf = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), s0, s1, t0, t1)
    else:
        mf = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), _plane_wire(ctx, index, rec, outer, False))
    for h in holes:
        mf.Add(_plane_wire(ctx, index, rec, h, True))
    return mf.Face()


def _lift(ctx: BuildContext, cell: SurfaceGeom, pface: Any,
          finish: Callable[[BuildContext, Any, SurfaceGeom], None],
          shift: tuple[float, float] = (0.0, 0.0)) -> Any:
    """A planar (u, v) face as a face of the cell's surface with the same p-curves,
    moved by ``shift`` (du, dv) (exact: a translation)."""
    k = ocp()
    b = k.BRep_Builder()
    face = k.TopoDS_Face()
    b.MakeFace(face, cell.geom, ctx.tol.confusion)
    verts: dict[int, Any] = {}
    made: list[Any] = []
    vtol = 10 * ctx.tol.confusion

    def vertex(v: Any) -> Any:
        # one vertex per 3D point: the ends of a closed boundary (the range's side on
        # a surface closed in the other direction) are one vertex
        key = shape_key(v)
        if key not in verts:
            p = k.BRep_Tool.Pnt_s(k.TopoDS.Vertex_s(v))
            q = cell.geom.Value(p.X() + shift[0], p.Y() + shift[1])
            same = [m for m in made if k.BRep_Tool.Pnt_s(m).Distance(q) <= vtol]
            if same:
                verts[key] = same[0]
            else:
                nv = k.TopoDS_Vertex()
                b.MakeVertex(nv, q, vtol)
                made.append(nv)
                verts[key] = nv
        return verts[key]

    for w in explore(pface, k.TopAbs_WIRE):
        wire = k.TopoDS_Wire()
        b.MakeWire(wire)
        ex = k.BRepTools_WireExplorer(k.TopoDS.Wire_s(w), pface)
        while ex.More():
            e = ex.Current()
            c3 = k.BRep_Tool.Curve_s(e, 0.0, 0.0)
            first, last = k.BRep_Tool.Range_s(e)
            # exact B-spline of the (trimmed) piece, refined as every p-curve
            c2 = k.Geom2dConvert.CurveToBSplineCurve_s(
                k.Geom2d_TrimmedCurve(k.GeomAPI.To2d_s(c3, k.gp_Pln()), first, last))
            if c2.IsRational():
                c2 = curve_to_occ(normalise_end_weights(_occ_nurbs(c2), ctx.tol), ctx.tol,
                                  dim=2)
            if shift[0] or shift[1]:
                c2.Translate(k.gp_Vec2d(*shift))
            refine_knots(c2, ctx.limits.brep_pcurve_refine, ctx.tol)
            v1 = vertex(k.TopExp.FirstVertex_s(e, False))
            v2 = vertex(k.TopExp.LastVertex_s(e, False))
            me = k.BRepBuilderAPI_MakeEdge(c2, cell.geom, v1, v2, first, last)
            ne = me.Edge()
            b.Add(wire, ne if e.Orientation() == k.TopAbs_FORWARD else ne.Reversed())
            ex.Next()
        wire.Closed(True)
        b.Add(face, wire)
    finish(ctx, face, cell)
    return face


def clipped_faces(ctx: BuildContext, index: int, full: SurfaceGeom,
                  cells: list[tuple[tuple[float, float, float, float], SurfaceGeom]],
                  outer: Loop | None, holes: list[Loop],
                  finish: Callable[[BuildContext, Any, SurfaceGeom], None]) -> list[Any]:
    """The faces of one region cut by the cells (``finish`` computes their 3D edge
    curves); valid faces only (the caller reports a region that gives none)."""
    region = _region_plane_face(ctx, index, full, outer, holes)
    return cut_by_cells(ctx, region, [(box, cell, (0.0, 0.0)) for box, cell in cells],
                        finish)


def cut_by_cells(ctx: BuildContext, region: Any,
                 cells: list[tuple[tuple[float, float, float, float], SurfaceGeom,
                                   tuple[float, float]]],
                 finish: Callable[[BuildContext, Any, SurfaceGeom], None]) -> list[Any]:
    """The valid faces of a planar (u, v) ``region`` cut by each cell's box (a boolean
    common), each piece moved by the cell's (du, dv) and lifted onto its surface."""
    k = ocp()
    out = []
    for (s0, s1, t0, t1), cell, shift in cells:
        rect = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), s0, s1, t0, t1).Face()
        common = k.BRepAlgoAPI_Common(region, rect)
        if not common.IsDone():
            continue
        for pf in explore(common.Shape(), k.TopAbs_FACE):
            face = _lift(ctx, cell, k.TopoDS.Face_s(pf), finish, shift)
            if not check_shape(face):
                out.append(face)
    return out
