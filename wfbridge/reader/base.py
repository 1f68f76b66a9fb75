"""The reader's state, its diagnostics, and numbers and references of a statement.

:class:`ReaderBase` is what every part of the reader shares: the document being
built, the buffers, the report, the sources being read, and the small parsers for
numbers and ``v/vt/vn`` references. The statement handlers
(:mod:`~wfbridge.reader.statements`), ``call``/``csh`` (:mod:`~wfbridge.reader.calls`)
and the driver (:mod:`~wfbridge.reader.core`) build on it.
"""

from __future__ import annotations

import os
import re
from array import array
from pathlib import Path

import numpy as np

from ..diagnostics import Code, Diagnostic, Location, Report, Severity, exception_for
from ..keywords import VERTEX_KEYWORDS
from ..lexer import Statement
from ..limits import DEFAULT_LIMITS, Limits
from ..model import DEFAULT_STATE, Document, FreeformAttrs, FreeformElement
from ..tolerance import DEFAULT, Tolerance
from .numbers import _INT, _NUMBER, INF, NUMBER_PATTERN, parse_int, show
from .scan import enabled

# space-separated runs the fast cases below read in one step (anything else, and any
# run with a value that needs a diagnostic, goes token by token through the checks)
_NUMBERS = re.compile(f"{NUMBER_PATTERN}(?: {NUMBER_PATTERN})*\\Z")
_INDICES = re.compile(r"[1-9][0-9]{0,17}(?: [1-9][0-9]{0,17})*\Z")


class _Fail(Exception):
    """Internal: the current statement cannot be read (already reported)."""


class _Source:
    """One file (or string) being read: its display path, folder and call chain."""

    def __init__(self, display: str, real: str | None, folder: Path | None):
        self.display = display
        self.real = real
        self.folder = folder


class ReaderBase:
    """State and helpers shared by the parts of :class:`~wfbridge.reader.Reader`."""

    def __init__(self, *, strict: bool = True, root: str | os.PathLike | None = None,
                 allow_outside_root: bool = False, allow_csh: bool = False,
                 max_call_depth: int | None = None, audit: bool = True,
                 limits: Limits = DEFAULT_LIMITS, tol: Tolerance = DEFAULT):
        self.strict = strict
        self.root = Path(root).resolve() if root is not None else None
        self.root_given = None if root is None else os.fspath(root)  # as messages say it
        self.allow_outside_root = allow_outside_root
        self.allow_csh = allow_csh
        self.limits = limits
        self.tol = tol
        self.max_call_depth = limits.max_call_depth if max_call_depth is None \
            else max_call_depth
        self.run_audit = audit
        # the fast cases of the per-statement code (plain lines, runs of plain numbers and
        # references, attribute values made once) are part of the fast path
        # (WFBRIDGE_FASTPATH=0 turns them off with the scanner)
        self._quick = enabled()
        self.report = Report()
        self.doc = Document()
        # vertex buffers
        self._vbuf: dict[str, list] = {k: [] for k in VERTEX_KEYWORDS}
        self._arity: dict[str, array] = {k: array("B") for k in VERTEX_KEYWORDS}
        self._vcolor: dict[int, tuple[float, float, float]] = {}
        self._count = {k: 0 for k in VERTEX_KEYWORDS}
        # polygon buffers: flat corners, sizes, state ids, lines
        self._pbuf = {k: (array("q"), array("q"), array("i"), array("q")) for k in "flp"}
        self._pcount = {"f": 0, "l": 0, "p": 0}
        self._ncurv2 = 0
        self._nsurf = 0
        self._checked: dict[int, bool] = {}
        self._state = DEFAULT_STATE
        self._state_id = 0
        self._attrs = FreeformAttrs()
        self._open: FreeformElement | None = None
        # the element the quick lane made with its references in range (they stay so)
        self._refs_in_range: FreeformElement | None = None
        self._make_location = Location  # of the scanner's blocks (core._process sets it)
        self._target: list = self.doc.items
        self._sources: list[_Source] = []
        self._calls = 0
        self._call_bytes = 0
        self._substituted = 0

    # -- what the driver provides ---------------------------------------------------
    def _process(self, text: str) -> None:  # pragma: no cover - the driver has it
        raise NotImplementedError

    def _finish_open(self, st: Statement | None, fix: bool = False) -> None:
        raise NotImplementedError  # pragma: no cover - the statements part has it

    # -- diagnostics ------------------------------------------------------------------
    def _loc(self, st: Statement | None, arg: int = -1) -> Location:
        src = self._sources[-1].display if self._sources else "<string>"
        if st is None:
            return Location(src, 0, 0)
        return Location(src, st.line, st.col(arg))

    def emit(self, code: Code, severity: Severity, message: str, loc: Location) -> None:
        diag = Diagnostic(code, severity, message, loc)
        self.report.add(diag)
        if self.strict and severity is Severity.ERROR:
            raise exception_for(diag)

    def error(self, code: Code, message: str, st: Statement | None, arg: int = -1) -> None:
        self.emit(code, Severity.ERROR, message, self._loc(st, arg))

    def warning(self, code: Code, message: str, st: Statement | None, arg: int = -1) -> None:
        self.emit(code, Severity.WARNING, message, self._loc(st, arg))

    def fail(self, code: Code, message: str, st: Statement, arg: int = -1) -> None:
        """Report an error on a statement and abandon it (kept raw in lenient mode)."""
        self.error(code, message, st, arg)
        raise _Fail

    # -- items ------------------------------------------------------------------------
    def _append(self, item) -> None:
        if self._open is not None and not isinstance(item, FreeformElement):
            self._open.body.append(item)
        else:
            if isinstance(item, FreeformElement):
                item.doc = self.doc
            self._target.append(item)

    def _sid(self) -> int:
        if self._state_id < 0:
            self._state_id = self.doc.intern_state(self._state)
        return self._state_id

    def _superseded(self, st: Statement, new: str) -> None:
        self.warning(Code.SUPERSEDED, f"{st.keyword} is superseded since 2.11 "
                     f"(wfbridge upgrade turns it into {new})", st)

    # -- numbers and references ----------------------------------------------------
    def _float(self, st: Statement, i: int) -> float:
        tok = st.args[i]
        if not _NUMBER.match(tok):
            self.fail(Code.BAD_NUMBER, f"{st.keyword}: {show(tok)} is not a number", st, i)
        x = float(tok)
        if x in (INF, -INF):
            self.fail(Code.BAD_NUMBER, f"{st.keyword}: {show(tok)} is outside the float64 "
                      "range", st, i)
        return x

    def _floats(self, st: Statement, start: int) -> list[float]:
        """The arguments from ``start`` on as floats (each checked as :meth:`_float`)."""
        args = st.args[start:]
        if self._quick and args and _NUMBERS.match(" ".join(args)):
            vals = list(map(float, args))
            if INF not in vals and -INF not in vals:
                return vals
        return [self._float(st, i) for i in range(start, len(st.args))]

    def _int(self, st: Statement, i: int) -> int:
        tok = st.args[i]
        if _INT.match(tok):
            n = parse_int(tok)
            if n is None:
                self.fail(Code.BAD_NUMBER, f"{st.keyword}: {show(tok)} has too many digits "
                          "for a whole number", st, i)
            return n  # type: ignore[return-value]
        if _NUMBER.match(tok):
            x = float(tok)
            if x not in (INF, -INF) and x.is_integer():
                return int(x)
        self.fail(Code.BAD_NUMBER, f"{st.keyword}: {show(tok)} is not a whole number", st, i)
        raise AssertionError  # unreachable

    def _number(self, st: Statement, i: int) -> int | float:
        tok = st.args[i]
        if _INT.match(tok):
            n = parse_int(tok)
            if n is not None:
                return n
        return self._float(st, i)

    def _nargs(self, st: Statement, lo: int, hi: int | None = None) -> None:
        n = len(st.args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if hi == lo else f"at least {lo}" if hi is None else f"{lo} to {hi}"
            self.fail(Code.ARG_COUNT, f"{st.keyword} takes {want} arguments, not {n}", st,
                      min(n, hi if hi is not None else n) - 1 if n else -1)

    def _resolve(self, st: Statement, i: int, tok: str, count: int, what: str,
                 code: Code = Code.REF_OUT_OF_RANGE) -> int:
        if not _INT.match(tok):
            self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {show(tok)} is not a {what} "
                      "reference", st, i)
        n = parse_int(tok)
        if n is None:
            self.fail(code, f"{st.keyword}: {what} {show(tok)} does not exist ({count} so far)",
                      st, i)
            raise AssertionError  # unreachable
        if n == 0:
            self.fail(Code.REF_ZERO, f"{st.keyword}: reference 0 is invalid ({what} numbers "
                      "start at 1)", st, i)
        idx = n - 1 if n > 0 else count + n
        if not 0 <= idx < count:
            self.fail(code, f"{st.keyword}: {what} {n} does not exist ({count} so far)", st, i)
        return idx

    def _refs(self, st: Statement, start: int, kinds: tuple[str, ...], max_parts: int
              ) -> tuple[np.ndarray, bool, bool]:
        """Parse v[/vt][/vn] references from arg ``start`` on.

        Returns (corners (m, 3) with -1 for absent parts, any vt, any vn). Mixed forms
        in one statement are an error (lenient: kept as read, per corner).
        """
        args = st.args
        m = len(args) - start
        out = np.full((m, 3), -1, dtype=np.int64)
        simple = self._indices(args, start, self._count["v"]) if self._quick else None
        if simple is not None:  # plain positive v references, all in range
            out[:, 0] = simple
            return out, False, False
        forms = set()
        count = self._count
        names = ("v", "vt", "vn")
        for k in range(m):
            i = start + k
            tok = args[i]
            parts = tok.split("/")
            if len(parts) > max_parts or parts[0] == "":
                self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {show(tok)} is not a reference of "
                          f"the forms {'|'.join(kinds)}", st, i)
            form = 0
            for j, part in enumerate(parts):
                if part == "":
                    if j == 1 and len(parts) == 3:
                        continue
                    self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {show(tok)} has an empty "
                              "reference", st, i)
                kind = names[j]
                out[k, j] = self._resolve(st, i, part, count[kind], kind)
                form |= 1 << j
            forms.add(form)
        if len(forms) > 1:
            self.error(Code.MIXED_FACE_FORMS, f"{st.keyword} mixes reference forms "
                       "(one form for all vertices of a statement)", st)
        return out, bool(out[:, 1].max(initial=-1) >= 0), bool(out[:, 2].max(initial=-1) >= 0)


    @staticmethod
    def _indices(args: list[str], start: int, count: int) -> list[int] | None:
        """0-based indices of plain positive references ``args[start:]`` when they are
        all below ``count`` (else None: they go through :meth:`_resolve`)."""
        rest = args[start:]
        if not rest or not _INDICES.match(" ".join(rest)):
            return None
        idx = [int(t) - 1 for t in rest]
        return idx if max(idx) < count else None

    def _vp_refs(self, st: Statement, start: int) -> np.ndarray:
        simple = self._indices(st.args, start, self._count["vp"]) if self._quick else None
        if simple is not None:
            return np.array(simple, dtype=np.int64)
        return np.array([self._resolve(st, i, st.args[i], self._count["vp"], "vp")
                         for i in range(start, len(st.args))], dtype=np.int64)
