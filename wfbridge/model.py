"""The typed document model of an OBJ 3.0 file.

A :class:`Document` keeps two things:

* bulk data as numpy arrays: vertices (``v`` (n, 4) with w defaulting to 1,
  ``vt``/``vn``/``vp`` (n, 3)), and polygon elements (faces, lines, points) as
  flat corner arrays with offsets, one state index per element;
* ``items``: every statement in file order. Runs of vertex or polygon
  statements are one :class:`VertexBlock` / :class:`PolygonBlock` item that
  points into the arrays, so a file of millions of faces has a handful of
  items. Free-form elements, attribute statements, comments, unknown (raw)
  statements, ``call`` and ``csh`` are items of their own.

All references are resolved to 0-based indices when read (negative ones
against the count at their line). The writer turns them back into canonical
positive 1-based numbers.

Documents are built by the reader, or in code with the ``add_*`` and
``set`` methods, which keep ``items`` and the arrays consistent and emit the
state statements (``g``, ``usemtl``, ``cstype``, ``deg`` ...) an element needs.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar, Union

import numpy as np

from .diagnostics import NOWHERE, Location, Report

if TYPE_CHECKING:  # pragma: no cover
    from .freeform import Direction, FreeformCurve, FreeformSurface

CSTYPES = ("bmatrix", "bezier", "bspline", "cardinal", "taylor")
VERTEX_KINDS = ("v", "vt", "vn", "vp")
POLYGON_KINDS = ("f", "fo", "l", "p")

# Attribute statements: they set state and are written back as they were read.
FREEFORM_ATTRIBUTES = ("cstype", "deg", "bmat", "step")
STATE_ATTRIBUTES = (
    "g", "s", "mg", "o", "bevel", "c_interp", "d_interp", "lod", "usemtl", "mtllib",
    "usemap", "maplib", "shadow_obj", "trace_obj", "ctech", "stech", "res",
)
ATTRIBUTES = FREEFORM_ATTRIBUTES + STATE_ATTRIBUTES


# --------------------------------------------------------------------------- state


@dataclass(frozen=True, slots=True)
class State:
    """Grouping, display and render state an element was read in.

    Attributes:
        groups: group names (``g``), ``("default",)`` until set.
        smoothing: smoothing group number (``s``), 0 when off.
        merge_group: merging group number (``mg``), 0 when off.
        merge_resolution: the merge resolution of ``mg``.
        object: object name (``o``).
        material: material name (``usemtl``).
        texture_map: texture map name (``usemap``), None when off.
        lod: level of detail (``lod``), 0 = all.
        bevel, c_interp, d_interp: the interpolation flags.
        ctech, stech: approximation technique as a tuple (``("cparm", 1.0)``).
        mtllib, maplib: the libraries in force.
        res: 2.11 ``res`` (useg, vseg) in force, for the upgrade.
    """

    groups: tuple[str, ...] = ("default",)
    smoothing: int = 0
    merge_group: int = 0
    merge_resolution: float = 0.0
    object: str | None = None
    material: str | None = None
    texture_map: str | None = None
    lod: int = 0
    bevel: bool = False
    c_interp: bool = False
    d_interp: bool = False
    ctech: tuple | None = None
    stech: tuple | None = None
    mtllib: tuple[str, ...] = ()
    maplib: tuple[str, ...] = ()
    res: tuple[int, int] | None = None


DEFAULT_STATE = State()


@dataclass(frozen=True, slots=True)
class FreeformAttrs:
    """Free-form attribute state (``cstype``, ``deg``, ``bmat``, ``step``)."""

    cstype: str | None = None
    rational: bool = False
    degree: tuple[int, ...] | None = None
    bmat_u: tuple[float, ...] | None = None
    bmat_v: tuple[float, ...] | None = None
    step: tuple[float, ...] | None = None


# --------------------------------------------------------------------------- items


@dataclass(eq=False, slots=True)
class Comment:
    """A ``#`` comment; ``text`` is what follows the ``#``."""

    text: str
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("#", self.text)


@dataclass(eq=False, slots=True)
class Raw:
    """A statement kept as it was: unknown keyword, or a malformed statement in lenient mode.

    ``text`` is the whole statement (continuations joined with a space).
    """

    keyword: str
    text: str
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("raw", self.text)


@dataclass(eq=False, slots=True)
class Attribute:
    """A state statement (``g``, ``usemtl``, ``cstype``, ``deg``, ``ctech`` ...).

    ``values`` are typed: str for names and keywords, int or float for numbers.
    """

    keyword: str
    values: tuple[Any, ...]
    location: Location = NOWHERE

    def key(self) -> tuple:
        return (self.keyword, _values_key(self.values))


@dataclass(eq=False, slots=True)
class VertexBlock:
    """A run of ``v``/``vt``/``vn``/``vp`` statements: rows start..stop of that array."""

    kind: str
    start: int
    stop: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("vblock", self.kind, self.start, self.stop)


@dataclass(eq=False, slots=True)
class PolygonBlock:
    """A run of ``f``/``fo``/``l``/``p`` statements: elements start..stop of that array."""

    kind: str
    start: int
    stop: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("pblock", self.kind, self.start, self.stop)


@dataclass(eq=False, slots=True)
class Call:
    """``call file args``; ``items`` holds what the called file contributed (may be empty)."""

    filename: str
    args: tuple[str, ...] = ()
    items: list = field(default_factory=list)
    resolved: str | None = None
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("call", self.filename, self.args, tuple(i.key() for i in self.items))


@dataclass(eq=False, slots=True)
class Csh:
    """``csh command``; kept, never run unless the caller allows it."""

    command: str
    location: Location = NOWHERE

    @property
    def ignore_errors(self) -> bool:
        return self.command.startswith("-")

    def key(self) -> tuple:
        return ("csh", self.command)


@dataclass(eq=False, slots=True)
class Legacy:
    """A superseded 2.11 element: ``bzp``, ``bsp``, ``cdp`` (16 refs) or ``cdc`` (N >= 4 refs)."""

    keyword: str
    cv: np.ndarray
    state: State = DEFAULT_STATE
    location: Location = NOWHERE

    def key(self) -> tuple:
        return (self.keyword, tuple(int(i) for i in self.cv))


@dataclass(eq=False, slots=True)
class Connect:
    """``con``: surfaces ``surf1``/``surf2`` joined along curv2 ``curve1``/``curve2``.

    Indices are 0-based into ``doc.surfaces`` and ``doc.curves2d``.
    """

    surf1: int
    q0_1: float
    q1_1: float
    curve1: int
    surf2: int
    q0_2: float
    q1_2: float
    curve2: int
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("con", self.surf1, _f(self.q0_1), _f(self.q1_1), self.curve1,
                self.surf2, _f(self.q0_2), _f(self.q1_2), self.curve2)


# --------------------------------------------------------------------------- body


@dataclass(eq=False, slots=True)
class Parm:
    direction: str
    values: np.ndarray
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("parm", self.direction, _values_key(self.values))


@dataclass(frozen=True, slots=True)
class Piece:
    """One piece of a loop: curv2 ``curve`` (0-based) from parameter u0 to u1."""

    u0: float
    u1: float
    curve: int


@dataclass(eq=False, slots=True)
class Loop:
    """``trim``, ``hole`` or ``scrv``: a sequence of curv2 pieces."""

    kind: str
    pieces: list[Piece]
    location: Location = NOWHERE

    def key(self) -> tuple:
        return (self.kind, tuple((_f(p.u0), _f(p.u1), p.curve) for p in self.pieces))


@dataclass(eq=False, slots=True)
class SpecialPoints:
    """``sp``: 0-based ``vp`` references."""

    refs: np.ndarray
    location: Location = NOWHERE

    def key(self) -> tuple:
        return ("sp", tuple(int(i) for i in self.refs))


BodyItem = Union[Parm, Loop, SpecialPoints, Comment, Raw]


@dataclass(eq=False)
class Element:
    """Base of the free-form elements ``curv``, ``curv2`` and ``surf``."""

    attrs: FreeformAttrs
    cv: np.ndarray
    body: list = field(default_factory=list)
    state: State = DEFAULT_STATE
    location: Location = NOWHERE
    closed: bool = True
    doc: Document | None = field(default=None, repr=False)
    raw: str | None = None
    """The statement's text when it could not be read (lenient mode): the element keeps
    its number for ``con`` and trims, is written back as it was, and is not evaluated."""

    keyword: ClassVar[str] = ""
    parm_directions: ClassVar[tuple[str, ...]] = ("u",)

    # -- body access ------------------------------------------------------------
    def parm(self, direction: str = "u") -> np.ndarray | None:
        """The parameter vector of a direction (the last ``parm`` of it wins)."""
        found = None
        for item in self.body:
            if isinstance(item, Parm) and item.direction == direction:
                found = item.values
        return found

    @property
    def loops(self) -> list[Loop]:
        return [b for b in self.body if isinstance(b, Loop)]

    @property
    def trims(self) -> list[Loop]:
        return [b for b in self.body if isinstance(b, Loop) and b.kind == "trim"]

    @property
    def holes(self) -> list[Loop]:
        return [b for b in self.body if isinstance(b, Loop) and b.kind == "hole"]

    @property
    def special_curves(self) -> list[Loop]:
        return [b for b in self.body if isinstance(b, Loop) and b.kind == "scrv"]

    @property
    def special_points(self) -> np.ndarray:
        refs = [b.refs for b in self.body if isinstance(b, SpecialPoints)]
        return np.concatenate(refs) if refs else np.zeros(0, dtype=np.int64)

    @property
    def rational(self) -> bool:
        return self.attrs.rational

    @property
    def cstype(self) -> str | None:
        return self.attrs.cstype

    @property
    def degree(self) -> tuple[int, ...] | None:
        return self.attrs.degree

    def direction(self, which: str = "u") -> Direction:
        """The :class:`wfbridge.freeform.Direction` of one parameter direction."""
        from .freeform import Direction

        if self.raw is not None:
            from .diagnostics import Code, Diagnostic, FreeformError, Severity

            d = Diagnostic(Code.BAD_ARGUMENT, Severity.ERROR,
                           f"{self.keyword} could not be read: {self.raw}", self.location)
            raise FreeformError(str(d), d)
        a = self.attrs
        k = 0 if which == "u" else 1
        cardinal = a.cstype == "cardinal"  # always cubic: deg may be absent or anything
        if a.cstype is None or (not cardinal and (a.degree is None or len(a.degree) <= k)):
            from .diagnostics import Code, Diagnostic, FreeformError, Severity

            code = Code.MISSING_CSTYPE if a.cstype is None else Code.MISSING_DEGREE
            d = Diagnostic(code, Severity.ERROR,
                           f"{self.keyword} has no {'cstype' if a.cstype is None else 'deg'}",
                           self.location)
            raise FreeformError(str(d), d)
        degree = 3 if cardinal else int(a.degree[k])  # type: ignore[index]
        bmat = a.bmat_u if which == "u" else a.bmat_v
        step = None
        if a.step is not None and len(a.step) > k:
            step = a.step[k]
        parm = self.parm(which)
        return Direction(
            a.cstype, degree,
            np.zeros(0) if parm is None else np.asarray(parm, dtype=np.float64),
            None if bmat is None else _square(bmat),
            None if step is None else step,
        )

    def key(self) -> tuple:
        return (
            self.keyword, self.attrs, self.state, self._geometry_key(),
            tuple(b.key() for b in self.body), self.closed, self.raw,
        )

    def _geometry_key(self) -> tuple:  # pragma: no cover - overridden
        raise NotImplementedError


def _square(values: Sequence[float]) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    n = int(round(np.sqrt(arr.size)))
    if n * n != arr.size:
        return arr.reshape(1, -1)  # wrong size: the checks report BMAT_SIZE
    return arr.reshape(n, n)


@dataclass(eq=False)
class Curve(Element):
    """``curv u0 u1 v1 v2 ...``: a space curve; ``cv`` are 0-based ``v`` indices."""

    range: tuple[float, float] = (0.0, 1.0)
    keyword = "curv"

    def _geometry_key(self) -> tuple:
        return (_f(self.range[0]), _f(self.range[1]), tuple(int(i) for i in self.cv))

    def geometry(self) -> FreeformCurve:
        """The evaluable curve (control points taken from the document)."""
        from .freeform import FreeformCurve

        doc = _need_doc(self)
        pts = doc.v[self.cv, :3]
        w = doc.v[self.cv, 3] if self.rational else None
        return FreeformCurve(self.direction("u"), pts, w, self.range)

    def evaluate(self, u) -> np.ndarray:
        return self.geometry().evaluate(u)

    def to_nurbs(self, restrict: bool = False):
        return self.geometry().to_nurbs(restrict=restrict)


@dataclass(eq=False)
class Curve2D(Element):
    """``curv2 vp1 vp2 ...``: a curve in a surface's parameter space (``vp`` indices)."""

    keyword = "curv2"

    def _geometry_key(self) -> tuple:
        return tuple(int(i) for i in self.cv)

    @property
    def range(self) -> tuple[float, float]:
        """The whole parameter range of the curve (curv2 has no range of its own)."""
        d = self.direction("u")
        return d.valid_range()

    def geometry(self) -> FreeformCurve:
        from .freeform import FreeformCurve

        doc = _need_doc(self)
        pts = doc.vp[self.cv, :2]
        w = doc.vp[self.cv, 2] if self.rational else None
        d = self.direction("u")
        return FreeformCurve(d, pts, w, d.valid_range())

    def evaluate(self, u) -> np.ndarray:
        return self.geometry().evaluate(u)

    def to_nurbs(self, restrict: bool = False):
        return self.geometry().to_nurbs(restrict=restrict)


@dataclass(eq=False)
class Surface(Element):
    """``surf s0 s1 t0 t1 v/vt/vn ...``; ``cvt``/``cvn`` are None when not given."""

    range: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)
    cvt: np.ndarray | None = None
    cvn: np.ndarray | None = None
    keyword = "surf"
    parm_directions = ("u", "v")

    def _geometry_key(self) -> tuple:
        return (
            tuple(_f(x) for x in self.range),
            tuple(int(i) for i in self.cv),
            None if self.cvt is None else tuple(int(i) for i in self.cvt),
            None if self.cvn is None else tuple(int(i) for i in self.cvn),
        )

    def regions(self) -> list[tuple[Loop | None, list[Loop]]]:
        """Trimming regions: (outer trim loop or None for the range, [hole loops]).

        Holes before the first trim belong to the range boundary; each trim
        starts a region and owns the holes after it.
        """
        regions: list[tuple[Loop | None, list[Loop]]] = []
        current: tuple[Loop | None, list[Loop]] | None = None
        for loop in self.loops:
            if loop.kind == "trim":
                current = (loop, [])
                regions.append(current)
            elif loop.kind == "hole":
                if current is None:
                    current = (None, [])
                    regions.append(current)
                current[1].append(loop)
        if not regions:
            regions.append((None, []))
        return regions

    def grid_shape(self) -> tuple[int, int]:
        """(nu, nv): control points along u and v, from the u direction's rule."""
        nu = expected_points(self.direction("u"))
        n = len(self.cv)
        if nu <= 0 or n % nu:
            from .diagnostics import Code, Diagnostic, FreeformError, Severity

            d = Diagnostic(Code.COUNT_MISMATCH, Severity.ERROR,
                           f"surf has {n} control points, not a multiple of the {nu} "
                           "its u direction needs", self.location)
            raise FreeformError(str(d), d)
        return nu, n // nu

    def geometry(self) -> FreeformSurface:
        from .freeform import FreeformSurface

        doc = _need_doc(self)
        nu, nv = self.grid_shape()

        def grid(arr: np.ndarray, idx: np.ndarray, cols: slice) -> np.ndarray:
            return arr[idx][:, cols].reshape(nv, nu, -1).transpose(1, 0, 2).copy()

        pts = grid(doc.v, self.cv, slice(0, 3))
        w = grid(doc.v, self.cv, slice(3, 4))[:, :, 0] if self.rational else None
        tex = None if self.cvt is None else grid(doc.vt, self.cvt, slice(0, 3))
        nrm = None if self.cvn is None else grid(doc.vn, self.cvn, slice(0, 3))
        return FreeformSurface(self.direction("u"), self.direction("v"), pts, w, self.range,
                               texcoords=tex, normals=nrm)

    def evaluate(self, u, v) -> np.ndarray:
        return self.geometry().evaluate(u, v)

    def to_nurbs(self, restrict: bool = False):
        return self.geometry().to_nurbs(restrict=restrict)


def expected_points(d: Direction) -> int:
    """Control points one direction needs for its parm count (docs/reference.md section 5);
    -1 when it cannot be known (a bmatrix without step)."""
    n = d.expected_points()
    return -1 if n is None else n


def _need_doc(el: Element) -> Document:
    if el.doc is None:
        from .diagnostics import WfbridgeError

        raise WfbridgeError(f"{el.keyword} is not part of a document")
    return el.doc


Item = Union[
    Comment, Raw, Attribute, VertexBlock, PolygonBlock, Call, Csh, Legacy, Connect, Element
]


def _f(x: float) -> float | str:
    x = float(x)
    return "nan" if x != x else x


def _values_key(values) -> tuple:
    if isinstance(values, np.ndarray):
        return tuple(_f(x) for x in values.tolist())
    return tuple(_f(x) if isinstance(x, float) else x for x in values)


# --------------------------------------------------------------------------- polygons


@dataclass(eq=False)
class PolygonData:
    """Polygon elements of one kind, as flat arrays.

    Attributes:
        corners: (N, 3) int64, per corner the 0-based v, vt, vn index, -1 when absent
            (lines use v, vt; points use v).
        offsets: (n + 1,) int64; element k has corners offsets[k]:offsets[k + 1].
        state: (n,) int32 index into ``Document.states``.
        line: (n,) int64, the element's first physical line (0 when built in code).
    """

    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    line: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def sizes(self) -> np.ndarray:
        return np.diff(self.offsets)

    def element(self, k: int) -> np.ndarray:
        """(m, 3) corners of element k."""
        return self.corners[self.offsets[k]:self.offsets[k + 1]]

    def __iter__(self) -> Iterator[np.ndarray]:
        for k in range(len(self)):
            yield self.element(k)

    def extend(self, corners: np.ndarray, sizes: np.ndarray, state: np.ndarray,
               line: np.ndarray) -> tuple[int, int]:
        start = len(self)
        corners = np.asarray(corners, dtype=np.int64).reshape(-1, 3)
        sizes = np.asarray(sizes, dtype=np.int64)
        self.corners = np.concatenate([self.corners, corners])
        self.offsets = np.concatenate([self.offsets, self.offsets[-1] + np.cumsum(sizes)])
        self.state = np.concatenate([self.state, np.asarray(state, dtype=np.int32)])
        self.line = np.concatenate([self.line, np.asarray(line, dtype=np.int64)])
        return start, len(self)

    def equals(self, other: PolygonData, lines: bool = False) -> bool:
        return (
            np.array_equal(self.corners, other.corners)
            and np.array_equal(self.offsets, other.offsets)
            and (not lines or np.array_equal(self.line, other.line))
        )


# --------------------------------------------------------------------------- document


_VDIM = {"v": 4, "vt": 3, "vn": 3, "vp": 3}
_VDEFAULT = {
    "v": (np.nan, np.nan, np.nan, 1.0),
    "vt": (np.nan, 0.0, 0.0),
    "vn": (np.nan, np.nan, np.nan),
    "vp": (np.nan, 0.0, 1.0),
}


class Document:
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
        faces, lines, points: :class:`PolygonData`.
        states: the distinct :class:`State` values, indexed by ``PolygonData.state``.
        items: every statement in file order.
        path: the file read, if any.
    """

    def __init__(self, path: str | None = None):
        self.path = path
        self.report = Report()
        self.items: list = []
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
        self.faces = PolygonData()
        self.lines = PolygonData()
        self.points = PolygonData()
        self.states: list[State] = [DEFAULT_STATE]
        self._state_index: dict[State, int] = {DEFAULT_STATE: 0}
        # builder state
        self._state = DEFAULT_STATE
        self._attrs = FreeformAttrs()

    # -- traversal ----------------------------------------------------------------
    def iter_items(self, into_calls: bool = True) -> Iterator:
        """Every item in file order, descending into ``call`` contents."""
        stack = [iter(self.items)]
        while stack:
            try:
                item = next(stack[-1])
            except StopIteration:
                stack.pop()
                continue
            yield item
            if into_calls and isinstance(item, Call):
                stack.append(iter(item.items))

    def _elements(self, cls: type) -> list:
        return [i for i in self.iter_items() if type(i) is cls]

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
    def connections(self) -> list[Connect]:
        return self._elements(Connect)

    @property
    def legacy(self) -> list[Legacy]:
        return self._elements(Legacy)

    @property
    def raw(self) -> list[Raw]:
        out = []
        for item in self.iter_items():
            if isinstance(item, Raw):
                out.append(item)
            elif isinstance(item, Element):
                out.extend(b for b in item.body if isinstance(b, Raw))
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

    def intern_state(self, state: State) -> int:
        idx = self._state_index.get(state)
        if idx is None:
            idx = len(self.states)
            self.states.append(state)
            self._state_index[state] = idx
        return idx

    # -- summary ------------------------------------------------------------------
    def counts(self) -> dict[str, int]:
        """Statement counts by kind (vertex kinds count rows, polygons count elements)."""
        out: dict[str, int] = {}

        def bump(k: str, n: int = 1) -> None:
            out[k] = out.get(k, 0) + n

        for item in self.iter_items():
            if isinstance(item, (VertexBlock, PolygonBlock)):
                bump(item.kind, item.stop - item.start)
            elif isinstance(item, Element):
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
            elif isinstance(item, Raw):
                bump("raw")
            elif isinstance(item, Legacy):
                bump(item.keyword)
            elif isinstance(item, Connect):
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
        """The document as canonical OBJ 3.0 text (see :func:`wfbridge.writer.dumps`)."""
        from .writer import dumps

        return dumps(self, **options)

    def __repr__(self) -> str:
        c = self.counts()
        parts = ", ".join(f"{k}={n}" for k, n in sorted(c.items()))
        return f"<Document {self.path or ''} {parts}>"

    # -- building in code ---------------------------------------------------------
    @property
    def current_state(self) -> State:
        return self._state

    @property
    def current_attrs(self) -> FreeformAttrs:
        return self._attrs

    def append(self, item) -> None:
        """Append an item as the reader would (elements get their document set)."""
        if isinstance(item, Element):
            item.doc = self
        self.items.append(item)

    def comment(self, text: str) -> None:
        self.append(Comment(text if text.startswith(" ") or not text else " " + text))

    def set(self, keyword: str, *values) -> None:
        """Append an attribute statement and apply it to the builder state.

        ``doc.set("g", "part", "all")``, ``doc.set("usemtl", "red")``,
        ``doc.set("cstype", "rat", "bspline")``, ``doc.set("deg", 3, 3)``.
        """
        from .reader import apply_attribute

        attr = Attribute(keyword, _tokens(keyword, values))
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
        setattr(self, kind, np.concatenate([getattr(self, kind), full]))
        setattr(self, kind + "_arity", np.concatenate([getattr(self, kind + "_arity"), arity]))
        if kind == "v":
            self.v_color = np.concatenate([self.v_color, color])
        stop = start + len(full)
        last = self.items[-1] if self.items else None
        if isinstance(last, VertexBlock) and last.kind == kind and last.stop == start:
            last.stop = stop
        else:
            self.append(VertexBlock(kind, start, stop))
        return start, stop

    def _add_polygons(self, kind: str, corners: list[np.ndarray]) -> tuple[int, int]:
        target = self.points if kind == "p" else self.lines if kind == "l" else self.faces
        sizes = [len(c) for c in corners]
        flat = np.concatenate(corners) if corners else np.zeros((0, 3), dtype=np.int64)
        sid = self.intern_state(self._state)
        start, stop = target.extend(flat, np.array(sizes), np.full(len(sizes), sid),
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
        rows = [self._corners(v[k], None if vt is None else vt[k], None if vn is None else vn[k])
                for k in range(len(v))]
        return self._add_polygons("f", rows)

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

    def _add_element(self, el: Element, parms: dict[str, Sequence[float]]) -> Element:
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
                    surf2: int, q0_2: float, q1_2: float, curve2: int) -> Connect:
        c = Connect(surf1, q0_1, q1_1, curve1, surf2, q0_2, q1_2, curve2)
        self.append(c)
        return c


_NAME_LISTS = ("g", "mtllib", "maplib")


def _tokens(keyword: str, values: tuple) -> tuple:
    """Attribute values as the tokens they are written as (names split at white space).

    A name in a list (``g``, ``mtllib``, ``maplib``) cannot hold white space in OBJ,
    and no value may hold ``#`` or a line break: those raise ValueError.
    """
    out: list = []
    for v in values:
        if isinstance(v, bool):  # bevel/c_interp/d_interp take on|off
            out.append("on" if v else "off")
        elif isinstance(v, str):
            if "#" in v or "\n" in v or "\r" in v or v.endswith("\\"):
                raise ValueError(f"{keyword}: {v!r} cannot be written in OBJ ('#', line "
                                 "breaks and a final '\\' are not allowed)")
            parts = v.split()
            if len(parts) != 1 and keyword in _NAME_LISTS:
                raise ValueError(f"{keyword}: the name {v!r} cannot hold white space in OBJ")
            out.extend(parts)
        else:
            out.append(v)
    return tuple(out)


def _keys(items: list, comments: bool) -> list:
    out = []
    for i in items:
        if isinstance(i, Comment) and not comments:
            continue
        if isinstance(i, Element) and not comments:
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


def copy_state(state: State, **changes) -> State:
    return replace(state, **changes)
