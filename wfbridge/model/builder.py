"""Building a document in code: ``add_*``, ``set``, ``use`` keep ``items`` and the
arrays consistent and emit the state statements (``g``, ``usemtl``, ``cstype``,
``deg`` ...) an element needs.

:class:`DocumentBuilder` is the building half of :class:`Document`; it holds the
state in force after the last statement (``current_state``/``current_attrs``),
which the reader and the upgrade pass hand over with :meth:`resume`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from ..keywords import VERTEX_KEYWORDS
from .elements import Curve, Curve2D, FreeformElement, Loop, Parm, SpecialPoints, Surface
from .items import Attribute, Comment, Connection, PolygonBlock, VertexBlock
from .polygons import PolygonData, append_rows
from .state import DEFAULT_STATE, FreeformAttrs, State, apply_attribute, attribute_tokens

VERTEX_KINDS = VERTEX_KEYWORDS
_VDIM = {"v": 4, "vt": 3, "vn": 3, "vp": 3}
_VDEFAULT = {
    "v": (np.nan, np.nan, np.nan, 1.0),
    "vt": (np.nan, 0.0, 0.0),
    "vn": (np.nan, np.nan, np.nan),
    "vp": (np.nan, 0.0, 1.0),
}

_E = TypeVar("_E", bound=FreeformElement)


class DocumentBuilder:
    """The building methods of :class:`Document` (a mixin: Document sets the arrays)."""

    items: list
    v: np.ndarray
    v_color: np.ndarray
    faces: PolygonData
    lines: PolygonData
    points: PolygonData
    states: list[State]
    _state_index: dict[State, int]
    _state: State = DEFAULT_STATE
    _attrs: FreeformAttrs = FreeformAttrs()

    def __getstate__(self) -> dict:
        """Pickled without the spare room of the vertex buffers (``append_rows``)."""
        return {k: v for k, v in self.__dict__.items() if k != "_spare"}

    def intern_state(self, state: State) -> int:
        """The index of ``state`` in ``states`` (appended when new)."""
        idx = self._state_index.get(state)
        if idx is None:
            idx = len(self.states)
            self.states.append(state)
            self._state_index[state] = idx
        return idx

    def resume(self, state: State, attrs: FreeformAttrs) -> None:
        """Set the state in force after the last statement (the reader and the upgrade
        pass call this, so that ``add_*`` and ``set`` go on from where the file ended)."""
        self._state, self._attrs = state, attrs

    def use_state(self, state: State) -> None:
        """Emit ``g``/``o``/``usemtl``/``s``/``usemap`` statements so ``state`` is in force."""
        self.use(groups=state.groups, material=state.material, object=state.object,
                 smoothing=state.smoothing)
        if state.texture_map != self._state.texture_map:
            self.set("usemap", state.texture_map or "off")

    @property
    def current_state(self) -> State:
        return self._state

    @property
    def current_attrs(self) -> FreeformAttrs:
        return self._attrs

    def append(self, item) -> None:
        """Append an item as the reader would (elements get their document set)."""
        if isinstance(item, FreeformElement):
            item.doc = self
        self.items.append(item)

    def comment(self, text: str) -> None:
        """Append a comment line (``# text``); ValueError for a line break in it."""
        if "\n" in text or "\r" in text:
            raise ValueError(f"comment {text[:40]!r}: a comment is one line (no line "
                             "breaks); add one comment per line")
        self.append(Comment(text if text.startswith(" ") or not text else " " + text))

    def set(self, keyword: str, *values) -> None:
        """Append an attribute statement and apply it to the builder state.

        ``doc.set("g", "part", "all")``, ``doc.set("usemtl", "red")``,
        ``doc.set("cstype", "rat", "bspline")``, ``doc.set("deg", 3, 3)``.
        """
        attr = Attribute(keyword, attribute_tokens(keyword, values))
        self._state, self._attrs = apply_attribute(attr, self._state, self._attrs)
        self.append(attr)

    def _ensure(self, keyword: str, values: tuple, current) -> None:
        if current != values:
            self.set(keyword, *values)

    def use(self, *, groups: Sequence[str] | None = None, material: str | None = None,
            object: str | None = None, smoothing: int | None = None) -> None:
        """Emit the state statements needed for the following elements, if any changed."""
        s = self._state
        if groups is not None and tuple(groups) != s.groups:
            self.set("g", *groups)
        if object is not None and object != s.object:
            self.set("o", object)
        if material is not None and material != s.material:
            self.set("usemtl", material)
        if smoothing is not None and smoothing != s.smoothing:
            self.set("s", smoothing if smoothing else "off")

    def add_vertices(self, kind: str, data, *, color=None) -> tuple[int, int]:
        """Append vertices of one kind; returns the 0-based (start, stop) rows.

        ``data`` is (n, k): v takes 3 or 4 columns (w), vt 1..3, vn 3, vp 1..3.
        ``color`` (n, 3) adds the ``v x y z r g b`` colour extension.
        """
        if kind not in VERTEX_KINDS:
            raise ValueError(f"unknown vertex kind {kind!r}")
        data = np.atleast_2d(np.asarray(data, dtype=np.float64))
        n, k = data.shape
        dim = _VDIM[kind]
        full = np.tile(np.array(_VDEFAULT[kind], dtype=np.float64), (n, 1))
        full[:, :k] = data[:, :dim]
        arity = np.full(n, k, dtype=np.uint8)
        col = np.full((n, 3), np.nan)
        if kind == "v" and color is not None:
            col = np.asarray(color, dtype=np.float64).reshape(n, 3)
            arity = arity + 3
        return self._append_vertices(kind, full, arity, col)

    def _append_vertices(self, kind, full, arity, color) -> tuple[int, int]:
        start = len(getattr(self, kind))
        # amortised (buffers grown by doubling): one vertex block per call stays linear
        setattr(self, kind, append_rows(self, kind, full))
        setattr(self, kind + "_arity", append_rows(self, kind + "_arity", arity))
        if kind == "v":
            self.v_color = append_rows(self, "v_color", color)
        stop = start + len(full)
        last = self.items[-1] if self.items else None
        if isinstance(last, VertexBlock) and last.kind == kind and last.stop == start:
            last.stop = stop
        else:
            self.append(VertexBlock(kind, start, stop))
        return start, stop

    def _add_polygons(self, kind: str, corners: list[np.ndarray]) -> tuple[int, int]:
        sizes = np.array([len(c) for c in corners], dtype=np.int64)
        flat = np.concatenate(corners) if corners else np.zeros((0, 3), dtype=np.int64)
        return self._add_flat(kind, flat, sizes)

    def _add_flat(self, kind: str, flat: np.ndarray, sizes: np.ndarray) -> tuple[int, int]:
        """Append elements given as flat corners (N, 3) and sizes, in the current state."""
        target = self.points if kind == "p" else self.lines if kind == "l" else self.faces
        sid = self.intern_state(self._state)
        start, stop = target.extend(flat, sizes, np.full(len(sizes), sid),
                                    np.zeros(len(sizes)))
        last = self.items[-1] if self.items else None
        if isinstance(last, PolygonBlock) and last.kind == kind and last.stop == start:
            last.stop = stop
        else:
            self.append(PolygonBlock(kind, start, stop))
        return start, stop

    @staticmethod
    def _corners(v, vt=None, vn=None) -> np.ndarray:
        v = np.asarray(v, dtype=np.int64).ravel()
        out = np.full((len(v), 3), -1, dtype=np.int64)
        out[:, 0] = v
        if vt is not None:
            out[:, 1] = np.asarray(vt, dtype=np.int64).ravel()
        if vn is not None:
            out[:, 2] = np.asarray(vn, dtype=np.int64).ravel()
        return out

    def add_face(self, v, vt=None, vn=None) -> int:
        """Append one face (0-based references); returns its index in ``faces``."""
        return self._add_polygons("f", [self._corners(v, vt, vn)])[0]

    def add_faces(self, v, vt=None, vn=None) -> tuple[int, int]:
        """Append many faces of one size: ``v`` is (n, m) 0-based, likewise vt, vn."""
        v = np.asarray(v, dtype=np.int64)
        n = len(v)
        if n == 0:
            return self._add_flat("f", np.zeros((0, 3), dtype=np.int64),
                                  np.zeros(0, dtype=np.int64))
        v = v.reshape(n, -1)
        flat = self._corners(v, None if vt is None else np.asarray(vt).reshape(n, -1),
                             None if vn is None else np.asarray(vn).reshape(n, -1))
        return self._add_flat("f", flat, np.full(n, v.shape[1], dtype=np.int64))

    def add_line(self, v, vt=None) -> int:
        return self._add_polygons("l", [self._corners(v, vt)])[0]

    def add_points(self, v) -> int:
        return self._add_polygons("p", [self._corners(v)])[0]

    def _ensure_attrs(self, cstype: str, rational: bool, degree: tuple[int, ...],
                      bmat_u=None, bmat_v=None, step=None) -> None:
        a = self._attrs
        if a.cstype != cstype or a.rational != rational:
            self.set("cstype", *((("rat",) if rational else ()) + (cstype,)))
        if a.degree != degree:
            self.set("deg", *degree)
        if bmat_u is not None and a.bmat_u != tuple(float(x) for x in np.ravel(bmat_u)):
            self.set("bmat", "u", *[float(x) for x in np.ravel(bmat_u)])
        if bmat_v is not None and a.bmat_v != tuple(float(x) for x in np.ravel(bmat_v)):
            self.set("bmat", "v", *[float(x) for x in np.ravel(bmat_v)])
        if step is not None and a.step != tuple(step):
            self.set("step", *step)

    def _add_element(self, el: _E, parms: dict[str, Sequence[float]]) -> _E:
        el.body[:0] = [Parm(d, np.asarray(vals, dtype=np.float64)) for d, vals in parms.items()]
        self.append(el)
        return el

    def add_curve(self, cstype: str, degree: int, cv, parm, range: tuple[float, float], *,
                  rational: bool = False, bmat=None, step=None) -> Curve:
        """Append ``curv`` (``cv``: 0-based ``v`` indices) with its ``parm u`` and ``end``."""
        self._ensure_attrs(cstype, rational, (degree,), bmat_u=bmat,
                           step=None if step is None else (step,))
        el = Curve(self._attrs, np.asarray(cv, dtype=np.int64), [], self._state,
                   range=(float(range[0]), float(range[1])))
        return self._add_element(el, {"u": parm})

    def add_curve2d(self, cstype: str, degree: int, cv, parm, *, rational: bool = False,
                    bmat=None, step=None) -> Curve2D:
        """Append ``curv2`` (``cv``: 0-based ``vp`` indices) with ``parm u`` and ``end``."""
        self._ensure_attrs(cstype, rational, (degree,), bmat_u=bmat,
                           step=None if step is None else (step,))
        el = Curve2D(self._attrs, np.asarray(cv, dtype=np.int64), [], self._state)
        return self._add_element(el, {"u": parm})

    def add_surface(self, cstype: str, degree: tuple[int, int], cv, parm_u, parm_v,
                    range: tuple[float, float, float, float], *, cvt=None, cvn=None,
                    rational: bool = False, bmat_u=None, bmat_v=None, step=None,
                    trims: Sequence[Loop] = (), special_points=None) -> Surface:
        """Append ``surf`` with parms, loops (``Loop`` objects in order) and ``sp``.

        ``cv`` lists 0-based ``v`` indices with u varying fastest, as the file does.
        """
        self._ensure_attrs(cstype, rational, tuple(degree), bmat_u=bmat_u, bmat_v=bmat_v,
                           step=None if step is None else tuple(step))
        el = Surface(self._attrs, np.asarray(cv, dtype=np.int64), [], self._state,
                     range=tuple(float(x) for x in range),  # type: ignore[arg-type]
                     cvt=None if cvt is None else np.asarray(cvt, dtype=np.int64),
                     cvn=None if cvn is None else np.asarray(cvn, dtype=np.int64))
        el.body.append(Parm("u", np.asarray(parm_u, dtype=np.float64)))
        el.body.append(Parm("v", np.asarray(parm_v, dtype=np.float64)))
        el.body.extend(trims)
        if special_points is not None:
            el.body.append(SpecialPoints(np.asarray(special_points, dtype=np.int64)))
        self.append(el)
        return el

    def add_connect(self, surf1: int, q0_1: float, q1_1: float, curve1: int,
                    surf2: int, q0_2: float, q1_2: float, curve2: int) -> Connection:
        c = Connection(surf1, q0_1, q1_1, curve1, surf2, q0_2, q1_2, curve2)
        self.append(c)
        return c

