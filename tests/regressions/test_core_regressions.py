"""Independent review of the format core, against docs/reference.md.

Each test names the rule it checks. Tests that fail show bugs; the few passing
ones pin down subtle behaviour that must not regress.
"""

from __future__ import annotations

import os

import pytest

import wfbridge
from wfbridge import Code, Document, cli, dumps, loads, loads_lenient
from wfbridge.diagnostics import ObjSyntaxError, WfbridgeError

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
GRID = "".join(f"v {x} {y} 0\n" for y in range(4) for x in range(4))


def _roundtrip(doc: Document) -> tuple[Document, str]:
    out = dumps(doc)
    back, _ = loads_lenient(out)
    return back, out


def _main(argv, capsys):
    """cli.main must never let an exception out (docs/cli.md: no traceback)."""
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


# --------------------------------------------------------------------------- CLI / no traceback


def test_call_name_with_nul_byte_is_a_diagnostic(tmp_path, capsys):
    # docs/reference.md 2 [wfbridge] call safety + docs/cli.md "a bad file never gives a Python
    # traceback": a NUL byte in a call name raised ValueError("embedded null byte").
    # Since issue 10 a file with a NUL byte is not text: one FILE_NOT_TEXT error at the byte.
    f = tmp_path / "a.obj"
    f.write_bytes(b"v 0 0 0\ncall a\x00b.obj\n")
    for read in (wfbridge.read_lenient, wfbridge.read):
        with pytest.raises(WfbridgeError) as err:
            read(f)
        diag = err.value.diagnostic
        assert diag.code is Code.FILE_NOT_TEXT
        assert (diag.location.line, diag.location.col) == (2, 7)
    rc, _, _ = _main(["check", f], capsys)
    assert rc in (1, 2)
    # the same text given as a string: the call itself is the diagnostic
    doc, rep = loads_lenient("v 0 0 0\ncall a\x00b.obj\n", root=tmp_path)
    assert rep.errors and len(doc.v) == 1


def test_call_name_too_long_is_a_diagnostic(tmp_path, capsys):
    # same guarantee: OSError(ENAMETOOLONG) from Path.resolve escaped read_lenient and the CLI
    f = tmp_path / "a.obj"
    f.write_text("v 0 0 0\ncall " + "a" * 300 + ".obj\n")
    doc, rep = wfbridge.read_lenient(f)
    assert rep.errors and len(doc.v) == 1
    rc, _, _ = _main(["check", f], capsys)
    assert rc in (1, 2)


@pytest.mark.parametrize("body", [
    "cstype bezier\ndeg 1\ncurv2 2 3\nsp 1\nend\n",               # no parm at all
    "cstype bspline\ndeg 3\ncurv2 2 3\nparm u 0 1 2\nsp 1\nend\n",  # too few knots
])
def test_sp_on_inconsistent_curv2_does_not_crash_audit(tmp_path, capsys, body):
    # docs/reference.md 4.1/4.5: missing parm / wrong counts are diagnostics; the sp range check
    # called Curve2D.range -> Direction.valid_range -> IndexError (audit.special_points only
    # catches WfbridgeError).
    text = "vp 0.5\nvp 0 0\nvp 1 0\n" + body
    doc, rep = loads_lenient(text)
    assert not rep.ok
    f = tmp_path / "a.obj"
    f.write_text(text)
    rc, _, _ = _main(["check", f], capsys)
    assert rc == 1


@pytest.mark.parametrize("where", ["missing-dir/out.obj", "."])
def test_upgrade_to_unwritable_output_no_traceback(tmp_path, capsys, where):
    # docs/cli.md: exit 2 for a usage error / unwritable target, never a traceback
    f = tmp_path / "a.obj"
    f.write_text(TRI + "fo 1 2 3\n")
    rc, _, err = _main(["upgrade", f, "-o", tmp_path / where], capsys)
    assert rc == 2 and "Traceback" not in err


def test_check_strict_call_failure_is_an_error_not_unreadable(tmp_path, capsys):
    # docs/cli.md: exit 2 = "a file cannot be read"; 1 = "errors in a file". The file is
    # readable; lenient check says 1 error, --strict said "1 unreadable" and exit 2.
    f = tmp_path / "a.obj"
    f.write_text("v 0 0 0\ncall nope.obj\n")
    assert _main(["check", f], capsys)[0] == 1
    rc, out, _ = _main(["check", "--strict", f], capsys)
    assert rc == 1
    assert "0 unreadable" in out and "1 error(s)" in out


# --------------------------------------------------------------------------- writer round trip


@pytest.mark.parametrize("text", ["v 1e999 0 0\n", "ctech cparm 1e999\n",
                                  "v " + "1" * 400 + " 0 0\n"])
def test_overflowing_number_is_rejected_or_round_trips(text):
    # docs/reference.md 1: numbers are decimal floats, anything else is an error; writer promise:
    # read(write(doc)) == doc. 1e999 was read as inf and written as "inf", which no
    # longer reads (BAD_NUMBER).
    try:
        doc = loads(text)
    except ObjSyntaxError as exc:
        assert exc.code == Code.BAD_NUMBER
        return
    out = dumps(doc)
    assert "inf" not in out
    assert loads(out) == doc


def test_backslash_before_comment_round_trips():
    # docs/reference.md 1 (continuation, comments) + writer: read(write(doc)) == doc and
    # idempotent bytes. "g a \ # note" is read (strict) as groups ("a", "\"); written as
    # "g a \" + "# note", the written "\" becomes a continuation: groups ("a",).
    doc = loads("g a \\ # note\nv 0 0 0\n")
    back, out = _roundtrip(doc)
    assert back == doc
    assert dumps(back) == out


def test_unknown_statement_with_backslash_before_comment_round_trips():
    # same bug through a Raw (unknown statement, kept and written back, docs/reference.md 2)
    doc, _ = loads_lenient("xyz a \\ # c\n" + TRI + "f 1 2 3\n")
    back, out = _roundtrip(doc)
    assert back == doc and dumps(back) == out


def test_utf8_bom_is_not_part_of_first_keyword(tmp_path):
    # brief: a UTF-8 BOM at the start is odd-but-legal. It became part of the keyword
    # ("\ufeffv" unknown, 101), the vertex lost its number and "f 1 2 3" failed (202).
    f = tmp_path / "bom.obj"
    f.write_bytes(("\ufeff" + TRI + "f 1 2 3\n").encode("utf-8"))
    doc = wfbridge.read(f)
    assert len(doc.v) == 3 and len(doc.faces) == 1
    assert not doc.report.has(Code.UNKNOWN_STATEMENT)


def test_canonical_output_has_no_bare_cr():
    # docs/format.md canonical output: "\n" line ends. A CR-only file (docs/reference.md 1
    # knows only \n and \r\n) is one raw statement; its bare CRs were written back into the output.
    doc, _ = loads_lenient("v 0 0 0\rv 1 0 0\rv 0 1 0\r")
    assert "\r" not in dumps(doc)


def test_lone_backslash_at_eof_does_not_invent_a_comment():
    # writer: every statement the user wrote, nothing else; a trailing lone "\" (107) was
    # turned into an empty Comment and written as "#".
    doc, rep = loads_lenient(TRI + "\\\n")
    assert rep.has(Code.CONTINUATION_AT_EOF)
    assert dumps(doc) == TRI


def test_unicode_digits_are_not_numbers():
    # docs/reference.md 1: numbers are decimal floats; "anything else ... is an error". \d in
    # reader._NUMBER/_INT matches Arabic-Indic and full-width digits, float() accepts them.
    with pytest.raises(ObjSyntaxError):
        loads("v \u0661 \u0662 \u0663\n")
    with pytest.raises(ObjSyntaxError):
        loads(TRI + "f \uff11 2 3\n")


# --------------------------------------------------------------------------- call


def test_argument_substitution_counts_toward_byte_limit(tmp_path):
    # docs/format.md Safety: at most 1 GiB read in all (808). The limit counts file bytes
    # before $n substitution, so a 3 KB file with 1000 "$1" and a 1 KB argument expands
    # to 1 MB unchecked (and chains multiply).
    from dataclasses import replace

    from wfbridge.limits import DEFAULT_LIMITS

    limits = replace(DEFAULT_LIMITS, max_call_bytes=100_000)
    (tmp_path / "b.obj").write_text("g" + " $1" * 1000 + "\n")
    (tmp_path / "a.obj").write_text("call b.obj " + "x" * 1000 + "\n")
    _, rep = wfbridge.read_lenient(tmp_path / "a.obj", limits=limits)
    assert rep.has(Code.LIMIT_EXCEEDED)


def test_self_call_through_other_spellings_is_a_cycle(tmp_path):
    # passes: cycle detection works on resolved paths (./, sub/.., symlink)
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.obj").write_text("v 0 0 0\ncall sub/../a.obj\ncall ./a.obj\n")
    _, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_CYCLE] * 2
    (tmp_path / "c.obj").write_text("v 0 0 0\ncall sub/../sub/../c.obj\n")
    os.symlink(tmp_path / "c.obj", tmp_path / "sub" / "c-link.obj")
    (tmp_path / "d.obj").write_text("call sub/c-link.obj\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "d.obj")
    assert [d.code for d in rep.errors] == [Code.CALL_CYCLE] and len(doc.v) == 1


def test_negative_references_across_call(tmp_path):
    # passes: docs/reference.md 1, each kind numbered through the whole file, called files included
    (tmp_path / "n.obj").write_text("v 0 1 0\nf -3 -2 -1\n")
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\ncall n.obj\nv 5 5 5\nf -4 -3 -1\n")
    doc = wfbridge.read(tmp_path / "a.obj")
    assert doc.faces.corners[:, 0].tolist() == [0, 1, 2, 0, 1, 3]


# --------------------------------------------------------------------------- strict / lenient


def test_strict_raises_the_first_error_in_file_order():
    # docs/reference.md 4 "Checks when end is read" + strict raises "at the first error": the curv
    # (line 7) has 3 points for a cubic bezier; the f on line 10 came first in the report
    # because the audit runs only after the whole file is read.
    text = ("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\ncstype bezier\ndeg 3\n"
            "curv 0 1 1 2 3\nparm u 0 1\nend\nf 1 2 0\n")
    with pytest.raises(WfbridgeError) as info:
        loads(text)
    assert info.value.diagnostic.location.line == 7


def test_mixed_forms_on_surf_lenient_give_only_105():
    # docs/reference.md 2 (surf refs) + docs/format.md: lenient keeps each corner's form. The
    # audit then treated the absent (-1) vt of the plain corners as "vt 0 does not exist".
    text = (GRID + "vt 0 0\ncstype bezier\ndeg 1 1\n"
            "surf 0 1 0 1 1/1 2/1 5 6\nparm u 0 1\nparm v 0 1\nend\n")
    _, rep = loads_lenient(text)
    assert {d.code for d in rep.errors} == {Code.MIXED_FACE_FORMS}


def test_unreadable_surf_keeps_its_number_for_con():
    # docs/reference.md 1: element references count surf elements through the file; docs: lenient
    # "loses nothing" and an unreadable vertex keeps its number. An unreadable surf (ref 0)
    # did not: "con 2 ..." (valid in the file) became out of range and "con 1" silently
    # pointed at the second surface.
    head = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvp 0 0\nvp 1 0\ncstype bezier\ndeg 1\n"
            "curv2 1 2\nparm u 0 1\nend\ndeg 1 1\n")
    surf = "surf 0 1 0 1 1 2 3 {}\nparm u 0 1\nparm v 0 1\nend\n"
    _, rep = loads_lenient(head + surf.format(0) + surf.format(4) + "con 2 0 1 1 2 0 1 1\n")
    assert rep.has(Code.REF_ZERO)
    assert not rep.has(Code.ELEMENT_REF_OUT_OF_RANGE)


# --------------------------------------------------------------------------- audit


def test_cardinal_surface_with_one_degree_value():
    # docs/reference.md 2 deg: "No default except cardinal, which is always 3 (other values are
    # ignored)". audit.element exempts cardinal from the two-degree rule, but
    # Element.direction("v") then raises MISSING_DEGREE.
    refs = " ".join(str(i) for i in range(1, 17))
    text = (GRID + f"cstype cardinal\ndeg 3\nsurf 0 1 0 1 {refs}\n"
            "parm u 0 1\nparm v 0 1\nend\n")
    _, rep = loads_lenient(text)
    assert rep.ok, [str(d) for d in rep.errors]


def test_cardinal_curve_without_deg():
    # docs/reference.md 2 deg: cardinal defaults to 3 -> no MISSING_DEGREE
    text = GRID + "cstype cardinal\ncurv 0 1 1 2 3 4\nparm u 0 1\nend\n"
    _, rep = loads_lenient(text)
    assert not rep.has(Code.MISSING_DEGREE)


def test_con_range_outside_the_curv2_is_reported():
    # docs/reference.md 2 con: c1 is used "on s1, q0_1..q1_1"; like trim pieces (404) the range must
    # lie in the curv2's parameter range (0..1 here). 0..5 extrapolates silently.
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvp 0 0\nvp 1 0\ncstype bezier\ndeg 1\n"
            "curv2 1 2\nparm u 0 1\nend\ndeg 1 1\n"
            "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n"
            "con 1 0 5 1 1 0 5 1\n")
    _, rep = loads_lenient(text)
    assert not rep.ok


# --------------------------------------------------------------------------- upgrade


def test_upgrade_restores_state_after_patch_in_called_file(tmp_path):
    # docs/reference.md 7: "restore the free-form state (cstype, deg, stech) that later 3.0
    # statements of the same file expect". A bzp inside a called file left cstype bezier /
    # deg 3 3 in force for the caller's later curv (restore only looks at the call's items).
    (tmp_path / "leg.obj").write_text("bzp 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16\n")
    (tmp_path / "top.obj").write_text(GRID + "cstype bspline\ndeg 1\ncall leg.obj\n"
                                      "curv 0 1 1 2 3\nparm u 0 0 0.5 1 1\nend\n")
    doc = wfbridge.read(tmp_path / "top.obj")
    wfbridge.upgrade(doc)
    assert (doc.curves[0].cstype, doc.curves[0].degree) == ("bspline", (1,))
    back = loads(dumps(doc, inline_calls=True))
    assert (back.curves[0].cstype, back.curves[0].degree) == ("bspline", (1,))


def test_upgrade_leaves_no_211_statement_inside_a_body():
    # docs/reference.md 7: the spec writes only 3.0. bzp/fo between curv2 and end (lenient, 109)
    # are not upgraded: the upgrader never looks into element bodies.
    text = (GRID + "vp 0 0\nvp 1 0\ncstype bezier\ndeg 1\ncurv2 1 2\n"
            "fo 1 2 3\nparm u 0 1\nend\n")
    doc, rep = loads_lenient(text)
    wfbridge.upgrade(doc, rep)
    assert "fo " not in dumps(doc)


# --------------------------------------------------------------------------- built documents


def test_builder_set_bevel_true_applies():
    # docs/format.md: documents built with set(keyword, *values); the writer writes True as
    # "on", but apply_attribute compares with "on" so the built state says bevel off.
    doc = Document()
    doc.add_vertices("v", [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    doc.set("bevel", True)
    doc.add_face([0, 1, 2])
    assert doc.states[doc.faces.state[0]].bevel is True
    back, _ = _roundtrip(doc)
    assert back == doc


def test_builder_group_name_with_space_is_rejected_or_round_trips():
    # writer promise read(write(doc)) == doc: use(groups=["a b"]) is one group, written
    # "g a b" it reads back as two groups. Either refuse the name or keep it equal.
    doc = Document()
    doc.add_vertices("v", [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    try:
        doc.use(groups=["a b"])
    except ValueError:
        return
    doc.add_face([0, 1, 2])
    back, _ = _roundtrip(doc)
    assert back == doc


# --------------------------------------------------------------------------- pinned behaviour


def test_continued_statement_reports_first_line():
    # passes: docs/reference.md 1, first physical line of the statement
    with pytest.raises(WfbridgeError) as info:
        loads(TRI + "f 1 \\\n 2 \\\n 4\n")
    assert info.value.diagnostic.location.line == 4


@pytest.mark.parametrize("text", [
    "g\n", "s 0\nmg 0\n", "usemtl my mat\nmtllib a b.mtl\no my obj\n", "v\t0\t0\t0\n",
    "vt 0.5\nvp 0.25\n", "v 0 0 0\nv 1 0 0\nvt 0\nvt 1\nl 1/1 2/2\n",
    TRI + "f " + " ".join(str(1 + i % 3) for i in range(200)) + "\n",
    TRI + "f 1 2 3 # note\n", "v -0 1e-320 +1\nv .5 5. 0\n", TRI + "f 01 02 03\n",
    TRI + "f 1 2 \\  \n3\n",
])
def test_odd_but_legal_inputs_round_trip(text):
    # passes: writer guarantee on the brief's odd-but-legal list (strictly readable ones)
    doc = loads(text)
    back, out = _roundtrip(doc)
    assert back == doc and dumps(back) == out


@pytest.mark.parametrize("surface, code", [
    # a degree 2 x 2 bezier patch needs 3 x 3 control points: four are a count error
    ("deg 2 2\nsurf 0 1 0 1 1 2 4 3\nparm u 0 1\nparm v 0 1\n", Code.COUNT_MISMATCH),
    # parm u 0 -0.0: no segment at all
    ("deg 1 1\nsurf 0 1 0 1 1 2 4 3\nparm u 0 -0.0\nparm v 0 1\n", Code.PARM_NOT_STRICT),
])
def test_a_trimmed_surface_without_geometry_is_a_diagnostic_not_an_abort(surface, code,
                                                                          tmp_path, capsys):
    # the loop check looked for a seam on the surface's geometry, which raised the
    # surface's own error out of the lenient read: the whole file was "cannot be read"
    # and every other diagnostic of it was lost (found by a mutation fuzz)
    text = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvp 1 0\nvp 1 1\nvp 0 1\n"
            "cstype bezier\ndeg 1\ncurv2 1 2 3\nparm u 0 1 2\nend\n"
            f"cstype bezier\n{surface}trim 0 2 1\nend\nf 1 2 3\nf 1 2 3 9\n")
    doc, rep = loads_lenient(text)
    codes = [d.code for d in rep]
    assert code in codes                          # the surface's own problem, at its line
    assert Code.LOOP_NOT_CLOSED in codes          # its loop still checked (it stays open)
    assert Code.REF_OUT_OF_RANGE in codes         # and the rest of the file read: f ... 9
    assert len(doc.surfaces) == 1 and len(doc.faces) == 1   # the bad f is kept raw
    f = tmp_path / "s.obj"
    f.write_text(text)
    rc, out, err = _main(["check", f], capsys)
    assert rc == 1 and "Traceback" not in out + err
    assert code.name in out and "REF_OUT_OF_RANGE" in out
