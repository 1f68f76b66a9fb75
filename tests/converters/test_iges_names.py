"""Issue 11: names in IGES. IGES has no assembly: each part is written as its own group
entity (402) named by the part (entity label and a 406 form 15 name property), so that
OCCT's ``IGESCAFControl_Reader`` finds every part name (and colour) that the STEP export
has; face names are written as labels of their face entities (510)."""

from __future__ import annotations

import pytest

from tests.reference.brep import faces_of, is_valid, read_iges, read_step_tree
from wfbridge.converters.cadexport import step

pytest.importorskip("OCP")

SQUARE = "v {x} 0 0\nv {x1} 0 0\nv {x1} 1 0\nv {x} 1 0\n"
# two objects of polygons (one with two groups: face names) and a free-form part
TEXT = ("mtllib m.mtl\n"
        "o widget\n" + SQUARE.format(x=0, x1=1) + "v 0 0 1\nv 1 0 1\n"
        "usemtl red\ng top\nf 1 2 3 4\ng side\nf 1 2 6 5\n"
        "o gadget\n" + SQUARE.format(x=3, x1=4) + "usemtl blue\ng lid\nf 7 8 9 10\n"
        "o patch\ng skin\nusemtl red\n"
        "v 6 0 0\nv 7 0 0\nv 6 1 0\nv 7 1 1\n"
        "cstype bspline\ndeg 1 1\nsurf 0 1 0 1 11 12 13 14\n"
        "parm u 0 0 1 1\nparm v 0 0 1 1\nend\n")
RED, BLUE = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)


@pytest.fixture
def exported(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    obj = tmp_path / "m.obj"
    obj.write_text(TEXT)
    out = {}
    for fmt in ("step", "igs"):
        out[fmt] = tmp_path / f"m.{fmt}"
        step.export(obj, out[fmt])
    return out


def _leaves(tree):
    """{name: colour} of the labels with no deeper label after them (the parts)."""
    out = {}
    for i, (depth, name, colour) in enumerate(tree):
        if i + 1 == len(tree) or tree[i + 1][0] <= depth:
            out[name] = colour
    return out


def test_iges_part_names_and_colours_are_found_by_the_xcaf_reader(exported):
    iges = read_step_tree(exported["igs"], iges=True)
    step_parts = _leaves(read_step_tree(exported["step"]))
    assert set(step_parts) == {"widget", "gadget", "skin"}
    got = {name: colour for _, name, colour in iges}
    assert set(got) == set(step_parts)
    assert got["widget"] == pytest.approx(RED) and got["gadget"] == pytest.approx(BLUE)
    assert got["skin"] == pytest.approx(RED)
    shape = read_iges(exported["igs"])
    assert len(faces_of(shape)) == 4 and is_valid(shape)


def test_iges_face_names_are_labels_of_their_face_entities(exported):
    text = exported["igs"].read_text()
    directory = [ln for ln in text.splitlines() if ln[72:73] == "D"]
    labels = {(ln[:8].strip(), ln[56:64].strip()) for ln in directory[1::2]}
    for face in ("top", "side", "lid"):
        assert ("510", face) in labels
    for part in ("widget", "gadget"):
        assert ("402", part) in labels
    names = [ln for ln in text.splitlines() if ln.startswith("406,")]
    for name in ("top", "side", "lid", "widget", "gadget", "skin"):
        assert any(f"{len(name)}H{name};" in ln for ln in names), name
