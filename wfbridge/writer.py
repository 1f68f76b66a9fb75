"""Writer: a document to canonical OBJ 3.0 text.

Canonical means: every item the document holds, in file order; one
statement per line, tokens separated by one space, no continuation lines;
numbers in the shortest form that reads back to the same float64 (``repr``
without a trailing ``.0``); references as positive 1-based numbers; comments
on their own lines. Writing a written file again gives the same bytes, and
``read(write(doc))`` equals ``doc``.

Two rules keep what is written read back as it was:

* a statement whose last token ends in a backslash (``g a\\\\`` read as the name
  ``a\\``) would join the next line; it is written with one more backslash and an
  empty line after it, which the reader reads back as the same statement
  (:func:`statement_line`);
* lines that were not UTF-8 were read as Latin-1 (:mod:`wfbridge.reader.inputs`,
  ``Document.latin1_lines``); :func:`write` and :func:`dump_bytes` write them back
  as the same bytes. ``dumps`` returns text (those lines in UTF-8), which any
  stream can take.

:func:`write` replaces its target all or nothing (:func:`wfbridge.atomic.atomic_open`).
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterable
from typing import IO

import numpy as np

from .atomic import atomic_open
from .keywords import SEPARATORS
from .model import (
    Attribute,
    Call,
    Comment,
    Connection,
    Csh,
    Curve,
    Document,
    FreeformElement,
    Loop,
    Parm,
    PolygonBlock,
    RawStatement,
    SpecialPoints,
    SupersededElement,
    Surface,
    VertexBlock,
    register_text_writer,
)
from .reader import scan
from .reader.inputs import original_bytes_text


def format_float(x: float) -> str:
    """Shortest round-trip text of a float (``1`` for 1.0, ``0.5``, ``1e-07``)."""
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


fmt = format_float  # the name it had before (kept for existing imports)


def _fmt_value(x) -> str:
    if isinstance(x, (bool, np.bool_)):
        return "on" if x else "off"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        return format_float(float(x))
    return str(x)


def statement_line(text: str) -> str:
    """One statement as a line the reader reads back as the same statement.

    A last token ending in ``\\`` would continue onto the next line: it gets one more
    backslash (the reader takes one off) and an empty line follows, where the
    continued statement ends.
    """
    body = text.rstrip(" \t\f\v\r")
    if body.endswith("\\"):
        return body + "\\\n\n"
    return text + "\n"


def _fmt_rows(arr: np.ndarray) -> list[str]:
    """Rows of floats as space-joined shortest reprs."""
    flat = [format_float(x) for x in arr.ravel().tolist()] if arr.size else []
    w = arr.shape[1] if arr.ndim == 2 else 1
    return [" ".join(flat[i:i + w]) for i in range(0, len(flat), w)]


class _Writer:
    def __init__(self, doc: Document, out: IO[str], inline_calls: bool,
                 original_bytes: bool = False):
        self.doc = doc
        self.out = out
        self.inline_calls = inline_calls
        # lines read as Latin-1, written as their original bytes (write, dump_bytes)
        self.latin1 = doc.latin1_lines if original_bytes else set()
        self.latin1_vertices = doc.latin1_vertices if original_bytes else set()

    def _was_latin1(self, item) -> bool:
        loc = getattr(item, "location", None)
        return loc is not None and (loc.path, loc.line) in self.latin1

    def items(self, items: Iterable) -> None:
        for item in items:
            self.item(item)

    def item(self, item) -> None:
        w = self.out.write
        if self.latin1 and self._was_latin1(item) and not isinstance(
                item, (VertexBlock, PolygonBlock, FreeformElement, Call)):
            def w(text: str) -> int:
                return self.out.write(original_bytes_text(text))
        if isinstance(item, VertexBlock):
            self.vertices(item)
        elif isinstance(item, PolygonBlock):
            self.polygons(item)
        elif isinstance(item, Attribute):
            w(statement_line(" ".join([item.keyword, *(_fmt_value(x) for x in item.values)])))
        elif isinstance(item, Comment):
            w("#" + item.text + "\n")
        elif isinstance(item, RawStatement):
            w(statement_line(item.text))
        elif isinstance(item, FreeformElement):
            self.element(item)
        elif isinstance(item, Connection):
            f = format_float
            w("con " + " ".join([
                str(item.surf1 + 1), f(item.q0_1), f(item.q1_1), str(item.curve1 + 1),
                str(item.surf2 + 1), f(item.q0_2), f(item.q1_2), str(item.curve2 + 1),
            ]) + "\n")
        elif isinstance(item, SupersededElement):
            w(item.keyword + " " + " ".join(str(int(i) + 1) for i in item.cv) + "\n")
        elif isinstance(item, Call):
            if self.inline_calls:
                self.items(item.items)
            else:
                line = statement_line(" ".join(["call", item.filename, *item.args]))
                w(original_bytes_text(line) if self._was_latin1(item) else line)
        elif isinstance(item, Csh):
            w(statement_line("csh " + item.command))
        elif isinstance(item, Parm):
            w("parm " + item.direction + " "
              + " ".join(format_float(x) for x in item.values.tolist()) + "\n")
        elif isinstance(item, Loop):
            w(item.kind + " " + " ".join(f"{format_float(p.u0)} {format_float(p.u1)} {p.curve + 1}"
                                         for p in item.pieces) + "\n")
        elif isinstance(item, SpecialPoints):
            w("sp " + " ".join(str(int(i) + 1) for i in item.refs) + "\n")
        else:  # pragma: no cover - a new item type without a writer
            raise TypeError(f"no writer for {type(item).__name__}")

    def vertices(self, block: VertexBlock) -> None:
        if scan.native() is None:
            self._vertices_py(block)
            return
        doc, kind = self.doc, block.kind
        text = doc.vertex_text
        raw = sorted(i for (k, i) in text if k == kind and block.start <= i < block.stop) \
            if text else []
        prefix = kind + " "
        arr, arity = getattr(doc, kind), getattr(doc, kind + "_arity")
        pos = block.start
        for stop in [*raw, block.stop]:
            if pos < stop:
                color = doc.v_color[pos:stop] if kind == "v" else None
                if not scan.write_vertices(self.out, prefix, arr[pos:stop], arity[pos:stop],
                                               color):
                    self._vertices_py(VertexBlock(kind, pos, stop))
            if stop < block.stop:
                self.out.write(self._vertex_line(prefix, kind, stop))
            pos = stop + 1

    def _vertex_line(self, prefix: str, kind: str, index: int) -> str:
        """A vertex statement that could not be read, as it was."""
        line = statement_line((prefix + self.doc.vertex_text[(kind, index)]).rstrip(SEPARATORS))
        return original_bytes_text(line) if (kind, index) in self.latin1_vertices else line

    def _vertices_py(self, block: VertexBlock) -> None:
        doc, kind = self.doc, block.kind
        arr = getattr(doc, kind)[block.start:block.stop]
        arity = getattr(doc, kind + "_arity")[block.start:block.stop]
        lines: list[str] = []
        if kind == "v":
            color = doc.v_color[block.start:block.stop]
            full = np.concatenate([arr, color], axis=1)
            # columns per arity: 3 xyz, 4 xyzw, 6 xyz rgb, 7 xyzw rgb
            cols = {3: [0, 1, 2], 4: [0, 1, 2, 3], 6: [0, 1, 2, 4, 5, 6],
                    7: [0, 1, 2, 3, 4, 5, 6]}
            uniq = np.unique(arity)
            if len(uniq) == 1 and int(uniq[0]) in cols:
                lines = _fmt_rows(full[:, cols[int(uniq[0])]])
            else:
                lines = [_fmt_rows(full[k:k + 1, cols[int(a)]])[0] if int(a) in cols else ""
                         for k, a in enumerate(arity)]
        else:
            uniq = np.unique(arity)
            if len(uniq) == 1 and uniq[0] > 0:
                lines = _fmt_rows(arr[:, :int(uniq[0])])
            else:
                lines = [_fmt_rows(arr[k:k + 1, :int(a)])[0] if a else ""
                         for k, a in enumerate(arity)]
        text = doc.vertex_text
        prefix = kind + " "
        out = []
        for k, line in enumerate(lines):
            if text:
                raw = text.get((kind, block.start + k))
                if raw is not None:
                    out.append(self._vertex_line(prefix, kind, block.start + k))
                    continue
            out.append(prefix + line + "\n")
        self.out.write("".join(out))

    def polygons(self, block: PolygonBlock) -> None:
        doc, kind = self.doc, block.kind
        data = doc.points if kind == "p" else doc.lines if kind == "l" else doc.faces
        if scan.write_polygons(self.out, kind + " ", data.corners,
                                   data.offsets[block.start:block.stop + 1]):
            return
        self._polygons_py(block)

    def _polygons_py(self, block: PolygonBlock) -> None:
        doc, kind = self.doc, block.kind
        data = doc.points if kind == "p" else doc.lines if kind == "l" else doc.faces
        lo, hi = int(data.offsets[block.start]), int(data.offsets[block.stop])
        corners = data.corners[lo:hi]
        v = (corners[:, 0] + 1).tolist()
        vt = (corners[:, 1] + 1).tolist()
        vn = (corners[:, 2] + 1).tolist()
        toks = []
        for a, b, c in zip(v, vt, vn, strict=True):
            if b == 0 and c == 0:
                toks.append(str(a))
            elif c == 0:
                toks.append(f"{a}/{b}")
            elif b == 0:
                toks.append(f"{a}//{c}")
            else:
                toks.append(f"{a}/{b}/{c}")
        offs = (data.offsets[block.start:block.stop + 1] - lo).tolist()
        prefix = kind + " "
        self.out.write("".join(prefix + " ".join(toks[offs[k]:offs[k + 1]]) + "\n"
                               for k in range(len(offs) - 1)))

    def element(self, el: FreeformElement) -> None:
        w = self.out.write
        if el.raw is not None:  # could not be read: written back as it was
            line = statement_line(el.raw)
            w(original_bytes_text(line) if self.latin1 and self._was_latin1(el) else line)
            self.items(el.body)
            if el.closed:
                w("end\n")
            return
        if isinstance(el, Surface):
            refs = []
            for k, i in enumerate(el.cv.tolist()):
                t = None if el.cvt is None else int(el.cvt[k])
                n = None if el.cvn is None else int(el.cvn[k])
                if t is not None and t >= 0 and n is not None and n >= 0:
                    refs.append(f"{i + 1}/{t + 1}/{n + 1}")
                elif t is not None and t >= 0:
                    refs.append(f"{i + 1}/{t + 1}")
                elif n is not None and n >= 0:
                    refs.append(f"{i + 1}//{n + 1}")
                else:
                    refs.append(str(i + 1))
            head = "surf " + " ".join([*(format_float(x) for x in el.range), *refs])
        elif isinstance(el, Curve):
            head = "curv " + " ".join([format_float(el.range[0]), format_float(el.range[1]),
                                        *(str(i + 1) for i in el.cv.tolist())])
        else:
            head = "curv2 " + " ".join(str(i + 1) for i in el.cv.tolist())
        w(head + "\n")
        self.items(el.body)
        if el.closed:
            w("end\n")


def dumps(doc: Document, *, inline_calls: bool = False) -> str:
    """The document as canonical OBJ 3.0 text.

    Args:
        doc: the document.
        inline_calls: write what ``call`` statements read in place of the
            ``call`` (a self-contained file) instead of the ``call`` itself.
    """
    buf = io.StringIO()
    _Writer(doc, buf, inline_calls).items(doc.items)
    return buf.getvalue()


def dump_bytes(doc: Document, *, inline_calls: bool = False) -> bytes:
    """The document as the bytes :func:`write` writes: UTF-8, and the lines that were
    read as Latin-1 (not UTF-8) as their original bytes."""
    buf = io.StringIO()
    _Writer(doc, buf, inline_calls, original_bytes=True).items(doc.items)
    return buf.getvalue().encode("utf-8", "surrogateescape")


def write(doc: Document, path: str | os.PathLike, *, inline_calls: bool = False) -> None:
    """Write the document to ``path`` as canonical OBJ 3.0 (UTF-8, ``\\n`` line ends;
    lines read from non-UTF-8 bytes as those bytes), all or nothing: a failure (a full
    disk, a kill) leaves ``path`` as it was.

    Raises:
        ObjFileError: FILE_UNWRITABLE when the folder is missing or ``path`` is a folder.
    """
    with atomic_open(path, "w", encoding="utf-8", errors="surrogateescape",
                     newline="\n") as fh:
        _Writer(doc, fh, inline_calls, original_bytes=True).items(doc.items)


register_text_writer(dumps)  # Document.dumps: the model does not import the writer
