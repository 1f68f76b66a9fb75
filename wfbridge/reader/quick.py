"""The quick lane of the per-statement code: plain free-form lines read in one step.

A plain line (:func:`~wfbridge.lexer.plain_statement`: no comment, continuation or
white space but spaces) of ``cstype``, ``deg``, ``curv2``, ``surf``, ``parm``,
``trim``/``hole``/``scrv`` or ``end`` whose arguments all have the regular forms
(plain numbers inside the float64 range, plain references in range, a direction of
the open element, argument counts within their bounds), in a place where it needs no
diagnostic, is read here: the same items with the same locations and the same reader
state as :mod:`wfbridge.reader.statements` makes, without its layers of checks. Any
other line makes :func:`quick_line` (or :func:`quick_statement`) return False before it
changes anything, and the general code reads it (and reports what is wrong).

With the native scanner, the lines come as tokens from ``_fastobj.freeform_lines``
(C: the same forms, the numbers as ``float()`` reads them) and :func:`native_lines` /
:func:`native_region` apply the same checks to them (``NATIVE``); the pure-Python
scanner, or a build without that function, reads them from their words. Part of the
fast path (``WFBRIDGE_FASTPATH=0`` turns it off with the rest).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable

import numpy as np

from ..diagnostics import Location
from ..freeform.basis import CSTYPES
from ..lexer import Statement, plain_words
from ..model import Attribute, Curve2D, Loop, Parm, Piece, Surface
from .base import ReaderBase
from .numbers import INF, NUMBER_PATTERN

# plain numbers, space-separated (as base._NUMBERS); plain positive references (as
# base._INDICES); loop triples u0 u1 curv2 with a plain positive or negative reference
_NUMBERS = re.compile(f"{NUMBER_PATTERN}(?: {NUMBER_PATTERN})*\\Z")
_INDICES = re.compile(r"[1-9][0-9]{0,17}(?: [1-9][0-9]{0,17})*\Z")
_TRIPLE = f"{NUMBER_PATTERN} {NUMBER_PATTERN} -?[1-9][0-9]{{0,17}}"
_TRIPLES = re.compile(f"{_TRIPLE}(?: {_TRIPLE})*\\Z")
_DEGREES = re.compile(r"[0-9]{1,18}(?: [0-9]{1,18})?\Z")


class _Reader(ReaderBase):
    """What the quick lane calls of the reader (the statements part has these)."""

    def _check(self, el) -> None:  # pragma: no cover - the statements part has it
        raise NotImplementedError

    def _set_attribute(self, attr: Attribute) -> None:  # pragma: no cover - as above
        raise NotImplementedError


def _where(r: ReaderBase, line: int, raw: str) -> Location:
    """The statement's location (its keyword's column: after the line's leading spaces,
    as :meth:`~wfbridge.lexer.Statement.col` gives it)."""
    src = r._sources[-1].display if r._sources else "<string>"
    return Location(src, line, len(raw) - len(raw.lstrip(" ")) + 1)


# the values of number runs seen (parm vectors and ranges repeat from element to element)
_SEEN: dict[str, tuple[float, ...]] = {}
_SEEN_TEXT = 512  # characters of the longest run remembered


def _floats(args: list[str]) -> tuple[float, ...] | None:
    """The plain numbers ``args`` as floats, None when one is not plain or overflows."""
    text = " ".join(args)
    vals = _SEEN.get(text)
    if vals is not None:
        return vals
    if not _NUMBERS.match(text):
        return None
    vals = tuple(map(float, args))
    if INF in vals or -INF in vals:
        return None
    if len(text) <= _SEEN_TEXT:  # short runs only: the memory stays small
        if len(_SEEN) >= 4096:
            _SEEN.clear()
        _SEEN[text] = vals
    return vals


def _cardinal_warning(r: ReaderBase) -> bool:
    """An element head here would get the cardinal-degree warning."""
    a = r._attrs
    return a.cstype == "cardinal" and a.degree is not None and any(d != 3 for d in a.degree)


def _parm(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    el = r._open
    if el is None or len(args) < 3 or args[0] not in el.parm_directions:
        return False
    vals = _floats(args[1:])
    if vals is None:
        return False
    el.body.append(Parm(args[0], np.array(vals), _where(r, line, raw)))
    return True


def _loop(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    el = r._open
    if not isinstance(el, Surface) or len(args) < 3 or len(args) % 3 or \
            not _TRIPLES.match(" ".join(args)):
        return False
    count = r._ncurv2
    pieces = []
    for i in range(0, len(args), 3):
        u0, u1, n = float(args[i]), float(args[i + 1]), int(args[i + 2])
        idx = n - 1 if n > 0 else count + n
        if u0 in (INF, -INF) or u1 in (INF, -INF) or not 0 <= idx < count:
            return False
        pieces.append(Piece(u0, u1, idx))
    el.body.append(Loop(kw, pieces, _where(r, line, raw)))
    return True


def _end(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    el = r._open
    if el is None or args:
        return False
    el.closed = True
    r._open = None
    r._check(el)
    return True


def _refs(r: ReaderBase, args: list[str], kind: str) -> np.ndarray | None:
    """0-based indices of plain positive references all in range, else None."""
    if not _INDICES.match(" ".join(args)):
        return None
    idx = [int(t) - 1 for t in args]
    return np.array(idx, dtype=np.int64) if max(idx) < r._count[kind] else None


def _curv2(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    if r._open is not None or len(args) < 2 or _cardinal_warning(r):
        return False
    cv = _refs(r, args, "vp")
    if cv is None:
        return False
    r._ncurv2 += 1
    el = Curve2D(r._attrs, cv, [], r._state, _where(r, line, raw), closed=False)
    r._append(el)
    r._open = r._refs_in_range = el
    return True


def _surf(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    if r._open is not None or len(args) < 5 or _cardinal_warning(r):
        return False
    rng = _floats(args[:4])
    cv = _refs(r, args[4:], "v")
    if rng is None or cv is None:
        return False
    r._nsurf += 1
    el = Surface(r._attrs, cv, [], r._state, _where(r, line, raw), closed=False,
                 range=(rng[0], rng[1], rng[2], rng[3]), cvt=None, cvn=None)
    r._append(el)
    r._open = r._refs_in_range = el
    return True


def _cstype(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    if r._open is not None or not 1 <= len(args) <= 2 or args[-1] not in CSTYPES or \
            (len(args) == 2 and args[0] != "rat"):
        return False
    r._set_attribute(Attribute("cstype", tuple(args), _where(r, line, raw)))
    return True


def _deg(r: _Reader, kw: str, args: list[str], line: int, raw: str) -> bool:
    if r._open is not None or not _DEGREES.match(" ".join(args)):
        return False
    r._set_attribute(Attribute("deg", tuple(int(t) for t in args), _where(r, line, raw)))
    return True


QUICK: dict[str, Callable[[_Reader, str, list[str], int, str], bool]] = {
    "parm": _parm, "trim": _loop, "hole": _loop, "scrv": _loop, "end": _end,
    "curv2": _curv2, "surf": _surf, "cstype": _cstype, "deg": _deg,
}


def quick_line(r: ReaderBase, raw: str, line: int) -> bool:
    """Read physical line ``line`` (its text ``raw``, without the line end) in the quick
    lane; False (nothing done) when it is not one the lane reads exactly as the general
    code would."""
    words = plain_words(raw)
    if words is None:
        return False
    handler = QUICK.get(words[0])
    if handler is None or len(words) > r.limits.max_statement_args + 1:
        return False
    return handler(r, words[0], words[1:], line, raw)  # type: ignore[arg-type]


def quick_statement(r: ReaderBase, st: Statement) -> bool:
    """:func:`quick_line` of a plain statement (``st.raw`` set)."""
    handler = QUICK.get(st.keyword)
    if handler is None or st.raw is None or len(st.args) > r.limits.max_statement_args:
        return False
    return handler(r, st.keyword, st.args, st.line, st.raw)  # type: ignore[arg-type]


# -- lines tokenised by the native code (_fastobj.freeform_lines) ------------------------
# each (reader, code, location, payload) -> read? (the same checks and items as above);
# the native code makes the line's Location and, for parm, cstype and deg, its Parm or
# Attribute, for a loop of positive references its Loop (codes 9-11)


def _n_parm(r: _Reader, code: int, loc: Location, parm: Parm) -> bool:
    el = r._open
    if el is None or parm.direction not in el.parm_directions or \
            len(parm.values) >= r.limits.max_statement_args:
        return False
    el.body.append(parm)
    return True


_LOOPS = ("trim", "hole", "scrv")


def _n_loop(r: _Reader, code: int, loc: Location, payload: tuple) -> bool:
    el = r._open
    if not isinstance(el, Surface) or len(payload) > r.limits.max_statement_args:
        return False
    count = r._ncurv2
    pieces = []
    for i in range(0, len(payload), 3):
        n = payload[i + 2]
        idx = n - 1 if n > 0 else count + n
        if not 0 <= idx < count:
            return False
        pieces.append(Piece(payload[i], payload[i + 1], idx))
    el.body.append(Loop(_LOOPS[code - 1], pieces, loc))
    return True


def _n_made_loop(r: _Reader, code: int, loc: Location, payload: tuple) -> bool:
    """A loop whose references are all positive, made natively: (Loop, its largest
    0-based curv2); the checks of :func:`_n_loop`."""
    loop, top = payload
    el = r._open
    if not isinstance(el, Surface) or 3 * len(loop.pieces) > r.limits.max_statement_args \
            or top >= r._ncurv2:
        return False
    el.body.append(loop)
    return True


def _n_end(r: _Reader, code: int, loc: Location, payload: tuple) -> bool:
    el = r._open
    if el is None:
        return False
    el.closed = True
    r._open = None
    r._check(el)
    return True


def _n_curv2(r: _Reader, code: int, loc: Location, payload: tuple) -> bool:
    refs, top = payload
    if r._open is not None or len(refs) // 8 > r.limits.max_statement_args or \
            top >= r._count["vp"] or _cardinal_warning(r):
        return False
    r._ncurv2 += 1
    el = Curve2D(r._attrs, np.frombuffer(refs, dtype=np.int64).copy(), [], r._state, loc,
                 closed=False, doc=r.doc)
    r._target.append(el)  # r._append of an element (no element is open)
    r._open = r._refs_in_range = el
    return True


def _n_surf(r: _Reader, code: int, loc: Location, payload: tuple) -> bool:
    rng, refs, top = payload
    if r._open is not None or 4 + len(refs) // 8 > r.limits.max_statement_args or \
            top >= r._count["v"] or _cardinal_warning(r):
        return False
    r._nsurf += 1
    el = Surface(r._attrs, np.frombuffer(refs, dtype=np.int64).copy(), [], r._state, loc,
                 closed=False, doc=r.doc, range=rng, cvt=None, cvn=None)
    r._target.append(el)  # r._append of an element (no element is open)
    r._open = r._refs_in_range = el
    return True


# (code, values, id of the attributes before) -> (attributes before (kept alive, compared
# by identity), after): the native values have one type each (cstype str, deg int)
_AFTER: dict[tuple, tuple] = {}


def _n_attribute(r: _Reader, code: int, attr: Attribute) -> None:
    """``r._set_attribute(attr)`` of a native cstype or deg: the attributes after it
    remembered per (values, attributes before), as ``_set_attribute`` remembers them."""
    before = r._attrs
    key = (code, attr.values, id(before))
    hit = _AFTER.get(key)
    if hit is None or hit[0] is not before:
        r._set_attribute(attr)
        if len(_AFTER) >= 4096:
            _AFTER.clear()
        _AFTER[key] = (before, r._attrs)
        return
    r._attrs = hit[1]
    r._state_id = -1
    r._target.append(attr)  # r._append outside an element (the handlers check r._open)


def _n_cstype(r: _Reader, code: int, loc: Location, attr: Attribute) -> bool:
    vals = attr.values
    if r._open is not None or len(vals) > r.limits.max_statement_args or \
            vals[-1] not in CSTYPES or (len(vals) == 2 and vals[0] != "rat"):
        return False
    _n_attribute(r, code, attr)
    return True


def _n_deg(r: _Reader, code: int, loc: Location, attr: Attribute) -> bool:
    if r._open is not None or len(attr.values) > r.limits.max_statement_args:
        return False
    _n_attribute(r, code, attr)
    return True


NATIVE = (_n_parm, _n_loop, _n_loop, _n_loop, _n_end, _n_curv2, _n_surf, _n_cstype, _n_deg,
          _n_made_loop, _n_made_loop, _n_made_loop)


def _display(r: ReaderBase) -> str:
    return r._sources[-1].display if r._sources else "<string>"


def native_region(r: ReaderBase, tokenise: Callable, view, pos: int, stop: int, line: int
                  ) -> tuple[int, int]:
    """Read the lines of ``view[pos:stop]`` (a region the scanner defers) that the native
    tokeniser reads and the handlers above accept; returns (pos, line) where it stopped
    (``stop`` when it read them all)."""
    items, end, end_line = tokenise(view, pos, line, stop, _display(r))
    for code, start, ln, loc, payload in items:
        if not NATIVE[code](r, code, loc, payload):  # type: ignore[arg-type]
            return start, ln
    return end, end_line


def native_lines(r: ReaderBase, tokenise: Callable, view, pos: int, line: int,
                 first: bool) -> tuple[int, int, bool]:
    """Read the lines from ``pos`` that the native tokeniser reads and the handlers
    above accept, the first one always, the others while an element is open (as
    ``Reader._plain_lines`` reads them); returns (pos, line) where it stopped and
    whether it read any."""
    items, stop, stop_line = tokenise(view, pos, line, sys.maxsize, _display(r))
    read = False
    for code, start, ln, loc, payload in items:
        if not (first or r._open is not None) or \
                not NATIVE[code](r, code, loc, payload):  # type: ignore[arg-type]
            return start, ln, read
        read, first = True, False
    return stop, stop_line, read
