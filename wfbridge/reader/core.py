"""The reader's driver: text in, statements read in file order, a document out.

:meth:`Reader.read_text` hands the text to the scanner (:mod:`wfbridge.reader.scan`,
the fast path for runs of v/vt/vn/vp/f/l/p) and reads whatever it hands back with
the general per-statement code (:mod:`wfbridge.reader.statements`); then the audit
(:mod:`wfbridge.audit`) checks the document.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..audit import audit
from ..diagnostics import Code, Location, Severity
from ..gcpause import paused as gc_paused
from ..keywords import scanner_stop_keywords
from ..lexer import Statement, lex, plain_statement
from ..model import Comment, Document, PolygonBlock, RawStatement, VertexBlock
from .base import _Fail, _Source
from .inputs import AsciiText
from .quick import native_lines, native_region, quick_line, quick_statement
from .scan import (
    DEFER,
    FAST_KEYWORDS,
    SCANNED_POLYGON_KINDS,
    SCANNED_VERTEX_ARGS,
    VERTEX_KINDS,
    VWIDTH,
    finalize,
    freeform_tokeniser,
    location_maker,
    new_scanner,
    reads_bytes,
    text_view,
)
from .statements import StatementsMixin

assert VERTEX_KINDS == ("v", "vt", "vn", "vp") and SCANNED_POLYGON_KINDS == ("f", "l", "p")
# the kind and item class of each scanner event type (0-3 vertices, 4-6 polygons)
_EVENT_KINDS = (*VERTEX_KINDS, *SCANNED_POLYGON_KINDS)
_EVENT_CLASSES = (VertexBlock,) * 4 + (PolygonBlock,) * 3


class Reader(StatementsMixin):
    """Reads statements into a document. Use :func:`~wfbridge.read` /
    :func:`~wfbridge.loads`.

    Args:
        strict: raise at the first error (else keep what cannot be read, and report).
        root: the folder ``call`` may read from.
        allow_outside_root, allow_csh: see :mod:`wfbridge.reader.calls`.
        max_call_depth: overrides ``limits.max_call_depth``.
        audit: run the element checks and the audit.
        limits: the budgets (:class:`wfbridge.limits.Limits`).
        tol: the tolerances passed to the audit.
    """

    # -- entry --------------------------------------------------------------------
    def _warn_if_empty(self, text: str | AsciiText, display: str) -> None:
        """FILE_EMPTY: a text with nothing but white space (docs/format.md)."""
        if len(text) > self.limits.text_sniff_bytes or text[:len(text)].strip():
            return
        what = f"{len(text)} characters of white space" if len(text) else "no characters"
        self.emit(Code.FILE_EMPTY, Severity.WARNING, f"{display} is empty ({what}): there "
                  "is nothing to read", Location(display, 0, 0))

    def read_text(self, text: str | AsciiText, display: str = "<string>", real: str | None = None,
                  folder: Path | None = None) -> Document:
        self._display = display
        self._sources.append(_Source(display, real, folder))
        self._warn_if_empty(text, display)
        self.doc.path = real
        # a read makes many small objects that all stay (items, locations, parm vectors):
        # no cyclic GC passes over them while they are made (the passes grow with the
        # document and made free-form reading slower than linear)
        with gc_paused(self._quick):
            # the document's items are appended to as a plain list while the file is
            # read (ItemList counts each change in Python): moved in at once, counted
            # as appends
            items = self.doc.items if self._target is self.doc.items else None
            if items is not None:
                self._target = list(items)
            try:
                self._process(text)
                self._finish_open(None)
                self._move_items(items)
                self._sources.pop()
                self._finalize()
                if self.run_audit:
                    audit(self.doc, self.report, strict=self.strict, checked=self._checked,
                          tol=self.tol, limits=self.limits, remember=self._quick)
            finally:
                self._move_items(items)
        self.doc.report = self.report
        return self.doc

    def _move_items(self, items) -> None:
        """Move the items read into the document's own list ``items`` (an
        :class:`~wfbridge.model.document.ItemList`, None when the read appends to another
        list): its ``version`` counts one change per item, as if each had been appended."""
        plain = self._target
        if items is None or plain is items:
            return
        new = plain[len(items):]
        list.extend(items, new)
        items.version += len(new)
        self._target = items

    def reads_bytes(self) -> bool:
        """Whether this reader reads an ASCII file from its bytes (:class:`AsciiText`): its
        body loop runs on the native scanner."""
        return reads_bytes(self._fast_scanner())

    def _process(self, text: str | AsciiText) -> None:
        scanner = self._fast_scanner()
        if not isinstance(text, str) and not reads_bytes(scanner):
            text = str(text)  # only the native scanner reads bytes
        if scanner is None:
            assert isinstance(text, str)
            for st in lex(text, self._quick):
                self._general(st)
            return
        # the fast path (wfbridge.reader.scan) reads runs of v/vt/vn/vp/f/l/p straight
        # into arrays and stops at whatever it does not read exactly as _general
        # would; that statement (all its continued lines) is read here.
        view = text_view(scanner, text)
        tokenise = freeform_tokeniser(scanner)
        native = None if tokenise is None else (view, tokenise)
        self._make_location = location_maker(scanner)
        pos, line, n = 0, 1, len(text)
        while pos < n:
            if self._open is None:
                self._fast_flush(scanner)
                pos, line, events = scanner.scan(view, pos, line)
                self._fast_replay(scanner, text, events, native)
                if pos >= n:
                    break
            start = pos
            pos, line = self._plain_lines(text, pos, line, view, tokenise)
            if pos == start:
                end, lines = scanner.extent(view, pos)
                self._general_text(text[pos:end], line)
                pos, line = end, line + lines

    def _plain_lines(self, text: str | AsciiText, pos: int, line: int, view=None,
                     tokenise=None) -> tuple[int, int]:
        """Read the statement at ``pos`` and, while a free-form body is open, the ones
        after it, as long as each is one plain line (:func:`~wfbridge.lexer.plain_statement`:
        no comment, continuation or white space but spaces); returns where it stopped.
        With ``tokenise`` (the native tokeniser) and ``view`` (what it reads), the lines
        it reads are read from its tokens (:func:`~wfbridge.reader.quick.native_lines`)."""
        n = len(text)
        first = True
        quick = self._quick
        while pos < n and (first or self._open is not None):
            if tokenise is not None:
                pos, line, read = native_lines(self, tokenise, view, pos, line, first)
                if read:
                    first = False
                    continue
            end = text.find("\n", pos)
            end = n if end < 0 else end
            if not self._plain_line(text[pos:end], line, quick):
                break
            pos, line, first = min(end + 1, n), line + 1, False
        return pos, line

    def _plain_line(self, raw: str, line: int, quick: bool) -> bool:
        """Read physical line ``line`` (``raw``, without its newline) when it is one plain
        statement: in the quick lane when ``quick`` and it takes it, else through
        :func:`~wfbridge.lexer.plain_statement`; False (nothing read) when it is not."""
        if raw.endswith("\r"):
            raw = raw[:-1]
        if quick and quick_line(self, raw, line):
            return True
        st = plain_statement(raw, line)
        if st is None:
            return False
        self._general(st)
        return True

    def _general(self, st: Statement) -> None:
        """Read one statement with the general per-statement code (a plain free-form
        line in its quick lane, :mod:`wfbridge.reader.quick`)."""
        if st.raw is not None and self._quick and quick_statement(self, st):
            return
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
        if len(st.args) > self.limits.max_statement_args:
            # reported, then read as usual (the scanner's rows are bounded in _finalize)
            self.error(Code.LIMIT_EXCEEDED, f"{st.keyword} has {len(st.args)} arguments, "
                       f"more than {self.limits.max_statement_args} "
                       "(Limits.max_statement_args)", st)
        try:
            self._statement(st)
        except _Fail:
            self._append(RawStatement(st.keyword, st.text, self._loc(st)))
        if st.comment is not None:
            self._append(Comment(st.comment, self._loc(st)))

    def _deferred(self, text: str | AsciiText, first: int, stop: int, line: int,
                  native=None) -> None:
        """Read a region the scanner defers, ``text[first:stop]`` from physical line
        ``line``: with ``native`` (the text's view and the native tokeniser) what it
        reads from its tokens, the rest (from the first line it does not read) with
        :meth:`_general_text`."""
        if native is not None:
            first, line = native_region(self, native[1], native[0], first, stop, line)
            if first >= stop:
                return
        self._general_text(text[first:stop], line)

    def _general_text(self, text: str, first_line: int) -> None:
        """Read a region (whole statements) that starts on physical line ``first_line``."""
        if self._quick:
            # its plain lines one by one (as lex makes them), the rest from the first line
            # that is not plain (no continuation can be open there: plain lines have none)
            pos, n = 0, len(text)
            while pos < n:
                end = text.find("\n", pos)
                end = n if end < 0 else end
                if not self._plain_line(text[pos:end], first_line, True):
                    break
                pos, first_line = end + 1, first_line + 1
            if pos >= n:
                return
            text = text[pos:]
        shift = first_line - 1
        for st in lex(text, self._quick):
            if shift:
                st.line += shift
                for tok in st.toks or ():  # plain lines make their tokens when asked
                    tok.line += shift
            self._general(st)

    # -- fast path ------------------------------------------------------------------
    def _fast_scanner(self):
        """This reader's scanner (made on first use), or None when the fast path is off."""
        try:
            return self._fast
        except AttributeError:
            # the scanner reads vertex lines of up to 7 numbers without the general
            # code's argument bound: below that bound only the general code gives the
            # same diagnostics
            self._fast = None if self.limits.max_statement_args < SCANNED_VERTEX_ARGS \
                else new_scanner(scanner_stop_keywords(FAST_KEYWORDS))
            return self._fast

    def _fast_flush(self, scanner) -> None:
        """Move what the general code read into the scanner, which holds all rows before
        (the counts agree after each scan: they are compared when rows were moved)."""
        vb, pb = self._vbuf, self._pbuf
        if not (vb["v"] or vb["vt"] or vb["vn"] or vb["vp"] or pb["f"][1] or pb["l"][1]
                or pb["p"][1]):
            return  # nothing read by the general code (the usual case)
        moved = False
        for k, kind in enumerate(VERTEX_KINDS):
            rows = self._vbuf[kind]
            if rows:
                moved = True
                width = VWIDTH[k]
                scanner.add_vertices(k, np.array(rows, dtype=np.float64).reshape(-1, width),
                                     self._arity[kind])
                rows.clear()
                del self._arity[kind][:]
        for k, short in enumerate(SCANNED_POLYGON_KINDS):
            flat, sizes, states, lines = self._pbuf[short]
            if sizes:
                moved = True
                scanner.add_polygons(k, flat, sizes, states, lines)
                for buf in (flat, sizes, states, lines):
                    del buf[:]
        if not moved:
            return
        counts = scanner.counts()
        assert counts == (*(self._count[k] for k in VERTEX_KINDS),
                          *(self._pcount[k] for k in SCANNED_POLYGON_KINDS)), counts

    def _fast_replay(self, scanner, text: str | AsciiText, events: list, native=None) -> None:
        """Blocks for the scanner's runs, the general code for its deferred regions, in order."""
        c, pc = self._count, self._pcount  # the kinds in the order of scanner.counts()
        c["v"], c["vt"], c["vn"], c["vp"], pc["f"], pc["l"], pc["p"] = scanner.counts()
        # many short runs (v/vt/vn interleaved per vertex) make one block each, as the
        # general code does: no cyclic GC passes over them while they are made
        with gc_paused(len(events) > 4096):
            self._fast_blocks(scanner, text, events, native)

    def _fast_blocks(self, scanner, text: str | AsciiText, events: list, native=None) -> None:
        src = self._sources[-1].display if self._sources else "<string>"
        target = self._target  # deferred statements never open an element or a call
        kinds, classes = _EVENT_KINDS, _EVENT_CLASSES
        make_location = self._make_location
        last = target[-1] if target else None
        for typ, first, count, line, col in events:
            if typ == DEFER:
                self._deferred(text, first, count, line, native)
                last = target[-1] if target else None
                continue
            cls, kind = classes[typ], kinds[typ]
            if typ >= 4:
                scanner.fill_state(typ - 4, first, first + count, self._sid())
            if type(last) is cls and last.kind == kind and last.stop == first:
                last.stop = first + count
            else:
                last = cls(kind, first, first + count, make_location(src, line, col))
                target.append(last)

    # finish -------------------------------------------------------------------------------
    def _finalize(self) -> None:
        doc = self.doc
        scanner = getattr(self, "_fast", None)
        if scanner is not None:
            self._fast_flush(scanner)
            finalize(doc, scanner, self._vcolor)
            doc.resume(self._state, self._attrs)
            self._bound_polygon_args()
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
        doc.resume(self._state, self._attrs)

    def _bound_polygon_args(self) -> None:
        """Limits.max_statement_args for the f/l/p rows the scanner read (the general
        reader checks every statement it reads itself)."""
        bound = self.limits.max_statement_args
        doc = self.doc
        for data, kind in ((doc.faces, "f"), (doc.lines, "l"), (doc.points, "p")):
            if len(data.corners) <= bound:
                continue  # no element can have more corners than there are
            big = np.flatnonzero(data.sizes > bound)
            for k in big.tolist():
                src = getattr(self, "_display", "<string>")
                self.emit(Code.LIMIT_EXCEEDED, Severity.ERROR, f"{kind} has "
                          f"{int(data.sizes[k])} arguments, more than {bound} "
                          "(Limits.max_statement_args)", Location(src, int(data.line[k]), 1))

