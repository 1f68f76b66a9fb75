"""The fast path of free-form reading and auditing agrees exactly with the general one.

Reading: the fast cases of the per-statement code (plain lines made by one split with
their tokens and columns made when a diagnostic asks for them, runs of plain numbers
and plain positive references checked in one step, free-form attribute values made
once, plain lines read one by one inside a body) are part of the fast path:
``WFBRIDGE_FASTPATH=0`` turns them off. ``compare_text`` (tests/core/test_fastpath.py)
reads each text in every mode (general, pure-Python scanner, native scanner, native
split over two threads), strict and lenient, and checks the same document, items with
locations, arrays, written text and diagnostics (code, severity, message, path, line,
column) or the same exception.

Audit: the loop checks of all surfaces are queued and their range and
self-intersection checks made together; they are compared with the checks made
surface by surface, one piece and one loop at a time. The parm rule on plain floats is
compared with its numpy form, the batched crossing check with the sweep and with an
independent brute force.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wfbridge
from tests.core.test_fastpath import compare_file, compare_text
from tests.helpers import corpus_files
from wfbridge import geometry
from wfbridge.audit import _Auditor
from wfbridge.audit.pieces import PieceSampler
from wfbridge.diagnostics import Report, WfbridgeError
from wfbridge.freeform import Direction, checks
from wfbridge.geometry import crossings
from wfbridge.limits import DEFAULT_LIMITS
from wfbridge.tolerance import DEFAULT, Tolerance

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
import bench_brep  # noqa: E402  (the benchmark's generator of trimmed surfaces)

# --------------------------------------------------------------------------- statements

VP = "".join(f"vp {x} {y}\n" for x, y in ((0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9))) \
    + "vp 0.5\nvp 0.25 0.5 1.0\n"
V = "".join(f"v {i % 4 * 0.5} {i // 4 * 0.5} 0.25\n" for i in range(16))
VT = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
VN = "vn 0 0 1\n"
BEZIER_LOOP = ("cstype bezier\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n")
SURF = ("cstype bspline\ndeg 3 3\nsurf 0 1 0 1 {refs}\n"
        "parm u 0 0 0 0 1 1 1 1\nparm v 0 0 0 0 1 1 1 1\n{body}end\n")
REFS = {
    "v": " ".join(str(i) for i in range(1, 17)),
    "v/vt": " ".join(f"{i}/{i % 4 + 1}" for i in range(1, 17)),
    "v/vt/vn": " ".join(f"{i}/{i % 4 + 1}/1" for i in range(1, 17)),
    "v//vn": " ".join(f"{i}//1" for i in range(1, 17)),
    "negative": " ".join(str(-i) for i in range(16, 0, -1)),
}
BODIES = [
    "trim 0 4 1\n",
    "trim 0 2 1 2 4 1\n",
    "hole 0 4 -1\n",
    "scrv 0 1 1\n",
    "trim 0 4 1\nhole 0 4 1\nscrv 0 1 1\nsp 6\n",
    "sp 6\n",
]
EXTRA = [  # other free-form statements, good ones and the kinds of malformed ones
    "ctech cparm 2\nstech cparma 1 1\n",
    "cstype rat bspline\ndeg 2\ncurv 0 1 1 2 3\nparm u 0 0 0 1 1 1\nend\n",
    "cstype cardinal\ndeg 3\ncurv2 1 2 3 4\nparm u 0 1\nend\n",
    "cstype taylor\ndeg 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bmatrix\ndeg 1\nstep 1\nbmat u 1 -1 0 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bmatrix\ndeg 1\nstep 1.0\nbmat u 1 -1 0 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "con 1 0 1 1 1 0 1 1\n",
    "cstype rat bezier\ndeg 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 2\ncurv2 1 2 3 4 1\nparm u 0 1 2\nend\n",  # count mismatch
    "parm u 0 1\n",  # outside a body
    "end\n",  # without an element
    "cstype bezier\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 1 2 3 4\n",  # no end at the end
    "cstype bezier\ndeg 1\ncurv2 1 2 3\ncurv2 1 2\nparm u 0 1\nend\n",  # nested element
    "cstype bezier\ndeg 1\ncurv2 1 2\ng inside\nparm u 0 1\nend\n",  # inside a body
    "cstype bezier\ndeg 1\ncurv2 1 2\nparm w 0 1\nend\n",  # bad direction
    "cstype bezier\ndeg 1\ncurv2 1 2\nparm u 1 0\nend\n",  # decreasing
    "cstype bspline\ndeg 1\ncurv2 1 2 3\nparm u 0 0 0 1 1\nend\n",  # multiplicity
    "cstype bspline\ndeg 2 x\n", "cstype bspline\ndeg 0\n", "cstype ratt bezier\n",
    "cstype bspline\ndeg 30\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv2 1 2\nparm u 0 1\ntrim 0 1 1\nend\n",  # trim in a curv2
    "cstype bezier\ndeg 1\ncurv2 1 2\nparm u 0 1\nend\ncon 1 0 1 1 2 0 1 1\n",
]
# defects, each applied to one line (the first line that has the token)
DEFECTS = [
    ("1", "x"), ("1", "0"), ("1", "99"), ("1", "-99"), ("1", "1e400"), ("1", "+1"),
    ("1", "01"), ("1", "1.0"), ("0", "nan"), ("0", "1_0"), ("0", "١"), (" ", "  "),
    (" ", "\t"), (" ", " \\\n "), ("\n", " # note\n"), ("\n", "\r\n"), ("\n", " \n"),
    ("parm", " parm"), ("end", "end 1"), ("trim", "trim 0"), ("surf", "surf 0 1 0"),
    ("curv2", "curv2 1"), ("deg", "deg"), ("u", "v"), ("2", "2/1"), ("4", "4//1"),
]


def _document(refs: str, body: str) -> str:
    return VP + V + VT + VN + BEZIER_LOOP + SURF.format(refs=REFS[refs], body=body)


@pytest.mark.parametrize("refs", sorted(REFS))
@pytest.mark.parametrize("body", range(len(BODIES)))
def test_every_element_and_body_statement_reads_the_same(refs, body):
    compare_text(_document(refs, BODIES[body]))


@pytest.mark.parametrize("extra", range(len(EXTRA)))
def test_other_free_form_statements_and_their_errors_read_the_same(extra):
    compare_text(VP + V + EXTRA[extra])


@pytest.mark.parametrize("defect", range(len(DEFECTS)))
@pytest.mark.parametrize("line", [20, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40])
def test_malformed_free_form_lines_give_the_same_diagnostics(defect, line):
    lines = _document("v", BODIES[4]).split("\n")
    old, new = DEFECTS[defect]
    k = min(line, len(lines) - 1)
    if old == "\n":
        lines[k] = lines[k] + new.rstrip("\n")
    elif old in lines[k]:
        lines[k] = lines[k].replace(old, new, 1)
    compare_text("\n".join(lines))


# elements alike but for one thing each (the element checks are remembered per distinct
# element on the fast path): range, its zero's sign, parm, points, attributes, type
REPEATS = [
    f"cstype bspline\ndeg 3 3\nsurf {r} 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16\n"
    f"parm u {pu}\nparm v 0 0 0 0 1 1 1 1\nend\n"
    for r in ("0 1 0 1", "0 1 0 1", "0 2 0 1", "-0 -0 0 1", "0 0 0 1", "0 -0 0 1",
              "0.0 1 0 1", "1 0 0 1", "0 1 -1 1")
    for pu in ("0 0 0 0 1 1 1 1", "0 0 0 0 2 2 2 2", "0 0 0 0 1 1 1")
] + [
    "cstype bezier\ndeg 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv2 1 2 3\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv2 1 2 3\nparm u 0 1 2\nend\n",
    "cstype rat bezier\ndeg 1\ncurv2 1 2 3\nparm u 0 1 2\nend\n",
    "cstype bezier\ndeg 1\ncurv 0 1 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv 0 2 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv 0 -0 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv -0 0 1 2\nparm u 0 1\nend\n",
    "cstype bmatrix\ndeg 1\nstep 1\nbmat u 1 -1 0 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bmatrix\ndeg 1\nstep 1.0\nbmat u 1 -1 0 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bmatrix\ndeg 1\nstep 1\ncurv2 1 2\nparm u 0 1\nend\n",
    "cstype bezier\ndeg 1\ncurv2 1 2\nend\n",
    "cstype bezier\ndeg 1\ncurv2 1 99\nparm u 0 1\nend\n",
]


# the lines of the quick lane (wfbridge/reader/quick.py) at the edges of what it reads:
# each replaces one line of a file of three curv2 and a surf with a trim
QUICK_CURVES = "cstype bezier\ndeg 1\n" + "curv2 1 2 3 4 1\nparm u 0 1 2 3 4\nend\n" * 3
QUICK_SURF = "cstype bezier\ndeg 3 3\nsurf 0 1 0 1 {}\nparm u 0 1\nparm v 0 1\n{{}}\nend\n" \
    .format(" ".join(str(i) for i in range(1, 17)))
QUICK_LINES = [
    *(f"trim 0 4 {c}" for c in ("1", "2", "3", "4", "-1", "-2", "-3", "-4", "0", "+1",
                                "01", "1.0", "999999999999999999", "-999999999999999999")),
    "trim 0 4 1 0 4 2", "trim 0 4 1 0 4", "trim 0 1e400 1", "trim -1e400 4 1",
    "trim .5 4. 1", "trim 1e-3 4E+0 -3", "hole 0 4 -1", "scrv 0 2 3", "trim", "trim 0 4",
    "parm u 0 1 2", "parm v 0 1", "parm w 0 1", "parm u 0", "parm u 0 1e400",
    "parm u -0 +1", "end", "end 1", "sp 1 2", "deg 3 3", "cstype bezier",
]
QUICK_HEADS = [
    "surf 0 1 0 1 " + " ".join(str(i) for i in range(1, 17)),
    "surf 0 1 0 1 " + " ".join(str(i) for i in range(2, 18)),  # 17 does not exist
    "surf 0 1 0 1e400 " + " ".join(str(i) for i in range(1, 17)),
    "surf -0 1. .0 1 " + " ".join(str(i) for i in range(1, 17)),
    "surf 0 1 0 1 " + " ".join(str(-i) for i in range(1, 17)),
    "surf 0 1 0 1 " + " ".join(str(i) for i in range(1, 16)) + " 016",
    "surf 0 1 0 1", "curv2 1 2 3 4 1", "curv2 1 2 3 4 7", "curv2 1 2 3 4 0", "curv2 1",
    "deg 3", "deg 3 3 3", "deg 03 3", "deg +3 3", "deg 3.0 3", "deg 3 x", "deg",
    "cstype rat bezier", "cstype bezierx", "cstype rat", "cstype ra bezier",
    "cstype rat rat bezier", "cstype cardinal", "cstype bspline", "cstype Bezier",
    "cstype rat bezier1", "deg 0 3", "deg 123456789012345678 3", "deg 1234567890123456789 3",
    "deg 3 3 # c", "deg 3  3", "  deg 3 3",
]


@pytest.mark.parametrize("line", range(len(QUICK_LINES)))
def test_quick_lane_body_lines_read_as_the_general_code_reads_them(line):
    compare_text(VP + V + QUICK_CURVES + QUICK_SURF.format(QUICK_LINES[line]))


@pytest.mark.parametrize("head", range(len(QUICK_HEADS)))
@pytest.mark.parametrize("at", [1, 2])  # the surf's deg line or its surf line
def test_quick_lane_heads_and_attributes_read_as_the_general_code_reads_them(head, at):
    lines = (VP + V + QUICK_CURVES + QUICK_SURF.format("trim 0 4 1 0 4 -2")).split("\n")
    first = lines.index("deg 3 3")
    lines[first + at - 1] = QUICK_HEADS[head]
    compare_text("\n".join(lines))


# attribute lines between vertex lines (the scanner hands them to the general code as a
# region), plain and not: blank, comment, continued, CRLF, tab, an unknown statement
REGION_LINES = ["cstype bezier", "deg 1", "", "# note", "deg 1 \\\n1", "cstype \\\nbezier",
                "deg 1\r", "g a\tb", "s 1 # c", "deg  1", " deg 1", "usemtl m", "zz 1",
                "deg 1 \\", "bmat u 1 0 0 1"]


@pytest.mark.parametrize("seed", range(10))
def test_attribute_regions_between_vertices_read_as_the_general_code_reads_them(seed):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(12):
        out.append(f"vp {k * 0.1} 0.5")
        out += [REGION_LINES[i] for i in rng.integers(0, len(REGION_LINES),
                                                      int(rng.integers(1, 5)))]
    out += ["cstype bezier", "deg 1", "curv2 1 2 3", "parm u 0 1 2", "end"]
    compare_text("\n".join(out) + "\n")


@pytest.mark.parametrize("bound", [3, 4, 8, 9, 16, 17, 19, 20])  # v lines have 3
def test_quick_lane_lines_over_the_argument_bound_are_reported_as_before(bound):
    limits = dataclasses.replace(DEFAULT_LIMITS, max_statement_args=bound)
    # parm lines of 3 and 9 arguments, curv2 of 5, surf of 20, trim of 9
    for text in (VP + V + QUICK_CURVES + QUICK_SURF.format("trim 0 4 1 0 4 2 0 4 3"),
                 VP + V + BEZIER_LOOP + SURF.format(refs=REFS["v"], body=BODIES[0])):
        compare_text(text, limits=limits)
        compare_text(text.replace("\n", "\n  "), limits=limits)  # keywords after spaces


def test_free_form_lines_after_a_call_read_from_the_callers_text(tmp_path):
    # the called file is read with its own text (and its own native view) in the middle
    # of the caller's: the caller's later regions and bodies are read from its own
    sub = "# " + "x" * 300 + "\n" + VP + "cstype bezier\ndeg 1\ncurv2 1 2 3 4 1\n" \
        "parm u 0 1 2 3 4\nend\n"
    (tmp_path / "sub.obj").write_text(sub)
    main = (VP + "cstype bezier\ndeg 1\ncall sub.obj\n" + VP + "cstype rat bezier\n"
            "deg 2\nvp 0.5 0.5\ncstype bezier\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 1 2 3 4\n"
            "end\n" + V + QUICK_SURF.format("trim 0 4 -1 0 4 1"))
    (tmp_path / "main.obj").write_text(main)
    compare_file(tmp_path / "main.obj")
    doc = wfbridge.read(tmp_path / "main.obj")
    assert [a.values for a in doc.items if getattr(a, "keyword", "") == "deg"] == \
        [(1,), (2,), (1,), (3, 3)]


@pytest.mark.parametrize("order", range(3))
def test_elements_alike_are_checked_as_each_one_by_itself(order):
    items = list(REPEATS)
    np.random.default_rng(order).shuffle(items)
    compare_text(VP + V + "".join(items * 2))


def _big_surface(side: int) -> str:
    """A bspline surf of side x side control points (more words than the native
    tokeniser reads on one line when side > 31)."""
    v = "".join(f"v {i % side} {i // side} 0\n" for i in range(side * side))
    knots = " ".join(map(str, [0] * 4 + list(range(1, side - 3)) + [side - 3] * 4))
    refs = " ".join(str(i) for i in range(1, side * side + 1))
    return (VP + v + BEZIER_LOOP + f"cstype bspline\ndeg 3 3\nsurf 0 {side - 3} 0 {side - 3} "
            f"{refs}\nparm u {knots}\nparm v {knots}\ntrim 0 4 1\nend\n")


@pytest.mark.parametrize("side", [4, 31, 32, 33])
def test_long_free_form_lines_read_the_same(side):
    compare_text(_big_surface(side))


@pytest.mark.parametrize("form", ["crlf", "latin1", "wide"])
def test_the_benchmark_file_in_other_encodings_reads_the_same(form):
    text, _ = bench_brep.generate(6)
    if form == "crlf":
        text = text.replace("\n", "\r\n")
    else:  # a comment that makes the text 1-byte (Latin-1) or wider than that
        text = ("# caf\u00e9\n" if form == "latin1" else "# \u2603 snow\n") + text
    compare_text(text)


def test_the_benchmark_file_reads_the_same_in_every_mode():
    text, _ = bench_brep.generate(12)
    snaps = compare_text(text)
    doc = snaps[0][1]
    assert len(doc.surfaces) == 12 and len(doc.curves2d) == 12


def _is_freeform(path: Path) -> bool:
    text = path.read_text("latin-1")
    return any(k in text for k in ("surf", "curv", "cstype"))


@pytest.mark.parametrize("path", [p for p in corpus_files() if _is_freeform(p)],
                         ids=lambda p: p.name)
def test_corpus_free_form_files_read_the_same_with_the_text_api(path):
    # the corpus test of test_fastpath.py reads each file; this reads its text too, so
    # the per-line path (_plain_lines) and the lexer's plain lines see every file
    compare_text(path.read_text("utf-8", errors="replace"))


# --------------------------------------------------------------------------- generated

WORDS = st.sampled_from(["cstype bezier", "cstype rat bspline", "deg 1", "deg 2 2",
                         "curv2 1 2 3", "curv2 -1 -2", "curv 0 1 1 2", "surf 0 1 0 1 1 2 3 4",
                         "surf 0 1 0 1 1/1 2/2 3/3 4/4", "parm u 0 1", "parm v 0 0.5 1",
                         "parm u 0 0 1 1", "trim 0 1 1", "hole 0 1 -1", "scrv 0 1 1",
                         "sp 1 2", "end", "con 1 0 1 1 1 0 1 1", "step 1", "bmat u 1 0 0 1",
                         "vp 0.5 0.5", "v 1 2 3", "vt 0 1", "g a", "# c", ""])
MUTATIONS = st.sampled_from(["", "", "", "  ", "\t", " \\", " # x", "\r", " 0", " x",
                             " 1e400", " -9", "/"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(WORDS, MUTATIONS, st.integers(0, 6)), min_size=1, max_size=25))
def test_random_free_form_files_read_the_same(lines):
    out = []
    for word, mutation, where in lines:
        if mutation and where < len(word) and word:
            word = word[:where] + mutation + word[where:]
        elif mutation:
            word = word + mutation
        out.append(word)
    compare_text(VP + V + "\n".join(out) + "\n")


# --------------------------------------------------------------------------- audit


def _loop_reports(doc, strict: bool, batched: bool):
    report = Report()
    a = _Auditor(doc, report, strict, DEFAULT)
    good = set(range(len(doc.curves2d)))
    try:
        if batched:
            a.all_loops(doc.surfaces, doc.curves2d, good)
        else:
            for surf in doc.surfaces:
                a.loops(surf, doc.curves2d, good)
        raised = None
    except WfbridgeError as exc:
        raised = (type(exc).__name__, str(exc))
    return raised, [(d.code, d.severity, d.message, d.location) for d in report]


def _loops_text(rng: np.random.Generator, n: int) -> str:
    """n surfaces with trim loops that close or not, cross themselves or not, leave the
    surface range or not, use several pieces, and refer to curves that do not exist."""
    out: list[str] = []
    ends: list[int] = []
    nvp = 0
    for k in range(n):
        m = int(rng.integers(3, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, m))
        r = rng.uniform(0.1, 0.45, m)
        pts = np.c_[0.5 + r * np.cos(ang), 0.5 + r * np.sin(ang)]
        kind = k % 5
        if kind == 1:
            rng.shuffle(pts)  # crosses itself, most of the time
        elif kind == 2:
            pts *= 1.8  # leaves the range
        pts = np.vstack([pts, pts[:1]]) if kind != 3 else pts  # 3: open
        out += [f"vp {x!r} {y!r}" for x, y in pts.tolist()]
        ends.append(len(pts) - 1)
        first = nvp + 1
        nvp += len(pts)
        out += ["cstype bezier", "deg 1",
                "curv2 " + " ".join(str(i) for i in range(first, nvp + 1)),
                "parm u " + " ".join(str(i) for i in range(len(pts))), "end"]
    out += ["v 0 0 0", "v 1 0 0", "v 0 1 0", "v 1 1 0"]
    for k in range(n):
        e = ends[k]
        if k % 4 == 0:  # two pieces of one curve
            loops = f"trim 0 {e / 2} {k + 1} {e / 2} {e} {k + 1}"
        else:  # the whole curve, a part of it, or beyond its end
            loops = f"trim 0 {(e, e - 1, e + 1)[k % 7 // 5 + (k % 7 == 6)]} {k + 1}"
        if k % 6 == 5:
            loops += f"\nhole 0 2 {n + 3}"  # no such curv2
        out += ["cstype bezier", "deg 1 1", "surf 0 1 0 1 1 2 3 4", "parm u 0 1",
                "parm v 0 1", loops, "end"]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("strict", [False, True])
def test_loop_checks_together_give_what_they_give_one_by_one(seed, strict):
    doc, _ = wfbridge.loads_lenient(_loops_text(np.random.default_rng(seed), 24), audit=False)
    batched = _loop_reports(doc, strict, True)
    single = _loop_reports(doc, strict, False)
    assert batched == single
    codes = {c.name for c, *_ in single[1]}
    if not strict:
        assert {"LOOP_SELF_INTERSECTS", "LOOP_OUTSIDE_RANGE"} <= codes, codes


def test_the_benchmark_loops_audit_the_same_together_and_one_by_one():
    text, _ = bench_brep.generate(40)
    doc = wfbridge.loads(text, audit=False)
    assert _loop_reports(doc, False, True) == _loop_reports(doc, False, False)


def _bspline_trims() -> str:
    """Rational and plain bspline trims of degrees 2 to 5, pieces sharing parameters."""
    rng = np.random.default_rng(11)
    out, nvp, curves = [], 0, []
    for k in range(24):
        deg = 2 + k % 4
        npts = deg + 1 + k % 3
        ang = np.linspace(0, 2 * np.pi, npts)
        out += [f"vp {0.5 + 0.3 * math.cos(a)!r} {0.5 + 0.3 * math.sin(a)!r} "
                f"{float(rng.uniform(0.5, 2))!r}" for a in ang.tolist()]
        knots = [0] * (deg + 1) + list(range(1, npts - deg)) + [npts - deg] * (deg + 1)
        out += [f"cstype {'rat ' if k % 2 else ''}bspline", f"deg {deg}",
                "curv2 " + " ".join(str(nvp + i + 1) for i in range(npts)),
                "parm u " + " ".join(map(str, knots)), "end"]
        nvp += npts
        curves.append((k + 1, npts - deg))
    out += ["v 0 0 0", "v 1 0 0", "v 0 1 0", "v 1 1 0", "cstype bezier", "deg 1 1"]
    for c, top in curves:
        out += ["surf 0 1 0 1 1 2 3 4", "parm u 0 1", "parm v 0 1",
                f"trim 0 {top} {c}", f"scrv 0.5 {top / 2} {c}", f"scrv 0 {top + 1} {c}", "end"]
    return "\n".join(out) + "\n"


def _sample_docs():
    """Documents of trims: the loops above, the benchmark's rational ones, and both with
    control data that are not finite (set in code: the reader refuses them)."""
    docs = [wfbridge.loads_lenient(_loops_text(np.random.default_rng(s), 24),
                                   audit=False)[0] for s in range(3)]
    docs.append(wfbridge.loads(bench_brep.generate(30)[0], audit=False))
    docs.append(wfbridge.loads_lenient(_bspline_trims(), audit=False)[0])
    for base in (_loops_text(np.random.default_rng(5), 24), bench_brep.generate(30)[0]):
        doc = wfbridge.loads_lenient(base, audit=False)[0]
        doc.vp[3, 0] = np.nan
        doc.vp[17, 2] = np.inf  # a weight of the benchmark's curves
        doc.vp[40, 1] = -np.inf
        docs.append(doc)
    return docs


@pytest.mark.parametrize("k", range(7))
def test_piece_samples_made_together_are_each_curves_own(k):
    doc = _sample_docs()[k]
    curves = doc.curves2d
    sampler = PieceSampler(curves, DEFAULT_LIMITS.loop_check_samples)
    sampler.prepare(doc.surfaces, set(range(len(curves))))
    assert sampler._rows  # curves alike were made together
    checked = 0
    for surf in doc.surfaces:
        for piece in (p for loop in surf.loops for p in loop.pieces):
            if not 0 <= piece.curve < len(curves):
                continue
            try:
                geom = curves[piece.curve].geometry()
            except WfbridgeError as exc:
                with pytest.raises(type(exc)) as got:
                    sampler.range(piece.curve)
                assert (got.value.code, str(got.value)) == (exc.code, str(exc))
                assert piece.curve not in sampler._rows
                continue
            assert sampler.range(piece.curve) == geom.range
            us = np.linspace(piece.u0, piece.u1, DEFAULT_LIMITS.loop_check_samples)
            got_us, pts = sampler.sample(piece.curve, piece.u0, piece.u1)
            ref = geom.evaluate(us)
            assert got_us.tobytes() == us.tobytes()
            assert pts.shape == ref.shape and pts.tobytes() == ref.tobytes()
            checked += 1
    assert checked


@pytest.mark.parametrize("k", range(7))
@pytest.mark.parametrize("strict", [False, True])
def test_loops_with_data_that_are_not_finite_audit_the_same_together(k, strict):
    doc = _sample_docs()[k]
    assert _loop_reports(doc, strict, True) == _loop_reports(doc, strict, False)
    if k >= 5 and not strict:
        assert any(c.name == "PIECE_NOT_EVALUABLE" for c, *_ in
                   _loop_reports(doc, strict, False)[1])


@pytest.mark.parametrize("bounds", [(5, 10**9, 10**9), (10**9, 100, 10**9),
                                    (10**9, 10**9, 3), (5, 100, 3), (6, 102, 4), (0, 0, 0)])
def test_document_budgets_name_the_element_that_crosses_each(bounds):
    text = bench_brep.generate(10)[0] + "cstype bezier\ndeg 1\ncurv 0 1 1 2\nparm u 0 1\nend\n"
    doc = wfbridge.loads(text, audit=False)
    fields = ("max_elements", "max_control_points", "max_trim_pieces")
    limits = dataclasses.replace(DEFAULT_LIMITS, **dict(zip(fields, bounds, strict=True)))
    report = Report()
    ok = _Auditor(doc, report, False, DEFAULT, limits=limits).budgets()
    # the rule, element by element
    want, totals = [], [0, 0, 0]
    for el in (i for i in doc.iter_items() if isinstance(i, wfbridge.model.FreeformElement)):
        pieces = sum(len(loop.pieces) for loop in el.loops) if el.keyword == "surf" else 0
        for k, add in enumerate((1, len(el.cv), pieces)):
            totals[k] += add
        for k, field in enumerate(fields):
            if field not in {f for f, _ in want} and totals[k] > bounds[k]:
                want.append((field, el.location))
    assert [(d.message.split("Limits.")[1].split(";")[0], d.location) for d in report] == want
    assert ok == (not want)
    assert len(want) == sum(b < 10**9 for b in bounds)


# --------------------------------------------------------------------------- parm rule

PARMS = st.lists(st.one_of(st.floats(-5, 5, allow_nan=False), st.sampled_from(
    [0.0, 1.0, 1.0 + 1e-12, 2.0, -0.0, 1e308, -1e308, math.inf, math.nan, 1e-320])),
    min_size=1, max_size=12)


@settings(max_examples=400, deadline=None)
@given(PARMS, st.sampled_from(["bspline", "bezier", "cardinal", "taylor", "bmatrix"]),
       st.integers(1, 4))
def test_parm_rule_on_floats_is_the_numpy_rule(values, cs, n):
    parm = np.array(sorted(values) if len(values) % 3 else values, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):  # np.diff of +-1e308
        assert checks._check_parm(cs, n, parm, DEFAULT) == \
            checks._check_parm_array(cs, n, parm, DEFAULT)


@settings(max_examples=300, deadline=None)
@given(PARMS, st.sampled_from(["bspline", "bezier", "cardinal", "taylor", "bmatrix", "x"]),
       st.sampled_from([1, 2, 3, 3.0, 0, 25, 2.5, None]),
       st.sampled_from([None, 1, 1.0, 2, 0, 1.5]), st.integers(0, 12),
       st.sampled_from([None, (1.0, -1.0, 0.0, 1.0), (1.0, 2.0), (1.0, 0, 0, math.nan)]))
def test_remembered_direction_checks_are_the_checks(values, cs, degree, step, points, bmat):
    d = Direction(cs, degree, np.array(values), None if bmat is None
                  else np.array(bmat, dtype=np.float64).reshape(-1, 2), step)
    with np.errstate(over="ignore", invalid="ignore"):
        want = checks._check_direction(d, points, DEFAULT, DEFAULT_LIMITS)
        first = checks.check_direction(d, points)
        again = checks.check_direction(d, points)
    assert first == want and again == want
    again.append("changed")  # a new list each time
    assert checks.check_direction(d, points) == want
    other = Tolerance(knot=1e-3)  # another tolerance is another key
    with np.errstate(over="ignore", invalid="ignore"):
        assert checks.check_direction(d, points, other) == \
            checks._check_direction(d, points, other, DEFAULT_LIMITS)


def test_parm_rule_repeated_knots():
    for knots in ([0, 0, 0, 0, 1, 1, 1, 1], [0, 0, 0, 0, 0, 1], [0, 1, 1, 1, 1, 2],
                  [0, 1, 1 + 1e-11, 1 + 2e-11, 2], [0, 0, 1, 1, 1, 1]):
        parm = np.array(knots, dtype=np.float64)
        for n in (1, 2, 3):
            got = checks._check_parm("bspline", n, parm, DEFAULT)
            assert got == checks._check_parm_array("bspline", n, parm, DEFAULT)


# --------------------------------------------------------------------------- crossings


def _brute_force(poly: np.ndarray, closed: bool, eps: float):
    """Every pair of segments, in order, with the orientation tests written out."""
    if not len(poly):
        return None
    keep = [0] + [k for k in range(1, len(poly))
                  if math.dist(poly[k], poly[k - 1]) > eps]
    p = poly[keep]
    if closed and len(p) > 1 and math.dist(p[-1], p[0]) <= eps:
        p = p[:-1]
    segs = [(p[k], p[(k + 1) % len(p)]) for k in range(len(p) if closed else len(p) - 1)]
    n = len(segs)
    if n < 4:
        return None
    for i in range(n):
        for j in range(i + 2, n):
            if closed and i == 0 and j == n - 1:
                continue
            (a0, a1), (b0, b1) = segs[i], segs[j]
            if (min(a0[0], a1[0]) - eps > max(b0[0], b1[0]) + eps
                    or min(b0[0], b1[0]) - eps > max(a0[0], a1[0]) + eps
                    or min(a0[1], a1[1]) - eps > max(b0[1], b1[1]) + eps
                    or min(b0[1], b1[1]) - eps > max(a0[1], a1[1]) + eps):
                continue

            def cross(u, v):
                return u[0] * v[1] - u[1] * v[0]
            o1, o2 = cross(a1 - a0, b0 - a0), cross(a1 - a0, b1 - a0)
            o3, o4 = cross(b1 - b0, a0 - b0), cross(b1 - b0, a1 - b0)
            tol = eps * eps
            if all(abs(o) <= tol for o in (o1, o2, o3, o4)):
                continue
            if o1 * o2 <= tol and o3 * o4 <= tol:
                return i, j
    return None


@pytest.mark.parametrize("seed", range(12))
def test_crossings_together_are_the_sweep_and_the_brute_force(seed):
    rng = np.random.default_rng(seed)
    polys, closed, eps = [], [], []
    for k in range(40):
        n = int(rng.choice([0, 1, 3, 5, 8, 33, 33, 33, 60, 129, 150]))
        if k % 3 == 0:
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            poly = np.c_[np.cos(ang), np.sin(ang)]
        elif k % 3 == 1:
            poly = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        else:  # on a grid: touching and collinear segments
            poly = np.cumsum(rng.integers(-1, 2, size=(n, 2)), axis=0).astype(float)
        if n and k % 2:
            poly = np.vstack([poly, poly[:1]])
        polys.append(poly)
        closed.append(bool(rng.integers(0, 2)))
        eps.append(float(rng.choice([0.0, 1e-9, 1e-3])))
    got = geometry.polyline_crossings(polys, closed, eps, 10**9)
    for poly, shut, e, (hit, complete) in zip(polys, closed, eps, got, strict=True):
        assert complete
        a, b = crossings._segments(poly, shut, e)
        sweep = crossings._sweep_crossing(a, b, shut, e, 10**9) if len(a) >= 4 \
            else (None, True)
        assert (hit is None) == (sweep[0] is None)
        if hit is not None:
            assert np.array_equal(hit, sweep[0])
        ref = _brute_force(poly, shut, e)
        assert (hit is None) == (ref is None), (len(poly), shut, e)
        if ref is not None:  # on segment j of the first pair in segment order
            j0, j1 = a[ref[1]], b[ref[1]]
            assert abs((hit[0] - j0[0]) * (j1[1] - j0[1]) - (hit[1] - j0[1])
                       * (j1[0] - j0[0])) <= 1e-9 * (1 + np.abs(j1 - j0).sum()) ** 2


@pytest.mark.parametrize("seed", range(6))
def test_segments_made_together_are_each_polylines_own(seed):
    rng = np.random.default_rng(seed)
    polys, closed, eps = [], [], []
    for k in range(120):
        n = int(rng.choice([0, 1, 2, 3, 5, 33, 33, 33]))
        poly = rng.normal(size=(n, int(rng.choice([2, 2, 3]))))
        kind = k % 8
        if n and kind == 1:
            poly = np.vstack([poly, poly[:1]])  # ends equal: the closing point goes
        elif n and kind == 2:
            poly = np.vstack([poly, poly[:1] + 1e-9])  # ends within eps, not equal
        elif n > 2 and kind == 3:
            poly[2] = poly[1]  # a step of zero
        elif n and kind == 4:
            poly = np.vstack([poly, poly[:1]]) * 1e-160  # squares below the normal range
        elif n and kind == 5:
            poly[-1, 0] = np.nan
        elif n and kind == 6:
            poly = np.vstack([poly, poly[:1]]) * 1e200
        elif n and kind == 7:  # a closing gap whose square is 0: its norm is 0
            poly[0] = 1e-165
            poly = np.vstack([poly, poly[:1] + 1e-170])
        polys.append(poly)
        closed.append(bool(rng.integers(0, 2)) or kind in (1, 2, 4, 7))
        eps.append(1e-175 if kind == 7 else float(rng.choice([0.0, 1e-6, 1e-3, -1.0, 1e-170])))
    with np.errstate(over="ignore", invalid="ignore"):
        got = crossings._segments_many(polys, closed, eps)
        ref = [crossings._segments(p, c, e) for p, c, e in zip(polys, closed, eps, strict=True)]
    for (a, b), (ra, rb) in zip(got, ref, strict=True):
        assert a.shape == ra.shape and b.shape == rb.shape
        assert a.tobytes() == ra.tobytes() and b.tobytes() == rb.tobytes()


@pytest.mark.parametrize("bad", [-1, 0, "last", "count", "far"])
@pytest.mark.parametrize("size", [3, 70])
def test_reference_checks_of_elements_built_in_code(bad, size):
    # the element checks (wfbridge.check) of references set in code, small arrays (read
    # in Python) and large ones alike: the first reference outside is named
    doc = wfbridge.loads(VP + "cstype bezier\ndeg 1\ncurv2 1 2 3\nparm u 0 1 2\nend\n")
    count = len(doc.vp)
    el = doc.curves2d[0]
    cv = np.zeros(size, dtype=np.int64)
    cv[: size // 2] = 1
    value = {"last": count - 1, "count": count, "far": 10**6}.get(bad, bad)
    cv[size // 2] = value
    el.cv = cv
    el.body = [b for b in el.body if b.__class__.__name__ != "Parm"]
    el.body.append(wfbridge.model.Parm("u", np.arange(size, dtype=float)))
    codes = [(d.code.name, d.message) for d in wfbridge.check(doc)
             if d.code.name == "REF_OUT_OF_RANGE"]
    if 0 <= value < count:
        assert codes == []
    else:
        assert codes == [("REF_OUT_OF_RANGE", f"curv2: vp {value + 1} does not exist "
                                              f"({count} in the document)")]


def test_loop_gaps_are_numpys_norms():
    from wfbridge.audit.loops import _norm

    rng = np.random.default_rng(5)
    vecs = [rng.normal(size=int(rng.integers(1, 4))) * 10.0 ** rng.uniform(-170, 170)
            for _ in range(20000)]
    vecs += [np.array(v) for v in ([0.0, -0.0], [np.nan, 1.0], [np.inf, 1.0], [1e-320, 0.0],
                                   [1e200, 1e200], [3, 4])]
    with np.errstate(over="ignore"):
        for v in vecs:
            got, want = _norm(v), float(np.linalg.norm(v))
            assert got == want or (math.isnan(got) and math.isnan(want)), (v, got, want)


def test_crossings_budget_is_reported_as_before():
    poly = np.cumsum(np.random.default_rng(3).normal(size=(300, 2)), axis=0)
    (hit, complete), = geometry.polyline_crossings([poly], [False], [1e-9], 10)
    assert (hit, complete) == (None, False)
    assert geometry.polyline_crossing(poly, False, 1e-9, 10) == (None, False)
