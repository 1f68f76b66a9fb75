"""The state one :func:`~wfbridge.converters.cadexport.brep.build` shares between its phases, and
the conversions cached across them (curv2 and surf to OCCT geometry)."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, FreeformError, Location, Report
from wfbridge.gcpause import paused as gc_paused
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import Tolerance

from .kernel import at, curve2d_to_occ, is_kernel_error, kernel_call, plain, surface_to_occ
from .reparam import refine_surface
from .results import FaceRecord, Part

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document, State

__all__ = ["BuildContext", "LoopError", "SurfaceGeom", "TrimPiece"]


class LoopError(Exception):
    """A loop that cannot become a wire; the message says why.

    Attributes:
        location: the loop's statement, once known.
    """

    location: Location | None = None


def without_gc(fn: Callable) -> Callable:
    """Run ``fn`` with the cyclic garbage collector paused (``wfbridge.gcpause``, as the
    reader does): a build keeps what it makes, and the collector's passes over its
    growing heap were 18 % of the B-rep build of 10,000 surfaces (12.6 s against 10.4 s
    paused)."""
    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        with gc_paused():
            return fn(*args, **kwargs)
    return run


@dataclass
class TrimPiece:
    """One validated piece, in traversal order a -> b (a > b: used in reverse)."""

    curve: int
    a: float
    b: float
    nc: Any
    uv: np.ndarray  # samples from a to b, (m, 2)


@dataclass
class SurfaceGeom:
    """A ``surf`` as OCCT geometry: its exact NURBS form, the Geom_BSplineSurface, the
    diagonal of its control points and its statement."""

    ns: Any
    geom: Any
    size: float
    location: Location
    #: the Bezier patches of ``ns`` (:func:`.compose.surface_patches`), made on first use
    patches: Any = None


def take_made(made: dict[Any, list[Any]], key: Any) -> Any:
    """One of the curves made ahead for ``key`` (it is the edge's own), or None."""
    got = made.get(key)
    return got.pop() if got else None


@dataclass
class PendingSurface:
    """A surface built but not finished: its faces wait for the batched check
    (:mod:`.pending`). ``built`` holds (face, region, checked, the counts of ``report``'s
    errors, fixes and warnings once the face was built); a surface cut at its
    discontinuities has its ``records`` made already; ``report`` is what the surface
    reported while it was built (it joins the real report when the surface is
    finished, so the report keeps the surfaces' order)."""

    index: int
    el: Any
    report: Report
    rec: SurfaceGeom | None = None
    part: int = 0
    built: list[tuple[Any, int, bool, tuple[int, int, int]]] = field(default_factory=list)
    records: list[FaceRecord] | None = None
    #: per face of ``built``: its BRepCheck problems ([] when valid), or the kernel
    #: exception the check raised (raised again when the surface is finished)
    problems: list[Any] = field(default_factory=list)


@dataclass
class BuildContext:
    """What the phases share: the input, the options, the results so far and caches."""

    doc: Document
    report: Report
    polygons: bool
    sew_tolerance: float | None
    tol: Tolerance
    limits: Limits = DEFAULT_LIMITS
    parts: list[Part] = field(default_factory=list)
    faces: list[FaceRecord] = field(default_factory=list)
    #: extra split parameters per (surface, curv2): con end points
    con_splits: dict[tuple[int, int], list[float]] = field(default_factory=dict)
    _part_index: dict[tuple[Any, ...], int] = field(default_factory=dict)
    _c2d: dict[int, tuple[Any, Any]] = field(default_factory=dict)
    _c2d_failed: dict[int, str] = field(default_factory=dict)
    _surf: dict[int, SurfaceGeom | None] = field(default_factory=dict)
    _ns: dict[int, Any] = field(default_factory=dict)
    #: surfaces built whose faces wait for the batched check (:mod:`.pending`)
    pending: list[PendingSurface] = field(default_factory=list)
    #: surfaces cut at their discontinuities into several faces (sewn together)
    split: set[int] = field(default_factory=set)
    #: what :func:`.batch.prepare_curves3d` computed ahead, all the surfaces at once:
    #: (surface, id(loop)) -> (pieces, warnings); (curv2, lo, hi) -> p-curve NURBS;
    #: (id(patches), id(p-curve), lo, hi) -> exact 3D curve or None; surface -> patches
    split_cache: dict[tuple[int, int], tuple[list[Any], list[str]]] = field(
        default_factory=dict)
    normal_cache: dict[tuple[int, float, float], Any] = field(default_factory=dict)
    exact_cache: dict[tuple[int, int, float, float], Any] = field(default_factory=dict)
    patches_cache: dict[int, Any] = field(default_factory=dict)
    #: OCCT curves made ahead in one stream (:mod:`.streams`), one for each edge that will
    #: take one (:func:`take_made`): exact 3D curves by exact_cache key, p-curves by
    #: normal_cache key
    curves3d_made: dict[tuple[int, int, float, float], list[Any]] = field(
        default_factory=dict)
    pcurves_made: dict[tuple[int, float, float], list[Any]] = field(default_factory=dict)
    #: surface -> its Geom_BSplineSurface, made ahead in one stream (taken once)
    surfaces_made: dict[int, Any] = field(default_factory=dict)
    #: surface -> whether it has discontinuities (``jumps.surface_jumps``)
    jumps_cache: dict[int, bool] = field(default_factory=dict)
    #: curv2 -> its C0 knots (``reparam.corner_params(every_c0=True)``), where trims split
    corner_cache: dict[int, list[float]] = field(default_factory=dict)
    #: (curv2, u0, u1) -> (u, v) at u0 and u1 of a loop piece as written, (2, 2), evaluated
    #: with the piece's samples (``loops._compute_pieces``), for ``seam._ends``
    ends_cache: dict[tuple[int, float, float], np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.path = self.doc.path or "<string>"
        pts = self.doc.v[:, :3] if len(self.doc.v) else np.zeros((0, 3))
        finite = pts[np.all(np.isfinite(pts), axis=1)]
        self.model_size = float(np.linalg.norm(np.ptp(finite, axis=0))) if len(finite) else 1.0
        base = os.path.splitext(os.path.basename(self.doc.path))[0] if self.doc.path else ""
        self.name = base or "wfbridge"
        # the build does not change the document: its curv2 and surf lists, once
        self.curves2d = self.doc.curves2d
        self.surfaces = self.doc.surfaces

    # -- helpers ---------------------------------------------------------------------
    def guard(self, what: str, location: Location, code: Code, fn: Callable[..., Any],
              *args: Any) -> None:
        """Run one element's conversion; an OCCT exception the finer handlers did not
        expect becomes an error diagnostic naming the element, and the file goes on."""
        try:
            fn(self, *args)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            self.report.error(code, f"{what}: {type(exc).__name__}: {exc}; skipped", location)

    def loc(self, line: int) -> Location:
        return Location(self.path, int(line), 0)

    def sew_tolerance_or(self, floor: float = 0.0) -> float:
        """The sewing tolerance: the one given, else ``max(floor, merge * model size)``."""
        if self.sew_tolerance is not None:
            return float(self.sew_tolerance)
        return max(floor, self.tol.merge * max(1.0, self.model_size))

    def part_for(self, state: State) -> int:
        key = (state.object, tuple(state.groups))
        idx = self._part_index.get(key)
        if idx is None:
            groups = tuple(state.groups) or ("default",)
            idx = len(self.parts)
            self.parts.append(Part(" ".join(groups), state.object, groups))
            self._part_index[key] = idx
        return idx

    def polygon_part_for(self, state: State) -> int:
        """The part of the polygon faces of ``state``'s object (the whole file without
        ``o``), named by the object, else ``polygons`` (not the file's name: a part named
        as the root is taken for an extra root by ``cadquery.Assembly.importStep`` and
        dropped); its groups are every group seen."""
        key = ("\0polygons", state.object)
        idx = self._part_index.get(key)
        if idx is None:
            name = state.object if state.object is not None else "polygons"
            idx = len(self.parts)
            self.parts.append(Part(name, state.object, ()))
            self._part_index[key] = idx
        part = self.parts[idx]
        new = tuple(g for g in state.groups if g not in part.groups)
        if new:
            part.groups = part.groups + new
        return idx

    def register_con_splits(self, c: Any) -> None:
        for s, q0, q1, cv in ((c.surf1, c.q0_1, c.q1_1, c.curve1),
                              (c.surf2, c.q0_2, c.q1_2, c.curve2)):
            self.con_splits.setdefault((s, cv), []).extend([float(q0), float(q1)])

    # -- cached conversions ------------------------------------------------------------
    def curve2d(self, index: int) -> tuple[Any, Any]:
        """(NurbsCurve, Geom2d_BSplineCurve) of curv2 ``index``; raises LoopError."""
        if index in self._c2d:
            return self._c2d[index]
        if index in self._c2d_failed:
            raise LoopError(self._c2d_failed[index])
        curves2d = self.curves2d
        if not 0 <= index < len(curves2d):
            msg = f"curv2 {index + 1} does not exist ({len(curves2d)} curv2 in the file)"
            self._c2d_failed[index] = msg
            raise LoopError(msg)
        el = curves2d[index]
        what = f"curv2 {index + 1}"
        try:
            nc = el.to_nurbs()
            geom = kernel_call(f"{what}: Geom2d_BSplineCurve", at(el.location, what),
                               curve2d_to_occ, nc, self.tol, code=Code.BREP_CURVE_FAILED)
        except (FreeformError, ConversionError) as exc:
            msg = f"{what} cannot be converted: {plain(exc)}"
            self._c2d_failed[index] = msg
            raise LoopError(msg) from exc
        self._c2d[index] = (nc, geom)
        return nc, geom

    def curve2d_special_params(self, index: int) -> list[float]:
        refs = self.curves2d[index].special_points
        if not len(refs):
            return []
        vp = self.doc.vp
        return [float(vp[r, 0]) for r in refs if 0 <= r < len(vp)]

    def surface_nurbs(self, index: int) -> Any:
        """``surf`` ``index``'s exact NURBS form (``to_nurbs()``, once per build); raises
        its FreeformError every time it is asked when it has none."""
        got = self._ns.get(index)
        if got is None:
            try:
                got = self.surfaces[index].to_nurbs()
            except FreeformError as exc:
                got = exc
            self._ns[index] = got
        if isinstance(got, FreeformError):
            raise got
        return got

    def surface_geom(self, index: int) -> SurfaceGeom | None:
        """The surface ``index`` as OCCT geometry, or None (with an error) when it
        cannot be converted or its range lies outside its parameters."""
        if index in self._surf:
            return self._surf[index]
        el = self.surfaces[index]
        what = f"surf {index + 1}"
        where = at(el.location, what)
        self._surf[index] = None
        try:
            ns = self.surface_nurbs(index)
            geom = self.surfaces_made.pop(index, None)      # made ahead (batch.py)
            if geom is None:
                geom = kernel_call(f"{what}: Geom_BSplineSurface", where, surface_to_occ,
                                   ns, self.tol)
            refine_surface(geom, self.limits.brep_surface_refine, self.tol)
        except (FreeformError, ConversionError) as exc:
            self.report.error(Code.BREP_SURFACE_FAILED,
                              f"{what} cannot become a B-spline surface: {plain(exc)}",
                              el.location)
            return None
        u_lo, u_hi, v_lo, v_hi = geom.Bounds()
        s0, s1, t0, t1 = ns.range
        eps = self.tol.brep_parameter * max(1.0, abs(u_hi - u_lo), abs(v_hi - v_lo))
        if not (u_lo - eps <= s0 < s1 <= u_hi + eps and v_lo - eps <= t0 < t1 <= v_hi + eps):
            self.report.error(
                Code.BREP_SURFACE_FAILED,
                f"{what}: range {s0:g} {s1:g} {t0:g} {t1:g} is empty or outside the surface's "
                f"parameters {u_lo:g}..{u_hi:g}, {v_lo:g}..{v_hi:g}", el.location)
            return None
        poles = np.asarray(ns.poles).reshape(-1, 3)
        size = float(np.linalg.norm(np.ptp(poles, axis=0))) if len(poles) else 1.0
        rec = SurfaceGeom(ns, geom, max(size, self.tol.brep_tiny), where,
                          self.patches_cache.get(index))
        self._surf[index] = rec
        return rec
