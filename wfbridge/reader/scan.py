"""The fast path of the reader and writer for long runs of polygon data.

The reader (:meth:`wfbridge.reader.Reader._process`; this module is
``wfbridge.reader.scan``) hands each text to a
*scanner*. The scanner parses runs of ``v``/``vt``/``vn``/``vp``/``f``/``l``/``p``
lines straight into growing buffers (the document's arrays at the end) and
stops at the first line it does not read exactly as the general reader does:
anything that would give a diagnostic (bad numbers or values outside float64,
reference 0, out-of-range or mixed references, a wrong count, a non-positive
weight), ``fo``, a comment after a statement, a line that may continue, a
carriage return inside a line, free-form, ``call`` and ``csh`` statements.
The reader reads that statement with the general per-statement code and
calls the scanner again (stopping is always safe: it only costs speed).
Single-line statements that only set state (``g``, ``usemtl``, ``s`` ...),
unknown statements and comment lines do not stop the scanner: it returns them
as *deferred* regions, which the reader reads with the general code in file
order between the runs, so that groups and materials apply to the right faces.

So the two agree by construction: the fast path only ever handles lines that
the general code would read without a word, and produces the same numbers
(float parsing exactly as ``float()``), the same block items and the same
state per element. ``tests/core/test_fastpath.py`` and
``tests/properties/test_fastpath_properties.py`` check it on the corpus, on
generated and bad input and with Hypothesis property tests. See
``docs/performance.md`` ("Polygon reading") for the measurements and the limits, and
``bench/README.md`` ("The polygon fast path: design") for the design.

Two scanners with one interface:

* ``wfbridge._fastobj.Scanner``: C (built by ``setup.py``), two threads on
  long runs;
* :class:`PyScanner`: pure Python, used when the extension is missing or
  ``WFBRIDGE_NO_NATIVE=1`` is set.

``WFBRIDGE_FASTPATH=0`` turns the fast path off (the general reader reads
everything); ``WFBRIDGE_THREADS=n`` sets the thread count of the native code.
The writer uses the native formatting of ``wfbridge._fastobj`` when it is
there (byte-identical to the Python writer) and the Python code otherwise.
"""

from __future__ import annotations

import os
import re
from array import array
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import native as native_switches
from ..diagnostics import Code, Location, WfbridgeError, make_error
from ..keywords import VERTEX_KEYWORDS
from .numbers import INT, INT_PATTERN, NUMBER_PATTERN, parse_int, show

_native_module: Any = native_switches.MODULE  # the extension, whatever the switches say

VERTEX_KINDS = VERTEX_KEYWORDS
SCANNED_POLYGON_KINDS = ("f", "l", "p")  # not fo: the general reader reads it
POLYGON_KINDS = SCANNED_POLYGON_KINDS  # the name it had before
VWIDTH = (4, 3, 3, 3)
FAST_KEYWORDS = (*VERTEX_KINDS, *POLYGON_KINDS)  # what the scanners parse themselves
DEFER = 7  # event type of a deferred region


def native():
    """The native module, or None (not built, or ``WFBRIDGE_NO_NATIVE=1``)."""
    return native_switches.module()


def enabled() -> bool:
    """False when ``WFBRIDGE_FASTPATH=0``: the general reader reads everything."""
    return native_switches.fastpath_enabled()


def threads() -> int:
    """Threads for the native code: ``WFBRIDGE_THREADS``, else the usable cores (at most 2).

    Raises:
        WfbridgeError: OPTION_INVALID (812) when ``WFBRIDGE_THREADS`` is not a whole
            number from 1 to 1024.
    """
    env = os.environ.get("WFBRIDGE_THREADS", "")
    if env.strip():
        value = parse_int(env.strip()) if INT.match(env.strip()) else None
        if value is None or not 1 <= value <= 1024:
            raise make_error(Code.OPTION_INVALID, f"WFBRIDGE_THREADS={show(env)} is not a "
                             "thread count (a whole number from 1 to 1024); unset it or "
                             "set e.g. WFBRIDGE_THREADS=2", Location("WFBRIDGE_THREADS"),
                             cls=WfbridgeError)
        return value
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


SCANNER_OPTIONS: dict = {}  # extra Scanner arguments (tests: seq_bytes=0, par_bytes=...)


def new_scanner(stop: Sequence[str]):
    """A scanner (native when available), or None when the fast path is off.

    Args:
        stop: keywords the general reader must read (every keyword it handles
            except the seven the scanner parses and the state statements,
            which the scanner defers).
    """
    if not enabled():
        return None
    mod = native()
    if mod is not None:
        return mod.Scanner(list(stop), threads(), **SCANNER_OPTIONS)
    return PyScanner(stop)


def freeform_tokeniser(scanner):
    """The native tokeniser of free-form body lines (``_fastobj.freeform_lines``) with a
    native scanner, else None (the pure-Python scanner reads them with the Python code:
    the same results, :mod:`wfbridge.reader.quick`)."""
    if scanner is None or isinstance(scanner, PyScanner):
        return None
    return _registered_tokeniser()


_TOKENISER: list = []  # the native tokeniser once its classes are registered (or None)


def location_maker(scanner):
    """What makes the Locations of the blocks of ``scanner``'s runs: with the native
    tokeniser its ``make_location`` (the objects its lines get), else :class:`Location`."""
    if freeform_tokeniser(scanner) is None:
        return Location
    return getattr(_native_module, "make_location", Location)


def _registered_tokeniser():
    """``_fastobj.freeform_lines`` after ``register_classes`` (the Location, Attribute,
    Parm, Loop and Piece it makes); None for a build without them (the Python quick lane
    then reads)."""
    if not _TOKENISER:
        # the model imports nothing of the reader
        from ..model import Attribute, Loop, Parm, Piece

        register = getattr(_native_module, "register_classes", None)
        if register is not None:
            register(Location, Attribute, Parm, np.array, Loop, Piece)
        _TOKENISER.append(None if register is None else _native_module.freeform_lines)
    return _TOKENISER[0]


def reads_bytes(scanner) -> bool:
    """Whether ``scanner`` reads bytes as they are (native): the reader then reads an ASCII
    file from its bytes (:class:`~wfbridge.reader.inputs.AsciiText`), not decoded."""
    return scanner is not None and not isinstance(scanner, PyScanner)


def text_view(scanner, text):
    """What ``scanner.scan`` reads: the text itself, or its one-byte form (native); the
    bytes of an :class:`~wfbridge.reader.inputs.AsciiText` (native only)."""
    if isinstance(scanner, PyScanner):
        return text
    if not isinstance(text, str):
        return text.data
    return _native_module.ucs1(text)


def is_ascii(data) -> bool:
    """Whether every byte of ``data`` (bytes or a memory map) is ASCII (native: False
    without the extension, so that the text is decoded)."""
    mod = native()
    return mod is not None and mod.is_ascii(data)


def finalize(doc, scanner, vcolor: dict) -> None:
    """Move the scanner's buffers into the document's arrays (no copies)."""
    bufs = scanner.take()
    for k, kind in enumerate(VERTEX_KINDS):
        setattr(doc, kind, np.frombuffer(bufs[k], dtype=np.float64).reshape(-1, VWIDTH[k]))
        setattr(doc, kind + "_arity", np.frombuffer(bufs[4 + k], dtype=np.uint8))
    color = np.frombuffer(bufs[8], dtype=np.float64).reshape(-1, 3)
    for i, c in vcolor.items():
        color[i] = c
    doc.v_color = color
    for k, target in enumerate((doc.faces, doc.lines, doc.points)):
        corners, offsets, state, line = bufs[9 + 4 * k:13 + 4 * k]
        target.corners = np.frombuffer(corners, dtype=np.int64).reshape(-1, 3)
        target.offsets = np.frombuffer(offsets, dtype=np.int64)
        target.state = np.frombuffer(state, dtype=np.int32)
        target.line = np.frombuffer(line, dtype=np.int64)


# --------------------------------------------------------------------------- writer

WRITE_ROWS = 1 << 17  # rows (or elements) per native call: strings of a few MB


def write_vertices(out, prefix: str, values: np.ndarray, arity: np.ndarray,
                   color: np.ndarray | None) -> bool:
    """Write vertex rows natively; False when the native writer cannot (use Python)."""
    mod = native()
    if mod is None or values.ndim != 2 or not 1 <= values.shape[1] <= 4:
        return False
    is_v = color is not None
    if color is not None:
        if values.shape[1] != 4 or color.shape != (len(values), 3):
            return False
        color = np.ascontiguousarray(color, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    arity = np.ascontiguousarray(arity, dtype=np.uint8)
    width, n, nt = values.shape[1], len(values), threads()
    for a in range(0, n, WRITE_ROWS):
        b = min(n, a + WRITE_ROWS)
        out.write(mod.format_vertices(prefix, values[a:b], width, arity[a:b],
                                      None if color is None else color[a:b], is_v, nt))
    return True


def write_polygons(out, prefix: str, corners: np.ndarray, offsets: np.ndarray) -> bool:
    """Write polygon elements natively; False when the native writer cannot (use Python)."""
    mod = native()
    if mod is None or corners.ndim != 2 or corners.shape[1] != 3:
        return False
    corners = np.ascontiguousarray(corners, dtype=np.int64)
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    if len(offsets) and (offsets[0] < 0 or offsets[-1] > len(corners)
                         or np.any(np.diff(offsets) < 0)):
        return False
    n, nt = len(offsets) - 1, threads()
    for a in range(0, max(n, 0), WRITE_ROWS):
        b = min(n, a + WRITE_ROWS)
        out.write(mod.format_polygons(prefix, corners, offsets[a:b + 1], nt))
    return True


# --------------------------------------------------------------------------- Python scanner

_WS = " \t\f\v"
_NUM = NUMBER_PATTERN
_NUMS = re.compile(rf"(?:[ \t\f\v]+{_NUM})*[ \t\f\v]*")
_REF = INT_PATTERN
_REFS = re.compile(rf"(?:[ \t\f\v]+{_REF}(?:/(?:{_REF})?(?:/{_REF})?)?)*[ \t\f\v]*")
_KEYWORD = re.compile(r"[^ \t\f\v]+")
_FAST = {k: i for i, k in enumerate(FAST_KEYWORDS)}
_VCOUNT = {0: (3, 4, 6, 7), 1: (1, 2, 3), 2: (3,), 3: (1, 2, 3)}
#: the most numbers of a vertex statement the scanner reads (``v x y z w r g b``)
SCANNED_VERTEX_ARGS = max(max(n) for n in _VCOUNT.values())
_NAN = float("nan")
_INF = float("inf")

# bulk reading of runs of simple lines (see PyScanner._bulk)
_BULK_LINES = 1 << 15
_BULK_MIN = 8
_BULK_KINDS = {"v ": 0, "vt ": 1, "vn ": 2, "f ": 4, "l ": 5, "p ": 6}
_RUN = {k: re.compile(rf"(?:{k}[^\n]*\n){{{_BULK_MIN},{_BULK_LINES}}}") for k in _BULK_KINDS}
_FLOAT_CHARS = str.maketrans("", "", "0123456789.+-eE")  # leaves the line's skeleton
_INT_CHARS = str.maketrans("", "", "0123456789+-")
_SLASH_SPACE = str.maketrans("/", " ")
_BULK_STARTS = frozenset(k + c for k in ("v ", "f ", "l ", "p ") for c in "0123456789+-.")
_BULK_STARTS |= {"vt ", "vn "}


class PyScanner:
    """The pure-Python scanner: the same interface and results as the native one."""

    def __init__(self, stop: Sequence[str], threads: int = 1):
        self.stop = frozenset(stop)
        self._reset()

    def _reset(self) -> None:
        self.rows = [array("d") for _ in VERTEX_KINDS]
        self.arity = [array("B") for _ in VERTEX_KINDS]
        self.color = array("d")
        self.corners = [array("q") for _ in POLYGON_KINDS]
        self.offsets = [array("q", [0]) for _ in POLYGON_KINDS]
        self.states = [array("i") for _ in POLYGON_KINDS]
        self.lines = [array("q") for _ in POLYGON_KINDS]
        self.nv = [0, 0, 0, 0]
        self.np = [0, 0, 0]
        self.nc = [0, 0, 0]
        self._no_bulk: tuple = (None, 0)

    # -- the interface -------------------------------------------------------------
    def counts(self) -> tuple[int, ...]:
        return (*self.nv, *self.np)

    def add_vertices(self, kind: int, rows, arity) -> None:
        arity = memoryview(arity).cast("B")
        self.rows[kind].frombytes(memoryview(rows).cast("B"))
        self.arity[kind].frombytes(arity)
        if kind == 0:
            self.color.extend([_NAN] * (3 * len(arity)))
        self.nv[kind] += len(arity)

    def add_polygons(self, kind: int, corners, sizes, states, lines) -> None:
        self.corners[kind].frombytes(memoryview(corners).cast("B"))
        off = self.offsets[kind]
        acc = self.nc[kind]
        for s in memoryview(sizes).cast("B").cast("q"):
            acc += s
            off.append(acc)
        self.nc[kind] = acc
        self.states[kind].frombytes(memoryview(states).cast("B"))
        self.lines[kind].frombytes(memoryview(lines).cast("B"))
        self.np[kind] += len(memoryview(sizes).cast("B")) // 8

    def fill_state(self, kind: int, lo: int, hi: int, sid: int) -> None:
        self.states[kind][lo:hi] = array("i", [sid]) * (hi - lo)

    def take(self) -> tuple:
        out = (*self.rows, *self.arity, self.color)
        for k in range(3):
            out += (self.corners[k], self.offsets[k], self.states[k], self.lines[k])
        self._reset()
        return out

    def extent(self, text: str, pos: int) -> tuple[int, int]:
        n = len(text)
        lines = 0
        while pos < n:
            nl = text.find("\n", pos)
            raw = text[pos:] if nl < 0 else text[pos:nl]
            pos = n if nl < 0 else nl + 1
            lines += 1
            if not raw.rstrip(_WS + "\r").endswith("\\"):
                break
        return pos, lines

    def scan(self, text: str, pos: int, line: int) -> tuple[int, int, list]:
        events: list[list[int]] = []
        n = len(text)
        # no bulk attempt before bulk_from: a failed one covers its block, also for
        # the next calls on the same text (else many bad lines would be quadratic)
        key, bulk_from = self._no_bulk
        if key != (id(text), n):
            bulk_from = pos
        while pos < n:
            if pos >= bulk_from and text[pos:pos + 3] in _BULK_STARTS:
                end, nlines = self._bulk(text, pos, line, events)
                if nlines:
                    pos, line = end, line + nlines
                    continue
                bulk_from = end
                self._no_bulk = ((id(text), n), end)
            nl = text.find("\n", pos)
            nxt = n if nl < 0 else nl + 1
            raw = text[pos:] if nl < 0 else text[pos:nl]
            if raw.endswith("\r"):
                raw = raw[:-1]
            body = raw.lstrip(_WS)
            if not body:
                pos, line = nxt, line + 1
                continue
            if body[0] == "#":
                self._defer(events, pos, nxt, line)
                pos, line = nxt, line + 1
                continue
            m = _KEYWORD.match(body)  # body starts with a non-blank: always matches
            kw = m.group() if m is not None else body
            kind = _FAST.get(kw)
            if kind is None:
                # stop keywords; a carriage return inside (it may separate tokens: the
                # keyword may be another one); a possible continuation
                if kw in self.stop or "\r" in raw or raw.rstrip(_WS).endswith("\\"):
                    break
                self._defer(events, pos, nxt, line)
                pos, line = nxt, line + 1
                continue
            if kind < 4:
                first = self.nv[kind]
                ok = self._vertex(kind, body, len(kw))
            else:
                first = self.np[kind - 4]
                ok = self._polygon(kind - 4, body, len(kw), line)
            if not ok:
                break
            self._event(events, kind, first, 1, line, len(raw) - len(body) + 1)
            pos, line = nxt, line + 1
        return pos, line, [tuple(e) for e in events]

    # -- bulk runs -----------------------------------------------------------------
    def _bulk(self, text: str, pos: int, line: int, events: list):
        """Read a run of at least _BULK_MIN lines of one simple shape at once.

        The shape is checked exactly: with the number characters deleted, the
        run must be its first line's skeleton repeated (keyword, single spaces,
        slashes, newlines), the tokens must parse (float or int, which accept
        exactly the reader's syntax over these characters) and every reference
        must resolve. Returns (end, lines read): (end of the run, 0) when it is
        not read here; the lines up to end are then read one by one, which finds
        what is wrong or reads what the shape check was too strict for.
        """
        kw = text[pos:pos + 3] if text[pos + 1] != " " else text[pos:pos + 2]
        m = _RUN[kw].match(text, pos)
        if m is None:
            return pos + 1, 0
        block = m.group()
        if "\r" in block:
            if block.count("\r") != block.count("\r\n"):
                return m.end(), 0
            block = block.replace("\r\n", "\n")
        kind = _BULK_KINDS[kw]
        nlines = block.count("\n")
        first = block[:block.index("\n")].split(" ")
        k = len(first) - 1
        ok = (self._bulk_vertices(kind, block, nlines, k) if kind < 4 else
              self._bulk_polygons(kind - 4, block, nlines, k, first[1], line))
        if not ok:
            return m.end(), 0
        self._event(events, kind, (self.nv[kind] if kind < 4 else self.np[kind - 4]) - nlines,
                    nlines, line, 1)
        return m.end(), nlines

    def _bulk_vertices(self, kind: int, block: str, nlines: int, k: int) -> bool:
        kw = VERTEX_KINDS[kind]
        if k not in _VCOUNT[kind] or k > 4:
            return False
        if block.translate(_FLOAT_CHARS) != (kw + " " * k + "\n") * nlines:
            return False
        toks = block.split()
        if len(toks) != (k + 1) * nlines:
            return False  # an empty token somewhere: two spaces
        del toks[::k + 1]
        try:
            vals = np.array(list(map(float, toks)), dtype=np.float64).reshape(nlines, k)
        except ValueError:
            return False
        if np.isinf(vals).any():
            return False
        rows = np.empty((nlines, VWIDTH[kind]))
        rows[:, :k] = vals[:, :VWIDTH[kind]]
        if kind == 0:
            if k == 4 and not (vals[:, 3] > 0).all():
                return False  # WEIGHT_NONPOSITIVE
            if k == 3:
                rows[:, 3] = 1.0
            self.color.extend(array("d", [_NAN]) * (3 * nlines))
        elif k < 3:
            rows[:, k:] = 0.0  # vt defaults
        self.rows[kind].frombytes(rows.tobytes())
        self.arity[kind].extend(array("B", [k]) * nlines)
        self.nv[kind] += nlines
        return True

    def _bulk_polygons(self, pk: int, block: str, nlines: int, k: int, corner: str,
                       line: int) -> bool:
        skeleton = corner.translate(_INT_CHARS)
        if skeleton not in ("", "/", "//")[:3 - pk] or k < (3, 2, 1)[pk]:
            return False
        kw = POLYGON_KINDS[pk]
        if block.translate(_INT_CHARS) != (kw + (" " + skeleton) * k + "\n") * nlines:
            return False
        # every slash between two numbers, but for the one empty vt of v//vn
        if " /" in block or "/ " in block or "/\n" in block:
            return False
        empty_vt = "//" in corner
        if empty_vt:
            if block.count("//") != k * nlines:
                return False
            block = block.replace("//", "/")
        elif "//" in block:
            return False
        parts = len(skeleton) + 1 - empty_vt
        toks = block.translate(_SLASH_SPACE).split()
        if len(toks) != (k * parts + 1) * nlines:
            return False
        del toks[::k * parts + 1]
        try:
            refs = np.array(list(map(int, toks)), dtype=np.int64).reshape(-1, parts)
        except (ValueError, OverflowError):
            return False
        corners = np.full((len(refs), 3), -1, dtype=np.int64)
        cols = (0, 2) if empty_vt else range(parts)
        for c, j in enumerate(cols):
            ref, cnt = refs[:, c], self.nv[j]
            idx = np.where(ref > 0, ref - 1, cnt + ref)
            if (ref == 0).any() or (idx < 0).any() or (idx >= cnt).any():
                return False
            corners[:, j] = idx
        self.corners[pk].frombytes(corners.tobytes())
        base = self.nc[pk]
        self.offsets[pk].frombytes((base + k * np.arange(1, nlines + 1, dtype=np.int64))
                                   .tobytes())
        self.nc[pk] = base + k * nlines
        self.states[pk].extend(array("i", [0]) * nlines)
        self.lines[pk].frombytes(np.arange(line, line + nlines, dtype=np.int64).tobytes())
        self.np[pk] += nlines
        return True

    # -- lines ---------------------------------------------------------------------
    @staticmethod
    def _event(events: list, kind: int, first: int, count: int, line: int, col: int) -> None:
        last = events[-1] if events else None
        if last is not None and last[0] == kind and last[1] + last[2] == first:
            last[2] += count
        else:
            events.append([kind, first, count, line, col])

    @staticmethod
    def _defer(events: list, start: int, end: int, line: int) -> None:
        last = events[-1] if events else None
        if last is not None and last[0] == DEFER:
            last[2] = end
        else:
            events.append([DEFER, start, end, line, 0])

    def _vertex(self, kind: int, body: str, k: int) -> bool:
        if not _NUMS.fullmatch(body, k):
            return False
        vals = [float(t) for t in body[k:].split()]
        if _INF in vals or -_INF in vals:
            return False  # outside the float64 range: the general reader says so
        n = len(vals)
        if n not in _VCOUNT[kind]:
            return False
        if kind == 0:
            if n in (4, 7) and not vals[3] > 0:
                return False
            w = vals[3] if n in (4, 7) else 1.0
            self.rows[0].extend((vals[0], vals[1], vals[2], w))
            self.color.extend(vals[-3:] if n >= 6 else (_NAN, _NAN, _NAN))
        elif kind == 2:
            self.rows[2].extend(vals)
        else:
            if kind == 3 and n == 3 and not vals[2] > 0:
                return False
            default = 1.0 if kind == 3 else 0.0
            self.rows[kind].extend((vals[0], vals[1] if n > 1 else 0.0,
                                    vals[2] if n > 2 else default))
        self.arity[kind].append(n)
        self.nv[kind] += 1
        return True

    def _polygon(self, pk: int, body: str, k: int, line: int) -> bool:
        if not _REFS.fullmatch(body, k):
            return False
        maxparts = 3 - pk  # f 3, l 2, p 1
        counts = self.nv
        flat: list[int] = []
        form0 = None
        toks = body[k:].split()
        for tok in toks:
            parts = tok.split("/")
            if len(parts) > maxparts:
                return False
            corner = [-1, -1, -1]
            form = 0
            for j, part in enumerate(parts):
                if part == "":
                    if j == 1 and len(parts) == 3:
                        continue
                    return False
                if len(part) > 19:
                    return False  # far out of range (and maybe past int()'s digit bound)
                ref = int(part)
                cnt = counts[j]
                idx = ref - 1 if ref > 0 else cnt + ref
                if ref == 0 or not 0 <= idx < cnt:
                    return False
                corner[j] = idx
                form |= 1 << j
            if form0 is None:
                form0 = form
            elif form != form0:
                return False
            flat.extend(corner)
        m = len(toks)
        if m < (3, 2, 1)[pk]:
            return False
        self.corners[pk].extend(flat)
        self.nc[pk] += m
        self.offsets[pk].append(self.nc[pk])
        self.states[pk].append(0)
        self.lines[pk].append(line)
        self.np[pk] += 1
        return True
