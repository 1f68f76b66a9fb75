"""Reader: statements to a :class:`~wfbridge.model.Document`.

Two entry points, as ezdxf has:

* strict: :func:`read` / :func:`loads` raise a :class:`WfbridgeError` subclass
  at the first error, with ``path:line:column``;
* lenient: :func:`read_lenient` / :func:`loads_lenient` return the document
  and a :class:`Report` of errors, fixes and warnings. Whatever cannot be
  understood is kept as a :class:`Raw` statement and written back out.

Both attach the report to ``doc.report``. After reading, the audit
(:mod:`wfbridge.audit`) checks every free-form element and ``con``.
"""

from __future__ import annotations

import mmap
import os
import re
import subprocess
from array import array
from dataclasses import replace
from pathlib import Path

import numpy as np

from .diagnostics import (
    Code,
    Diagnostic,
    Location,
    ObjFileError,
    Report,
    Severity,
    exception_for,
)
from .lexer import Statement, lex
from .model import (
    CSTYPES,
    DEFAULT_STATE,
    Attribute,
    Call,
    Comment,
    Connect,
    Csh,
    Curve,
    Curve2D,
    Document,
    Element,
    FreeformAttrs,
    Legacy,
    Loop,
    Parm,
    Piece,
    PolygonBlock,
    Raw,
    SpecialPoints,
    State,
    Surface,
    VertexBlock,
)
from .tolerance import MAX_CALL_DEPTH

MAX_CALLS = 10_000
MAX_CALL_BYTES = 1 << 30

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\Z")
_INT = re.compile(r"[+-]?[0-9]+\Z")
_DOLLAR = re.compile(r"\$(\d+)")

_INF = float("inf")

BODY_KEYWORDS = ("parm", "trim", "hole", "scrv", "sp", "end")
LEGACY_KEYWORDS = ("bzp", "bsp", "cdp", "cdc")


class _Fail(Exception):
    """Internal: the current statement cannot be read (already reported)."""


def apply_attribute(attr: Attribute, state: State, attrs: FreeformAttrs
                    ) -> tuple[State, FreeformAttrs]:
    """The state after an attribute statement (values already typed and valid)."""
    k, vals = attr.keyword, attr.values
    if k == "cstype":
        rational = len(vals) == 2
        return state, replace(attrs, cstype=vals[-1], rational=rational)
    if k == "deg":
        return state, replace(attrs, degree=tuple(int(x) for x in vals))
    if k == "bmat":
        data = tuple(float(x) for x in vals[1:])
        if vals[0] == "u":
            return state, replace(attrs, bmat_u=data)
        return state, replace(attrs, bmat_v=data)
    if k == "step":
        return state, replace(attrs, step=tuple(vals))
    if k == "g":
        return replace(state, groups=tuple(vals) if vals else ("default",)), attrs
    if k == "s":
        return replace(state, smoothing=0 if vals[0] == "off" else int(vals[0])), attrs
    if k == "mg":
        if vals[0] == "off" or int(vals[0]) == 0:
            return replace(state, merge_group=0, merge_resolution=0.0), attrs
        res = float(vals[1]) if len(vals) > 1 else 0.0
        return replace(state, merge_group=int(vals[0]), merge_resolution=res), attrs
    if k == "o":
        return replace(state, object=" ".join(vals) if vals else None), attrs
    if k in ("bevel", "c_interp", "d_interp"):
        return replace(state, **{k: vals[0] in ("on", True)}), attrs
    if k == "lod":
        return replace(state, lod=int(vals[0])), attrs
    if k == "usemtl":
        return replace(state, material=" ".join(vals) if vals else None), attrs
    if k == "usemap":
        name = " ".join(vals)
        return replace(state, texture_map=None if name in ("", "off") else name), attrs
    if k == "mtllib":
        return replace(state, mtllib=tuple(vals)), attrs
    if k == "maplib":
        return replace(state, maplib=tuple(vals)), attrs
    if k == "ctech":
        return replace(state, ctech=tuple(vals)), attrs
    if k == "stech":
        return replace(state, stech=tuple(vals)), attrs
    if k == "res":
        return replace(state, res=(int(vals[0]), int(vals[1]))), attrs
    return state, attrs  # shadow_obj, trace_obj: document-level, see Document


class _Source:
    """One file (or string) being read: its display path, folder and call chain."""

    def __init__(self, display: str, real: str | None, folder: Path | None):
        self.display = display
        self.real = real
        self.folder = folder


class Reader:
    """Reads statements into a document. Use :func:`read` / :func:`loads`."""

    def __init__(self, *, strict: bool = True, root: str | os.PathLike | None = None,
                 allow_outside_root: bool = False, allow_csh: bool = False,
                 max_call_depth: int = MAX_CALL_DEPTH, audit: bool = True):
        self.strict = strict
        self.root = Path(root).resolve() if root is not None else None
        self.allow_outside_root = allow_outside_root
        self.allow_csh = allow_csh
        self.max_call_depth = max_call_depth
        self.run_audit = audit
        self.report = Report()
        self.doc = Document()
        # vertex buffers
        self._vbuf: dict[str, list] = {k: [] for k in ("v", "vt", "vn", "vp")}
        self._arity: dict[str, array] = {k: array("B") for k in ("v", "vt", "vn", "vp")}
        self._vcolor: dict[int, tuple[float, float, float]] = {}
        self._count = {"v": 0, "vt": 0, "vn": 0, "vp": 0}
        # polygon buffers: flat corners, sizes, state ids, lines
        self._pbuf = {k: (array("q"), array("q"), array("i"), array("q")) for k in "flp"}
        self._pcount = {"f": 0, "l": 0, "p": 0}
        self._ncurv2 = 0
        self._nsurf = 0
        self._checked: dict[int, bool] = {}
        self._state = DEFAULT_STATE
        self._state_id = 0
        self._attrs = FreeformAttrs()
        self._open: Element | None = None
        self._target: list = self.doc.items
        self._sources: list[_Source] = []
        self._calls = 0
        self._call_bytes = 0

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

    # -- entry --------------------------------------------------------------------
    def read_text(self, text: str, display: str = "<string>", real: str | None = None,
                  folder: Path | None = None) -> Document:
        self._sources.append(_Source(display, real, folder))
        self.doc.path = real
        self._process(text)
        self._finish_open(None)
        self._sources.pop()
        self._finalize()
        if self.run_audit:
            from .audit import audit

            audit(self.doc, self.report, strict=self.strict, checked=self._checked)
        self.doc.report = self.report
        return self.doc

    def _process(self, text: str) -> None:
        from . import fastpath

        scanner = self._fast_scanner()
        if scanner is None:
            for st in lex(text):
                self._general(st)
            return
        # the fast path (wfbridge.fastpath) reads runs of v/vt/vn/vp/f/l/p straight
        # into arrays and stops at whatever it does not read exactly as _general
        # would; that statement (all its continued lines) is read here.
        view = fastpath.text_view(scanner, text)
        pos, line, n = 0, 1, len(text)
        while pos < n:
            if self._open is None:
                self._fast_flush(scanner)
                pos, line, events = scanner.scan(view, pos, line)
                self._fast_replay(scanner, text, events)
                if pos >= n:
                    break
            end, lines = scanner.extent(view, pos)
            self._general_text(text[pos:end], line)
            pos, line = end, line + lines

    def _general(self, st: Statement) -> None:
        """Read one statement with the general per-statement code."""
        if st.continued_at_eof:
            self.warning(Code.CONTINUATION_AT_EOF,
                         "the file ends in a continued line ('\\')", st)
        if st.dangling_backslash:
            self.warning(Code.DANGLING_BACKSLASH, "a '\\' before a comment does not continue "
                         "the line; it is dropped", st)
        if not st.keyword:
            if st.comment is not None:  # a lone '\' at the end of the file is no comment
                self._append(Comment(st.comment, self._loc(st)))
            return
        try:
            self._statement(st)
        except _Fail:
            self._append(Raw(st.keyword, st.text, self._loc(st)))
        if st.comment is not None:
            self._append(Comment(st.comment, self._loc(st)))

    def _general_text(self, text: str, first_line: int) -> None:
        """Read a region (whole statements) that starts on physical line ``first_line``."""
        shift = first_line - 1
        for st in lex(text):
            if shift:
                st.line += shift
                for tok in st.tokens:
                    tok.line += shift
            self._general(st)

    # -- fast path ------------------------------------------------------------------
    def _fast_scanner(self):
        """This reader's scanner (made on first use), or None when the fast path is off."""
        try:
            return self._fast
        except AttributeError:
            from . import fastpath

            stop = [k for k, h in _HANDLERS.items()
                    if h is not Reader._attribute and k not in fastpath.FAST_KEYWORDS]
            self._fast = fastpath.new_scanner(stop)
            return self._fast

    def _fast_flush(self, scanner) -> None:
        """Move what the general code read into the scanner, which holds all rows before."""
        from . import fastpath

        for k, kind in enumerate(fastpath.VERTEX_KINDS):
            rows = self._vbuf[kind]
            if rows:
                width = fastpath.VWIDTH[k]
                scanner.add_vertices(k, np.array(rows, dtype=np.float64).reshape(-1, width),
                                     self._arity[kind])
                rows.clear()
                del self._arity[kind][:]
        for k, short in enumerate(fastpath.POLYGON_KINDS):
            flat, sizes, states, lines = self._pbuf[short]
            if sizes:
                scanner.add_polygons(k, flat, sizes, states, lines)
                for buf in (flat, sizes, states, lines):
                    del buf[:]
        counts = scanner.counts()
        assert counts == (*(self._count[k] for k in fastpath.VERTEX_KINDS),
                          *(self._pcount[k] for k in fastpath.POLYGON_KINDS)), counts

    def _fast_replay(self, scanner, text: str, events: list) -> None:
        """Blocks for the scanner's runs, the general code for its deferred regions, in order."""
        import gc

        from . import fastpath

        counts = scanner.counts()
        self._count.update(zip(fastpath.VERTEX_KINDS, counts[:4], strict=True))
        self._pcount.update(zip(fastpath.POLYGON_KINDS, counts[4:], strict=True))
        # many short runs (v/vt/vn interleaved per vertex) make one block each, as the
        # general code does: no cyclic GC passes over them while they are made
        pause = len(events) > 4096 and gc.isenabled()
        if pause:
            gc.disable()
        try:
            self._fast_blocks(scanner, text, events)
        finally:
            if pause:
                gc.enable()

    def _fast_blocks(self, scanner, text: str, events: list) -> None:
        from . import fastpath

        src = self._sources[-1].display if self._sources else "<string>"
        target = self._target  # deferred statements never open an element or a call
        kinds = (*fastpath.VERTEX_KINDS, *fastpath.POLYGON_KINDS)
        classes = (VertexBlock,) * 4 + (PolygonBlock,) * 3
        last = target[-1] if target else None
        for typ, first, count, line, col in events:
            if typ == fastpath.DEFER:
                self._general_text(text[first:count], line)
                last = target[-1] if target else None
                continue
            cls, kind = classes[typ], kinds[typ]
            if typ >= 4:
                scanner.fill_state(typ - 4, first, first + count, self._sid())
            if type(last) is cls and last.kind == kind and last.stop == first:
                last.stop = first + count
            else:
                last = cls(kind, first, first + count, Location(src, line, col))
                target.append(last)

    def _append(self, item) -> None:
        if self._open is not None and not isinstance(item, Element):
            self._open.body.append(item)
        else:
            if isinstance(item, Element):
                item.doc = self.doc
            self._target.append(item)

    # -- numbers and references ----------------------------------------------------
    def _float(self, st: Statement, i: int) -> float:
        tok = st.args[i]
        if not _NUMBER.match(tok):
            self.fail(Code.BAD_NUMBER, f"{st.keyword}: {tok!r} is not a number", st, i)
        x = float(tok)
        if x in (_INF, -_INF):
            self.fail(Code.BAD_NUMBER, f"{st.keyword}: {tok!r} is outside the float64 range",
                      st, i)
        return x

    def _int(self, st: Statement, i: int) -> int:
        tok = st.args[i]
        if _INT.match(tok):
            return int(tok)
        if _NUMBER.match(tok) and float(tok).is_integer():
            return int(float(tok))
        self.fail(Code.BAD_NUMBER, f"{st.keyword}: {tok!r} is not a whole number", st, i)
        raise AssertionError  # unreachable

    def _number(self, st: Statement, i: int) -> int | float:
        tok = st.args[i]
        if _INT.match(tok):
            return int(tok)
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
            self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {tok!r} is not a {what} reference",
                      st, i)
        n = int(tok)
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
        forms = set()
        count = self._count
        names = ("v", "vt", "vn")
        for k in range(m):
            i = start + k
            tok = args[i]
            parts = tok.split("/")
            if len(parts) > max_parts or parts[0] == "":
                self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {tok!r} is not a reference of "
                          f"the forms {'|'.join(kinds)}", st, i)
            form = 0
            for j, part in enumerate(parts):
                if part == "":
                    if j == 1 and len(parts) == 3:
                        continue
                    self.fail(Code.BAD_REFERENCE, f"{st.keyword}: {tok!r} has an empty "
                              "reference", st, i)
                kind = names[j]
                out[k, j] = self._resolve(st, i, part, count[kind], kind)
                form |= 1 << j
            forms.add(form)
        if len(forms) > 1:
            self.error(Code.MIXED_FACE_FORMS, f"{st.keyword} mixes reference forms "
                       "(one form for all vertices of a statement)", st)
        return out, bool(out[:, 1].max(initial=-1) >= 0), bool(out[:, 2].max(initial=-1) >= 0)

    # -- dispatch -------------------------------------------------------------------
    def _statement(self, st: Statement) -> None:
        kw = st.keyword
        if self._open is not None and kw not in BODY_KEYWORDS and kw not in (
                "curv", "curv2", "surf"):
            sev = Severity.ERROR if self.strict else Severity.WARNING
            self.emit(Code.INSIDE_BODY, sev, f"{kw} between {self._open.keyword} and its end "
                      "(results are unpredictable in the original software)", self._loc(st))
        handler = _HANDLERS.get(kw)
        if handler is None:
            if kw.startswith("#"):  # cannot happen: lexer strips comments
                return
            self.warning(Code.UNKNOWN_STATEMENT, f"unknown statement {kw!r} kept as it is", st)
            self._append(Raw(kw, st.text, self._loc(st)))
            return
        handler(self, st)

    # vertex data ---------------------------------------------------------------------
    def _vertex(self, st: Statement) -> None:
        kind = st.keyword
        n = len(st.args)
        lo, allowed = {"v": (3, (3, 4, 6, 7)), "vt": (1, (1, 2, 3)), "vn": (3, (3,)),
                       "vp": (1, (1, 2, 3))}[kind]
        values: list[float] = []
        bad = False
        try:
            if n not in allowed:
                self.fail(Code.ARG_COUNT, f"{kind} takes {' or '.join(map(str, allowed))} "
                          f"numbers, not {n}", st, min(n, 7) - 1 if n else -1)
            values = [self._float(st, i) for i in range(n)]
        except _Fail:
            bad = True
        idx = self._count[kind]
        if bad:
            # keep numbering: the vertex exists, its text is written back as it was
            self.doc.vertex_text[(kind, idx)] = st.rest()
            values = []
            arity = 0
        else:
            arity = n
        row: tuple
        if kind == "v":
            if arity in (6, 7):
                xyz = values[:3]
                w = values[3] if arity == 7 else 1.0
                self._vcolor[idx] = tuple(values[-3:])  # type: ignore[assignment]
                row = (*xyz, w)
            elif arity == 4:
                row = tuple(values)
            elif arity == 3:
                row = (*values, 1.0)
            else:
                row = (np.nan, np.nan, np.nan, 1.0)
            if arity in (4, 7) and row[3] <= 0:
                self.warning(Code.WEIGHT_NONPOSITIVE, f"v weight {row[3]} is not positive", st,
                             3)
        elif kind == "vn":
            row = tuple(values) if arity == 3 else (np.nan, np.nan, np.nan)
        else:
            defaults = (np.nan, 0.0, 0.0) if kind == "vt" else (np.nan, 0.0, 1.0)
            row = tuple(values) + defaults[arity:]
            if kind == "vp" and arity == 3 and row[2] <= 0:
                self.warning(Code.WEIGHT_NONPOSITIVE, f"vp weight {row[2]} is not positive",
                             st, 2)
        self._vbuf[kind].append(row)
        self._arity[kind].append(arity)
        self._count[kind] = idx + 1
        self._extend_block(VertexBlock, kind, idx, st)

    def _extend_block(self, cls, kind: str, idx: int, st: Statement) -> None:
        target = self._open.body if self._open is not None else self._target
        last = target[-1] if target else None
        if type(last) is cls and last.kind == kind and last.stop == idx:
            last.stop = idx + 1
        else:
            target.append(cls(kind, idx, idx + 1, self._loc(st)))

    # polygons ---------------------------------------------------------------------------
    def _polygon(self, st: Statement) -> None:
        kw = st.keyword
        short = "f" if kw in ("f", "fo") else kw
        lo = {"p": 1, "l": 2, "f": 3}[short]
        if len(st.args) < lo:
            self.fail(Code.ARG_COUNT, f"{kw} needs at least {lo} vertices, not {len(st.args)}",
                      st)
        max_parts = {"p": 1, "l": 2, "f": 3}[short]
        corners, _, _ = self._refs(st, 0, ("v", "v/vt", "v/vt/vn", "v//vn")[:max_parts + 1],
                                   max_parts)
        flat, sizes, states, lines = self._pbuf[short]
        flat.extend(corners.ravel().tolist())
        sizes.append(len(corners))
        states.append(self._sid())
        lines.append(st.line)
        idx = self._pcount[short]
        self._pcount[short] = idx + 1
        self._extend_block(PolygonBlock, kw, idx, st)
        if kw == "fo":
            self._superseded(st, "f")

    def _sid(self) -> int:
        if self._state_id < 0:
            self._state_id = self.doc.intern_state(self._state)
        return self._state_id

    def _superseded(self, st: Statement, new: str) -> None:
        self.warning(Code.SUPERSEDED, f"{st.keyword} is superseded since 2.11 "
                     f"(wfbridge upgrade turns it into {new})", st)

    # attributes ---------------------------------------------------------------------------
    def _attribute(self, st: Statement) -> None:
        values = self._attribute_values(st)
        attr = Attribute(st.keyword, values, self._loc(st))
        self._state, self._attrs = apply_attribute(attr, self._state, self._attrs)
        self._state_id = -1
        self._append(attr)
        if st.keyword == "res":
            self._superseded(st, "stech cparma")

    def _onoff(self, st: Statement) -> tuple:
        self._nargs(st, 1, 1)
        if st.args[0] not in ("on", "off"):
            self.fail(Code.BAD_ARGUMENT, f"{st.keyword} takes on or off, not {st.args[0]!r}",
                      st, 0)
        return (st.args[0],)

    def _attribute_values(self, st: Statement) -> tuple:
        kw, args = st.keyword, st.args
        if kw == "cstype":
            self._nargs(st, 1, 2)
            if len(args) == 2 and args[0] != "rat":
                self.fail(Code.BAD_ARGUMENT, f"cstype: expected 'rat', not {args[0]!r}", st, 0)
            if args[-1] not in CSTYPES:
                self.fail(Code.BAD_ARGUMENT, f"cstype: unknown type {args[-1]!r} (one of "
                          f"{', '.join(CSTYPES)})", st, len(args) - 1)
            return tuple(args)
        if kw == "deg":
            self._nargs(st, 1, 2)
            return tuple(self._int(st, i) for i in range(len(args)))
        if kw == "bmat":
            self._nargs(st, 2)
            if args[0] not in ("u", "v"):
                self.fail(Code.BAD_ARGUMENT, f"bmat: direction must be u or v, not {args[0]!r}",
                          st, 0)
            return (args[0], *(self._float(st, i) for i in range(1, len(args))))
        if kw == "step":
            self._nargs(st, 1, 2)
            return tuple(self._number(st, i) for i in range(len(args)))
        if kw == "g":
            return tuple(args)
        if kw == "s":
            self._nargs(st, 1, 1)
            return ("off",) if args[0] == "off" else (self._int(st, 0),)
        if kw == "mg":
            self._nargs(st, 1, 2)
            if args[0] == "off":
                return ("off",)
            n = self._int(st, 0)
            if n == 0:
                return (0,) if len(args) == 1 else (0, self._float(st, 1))
            if len(args) < 2:
                self.fail(Code.ARG_COUNT, "mg needs a merge resolution after the group number",
                          st, 0)
            res = self._float(st, 1)
            if res <= 0:
                self.fail(Code.BAD_ARGUMENT, f"mg: merge resolution must be > 0, not {res}",
                          st, 1)
            return (n, res)
        if kw == "o":
            return tuple(args)
        if kw in ("bevel", "c_interp", "d_interp"):
            return self._onoff(st)
        if kw == "lod":
            self._nargs(st, 1, 1)
            lod = self._int(st, 0)
            if not 0 <= lod <= 100:
                self.fail(Code.BAD_ARGUMENT, f"lod must be 0..100, not {lod}", st, 0)
            return (lod,)
        if kw in ("usemtl", "usemap", "shadow_obj", "trace_obj"):
            self._nargs(st, 1)
            return tuple(args)
        if kw in ("mtllib", "maplib"):
            self._nargs(st, 1)
            return tuple(args)
        if kw in ("ctech", "stech"):
            return self._technique(st)
        if kw == "res":
            self._nargs(st, 2, 2)
            u, v = self._int(st, 0), self._int(st, 1)
            for i, x in enumerate((u, v)):
                if not 3 <= x <= 120:
                    self.warning(Code.BAD_ARGUMENT, f"res: {x} segments is outside 3..120", st,
                                 i)
            return (u, v)
        raise AssertionError(kw)  # pragma: no cover

    def _technique(self, st: Statement) -> tuple:
        table = {
            "ctech": {"cparm": 1, "cspace": 1, "curv": 2},
            "stech": {"cparma": 2, "cparmb": 1, "cspace": 1, "curv": 2},
        }[st.keyword]
        self._nargs(st, 1)
        name = st.args[0]
        if name not in table:
            self.fail(Code.BAD_ARGUMENT, f"{st.keyword}: unknown technique {name!r} (one of "
                      f"{', '.join(table)})", st, 0)
        self._nargs(st, table[name] + 1, table[name] + 1)
        vals = [self._float(st, i) for i in range(1, len(st.args))]
        for i, x in enumerate(vals):
            if x < 0:
                self.fail(Code.BAD_ARGUMENT, f"{st.keyword} {name}: {x} must not be negative",
                          st, i + 1)
        return (name, *vals)

    # free-form elements ----------------------------------------------------------------
    def _element(self, st: Statement) -> None:
        kw = st.keyword
        if self._open is not None:
            self.error(Code.NESTED_ELEMENT, f"{kw} before the end of the {self._open.keyword} "
                       f"of line {self._open.location.line}", st)
            self._finish_open(st, fix=True)
        if kw == "curv2":
            self._ncurv2 += 1
        elif kw == "surf":
            self._nsurf += 1
        try:
            el = self._element_head(st)
        except _Fail:
            # kept as it was, with its number (con and trims count it), and its body read
            cls = {"curv": Curve, "curv2": Curve2D, "surf": Surface}[kw]
            el = cls(self._attrs, np.zeros(0, dtype=np.int64), [], self._state, self._loc(st),
                     closed=False, raw=st.text)
        self._append(el)
        self._open = el

    def _element_head(self, st: Statement) -> Element:
        kw = st.keyword
        if kw == "curv":
            self._nargs(st, 4)
            u0, u1 = self._float(st, 0), self._float(st, 1)
            cv, _, _ = self._refs(st, 2, ("v",), 1)
            el: Element = Curve(self._attrs, cv[:, 0].copy(), [], self._state, self._loc(st),
                                closed=False, range=(u0, u1))
        elif kw == "curv2":
            self._nargs(st, 2)
            cv = self._vp_refs(st, 0)
            el = Curve2D(self._attrs, cv, [], self._state, self._loc(st), closed=False)
        else:
            self._nargs(st, 5)
            rng = tuple(self._float(st, i) for i in range(4))
            corners, has_t, has_n = self._refs(st, 4, ("v", "v/vt", "v/vt/vn", "v//vn"), 3)
            el = Surface(self._attrs, corners[:, 0].copy(), [], self._state, self._loc(st),
                         closed=False, range=rng,  # type: ignore[arg-type]
                         cvt=corners[:, 1].copy() if has_t else None,
                         cvn=corners[:, 2].copy() if has_n else None)
        if self._attrs.cstype == "cardinal" and self._attrs.degree and any(
                d != 3 for d in self._attrs.degree):
            self.emit(Code.CARDINAL_DEGREE, Severity.WARNING, "cardinal is always cubic; the "
                      f"deg {' '.join(map(str, self._attrs.degree))} in force is ignored",
                      self._loc(st))
        return el

    def _vp_refs(self, st: Statement, start: int) -> np.ndarray:
        return np.array([self._resolve(st, i, st.args[i], self._count["vp"], "vp")
                         for i in range(start, len(st.args))], dtype=np.int64)

    def _finish_open(self, st: Statement | None, fix: bool = False) -> None:
        el = self._open
        if el is None:
            return
        self._open = None
        if st is None:
            self.emit(Code.MISSING_END, Severity.ERROR, f"{el.keyword} of line "
                      f"{el.location.line} has no end before the end of the file",
                      el.location)

    def _check(self, el: Element) -> None:
        """Section 4: check an element when its end is read (strict: in file order)."""
        if not self.run_audit:
            return
        from .audit import check_element

        self._checked[id(el)] = check_element(el, self.doc, self.report, dict(self._count),
                                              strict=self.strict)

    def _body(self, st: Statement) -> None:
        kw = st.keyword
        el = self._open
        if el is None:
            code = Code.END_WITHOUT_ELEMENT if kw == "end" else Code.OUTSIDE_BODY
            self.fail(code, f"{kw} outside the body of a curv, curv2 or surf", st)
            return
        if kw == "end":
            self._nargs(st, 0, 0)
            el.closed = True
            self._open = None
            self._check(el)
            return
        if kw == "parm":
            self._nargs(st, 3)
            d = st.args[0]
            if d not in el.parm_directions:
                self.fail(Code.BAD_ARGUMENT, f"parm: direction {d!r} is not one of "
                          f"{'/'.join(el.parm_directions)} for {el.keyword}", st, 0)
            vals = np.array([self._float(st, i) for i in range(1, len(st.args))])
            el.body.append(Parm(d, vals, self._loc(st)))
            return
        if kw in ("trim", "hole", "scrv"):
            if not isinstance(el, Surface):
                self.fail(Code.WRONG_BODY_STATEMENT, f"{kw} belongs in a surf body, not in "
                          f"{el.keyword}", st)
            self._nargs(st, 3)
            if len(st.args) % 3:
                self.fail(Code.ARG_COUNT, f"{kw} takes triples u0 u1 curv2, not "
                          f"{len(st.args)} values", st)
            pieces = []
            for i in range(0, len(st.args), 3):
                u0, u1 = self._float(st, i), self._float(st, i + 1)
                c = self._resolve(st, i + 2, st.args[i + 2], self._ncurv2, "curv2",
                                  Code.ELEMENT_REF_OUT_OF_RANGE)
                pieces.append(Piece(u0, u1, c))
            el.body.append(Loop(kw, pieces, self._loc(st)))
            return
        if kw == "sp":
            self._nargs(st, 1)
            el.body.append(SpecialPoints(self._vp_refs(st, 0), self._loc(st)))
            return

    def _con(self, st: Statement) -> None:
        self._nargs(st, 8, 8)
        a = st.args
        s1 = self._resolve(st, 0, a[0], self._nsurf, "surf", Code.ELEMENT_REF_OUT_OF_RANGE)
        q01, q11 = self._float(st, 1), self._float(st, 2)
        c1 = self._resolve(st, 3, a[3], self._ncurv2, "curv2", Code.ELEMENT_REF_OUT_OF_RANGE)
        s2 = self._resolve(st, 4, a[4], self._nsurf, "surf", Code.ELEMENT_REF_OUT_OF_RANGE)
        q02, q12 = self._float(st, 5), self._float(st, 6)
        c2 = self._resolve(st, 7, a[7], self._ncurv2, "curv2", Code.ELEMENT_REF_OUT_OF_RANGE)
        self._append(Connect(s1, q01, q11, c1, s2, q02, q12, c2, self._loc(st)))

    # legacy ---------------------------------------------------------------------------------
    def _legacy(self, st: Statement) -> None:
        kw = st.keyword
        if kw == "cdc":
            self._nargs(st, 4)
        else:
            self._nargs(st, 16, 16)
        cv, _, _ = self._refs(st, 0, ("v",), 1)
        self._append(Legacy(kw, cv[:, 0].copy(), self._state, self._loc(st)))
        self._superseded(st, "cstype/deg/surf" if kw != "cdc" else "cstype/deg/curv")

    # call and csh --------------------------------------------------------------------------
    def _call(self, st: Statement) -> None:
        self._nargs(st, 1)
        name, args = st.args[0], tuple(st.args[1:])
        call = Call(name, args, [], None, self._loc(st))
        self._append(call)
        src = self._sources[-1]
        try:
            path = self._call_path(st, name, src)
        except _Fail:
            return
        self._calls += 1
        if self._calls > MAX_CALLS:
            self.error(Code.LIMIT_EXCEEDED, f"more than {MAX_CALLS} call statements", st)
            return
        try:
            if self._call_bytes + path.stat().st_size > MAX_CALL_BYTES:
                self.error(Code.LIMIT_EXCEEDED, "called files exceed 1 GiB in all", st)
                return
            data = path.read_bytes()
        except OSError as exc:
            self.error(Code.CALL_NOT_FOUND, f"call {name}: cannot read {path}: "
                       f"{exc.strerror or exc}", st, 0)
            return
        text = self._decode(data, st)

        def sub(m: re.Match) -> str:
            k = int(m.group(1))
            if 1 <= k <= len(args):
                return args[k - 1]
            self.warning(Code.CALL_ARGUMENT_MISSING, f"call {name}: ${k} has no argument "
                         "(left as it is)", st)
            return m.group(0)

        if "$" in text:
            text = _DOLLAR.sub(sub, text)
        self._call_bytes += len(text)  # after substitution: $1 cannot multiply past the limit
        if self._call_bytes > MAX_CALL_BYTES:
            self.error(Code.LIMIT_EXCEEDED, "called files exceed 1 GiB in all (after $ "
                       "substitution)", st)
            return
        call.resolved = str(path)
        display = os.path.normpath(os.path.join(os.path.dirname(src.display), name))
        saved_target, saved_open = self._target, self._open
        self._target, self._open = call.items, None
        self._sources.append(_Source(display, str(path), path.parent))
        try:
            self._process(text)
            self._finish_open(None)
        finally:
            self._sources.pop()
            self._target, self._open = saved_target, saved_open

    def _call_path(self, st: Statement, name: str, src: _Source) -> Path:
        if name.lower().endswith(".mod"):
            self.fail(Code.CALL_MOD_UNSUPPORTED, f"call {name}: .mod files are binary and "
                      "undocumented; not supported", st, 0)
        if src.folder is None and self.root is None:
            self.fail(Code.CALL_OUTSIDE_ROOT, f"call {name}: no folder is allowed for a text "
                      "read (pass root=...)", st, 0)
        base = src.folder if src.folder is not None else self.root
        assert base is not None
        try:
            path = (base / name).resolve()
            root = self.root if self.root is not None else base.resolve()
        except (OSError, ValueError, RuntimeError) as exc:
            self.fail(Code.CALL_NOT_FOUND, f"call {name!r}: not a usable file name ({exc})",
                      st, 0)
        if not self.allow_outside_root and not path.is_relative_to(root):
            self.fail(Code.CALL_OUTSIDE_ROOT, f"call {name}: {path} is outside the allowed "
                      f"root {root}", st, 0)
        chain = [s.real for s in self._sources if s.real]
        if str(path) in chain:
            self.fail(Code.CALL_CYCLE, f"call {name}: {path} is already being read "
                      "(a cycle)", st, 0)
        if len(self._sources) > self.max_call_depth:
            self.fail(Code.CALL_DEPTH, f"call {name}: nesting deeper than "
                      f"{self.max_call_depth}", st, 0)
        try:
            found = path.is_file()
        except (OSError, ValueError) as exc:
            found = False
            why = str(exc)
        else:
            why = "does not exist"
        if not found:
            self.fail(Code.CALL_NOT_FOUND, f"call {name}: {path} {why}", st, 0)
        return path

    def _decode(self, data, st: Statement | None) -> str:
        """Text of a file's bytes (bytes or a memory map; decoded without a copy)."""
        view = memoryview(data)
        if view[:3] == b"\xef\xbb\xbf":  # a UTF-8 byte order mark is not content
            view = view[3:]
        try:
            return str(view, "utf-8")
        except UnicodeDecodeError as exc:
            self.emit(Code.BAD_ENCODING, Severity.WARNING, f"not UTF-8 (byte {exc.start}); "
                      "read as Latin-1", self._loc(st))
            return str(view, "latin-1")

    def _csh(self, st: Statement) -> None:
        command = st.rest()
        item = Csh(command, self._loc(st))
        self._append(item)
        if not self.allow_csh:
            self.warning(Code.CSH_NOT_RUN, f"csh {command!r} not run (pass allow_csh=True to "
                         "run shell commands from the file)", st)
            return
        cmd = command[1:] if item.ignore_errors else command
        src = self._sources[-1]
        self.warning(Code.CSH_RAN, f"running csh {cmd!r}", st)
        try:
            proc = subprocess.run(cmd, shell=True, cwd=src.folder, capture_output=True,
                                  timeout=600, check=False)
            rc = proc.returncode
        except (OSError, subprocess.TimeoutExpired) as exc:
            rc, proc = -1, exc
        if rc != 0 and not item.ignore_errors:
            self.error(Code.CSH_FAILED, f"csh {cmd!r} failed with exit status {rc}", st)

    # finish -------------------------------------------------------------------------------
    def _finalize(self) -> None:
        doc = self.doc
        scanner = getattr(self, "_fast", None)
        if scanner is not None:
            from . import fastpath

            self._fast_flush(scanner)
            fastpath.finalize(doc, scanner, self._vcolor)
            doc._state = self._state
            doc._attrs = self._attrs
            return
        for kind in ("v", "vt", "vn", "vp"):
            width = 4 if kind == "v" else 3
            rows = self._vbuf[kind]
            arr = np.array(rows, dtype=np.float64).reshape(len(rows), width)
            setattr(doc, kind, arr)
            setattr(doc, kind + "_arity", np.frombuffer(self._arity[kind], dtype=np.uint8)
                    .copy())
        color = np.full((len(doc.v), 3), np.nan)
        for i, c in self._vcolor.items():
            color[i] = c
        doc.v_color = color
        for short, target in (("f", doc.faces), ("l", doc.lines), ("p", doc.points)):
            flat, sizes, states, lines = self._pbuf[short]
            target.corners = np.frombuffer(flat, dtype=np.int64).reshape(-1, 3).copy() \
                if len(flat) else np.zeros((0, 3), dtype=np.int64)
            target.offsets = np.concatenate([[0], np.cumsum(np.frombuffer(sizes,
                                             dtype=np.int64))]).astype(np.int64)
            target.state = np.frombuffer(states, dtype=np.int32).copy()
            target.line = np.frombuffer(lines, dtype=np.int64).copy()
        doc._state = self._state
        doc._attrs = self._attrs


_HANDLERS = {
    **{k: Reader._vertex for k in ("v", "vt", "vn", "vp")},
    **{k: Reader._polygon for k in ("p", "l", "f", "fo")},
    **{k: Reader._attribute for k in (
        "cstype", "deg", "bmat", "step", "g", "s", "mg", "o", "bevel", "c_interp", "d_interp",
        "lod", "usemtl", "mtllib", "usemap", "maplib", "shadow_obj", "trace_obj", "ctech",
        "stech", "res")},
    **{k: Reader._element for k in ("curv", "curv2", "surf")},
    **{k: Reader._body for k in BODY_KEYWORDS},
    "con": Reader._con,
    **{k: Reader._legacy for k in LEGACY_KEYWORDS},
    "call": Reader._call,
    "csh": Reader._csh,
}


# --------------------------------------------------------------------------- entry points


def _map_file(p: Path):
    """The file's bytes: a read-only memory map for regular files (decoding then makes
    the text straight from the page cache, with no bytes copy), else the bytes."""
    with open(p, "rb") as fh:
        try:
            if os.fstat(fh.fileno()).st_size > 0:
                return mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError):
            pass  # not mappable (a pipe, a special file): read it
        return fh.read()


def _read_file(path: str | os.PathLike, strict: bool, **options) -> Document:
    p = Path(path)
    try:
        data = _map_file(p)
    except (OSError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        diag = Diagnostic(Code.FILE_UNREADABLE, Severity.ERROR,
                          f"cannot read {p}: {why}", Location(str(p), 0, 0))
        raise ObjFileError(str(diag), diag) from exc
    if p.suffix.lower() == ".mod":
        diag = Diagnostic(Code.CALL_MOD_UNSUPPORTED, Severity.ERROR,
                          ".mod files are binary and undocumented; not supported",
                          Location(str(p), 0, 0))
        raise ObjFileError(str(diag), diag)
    reader = Reader(strict=strict, **options)
    if reader.root is None:
        reader.root = p.resolve().parent
    try:
        text = _decode_file(reader, data, str(p))
    finally:
        if isinstance(data, mmap.mmap):
            data.close()
    return reader.read_text(text, str(p), str(p.resolve()), p.resolve().parent)


def _decode_file(reader: Reader, data, display: str) -> str:
    reader._sources.append(_Source(display, None, None))
    try:
        return reader._decode(data, None)
    finally:
        reader._sources.pop()


def read(path: str | os.PathLike, **options) -> Document:
    """Read an OBJ file strictly: raise at the first error.

    Args:
        path: the file.
        **options: ``root`` (folder ``call`` may read from; default the file's
            folder), ``allow_outside_root``, ``allow_csh`` (run ``csh`` commands;
            default False), ``max_call_depth``, ``audit`` (default True).

    Returns:
        The document; ``doc.report`` holds the warnings.

    Raises:
        WfbridgeError: a subclass (ObjSyntaxError, ObjReferenceError, FreeformError,
            ObjFileError, ObjSecurityError) naming path:line:column and a code.
    """
    return _read_file(path, True, **options)


def read_lenient(path: str | os.PathLike, **options) -> tuple[Document, Report]:
    """Read an OBJ file leniently: keep what cannot be read and report it.

    Returns:
        (document, report). Raises only ObjFileError when the file itself cannot be read.
    """
    doc = _read_file(path, False, **options)
    return doc, doc.report


def loads(text: str, *, path: str = "<string>", **options) -> Document:
    """Read OBJ text strictly (see :func:`read`); ``call`` needs ``root=``."""
    return Reader(strict=True, **options).read_text(text, path)


def loads_lenient(text: str, *, path: str = "<string>", **options) -> tuple[Document, Report]:
    """Read OBJ text leniently (see :func:`read_lenient`)."""
    doc = Reader(strict=False, **options).read_text(text, path)
    return doc, doc.report
