"""CAD models built with build123d for the import round trips, and the OCP
measurements the tests use (nothing is downloaded)."""

from __future__ import annotations

import numpy as np

# BRepGProp with its default settings integrates rational B-spline faces coarsely:
# the very same geometry (NurbsConvert of a filleted box) gives areas 1e-3 apart
# (docs/import.md). The round trips measure with eps = 1e-12 instead.
GPROP_EPS = 1e-12


def models() -> dict:
    """name -> build123d shape."""
    from build123d import (
        Axis,
        BuildLine,
        BuildPart,
        BuildSketch,
        Circle,
        Color,
        Compound,
        Cone,
        Cylinder,
        Location,
        Locations,
        Mode,
        Plane,
        Polyline,
        Rectangle,
        Sphere,
        Torus,
        fillet,
        loft,
        make_face,
        revolve,
    )
    from build123d import Box as B

    out: dict = {"box": B(10, 20, 30)}
    holed = B(40, 30, 20) - Cylinder(5, 30)
    out["filleted_box_hole"] = fillet(holed.edges().filter_by(Axis.Z), 3)
    with BuildPart() as rev:
        with BuildSketch(Plane.XZ):
            with BuildLine():
                Polyline((0, 0), (10, 0), (10, 5), (6, 8), (6, 20), (0, 20), close=True)
            make_face()
        revolve(axis=Axis.Z)
        with Locations((0, 0, 20)):
            Sphere(4)
        with Locations((0, 0, 10)):
            Torus(6, 1.5, mode=Mode.SUBTRACT)
        Cylinder(2, 60, mode=Mode.SUBTRACT)   # a bore through both poles
    out["revolved_torus_sphere"] = rev.part
    with BuildPart() as lo:
        with BuildSketch():
            Rectangle(20, 20)
        with BuildSketch(Plane.XY.offset(15)):
            Circle(8)
        with BuildSketch(Plane.XY.offset(30)):
            Rectangle(10, 16)
        loft()
    out["loft"] = lo.part
    out["sweep"] = swept()
    out["threaded_bolt"] = bolt()
    out["assembly"] = assembly()
    del Color, Compound, Cone, Location
    return out


def swept():
    """A hollow square-holed tube swept along a line, a tangent arc and a spline."""
    from build123d import (
        BuildLine,
        BuildPart,
        BuildSketch,
        Circle,
        Line,
        Mode,
        Plane,
        Rectangle,
        Spline,
        TangentArc,
        sweep,
    )

    with BuildPart() as sw:
        with BuildLine() as path:
            l1 = Line((0, 0, 0), (0, 0, 20))
            a1 = TangentArc(l1 @ 1, (10, 0, 30), tangent=l1 % 1)
            Spline(a1 @ 1, (30, 5, 35), (40, 0, 30), tangents=(a1 % 1, (1, 0, -0.5)))
        with BuildSketch(Plane.XY):
            Circle(3)
            Rectangle(2, 2, mode=Mode.SUBTRACT)
        sweep(path=path.wires()[0])
    return sw.part


def bolt():
    """A shank with a helical thread (a circle swept along a helix, Frenet frame)."""
    from build123d import Circle, Cylinder, Edge, Plane, Wire, sweep

    helix = Edge.make_helix(pitch=2, height=12, radius=4.2, center=(0, 0, -6))
    profile = Plane(origin=helix @ 0, x_dir=(1, 0, 0), z_dir=helix % 0) * Circle(0.6)
    return Cylinder(4, 20) + sweep(profile, path=Wire([helix]), is_frenet=True)


def assembly():
    """Three coloured, named parts; two of them in a sub-assembly."""
    from build123d import Box, Color, Compound, Cone, Cylinder, Location

    plate = Box(10, 10, 10)
    plate.label, plate.color = "plate", Color(0.8, 0.1, 0.1)
    pin = Cylinder(3, 12).moved(Location((20, 0, 0)))
    pin.label, pin.color = "pin", Color(0.1, 0.2, 0.9)
    cone = Cone(3, 1, 5).moved(Location((0, 20, 0)))
    cone.label = "cone"
    sub = Compound(children=[pin, cone], label="sub")
    return Compound(children=[plate, sub], label="top")


def read_step(path):
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.STEPControl import STEPControl_Reader

    r = STEPControl_Reader()
    assert r.ReadFile(str(path)) == IFSelect_ReturnStatus.IFSelect_RetDone
    r.TransferRoots()
    return r.OneShape()


def explore(shape, kind, avoid=None) -> list:
    from OCP.TopExp import TopExp_Explorer

    ex = TopExp_Explorer(shape, kind) if avoid is None else TopExp_Explorer(shape, kind, avoid)
    out = []
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def count(shape, kind) -> int:
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, m)
    return m.Extent()


def area_volume(shape) -> tuple[float, float]:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g, GPROP_EPS)
    a = g.Mass()
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, g, GPROP_EPS)
    return a, g.Mass()


def face_areas(shape) -> list[tuple[float, float]]:
    """Per face, in order: (BRepGProp at eps = 1e-12, the independent Green's-theorem
    quadrature of tests/reference/brep.py). Neither is right everywhere: BRepGProp is
    off by up to 1e-4 on some swept rational faces (one face read twice: 661.46 and
    661.50; the quadrature 661.3079359726 for both), the quadrature does not handle
    faces whose loops run along a seam or a pole."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from tests.reference.brep import occ_face_area

    out = []
    e = TopExp_Explorer(shape, TopAbs_FACE)
    while e.More():
        face = TopoDS.Face_s(e.Current())
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, g, GPROP_EPS)
        try:
            q = occ_face_area(face)
        except Exception:  # noqa: BLE001 - a face the quadrature cannot take
            q = float("nan")
        out.append((g.Mass(), q))
        e.Next()
    return out


def invalid_faces(shape) -> int:
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.TopAbs import TopAbs_FACE

    return sum(not BRepCheck_Analyzer(f).IsValid() for f in explore(shape, TopAbs_FACE))


def faces_in_import_order(shape) -> list:
    """The faces in the order the import writes them: shell by shell, then free faces."""
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL
    from OCP.TopoDS import TopoDS

    faces = []
    seen: list = []
    for sh in explore(shape, TopAbs_SHELL):
        if any(sh.IsSame(o) for o in seen):
            continue
        seen.append(sh)
        faces.extend(explore(sh, TopAbs_FACE))
    faces.extend(explore(shape, TopAbs_FACE, TopAbs_SHELL))
    return [TopoDS.Face_s(f) for f in faces]


def surface_distance(face, points: np.ndarray) -> np.ndarray:
    """Distance of each point to the (untrimmed) surface of an OCCT face."""
    from OCP.BRep import BRep_Tool
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt

    surf = BRep_Tool.Surface_s(face)
    out = []
    for p in points:
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, p)), surf)
        out.append(proj.LowerDistance() if proj.NbPoints() else np.inf)
    return np.array(out)


def on_boundary(face, points: np.ndarray, tol: float) -> bool:
    """True when every point lies within ``tol`` of one of the face's edges
    (BRepExtrema_DistShapeShape), or within the face's own largest edge tolerance
    when the CAD model is less precise than that (the threaded bolt: 5.7e-5)."""
    from OCP.ShapeAnalysis import ShapeAnalysis_ShapeTolerance

    tol = max(tol, 1.01 * ShapeAnalysis_ShapeTolerance().Tolerance(face, 1))
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopoDS import TopoDS_Compound

    edges = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(edges)
    for e in explore(face, TopAbs_EDGE):
        b.Add(edges, e)
    for p in points:
        vertex = BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex()
        dist = BRepExtrema_DistShapeShape(vertex, edges)
        if not dist.IsDone() or dist.Value() > tol:
            return False
    return True


def piece_points(doc, surface, m: int = 5) -> np.ndarray:
    """Points S(T(t)) of every trim/hole piece of a document surface."""
    pts = []
    curves = doc.curves2d
    for loop in surface.loops:
        for piece in loop.pieces:
            t = np.linspace(piece.u0, piece.u1, m)
            uv = curves[piece.curve].evaluate(t)
            pts.append(surface.evaluate(uv[:, 0], uv[:, 1]))
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def grid(surface, n: int = 7) -> tuple[np.ndarray, np.ndarray]:
    u0, u1, v0, v1 = surface.range
    u, v = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n))
    return u.ravel(), v.ravel()
