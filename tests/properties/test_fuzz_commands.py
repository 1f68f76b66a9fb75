"""Fuzz: mutated corpus files through every command's reader path never crash.

The suite's bounded form of ``bench/fuzz.py`` (issue 10): Hypothesis mutates corpus
files (byte flips, inserted and deleted bytes, duplicated and dropped lines, numbers
replaced by huge, tiny, non-finite or 5,000-digit values, lines spliced from other
files, continuations, NUL and non-UTF-8 bytes, truncation), writes each to a file and
runs what ``check``, ``info`` and ``upgrade`` run: ``read_lenient``, ``read``,
``check``, ``upgrade``, ``dumps``, ``write``, ``loads`` and ``loads_lenient``, with the
native and the pure-Python scanner. Only a :class:`WfbridgeError` or a report may come
out; any other exception is a traceback a user would see.
"""

from __future__ import annotations

import os
import re
import tempfile
from datetime import timedelta
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wfbridge
from tests.helpers import corpus_files
from wfbridge.diagnostics import WfbridgeError

SEEDS = [p.read_bytes() for p in corpus_files()]
NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:e-?\d+)?")
WEIRD = [b"1e309", b"-1e309", b"nan", b"inf", b"1e-320", b"0", b"-0", b"99999999999",
         b"-99999999999", b"9" * 5000, b"-" + b"9" * 4400, b"0" * 4400 + b"1", b"1" * 80,
         b"4294967297", b"-2147483649", b"1e9", b"$" + b"9" * 5000]
INSERTS = [b"\\\n", b"\x00", b"\xff\xfe", b"\xe9", b"#", b"/", b" -", b"\r", b"$1", b"\n",
           b"\\\\\n", b"end\n", b"call x.obj $1\n", b"\x1b[31m"]

mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 1 << 16), st.integers(0, 255)),
    st.tuples(st.just("insert"), st.integers(0, 1 << 16), st.sampled_from(INSERTS)),
    st.tuples(st.just("delete"), st.integers(0, 1 << 16), st.integers(1, 20)),
    st.tuples(st.just("dup"), st.integers(0, 1 << 16), st.sampled_from([1, 2, 50])),
    st.tuples(st.just("drop"), st.integers(0, 1 << 16), st.just(0)),
    st.tuples(st.just("number"), st.integers(0, 1 << 16), st.sampled_from(WEIRD)),
    st.tuples(st.just("splice"), st.integers(0, 1 << 16),
              st.tuples(st.integers(0, len(SEEDS) - 1), st.integers(0, 1 << 16),
                        st.integers(1, 8))),
    st.tuples(st.just("truncate"), st.integers(0, 1 << 16), st.just(0)),
)


def mutate(data: bytes, edits) -> bytes:
    b = bytearray(data)
    for kind, pos, arg in edits:
        if kind == "flip" and b:
            b[pos % len(b)] = arg
        elif kind == "insert":
            p = pos % (len(b) + 1)
            b[p:p] = arg
        elif kind == "delete" and b:
            p = pos % len(b)
            del b[p:p + arg]
        elif kind in ("dup", "drop", "splice"):
            lines = bytes(b).split(b"\n")
            i = pos % len(lines)
            if kind == "dup":
                lines[i:i] = [lines[i]] * arg
            elif kind == "drop":
                del lines[i]
            else:
                donor = SEEDS[arg[0]].split(b"\n")
                j = arg[1] % len(donor)
                lines[i:i] = donor[j:j + arg[2]]
            b = bytearray(b"\n".join(lines))
        elif kind == "number":
            nums = list(NUMBER.finditer(bytes(b)))
            if nums:
                m = nums[pos % len(nums)]
                b[m.start():m.end()] = arg
        elif kind == "truncate" and b:
            del b[pos % len(b):]
    return bytes(b)


def every_reader_path(path: Path) -> None:
    """What check, info and upgrade do with a file; WfbridgeError is the only way out."""
    folder = path.parent
    try:
        doc, report = wfbridge.read_lenient(path, root=folder)
    except WfbridgeError:
        return  # refused as a whole (not text, unreadable): one clear error
    assert report is doc.report
    try:
        wfbridge.read(path, root=folder)
    except WfbridgeError:
        pass
    wfbridge.check(doc)
    text = wfbridge.dumps(doc)
    out = folder / "written.obj"
    wfbridge.write(doc, out)
    assert out.read_bytes() == wfbridge.writer.dump_bytes(doc)
    again, _ = wfbridge.read_lenient(out, root=folder)
    assert again.equals(doc)
    wfbridge.loads_lenient(text)
    try:
        wfbridge.loads(text)
    except WfbridgeError:
        pass
    try:
        wfbridge.upgrade(doc)
        wfbridge.dumps(doc)
    except WfbridgeError:
        pass


@settings(max_examples=200, deadline=timedelta(seconds=10),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.integers(0, len(SEEDS) - 1), st.lists(mutation, min_size=1, max_size=4),
       st.booleans())
def test_mutated_files_through_every_reader_path(k, edits, python_scanner):
    data = mutate(SEEDS[k], edits)
    saved = os.environ.get("WFBRIDGE_NO_NATIVE")
    os.environ["WFBRIDGE_NO_NATIVE"] = "1" if python_scanner else "0"
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "fuzz.obj"
            path.write_bytes(data)
            every_reader_path(path)
    finally:
        if saved is None:
            os.environ.pop("WFBRIDGE_NO_NATIVE", None)
        else:
            os.environ["WFBRIDGE_NO_NATIVE"] = saved
