import shutil

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC, corpus_files
from wfbridge.writer import fmt


@pytest.fixture(scope="module")
def corpus_copy(tmp_path_factory):
    """A copy of the corpus, so that a written file can replace its original (calls too)."""
    dst = tmp_path_factory.mktemp("corpus")
    shutil.copytree(SPEC.parent, dst, dirs_exist_ok=True)
    return dst


@pytest.mark.parametrize("path", corpus_files(),
                         ids=lambda p: p.relative_to(SPEC.parent).as_posix())
def test_round_trip_and_byte_stability(path, corpus_copy):
    doc, _ = wfbridge.read_lenient(path)
    text = doc.dumps()
    target = corpus_copy / path.relative_to(SPEC.parent)
    wfbridge.write(doc, target)  # lines that are not UTF-8 keep their bytes
    back, _ = wfbridge.read_lenient(target)
    assert back.equals(doc), "read(write(doc)) differs from doc"
    assert back.dumps() == text, "writing a written file again changed the bytes"


def test_write_to_file_and_read(tmp_path):
    doc = wfbridge.read(SPEC / "trimmed-nurbs.obj")
    out = tmp_path / "out.obj"
    wfbridge.write(doc, out)
    assert wfbridge.read(out) == doc
    assert out.read_bytes() == doc.dumps().encode()


@pytest.mark.parametrize("x, s", [(1.0, "1"), (0.5, "0.5"), (-0.0, "-0"), (1e-7, "1e-07"),
                                  (1.666667, "1.666667"), (0.1 + 0.2, "0.30000000000000004"),
                                  (1e22, "1e+22"), (123456789.0, "123456789")])
def test_shortest_round_trip_numbers(x, s):
    assert fmt(x) == s and float(s) == x


def test_canonical_layout():
    text = "v 1.000000 2.0 3 \\\n 0.5\nf 1 \\\n 1 1  # c\n"
    doc, _ = wfbridge.loads_lenient(text)
    assert doc.dumps() == "v 1 2 3 0.5\nf 1 1 1\n# c\n"


def test_built_document_writes_without_source():
    doc = wfbridge.Document()
    doc.add_vertices("v", [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    doc.use(groups=["part"], material="red")
    doc.add_face([0, 1, 2, 3])
    doc.add_vertices("vp", [[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    doc.add_curve2d("bezier", 1, [0, 1, 2, 3, 0], [0, 1, 2, 3, 4])
    trim = wfbridge.Loop("trim", [wfbridge.Piece(0.0, 4.0, 0)])
    doc.add_surface("bezier", (1, 1), [0, 1, 3, 2], [0, 1], [0, 1], (0, 1, 0, 1), trims=[trim])
    text = doc.dumps()
    assert text.splitlines() == [
        "v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "g part", "usemtl red", "f 1 2 3 4",
        "vp 0.1 0.1", "vp 0.9 0.1", "vp 0.9 0.9", "vp 0.1 0.9", "cstype bezier", "deg 1",
        "curv2 1 2 3 4 1", "parm u 0 1 2 3 4", "end", "deg 1 1", "surf 0 1 0 1 1 2 4 3",
        "parm u 0 1", "parm v 0 1", "trim 0 4 1", "end",
    ]
    back = wfbridge.loads(text)
    assert back == doc
    assert wfbridge.check(doc).ok
    s = back.surfaces[0]
    assert s.state.groups == ("part",) and s.state.material == "red"
    np.testing.assert_allclose(s.evaluate([0.5], [0.5]), [[0.5, 0.5, 0.0]])


def test_inline_calls(tmp_path):
    (tmp_path / "part.obj").write_text("v $1 0 0\nv 0 $1 0\nv 0 0 $1\n")
    (tmp_path / "main.obj").write_text("call part.obj 2\nf 1 2 3\n")
    doc = wfbridge.read(tmp_path / "main.obj")
    assert doc.v[:, :3].tolist() == [[2, 0, 0], [0, 2, 0], [0, 0, 2]]
    assert doc.dumps() == "call part.obj 2\nf 1 2 3\n"
    assert doc.dumps(inline_calls=True) == "v 2 0 0\nv 0 2 0\nv 0 0 2\nf 1 2 3\n"


@pytest.mark.parametrize("data", [
    b"v 0 0 \x1c\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",          # an unreadable vertex kept as text
    b"g a\x1eb\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",   # a name holding a control char
])
def test_control_characters_are_not_white_space_for_the_writer(tmp_path, data):
    # Python's str.split/strip take \x1c-\x1f for white space, the lexer does not: the
    # writer dropped the '\x1c' token (a lenient read kept it) and refused the name
    f = tmp_path / "a.obj"
    f.write_bytes(data)
    doc, _ = wfbridge.read_lenient(f)
    assert wfbridge.writer.dump_bytes(doc) == data
    again = tmp_path / "b.obj"
    wfbridge.write(doc, again)
    assert wfbridge.read_lenient(again)[0].equals(doc)
