"""build123d and cadquery objects from documents; shapes passing between the two
libraries in one process (build123d 0.12 and cadquery 2.8 share OCP 7.9.3)."""

from __future__ import annotations

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import occ_face_area, read_step_tree
from wfbridge.converters import brep, cad

b3d = pytest.importorskip("build123d")
cq = pytest.importorskip("cadquery")

CUBE = {"front": (1.0, 0.0, 0.0), "back": (0.0, 0.0, 1.0), "right": (0.0, 1.0, 0.0),
        "top": (1.0, 0.84, 0.0), "left": (1.0, 0.5, 0.0), "bottom": (0.5, 0.0, 0.5)}


def test_to_build123d_keeps_labels_and_colours():
    doc = wfbridge.read(SPEC / "cube-materials.obj")
    part = cad.to_build123d(doc)
    assert isinstance(part, b3d.Compound) and part.label == "cube-materials"
    got = {c.label: c.color for c in part.children}
    assert set(got) == set(CUBE)
    for name, rgb in CUBE.items():
        assert tuple(got[name])[:3] == pytest.approx(rgb, abs=1e-6)
    assert part.area == pytest.approx(24.0)
    assert len(part.faces()) == 6 and part.is_valid


def test_to_build123d_objects_and_mixed_materials(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 0 0\nnewmtl b\nKd 0 1 0\n")
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 5 5 5\n"
                   "o body\ng g1\nusemtl a\nf 1 2 3\np 4\nusemtl b\nl 1 4\n")
    part = cad.to_build123d(wfbridge.read(obj))
    (body,) = part.children
    assert body.label == "body"
    (g1,) = body.children
    assert g1.label == "g1"
    kids = {c.label: tuple(c.color)[:3] for c in g1.children}
    # face (a), polyline (b), point (a): shapes in the order f, l, p
    assert kids == {"g1:1": pytest.approx((1, 0, 0)), "g1:2": pytest.approx((0, 1, 0)),
                    "g1:3": pytest.approx((1, 0, 0))}


def test_to_cadquery_assembly_keeps_names_and_colours(tmp_path):
    doc = wfbridge.read(SPEC / "cube-materials.obj")
    assy = cad.to_cadquery(doc)
    assert isinstance(assy, cq.Assembly) and assy.name == "cube-materials"
    got = {c.name: c.color.toTuple()[:3] for c in assy.children}
    for name, rgb in CUBE.items():
        assert got[name] == pytest.approx(rgb, abs=1e-6)
    out = tmp_path / "cq.step"
    assy.export(str(out))
    names = {n for _, n, _ in read_step_tree(out)}
    assert set(CUBE) <= names


def test_exact_trimmed_face_passes_between_the_libraries():
    doc = wfbridge.read(SPEC / "trimmed-nurbs.obj")
    part = cad.to_build123d(doc)
    area = occ_face_area(part.faces()[0].wrapped)
    as_cq = cad.to_cadquery_shape(part)
    assert isinstance(as_cq, cq.Shape) and as_cq.isValid()
    assert as_cq.wrapped.IsSame(part.wrapped)
    back = cad.to_build123d_shape(as_cq)
    assert isinstance(back, b3d.Shape)
    assert occ_face_area(back.faces()[0].wrapped) == pytest.approx(area, rel=1e-14)


def test_solids_work_in_the_other_library():
    cube = cad.to_cadquery(wfbridge.read(SPEC / "cube.obj")).toCompound()
    solid = cad.to_build123d_shape(cube).solids()[0]
    cut = solid - b3d.Pos(1, 1, 1) * b3d.Box(1, 1, 10)   # build123d boolean on our solid
    assert cut.volume == pytest.approx(8.0 - 2.0)
    back = cad.to_cadquery_shape(cut)                     # and the result in cadquery
    assert back.isValid() and back.Volume() == pytest.approx(6.0)
    fillet = cq.Workplane().add(back).edges("|Z").fillet(0.1)
    assert fillet.val().isValid() and fillet.val().Volume() < 6.0


def test_export_step_from_a_document(tmp_path):
    s = cad.export_step(wfbridge.read(SPEC / "two-trim-regions.obj"), tmp_path / "t.step",
                        schema="AP242")
    assert s.faces == 2 and (tmp_path / "t.step").exists()


def test_report_collects_conversion_diagnostics():
    doc, report = wfbridge.read_lenient(SPEC / "connectivity-as-printed.obj")
    part = cad.to_build123d(doc, report=report)
    assert len(part.faces()) == 2
    assert report.has(wfbridge.Code.BREP_CON_MISMATCH)
    assert brep.check_shape(part.wrapped) == []
