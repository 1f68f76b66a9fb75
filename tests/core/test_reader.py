import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge import Code
from wfbridge.diagnostics import ObjReferenceError, ObjSyntaxError, WfbridgeError


def test_cube_arrays_and_faces():
    doc = wfbridge.read(SPEC / "cube.obj")
    assert doc.v.shape == (8, 4) and doc.v.dtype == np.float64
    assert np.all(doc.v[:, 3] == 1.0)
    assert len(doc.faces) == 6
    assert doc.faces.element(0)[:, 0].tolist() == [0, 1, 2, 3]
    assert np.all(doc.faces.corners[:, 1:] == -1)


def test_negative_references_resolve_against_count_at_that_line():
    doc = wfbridge.read(SPEC / "cube-negative-refs.obj")
    assert [f[:, 0].tolist() for f in doc.faces] == [
        [4 * k, 4 * k + 1, 4 * k + 2, 4 * k + 3] for k in range(6)]


def test_weights_and_vertex_kinds():
    doc = wfbridge.read(SPEC / "rational-bspline-surface.obj")
    assert doc.v[1, 3] == 7.6 and doc.v[0, 3] == 1.0
    assert doc.vt.shape == (9, 3) and doc.vt[8].tolist() == [1.0, 1.0, 0.0]
    s = doc.surfaces[0]
    assert s.cvt.tolist() == list(range(9)) and s.cvn is None
    assert s.rational and s.cstype == "bspline" and s.degree == (2, 2)
    doc = wfbridge.read(SPEC / "vertex-data.obj")
    assert doc.vp.tolist()[0] == [0.21, 3.59, 1.0]  # w defaults to 1
    assert doc.vp_arity.tolist() == [2, 2, 2, 2]


def test_vertex_colours_extension_and_arity():
    doc = wfbridge.read(wfbridge_corpus("forms/vertex-colours.obj"))
    assert doc.v_arity.tolist() == [6, 6, 7, 3]
    assert doc.v_color[0].tolist() == [1, 0, 0]
    assert doc.v[2].tolist() == [1, 1, 0, 0.5] and doc.v_color[2].tolist() == [0, 0, 1]
    assert np.isnan(doc.v_color[3]).all()


def wfbridge_corpus(rel):
    return SPEC.parent / rel


def test_state_recorded_per_element():
    doc = wfbridge.read(SPEC / "cube-materials.obj")
    mats = [doc.states[i].material for i in doc.faces.state]
    assert mats == ["red", "blue", "green", "gold", "orange", "purple"]
    groups = [doc.states[i].groups for i in doc.faces.state]
    assert groups[0] == ("front",) and groups[-1] == ("bottom",)
    doc = wfbridge.read(SPEC / "cube-groups.obj")
    assert doc.states[doc.faces.state[2]].groups == ("right", "cube")
    doc = wfbridge.read(SPEC / "merge-group.obj")
    assert [(s.state.merge_group, s.state.merge_resolution) for s in doc.surfaces] == [
        (1, 0.5), (1, 0.5)]


def test_state_everything():
    doc = wfbridge.read(wfbridge_corpus("forms/state-everything.obj"))
    s = doc.states[doc.faces.state[0]]
    assert s.groups == ("g1", "g2") and s.object == "thing" and s.smoothing == 2
    assert (s.merge_group, s.merge_resolution) == (3, 0.25)
    assert s.material == "red" and s.texture_map == "marble" and s.lod == 5
    assert s.bevel and s.c_interp and s.d_interp
    assert s.ctech == ("cspace", 0.5) and s.stech == ("curv", 0.1, 5.0)
    assert s.mtllib == ("master.mtl", "other.mtl") and s.maplib == ("maps.map",)
    t = doc.states[doc.faces.state[1]]
    assert t.smoothing == 0 and t.merge_group == 0 and t.texture_map is None and not t.bevel
    assert doc.shadow_obj == "shadow" and doc.trace_obj == "trace.obj"


def test_freeform_body_read():
    doc = wfbridge.read(SPEC / "trim-special-points.obj")
    assert len(doc.curves) == 1 and len(doc.curves2d) == 1 and len(doc.surfaces) == 1
    c = doc.curves[0]
    assert c.range == (0.2, 0.9) and c.cv.tolist() == [5, 6, 7, 8][:0] + [1, 2, 3, 4]
    assert c.special_points.tolist() == [0]
    s = doc.surfaces[0]
    assert s.range == (-1.0, 2.5, -2.0, 2.0)
    assert s.parm("u").tolist() == [-1, -1, -1, 2.5, 2.5, 2.5]
    (trim,) = s.trims
    assert [(p.u0, p.u1, p.curve) for p in trim.pieces] == [(0.0, 2.0, 0)]
    assert s.special_points.tolist() == [3]
    doc = wfbridge.read(SPEC / "two-trim-regions.obj")
    regions = doc.surfaces[0].regions()
    assert [(o.pieces[0].curve, [h.pieces[0].curve for h in hs]) for o, hs in regions] == [
        (0, [1]), (2, [3])]


def test_unknown_statement_kept_and_warned():
    doc = wfbridge.loads("v 0 0 0\nvw 1 2 3\n#MRGB 00ff00\nt 0.5\n")
    assert [r.text for r in doc.raw] == ["vw 1 2 3", "t 0.5"]
    assert [d.code for d in doc.report.warnings] == [Code.UNKNOWN_STATEMENT] * 2
    assert "vw 1 2 3\n" in doc.dumps() and "#MRGB 00ff00\n" in doc.dumps()


@pytest.mark.parametrize("text, code, line, col, exc", [
    ("v 1 2 x\n", Code.BAD_NUMBER, 1, 7, ObjSyntaxError),
    ("v 0 0 0\nv 0 0 0\nf 1 2 0\n", Code.REF_ZERO, 3, 7, ObjReferenceError),
    ("v 0 0 0\nf 1 \\\n 1 9\n", Code.REF_OUT_OF_RANGE, 2, 4, ObjReferenceError),
    ("v 1 2\n", Code.ARG_COUNT, 1, 5, ObjSyntaxError),
])
def test_strict_raises_with_location(text, code, line, col, exc):
    with pytest.raises(exc) as info:
        wfbridge.loads(text, path="x.obj")
    d = info.value.diagnostic
    assert (d.code, d.location.path, d.location.line, d.location.col) == (code, "x.obj", line, col)
    assert str(info.value).startswith(f"x.obj:{line}:{col}: error")
    assert isinstance(info.value, WfbridgeError)
    assert isinstance(info.value, ValueError if exc is ObjSyntaxError else IndexError)


def test_lenient_keeps_bad_statements_and_numbering():
    doc, rep = wfbridge.loads_lenient("v 1 2 x\nv 0 0 0\nv 1 0 0\nf 1 2 3\nf 1 2 9\n")
    assert [d.code for d in rep.errors] == [Code.BAD_NUMBER, Code.REF_OUT_OF_RANGE]
    assert len(doc.v) == 3 and np.isnan(doc.v[0, 2])  # numbering kept
    assert len(doc.faces) == 1
    text = doc.dumps()
    assert text.splitlines()[0] == "v 1 2 x" and "f 1 2 9" in text


def test_mixed_forms_lenient_kept_per_corner():
    doc, rep = wfbridge.loads_lenient(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3//1\n")
    assert rep.has(Code.MIXED_FACE_FORMS)
    assert doc.dumps().splitlines()[-1] == "f 1/1/1 2/1/1 3//1"


def test_inside_body_is_error_strict_warning_lenient():
    text = "v 0 0 0\nv 1 0 0\ncstype bezier\ndeg 1\ncurv 0 1 1 2\ng x\nparm u 0 1\nend\n"
    with pytest.raises(ObjSyntaxError):
        wfbridge.loads(text)
    doc, rep = wfbridge.loads_lenient(text)
    assert [d.code for d in rep.warnings] == [Code.INSIDE_BODY] and rep.ok
    assert doc.curves[0].parm("u").tolist() == [0, 1]


def test_parm_last_wins_and_missing_end():
    text = "v 0 0 0\nv 1 0 0\ncstype bezier\ndeg 1\ncurv 0 1 1 2\nparm u 5 6\nparm u 0 1\n"
    doc, rep = wfbridge.loads_lenient(text)
    assert doc.curves[0].parm("u").tolist() == [0, 1]
    assert [d.code for d in rep.errors] == [Code.MISSING_END]
    assert not doc.curves[0].closed and "end" not in doc.dumps()


def test_polygon_arrays_forms():
    doc = wfbridge.read(wfbridge_corpus("forms/mixed-face-forms-per-statement.obj"))
    c = doc.faces.corners
    assert c[:3].tolist() == [[0, -1, -1], [1, -1, -1], [2, -1, -1]]
    assert c[3:6, 1].tolist() == [0, 1, 2] and (c[3:6, 2] == -1).all()
    assert c[6:9, 1].tolist() == [-1, -1, -1] and c[6:9, 2].tolist() == [0, 0, 0]
    assert doc.lines.corners[:3, 1].tolist() == [0, 1, 2]
    assert len(doc.points) == 1 and doc.points.sizes.tolist() == [4]


def test_group_with_no_name_is_default():
    doc = wfbridge.read(wfbridge_corpus("forms/group-many-names.obj"))
    assert [doc.states[i].groups for i in doc.faces.state] == [
        tuple("abcdefgh"), ("default",)]


def test_unreadable_file_is_obj_file_error(tmp_path):
    with pytest.raises(wfbridge.ObjFileError) as info:
        wfbridge.read(tmp_path / "missing.obj")
    assert info.value.code == Code.FILE_UNREADABLE


def test_latin1_fallback(tmp_path):
    p = tmp_path / "l1.obj"
    p.write_bytes(b"g caf\xe9\nv 0 0 0\n")
    doc = wfbridge.read(p)
    assert doc.report.has(Code.BAD_ENCODING)
    # the line is not UTF-8: read as Latin-1, and written back as the same bytes
    assert doc.attribute("g").values == ("caf\u00e9",)
    (diag,) = [d for d in doc.report if d.code is Code.BAD_ENCODING]
    assert (diag.location.line, diag.location.col) == (1, 6)
    out = tmp_path / "out.obj"
    wfbridge.write(doc, out)
    assert out.read_bytes() == b"g caf\xe9\nv 0 0 0\n"
