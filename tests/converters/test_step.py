"""STEP / IGES / .brep writers: names and colours through XCAF, units, schemas,
options, status checks, and OCCT global settings left as they were."""

from __future__ import annotations

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import faces_of, read_step, read_step_tree
from wfbridge.converters.cadexport import step
from wfbridge.diagnostics import Code, ConversionError, WfbridgeError

pytest.importorskip("OCP")

STATICS = [
    "write.step.schema", "write.step.unit", "write.surfacecurve.mode", "write.precision.mode",
    "write.precision.val", "xstep.cascade.unit", "write.iges.unit", "write.iges.brep.mode",
    "write.step.assembly",
]

CUBE_COLOURS = {
    "front": (1.0, 0.0, 0.0), "back": (0.0, 0.0, 1.0), "right": (0.0, 1.0, 0.0),
    "top": (1.0, 0.84, 0.0), "left": (1.0, 0.5, 0.0), "bottom": (0.5, 0.0, 0.5),
}


def test_names_and_colours_of_cube_materials_read_back_through_xcaf(tmp_path):
    """Issue 11: a cube with one group per face is ONE solid (polygons sewn per object,
    here the whole file), its groups the names of its faces, its materials their
    colours."""
    out = tmp_path / "cube.step"
    summary = step.export(SPEC / "cube-materials.obj", out)
    assert (summary.faces, summary.solids, summary.parts) == (6, 1, 1)
    tree = read_step_tree(out, subshapes=True, subshape_names=True)
    assert [t[:2] for t in tree if t[0] < 2] == [(0, "cube-materials"), (1, "polygons")]
    got = {name: col for depth, name, col in tree if depth == 2}
    assert set(got) == set(CUBE_COLOURS)
    for name, rgb in CUBE_COLOURS.items():
        assert got[name] == pytest.approx(rgb, abs=1e-6), name


def test_objects_become_parts_named_by_them_with_group_face_names(tmp_path):
    text = (
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
        "o wheel\ng rim\nf 1 2 3 4\ng hub\nf 1 2 6 5\n"
        "o frame\ng rim\nf 4 3 2 1\n")
    doc = wfbridge.loads(text)
    out = tmp_path / "a.step"
    s = step.export(doc, out)
    assert (s.faces, s.shells, s.parts) == (3, 1, 2)
    tree = read_step_tree(out, subshapes=True, subshape_names=True)
    assert [(d, n) for d, n, _ in tree] == [(0, "wfbridge"), (1, "wheel"), (2, "rim"),
                                            (2, "hub"), (1, "frame"), (2, "rim")]


def test_mixed_materials_in_one_part_colour_the_faces(tmp_path):
    mtl = tmp_path / "m.mtl"
    mtl.write_text("newmtl a\nKd 1 0 0\nnewmtl b\nKd 0 0 1\n")
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
                   "usemtl a\nf 1 2 3 4\nusemtl b\nf 2 5 6 3\n")
    out = tmp_path / "m.step"
    summary = step.export(obj, out)
    assert (summary.faces, summary.shells, summary.parts) == (2, 1, 1)
    tree = read_step_tree(out, subshapes=True)
    part = [t for t in tree if t[0] == 1]
    assert [n for _, n, _ in part] == ["polygons"]
    subs = {c for d, n, c in tree if n == "<sub>"}
    assert subs == {(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)}


def test_missing_material_library_is_a_warning_not_a_failure(tmp_path):
    text = (SPEC / "cube-materials.obj").read_text().replace("master.mtl", "nowhere.mtl")
    obj = tmp_path / "c.obj"
    obj.write_text(text)
    report = wfbridge.Report()
    summary = step.export(obj, tmp_path / "c.step", report=report)
    assert summary.faces == 6
    assert report.has(Code.BREP_MATERIAL_LIBRARY)
    assert not report.errors
    d = next(d for d in report if d.code == Code.BREP_MATERIAL_LIBRARY)
    assert d.location.line == 2
    names = {n for _, n, _ in read_step_tree(tmp_path / "c.step", subshapes=True,
                                              subshape_names=True)}
    assert "front" in names


def test_interface_static_and_messenger_unchanged_by_every_writer(tmp_path):
    from OCP.Message import Message

    before = step.static_values(STATICS)
    levels = [p.GetTraceLevel() for p in Message.DefaultMessenger_s().Printers()]
    src = SPEC / "trimmed-nurbs.obj"
    step.export(src, tmp_path / "a.step", schema="AP242", units="m")
    step.export(src, tmp_path / "b.stp", schema="AP203", units="in")
    step.export(src, tmp_path / "c.igs", units="ft")
    step.export(src, tmp_path / "d.brep")
    assert step.static_values(STATICS) == before
    assert [p.GetTraceLevel() for p in Message.DefaultMessenger_s().Printers()] == levels


def test_interface_static_restores_after_an_error():
    before = step.static_values(["write.step.schema", "write.step.unit"])
    with pytest.raises(RuntimeError, match="boom"):
        with step.interface_static({"write.step.schema": "AP242DIS", "write.step.unit": "M"}):
            assert step.static_values(["write.step.unit"])["write.step.unit"] != \
                before["write.step.unit"]
            raise RuntimeError("boom")
    assert step.static_values(["write.step.schema", "write.step.unit"]) == before
    with pytest.raises(ConversionError):
        with step.interface_static({"no.such.setting": 1}):
            pass
    assert step.static_values(["write.step.schema", "write.step.unit"]) == before


@pytest.mark.parametrize("schema, marker", [("AP214", "AUTOMOTIVE_DESIGN"),
                                            ("AP242", "AP242_MANAGED_MODEL_BASED_3D"),
                                            ("AP203", "CONFIG_CONTROL_DESIGN")])
def test_schema_is_written(schema, marker, tmp_path):
    out = tmp_path / "s.step"
    step.export(SPEC / "trimmed-nurbs.obj", out, schema=schema)
    assert marker in out.read_text()
    assert len(faces_of(read_step(out))) == 1


@pytest.mark.parametrize("units, marker", [
    ("mm", "SI_UNIT(.MILLI.,.METRE.)"), ("m", "SI_UNIT($,.METRE.)"),
    ("cm", "SI_UNIT(.CENTI.,.METRE.)"), ("in", "CONVERSION_BASED_UNIT('INCH'"),
])
def test_units_are_declared_and_numbers_written_unscaled(units, marker, tmp_path):
    out = tmp_path / "u.step"
    step.export(SPEC / "cube.obj", out, units=units)
    text = out.read_text()
    assert marker in text
    assert "CARTESIAN_POINT('',(0.,2.,2.))" in text


def test_iges_and_brep_outputs_read_back(tmp_path):
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.IGESControl import IGESControl_Reader
    from OCP.TopoDS import TopoDS_Shape

    src = SPEC / "two-trim-regions.obj"
    s = step.export(src, tmp_path / "t.igs")
    assert s.format == "iges" and s.faces == 2
    r = IGESControl_Reader()
    assert r.ReadFile(str(tmp_path / "t.igs")) == IFSelect_ReturnStatus.IFSelect_RetDone
    r.TransferRoots()
    assert len(faces_of(r.OneShape())) == 2
    s = step.export(src, tmp_path / "t.brep")
    assert s.format == "brep"
    shape = TopoDS_Shape()
    assert BRepTools.Read_s(shape, str(tmp_path / "t.brep"), BRep_Builder())
    assert len(faces_of(shape)) == 2


def test_options_polygons_off_and_sew_tolerance(tmp_path):
    s = step.export(SPEC / "cube.obj", tmp_path / "a.step")
    assert (s.faces, s.shells, s.solids) == (6, 1, 1)
    with pytest.raises(ConversionError) as info:
        step.export(SPEC / "cube.obj", tmp_path / "b.step", polygons=False)
    assert info.value.code == Code.BREP_EMPTY and not (tmp_path / "b.step").exists()
    # merge-group.obj's gap is 0.066: a sewing tolerance below it leaves two faces
    s = step.export(SPEC / "merge-group.obj", tmp_path / "c.step", sew_tolerance=0.01)
    assert (s.faces, s.shells) == (2, 0)
    s = step.export(SPEC / "merge-group.obj", tmp_path / "d.step")
    assert (s.faces, s.shells) == (2, 1)


def test_summary_line_and_counts(tmp_path):
    report = wfbridge.Report()
    s = step.export(SPEC / "connectivity-as-printed.obj", tmp_path / "x.step", report=report)
    assert s.diagnostics == len(report) and s.warnings == len(report.warnings)
    line = str(s)
    assert line.startswith(str(tmp_path / "x.step"))
    assert "2 faces, 0 shells, 0 solids" in line and f"{len(report)} diagnostics" in line


def test_bad_arguments_and_write_failures(tmp_path):
    doc = wfbridge.read(SPEC / "square.obj")
    with pytest.raises(ValueError, match="format"):
        step.export(doc, tmp_path / "x.stl")
    with pytest.raises(ValueError, match="schema"):
        step.export(doc, tmp_path / "x.step", schema="AP999")
    with pytest.raises(ValueError, match="units"):
        step.export(doc, tmp_path / "x.step", units="furlong")
    report = wfbridge.Report()
    for name in ("x.step", "x.igs", "x.brep"):
        with pytest.raises(WfbridgeError) as info:
            step.export(doc, tmp_path / "missing-dir" / name, report=report)
        assert info.value.code == Code.FILE_UNWRITABLE
    assert sum(d.code == Code.FILE_UNWRITABLE for d in report) == 3


def test_export_does_not_change_the_document(tmp_path):
    doc = wfbridge.read(SPEC / "legacy-bezier-patch-211.obj")
    text = doc.dumps()
    s = step.export(doc, tmp_path / "l.step")
    assert s.faces == 1
    assert doc.dumps() == text and len(doc.legacy) == 1


def test_special_curves_and_points_reach_step_as_free_edges_and_vertices(tmp_path):
    """STEP has no INTERNAL edges in a face: scrv and sp are written beside the face."""
    import numpy as np
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_INTERNAL, TopAbs_VERTEX
    from OCP.TopoDS import TopoDS

    from wfbridge.converters.cadexport import brep

    doc = wfbridge.read(SPEC / "trim-special-curve.obj")
    out = tmp_path / "s.step"
    step.export(doc, out)
    shape = read_step(out)
    (face,) = faces_of(shape)
    (edge,) = brep.explore(shape, TopAbs_EDGE, TopAbs_FACE)
    c = BRepAdaptor_Curve(TopoDS.Edge_s(edge))
    assert (c.FirstParameter(), c.LastParameter()) == pytest.approx((4.2, 9.7))
    t = np.linspace(4.2, 9.7, 23)
    uv = doc.curves2d[1].evaluate(t)
    on = doc.surfaces[0].evaluate(uv[:, 0], uv[:, 1])   # S(C2(t)): the same parameter
    got = np.array([[q.X(), q.Y(), q.Z()] for q in (c.Value(float(x)) for x in t)])
    assert np.max(np.linalg.norm(got - on, axis=1)) < 1e-6
    assert brep.check_shape(shape) == []

    doc = wfbridge.read(SPEC / "trim-special-points.obj")
    step.export(doc, out)
    shape = read_step(out)
    (vert,) = brep.explore(shape, TopAbs_VERTEX, TopAbs_EDGE)
    p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(vert))
    ref = doc.surfaces[0].evaluate([0.2], [0.95])[0]
    assert np.linalg.norm(ref - [p.X(), p.Y(), p.Z()]) < 1e-9
    # .brep keeps them inside the face, as INTERNAL sub-shapes
    step.export(doc, tmp_path / "s.brep")
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    back = TopoDS_Shape()
    BRepTools.Read_s(back, str(tmp_path / "s.brep"), BRep_Builder())
    (face,) = faces_of(back)
    assert [v.Orientation() for v in brep.explore(face, TopAbs_VERTEX, TopAbs_EDGE)] == \
        [TopAbs_INTERNAL]


def test_concurrent_exports_in_threads_keep_their_own_settings(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    before = step.static_values(STATICS)
    jobs = [("AP242", "m", "AP242_MANAGED_MODEL_BASED_3D", "SI_UNIT($,.METRE.)"),
            ("AP214", "mm", "AUTOMOTIVE_DESIGN", "SI_UNIT(.MILLI.,.METRE.)")] * 3

    def run(k):
        schema, units, _, _ = jobs[k]
        out = tmp_path / f"t{k}.step"
        step.export(SPEC / "two-trim-regions.obj", out, schema=schema, units=units)
        return out.read_text()

    with ThreadPoolExecutor(max_workers=3) as pool:
        texts = list(pool.map(run, range(len(jobs))))
    for (_, _, schema_marker, unit_marker), text in zip(jobs, texts, strict=True):
        assert schema_marker in text and unit_marker in text
    assert step.static_values(STATICS) == before


def test_validate_options_and_the_exporter_table():
    from wfbridge.converters.cadexport import step

    assert step.check_options is step.validate_options
    assert step.validate_options("a.STP", schema="ap242", units="MM") == ("step", "AP242", "mm")
    assert set(step.FORMATS.values()) == set(step.EXPORTERS)
