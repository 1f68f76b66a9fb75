"""Property tests: random OBJ files read the same with and without the fast path,
and the native number parsing and printing are exactly Python's."""

from __future__ import annotations

import math
import re
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.core.test_fastpath import NATIVE, compare_text
from wfbridge.reader import scan as fastpath
from wfbridge.writer import fmt

NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")  # the reader's

# --------------------------------------------------------------------------- random files

WS = st.sampled_from([" ", " ", " ", "  ", "\t", " \t ", "\f", "\v"])
GOOD_NUMBERS = st.one_of(
    st.integers(-20, 20).map(str),
    st.floats(-1e6, 1e6, allow_nan=False).map(repr),
    st.from_regex(r"\A[+-]?(?:[0-9]{1,20}\.?[0-9]{0,20}|\.[0-9]{1,20})(?:[eE][+-]?[0-9]{1,3})?\Z"),
    st.sampled_from(["0", "-0", "+0.", ".5", "1e400", "-1e-400", "0.0", "-1", "0.5", "2"]),
)
BAD_NUMBERS = st.sampled_from(["x", "1e", ".", "-", "1,5", "nan", "inf", "0x1", "1_0", "١",
                               "1.2.3", "#", "1#"])


def rarely(common, rare, percent: int = 4):
    """``rare`` about ``percent`` % of the time, else ``common``."""
    return st.integers(0, 99).flatmap(lambda k: rare if k < percent else common)


NUMBERS = rarely(GOOD_NUMBERS, BAD_NUMBERS)


@st.composite
def vertex_line(draw):
    kw = draw(st.sampled_from(["v", "v", "v", "vt", "vn", "vp"]))
    want = {"v": [3, 3, 4, 6, 7], "vt": [1, 2, 3], "vn": [3], "vp": [1, 2, 3]}[kw]
    n = draw(rarely(st.sampled_from(want), st.integers(0, 8), 8))
    return kw, [draw(NUMBERS) for _ in range(n)]


@st.composite
def polygon_line(draw):
    kw = draw(st.sampled_from(["f", "f", "f", "f", "l", "p", "fo"]))
    forms = {"f": ["v", "v/t", "v/t/n", "v//n"], "fo": ["v", "v/t/n"], "l": ["v", "v/t"],
             "p": ["v"]}[kw]
    form = draw(st.sampled_from(forms))
    n = draw(rarely(st.integers({"f": 3, "fo": 3, "l": 2, "p": 1}[kw], 6), st.integers(0, 2)))
    ref = rarely(st.sampled_from([1, 2, 3, -1, -2, -3, 1, 2, -1]),
                 st.integers(-100, 100), 6)

    def r() -> str:
        x = draw(ref)
        return draw(rarely(st.just(str(x)), st.sampled_from(
            [f"+{x}" if x >= 0 else str(x), f"0{x}" if x >= 0 else str(x), "0", "x"]), 5))

    toks = []
    for _ in range(n):
        f = draw(rarely(st.just(form), st.sampled_from(forms + ["v/", "/v", "v//"]), 3))
        toks.append(f.replace("v", "\0").replace("t", r()).replace("n", r()).replace("\0", r()))
    return kw, toks


STATE_LINES = st.sampled_from([
    "g a", "g a b", "g", "usemtl red", "usemtl", "usemtl two words", "s 1", "s off", "s x",
    "o thing", "mtllib m.mtl", "lod 5", "lod 500", "bevel on", "c_interp maybe", "usemap off",
    "maplib a b", "cstype bezier", "cstype rat bspline", "deg 1", "deg 3 3", "res 4 4",
    "shadow_obj s.obj", "mg 1 0.5", "xyz 1 2 3", "V 1 2 3", "vc 1 1 1",
])
OTHER_LINES = st.sampled_from([
    "# a comment", "#", "   # indented", "", "   ", "\t", "curv 0 1 1 2", "curv2 1 2",
    "surf 0 1 0 1 1 2 3 4", "parm u 0 1", "end", "sp 1", "trim 0 1 1", "hole 0 1 1",
    "con 1 0 1 1 1 0 1 1", "cdc 1 2 3 4", "bzp 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16",
    "call other.obj", "csh echo hi", "step 1", "bmat u 1 0 0 1",
])
NOISE = st.sampled_from(["\r", "\x00", "é", "中", "\u00a0", "#c", " # c", "\\", "\\"])


@st.composite
def obj_line(draw) -> str:
    kind = draw(st.sampled_from(["vertex"] * 4 + ["polygon"] * 4 + ["state"] * 2 + ["other"]))
    if kind == "vertex":
        kw, toks = draw(vertex_line())
    elif kind == "polygon":
        kw, toks = draw(polygon_line())
    else:
        text = draw(STATE_LINES if kind == "state" else OTHER_LINES)
        kw, toks = (text.split(" ")[0], text.split(" ")[1:]) if text.strip() else ("", [])
    lead = draw(st.sampled_from(["", "", "", " ", "\t"]))
    line = lead + kw
    for t in toks:
        line += draw(WS) + t
    line += draw(st.sampled_from(["", "", "", " ", "\t "]))
    noise = draw(rarely(st.just(""), NOISE, 8))
    if noise == "\\":
        line += draw(st.sampled_from([" \\", "\\"]))
    elif noise:
        at = draw(st.integers(0, len(line)))
        line = line[:at] + noise + line[at:]
    return line


@st.composite
def obj_text(draw) -> str:
    lines = []
    if draw(st.integers(0, 9)):
        for kw, k in (("v", 3), ("vt", 2), ("vn", 3)):
            lines += [kw + " 0" * k] * draw(st.integers(0, 4))
    lines += draw(st.lists(obj_line(), min_size=0, max_size=40))
    out = []
    for line in lines:
        out.append(line + draw(st.sampled_from(["\n", "\n", "\n", "\r\n"])))
    text = "".join(out)
    if text and draw(st.booleans()):
        text = text.rstrip("\r\n")
    return text


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obj_text())
def test_random_files_read_the_same_with_and_without_the_fast_path(text):
    compare_text(text)


MESH_NUMBERS = ["0", "1", "-1", "0.5", "-0.25", "1e-3", "2.5E+2", ".75", "3.", "-0",
                "0.1234567", "123456.789", "0.30000000000000004", "1e400", "7e-310"]
MESH_STATE = ["g a", "g b c", "usemtl red", "usemtl blue", "s 1", "s off", "o x", "# c"]


def mesh_text(rnd) -> str:
    """Mostly valid: vertex runs and faces whose references mostly resolve."""
    out, nv, nt, nn = [], 0, 0, 0

    def ref(count: int) -> str:
        if count == 0 or rnd.random() < 0.02:
            return str(rnd.choice([0, 1, count + 1, -count - 1]))
        i = rnd.randint(1, count)
        return str(i if rnd.random() < 0.5 else i - count - 1)

    for _ in range(rnd.randint(1, 12)):
        for _ in range(rnd.randint(0, 8)):
            kw = rnd.choice(["v", "v", "vt", "vn"])
            k = {"v": rnd.choice([3, 3, 4, 6]), "vt": rnd.choice([1, 2, 3]), "vn": 3}[kw]
            vals = [rnd.choice(MESH_NUMBERS) if rnd.random() < 0.5 else repr(rnd.uniform(-9, 9))
                    for _ in range(k)]
            out.append(kw + " " + " ".join(vals))
            nv += kw == "v"
            nt += kw == "vt"
            nn += kw == "vn"
        if rnd.random() < 0.5:
            out.append(rnd.choice(MESH_STATE))
        for _ in range(rnd.randint(0, 8)):
            form = rnd.choice(["v", "v/t", "v/t/n", "v//n"])
            corners = [form.replace("t", ref(nt)).replace("n", ref(nn)).replace("v", ref(nv), 1)
                       for _ in range(rnd.randint(3, 5))]
            out.append(rnd.choice(["f ", "f ", "f ", "l ", "p "]) + " ".join(corners))
    sep = rnd.choice(["\n", "\n", "\r\n"])
    return sep.join(out) + (sep if rnd.random() < 0.8 else "")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False))
def test_random_meshes_read_the_same_with_and_without_the_fast_path(rnd):
    compare_text(mesh_text(rnd))


RUN_SHAPES = [
    ("v", "v {a} {b} {c}"), ("v", "v {a} {b} {c} {w}"), ("v", "v {a} {b} {c} 0.5 0.25 1"),
    ("vt", "vt {a} {b}"), ("vt", "vt {a}"), ("vt", "vt {a} {b} {c}"), ("vn", "vn {a} {b} {c}"),
    ("vp", "vp {a} {b}"), ("f", "f {i} {j} {k}"), ("f", "f {i}/{i} {j}/{j} {k}/{k}"),
    ("f", "f {i}/{i}/{i} {j}/{j}/{j} {k}/{k}/{k} {i}/{i}/{i}"),
    ("f", "f {i}//{i} {j}//{j} {k}//{k}"),
    ("l", "l {i} {j}"), ("l", "l {i}/{i} {j}/{j} {k}/{k}"), ("p", "p {i} {j} {k}"),
]
MUTATIONS = list(" /\t\r\n#\\-+.eE0x,") + ["//", "  ", "\r\n", "-0", "99", "é", "nan"]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(0, 3))
def test_runs_with_a_few_defects_read_the_same(rnd, defects):
    """Long runs of one shape (the bulk path of the Python scanner), a few characters off."""
    nv = 30
    head = "".join(f"v {i} {i % 3} 0\nvt {i % 5 / 4} 0.5\nvn 0 0 1\n" for i in range(nv))
    lines = []
    for _ in range(rnd.randint(1, 3)):
        kw, shape = rnd.choice(RUN_SHAPES)
        for _ in range(rnd.randint(8, 40)):
            i, j, k = (rnd.choice([rnd.randint(1, nv), -rnd.randint(1, nv)]) for _ in range(3))
            a, b, c = (rnd.choice(["0", "1", "-0.5", "2.25", "1e-3", repr(rnd.uniform(-9, 9))])
                       for _ in range(3))
            lines.append(shape.format(i=i, j=j, k=k, a=a, b=b, c=c, w=rnd.choice(["1", "0.5"])))
        if rnd.random() < 0.3:
            lines.append(rnd.choice(["g part", "usemtl red", "# note", "s 1"]))
    sep = rnd.choice(["\n", "\r\n"])
    text = head + sep.join(lines) + sep
    for _ in range(defects):
        at = rnd.randrange(len(head), len(text))
        m = rnd.choice(MUTATIONS)
        text = text[:at] + m + text[at + rnd.choice([0, 0, 1]):]
    compare_text(text)


# --------------------------------------------------------------------------- numbers

needs_native = pytest.mark.skipif(not NATIVE, reason="native extension not built")
VALID = st.one_of(
    st.from_regex(r"\A[+-]?(?:[0-9]{1,25}\.?[0-9]{0,25}|\.[0-9]{1,25})(?:[eE][+-]?[0-9]{1,3})?\Z"),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(lambda x: f"{x:.9g}"),
)


def _same_float(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


def _parses_as_python(tok: str) -> bool:
    """The native parser gives float(tok) exactly, or declines (None) what overflows."""
    got, want = fastpath._native_module.parse_float(tok.encode()), float(tok)
    if math.isinf(want):
        return got is None  # out of the float64 range: left to the general reader
    return got is not None and _same_float(got, want)


@needs_native
@settings(max_examples=1500, deadline=None)
@given(VALID)
def test_native_number_parsing_is_python_float(tok):
    assert _parses_as_python(tok)


@needs_native
@settings(max_examples=1500, deadline=None)
@given(st.text(alphabet="0123456789+-.eE x/\t#", max_size=14))
def test_native_number_syntax_is_the_readers_regex(tok):
    if NUMBER.match(tok):
        assert _parses_as_python(tok)
    else:
        assert fastpath._native_module.parse_float(tok.encode()) is None


@needs_native
@settings(max_examples=3000, deadline=None)
@given(st.floats())
def test_native_float_text_is_the_writers(x):
    assert fastpath._native_module.repr_float(x) == fmt(x)


@needs_native
def test_native_numbers_in_bulk():
    mod = fastpath._native_module
    rng = np.random.default_rng(11)
    bits = rng.integers(0, 2**63, 40_000, dtype=np.uint64) * np.uint64(2)
    cases = [*bits.view(np.float64).tolist(),
             *(rng.random(40_000) * 10.0 ** rng.integers(-9, 25, 40_000)).round(7).tolist(),
             *(2.0 ** rng.integers(-60, 120, 5000)).tolist(),
             *(10.0 ** rng.integers(-9, 37, 5000) * (1 + 2.0 ** -52)).tolist()]
    for x in cases:
        if math.isfinite(x):
            want = fmt(x)
            assert mod.repr_float(x) == want
            assert _same_float(mod.parse_float(want.encode()), x)
    for digits in range(1, 24):
        for _ in range(300):
            tok = f"{rng.integers(0, 10 ** min(digits, 18))}.{rng.integers(0, 10**6)}e" \
                  f"{rng.integers(-330, 310)}"
            assert _parses_as_python(tok)
