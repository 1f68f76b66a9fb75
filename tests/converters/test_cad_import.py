"""CAD -> OBJ 3.0 import (wfbridge.converters.cadimport): STEP -> OBJ -> STEP round
trips of build123d models, exactness of every surface and trim against the CAD
faces, names, colours, units, options and bad input."""

from __future__ import annotations

import os

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference import cad_models as m
from wfbridge.converters import cadimport
from wfbridge.converters.cadexport import step
from wfbridge.diagnostics import Code, ConversionError, ObjFileError

pytest.importorskip("OCP")
pytest.importorskip("build123d")

NAMES = ["box", "filleted_box_hole", "revolved_torus_sphere", "loft", "sweep",
         "threaded_bolt", "assembly"]


@pytest.fixture(scope="module")
def cad(tmp_path_factory):
    """name -> (STEP path, original shape read back with STEPControl_Reader)."""
    from build123d import export_step

    folder = tmp_path_factory.mktemp("cad")
    out = {}
    for name, shape in m.models().items():
        path = folder / f"{name}.step"
        assert export_step(shape, str(path))
        out[name] = (path, m.read_step(path))
    return out


@pytest.mark.parametrize("name", NAMES)
def test_step_obj_step(cad, name, tmp_path):
    """STEP -> OBJ -> STEP: same faces, shells and solids, every face valid, area and
    volume to 1e-6 relative."""
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID

    path, s1 = cad[name]
    obj = tmp_path / f"{name}.obj"
    summary = cadimport.import_cad(path, obj)
    assert summary.errors == 0
    doc = wfbridge.read(obj)                         # strict: the file is clean
    assert wfbridge.check(doc).ok
    assert len(doc.surfaces) == m.count(s1, TopAbs_FACE) == summary.stats.faces
    back = tmp_path / f"{name}-back.step"
    exported = step.export(doc, back)
    assert exported.errors == 0, list(doc.report)
    s2 = m.read_step(back)
    for kind in (TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID):
        assert m.count(s2, kind) == m.count(s1, kind)
    assert m.invalid_faces(s2) == 0
    a1, v1 = m.area_volume(s1)
    _, v2 = m.area_volume(s2)
    # every face's area comes back to 1e-6 by at least one of two independent
    # integrations (BRepGProp, Green's theorem); faces paired in order of area (an
    # assembly's parts may come back in another order)
    for (g1, q1), (g2, q2) in zip(sorted(m.face_areas(s1)), sorted(m.face_areas(s2)),
                                  strict=True):
        assert abs(g2 - g1) <= 1e-6 * abs(g1) or abs(q2 - q1) <= 1e-6 * abs(q1), (
            g1, g2, q1, q2)
    assert abs(v2 - v1) <= 1e-6 * abs(v1)
    assert a1 > 0


@pytest.mark.parametrize("name", NAMES)
def test_surfaces_and_trims_lie_on_the_cad_faces(cad, name):
    """Independent of the export: every OBJ surface point lies on its CAD face's
    surface, every trim/hole point on that face's boundary."""
    path, s1 = cad[name]
    doc = cadimport.read_cad(path)
    faces = m.faces_in_import_order(s1)
    assert len(faces) == len(doc.surfaces)
    worst = []
    for surf in doc.surfaces:
        pts = surf.evaluate(*m.grid(surf))
        size = max(1.0, float(np.ptp(pts, axis=0).max()))
        bound = m.piece_points(doc, surf)
        # the CAD face it came from: the one it lies on, bounded by its trims
        dist = [float(m.surface_distance(f, pts).max()) / size for f in faces]
        found = [i for i in np.argsort(dist) if dist[i] <= 1e-9
                 and m.on_boundary(faces[i], bound, 1e-6 * size)]
        assert found, f"no CAD face under surface {len(worst) + 1}"
        worst.append(dist[found[0]])
    assert max(worst) <= 1e-12


def test_connectivity_and_merging_groups(cad):
    """Every edge shared by two faces is a con; each shell one mg; the con sides
    meet on their surfaces."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_SHELL

    path, s1 = cad["filleted_box_hole"]
    doc = cadimport.read_cad(path)
    # closed edges (the hole's circles) are split in two: one con per half
    assert len(doc.connections) == m.count(s1, TopAbs_EDGE) + 2
    groups = {s.state.merge_group for s in doc.surfaces}
    assert groups == {1} and m.count(s1, TopAbs_SHELL) == 1
    assert all(s.state.merge_resolution > 0 for s in doc.surfaces)
    c2 = doc.curves2d
    for c in doc.connections:
        for q in (0.0, 0.5, 1.0):
            t1 = c.q0_1 + q * (c.q1_1 - c.q0_1)
            uv1 = c2[c.curve1].evaluate([t1])[0]
            p1 = doc.surfaces[c.surf1].evaluate([uv1[0]], [uv1[1]])[0]
            if q in (0.0, 1.0):
                t2 = c.q0_2 + q * (c.q1_2 - c.q0_2)
                uv2 = c2[c.curve2].evaluate([t2])[0]
                p2 = doc.surfaces[c.surf2].evaluate([uv2[0]], [uv2[1]])[0]
                assert np.linalg.norm(p1 - p2) <= 1e-9


def test_names_and_colours(cad, tmp_path):
    """Part names become g, the sub-assembly an o, colours usemtl + a .mtl; the
    export reads them back into the same XCAF names and colours."""
    from wfbridge.converters.cadimport import sources

    path, _ = cad["assembly"]
    obj = tmp_path / "assy.obj"
    summary = cadimport.import_cad(path, obj)
    assert summary.mtl is not None and os.path.isfile(summary.mtl)
    doc = wfbridge.read(obj)
    seen = {(s.state.groups, s.state.object, s.state.material) for s in doc.surfaces}
    names = {(g[0], o) for g, o, _ in seen}
    assert names == {("plate", None), ("pin", "sub"), ("cone", "sub")}
    mats = {g[0]: mat for g, _, mat in seen}
    assert mats["cone"] == "default"
    from wfbridge.converters import mtl

    colours = mtl.material_colours(doc)
    assert np.allclose(colours[mats["plate"]], (0.8, 0.1, 0.1), atol=1e-6)
    assert np.allclose(colours[mats["pin"]], (0.1, 0.2, 0.9), atol=1e-6)
    assert "default" not in colours
    back = tmp_path / "assy-back.step"
    step.export(doc, back)
    parts = {p.name: p for p in sources.read_parts(str(back), "step")}
    assert set(parts) == {"plate", "pin", "cone"}
    assert parts["pin"].object == "sub" and parts["plate"].object is None
    assert np.allclose(parts["plate"].colour, (0.8, 0.1, 0.1), atol=1e-6)
    assert np.allclose(parts["pin"].colour, (0.1, 0.2, 0.9), atol=1e-6)
    assert parts["cone"].colour is None


def test_name_with_white_space_is_changed_with_a_warning():
    from build123d import Box

    b = Box(1, 2, 3)
    b.label = "base plate"
    doc = cadimport.from_shape(b)
    assert doc.surfaces[0].state.groups == ("base_plate",)
    assert doc.report.has(Code.IMPORT_NAME_CHANGED)


def test_sphere_poles_give_an_untrimmed_exact_surface():
    """A whole sphere: one surf with no trim (its range is the face, the sides at
    the poles degenerate), exact on the sphere."""
    from build123d import Sphere

    sphere = Sphere(5)
    doc = cadimport.from_shape(sphere)
    (surf,) = doc.surfaces
    assert surf.loops == [] and surf.rational
    face = m.faces_in_import_order(sphere.wrapped)[0]
    pts = surf.evaluate(*m.grid(surf, 11))
    assert m.surface_distance(face, pts).max() <= 1e-12 * 10
    assert np.allclose(np.linalg.norm(pts, axis=1), 5.0, rtol=1e-14)


def test_sphere_exports_back(tmp_path):
    from build123d import Sphere

    doc = cadimport.from_shape(Sphere(5))
    summary = step.export(doc, tmp_path / "sphere.step")
    assert summary.faces == 1 and summary.errors == 0


def test_units_scale_step_and_say_so(cad):
    path, _ = cad["box"]
    mm = cadimport.read_cad(path)
    metres = cadimport.read_cad(path, units="m")
    assert np.allclose(metres.v[:, :3], mm.v[:, :3] / 1000.0, rtol=1e-15, atol=0)
    assert "units: m " in metres.dumps().splitlines()[0]
    with pytest.raises(ValueError):
        cadimport.read_cad(path, units="furlong")


def test_tolerance_sets_the_merge_resolution(cad):
    path, _ = cad["box"]
    doc = cadimport.read_cad(path, tolerance=0.01)
    assert {s.state.merge_resolution for s in doc.surfaces} == {0.01}


def test_iges_and_brep_files(cad, tmp_path):
    from OCP.BRepTools import BRepTools
    from OCP.IGESControl import IGESControl_Writer
    from OCP.TopAbs import TopAbs_FACE

    _, shape = cad["filleted_box_hole"]
    brep_path = tmp_path / "part.brep"
    assert BRepTools.Write_s(shape, str(brep_path))
    iges_path = tmp_path / "part.igs"
    w = IGESControl_Writer("MM", 1)
    w.AddShape(shape)
    w.ComputeModel()
    assert w.Write(str(iges_path))
    n = m.count(shape, TopAbs_FACE)
    for p in (brep_path, iges_path):
        doc = cadimport.read_cad(p)
        assert len(doc.surfaces) == n and doc.report.ok


def test_free_edges_and_vertices_become_curv_and_points():
    from build123d import Compound, Edge, Vertex

    line = Edge.make_line((0, 0, 0), (1, 2, 3))
    arc = Edge.make_circle(2.0)
    doc = cadimport.from_shape(Compound([line, arc, Vertex(4, 5, 6)]))
    assert len(doc.curves) == 2 and len(doc.points) == 1
    assert np.allclose(doc.curves[0].evaluate([doc.curves[0].range[1]]), [[1, 2, 3]])
    c = doc.curves[1]
    t = np.linspace(*c.range, 9)
    assert np.allclose(np.linalg.norm(c.evaluate(t), axis=1), 2.0, rtol=1e-14)


def test_cadquery_objects():
    cq = pytest.importorskip("cadquery")
    assy = cq.Assembly(name="root")
    assy.add(cq.Workplane().box(1, 2, 3), name="block", color=cq.Color(0.2, 0.4, 0.6))
    doc = cadimport.from_shape(assy)
    assert len(doc.surfaces) == 6
    assert {s.state.groups for s in doc.surfaces} == {("block",)}
    assert len(cadimport.from_shape(cq.Workplane().sphere(2)).surfaces) == 1


def test_offset_surface_is_exact_only_on_request():
    """A B-spline offset surface has no exact NURBS form: an error and no face by
    default, an approximation with a warning when asked."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.Geom import Geom_OffsetSurface

    loft = m.models()["loft"]
    base = next(f for f in loft.faces() if
                BRep_Tool.Surface_s(f.wrapped).DynamicType().Name() == "Geom_BSplineSurface")
    surf = BRep_Tool.Surface_s(base.wrapped)
    offset = Geom_OffsetSurface(surf, 0.5)
    u0, u1, v0, v1 = surf.Bounds()
    face = BRepBuilderAPI_MakeFace(offset, u0, u1, v0, v1, 1e-7).Face()
    doc = cadimport.from_shape(face)
    assert doc.surfaces == [] and doc.report.has(Code.IMPORT_SURFACE_INEXACT)
    approx = cadimport.from_shape(face, approximate=True)
    (s,) = approx.surfaces
    assert approx.report.ok and approx.report.has(Code.IMPORT_SURFACE_INEXACT)
    pts = s.evaluate(*m.grid(s))
    assert m.surface_distance(face, pts).max() <= 1e-5


def test_bad_input_is_a_diagnostic(tmp_path):
    with pytest.raises(ConversionError) as e:
        cadimport.read_cad(tmp_path / "part.dwg")
    assert e.value.code == Code.IMPORT_READ_FAILED
    with pytest.raises(ConversionError) as e:
        cadimport.read_cad(tmp_path / "missing.step")
    assert e.value.code == Code.IMPORT_READ_FAILED
    junk = tmp_path / "junk.step"
    junk.write_text("this is not STEP\n")
    with pytest.raises(ConversionError) as e:
        cadimport.read_cad(junk)
    assert e.value.code == Code.IMPORT_READ_FAILED and str(junk) in str(e.value)
    with pytest.raises(TypeError):
        cadimport.from_shape(42)


def test_output_is_not_the_input(cad, tmp_path):
    path, _ = cad["box"]
    copy = tmp_path / "box.step"
    copy.write_bytes(path.read_bytes())
    with pytest.raises(ObjFileError) as e:
        cadimport.import_cad(copy, copy)
    assert e.value.code == Code.OUTPUT_IS_INPUT
    assert copy.read_bytes() == path.read_bytes()


def _open_edges(doc) -> int:
    """Triangle edges used by one triangle only, after tessellating the document
    (converters.tessellate welds the seams given by con and mg)."""
    from collections import Counter

    pytest.importorskip("pythoncdt")
    from dataclasses import replace

    from wfbridge.converters.mesh import tessellate
    from wfbridge.limits import DEFAULT_LIMITS

    # a correctness test: the document's time budget must not decide the result on a
    # loaded machine (the budget itself is tested in tests/regressions)
    limits = replace(DEFAULT_LIMITS, max_document_seconds=600.0)
    mesh = tessellate.tessellate_document(doc, triangulate=True, limits=limits).document
    edges: Counter = Counter()
    for f in mesh.faces:
        idx = np.asarray(f[:, 0])
        for a, b in zip(idx, np.roll(idx, -1), strict=True):
            edges[(min(a, b), max(a, b))] += 1
    return sum(1 for n in edges.values() if n == 1)


@pytest.mark.parametrize("name", ["box", "filleted_box_hole", "threaded_bolt"])
def test_tessellation_is_watertight(cad, name):
    """STEP -> OBJ -> tessellate: the mesh of a closed solid has no open edge."""
    path, _ = cad[name]
    assert _open_edges(cadimport.read_cad(path)) == 0


@pytest.mark.parametrize("which", ["torus", "cone"])
def test_tessellation_of_torus_and_cone_is_watertight(which):
    from build123d import Cone, Torus

    shape = Torus(10, 2) if which == "torus" else Cone(3, 1, 5)
    assert _open_edges(cadimport.from_shape(shape)) == 0


def test_face_colours_come_back(tmp_path):
    """Faces of one part with different materials: the export colours them as
    sub-shapes, the import gives each face its own usemtl again."""
    from build123d import Box

    text = cadimport.from_shape(Box(1, 2, 3)).dumps()
    lines, n = [], 0
    for line in text.splitlines():
        if line.startswith("surf "):   # the first face red, the others blue
            lines.append(f"usemtl {'red' if n == 0 else 'blue'}")
            n += 1
        lines.append(line)
    (tmp_path / "c.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    obj = tmp_path / "c.obj"
    obj.write_text("mtllib c.mtl\n" + "\n".join(lines) + "\n")
    doc = wfbridge.read(obj)
    step.export(doc, tmp_path / "c.step")
    back = cadimport.read_cad(tmp_path / "c.step")
    mats = [s.state.material for s in back.surfaces]
    assert mats.count("colour_ff0000") == 1 and mats.count("colour_0000ff") == 5


def test_a_step_file_in_inches_is_read_in_the_units_asked(tmp_path):

    doc = wfbridge.read(SPEC / "cube.obj")            # a 2 x 2 x 2 cube
    step.export(doc, tmp_path / "cube.step", units="in")
    mm = cadimport.read_cad(tmp_path / "cube.step")
    assert np.allclose(np.ptp(mm.v[:, :3], axis=0), 50.8, rtol=1e-14)
    inch = cadimport.read_cad(tmp_path / "cube.step", units="in")
    assert np.allclose(np.ptp(inch.v[:, :3], axis=0), 2.0, rtol=1e-14)


def test_an_occt_failure_on_one_face_is_a_diagnostic(monkeypatch):
    """An OCCT exception while one face is converted: that face is left out with
    IMPORT_NOT_CONVERTED, the others are written."""
    from build123d import Box
    from OCP.Standard import Standard_Failure

    from wfbridge.converters.cadimport import geometry

    real, calls = geometry.curve2d, []

    def failing(c2d, first, last):
        calls.append(1)
        if len(calls) == 1:
            raise Standard_Failure("boom")
        return real(c2d, first, last)

    monkeypatch.setattr(geometry, "curve2d", failing)
    doc = cadimport.from_shape(Box(1, 2, 3))
    assert len(doc.surfaces) == 5
    (err,) = doc.report.errors
    assert err.code == Code.IMPORT_NOT_CONVERTED and err.location.element == "face 1"


def test_tolerance_is_in_the_units_of_the_obj(cad):
    path, _ = cad["box"]
    doc = cadimport.read_cad(path, units="m", tolerance=1e-5)
    assert {s.state.merge_resolution for s in doc.surfaces} == {1e-5}
    default = cadimport.read_cad(path, units="m")
    (res,) = {s.state.merge_resolution for s in default.surfaces}
    assert res == pytest.approx(1e-10, rel=1e-12)     # the shell's 1e-7 mm


def test_import_command_and_batch_import(cad, tmp_path, capsys):
    """`wfbridge import` and `wfbridge batch import` run the same job: an exact OBJ
    whose .mtl is named after the final OBJ (not after the temporary the command
    writes through), and an export of it back."""
    from wfbridge.cli import main

    path, _ = cad["assembly"]
    out = tmp_path / "asm.obj"
    assert main(["import", str(path), str(out)]) == 0
    text = out.read_text()
    assert "mtllib asm.mtl" in text and (tmp_path / "asm.mtl").is_file()
    assert not [p for p in tmp_path.iterdir() if ".wfb-" in p.name]
    assert wfbridge.check(wfbridge.read(out)).ok
    assert main(["import", str(path), str(tmp_path / "x.ply")]) == 2      # OBJ only
    assert main(["import", str(path), str(out), "--units", "parsec"]) == 2
    src = tmp_path / "cad"
    src.mkdir()
    (src / "a.step").write_bytes(path.read_bytes())
    (src / "ignored.txt").write_text("not CAD")
    capsys.readouterr()
    assert main(["batch", "import", str(src), "-o", str(tmp_path / "objs"), "--jobs", "1",
                 "--no-progress", "--units", "cm", "--html", str(tmp_path / "r.html"),
                 "--no-thumbnails"]) == 0
    objs = sorted(p.name for p in (tmp_path / "objs").iterdir())
    assert objs == ["a.mtl", "a.obj"], objs
    assert "units: cm" in (tmp_path / "objs" / "a.obj").read_text().splitlines()[0]
    page = (tmp_path / "r.html").read_text()
    assert "a.step" in page and "<table" in page
