"""Free-form elements (``curv``, ``curv2``, ``surf``) and their body statements."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..diagnostics import NOWHERE, Code, FreeformError, Location, WfbridgeError, make_error
from ..freeform import Direction, FreeformCurve, FreeformSurface
from .items import Comment, RawStatement, _f, _values_key
from .state import DEFAULT_STATE, FreeformAttrs, State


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


BodyItem = Parm | Loop | SpecialPoints | Comment | RawStatement


@dataclass(eq=False)
class FreeformElement:
    """Base of the free-form elements ``curv``, ``curv2`` and ``surf`` (the polygon
    elements f/l/p are rows of :class:`PolygonData`)."""

    attrs: FreeformAttrs
    cv: np.ndarray
    body: list = field(default_factory=list)
    state: State = DEFAULT_STATE
    location: Location = NOWHERE
    closed: bool = True
    doc: Any = field(default=None, repr=False)  # the Document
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
        if self.raw is not None:
            raise make_error(Code.BAD_ARGUMENT, f"{self.keyword} could not be read: {self.raw}",
                             self.location, cls=FreeformError)
        a = self.attrs
        k = 0 if which == "u" else 1
        cardinal = a.cstype == "cardinal"  # always cubic: deg may be absent or anything
        if a.cstype is None:
            raise make_error(Code.MISSING_CSTYPE, f"{self.keyword} has no cstype",
                             self.location, cls=FreeformError)
        if cardinal:
            degree = 3
        elif a.degree is None or len(a.degree) <= k:
            raise make_error(Code.MISSING_DEGREE, f"{self.keyword} has no deg", self.location,
                             cls=FreeformError)
        else:
            degree = int(a.degree[k])
        bmat = a.bmat_u if which == "u" else a.bmat_v
        step = None
        if a.step is not None and len(a.step) > k:
            step = a.step[k]
        parm = self.parm(which)
        return Direction(
            a.cstype, degree,
            np.zeros(0) if parm is None else np.asarray(parm, dtype=np.float64),
            None if bmat is None else _square(bmat),
            # Direction.step is annotated int, but a file may give a float step, which
            # the checks report (STEP_INVALID); freeform owns that annotation
            None if step is None else step,  # type: ignore[arg-type]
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
class Curve(FreeformElement):
    """``curv u0 u1 v1 v2 ...``: a space curve; ``cv`` are 0-based ``v`` indices."""

    range: tuple[float, float] = (0.0, 1.0)
    keyword = "curv"

    def _geometry_key(self) -> tuple:
        return (_f(self.range[0]), _f(self.range[1]), tuple(int(i) for i in self.cv))

    def geometry(self) -> FreeformCurve:
        """The evaluable curve (control points taken from the document)."""
        doc = _need_doc(self)
        pts = doc.v[self.cv, :3]
        w = doc.v[self.cv, 3] if self.rational else None
        return FreeformCurve(self.direction("u"), pts, w, self.range)

    def evaluate(self, u) -> np.ndarray:
        return self.geometry().evaluate(u)

    def to_nurbs(self, restrict: bool = False):
        return self.geometry().to_nurbs(restrict=restrict)


@dataclass(eq=False)
class Curve2D(FreeformElement):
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
class Surface(FreeformElement):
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
            raise make_error(Code.COUNT_MISMATCH, f"surf has {n} control points, not a "
                             f"multiple of the {nu} its u direction needs", self.location,
                             cls=FreeformError)
        return nu, n // nu

    def geometry(self) -> FreeformSurface:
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


def _need_doc(el: FreeformElement) -> Any:
    if el.doc is None:
        raise make_error(Code.BAD_ARGUMENT, f"{el.keyword} is not part of a document",
                         el.location, cls=WfbridgeError)
    return el.doc


Element = FreeformElement  # the name it had before (kept for existing imports)
