"""The OCCT side of the B-rep bridge: geometry from hand-made NURBS data, faces,
loops, special curves and points, sewing, polygons, and the diagnostics."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import doc_region_area, occ_face_area
from wfbridge.converters.cadexport import brep
from wfbridge.diagnostics import Code, ConversionError, Location, MissingExtraError
from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface
from wfbridge.geometry import triangulate_polygon

pytest.importorskip("OCP")

K = brep.occ()
SQUARE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ncstype bezier\ndeg 1 1\n"


def _surface(rng, rational=True) -> NurbsSurface:
    du, dv = 3, 2
    ku = np.array([0, 0, 0, 0, 0.4, 0.4, 1.3, 2, 2, 2, 2], float)  # interior knot mult 2
    kv = np.array([-1, -1, -1, 0.5, 3, 3, 3], float)
    nu, nv = len(ku) - du - 1, len(kv) - dv - 1
    poles = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.3, 3.0, size=(nu, nv)) if rational else None
    return NurbsSurface(du, dv, ku, kv, poles, w, (0.0, 2.0, -1.0, 3.0))


def _pts(values) -> np.ndarray:
    return np.array([[p.X(), p.Y(), p.Z()] for p in values])


@pytest.mark.parametrize("rational", [True, False])
def test_surface_to_occ_evaluates_like_the_nurbs_data(rational):
    ns = _surface(np.random.default_rng(1), rational)
    g = brep.surface_to_occ(ns)
    assert g.IsURational() == rational
    assert g.Bounds() == pytest.approx((0.0, 2.0, -1.0, 3.0))
    u, v = np.meshgrid(np.linspace(0, 2, 13), np.linspace(-1, 3, 11))
    u, v = u.ravel(), v.ravel()
    occ = _pts(g.Value(float(a), float(b)) for a, b in zip(u, v, strict=True))
    np.testing.assert_allclose(occ, ns.evaluate(u, v), atol=1e-12 * np.abs(ns.poles).max())


def test_curves_to_occ_evaluate_like_the_nurbs_data():
    rng = np.random.default_rng(2)
    knots = np.array([1, 1, 1, 1.5, 2.5, 2.5, 4, 4, 4], float)
    c2 = NurbsCurve(2, knots, rng.normal(size=(6, 2)), rng.uniform(0.5, 2, 6), (1.0, 4.0))
    c3 = NurbsCurve(2, knots, rng.normal(size=(6, 3)), None, (1.0, 4.0))
    g2, g3 = brep.curve2d_to_occ(c2), brep.curve_to_occ(c3)
    t = np.linspace(1, 4, 31)
    np.testing.assert_allclose([[g2.Value(x).X(), g2.Value(x).Y()] for x in t],
                               c2.evaluate(t), atol=1e-13)
    np.testing.assert_allclose(_pts(g3.Value(x) for x in t), c3.evaluate(t), atol=1e-13)
    assert (g2.FirstParameter(), g2.LastParameter()) == (1.0, 4.0)


def test_kernel_failures_become_conversion_errors_with_element_and_line():
    ns = _surface(np.random.default_rng(3))
    ns.weights[1, 1] = -1.0
    where = Location("part.obj", 42, 1)
    with pytest.raises(ConversionError) as info:
        brep.kernel_call("surf 7: Geom_BSplineSurface", where, brep.surface_to_occ, ns)
    err = info.value
    assert err.code == Code.BREP_SURFACE_FAILED
    assert err.diagnostic.location == where
    assert "surf 7" in str(err) and "part.obj:42" in str(err) and "Standard_" in str(err)
    assert brep.is_kernel_error(info.value.__cause__)
    with pytest.raises(ZeroDivisionError):  # not kernel errors pass through unchanged
        brep.kernel_call("x", where, lambda: 1 / 0)


def test_missing_ocp_names_the_install_command(monkeypatch):
    brep.occ.cache_clear()
    monkeypatch.setitem(sys.modules, "OCP", None)
    try:
        with pytest.raises(MissingExtraError, match=r"pip install 'wfbridge\[cad\]'"):
            brep.build(wfbridge.loads(SQUARE))
    finally:
        monkeypatch.undo()
        brep.occ.cache_clear()
    assert brep.occ().TopoDS_Face is not None


def _build(text, **kw):
    doc, report = wfbridge.loads_lenient(text)
    model = brep.build(doc, report=report, **kw)
    return doc, model, report


def _brep_codes(report) -> set:
    return {d.code for d in report if 500 <= d.code.value < 600}


def test_untrimmed_surface_is_bounded_by_its_range():
    text = ("v 0 0 0\nv 3 0 0\nv 0 3 0\nv 3 3 0\ncstype bezier\ndeg 1 1\n"
            "surf 0.25 0.5 0.5 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n")
    doc, model, report = _build(text)
    (rec,) = model.faces
    assert brep.check_shape(rec.face) == []
    assert occ_face_area(rec.face) == pytest.approx(0.75 * 1.5, rel=1e-13)
    assert rec.location.line == 7 and rec.tolerance <= 1e-6


def _circle_trim(direction: str) -> str:
    s = 0.5 ** 0.5
    pts = [(0.9, 0.5, 1), (0.9, 0.9, s), (0.5, 0.9, 1), (0.1, 0.9, s), (0.1, 0.5, 1),
           (0.1, 0.1, s), (0.5, 0.1, 1), (0.9, 0.1, s)]
    vp = "".join(f"vp {x} {y} {w!r}\n" for x, y, w in pts)
    return (vp + "cstype rat bezier\ndeg 2\ncurv2 1 2 3 4 5 6 7 8 1\nparm u 0 1 2 3 4\nend\n"
            + SQUARE + "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n"
            + ("trim 0 4 1\n" if direction == "ccw" else "trim 4 0 1\n") + "end\n")


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_trim_loops_are_oriented_whatever_the_file_direction(direction):
    doc, model, report = _build(_circle_trim(direction))
    assert not _brep_codes(report)
    (rec,) = model.faces
    assert brep.check_shape(rec.face) == []
    area = occ_face_area(rec.face)
    assert area == pytest.approx(np.pi * 0.16, rel=1e-12)
    assert area == pytest.approx(doc_region_area(doc, 0, 0), rel=1e-12)
    # the outer wire runs counter-clockwise in (u, v): the classifier sees the centre IN
    cls = K.BRepTopAdaptor_FClass2d(rec.face, 1e-9)
    assert cls.Perform(K.gp_Pnt2d(0.5, 0.5)) == K.TopAbs_IN
    assert cls.Perform(K.gp_Pnt2d(0.02, 0.02)) != K.TopAbs_IN


@pytest.mark.parametrize("hole", ["hole 0 4 2", "hole 4 0 2"])
def test_holes_either_way_round_and_holes_before_a_trim_cut_the_range(hole):
    text = ("vp 0.25 0.25\nvp 0.75 0.25\nvp 0.75 0.75\nvp 0.25 0.75\ncstype bezier\ndeg 1\n"
            "curv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n"
            "curv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n" + SQUARE
            + f"surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n{hole}\nend\n")
    doc, model, report = _build(text)
    assert not _brep_codes(report)
    (rec,) = model.faces
    assert brep.check_shape(rec.face) == []
    assert brep.count_shapes(rec.face, K.TopAbs_WIRE) == 2
    assert occ_face_area(rec.face) == pytest.approx(0.75, rel=1e-13)


def _two_surfaces(first_body: str) -> str:
    return ("vp 0 0\nvp 1 0\nvp 1 1\nvp 0 1\nvp 0.2 0.2\nvp 0.8 0.2\nvp 1.5 0.8\n"
            "cstype bezier\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n"
            "curv2 5 6 7\nparm u 0 1 2\nend\n" + SQUARE
            + f"surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n{first_body}\nend\n"
            + "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\ntrim 0 4 1\nend\n")


@pytest.mark.parametrize("body, words", [
    ("trim 0 1.5 1", "open"),            # stops half way along the square
    ("trim 0 2 2", "open"),               # an open curve
    ("trim 0 5 1", "leaves the curve's range"),
    ("trim 0 4 1 0 2 2", "open"),
])
def test_bad_loops_give_a_diagnostic_and_the_rest_converts(body, words):
    text = _two_surfaces(body)
    doc, model, report = _build(text)
    errs = [d for d in report.errors if d.code == Code.BREP_TRIM_FAILED]
    assert len(errs) == 1 and words in errs[0].message
    assert errs[0].location.line == text.splitlines().index(body) + 1  # the trim statement
    assert [r.surface for r in model.faces] == [1]


def test_loop_leaving_the_surface_range():
    text = ("vp 0.5 0.5\nvp 1.5 0.5\nvp 1.5 0.9\ncstype bezier\ndeg 1\n"
            "curv2 1 2 3 1\nparm u 0 1 2 3\nend\n" + SQUARE
            + "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\ntrim 0 3 1\nend\n")
    doc, model, report = _build(text)
    assert report.has(Code.BREP_TRIM_FAILED)
    assert "leaves the surface range" in report.errors[-1].message
    assert model.faces == []


def test_surface_the_kernel_refuses_gives_a_diagnostic():
    text = ("v 0 0 0 1\nv 1 0 0 -1\nv 0 1 0 1\nv 1 1 0 1\ncstype rat bezier\ndeg 1 1\n"
            "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n" + SQUARE.replace(
                "v 0 0 0\n", "v 0 0 0\n") + "surf 0 1 0 1 5 6 7 8\nparm u 0 1\nparm v 0 1\nend\n")
    doc, model, report = _build(text)
    d = next(d for d in report.errors if d.code == Code.BREP_SURFACE_FAILED)
    assert d.location.line == 7
    assert [r.surface for r in model.faces] == [1]


def test_special_curve_and_points_are_internal():
    doc, model, report = _build((SPEC / "trim-special-curve.obj").read_text())
    (rec,) = model.faces
    assert rec.special_curves == 1
    internal = [e for e in brep.explore(rec.face, K.TopAbs_EDGE)
                if e.Orientation() == K.TopAbs_INTERNAL]
    assert len(internal) == 1
    assert brep.check_shape(rec.face) == []
    # its 3D curve is the surface along the curv2 piece 4.2..9.7
    edge = K.TopoDS.Edge_s(internal[0])
    from OCP.BRepAdaptor import BRepAdaptor_Curve

    c = BRepAdaptor_Curve(edge)
    curv2 = doc.curves2d[1]
    for t in np.linspace(4.2, 9.7, 7):
        uv = curv2.evaluate([t])[0]
        ref = doc.surfaces[0].evaluate([uv[0]], [uv[1]])[0]
        p = c.Value(float(t))
        assert np.linalg.norm(ref - [p.X(), p.Y(), p.Z()]) < 1e-6

    doc, model, report = _build((SPEC / "trim-special-points.obj").read_text())
    (rec,) = model.faces
    assert rec.special_points == 1 and not _brep_codes(report)
    verts = [v for v in brep.explore(rec.face, K.TopAbs_VERTEX)
             if v.Orientation() == K.TopAbs_INTERNAL]
    assert len(verts) == 1
    p = K.BRep_Tool.Pnt_s(K.TopoDS.Vertex_s(verts[0]))
    ref = doc.surfaces[0].evaluate([0.2], [0.95])[0]
    assert np.linalg.norm(ref - [p.X(), p.Y(), p.Z()]) < 1e-12
    # the special points 0.7 and 1.1 of the trim curve split its edge, and so does its
    # corner at the C0 knot 1 (issue 11: no corner inside an edge): 4 edges
    bounding = [e for e in brep.explore(rec.face, K.TopAbs_EDGE)
                if e.Orientation() != K.TopAbs_INTERNAL]
    assert len(bounding) == 4
    # the curv's special point 0.5 splits it into two edges meeting at C(0.5)
    (wire,) = [s for p in model.parts for s in p.shapes if s.ShapeType() == K.TopAbs_WIRE]
    assert brep.count_shapes(wire, K.TopAbs_EDGE) == 2
    c_half = doc.curves[0].evaluate([0.5])[0]
    pts = [K.BRep_Tool.Pnt_s(K.TopoDS.Vertex_s(v)) for v in brep.explore(wire, K.TopAbs_VERTEX)]
    assert min(np.linalg.norm(c_half - [q.X(), q.Y(), q.Z()]) for q in pts) < 1e-12


def test_special_curve_outside_the_face_is_skipped_with_a_warning():
    text = ("vp 0 0\nvp 1 0\nvp 1 1\nvp 0 1\nvp 0.05 0.05\nvp 0.1 0.05\n"
            "cstype bezier\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n"
            "vp 0.3 0.3\nvp 0.7 0.3\nvp 0.7 0.7\nvp 0.3 0.7\n"
            "curv2 7 8 9 10 7\nparm u 0 1 2 3 4\nend\n"
            "curv2 5 6\nparm u 0 1\nend\n" + SQUARE
            + "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\ntrim 0 4 2\nscrv 0 1 3\nend\n")
    doc, model, report = _build(text)
    assert len(model.faces) == 1 and model.faces[0].special_curves == 0
    assert any(d.code == Code.BREP_TRIM_FAILED and "outside" in d.message
               for d in report.warnings)


def test_space_curve_is_a_bspline_edge_over_its_range():
    doc, model, report = _build((SPEC / "bezier-curve.obj").read_text())
    (edge,) = [s for p in model.parts for s in p.shapes]
    from OCP.BRepAdaptor import BRepAdaptor_Curve

    c = BRepAdaptor_Curve(K.TopoDS.Edge_s(edge))
    el = doc.curves[0]
    assert (c.FirstParameter(), c.LastParameter()) == pytest.approx(el.range)
    t = np.linspace(*el.range, 9)
    np.testing.assert_allclose(_pts(c.Value(float(x)) for x in t), el.evaluate(t), atol=1e-12)


def _pair(mg1: str, mg2: str, con: str = "") -> str:
    return (f"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 0 0\nv 2 1 0\ncstype bezier\ndeg 1 1\n"
            f"{mg1}\nsurf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n"
            f"{mg2}\nsurf 0 1 0 1 2 5 4 6\nparm u 0 1\nparm v 0 1\nend\n{con}")


def test_merging_groups_sew_inside_a_group_only():
    _, model, _ = _build(_pair("mg 1 0.01", ""))
    assert model.counts()["shells"] == 1
    _, model, _ = _build(_pair("mg 1 0.01", "mg 2 0.01"))
    assert model.counts() == {"faces": 2, "shells": 0, "solids": 0, "edges": 0, "vertices": 0}
    _, model, _ = _build(_pair("mg off", "mg off"))
    assert model.counts()["shells"] == 0


def test_con_joins_checks_and_never_crosses_merging_groups():
    vp = ("vp 0 0\nvp 1 0\nvp 1 1\nvp 0 1\ncstype bezier\ndeg 1\ncurv2 1 2 3 4 1\n"
          "parm u 0 1 2 3 4\nend\n")

    def text(mg1, mg2, con):
        return vp + _pair(mg1, mg2, con).replace("end\n", "trim 0 4 1\nend\n", 2)

    # surface 1's edge u=1 is curv2 1.0..2.0; surface 2's u=0 is 4.0..3.0
    doc, model, report = _build(text("", "", "con 1 1.0 2.0 1 2 4.0 3.0 1\n"))
    assert model.counts()["shells"] == 1 and not _brep_codes(report)
    doc, model, report = _build(text("", "", "con 1 0.0 1.0 1 2 4.0 3.0 1\n"))
    assert report.has(Code.BREP_CON_MISMATCH) and model.counts()["shells"] == 0
    doc, model, report = _build(text("mg 1 0.1", "mg 2 0.1", "con 1 1.0 2.0 1 2 4.0 3.0 1\n"))
    assert report.has(Code.BREP_SEW) and model.counts()["shells"] == 0


def test_polygons_planar_faces_lines_points_and_nonplanar_triangulated():
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 4 1 0\n"
            "f 1 2 3 4\nf 5 6 7\nl 1 2 3 4 1\nl 5 6\np 1 5 7\nf 1 1 2\n")
    doc, model, report = _build(text)
    d = [d for d in report if d.code == Code.BREP_POLYGON_NONPLANAR]
    assert len(d) == 1 and d[0].location.line == 8
    assert report.has(Code.BREP_FACE_INVALID)  # the degenerate `f 1 1 2`
    c = model.counts()
    assert (c["faces"], c["edges"], c["vertices"]) == (3, 5, 3)
    for s in model.parts[0].shapes:
        assert brep.check_shape(s) == []
    _, model, _ = _build(text, polygons=False)
    assert model.counts()["faces"] == 0 and model.parts == []


def test_polygon_cube_becomes_a_solid():
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    _, model, report = _build((SPEC / "cube.obj").read_text())
    (solid,) = model.parts[0].shapes
    assert solid.ShapeType() == K.TopAbs_SOLID and brep.check_shape(solid) == []
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(solid, props)
    assert props.Mass() == pytest.approx(8.0)


def test_ear_clipping_of_a_concave_polygon():
    pts = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    tris = triangulate_polygon(pts)
    assert len(tris) == 4
    area = sum(0.5 * np.cross(pts[b] - pts[a], pts[c] - pts[a])[2] for a, b, c in tris)
    assert area == pytest.approx(3.0)


def test_parts_follow_objects_and_groups():
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\no a\ng x y\nf 1 2 3\ng z\nf 1 2 3\no b\nf 3 2 1\n")
    _, model, _ = _build(text)
    # issue 11: polygon faces are sewn per object, groups kept as face names
    assert [(p.object, p.name) for p in model.parts] == [("a", "a"), ("b", "b")]
    assert [p.label for p in model.parts] == ["a/a", "b/b"]
    assert [sorted(n for _, n in p.face_names) for p in model.parts] == [["x y", "z"], ["z"]]
    assert model.parts[0].groups == ("x", "y", "z")
    # free-form elements and lines keep one part per object and group set
    text += "l 1 2\ng w\nl 2 3\n"
    _, model, _ = _build(text)
    assert [p.label for p in model.parts] == ["a/a", "b/b", "b/z", "b/w"]


def test_legacy_patches_are_converted_without_touching_the_document():
    doc = wfbridge.read(SPEC / "legacy-bezier-patch-211.obj")
    report = wfbridge.Report()
    model = brep.build(doc, report=report)
    assert len(model.faces) == 1 and report.has(Code.SUPERSEDED)
    assert len(doc.legacy) == 1 and not doc.surfaces


def test_unexpected_kernel_exception_is_a_diagnostic_and_the_rest_converts(monkeypatch):
    from OCP.Standard import Standard_Failure

    text = _two_surfaces("trim 0 4 1")
    calls = []
    original = brep.loops.piece_edge

    def flaky(ctx, rec, p, v0, v1, **kw):
        calls.append(1)
        if len(calls) == 1:
            raise Standard_Failure("boom")
        return original(ctx, rec, p, v0, v1, **kw)

    monkeypatch.setattr(brep.loops, "piece_edge", flaky)
    doc, model, report = _build(text)
    d = next(d for d in report.errors if d.code == Code.BREP_TRIM_FAILED)
    assert "Standard_Failure" in d.message and "boom" in d.message and "surf 1" in d.message
    assert [r.surface for r in model.faces] == [1]

    monkeypatch.setattr(brep.polygons, "polygon_faces",
                        lambda *a: (_ for _ in ()).throw(Standard_Failure("poly")))
    doc, model, report = _build((SPEC / "cube.obj").read_text())
    errs = [d for d in report.errors if d.code == Code.BREP_FACE_INVALID]
    assert len(errs) == 6 and errs[0].location.line > 0   # one per face, with its line
    assert model.counts()["faces"] == 0


def test_non_planar_convex_polygon_is_fanned_like_the_mesh_path():
    # one triangulator for STEP and mesh output (wfbridge.geometry.triangulate_polygon)
    text = "v 0 0 0\nv 1 0 0.2\nv 1 1 0\nv 0 1 0.2\nf 1 2 3 4\n"
    _, model, report = _build(text)
    assert report.has(Code.BREP_POLYGON_NONPLANAR)
    faces = brep.explore(model.compound(), K.TopAbs_FACE)
    assert len(faces) == 2
    corners = sorted(sorted(tuple(round(c, 9) for c in (p.X(), p.Y(), p.Z()))
                            for p in (K.BRep_Tool.Pnt_s(K.TopoDS.Vertex_s(v))
                                      for v in brep.explore(f, K.TopAbs_VERTEX)))
                     for f in faces)
    # the fan from the first corner: triangles (1 2 3) and (1 3 4), sharing the 1-3 diagonal
    assert all((0.0, 0.0, 0.0) in c and (1.0, 1.0, 0.0) in c for c in corners)


def test_curve_to_occ_dim_2_is_curve2d_to_occ():
    c2 = NurbsCurve(1, np.array([0, 0, 1, 1], float), np.array([[0, 0], [1, 2]], float), None,
                    (0.0, 1.0))
    g = brep.curve_to_occ(c2, dim=2)
    assert type(g) is type(brep.curve2d_to_occ(c2))
    assert (g.Value(1.0).X(), g.Value(1.0).Y()) == (1.0, 2.0)
    with pytest.raises(ValueError):
        brep.curve_to_occ(c2, dim=4)


def test_no_literal_tolerances_in_the_brep_bridge():
    """Tolerances are Tolerance fields, budgets Limits fields (docs/step.md)."""
    import ast
    from pathlib import Path

    root = Path(brep.__file__).parent
    files = [*root.glob("*.py"), *(root.parent / n for n in ("step.py", "shapes.py")),
             root.parent.parent / "mtl.py"]
    found = []
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, float) \
                    and 0 < abs(node.value) < 1e-5:
                found.append(f"{f.name}:{node.lineno}")
    assert found == []
