"""Independent reference quantities for the B-rep and STEP tests.

Imported by the B-rep and STEP tests in ``tests/converters/``;
``tests/reference/test_references.py`` checks the references themselves against
closed forms.

* :func:`doc_region_area`: the area of a trimming region from the document's
  exact mathematics alone (``surface.geometry().derivatives`` and the curv2
  geometry), by Green's theorem: area = loop integral of F dv with
  F(u, v) = integral from u_ref to u of |S_u x S_v|(s, v) ds. Both integrals
  are Gauss-Legendre, split at the knots, so the result is accurate to ~1e-12.
* :func:`occ_face_area`: the same formula evaluated on an OCCT face alone
  (its p-curves and ``BRepAdaptor_Surface.D1``), e.g. a face read back from STEP.
* STEP read-back helpers (``STEPControl_Reader`` / ``STEPCAFControl_Reader``).

Beware ``BRepGProp.SurfaceProperties_s``: its adaptive integration stops early
on trimmed rational faces. On the spec's trimmed NURB example it returns 1.6447
without a tolerance, 2.0608 with eps=1e-9 and 2.06107 with eps=1e-12, while the
area is 2.0610816 (this quadrature, a 54 000-triangle mesh 2.06106 from below,
and a strip quadrature with scipy all agree).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("OCP")

GAUSS_U = np.polynomial.legendre.leggauss(32)
GAUSS_T = np.polynomial.legendre.leggauss(48)


# --------------------------------------------------------------------------- document side


class _Line:
    """A straight parameter-space segment with the ``derivatives`` interface."""

    def __init__(self, a, b):
        self.a = np.asarray(a, float)
        self.b = np.asarray(b, float)

    def derivatives(self, t):
        t = np.asarray(t, float)
        p = self.a[None, :] + t[:, None] * (self.b - self.a)[None, :]
        return p, np.tile(self.b - self.a, (len(t), 1))

    def breaks(self, lo, hi):
        return np.array([lo, hi])


class _Curv2:
    def __init__(self, el):
        self.g = el.geometry()
        self.knots = np.unique(el.to_nurbs().knots)

    def derivatives(self, t):
        return self.g.derivatives(t)

    def breaks(self, lo, hi):
        k = self.knots
        return np.unique(np.concatenate([[lo, hi], k[(k > lo) & (k < hi)]]))


def _F(derivs, u_knots, u_ref, u, v):
    """integral from u_ref to u of |S_u x S_v|(s, v) ds, vectorised."""
    xs, ws = GAUSS_U
    n = len(xs)
    out = np.zeros_like(u)
    lo_all = np.minimum(u_ref, u)
    hi_all = np.maximum(u_ref, u)
    for a, b in zip(u_knots[:-1], u_knots[1:], strict=True):
        lo = np.clip(lo_all, a, b)
        hi = np.clip(hi_all, a, b)
        h = hi - lo
        m = h > 0
        if not np.any(m):
            continue
        s = (0.5 * h[m])[:, None] * xs[None, :] + (0.5 * (hi + lo)[m])[:, None]
        su, sv = derivs(s.ravel(), np.repeat(v[m], n))
        g = np.linalg.norm(np.cross(su, sv), axis=1).reshape(-1, n)
        out[m] += 0.5 * h[m] * (g @ ws)
    return np.where(u >= u_ref, out, -out)


def _loop_integral(derivs, u_knots, u_ref, pieces) -> float:
    """Signed integral of F dv along pieces (u0, u1, curve with derivatives/breaks)."""
    xs, ws = GAUSS_T
    total = 0.0
    for u0, u1, c in pieces:
        lo, hi = min(u0, u1), max(u0, u1)
        sign = 1.0 if u1 >= u0 else -1.0
        brk = c.breaks(lo, hi)
        for a, b in zip(brk[:-1], brk[1:], strict=True):
            t = 0.5 * (b - a) * xs + 0.5 * (a + b)
            p, d = c.derivatives(t)
            f = _F(derivs, u_knots, u_ref, p[:, 0], p[:, 1])
            total += sign * 0.5 * (b - a) * float(np.sum(ws * f * d[:, 1]))
    return total


def doc_region_area(doc, surface_index: int, region_index: int) -> float:
    """Area of one trimming region (``surface.regions()``) from the document alone."""
    el = doc.surfaces[surface_index]
    geom = el.geometry()
    ns = el.to_nurbs()
    s0, s1, t0, t1 = el.range
    uk = np.unique(np.clip(ns.knots_u, s0, s1))

    def derivs(u, v):
        _, su, sv = geom.derivatives(u, v)
        return su, sv

    outer, holes = el.regions()[region_index]
    curves2d = doc.curves2d

    def loop_pieces(loop):
        return [(p.u0, p.u1, _Curv2(curves2d[p.curve])) for p in loop.pieces]

    if outer is None:
        corners = [(s0, t0), (s1, t0), (s1, t1), (s0, t1)]
        rect = [(0.0, 1.0, _Line(corners[i], corners[(i + 1) % 4])) for i in range(4)]
        area = abs(_loop_integral(derivs, uk, s0, rect))
    else:
        area = abs(_loop_integral(derivs, uk, s0, loop_pieces(outer)))
    for h in holes:
        area -= abs(_loop_integral(derivs, uk, s0, loop_pieces(h)))
    return area


# --------------------------------------------------------------------------- OCCT side


def faces_of(shape) -> list:
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    ex = TopExp_Explorer(shape, TopAbs_FACE)
    out = []
    while ex.More():
        out.append(TopoDS.Face_s(ex.Current()))
        ex.Next()
    return out


def occ_face_area(face) -> float:
    """Area of an OCCT face from its p-curves and surface only (Green's theorem)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d, BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_C2
    from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec, gp_Vec2d
    from OCP.TColStd import TColStd_Array1OfReal
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    surf = BRepAdaptor_Surface(face, False)
    n = surf.NbUIntervals(GeomAbs_C2)
    arr = TColStd_Array1OfReal(1, n + 1)
    surf.UIntervals(arr, GeomAbs_C2)
    uk = np.array([arr.Value(i) for i in range(1, n + 2)])
    umin, umax, _, _ = BRepTools.UVBounds_s(face)
    uk = np.unique(np.clip(uk, umin, umax))
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()

    def derivs(u, v):
        su = np.empty((len(u), 3))
        sv = np.empty((len(u), 3))
        for i in range(len(u)):
            surf.D1(float(u[i]), float(v[i]), p, du, dv)
            su[i] = (du.X(), du.Y(), du.Z())
            sv[i] = (dv.X(), dv.Y(), dv.Z())
        return su, sv

    class PCurve:
        def __init__(self, edge):
            self.ad = BRepAdaptor_Curve2d(edge, face)

        def derivatives(self, t):
            q, d = gp_Pnt2d(), gp_Vec2d()
            pts = np.empty((len(t), 2))
            ds = np.empty((len(t), 2))
            for i, x in enumerate(t):
                self.ad.D1(float(x), q, d)
                pts[i] = (q.X(), q.Y())
                ds[i] = (d.X(), d.Y())
            return pts, ds

        def breaks(self, lo, hi):
            m = self.ad.NbIntervals(GeomAbs_C2)
            a = TColStd_Array1OfReal(1, m + 1)
            self.ad.Intervals(a, GeomAbs_C2)
            k = np.array([a.Value(i) for i in range(1, m + 2)])
            return np.unique(np.concatenate([[lo, hi], k[(k > lo) & (k < hi)]]))

    pieces = []
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = TopoDS.Edge_s(ex.Current())
        ex.Next()
        if e.Orientation() not in (TopAbs_FORWARD, TopAbs_REVERSED):
            continue  # INTERNAL / EXTERNAL edges bound nothing
        pc = PCurve(e)
        first, last = pc.ad.FirstParameter(), pc.ad.LastParameter()
        if e.Orientation() == TopAbs_REVERSED:
            pieces.append((last, first, pc))
        else:
            pieces.append((first, last, pc))
    return abs(_loop_integral(derivs, uk, umin, pieces))


def gprop_area(shape, eps: float = 1e-12) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props, eps, False)
    return props.Mass()


def default_area(shape) -> float:
    """Area by OCCT's DEFAULT integration, ``BRepGProp.SurfaceProperties_s(shape, props)``:
    what FreeCAD's ``Shape.Area``, build123d's and cadquery's ``Area()`` return."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props)
    return props.Mass()


def is_valid(shape) -> bool:
    from OCP.BRepCheck import BRepCheck_Analyzer

    return BRepCheck_Analyzer(shape).IsValid()


def surface_deviation(face, surfaces, grid: int = 9) -> float:
    """Smallest, over the document surfaces, of the largest distance between the
    face's surface and ``surface.evaluate`` on a grid over the face's (u, v) box."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools

    ad = BRepAdaptor_Surface(face, False)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    us, vs = np.meshgrid(np.linspace(u0, u1, grid), np.linspace(v0, v1, grid))
    us, vs = us.ravel(), vs.ravel()
    occ = np.array([[q.X(), q.Y(), q.Z()] for q in (ad.Value(float(a), float(b))
                                                    for a, b in zip(us, vs, strict=True))])
    best = math.inf
    for s in surfaces:
        lo, hi, lo_v, hi_v = s.geometry().direction_u.valid_range() + \
            s.geometry().direction_v.valid_range()
        if us.min() < lo - 1e-9 or us.max() > hi + 1e-9 or vs.min() < lo_v - 1e-9 \
                or vs.max() > hi_v + 1e-9:
            continue
        ref = s.evaluate(us, vs)
        best = min(best, float(np.max(np.linalg.norm(ref - occ, axis=1))))
    return best


def part_size(doc) -> float:
    v = doc.v[:, :3]
    v = v[np.all(np.isfinite(v), axis=1)]
    return float(np.linalg.norm(np.ptp(v, axis=0))) if len(v) else 1.0


def read_step(path):
    """The shape of a STEP file (STEPControl_Reader), checking every status."""
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.STEPControl import STEPControl_Reader

    r = STEPControl_Reader()
    assert r.ReadFile(str(path)) == IFSelect_ReturnStatus.IFSelect_RetDone
    assert r.TransferRoots() > 0
    return r.OneShape()


def read_iges(path):
    """The shape of an IGES file (``IGESControl_Reader``, default settings)."""
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.IGESControl import IGESControl_Reader

    r = IGESControl_Reader()
    assert r.ReadFile(str(path)) == IFSelect_ReturnStatus.IFSelect_RetDone
    assert r.TransferRoots() > 0
    return r.OneShape()


def read_brep(path):
    """The shape of a .brep file (``BRepTools.Read_s``)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    shape = TopoDS_Shape()
    assert BRepTools.Read_s(shape, str(path), BRep_Builder())
    return shape


def read_step_tree(path, subshapes: bool = False, subshape_names: bool = False,
                   iges: bool = False) -> list[tuple[int, str | None, tuple | None]]:
    """(depth, name, sRGB colour or None) of every label of a STEP file read with XCAF.

    Colours of a part found only on its faces are reported on the part. With
    ``subshapes``, the sub-shape labels (coloured or named faces) are listed too, one
    level below their part, named ``"<sub>"`` or, with ``subshape_names``, by the name
    the file gives them (``read.stepcaf.subshapes.name``, as cadquery reads). With
    ``iges`` the file is IGES (``IGESCAFControl_Reader``).
    """
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_Label, TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import (
        XCAFDoc_ColorTool,
        XCAFDoc_ColorType,
        XCAFDoc_DocumentTool,
        XCAFDoc_ShapeTool,
    )

    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app = XCAFApp_Application.GetApplication_s()
    app.NewDocument(TCollection_ExtendedString("MDTV-XCAF"), doc)
    from wfbridge.converters.cadexport.step import interface_static

    if iges:
        from OCP.IGESCAFControl import IGESCAFControl_Reader

        reader = IGESCAFControl_Reader()
    else:
        reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    reader.SetNameMode(True)
    with interface_static({"read.stepcaf.subshapes.name": int(subshape_names)}):
        assert reader.ReadFile(str(path)) == IFSelect_ReturnStatus.IFSelect_RetDone
        assert reader.Transfer(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    types = (XCAFDoc_ColorType.XCAFDoc_ColorGen, XCAFDoc_ColorType.XCAFDoc_ColorSurf,
             XCAFDoc_ColorType.XCAFDoc_ColorCurv)

    def name(label):
        a = TDataStd_Name()
        if label.IsAttribute(TDataStd_Name.GetID_s()) and label.FindAttribute(
                TDataStd_Name.GetID_s(), a):
            return a.Get().ToExtString()
        return None

    def colour(label):
        c = Quantity_Color()
        for t in types:
            if XCAFDoc_ColorTool.GetColor_s(label, t, c):
                return tuple(round(x, 6) for x in c.Values(Quantity_TypeOfColor.Quantity_TOC_sRGB))
        subs = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetSubShapes_s(label, subs)
        for i in range(1, subs.Length() + 1):
            got = colour(subs.Value(i))
            if got is not None:
                return got
        return None

    out: list = []

    def sub_name(label):
        return name(label) if subshape_names else "<sub>"

    def walk(label, depth):
        target = label
        if XCAFDoc_ShapeTool.IsReference_s(label):
            ref = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(label, ref)
            target = ref
        out.append((depth, name(target) or name(label), colour(label) or colour(target)))
        if XCAFDoc_ShapeTool.IsAssembly_s(target):
            comps = TDF_LabelSequence()
            XCAFDoc_ShapeTool.GetComponents_s(target, comps)
            for i in range(1, comps.Length() + 1):
                walk(comps.Value(i), depth + 1)
        elif subshapes:
            subs = TDF_LabelSequence()
            XCAFDoc_ShapeTool.GetSubShapes_s(target, subs)
            for i in range(1, subs.Length() + 1):
                out.append((depth + 1, sub_name(subs.Value(i)), colour(subs.Value(i))))

    free = TDF_LabelSequence()
    tool.GetFreeShapes(free)
    for i in range(1, free.Length() + 1):
        walk(free.Value(i), 0)
    return out


def shared_edges(shape) -> int:
    """How many edges of a shape are shared by two or more faces."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

    m = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, m)
    return sum(1 for i in range(1, m.Extent() + 1) if m.FindFromIndex(i).Size() >= 2)


# --------------------------------------------------------------------------- clients


def polygon_area(doc) -> float:
    """Sum of the Newell areas of the document's ``f`` polygons (planar ones)."""
    v = doc.v[:, :3]
    total = 0.0
    faces = doc.faces
    for e in range(len(faces)):
        p = v[faces.element(e)[:, 0]]
        n = np.sum(np.cross(p, np.roll(p, -1, axis=0)), axis=0)
        total += 0.5 * float(np.linalg.norm(n))
    return total


def reference_area(doc) -> float:
    """Every trimming region of every surface (Green's theorem) plus every polygon."""
    return sum(doc_region_area(doc, i, r) for i, s in enumerate(doc.surfaces)
               for r in range(len(s.regions()))) + polygon_area(doc)


def _b3d_step(path):
    import build123d as bd

    return bd.import_step(str(path)).wrapped


def _b3d_brep(path):
    import build123d as bd

    return bd.import_brep(str(path)).wrapped


def _cq_step(path):
    import cadquery as cq

    return cq.Assembly.importStep(str(path)).toCompound().wrapped


def _cq_brep(path):
    import cadquery as cq

    return cq.importers.importBrep(str(path)).val().wrapped


#: (format, client) -> reader of the shape; IGES has no build123d or cadquery importer
CLIENTS = {
    ("step", "OCP"): read_step, ("iges", "OCP"): read_iges, ("brep", "OCP"): read_brep,
    ("step", "build123d"): _b3d_step, ("brep", "build123d"): _b3d_brep,
    ("step", "cadquery"): _cq_step, ("brep", "cadquery"): _cq_brep,
}


def cadquery_names_and_colours(path) -> tuple[dict[str, tuple], dict[str, tuple]]:
    """What ``cadquery.Assembly.importStep`` finds: {part name: colour} over the tree
    (parts without a colour left out) and {face name: colour or None} of sub-shapes."""
    import cadquery as cq

    assy = cq.Assembly.importStep(str(path))
    parts: dict[str, tuple] = {}
    faces: dict[str, tuple] = {}

    def walk(a):
        if a.color is not None:
            parts[a.name] = tuple(round(x, 6) for x in a.color.toTuple()[:3])
        for shape, name in a._subshape_names.items():
            c = a._subshape_colors.get(shape)
            faces[name] = None if c is None else tuple(round(x, 6) for x in c.toTuple()[:3])
        for c in a.children:
            walk(c)

    walk(assy)
    return parts, faces


def build123d_names_and_colours(path) -> dict[str, tuple | None]:
    """{label: colour or None} of every node ``build123d.import_step`` gives."""
    import build123d as bd

    out: dict[str, tuple | None] = {}

    def walk(s):
        if s.label:
            out[s.label] = None if s.color is None else tuple(round(x, 6)
                                                             for x in tuple(s.color)[:3])
        for c in getattr(s, "children", ()):
            walk(c)

    walk(bd.import_step(str(path)))
    return out
