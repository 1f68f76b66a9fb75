"""The :class:`Document`: arrays of bulk data, and every statement in file order.

A :class:`Document` keeps two things:

* bulk data as numpy arrays: vertices (``v`` (n, 4) with w defaulting to 1,
  ``vt``/``vn``/``vp`` (n, 3)), and polygon elements (faces, lines, points) as
  flat corner arrays with offsets, one state index per element;
* ``items``: every statement in file order. Runs of vertex or polygon
  statements are one :class:`VertexBlock` / :class:`PolygonBlock` item that
  points into the arrays, so a file of millions of faces has a handful of
  items. Free-form elements, attribute statements, comments, unknown (raw)
  statements, ``call`` and ``csh`` are items of their own.

Building in code (``add_*``, ``set``, ``use``) is :class:`DocumentBuilder`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from ..diagnostics import Report
from ..keywords import VERTEX_KEYWORDS
from .builder import DocumentBuilder
from .elements import Curve, Curve2D, FreeformElement, Loop, Parm, SpecialPoints, Surface
from .items import (
    Attribute,
    Call,
    Comment,
    Connection,
    Csh,
    PolygonBlock,
    RawStatement,
    SupersededElement,
    VertexBlock,
)
from .polygons import PolygonData
from .state import DEFAULT_STATE, FreeformAttrs, State

VERTEX_KINDS = VERTEX_KEYWORDS

_TEXT_WRITER: Callable[..., str] | None = None


class ItemList(list):
    """``Document.items``: a list that counts its changes, so that the element index of
    :meth:`Document._elements` knows when to rebuild (every mutating list method bumps
    ``version``)."""

    version = 0


def _counting(name: str) -> Callable[..., object]:
    base = getattr(list, name)

    def method(self: ItemList, *args: object, **kwargs: object) -> object:
        self.version += 1
        return base(self, *args, **kwargs)

    method.__name__ = name
    method.__doc__ = base.__doc__
    return method


for _name in ("__setitem__", "__delitem__", "__iadd__", "__imul__", "append", "extend",
              "insert", "pop", "remove", "clear", "sort", "reverse"):
    setattr(ItemList, _name, _counting(_name))


def register_text_writer(dumps: Callable[..., str]) -> None:
    """Register the function behind :meth:`Document.dumps` (``wfbridge.writer`` does)."""
    global _TEXT_WRITER
    _TEXT_WRITER = dumps


class Document(DocumentBuilder):
    """An OBJ document: arrays of bulk data, and every statement in file order.

    Attributes:
        v: (n, 4) float64 geometric vertices, w defaults to 1.0 (never divided).
        v_color: (n, 3) float64 vertex colours of the ``v x y z r g b``
            extension, NaN where a vertex has none.
        vt, vn, vp: (n, 3) float64 texture, normal and parameter vertices.
        v_arity, vt_arity, vn_arity, vp_arity: (n,) uint8, how many numbers
            each statement had, so that the writer loses nothing.
        vertex_text: {(kind, index): text} for vertex statements that could not
            be read (lenient mode); the writer puts the text back.
        latin1_lines: {(path, line)} of the lines that were not UTF-8 and were read
            as Latin-1 (the path as in locations); the writer writes the statements
            located there as their original bytes. Not compared by :meth:`equals`.
        latin1_vertices: the ``vertex_text`` keys whose text was read as Latin-1.
        faces, lines, points: :class:`PolygonData`.
        states: the distinct :class:`State` values, indexed by ``PolygonData.state``.
        items: every statement in file order.
        path: the file read, if any.
    """

    #: (items version, [(call, its items list, length)], {type: [items]}) or None
    _index: tuple[int, list, dict[type, tuple]] | None = None

    def __init__(self, path: str | None = None):
        self.path = path
        self.report = Report()
        self.items = ItemList()
        self.v = np.zeros((0, 4))
        self.v_color = np.zeros((0, 3))
        self.vt = np.zeros((0, 3))
        self.vn = np.zeros((0, 3))
        self.vp = np.zeros((0, 3))
        self.v_arity = np.zeros(0, dtype=np.uint8)
        self.vt_arity = np.zeros(0, dtype=np.uint8)
        self.vn_arity = np.zeros(0, dtype=np.uint8)
        self.vp_arity = np.zeros(0, dtype=np.uint8)
        self.vertex_text: dict[tuple[str, int], str] = {}
        self.latin1_lines: set[tuple[str, int]] = set()
        self.latin1_vertices: set[tuple[str, int]] = set()
        self.faces = PolygonData()
        self.lines = PolygonData()
        self.points = PolygonData()
        self.states: list[State] = [DEFAULT_STATE]
        self._state_index: dict[State, int] = {DEFAULT_STATE: 0}
        # builder state
        self._state = DEFAULT_STATE
        self._attrs = FreeformAttrs()

    @property
    def items(self) -> list:
        """Every statement in file order (an :class:`ItemList`)."""
        return self._items

    @items.setter
    def items(self, value: list) -> None:
        self._items = value if type(value) is ItemList else ItemList(value)
        self._index = None

    # -- traversal ----------------------------------------------------------------
    def iter_items(self, into_calls: bool = True) -> Iterator:
        """Every item in file order, descending into ``call`` contents."""
        stack = [iter(self.items)]
        while stack:
            for item in stack[-1]:
                yield item
                if into_calls and isinstance(item, Call):
                    stack.append(iter(item.items))
                    break  # the call's items next, then the rest of this list
            else:
                stack.pop()

    def _by_type(self) -> dict[type, tuple]:
        """{type: its items in file order}, from an index built in one pass and rebuilt
        when ``items`` or a ``call``'s items changed."""
        index = self._index
        if index is None or index[0] != self._items.version or any(
                c.items is not lst or len(lst) != n for c, lst, n in index[1]):
            by_type: dict[type, list] = {}
            calls = []
            for item in self.iter_items():
                by_type.setdefault(type(item), []).append(item)
                if isinstance(item, Call):
                    calls.append((item, item.items, len(item.items)))
            index = self._index = (self._items.version, calls,
                                   {k: tuple(v) for k, v in by_type.items()})
        return index[2]

    def _elements(self, cls: type) -> list:
        """The items of exactly type ``cls`` in file order (a new list)."""
        return list(self._by_type().get(cls, ()))

    def shared(self, cls: type) -> tuple:
        """The items of exactly type ``cls`` (``Curve2D``, ``Surface``, ...) in file order,
        as one tuple shared until the document changes: for lookups by number inside
        a loop over elements (``doc.curves2d`` and the like make a new list on each
        call, as long as the document)."""
        return self._by_type().get(cls, ())

    @property
    def curves(self) -> list[Curve]:
        """``curv`` elements in file order."""
        return self._elements(Curve)

    @property
    def curves2d(self) -> list[Curve2D]:
        """``curv2`` elements in file order (the numbering trims and ``con`` use)."""
        return self._elements(Curve2D)

    @property
    def surfaces(self) -> list[Surface]:
        """``surf`` elements in file order (the numbering ``con`` uses)."""
        return self._elements(Surface)

    @property
    def connections(self) -> list[Connection]:
        return self._elements(Connection)

    @property
    def legacy(self) -> list[SupersededElement]:
        return self._elements(SupersededElement)

    @property
    def raw(self) -> list[RawStatement]:
        out = []
        for item in self.iter_items():
            if isinstance(item, RawStatement):
                out.append(item)
            elif isinstance(item, FreeformElement):
                out.extend(b for b in item.body if isinstance(b, RawStatement))
        return out

    def attribute(self, keyword: str) -> Attribute | None:
        """The last attribute statement with this keyword (``shadow_obj``: the last one wins)."""
        found = None
        for item in self.iter_items():
            if isinstance(item, Attribute) and item.keyword == keyword:
                found = item
        return found

    @property
    def shadow_obj(self) -> str | None:
        a = self.attribute("shadow_obj")
        return a.values[0] if a and a.values else None

    @property
    def trace_obj(self) -> str | None:
        a = self.attribute("trace_obj")
        return a.values[0] if a and a.values else None

    def state_of(self, index: int) -> State:
        return self.states[index]


    # -- summary ------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        """Statement counts by kind (vertex kinds count rows, polygons count elements)."""
        out: dict[str, int] = {}

        def bump(k: str, n: int = 1) -> None:
            out[k] = out.get(k, 0) + n

        for item in self.iter_items():
            if isinstance(item, (VertexBlock, PolygonBlock)):
                bump(item.kind, item.stop - item.start)
            elif isinstance(item, FreeformElement):
                bump(item.keyword)
                for b in item.body:
                    bump(b.kind if isinstance(b, Loop) else
                         "parm" if isinstance(b, Parm) else
                         "sp" if isinstance(b, SpecialPoints) else
                         "#" if isinstance(b, Comment) else "raw")
                if item.closed:
                    bump("end")
            elif isinstance(item, Attribute):
                bump(item.keyword)
            elif isinstance(item, Comment):
                bump("#")
            elif isinstance(item, RawStatement):
                bump("raw")
            elif isinstance(item, SupersededElement):
                bump(item.keyword)
            elif isinstance(item, Connection):
                bump("con")
            elif isinstance(item, Call):
                bump("call")
            elif isinstance(item, Csh):
                bump("csh")
        return out

    # -- equality -----------------------------------------------------------------
    def equals(self, other: Document, *, comments: bool = True) -> bool:
        """Same statements, same data (locations and the source path are not compared).

        Args:
            other: the other document.
            comments: compare comments too (False: ignore them everywhere).
        """
        if not isinstance(other, Document):
            return False
        for kind in VERTEX_KINDS:
            a, b = getattr(self, kind), getattr(other, kind)
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                return False
            if not np.array_equal(getattr(self, kind + "_arity"), getattr(other, kind + "_arity")):
                return False
        if not np.array_equal(self.v_color, other.v_color, equal_nan=True):
            return False
        if self.vertex_text != other.vertex_text:
            return False
        for kind in ("faces", "lines", "points"):
            pa, pb = getattr(self, kind), getattr(other, kind)
            if not pa.equals(pb):
                return False
            sa = [self.states[i] for i in pa.state]
            sb = [other.states[i] for i in pb.state]
            if sa != sb:
                return False
        return _keys(self.items, comments) == _keys(other.items, comments)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Document) and self.equals(other)

    __hash__ = None  # type: ignore[assignment]

    def dumps(self, **options) -> str:
        """The document as canonical OBJ 3.0 text (see :func:`wfbridge.writer.dumps`).

        The model does not import the writer (a higher layer): the writer registers its
        ``dumps`` with :func:`register_text_writer` when it is imported, which
        ``import wfbridge`` always does.
        """
        if _TEXT_WRITER is None:  # pragma: no cover - import wfbridge registers it
            raise RuntimeError("no OBJ writer is registered (import wfbridge.writer)")
        return _TEXT_WRITER(self, **options)

    def __repr__(self) -> str:
        c = self.counts()
        parts = ", ".join(f"{k}={n}" for k, n in sorted(c.items()))
        return f"<Document {self.path or ''} {parts}>"

    # -- building in code ---------------------------------------------------------


def _keys(items: list, comments: bool) -> list:
    out = []
    for i in items:
        if isinstance(i, Comment) and not comments:
            continue
        if isinstance(i, FreeformElement) and not comments:
            body = [b for b in i.body if not isinstance(b, Comment)]
            out.append((i.keyword, i.attrs, i.state, i._geometry_key(),
                        tuple(b.key() for b in body), i.closed, i.raw))
            continue
        out.append(i.key())
    # adjacent blocks of one kind are one run, however they were split by comments
    merged: list = []
    for k in out:
        if (merged and k[0] in ("vblock", "pblock") and merged[-1][0] == k[0]
                and merged[-1][1] == k[1] and merged[-1][3] == k[2]):
            merged[-1] = (k[0], k[1], merged[-1][2], k[3])
        else:
            merged.append(k)
    return merged

