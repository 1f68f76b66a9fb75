"""build123d and cadquery objects from documents; shapes passing between the two
libraries in one process (build123d 0.12 and cadquery 2.8 share OCP 7.9.3)."""

from __future__ import annotations

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import occ_face_area
from wfbridge.converters.cadexport import brep
from wfbridge.converters.cadexport import shapes as cad

b3d = pytest.importorskip("build123d")
cq = pytest.importorskip("cadquery")

CUBE = {"front": (1.0, 0.0, 0.0), "back": (0.0, 0.0, 1.0), "right": (0.0, 1.0, 0.0),
        "top": (1.0, 0.84, 0.0), "left": (1.0, 0.5, 0.0), "bottom": (0.5, 0.0, 0.5)}


def test_to_build123d_keeps_labels_and_colours():
    """The cube's faces are one object (sewn); build123d keeps no per-face label, so the
    part holds one child per group (its faces), labelled and coloured."""
    doc = wfbridge.read(SPEC / "cube-materials.obj")
    part = cad.to_build123d(doc)
    assert isinstance(part, b3d.Compound) and part.label == "cube-materials"
    (poly,) = part.children
    assert poly.label == "polygons"
    got = {c.label: c.color for c in poly.children}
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
    # the face is the object's polygon part "body" (inside the object's node, with
    # the group part g1 holding the polyline and the point)
    kids = {c.label: c for c in body.children}
    assert set(kids) == {"body", "g1"}
    (faces,) = kids["body"].children          # its faces of group g1, material a
    assert faces.label == "g1" and tuple(faces.color)[:3] == pytest.approx((1, 0, 0))
    g1 = {c.label: tuple(c.color)[:3] for c in kids["g1"].children}
    assert g1 == {"g1:1": pytest.approx((0, 1, 0)), "g1:2": pytest.approx((1, 0, 0))}  # l, p


def test_to_cadquery_assembly_keeps_names_and_colours(tmp_path):
    doc = wfbridge.read(SPEC / "cube-materials.obj")
    assy = cad.to_cadquery(doc)
    assert isinstance(assy, cq.Assembly) and assy.name == "cube-materials"
    (poly,) = assy.children
    assert poly.name == "polygons" and len(poly.obj.Solids()) == 1
    names = sorted(poly._subshape_names.values())
    assert names == sorted(CUBE)
    by_name = {poly._subshape_names[f]: poly._subshape_colors[f].toTuple()[:3]
               for f in poly._subshape_names}
    for name, rgb in CUBE.items():
        assert by_name[name] == pytest.approx(rgb, abs=1e-6)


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
