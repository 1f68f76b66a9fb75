"""Issue 10, the format core: what small hostile files did to the reader, audit and writer.

One test per finding. Where the old behaviour ran away (memory, time, a blocked read),
the work runs in a subprocess with an address-space limit and a wall-clock timeout,
so that a regression fails the test instead of taking the machine down.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest

import wfbridge
from tests.helpers import ROOT
from wfbridge import Code, dumps, loads, loads_lenient
from wfbridge.diagnostics import ObjFileError, WfbridgeError
from wfbridge.limits import DEFAULT_LIMITS

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
BIG = "9" * 5000  # more digits than int() takes (sys.get_int_max_str_digits(): 4300)


def bounded(code: str, *, memory_mb: int = 600, seconds: float = 60) -> str:
    """Run ``code`` in a fresh interpreter with RLIMIT_AS and a timeout; its stdout.

    The address-space limit counts what Python, numpy and wfbridge map at import
    (about 100 MB with one BLAS thread), so ``memory_mb`` is that plus the work.
    """
    prelude = textwrap.dedent(f"""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, ({memory_mb << 20}, {memory_mb << 20}))
    """)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", prelude + textwrap.dedent(code)],
                       capture_output=True, text=True, timeout=seconds, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


def trim_loop(n: int, cross: bool = False) -> str:
    """A bilinear patch over [0, 1]^2 trimmed by one loop of ``n`` straight curv2 pieces
    round a circle (``cross``: two far corners swapped, so that the loop crosses itself)."""
    out = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "v 1 1 0"]
    pts = [(0.5 + 0.4 * math.cos(2 * math.pi * k / n), 0.5 + 0.4 * math.sin(2 * math.pi * k / n))
           for k in range(n)]
    if cross:
        pts[1], pts[n // 2] = pts[n // 2], pts[1]
    out += [f"vp {x!r} {y!r}" for x, y in pts]
    out += ["cstype bezier", "deg 1"]
    for k in range(n):
        out += [f"curv2 {k + 1} {(k + 1) % n + 1}", "parm u 0 1", "end"]
    out += ["deg 1 1", "surf 0 1 0 1 1 2 3 4", "parm u 0 1", "parm v 0 1",
            "trim " + " ".join(f"0 1 {k + 1}" for k in range(n)), "end"]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- 1 long integers


@pytest.mark.parametrize("text, code", [
    (f"lod {BIG}\n", Code.BAD_NUMBER),
    (f"s {BIG}\n", Code.BAD_NUMBER),
    (f"deg {BIG}\n", Code.BAD_NUMBER),
    (f"res {BIG} 1\n", Code.BAD_NUMBER),
    (f"mg 1 {BIG}\n", None),  # a float: inside the float64 range only when short
    (f"v {BIG} 0 0\n", Code.BAD_NUMBER),
    (TRI + f"f 1 2 {BIG}\n", Code.REF_OUT_OF_RANGE),
    (TRI + f"f 1 2 -{BIG}\n", Code.REF_OUT_OF_RANGE),
    (TRI + "f 1 2 " + "0" * 5000 + "3\n", None),  # leading zeros: the number 3
    (f"vp 0.5\ncstype bezier\ndeg 1\ncurv2 1 {BIG}\nend\n", Code.REF_OUT_OF_RANGE),
])
@pytest.mark.parametrize("native", ["1", "0"])
def test_integer_of_5000_digits_is_a_located_diagnostic(text, code, native, monkeypatch):
    # the only crash 7,200 fuzzed files found: int() raised ValueError (4300-digit bound)
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "0" if native == "1" else "1")
    doc, rep = loads_lenient(text)
    if code is None:
        assert not rep.errors or all(d.code is Code.BAD_NUMBER for d in rep.errors)
        return
    diags = [d for d in rep.errors if d.code is code]
    assert diags, [str(d) for d in rep]
    assert diags[0].location.line >= 1 and diags[0].location.col > 1
    assert len(diags[0].message) < 200  # the token is cut in the message, not 5000 digits
    with pytest.raises(WfbridgeError):
        loads(text)
    loads_lenient(dumps(doc))  # what is kept writes and reads back


def test_dollar_with_5000_digits_is_left_as_it_is(tmp_path):
    (tmp_path / "b.obj").write_text(f"g ${BIG}\n")
    (tmp_path / "a.obj").write_text("call b.obj x\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert rep.has(Code.CALL_ARGUMENT_MISSING)


# --------------------------------------------------------------------------- 2 main inputs


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "link-to-dev-zero", "folder"])
def test_special_files_are_refused_before_any_read(tmp_path, kind):
    # a FIFO blocked check forever; /dev/zero (or a link to it) grew to 3.6 GB
    target = tmp_path / "x.obj"
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "dev-zero":
        target = "/dev/zero"
    elif kind == "link-to-dev-zero":
        target.symlink_to("/dev/zero")
    else:
        target.mkdir()
    out = bounded(f"""
        import wfbridge
        from wfbridge.diagnostics import ObjFileError
        for read in (wfbridge.read, wfbridge.read_lenient):
            try:
                read({str(target)!r})
            except ObjFileError as e:
                print(e.diagnostic.code.name, e.diagnostic.message)
    """, memory_mb=400, seconds=30)
    lines = out.splitlines()
    assert len(lines) == 2 and all(ln.startswith("FILE_UNREADABLE") for ln in lines), out
    assert "only regular files are read" in lines[0]


def test_file_size_bound_is_checked_before_reading(tmp_path):
    f = tmp_path / "a.obj"
    f.write_text(TRI * 100)
    limits = replace(DEFAULT_LIMITS, max_file_bytes=100)
    with pytest.raises(ObjFileError) as err:
        wfbridge.read_lenient(f, limits=limits)
    assert err.value.diagnostic.code is Code.LIMIT_EXCEEDED
    assert "Limits.max_file_bytes" in err.value.diagnostic.message
    assert DEFAULT_LIMITS.max_file_bytes >= 1 << 30  # generous by default
    wfbridge.read(f)


def test_empty_and_unsized_files_read_in_bounded_memory(tmp_path):
    # a file whose size is 0 (empty, or /proc) is read in pieces: no buffer of
    # Limits.max_file_bytes is allocated up front
    empty = tmp_path / "empty.obj"
    empty.write_bytes(b"")
    out = bounded(f"""
        import wfbridge
        doc, rep = wfbridge.read_lenient({str(empty)!r})
        print(len(doc.items), len(rep.errors))
        doc, rep = wfbridge.read_lenient("/proc/self/status")
        print(len(doc.items) > 0)
    """, memory_mb=400, seconds=30)
    assert out.split() == ["0", "0", "True"]


def test_nul_byte_in_the_path_is_a_clear_error():
    for read in (wfbridge.read, wfbridge.read_lenient):
        with pytest.raises(ObjFileError) as err:
            read("a\x00b.obj")
        assert err.value.diagnostic.code is Code.FILE_UNREADABLE
        assert "NUL byte" in err.value.diagnostic.message


# --------------------------------------------------------------------------- 3 binary input


def test_binary_input_is_refused(tmp_path):
    # /bin/ls renamed x.obj passed check --strict with exit 0 and 495 warnings
    exe = next(p for p in ("/bin/ls", "/usr/bin/ls", sys.executable) if os.path.exists(p))
    f = tmp_path / "x.obj"
    f.write_bytes(open(exe, "rb").read())
    for read in (wfbridge.read, wfbridge.read_lenient):
        with pytest.raises(ObjFileError) as err:
            read(f)
        diag = err.value.diagnostic
        assert diag.code is Code.FILE_NOT_TEXT and diag.location.line >= 1
    # control bytes without a NUL, above the share
    g = tmp_path / "ctl.obj"
    g.write_bytes(bytes(range(1, 9)) * 200 + b"\nv 0 0 0\n")
    with pytest.raises(ObjFileError) as err:
        wfbridge.read_lenient(g)
    assert err.value.diagnostic.code is Code.FILE_NOT_TEXT
    assert "Limits.max_control_share" in err.value.diagnostic.message
    # UTF-16 is not OBJ text either
    h = tmp_path / "u16.obj"
    h.write_bytes(TRI.encode("utf-16"))
    with pytest.raises(ObjFileError):
        wfbridge.read_lenient(h)
    # a few escape and form-feed characters in names are still text
    k = tmp_path / "esc.obj"
    k.write_bytes(b"g \x1b[31mred\x1b[0m\n\x0c" + TRI.encode())
    assert len(wfbridge.read(k).v) == 3


def test_binary_called_file_is_a_located_error(tmp_path):
    (tmp_path / "b.obj").write_bytes(b"v 0 0 0\n\x00\x01\x02")
    (tmp_path / "a.obj").write_text(TRI + "call b.obj\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    (diag,) = [d for d in rep.errors if d.code is Code.FILE_NOT_TEXT]
    assert diag.location.line == 4 and len(doc.v) == 3


# --------------------------------------------------------------------------- 4 encoding


def test_text_is_decoded_per_line_and_written_back_as_read(tmp_path):
    # one stray byte made the whole file Latin-1: 'g Grün' was written back as 'GrÃ¼n'
    data = (b"g Gr\xc3\xbcn\n" + TRI.encode() + b"g caf\xe9\nf 1 2 3\nusemtl \xe9t\xe9\n"
            b"f 1 2 3\n# \xfe\n")
    f = tmp_path / "a.obj"
    f.write_bytes(data)
    doc = wfbridge.read(f)
    bad = [d for d in doc.report if d.code is Code.BAD_ENCODING]
    assert [(d.location.line, d.location.col) for d in bad] == [(5, 6), (7, 8), (9, 3)]
    assert all(d.location.path == str(f) for d in bad)
    # names are ordinary text (Latin-1 where the line is not UTF-8) for every engine
    groups = [i.values[0] for i in doc.items if getattr(i, "keyword", "") == "g"]
    assert groups == ["Grün", "café"]
    assert "usemtl été\n" in doc.dumps()  # dumps: text, those lines in UTF-8
    out = tmp_path / "b.obj"
    wfbridge.write(doc, out)
    assert out.read_bytes() == data  # write: the original bytes, line by line
    assert wfbridge.writer.dump_bytes(doc) == data
    again = wfbridge.read(out)
    assert again.equals(doc) and wfbridge.writer.dump_bytes(again) == data


def test_latin1_lines_in_called_files_and_unreadable_vertices_keep_their_bytes(tmp_path):
    (tmp_path / "b.obj").write_bytes(b"g \xe9\nv 1 2 \xe9\n# \xff\n")
    (tmp_path / "a.obj").write_bytes(b"v 0 0 0\ncall b.obj\ng \xc3\xa9\n")
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert {(d.location.path.rsplit("/", 1)[-1], d.location.line)
            for d in rep if d.code is Code.BAD_ENCODING} == {("b.obj", 1), ("b.obj", 2),
                                                            ("b.obj", 3)}
    assert wfbridge.writer.dump_bytes(doc, inline_calls=True) == (
        b"v 0 0 0\ng \xe9\nv 1 2 \xe9\n# \xff\ng \xc3\xa9\n")


def test_encoding_warnings_are_bounded(tmp_path):
    f = tmp_path / "a.obj"
    f.write_bytes(b"g \xe9\n" * 50)
    limits = replace(DEFAULT_LIMITS, max_encoding_warnings=10)
    doc, rep = wfbridge.read_lenient(f, limits=limits)
    bad = [d for d in rep if d.code is Code.BAD_ENCODING]
    assert len(bad) == 11 and "40 more lines" in bad[-1].message


# --------------------------------------------------------------------------- 5 writer


@pytest.mark.parametrize("text", [
    "g a\\\\\n\n" + TRI + "f 1 2 3\n",      # the name a\ (read from 'g a\\' and a blank line)
    "usemtl m\\\\\n\nf_unknown x\\\\\n\n" + TRI,
    "csh echo \\\\\n\n",
])
def test_name_ending_in_a_backslash_round_trips(text):
    # 'g a\' was written at a line end: the next read joined the following line and a
    # face disappeared
    doc, _ = loads_lenient(text)
    out = dumps(doc)
    back, rep = loads_lenient(out)
    assert back.equals(doc) and dumps(back) == out
    assert len(back.faces.offsets) == len(doc.faces.offsets)


def test_builder_name_ending_in_a_backslash_keeps_the_face():
    from wfbridge.writer import statement_line

    assert statement_line("g a\\") == "g a\\\\\n\n"
    assert statement_line("g a") == "g a\n"
    doc, _ = loads_lenient("g a\n" + TRI + "f 1 2 3\n")
    doc.items[0].values = ("a\\",)
    back, _ = loads_lenient(dumps(doc))
    assert back.attribute("g").values == ("a\\",) and len(back.faces.offsets) == 2


# --------------------------------------------------------------------------- 6 $n and call


def test_substitution_is_stopped_before_the_text_is_built(tmp_path):
    # 9.5 KB turned into 900 MB of text under the 1 GiB limit (2.6 GB, 40 s, no diagnostic)
    arg = "v" * 2000
    (tmp_path / "c.obj").write_text(("g " + "$1" * 2000 + "\n") * 1)
    (tmp_path / "b.obj").write_text("call c.obj " + "$1" * 2000 + "\n")
    (tmp_path / "a.obj").write_text(f"call b.obj {arg}\n")
    out = bounded(f"""
        import wfbridge
        doc, rep = wfbridge.read_lenient({str(tmp_path / "a.obj")!r})
        for d in rep.errors:
            print(d.code.name, d.location.line, d.message)
    """, memory_mb=500, seconds=30)
    assert out.startswith("LIMIT_EXCEEDED 1 call c.obj: $n substitution"), out
    assert "Limits.max_substitution_bytes" in out


def test_substitution_counts_toward_call_bytes(tmp_path):
    (tmp_path / "b.obj").write_text("g " + "$1" * 1000 + "\n")
    (tmp_path / "a.obj").write_text("call b.obj " + "x" * 1000 + "\n")
    limits = replace(DEFAULT_LIMITS, max_call_bytes=100_000)
    doc, rep = wfbridge.read_lenient(tmp_path / "a.obj", limits=limits)
    (diag,) = rep.errors
    assert diag.code is Code.LIMIT_EXCEEDED and "Limits.max_call_bytes" in diag.message
    ok, rep = wfbridge.read_lenient(tmp_path / "a.obj")
    assert not rep.errors and len(ok.attribute("g").values[0]) == 1_000_000


# --------------------------------------------------------------------------- 7 loops


def _brute_force(poly: np.ndarray, closed: bool, eps: float):
    """The n x n reference: every pair of non-adjacent segments, in (i, j) order."""
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(poly, axis=0), axis=1) > eps
    poly = poly[keep]
    if closed and len(poly) > 1 and np.linalg.norm(poly[-1] - poly[0]) <= eps:
        poly = poly[:-1]
    b = np.roll(poly, -1, axis=0) if closed else poly[1:]
    a = poly[:len(b)]
    n = len(a)

    def cross(u, v):
        return u[0] * v[1] - u[1] * v[0]

    def on(p, q, r):  # r on segment pq (collinear)
        return min(p[0], q[0]) - eps <= r[0] <= max(p[0], q[0]) + eps and \
            min(p[1], q[1]) - eps <= r[1] <= max(p[1], q[1]) + eps

    for i in range(n):
        for j in range(i + 2, n):
            if closed and i == 0 and j == n - 1:
                continue
            d1 = cross(b[i] - a[i], a[j] - a[i])
            d2 = cross(b[i] - a[i], b[j] - a[i])
            d3 = cross(b[j] - a[j], a[i] - a[j])
            d4 = cross(b[j] - a[j], b[i] - a[j])
            if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 and d2 and d3 and d4:
                return a[j] + d1 / (d1 - d2) * (b[j] - a[j])  # the crossing, on segment j
    return None


@pytest.mark.parametrize("seed", range(24))
def test_self_intersection_sweep_agrees_with_brute_force(seed):
    from wfbridge.geometry import polyline_crossing

    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 60))
    if seed % 3 == 0:  # a star polygon: simple
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = rng.uniform(0.5, 1.0, n)
        poly = np.c_[r * np.cos(ang), r * np.sin(ang)]
    else:  # a random walk: crosses itself most of the time
        poly = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    closed = seed % 2 == 0
    hit, complete = polyline_crossing(poly, closed, 1e-9, 10**9)
    ref = _brute_force(poly, closed, 1e-9)
    assert complete
    assert (hit is None) == (ref is None), (hit, ref)
    if ref is not None:  # the first crossing in segment order, at the same place
        assert np.allclose(hit, ref, atol=1e-9)


def test_loop_of_1000_pieces_checks_fast_and_small():
    # a trim loop of 300 pieces built n x n arrays (3.5 GB, MemoryError); 1000 asked 15 GiB.
    # Fast is counted, not timed: the check may test at most a fifth of the 499,500
    # pairs of all against all (Limits.max_loop_pairs = 100,000 here; the sweep's
    # candidates are about 86,000 for the crossing loop), and a check that needs more
    # says so with LIMIT_EXCEEDED.
    out = bounded("""
        import dataclasses
        import wfbridge
        from wfbridge.limits import DEFAULT_LIMITS
        from tests.regressions.test_issue10_core import trim_loop
        limits = dataclasses.replace(DEFAULT_LIMITS, max_loop_pairs=100_000)
        for cross in (False, True):
            doc, rep = wfbridge.loads_lenient(trim_loop(1000, cross), limits=limits)
            print(cross, sorted({d.code.name for d in rep}))
        status = dict(line.split(":", 1) for line in open("/proc/self/status"))
        print(int(status["VmHWM"].split()[0]) // 1024)  # peak resident MB
    """, memory_mb=300, seconds=60)  # about 200 MB above what the imports map; ~1 s
    simple, crossing, peak = out.splitlines()
    assert int(peak) < 200
    assert simple.split(maxsplit=1)[1] == "[]"          # checked within the pairs, clean
    assert "LOOP_SELF_INTERSECTS" in crossing and "LIMIT_EXCEEDED" not in crossing


def test_loop_pair_bound_is_reported_not_silent():
    limits = replace(DEFAULT_LIMITS, max_loop_pairs=10)
    doc, rep = loads_lenient(trim_loop(50), limits=limits)
    (diag,) = [d for d in rep if d.code is Code.LIMIT_EXCEEDED]
    assert "Limits.max_loop_pairs" in diag.message and not rep.errors


# --------------------------------------------------------------------------- 8 budgets


@pytest.mark.parametrize("field, value", [("max_elements", 40), ("max_trim_pieces", 50),
                                          ("max_control_points", 60)])
def test_per_document_budgets_are_located_and_named(field, value):
    limits = replace(DEFAULT_LIMITS, **{field: value})
    text = trim_loop(100)
    doc, rep = loads_lenient(text, limits=limits)
    diags = [d for d in rep.errors if d.code is Code.LIMIT_EXCEEDED]
    assert [f"Limits.{field}" in d.message for d in diags] == [True]
    assert diags[0].location.line > 1
    with pytest.raises(WfbridgeError):
        loads(text, limits=limits)
    assert not loads_lenient(text)[1].errors


def test_budgets_bound_a_call_fan_out(tmp_path):
    # three 2.5 KB files expanded to 9,900 surfaces through call
    patch = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ncstype bezier\ndeg 1 1\n"
             "surf 0 1 0 1 -4 -3 -2 -1\nparm u 0 1\nparm v 0 1\nend\n")
    (tmp_path / "c.obj").write_text(patch * 10)
    (tmp_path / "b.obj").write_text("call c.obj\n" * 30)
    (tmp_path / "a.obj").write_text("call b.obj\n" * 30)
    limits = replace(DEFAULT_LIMITS, max_elements=1000)
    out = bounded(f"""
        import dataclasses, wfbridge
        from wfbridge.limits import DEFAULT_LIMITS
        limits = dataclasses.replace(DEFAULT_LIMITS, max_elements={limits.max_elements})
        doc, rep = wfbridge.read_lenient({str(tmp_path / "a.obj")!r}, limits=limits)
        print(len(doc.surfaces), [d.code.name for d in rep.errors])
    """, memory_mb=800, seconds=60)
    assert out.split(maxsplit=1) == ["9000", "['LIMIT_EXCEEDED']\n"]


# --------------------------------------------------------------------------- environment


@pytest.mark.parametrize("value", ["abc", "0", "-3", "9" * 30, "1.5"])
def test_bad_threads_variable_is_a_clear_error(value, monkeypatch):
    # WFBRIDGE_THREADS=abc ended in a ValueError traceback
    monkeypatch.setenv("WFBRIDGE_THREADS", value)
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "0")
    with pytest.raises(WfbridgeError) as err:
        loads(TRI)
    assert err.value.diagnostic.code is Code.OPTION_INVALID
    assert "WFBRIDGE_THREADS" in err.value.diagnostic.message
    monkeypatch.setenv("WFBRIDGE_THREADS", "2")
    assert len(loads(TRI).v) == 3


def test_builder_comment_with_a_line_break_is_refused():
    # a comment holding "\n" would be written as a comment and a statement
    doc = wfbridge.Document()
    with pytest.raises(ValueError, match="one line"):
        doc.comment("note\nf 1 2 3")
    doc.comment("note")
    assert dumps(doc) == "# note\n"


@pytest.mark.parametrize("native", ["0", "1"])
def test_long_digit_runs_do_not_make_the_number_regex_backtrack(native):
    # found by tests/properties/test_fuzz_commands.py: "[0-9]+\.?[0-9]*" split a run of
    # digits in n ways; a line of 5,000-digit tokens that did not match took 2.4 s per
    # match in the pure-Python scanner (18 s for a 10 KB file). The backtracking grew
    # with the square of the run (0.07 s at 1,000 digits, 0.53 s at 4,000), so the runs
    # here are 20,000 digits: the old pattern would need about 16 x 18 s = 5 minutes,
    # the unambiguous one takes 0.08 s (native) and 0.21 s (Python scanner) measured
    # here. The bound of 10 s is 50 times that and 30 times below the old behaviour.
    out = bounded(f"""
        import os, time
        os.environ["WFBRIDGE_NO_NATIVE"] = "{'0' if native == '1' else '1'}"
        import wfbridge
        big = "9" * 20000
        text = "".join(f"v {{big}} {{big}} {{big}}x\\n" for _ in range(10))
        text += f"vp {{big}}5.{{big}} {{big}} 1e\\nv 1 2 3\\n"
        t = time.perf_counter()
        doc, rep = wfbridge.loads_lenient(text)
        print(round(time.perf_counter() - t, 3), len(rep.errors), len(doc.v))
    """, memory_mb=400, seconds=120)
    seconds, errors, nv = out.split()
    assert int(errors) == 11 and int(nv) == 11
    assert float(seconds) < 10.0


def test_called_fifo_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "b.obj")
    (tmp_path / "a.obj").write_text(TRI + "call b.obj\n")
    out = bounded(f"""
        import wfbridge
        doc, rep = wfbridge.read_lenient({str(tmp_path / "a.obj")!r})
        print(len(doc.v), [(d.code.name, d.location.line) for d in rep.errors])
        print(rep.errors[0].message)
    """, memory_mb=400, seconds=30)
    first, message = out.splitlines()
    assert first == "3 [('CALL_NOT_FOUND', 4)]" and "not a regular file" in message
