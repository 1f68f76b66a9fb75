"""The reader's fast path agrees exactly with the general reader.

Every read is done in each mode and compared item by item:

* ``general``: WFBRIDGE_FASTPATH=0, the per-statement reader alone;
* ``python``: the pure-Python scanner (WFBRIDGE_NO_NATIVE=1);
* ``native``: the C scanner on one thread;
* ``native-split``: the C scanner splitting every run over two threads
  (``seq_bytes=0``), so the rebasing of the second half is exercised on
  small inputs.

"Agree" means: the same document (``Document.equals``), and beyond it the
same item list with locations, the same arrays (dtypes, shapes, element
lines, states), the same written text, and the same diagnostics (code,
severity, message, path, line, column) or the same exception.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

import wfbridge
from wfbridge.diagnostics import WfbridgeError
from wfbridge.limits import DEFAULT_LIMITS
from wfbridge.model import Call, Element
from wfbridge.reader import scan as fastpath
from wfbridge.reader.inputs import not_text

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "corpus"
NATIVE = fastpath._native_module is not None
MODES = ["general", "python", "native", "native-split"]
FAST_MODES = [m for m in MODES[1:] if NATIVE or m == "python"]
_ENV = ("WFBRIDGE_NO_NATIVE", "WFBRIDGE_FASTPATH", "WFBRIDGE_THREADS")


@contextlib.contextmanager
def fast_mode(mode: str):
    """Read in one of MODES (environment and scanner options restored afterwards)."""
    saved = {k: os.environ.get(k) for k in _ENV}
    saved_opts = dict(fastpath.SCANNER_OPTIONS)
    os.environ["WFBRIDGE_FASTPATH"] = "0" if mode == "general" else "1"
    os.environ["WFBRIDGE_NO_NATIVE"] = "1" if mode == "python" else "0"
    os.environ["WFBRIDGE_THREADS"] = "2" if mode == "native-split" else "1"
    fastpath.SCANNER_OPTIONS.clear()
    if mode == "native-split":
        fastpath.SCANNER_OPTIONS.update(seq_bytes=0, par_bytes=2)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        fastpath.SCANNER_OPTIONS.clear()
        fastpath.SCANNER_OPTIONS.update(saved_opts)


def _tree(items) -> list:
    out = []
    for it in items:
        out.append((it.key(), it.location))
        if isinstance(it, Element):
            out.append(("body", _tree(it.body)))
        elif isinstance(it, Call):
            out.append(("call", _tree(it.items)))
    return out


def snapshot(read):
    """What a read gives: ('raised', type, text, diagnostic) or ('doc', doc, facts)."""
    try:
        doc = read()
    except WfbridgeError as exc:
        return ("raised", type(exc).__name__, str(exc), exc.diagnostic)
    rep = doc.report
    facts = {
        "diagnostics": [[(d.code, d.severity, d.message, d.location) for d in lst]
                        for lst in (rep.errors, rep.fixes, rep.warnings)],
        "tree": _tree(doc.items),
        "states": list(doc.states),
        "vertex_text": dict(doc.vertex_text),
        "text": doc.dumps(),
    }
    return ("doc", doc, facts)


def assert_same(a, b, label: str = "") -> None:
    assert a[0] == b[0], (label, a[:3], b[:3])
    if a[0] == "raised":
        assert a == b, label
        return
    da, db = a[1], b[1]
    assert da.equals(db), label
    for kind in ("v", "vt", "vn", "vp", "v_color"):
        x, y = getattr(da, kind), getattr(db, kind)
        assert x.dtype == y.dtype == np.float64 and x.shape == y.shape, (label, kind)
        assert np.array_equal(x, y, equal_nan=True), (label, kind)
        if kind != "v_color":
            xa, ya = getattr(da, kind + "_arity"), getattr(db, kind + "_arity")
            assert xa.dtype == ya.dtype == np.uint8 and np.array_equal(xa, ya), (label, kind)
    for kind in ("faces", "lines", "points"):
        pa, pb = getattr(da, kind), getattr(db, kind)
        for name, dtype in (("corners", np.int64), ("offsets", np.int64), ("state", np.int32),
                            ("line", np.int64)):
            x, y = getattr(pa, name), getattr(pb, name)
            assert x.dtype == y.dtype == dtype and np.array_equal(x, y), (label, kind, name)
        assert pa.corners.shape == pb.corners.shape and pa.corners.ndim == 2
    for key in a[2]:
        assert a[2][key] == b[2][key], (label, key)


def compare_text(text: str, *, strict: bool = True, lenient: bool = True, **options) -> list:
    """Read ``text`` in every mode (strict and lenient) and check they agree."""
    out = []
    for is_strict in [s for s, on in ((True, strict), (False, lenient)) if on]:
        fn = wfbridge.loads if is_strict else (lambda t, **o: wfbridge.loads_lenient(t, **o)[0])
        snaps = {}
        for mode in ["general", *FAST_MODES]:
            with fast_mode(mode):
                snaps[mode] = snapshot(lambda fn=fn: fn(text, **options))
        for mode in FAST_MODES:
            assert_same(snaps["general"], snaps[mode], f"{mode} strict={is_strict}")
        if NATIVE and text.isascii() and not options.get("root") and \
                not_text(text.encode("ascii"), options.get("limits", DEFAULT_LIMITS)) is None:
            _compare_ascii_file(text, is_strict, options)
        out.append(snaps["general"])
    return out


def _compare_ascii_file(text: str, strict: bool, options: dict) -> None:
    """An ASCII text read from a file (the scanner reads its bytes, nothing is decoded
    whole: AsciiText) gives what the general reader gives on the decoded text."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "t.obj"
        path.write_bytes(text.encode("ascii"))
        opts = dict(options, root=tmp)
        fn = wfbridge.read if strict else (lambda p, **o: wfbridge.read_lenient(p, **o)[0])
        with fast_mode("native"):
            from_file = snapshot(lambda: fn(path, **opts))
        load = wfbridge.loads if strict else (lambda t, **o: wfbridge.loads_lenient(t, **o)[0])
        with fast_mode("general"):
            general = snapshot(lambda: load(text, path=str(path), **opts))
        if general[0] == "doc" and from_file[0] == "doc":
            general[1].path = from_file[1].path  # a read records the resolved path
        assert_same(general, from_file, f"ascii file strict={strict}")


def compare_file(path: Path) -> None:
    for strict in (True, False):
        fn = wfbridge.read if strict else (lambda p: wfbridge.read_lenient(p)[0])
        snaps = {}
        for mode in ["general", *FAST_MODES]:
            with fast_mode(mode):
                snaps[mode] = snapshot(lambda fn=fn: fn(path))
        for mode in FAST_MODES:
            assert_same(snaps["general"], snaps[mode], f"{path.name} {mode} strict={strict}")


# --------------------------------------------------------------------------- corpus


@pytest.mark.parametrize("path", sorted(CORPUS.rglob("*.obj")),
                         ids=lambda p: str(p.relative_to(CORPUS)))
def test_corpus_file_reads_the_same_in_every_mode(path):
    compare_file(path)


# --------------------------------------------------------------------------- generated files

CUBE_V = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
"""
CUBE_VT = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
CUBE_VN = "vn 0 0 1\nvn 0 0 -1\nvn 0 1 0\nvn 1 0 0\n"


def test_every_face_form_and_negative_references():
    text = (CUBE_V + CUBE_VT + CUBE_VN
            + "f 1 2 3 4\n"
              "f 1/1 2/2 3/3\n"
              "f 1/1/1 2/2/1 3/3/1\n"
              "f 1//2 2//2 3//2\n"
              "f -8 -7 -6\n"
              "f -1/-1/-1 -2/-2/-2 -3/-3/-3\n"
              "f -5//-4 -6//-3 -7//-2\n"
              "f +1 +2 003\n"
              "l 1 2 3\nl 1/1 2/2\nl -1 -2\n"
              "p 1\np 1 2 3 -1\n"
              "v 2 2 2\nf -1 -2 -3\nf 9 8 7\n")
    (doc, _), = [(s[1], s[2]) for s in compare_text(text, strict=False)]
    assert doc.faces.element(4)[:, 0].tolist() == [0, 1, 2]
    assert doc.faces.element(5).tolist() == [[7, 3, 3], [6, 2, 2], [5, 1, 1]]
    assert doc.faces.element(6).tolist() == [[3, -1, 0], [2, -1, 1], [1, -1, 2]]
    assert doc.faces.element(9)[:, 0].tolist() == [8, 7, 6]
    assert doc.lines.element(1).tolist() == [[0, 0, -1], [1, 1, -1]]
    assert len(doc.points) == 2 and doc.points.element(1)[:, 0].tolist() == [0, 1, 2, 7]


def test_vertex_forms_weights_colours_and_defaults():
    text = ("v 1 2 3\nv 1 2 3 0.5\nv 1 2 3 0.1 0.2 0.3\nv 1 2 3 0.5 0.1 0.2 0.3\n"
            "vt 0.5\nvt 0.5 0.25\nvt 0.5 0.25 0.125\n"
            "vn 0 0 1\nvp 0.5\nvp 0.5 0.25\nvp 0.5 0.25 2\n"
            "v -0 +1. .5 1e3\nv 1E-3 -2.5e+2 6.02214076e23\n"
            "v 0.1000000000000000055511151231257827 9007199254740993 123456789012345678901\n"
            "v 1e-400 -4.9e-324 2.2250738585072011e-308\n"
            "v 1e400 -1e400 1\n")  # out of range: whatever the general reader makes of it
    (snap,) = compare_text(text, strict=False)
    doc = snap[1]
    assert doc.v_arity.tolist()[:8] == [3, 4, 6, 7, 4, 3, 3, 3]
    assert doc.v[4].tolist() == [0.0, 1.0, 0.5, 1000.0] and np.signbit(doc.v[4, 0])
    assert doc.vt.tolist() == [[0.5, 0, 0], [0.5, 0.25, 0], [0.5, 0.25, 0.125]]
    assert doc.vp.tolist() == [[0.5, 0, 1], [0.5, 0.25, 1], [0.5, 0.25, 2]]
    assert doc.v_color[2].tolist() == [0.1, 0.2, 0.3] and np.isnan(doc.v_color[0]).all()
    assert doc.v[7, :3].tolist() == [0.0, -5e-324, 2.225073858507201e-308]


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
@pytest.mark.parametrize("final", [True, False])
def test_line_endings_comments_continuations_blank_lines(newline, final):
    lines = [
        "# a header comment", "", "   ", "mtllib a.mtl b.mtl", "o thing",
        "v 0 0 0", "\tv 1 0 0  ", "v\t0 1 0", "v 1 1 0 # a comment after a vertex",
        "v 0 0 1 \\", "  5", "v 1 0 \\", "1", "vt 0 0", "vt\f1\v0",
        "# between", "g left", "usemtl red", "s 1", "f 1 2 3",
        "f 2 3 4 \\", "5", "f 1 2 \\", "\\", "3", "#", "g", "usemtl blue", "s off",
        "f -1 -2 -3 # note", "l 1 2 3", "p 1 2 \\",
    ]
    text = newline.join(lines) + (newline if final else "")
    for snap in compare_text(text):
        if snap[0] == "doc":
            assert snap[1].faces.line.tolist() == [20, 21, 23, 30]
            assert len(snap[1].v) == 6


def test_interleaved_groups_and_materials_per_face():
    parts = [CUBE_V]
    for k in range(40):
        parts.append(f"g part{k % 7} all\nusemtl m{k % 5}\n" if k % 3 else f"usemtl m{k % 5}\n")
        if k % 4 == 0:
            parts.append("s 1\n" if k % 8 else "s off\n")
        parts.append(f"f {k % 8 + 1} {(k + 1) % 8 + 1} {(k + 2) % 8 + 1}\n")
        if k % 6 == 0:
            parts.append(f"v {k} {k} {k}\n")
    (snap,) = compare_text("".join(parts), lenient=False)
    doc = snap[1]
    mats = [doc.states[s].material for s in doc.faces.state]
    assert mats == [f"m{k % 5}" for k in range(40)]
    assert doc.states[doc.faces.state[1]].groups == ("part1", "all")


def test_bad_input_gives_the_same_reports():
    head = CUBE_V + CUBE_VT + CUBE_VN
    bad_lines = [
        "v 1 2 x", "v 1 2", "v 1 2 3 4 5", "v 1 2 3 0", "v 1 2 3 -1", "v 1,5 2 3",
        "v 1e 2 3", "v 1.2.3 4 5", "v 0x1 2 3", "v inf 2 3", "v nan 1 2", "v 1_0 2 3",
        "v ١ 2 3", "vt", "vt 1 2 3 4", "vn 1 2", "vp 1 2 0", "vp", "vt 1 x",
        "f 1 2", "f 0 1 2", "f 1 2 99", "f -99 1 2", "f 1/1 2 3", "f 1/1/1 2//1 3/3/1",
        "f 1/ 2/ 3/", "f 1// 2// 3//", "f /1 2 3", "f 1/2/3/4 2 3", "f 1/9 2/1 3/1",
        "f 1//9 2//1 3//1", "f a b c", "f 1 2 3x", "f 99999999999999999999 1 2",
        "f 1 2 +", "l 1", "l 1//1 2//2", "l 1/1/1 2/2/2", "p", "p 1/1", "fo 1 2 3",
        "s foo", "lod 200", "usemtl", "bevel maybe", "xyz 1 2", "end", "parm u 0 1",
        "f 1 2 3\r", "v 1 2 3\x00", "f 1 2 3 \\",
    ]
    for line in bad_lines:
        compare_text(head + line + "\nf 1 2 3\n" + "v 9 9 9\nf -1 1 2\n")


def test_free_form_between_polygon_runs():
    text = (CUBE_V + "f 1 2 3\n"
            "cstype bezier\ndeg 1\ncurv 0 1 1 2\nparm u 0 1\nv 5 5 5\nend\n"
            "f -1 1 2\nvp 0 0\nvp 1 0\ncurv2 1 2\nparm u 0 1\nend\n"
            "surf 0 1 0 1 1 2 3 4\nf 1 2 3\nend\nf 1 2 3\nl 1 2\n")
    compare_text(text)


def test_text_with_characters_beyond_latin1_and_latin1():
    text = (CUBE_V + "g 中文 café\nusemtl ünï\nf 1 2 3\n# commentaire é 中\n"
            "v 1 2 3\u2028\nf 1 2 3\u00a0\nv 1\u00a02 3\nf 1 2 3\nusemtl 材质 # 注\nf 1 2 3\n")
    compare_text(text)
    compare_text(CUBE_V + "g café\nf 1 2 3\nv 1 2 é\nf 1 2 3\n")


def test_calls_read_their_files_with_the_fast_path(tmp_path):
    (tmp_path / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                                       "g part\nf -3 -2 -1\nf 1 2 3\nv $1 0 0\n")
    main = tmp_path / "main.obj"
    main.write_text("v 5 5 5\nusemtl outer\nf 1 1 1\ncall part.obj 7\nf -1 -2 -3\n"
                    "call part.obj\nf 1 2 3\n")
    compare_file(main)


def test_empty_and_tiny_texts():
    for text in ["", "\n", "\r\n", "v", "v 1 2 3", "f", "#", "# c", "\\", "v 1 2 3 \\",
                 "\n\n\nv 1 2 3\n\n", " \t\n"]:
        compare_text(text)


# --------------------------------------------------------------------------- the split path


def _grid_text(n: int, negative: bool) -> str:
    rows = [f"v {i % 97 * 0.125} {i // 97 * 0.5} {(i * 7) % 13 / 8}\n" for i in range(n)]
    rows += [f"vt {i % 10 / 10} {i % 7 / 7}\n" for i in range(n)]
    faces = []
    for i in range(1, n - 1):
        if negative:
            faces.append(f"f {i - n - 1}/{i - n - 1} {i - n}/{i - n} {i - n + 1}/{i - n + 1}\n")
        else:
            faces.append(f"f {i}/{i} {i + 1}/{i + 1} {i + 2}/{i + 2}\n")
    return "".join(rows) + "g faces\n" + "".join(faces)


def split_stats(text: str) -> dict:
    """How the native scanner split ``text`` (read in the native-split mode)."""
    with fast_mode("native-split"):
        reader = wfbridge.reader.Reader(strict=False)
        reader.read_text(text)
    return reader._fast.stats()


@pytest.mark.skipif(not NATIVE, reason="native extension not built")
@pytest.mark.parametrize("negative", [False, True])
def test_split_at_a_run_boundary_and_in_the_middle(negative):
    # about 0.6 MB: the split point search finds the vertex | face boundary and the
    # first half takes over the second half's face buffers without a copy
    text = _grid_text(12_000, negative)
    compare_text(text, lenient=False)
    stats = split_stats(text)
    assert stats["merged"] >= 1 and stats["adopted"] >= 1, stats
    # vertices and faces on both sides, references back across the split
    text = _grid_text(4000, negative) + "".join(
        f"v {i} 0 0\nf -1 -2 -3\nf {i + 1} {i + 2} {i + 3}\n" for i in range(3000))
    compare_text(text, lenient=False)
    assert split_stats(text)["merged"] >= 1


@pytest.mark.skipif(not NATIVE, reason="native extension not built")
def test_split_second_half_references_beyond_the_first_half():
    # the second half refers to a vertex that does not exist yet when read in order:
    # it is checked against the counts at the split and read again in order
    n = 3000
    text = "".join(f"v {i} 0 0\n" for i in range(n))
    text += "".join(f"f 1 2 {n + 1}\n" if i == 2500 else "f 1 2 3\n" for i in range(3000))
    text += "".join(f"v {i} 1 1\n" for i in range(10)) + "f -1 -2 -3\n"
    compare_text(text)
    assert split_stats(text)["reread"] >= 1


@pytest.mark.skipif(not NATIVE, reason="native extension not built")
def test_split_first_half_stops_early():
    n = 4000
    text = "".join(f"v {i} 0 0\n" for i in range(n)) + "v 1 2 x\n" + "".join(
        f"f {i + 1} {i + 2} -1\n" for i in range(3 * n))
    compare_text(text)
    assert split_stats(text)["aborted"] >= 1


def test_fastpath_can_be_turned_off_and_modes_are_what_they_say(monkeypatch):
    monkeypatch.setenv("WFBRIDGE_FASTPATH", "0")
    assert fastpath.new_scanner([]) is None
    monkeypatch.setenv("WFBRIDGE_FASTPATH", "1")
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "1")
    assert isinstance(fastpath.new_scanner([]), fastpath.PyScanner)
    assert fastpath.native() is None
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "0")
    if NATIVE:
        assert type(fastpath.new_scanner([])).__name__ == "Scanner"
    monkeypatch.setenv("WFBRIDGE_THREADS", "3")
    assert fastpath.threads() == 3


def test_arrays_are_writable_and_owned_by_the_document():
    for mode in FAST_MODES:
        with fast_mode(mode):
            doc = wfbridge.loads(CUBE_V + "f 1 2 3\nf 4 5 6 7\n")
        doc.v[0, 0] = 5.0
        doc.faces.corners[0, 0] = 2
        assert doc.v.flags.writeable and doc.faces.offsets.tolist() == [0, 3, 7]


# --------------------------------------------------------------------------- the writer


def _writer_docs():
    doc, _ = wfbridge.loads_lenient(
        CUBE_V + CUBE_VT + CUBE_VN + "v 1 2 3 0.5\nv 1 2 3 0.1 0.2 0.3\nv 1 2 3 0.5 1 0 1\n"
        "v 1 2 x\nvt 0.5\nvt 0.5 0.25 0.125\nvt bad\nvp 0.1\nvp 0.1 0.2\nvp 0.1 0.2 3\n"
        "v 0.1 1e-7 1e16\nv 123456789012345.6 1e22 5e-324\nv -0.0 1e300 0.30000000000000004\n"
        "f 1 2 3\nf 1/1 2/2 3/3\nf 1/1/1 2/2/2 3/3/3 4/4/4\nf 1//1 2//2 3//3\nfo 1 2 3\n"
        "l 1 2\nl 1/1 2/2\np 1 2 3\n")
    yield doc
    built = wfbridge.Document()
    rng = np.random.default_rng(7)
    scale = 10.0 ** rng.integers(-12, 20, 300)[:, None]
    built.add_vertices("v", rng.standard_normal((300, 3)) * scale)
    built.add_vertices("v", [[np.inf, -np.inf, np.nan, 2.0]])
    built.add_vertices("vt", rng.random((50, 2)).round(3))
    built.add_vertices("vn", rng.random((50, 3)))
    built.add_faces(rng.integers(0, 300, (500, 3)), vt=rng.integers(0, 50, (500, 3)))
    built.add_faces(rng.integers(0, 300, (50, 4)), vn=rng.integers(0, 50, (50, 4)))
    built.add_line(np.arange(10), np.arange(10))
    built.faces.extend(np.zeros((0, 3)), np.array([0]), np.array([0]), np.array([0]))
    built.items.append(wfbridge.model.PolygonBlock("f", len(built.faces) - 1, len(built.faces)))
    yield built


@pytest.mark.skipif(not NATIVE, reason="native extension not built")
def test_native_writer_is_byte_identical_to_the_python_writer(monkeypatch):
    for doc in _writer_docs():
        monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "1")
        want = doc.dumps()
        monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "0")
        for threads in ("1", "2"):
            monkeypatch.setenv("WFBRIDGE_THREADS", threads)
            assert doc.dumps() == want


@pytest.mark.skipif(not NATIVE, reason="native extension not built")
def test_native_writer_large_blocks_in_parallel_pieces(monkeypatch):
    rng = np.random.default_rng(3)
    doc = wfbridge.Document()
    doc.add_vertices("v", rng.random((60_000, 3)).round(6))
    doc.add_vertices("vt", rng.random((60_000, 2)))
    doc.add_faces(rng.integers(0, 60_000, (50_000, 3)), vt=rng.integers(0, 60_000, (50_000, 3)))
    monkeypatch.setattr(fastpath, "WRITE_ROWS", 25_000)
    monkeypatch.setenv("WFBRIDGE_THREADS", "2")
    fast = doc.dumps()
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "1")
    assert fast == doc.dumps()


@pytest.mark.parametrize("bound", [0, 2, 3, 6])
def test_a_low_statement_argument_bound_reads_the_same(bound):
    """Limits.max_statement_args below what a scanned vertex line can hold: every mode
    reports each statement over the bound at its own line (the scanner read vertex
    lines without the bound and reported only the polygons, after the fact)."""
    from wfbridge.limits import Limits

    text = ("v 0 0 0\nv 1 0 0 1\nv 0 1 0 0.5 0.5 0.5\nvt 0.1 0.2\nvn 0 0 1\n"
            "f 1/1/1 2/1/1 3/1/1\nl 1 2\np 3\n")
    compare_text(text, limits=Limits(max_statement_args=bound))
