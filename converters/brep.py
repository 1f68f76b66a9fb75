"""OBJ 3.0 elements to an exact OCCT B-rep (``pip install 'wfbridge[cad]'``).

One pass, :func:`build`, takes a :class:`wfbridge.model.Document` and a report
and returns a :class:`BrepModel`: named parts (one per ``o`` object and ``g``
group set) holding OCCT shapes, and a record of every free-form face.

What maps to what (``docs/step.md`` has the full table):

* ``surf`` -> ``Geom_BSplineSurface`` (rational when weighted) from the exact
  NURBS form (``surface.to_nurbs()``), in the ORIGINAL global parameters;
  one face per trimming region (``surface.regions()``), bounded by the element
  range when the region has no ``trim``.
* loop piece ``u0 u1 curv2`` -> an edge whose p-curve is the exact
  ``Geom2d_BSplineCurve`` of that curv2 restricted to [min, max] (the edge is
  REVERSED when u0 > u1); 3D curves from the p-curves
  (``BRepLib.BuildCurves3d_s``); loops re-oriented when needed (outer CCW,
  holes CW in (u, v)); every face checked with ``BRepCheck_Analyzer``.
* ``scrv`` -> INTERNAL edges of the face, ``sp`` -> INTERNAL vertices; special
  points of a curv2 (1D ``vp``) split the trim edges that use it.
* ``curv`` -> B-spline edges (a wire when ``sp`` splits it).
* ``mg`` merging groups and ``con`` pairs -> ``BRepBuilderAPI_Sewing`` with
  the merge resolution as tolerance; closed shells -> solids.
* polygons: ``f`` -> planar faces sewn per part (non-planar ones triangulated),
  ``l`` -> polyline wires, ``p`` -> vertices.

Nothing here changes OCCT global state. OCCT exceptions are wrapped into
:class:`wfbridge.diagnostics.ConversionError` naming the element and its line;
every problem of one element becomes a diagnostic and the rest of the file
still converts.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.diagnostics import (
    NOWHERE,
    Code,
    ConversionError,
    Diagnostic,
    FreeformError,
    Location,
    Report,
    Severity,
    require,
)
from wfbridge.tolerance import DEFAULT, Tolerance

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document, Loop, Surface
    from wfbridge.nurbs import NurbsCurve, NurbsSurface

__all__ = [
    "BrepModel",
    "FaceRecord",
    "Part",
    "build",
    "check_shape",
    "curve2d_to_occ",
    "curve_to_occ",
    "is_kernel_error",
    "kernel_call",
    "occ",
    "surface_to_occ",
]


# --------------------------------------------------------------------------- kernel access


@functools.cache
def occ() -> SimpleNamespace:
    """The OCP classes this module uses, imported on first use.

    Raises:
        MissingExtraError: OCP is not installed (names ``pip install 'wfbridge[cad]'``).
    """
    require("OCP", "cad")
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepBuilderAPI import (
        BRepBuilderAPI_MakeEdge,
        BRepBuilderAPI_MakeFace,
        BRepBuilderAPI_MakePolygon,
        BRepBuilderAPI_MakeSolid,
        BRepBuilderAPI_Sewing,
    )
    from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_Status
    from OCP.BRepLib import BRepLib
    from OCP.BRepTools import BRepTools
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.Geom import Geom_BSplineCurve, Geom_BSplineSurface
    from OCP.Geom2d import Geom2d_BSplineCurve
    from OCP.GeomAbs import GeomAbs_C1
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Pnt2d
    from OCP.ShapeFix import ShapeFix_Shape
    from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
    from OCP.TopAbs import (
        TopAbs_EDGE,
        TopAbs_FACE,
        TopAbs_FORWARD,
        TopAbs_IN,
        TopAbs_INTERNAL,
        TopAbs_ON,
        TopAbs_REVERSED,
        TopAbs_SHELL,
        TopAbs_SOLID,
        TopAbs_VERTEX,
        TopAbs_WIRE,
    )
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import (
        TopoDS,
        TopoDS_Compound,
        TopoDS_Edge,
        TopoDS_Face,
        TopoDS_Shape,
        TopoDS_Vertex,
        TopoDS_Wire,
    )

    return SimpleNamespace(**{k: v for k, v in locals().items() if not k.startswith("_")})


def is_kernel_error(exc: BaseException) -> bool:
    """True for exceptions raised by OCCT through OCP (``Standard_Failure`` and kin).

    OCP maps each OCCT exception class to its own Python class (for example
    ``Standard_ConstructionError`` is not a Python subclass of ``Standard_Failure``),
    so the test is on the defining module.
    """
    return type(exc).__module__.startswith("OCP")


def kernel_call(what: str, location: Location, fn: Callable[..., Any], *args,
                code: Code = Code.BREP_SURFACE_FAILED) -> Any:
    """Call an OCCT function; an OCCT exception becomes a ConversionError with context.

    Args:
        what: the element and operation, e.g. ``"surf 3: Geom_BSplineSurface"``.
        location: where the element is in the file.
        fn: the callable.
        code: the diagnostic code of a failure.

    Raises:
        ConversionError: OCCT raised; the message names ``what``, the OCCT
            exception class and its message, and the location.
    """
    try:
        return fn(*args)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        raise _conversion_error(code, f"{what}: {type(exc).__name__}: {exc}", location) from exc


def _conversion_error(code: Code, message: str, location: Location) -> ConversionError:
    d = Diagnostic(code, Severity.ERROR, message, location)
    return ConversionError(str(d), d)


# --------------------------------------------------------------------------- geometry


def _array1(cls_name: str, convert, values: Iterable):
    """A 1-based OCCT TColStd array of the given class from Python values."""
    values = [convert(x) for x in values]
    arr = getattr(occ(), cls_name)(1, len(values))
    for i, x in enumerate(values, 1):
        arr.SetValue(i, x)
    return arr


def _real_array(values: Iterable[float]):
    return _array1("TColStd_Array1OfReal", float, values)


def _int_array(values: Iterable[int]):
    return _array1("TColStd_Array1OfInteger", int, values)


def _clamp_multiplicities(mults: np.ndarray, degree: int) -> np.ndarray:
    """OCCT wants end multiplicities <= degree + 1; OBJ allows no more either."""
    return np.minimum(mults, degree + 1)


def surface_to_occ(ns: NurbsSurface, tol: Tolerance = DEFAULT):
    """``Geom_BSplineSurface`` of an exact NURBS form, in its own parameters.

    Raises:
        Standard_Failure (OCP): OCCT refuses the data (e.g. non-positive weights).
            Use :func:`kernel_call` to turn it into a ConversionError.
    """
    k = occ()
    poles = np.asarray(ns.poles, dtype=np.float64)
    nu, nv = poles.shape[:2]
    arr = k.TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            x, y, z = poles[i, j, :3]
            arr.SetValue(i + 1, j + 1, k.gp_Pnt(float(x), float(y), float(z)))
    ku, mu = ns.multiplicities_u(tol.knot)
    kv, mv = ns.multiplicities_v(tol.knot)
    args = (_real_array(ku), _real_array(kv), _int_array(mu), _int_array(mv),
            int(ns.degree_u), int(ns.degree_v))
    if ns.weights is None:
        return k.Geom_BSplineSurface(arr, *args)
    w = np.asarray(ns.weights, dtype=np.float64)
    warr = k.TColStd_Array2OfReal(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            warr.SetValue(i + 1, j + 1, float(w[i, j]))
    return k.Geom_BSplineSurface(arr, warr, *args)


def curve2d_to_occ(nc: NurbsCurve, tol: Tolerance = DEFAULT):
    """``Geom2d_BSplineCurve`` of an exact NURBS form of a curv2 (poles (n, 2))."""
    k = occ()
    poles = np.asarray(nc.poles, dtype=np.float64)
    arr = k.TColgp_Array1OfPnt2d(1, len(poles))
    for i, p in enumerate(poles, 1):
        arr.SetValue(i, k.gp_Pnt2d(float(p[0]), float(p[1])))
    kn, m = nc.multiplicities(tol.knot)
    if nc.weights is None:
        return k.Geom2d_BSplineCurve(arr, _real_array(kn), _int_array(m), int(nc.degree))
    return k.Geom2d_BSplineCurve(arr, _real_array(nc.weights), _real_array(kn),
                                 _int_array(m), int(nc.degree))


def curve_to_occ(nc: NurbsCurve, tol: Tolerance = DEFAULT):
    """``Geom_BSplineCurve`` of an exact NURBS form of a curv (poles (n, 3))."""
    k = occ()
    poles = np.asarray(nc.poles, dtype=np.float64)
    arr = k.TColgp_Array1OfPnt(1, len(poles))
    for i, p in enumerate(poles, 1):
        arr.SetValue(i, k.gp_Pnt(float(p[0]), float(p[1]), float(p[2])))
    kn, m = nc.multiplicities(tol.knot)
    if nc.weights is None:
        return k.Geom_BSplineCurve(arr, _real_array(kn), _int_array(m), int(nc.degree))
    return k.Geom_BSplineCurve(arr, _real_array(nc.weights), _real_array(kn),
                               _int_array(m), int(nc.degree))


# --------------------------------------------------------------------------- checks


def check_shape(shape) -> list[str]:
    """BRepCheck_Analyzer problems of a shape, as ``"FACE: BRepCheck_..."`` strings.

    Returns:
        An empty list when the shape is valid.
    """
    k = occ()
    an = k.BRepCheck_Analyzer(shape)
    if an.IsValid():
        return []
    out: list[str] = []
    no_error = k.BRepCheck_Status.BRepCheck_NoError
    for kind, label in ((k.TopAbs_FACE, "FACE"), (k.TopAbs_WIRE, "WIRE"),
                        (k.TopAbs_EDGE, "EDGE"), (k.TopAbs_VERTEX, "VERTEX")):
        ex = k.TopExp_Explorer(shape, kind)
        while ex.More():
            res = an.Result(ex.Current())
            if res is not None:
                for st in res.Status():
                    if st != no_error:
                        out.append(f"{label}: {st.name}")
                res.InitContextIterator()
                while res.MoreShapeInContext():
                    for st in res.StatusOnShape():
                        if st != no_error:
                            out.append(f"{label} in context: {st.name}")
                    res.NextShapeInContext()
            ex.Next()
    return sorted(set(out)) or ["invalid"]


# --------------------------------------------------------------------------- results


@dataclass
class FaceRecord:
    """One free-form face built from a ``surf`` trimming region.

    Attributes:
        face: the final TopoDS_Face (after sewing, the sewn one).
        surface: 0-based index into ``doc.surfaces``.
        region: 0-based index into ``surface.regions()``.
        location: the ``surf`` statement.
        tolerance: largest edge or vertex tolerance of the face.
        part: index into :attr:`BrepModel.parts`.
        material: the ``usemtl`` name in force, or None.
        special_curves, special_points: how many ``scrv`` edges and ``sp``
            vertices were embedded.
    """

    face: Any
    surface: int
    region: int
    location: Location
    tolerance: float
    part: int
    material: str | None
    special_curves: int = 0
    special_points: int = 0


@dataclass
class Part:
    """A named part: every element of one ``o`` object and ``g`` group set.

    Attributes:
        name: the group names joined by a space (``default`` when none).
        object: the ``o`` name or None.
        groups: the ``g`` names.
        shapes: top-level shapes (solids, shells, faces, wires, edges, vertices).
        materials: the material of each top-level shape (None when mixed or none).
        face_materials: (face, material) for faces inside shells and solids whose
            material differs within the shape (colours go on those sub-shapes).
    """

    name: str
    object: str | None
    groups: tuple[str, ...]
    shapes: list = field(default_factory=list)
    materials: list = field(default_factory=list)
    face_materials: list = field(default_factory=list)

    @property
    def label(self) -> str:
        return self.name if self.object is None else f"{self.object}/{self.name}"

    def add(self, shape, material: str | None) -> None:
        self.shapes.append(shape)
        self.materials.append(material)

    @property
    def material(self) -> str | None:
        """The one material of every shape in the part, else None."""
        mats = set(self.materials) | {m for _, m in self.face_materials}
        return mats.pop() if len(mats) == 1 else None

    def compound(self):
        k = occ()
        comp = k.TopoDS_Compound()
        b = k.BRep_Builder()
        b.MakeCompound(comp)
        for s in self.shapes:
            b.Add(comp, s)
        return comp


@dataclass
class BrepModel:
    """The B-rep of a document.

    Attributes:
        parts: named parts in file order of their first element.
        faces: every free-form face, in file order.
        report: the diagnostics of the conversion.
        name: the document's name (file stem, or ``"wfbridge"``).
    """

    parts: list[Part]
    faces: list[FaceRecord]
    report: Report
    name: str = "wfbridge"

    def compound(self):
        """Every shape of every part in one TopoDS_Compound."""
        k = occ()
        comp = k.TopoDS_Compound()
        b = k.BRep_Builder()
        b.MakeCompound(comp)
        for part in self.parts:
            for s in part.shapes:
                b.Add(comp, s)
        return comp

    def counts(self) -> dict[str, int]:
        """faces, shells, solids; edges and vertices of free curves, lines and points."""
        k = occ()
        out = {"faces": 0, "shells": 0, "solids": 0, "edges": 0, "vertices": 0}
        for part in self.parts:
            for s in part.shapes:
                t = s.ShapeType()
                out["faces"] += _count(s, k.TopAbs_FACE)
                out["shells"] += _count(s, k.TopAbs_SHELL)
                out["solids"] += _count(s, k.TopAbs_SOLID)
                if t in (k.TopAbs_EDGE, k.TopAbs_WIRE):
                    out["edges"] += _count(s, k.TopAbs_EDGE)
                elif t == k.TopAbs_VERTEX:
                    out["vertices"] += 1
        return out


def _count(shape, kind, avoid=None) -> int:
    k = occ()
    ex = k.TopExp_Explorer(shape, kind) if avoid is None else k.TopExp_Explorer(shape, kind, avoid)
    n = 0
    while ex.More():
        n += 1
        ex.Next()
    return n


def _explore(shape, kind, avoid=None) -> list:
    k = occ()
    ex = k.TopExp_Explorer(shape, kind) if avoid is None else k.TopExp_Explorer(shape, kind, avoid)
    out = []
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def _sewing_lost(sew, result, faces: list) -> int:
    """How many of ``faces`` sewing dropped: degenerated (a tolerance as large as the
    face collapses it) or missing from the sewn shape. Never silent data loss: the
    caller keeps the faces unsewn with a BREP_SEW error instead."""
    k = occ()
    degenerated = 0
    for f in faces:
        try:
            if sew.IsDegenerated(f):
                degenerated += 1
        except Exception as exc:  # noqa: BLE001 - a query only
            if not is_kernel_error(exc):
                raise
    if result is None or result.IsNull():
        return len(faces)
    missing = len(faces) - len(_explore(result, k.TopAbs_FACE))
    return max(degenerated, missing, 0)


def _lost_message(tol: float, lost: int, total: int) -> str:
    return (f"sewing with tolerance {tol:g} collapsed {lost} of {total} faces (a merging "
            "resolution or sewing tolerance as large as the faces?); faces kept unsewn")


# --------------------------------------------------------------------------- loops


class _LoopError(Exception):
    """A loop that cannot become a wire; the message says why."""


@dataclass
class _Piece:
    """One validated piece, in traversal order a -> b (a > b: used in reverse)."""

    curve: int
    a: float
    b: float
    nc: Any
    uv: np.ndarray  # samples from a to b, (m, 2)


@dataclass
class _Surf:
    ns: Any
    geom: Any
    size: float
    location: Location


def _uf_find(parent: list[int], i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


def _signed_area(uv: np.ndarray) -> float:
    x, y = uv[:, 0], uv[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# --------------------------------------------------------------------------- the pass


def build(doc: Document, *, report: Report | None = None, polygons: bool = True,
          sew_tolerance: float | None = None, tolerance: Tolerance = DEFAULT) -> BrepModel:
    """Convert a document to an exact B-rep.

    Args:
        doc: the document (``wfbridge.read(path)``).
        report: diagnostics are added here (a new Report when None).
        polygons: convert ``f``/``l``/``p`` elements too.
        sew_tolerance: sewing tolerance for every sewing; when None, merging
            groups use their merge resolution and everything else (``con``
            pairs, polygons) ``tolerance.merge * max(1, model size)``.
        tolerance: the project tolerances.

    Returns:
        The :class:`BrepModel`; ``model.report`` is ``report``.

    Raises:
        MissingExtraError: OCP is not installed.
    """
    occ()
    rep = report if report is not None else Report()
    if doc.legacy:
        # 2.11 patches and curves: convert their 3.0 form, leaving the caller's document
        import copy

        from wfbridge.upgrade import upgrade

        doc = copy.deepcopy(doc)
        upgrade(doc, rep)
    return _Builder(doc, rep, polygons, sew_tolerance, tolerance).run()


class _Builder:
    def __init__(self, doc: Document, report: Report, polygons: bool,
                 sew_tolerance: float | None, tol: Tolerance):
        self.doc = doc
        self.report = report
        self.polygons = polygons
        self.sew_tolerance = sew_tolerance
        self.tol = tol
        self.path = doc.path or "<string>"
        self.surfaces = doc.surfaces
        self.curves2d = doc.curves2d
        self._c2d: dict[int, Any] = {}
        self._c2d_failed: dict[int, str] = {}
        self._surf: dict[int, _Surf | None] = {}
        self.parts: list[Part] = []
        self._part_index: dict[tuple, int] = {}
        self.faces: list[FaceRecord] = []
        pts = doc.v[:, :3] if len(doc.v) else np.zeros((0, 3))
        finite = pts[np.all(np.isfinite(pts), axis=1)]
        self.model_size = float(np.linalg.norm(np.ptp(finite, axis=0))) if len(finite) else 1.0
        # extra split parameters per (surface, curv2): con end points
        self._con_splits: dict[tuple[int, int], list[float]] = {}

    # -- helpers ---------------------------------------------------------------------
    def _guard(self, what: str, location: Location, code: Code, fn, *args) -> None:
        """Run one element's conversion; an OCCT exception the finer handlers did not
        expect becomes an error diagnostic naming the element, and the file goes on."""
        try:
            fn(*args)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            self.report.error(code, f"{what}: {type(exc).__name__}: {exc}; skipped", location)

    def loc(self, line: int) -> Location:
        return Location(self.path, int(line), 0)

    def part_for(self, state) -> int:
        key = (state.object, tuple(state.groups))
        idx = self._part_index.get(key)
        if idx is None:
            groups = tuple(state.groups) or ("default",)
            idx = len(self.parts)
            self.parts.append(Part(" ".join(groups), state.object, groups))
            self._part_index[key] = idx
        return idx

    def curve2d(self, index: int):
        """(NurbsCurve, Geom2d_BSplineCurve) of curv2 ``index``; raises _LoopError."""
        if index in self._c2d:
            return self._c2d[index]
        if index in self._c2d_failed:
            raise _LoopError(self._c2d_failed[index])
        if not 0 <= index < len(self.curves2d):
            msg = f"curv2 {index + 1} does not exist ({len(self.curves2d)} curv2 in the file)"
            self._c2d_failed[index] = msg
            raise _LoopError(msg)
        el = self.curves2d[index]
        try:
            nc = el.to_nurbs()
            geom = kernel_call(f"curv2 {index + 1}: Geom2d_BSplineCurve", el.location,
                               curve2d_to_occ, nc, self.tol, code=Code.BREP_CURVE_FAILED)
        except (FreeformError, ConversionError) as exc:
            msg = f"curv2 {index + 1} (line {el.location.line}) cannot be converted: {exc}"
            self._c2d_failed[index] = msg
            raise _LoopError(msg) from exc
        self._c2d[index] = (nc, geom)
        return nc, geom

    def curve2d_special_params(self, index: int) -> list[float]:
        el = self.curves2d[index]
        refs = el.special_points
        if not len(refs):
            return []
        vp = self.doc.vp
        return [float(vp[r, 0]) for r in refs if 0 <= r < len(vp)]

    # -- run ----------------------------------------------------------------------------
    def run(self) -> BrepModel:
        for c in self.doc.connections:
            self._register_con_splits(c)
        for i, surf in enumerate(self.surfaces):
            self._guard(f"surf {i + 1}", surf.location, Code.BREP_SURFACE_FAILED,
                        self.surface, i, surf)
        for i, curve in enumerate(self.doc.curves):
            self._guard(f"curv {i + 1}", curve.location, Code.BREP_CURVE_FAILED,
                        self.space_curve, i, curve)
        self._guard("sewing", NOWHERE, Code.BREP_SEW, self.sew_freeform)
        if self.polygons:
            self._guard("polygons", NOWHERE, Code.BREP_FACE_INVALID, self.polygon_elements)
        name = "wfbridge"
        if self.doc.path:
            import os

            name = os.path.splitext(os.path.basename(self.doc.path))[0] or name
        return BrepModel(self.parts, self.faces, self.report, name)

    # -- surfaces -------------------------------------------------------------------
    def surface_geom(self, index: int) -> _Surf | None:
        if index in self._surf:
            return self._surf[index]
        el = self.surfaces[index]
        what = f"surf {index + 1}"
        try:
            ns = el.to_nurbs()
            geom = kernel_call(f"{what}: Geom_BSplineSurface", el.location, surface_to_occ,
                               ns, self.tol)
        except (FreeformError, ConversionError) as exc:
            self.report.error(Code.BREP_SURFACE_FAILED,
                              f"{what} cannot become a B-spline surface: {_plain(exc)}",
                              el.location)
            self._surf[index] = None
            return None
        u_lo, u_hi, v_lo, v_hi = geom.Bounds()
        s0, s1, t0, t1 = ns.range
        eps = 1e-9 * max(1.0, abs(u_hi - u_lo), abs(v_hi - v_lo))
        if not (u_lo - eps <= s0 < s1 <= u_hi + eps and v_lo - eps <= t0 < t1 <= v_hi + eps):
            self.report.error(
                Code.BREP_SURFACE_FAILED,
                f"{what}: range {s0:g} {s1:g} {t0:g} {t1:g} is empty or outside the surface's "
                f"parameters {u_lo:g}..{u_hi:g}, {v_lo:g}..{v_hi:g}", el.location)
            self._surf[index] = None
            return None
        poles = np.asarray(ns.poles).reshape(-1, 3)
        size = float(np.linalg.norm(np.ptp(poles, axis=0))) if len(poles) else 1.0
        rec = _Surf(ns, geom, max(size, 1e-300), el.location)
        self._surf[index] = rec
        return rec

    def surface(self, index: int, el: Surface) -> None:
        rec = self.surface_geom(index)
        if rec is None:
            return
        part = self.part_for(el.state)
        built: list[tuple[Any, int]] = []
        for r, (outer, holes) in enumerate(el.regions()):
            face = self.region_face(index, el, rec, r, outer, holes)
            if face is not None:
                built.append((face, r))
        if not built:
            return
        faces = [f for f, _ in built]
        try:
            n_sc, n_sp = self.embed_specials(index, el, rec, faces)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            self.report.warning(Code.BREP_TRIM_FAILED,
                                f"surf {index + 1}: special curves/points skipped: "
                                f"{type(exc).__name__}: {exc}", el.location)
            n_sc, n_sp = [0] * len(faces), [0] * len(faces)
        for (face, r), face_final, sc, sp in zip(built, faces, n_sc, n_sp, strict=True):
            del face
            self.faces.append(FaceRecord(face_final, index, r, el.location,
                                         _max_tolerance(face_final), part, el.state.material,
                                         sc, sp))

    def _register_con_splits(self, c) -> None:
        for s, q0, q1, cv in ((c.surf1, c.q0_1, c.q1_1, c.curve1),
                              (c.surf2, c.q0_2, c.q1_2, c.curve2)):
            self._con_splits.setdefault((s, cv), []).extend([float(q0), float(q1)])

    def region_face(self, index: int, el: Surface, rec: _Surf, r: int,
                    outer: Loop | None, holes: list[Loop]):
        k = occ()
        what = f"surf {index + 1} (line {el.location.line}) region {r + 1}"
        try:
            wires = []
            if outer is not None:
                wires.append(self.loop_wire(index, rec, outer, hole=False))
            for h in holes:
                wires.append(self.loop_wire(index, rec, h, hole=True))
        except _LoopError as exc:
            self.report.error(Code.BREP_TRIM_FAILED, f"{what}: {exc}; region skipped",
                              getattr(exc, "location", el.location))
            return None
        except ConversionError as exc:
            self.report.error(Code.BREP_TRIM_FAILED, f"{what}: {_plain(exc)}; region skipped",
                              el.location)
            return None
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            self.report.error(Code.BREP_TRIM_FAILED,
                              f"{what}: {type(exc).__name__}: {exc}; region skipped",
                              el.location)
            return None
        try:
            face = kernel_call(f"{what}: face", el.location, self._assemble_face, rec,
                               outer is None, wires, code=Code.BREP_FACE_INVALID)
        except ConversionError as exc:
            self.report.error(Code.BREP_FACE_INVALID, f"{_plain(exc)}; region skipped",
                              el.location)
            return None
        problems = check_shape(face)
        if problems:
            fixed = self._try_fix(face)
            if fixed is not None:
                self.report.fix(Code.BREP_FIXED,
                                f"{what}: ShapeFix repaired the face ({', '.join(problems)})",
                                el.location)
                return fixed
            self.report.error(Code.BREP_FACE_INVALID,
                              f"{what}: face fails BRepCheck_Analyzer ({', '.join(problems)}); "
                              "region skipped", el.location)
            return None
        del k
        return face

    def _try_fix(self, face):
        k = occ()
        try:
            fix = k.ShapeFix_Shape(face)
            fix.Perform()
            shape = fix.Shape()
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            return None
        faces = _explore(shape, k.TopAbs_FACE)
        if len(faces) != 1 or check_shape(shape):
            return None
        return k.TopoDS.Face_s(faces[0])

    def _assemble_face(self, rec: _Surf, range_boundary: bool, wires: list):
        k = occ()
        b = k.BRep_Builder()
        face = k.TopoDS_Face()
        b.MakeFace(face, rec.geom, self.tol.confusion)
        if range_boundary:
            s0, s1, t0, t1 = rec.ns.range
            mf = k.BRepBuilderAPI_MakeFace(rec.geom, s0, s1, t0, t1, self.tol.confusion)
            if not mf.IsDone():
                raise _conversion_error(Code.BREP_FACE_INVALID,
                                        f"range face failed: {mf.Error().name}", rec.location)
            b.Add(face, k.BRepTools.OuterWire_s(mf.Face()))
        for w in wires:
            b.Add(face, w)
        self._curves3d(face, rec)
        return face

    def _curves3d(self, shape, rec: _Surf) -> None:
        k = occ()
        tol3d = max(self.tol.confusion, 1e-9 * rec.size)
        if not k.BRepLib.BuildCurves3d_s(shape, tol3d, k.GeomAbs_C1, 14, 200):
            raise _conversion_error(Code.BREP_TRIM_FAILED,
                                    "BRepLib.BuildCurves3d_s could not compute the 3D edge curves",
                                    rec.location)

    # -- loops --------------------------------------------------------------------------
    def loop_pieces(self, index: int, rec: _Surf, loop: Loop, hole: bool | None) -> list[_Piece]:
        """Validated pieces of a loop, split at special points, oriented as wanted.

        hole: False for an outer loop (made CCW), True for a hole (made CW), None for
        a special curve (kept as written, need not be closed).
        """
        pieces: list[_Piece] = []
        for p in loop.pieces:
            nc, _ = self.curve2d(p.curve)
            lo, hi = nc.range
            span = max(abs(hi - lo), 1e-300)
            eps = 1e-9 * max(1.0, abs(lo), abs(hi))
            a, b = float(p.u0), float(p.u1)
            if min(a, b) < lo - eps or max(a, b) > hi + eps:
                raise _LoopError(
                    f"piece {a:g} {b:g} of curv2 {p.curve + 1} leaves the curve's range "
                    f"{lo:g}..{hi:g}")
            a = min(max(a, lo), hi)
            b = min(max(b, lo), hi)
            if abs(b - a) <= eps:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"empty piece {p.u0:g} {p.u1:g} of curv2 {p.curve + 1} "
                                    "skipped", loop.location)
                continue
            splits = self.curve2d_special_params(p.curve) + self._con_splits.get(
                (index, p.curve), [])
            inner = sorted({s for s in splits if min(a, b) + 1e-9 * span < s < max(a, b)
                            - 1e-9 * span}, reverse=a > b)
            cuts = [a, *inner, b]
            for c0, c1 in zip(cuts[:-1], cuts[1:], strict=False):
                pieces.append(_Piece(p.curve, c0, c1, nc, self._sample(nc, c0, c1)))
        if not pieces:
            raise _LoopError(f"{loop.kind} loop has no usable pieces")
        s0, s1, t0, t1 = rec.ns.range
        diag = math.hypot(s1 - s0, t1 - t0)
        close_tol = self.tol.closure * max(diag, 1e-300)
        closed = hole is not None
        n = len(pieces)
        for i in range(n if closed else n - 1):
            end = pieces[i].uv[-1]
            start = pieces[(i + 1) % n].uv[0]
            gap = float(np.hypot(*(end - start)))
            if gap > close_tol:
                where = ("between its last and first piece" if i == n - 1 else
                         f"after piece {i + 1}")
                raise _LoopError(f"{loop.kind} loop is open: gap {gap:.3g} {where} "
                                 f"(tolerance {close_tol:.3g})")
        allp = np.concatenate([p.uv for p in pieces])
        out = ((allp[:, 0] < s0 - close_tol) | (allp[:, 0] > s1 + close_tol)
               | (allp[:, 1] < t0 - close_tol) | (allp[:, 1] > t1 + close_tol))
        if np.any(out):
            u, v = allp[np.argmax(out)]
            raise _LoopError(f"{loop.kind} loop leaves the surface range {s0:g}..{s1:g}, "
                             f"{t0:g}..{t1:g} (at u={u:.6g} v={v:.6g})")
        if closed:
            area = _signed_area(np.concatenate([p.uv[:-1] for p in pieces]))
            if abs(area) <= 1e-12 * diag * diag:
                raise _LoopError(f"{loop.kind} loop encloses no area")
            want_ccw = not hole
            if (area > 0) != want_ccw:
                pieces = [_Piece(p.curve, p.b, p.a, p.nc, p.uv[::-1]) for p in reversed(pieces)]
        return pieces

    @staticmethod
    def _sample(nc, a: float, b: float) -> np.ndarray:
        lo, hi = min(a, b), max(a, b)
        knots = np.asarray(nc.knots, dtype=np.float64)
        inner = knots[(knots > lo) & (knots < hi)]
        spans = len(np.unique(inner)) + 1
        m = max(17, 4 * (nc.degree + 1) * spans)
        t = np.unique(np.concatenate([np.linspace(lo, hi, m), inner]))
        if a > b:
            t = t[::-1]
        t[0], t[-1] = a, b
        return np.asarray(nc.evaluate(t), dtype=np.float64)[:, :2]

    def loop_wire(self, index: int, rec: _Surf, loop: Loop, hole: bool):
        try:
            pieces = self.loop_pieces(index, rec, loop, hole)
            return self.pieces_wire(rec, pieces, closed=True)
        except _LoopError as exc:
            exc.location = loop.location  # type: ignore[attr-defined]
            raise
        except ConversionError as exc:
            err = _LoopError(_plain(exc))
            err.location = loop.location  # type: ignore[attr-defined]
            raise err from exc

    def pieces_wire(self, rec: _Surf, pieces: list[_Piece], closed: bool,
                    orientation=None):
        """A wire of edges with p-curves on ``rec.geom``; vertices shared at junctions."""
        k = occ()
        b = k.BRep_Builder()
        n = len(pieces)
        ends = [p.uv[-1] for p in pieces]
        starts = [p.uv[0] for p in pieces]
        njunction = n if closed else n + 1

        def junction_uv(j: int) -> list[np.ndarray]:
            # junction j: end of piece j-1 and start of piece j
            pts = []
            if closed or j > 0:
                pts.append(ends[(j - 1) % n])
            if closed or j < n:
                pts.append(starts[j % n])
            return pts

        verts = []
        for j in range(njunction):
            p3 = np.array([_xyz(rec.geom.Value(float(q[0]), float(q[1])))
                           for q in junction_uv(j)])
            mid = p3.mean(axis=0)
            spread = float(np.max(np.linalg.norm(p3 - mid, axis=1))) if len(p3) > 1 else 0.0
            vt = max(self.tol.confusion, 1.01 * spread + self.tol.confusion)
            v = k.TopoDS_Vertex()
            b.MakeVertex(v, k.gp_Pnt(*map(float, mid)), vt)
            verts.append(v)
        wire = k.TopoDS_Wire()
        b.MakeWire(wire)
        for i, p in enumerate(pieces):
            v_start = verts[i]
            v_end = verts[(i + 1) % njunction]
            edge = self.piece_edge(rec, p, v_start, v_end)
            if orientation is not None:
                edge = edge.Oriented(orientation)
            b.Add(wire, edge)
        if closed:
            wire.Closed(True)
        return wire

    def piece_edge(self, rec: _Surf, p: _Piece, v_start, v_end):
        k = occ()
        lo, hi = min(p.a, p.b), max(p.a, p.b)
        c_lo, c_hi = p.nc.range
        _, full = self.curve2d(p.curve)
        eps = 1e-12 * max(1.0, abs(c_lo), abs(c_hi))
        if abs(lo - c_lo) <= eps and abs(hi - c_hi) <= eps:
            pc = full
        else:
            try:
                pc = curve2d_to_occ(p.nc.restrict(lo, hi), self.tol)
            except FreeformError as exc:
                raise _LoopError(f"piece {p.a:g} {p.b:g} of curv2 {p.curve + 1}: {exc}") from exc
        forward = p.a < p.b
        v1, v2 = (v_start, v_end) if forward else (v_end, v_start)
        me = k.BRepBuilderAPI_MakeEdge(pc, rec.geom, v1, v2, lo, hi)
        if not me.IsDone():
            raise _LoopError(f"piece {p.a:g} {p.b:g} of curv2 {p.curve + 1}: edge not built "
                             f"({me.Error().name})")
        edge = me.Edge()
        # degenerate piece (collapsed surface side): no 3D extent
        if self._collapsed(rec, p.uv[[0, len(p.uv) // 2, -1]]) and self._collapsed(rec, p.uv):
            k.BRep_Builder().Degenerated(edge, True)
        return edge if forward else edge.Reversed()

    def _collapsed(self, rec: _Surf, uv: np.ndarray) -> bool:
        """True when the surface maps all these (u, v) points within confusion of one point."""
        pts = np.array([_xyz(rec.geom.Value(float(a), float(b))) for a, b in uv])
        return float(np.max(np.linalg.norm(pts - pts[0], axis=1))) <= self.tol.confusion

    # -- special curves and points ---------------------------------------------------
    def embed_specials(self, index: int, el: Surface, rec: _Surf,
                       faces: list) -> tuple[list[int], list[int]]:
        """Add ``scrv`` edges and ``sp`` vertices (INTERNAL) to the faces containing them.

        ``faces`` is updated in place when a face is rebuilt.
        """
        k = occ()
        n_sc = [0] * len(faces)
        n_sp = [0] * len(faces)
        scrvs = el.special_curves
        refs = el.special_points
        if not scrvs and not len(refs):
            return n_sc, n_sp
        classifiers = [k.BRepTopAdaptor_FClass2d(f, self.tol.confusion) for f in faces]

        def owner(u: float, v: float) -> int | None:
            for i, c in enumerate(classifiers):
                st = c.Perform(k.gp_Pnt2d(u, v))
                if st in (k.TopAbs_IN, k.TopAbs_ON):
                    return i
            return None

        b = k.BRep_Builder()
        for loop in scrvs:
            try:
                pieces = self.loop_pieces(index, rec, loop, None)
            except (_LoopError, ConversionError) as exc:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special curve skipped: {_plain(exc)}",
                                    loop.location)
                continue
            mid = pieces[len(pieces) // 2].uv
            i = owner(*mid[len(mid) // 2])
            if i is None:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special curve lies outside every "
                                    "trimmed face; skipped", loop.location)
                continue
            try:
                wire = self.pieces_wire(rec, pieces, closed=False,
                                        orientation=k.TopAbs_INTERNAL)
                trial = self._with_internal(faces[i], rec, wire=wire)
            except (_LoopError, ConversionError) as exc:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special curve skipped: {_plain(exc)}",
                                    loop.location)
                continue
            problems = check_shape(trial)
            if problems:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special curve makes the face invalid "
                                    f"({', '.join(problems)}); skipped", loop.location)
                continue
            faces[i] = trial
            classifiers[i] = k.BRepTopAdaptor_FClass2d(trial, self.tol.confusion)
            n_sc[i] += 1
        vp = self.doc.vp
        arity = self.doc.vp_arity
        for r in refs:
            if not 0 <= r < len(vp):
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: sp references vp {r + 1}, which does "
                                    "not exist; skipped", el.location)
                continue
            if len(arity) > r and arity[r] < 2:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: sp vp {r + 1} is 1D; a surface needs "
                                    "(u v); skipped", el.location)
                continue
            u, v = float(vp[r, 0]), float(vp[r, 1])
            i = owner(u, v)
            if i is None:
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special point ({u:g}, {v:g}) lies "
                                    "outside every trimmed face; skipped", el.location)
                continue
            vert = k.TopoDS_Vertex()
            b.MakeVertex(vert, rec.geom.Value(u, v), self.tol.confusion)
            trial = self._with_internal(faces[i], rec, vertex=(vert, u, v))
            if check_shape(trial):
                self.report.warning(Code.BREP_TRIM_FAILED,
                                    f"surf {index + 1}: special point ({u:g}, {v:g}) makes "
                                    "the face invalid; skipped", el.location)
                continue
            faces[i] = trial
            n_sp[i] += 1
        return n_sc, n_sp

    def _with_internal(self, face, rec: _Surf, wire=None, vertex=None):
        """A copy of ``face`` (same sub-shapes) with an INTERNAL wire or vertex added."""
        k = occ()
        b = k.BRep_Builder()
        new = k.TopoDS_Face()
        b.MakeFace(new, rec.geom, self.tol.confusion)
        new.Orientation(face.Orientation())
        it = _children(face)
        for sub in it:
            b.Add(new, sub)
        if wire is not None:
            b.Add(new, wire)
            self._curves3d(wire, rec)
        if vertex is not None:
            vert, u, v = vertex
            b.UpdateVertex(vert, u, v, new, self.tol.confusion)
            b.Add(new, vert.Oriented(k.TopAbs_INTERNAL))
        return new

    # -- space curves -------------------------------------------------------------------
    def space_curve(self, idx: int, el) -> None:
        k = occ()
        what = f"curv {idx + 1}"
        try:
            nc = el.to_nurbs()
            geom = kernel_call(f"{what}: Geom_BSplineCurve", el.location, curve_to_occ, nc,
                               self.tol, code=Code.BREP_CURVE_FAILED)
        except (FreeformError, ConversionError) as exc:
            self.report.error(Code.BREP_CURVE_FAILED,
                              f"{what} cannot become a B-spline curve: {_plain(exc)}",
                              el.location)
            return
        u0, u1 = nc.range
        lo, hi = min(u0, u1), max(u0, u1)
        vp = self.doc.vp
        sps = sorted({float(vp[r, 0]) for r in el.special_points if 0 <= r < len(vp)})
        skipped = [s for s in sps if not lo < s < hi]
        if skipped:
            self.report.warning(Code.BREP_CURVE_FAILED,
                                f"{what}: special points {skipped} are outside its range "
                                f"{u0:g}..{u1:g}; skipped", el.location)
        cuts = [lo, *[s for s in sps if lo < s < hi], hi]
        b = k.BRep_Builder()
        verts = []
        for t in cuts:
            v = k.TopoDS_Vertex()
            p = geom.Value(t)
            b.MakeVertex(v, p, self.tol.confusion)
            verts.append(v)
        if len(cuts) == 2 and geom.Value(lo).Distance(geom.Value(hi)) <= self.tol.confusion:
            verts[1] = verts[0]
        edges = []
        for i in range(len(cuts) - 1):
            try:
                me = kernel_call(f"{what}: edge", el.location, k.BRepBuilderAPI_MakeEdge,
                                 geom, verts[i], verts[i + 1], cuts[i], cuts[i + 1],
                                 code=Code.BREP_CURVE_FAILED)
            except ConversionError as exc:
                self.report.error(Code.BREP_CURVE_FAILED, _plain(exc), el.location)
                return
            if not me.IsDone():
                self.report.error(Code.BREP_CURVE_FAILED,
                                  f"{what}: edge not built ({me.Error().name})", el.location)
                return
            edges.append(me.Edge())
        part = self.parts[self.part_for(el.state)]
        if len(edges) == 1:
            shape = edges[0]
        else:
            shape = k.TopoDS_Wire()
            b.MakeWire(shape)
            for e in edges:
                b.Add(shape, e)
        part.add(shape, el.state.material)

    # -- sewing -------------------------------------------------------------------------
    def sew_freeform(self) -> None:
        """Sew faces of one merging group or joined by ``con``; closed shells -> solids."""
        n = len(self.surfaces)
        parent = list(range(n))
        res: dict[int, float] = {}
        for i, s in enumerate(self.surfaces):
            if s.state.merge_group:
                res[i] = float(s.state.merge_resolution)
        # merging groups
        first_of_group: dict[int, int] = {}
        for i, s in enumerate(self.surfaces):
            g = s.state.merge_group
            if g:
                if g in first_of_group:
                    parent[_uf_find(parent, i)] = _uf_find(parent, first_of_group[g])
                else:
                    first_of_group[g] = i
        for c in self.doc.connections:
            if self.check_con(c):
                g1 = self.surfaces[c.surf1].state.merge_group
                g2 = self.surfaces[c.surf2].state.merge_group
                if g1 and g2 and g1 != g2:
                    self.report.warning(
                        Code.BREP_SEW,
                        f"con joins surf {c.surf1 + 1} (merging group {g1}) and surf "
                        f"{c.surf2 + 1} (merging group {g2}); different merging groups are "
                        "never sewn", c.location)
                    continue
                parent[_uf_find(parent, c.surf1)] = _uf_find(parent, c.surf2)
        clusters: dict[int, list[FaceRecord]] = {}
        for rec in self.faces:
            clusters.setdefault(_uf_find(parent, rec.surface), []).append(rec)
        for root, recs in clusters.items():
            members = {r.surface for r in recs}
            part = self.parts[recs[0].part]
            if len(members) == 1:
                # one surface (maybe several trimming regions): nothing to sew
                for r in recs:
                    part.add(r.face, r.material)
                continue
            if self.sew_tolerance is not None:
                tol = float(self.sew_tolerance)
            else:
                given = [res[m] for m in members if res.get(m, 0.0) > 0]
                tol = max(given) if given else self.tol.merge * max(1.0, self.model_size)
            where = self.surfaces[min(members)].location
            self.sew_into(part, recs, tol, where)

    def sew_into(self, part: Part, recs: list[FaceRecord], tol: float, where: Location) -> None:
        """Sew the faces of ``recs`` into ``part``; updates each record's face."""
        k = occ()
        try:
            sew = k.BRepBuilderAPI_Sewing(tol)
            for r in recs:
                sew.Add(r.face)
            kernel_call("sewing", where, sew.Perform, code=Code.BREP_SEW)
            result = sew.SewedShape()
        except ConversionError as exc:
            self.report.error(Code.BREP_SEW, f"{_plain(exc)}; faces kept unsewn", where)
            for r in recs:
                part.add(r.face, r.material)
            return
        lost = _sewing_lost(sew, result, [r.face for r in recs])
        if lost:
            self.report.error(Code.BREP_SEW, _lost_message(tol, lost, len(recs)), where)
            for r in recs:
                part.add(r.face, r.material)
            return
        by_face = {}
        for r in recs:
            new = r.face
            if sew.IsModified(r.face):
                new = k.TopoDS.Face_s(sew.Modified(r.face))
            r.face = new
            r.tolerance = _max_tolerance(new)
            by_face[_key(new)] = r
        self._shells_to_part(part, result, lambda f: by_face.get(_key(f)), tol, where)

    def _shells_to_part(self, part: Part, result, record_of, tol: float, where: Location,
                        material_of=None) -> None:
        k = occ()
        if material_of is None:
            def material_of(f):
                r = record_of(f)
                return r.material if r is not None else None
        shells = _explore(result, k.TopAbs_SHELL)
        loose = _explore(result, k.TopAbs_FACE, k.TopAbs_SHELL)
        for sh in shells:
            shell = k.TopoDS.Shell_s(sh)
            faces = [k.TopoDS.Face_s(f) for f in _explore(shell, k.TopAbs_FACE)]
            shape = shell
            if len(faces) > 1 and k.BRep_Tool.IsClosed_s(shell):
                try:
                    ms = k.BRepBuilderAPI_MakeSolid(shell)
                    if ms.IsDone():
                        solid = ms.Solid()
                        if k.BRepLib.OrientClosedSolid_s(solid):
                            shape = solid
                except Exception as exc:
                    if not is_kernel_error(exc):
                        raise
            mats = [material_of(f) for f in faces]
            if len(set(mats)) == 1:
                part.add(shape, mats[0])
            else:
                part.add(shape, None)
                part.face_materials.extend((f, m) for f, m in zip(faces, mats, strict=True)
                                           if m is not None)
        for f in loose:
            face = k.TopoDS.Face_s(f)
            part.add(face, material_of(face))
        if len(shells) == 0 and len(loose) > 1:
            self.report.warning(Code.BREP_SEW,
                                f"sewing with tolerance {tol:g} joined none of {len(loose)} "
                                "faces", where)

    def check_con(self, c) -> bool:
        """Check a ``con``: both sides map to the same 3D curve within tolerance."""
        what = (f"con {c.surf1 + 1} {c.q0_1:g} {c.q1_1:g} {c.curve1 + 1} "
                f"{c.surf2 + 1} {c.q0_2:g} {c.q1_2:g} {c.curve2 + 1}")
        if not (0 <= c.surf1 < len(self.surfaces) and 0 <= c.surf2 < len(self.surfaces)):
            self.report.warning(Code.BREP_CON_MISMATCH, f"{what}: surface does not exist",
                                c.location)
            return False
        for q0, q1 in ((c.q0_1, c.q1_1), (c.q0_2, c.q1_2)):
            if q0 == q1:
                self.report.warning(Code.BREP_CON_MISMATCH,
                                    f"{what}: empty range {q0:g}..{q1:g}; not joined", c.location)
                return False
        s1 = self.surface_geom(c.surf1)
        s2 = self.surface_geom(c.surf2)
        if s1 is None or s2 is None:
            self.report.warning(Code.BREP_CON_MISMATCH,
                                f"{what}: a surface could not be converted; not joined",
                                c.location)
            return False
        try:
            nc1, _ = self.curve2d(c.curve1)
            nc2, _ = self.curve2d(c.curve2)
        except _LoopError as exc:
            self.report.warning(Code.BREP_CON_MISMATCH, f"{what}: {exc}; not joined", c.location)
            return False
        for nc, q0, q1 in ((nc1, c.q0_1, c.q1_1), (nc2, c.q0_2, c.q1_2)):
            lo, hi = nc.range
            eps = 1e-9 * max(1.0, abs(lo), abs(hi))
            if min(q0, q1) < lo - eps or max(q0, q1) > hi + eps:
                self.report.warning(Code.BREP_CON_MISMATCH,
                                    f"{what}: {q0:g}..{q1:g} leaves the curv2 range "
                                    f"{lo:g}..{hi:g}; not joined", c.location)
                return False
        a = self._con_points(s1, nc1, c.q0_1, c.q1_1, 33)
        bpts = self._con_points(s2, nc2, c.q0_2, c.q1_2, 257)
        same = self.surfaces[c.surf1].state.merge_group
        res = (self.surfaces[c.surf1].state.merge_resolution if same else 0.0)
        tol = self.sew_tolerance if self.sew_tolerance is not None else max(
            res, self.tol.merge * max(1.0, self.model_size))
        d_ends = max(float(np.linalg.norm(a[0] - bpts[0])), float(np.linalg.norm(a[-1] - bpts[-1])))
        d_mid = float(np.max(_point_polyline_distance(a, bpts)))
        if d_ends > tol or d_mid > tol:
            self.report.warning(Code.BREP_CON_MISMATCH,
                                f"{what}: the two sides are {max(d_ends, d_mid):.3g} apart "
                                f"(tolerance {tol:.3g}); not joined", c.location)
            return False
        return True

    @staticmethod
    def _con_points(s: _Surf, nc, q0: float, q1: float, m: int) -> np.ndarray:
        uv = np.asarray(nc.evaluate(np.linspace(q0, q1, m)))[:, :2]
        return np.asarray(s.ns.evaluate(uv[:, 0], uv[:, 1])).reshape(-1, 3)

    # -- polygons -----------------------------------------------------------------------
    def polygon_elements(self) -> None:
        doc = self.doc
        k = occ()
        v = doc.v[:, :3]
        by_part: dict[int, list[tuple[Any, str | None]]] = {}
        faces = doc.faces
        for e in range(len(faces)):
            state = doc.states[int(faces.state[e])]
            corners = faces.element(e)[:, 0]
            loc = self.loc(faces.line[e])
            try:
                made = self.polygon_faces(v, corners, loc)
            except Exception as exc:
                if not is_kernel_error(exc):
                    raise
                self.report.error(Code.BREP_FACE_INVALID,
                                  f"f: {type(exc).__name__}: {exc}; skipped", loc)
                continue
            for face in made:
                by_part.setdefault(self.part_for(state), []).append((face, state.material))
        for pi, items in by_part.items():
            part = self.parts[pi]
            if len(items) == 1:
                part.add(*items[0])
                continue
            tol = (float(self.sew_tolerance) if self.sew_tolerance is not None
                   else self.tol.merge * max(1.0, self.model_size))
            self.sew_polygons(part, items, tol)
        b = k.BRep_Builder()
        lines = doc.lines
        for e in range(len(lines)):
            state = doc.states[int(lines.state[e])]
            idx = lines.element(e)[:, 0]
            loc = self.loc(lines.line[e])
            wire = self.polyline(v, idx, loc)
            if wire is not None:
                self.parts[self.part_for(state)].add(wire, state.material)
        points = doc.points
        for e in range(len(points)):
            state = doc.states[int(points.state[e])]
            part = self.parts[self.part_for(state)]
            for i in points.element(e)[:, 0]:
                vert = k.TopoDS_Vertex()
                b.MakeVertex(vert, k.gp_Pnt(*map(float, v[i])), self.tol.confusion)
                part.add(vert, state.material)

    def sew_polygons(self, part: Part, items: list, tol: float) -> None:
        k = occ()
        sew = k.BRepBuilderAPI_Sewing(tol)
        for f, _ in items:
            sew.Add(f)
        try:
            kernel_call("polygon sewing", NOWHERE, sew.Perform, code=Code.BREP_SEW)
        except ConversionError as exc:
            self.report.error(Code.BREP_SEW, f"part {part.label}: {_plain(exc)}; faces unsewn")
            for f, m in items:
                part.add(f, m)
            return
        lost = _sewing_lost(sew, sew.SewedShape(), [f for f, _ in items])
        if lost:
            self.report.error(Code.BREP_SEW,
                              f"part {part.label}: {_lost_message(tol, lost, len(items))}")
            for f, m in items:
                part.add(f, m)
            return
        mats = {}
        for f, m in items:
            new = k.TopoDS.Face_s(sew.Modified(f)) if sew.IsModified(f) else f
            mats[_key(new)] = m
        self._shells_to_part(part, sew.SewedShape(), lambda f: None, tol, NOWHERE,
                             material_of=lambda f: mats.get(_key(f)))

    def polygon_faces(self, v: np.ndarray, idx: np.ndarray, loc: Location) -> list:
        """Planar faces of one ``f``: itself when planar, else triangles (with a warning)."""
        k = occ()
        pts = v[idx]
        keep = [0]
        for i in range(1, len(pts)):
            if np.linalg.norm(pts[i] - pts[keep[-1]]) > self.tol.confusion:
                keep.append(i)
        if len(keep) > 1 and np.linalg.norm(pts[keep[-1]] - pts[keep[0]]) <= self.tol.confusion:
            keep.pop()
        pts = pts[keep]
        if len(pts) < 3 or not np.all(np.isfinite(pts)):
            self.report.warning(Code.BREP_FACE_INVALID,
                                "face has fewer than 3 distinct vertices; skipped", loc)
            return []
        normal = _newell(pts)
        nn = float(np.linalg.norm(normal))
        size = float(np.linalg.norm(np.ptp(pts, axis=0)))
        if nn <= 1e-300 or nn <= 1e-14 * size * size:
            self.report.warning(Code.BREP_FACE_INVALID, "face has no area; skipped", loc)
            return []
        normal /= nn
        centre = pts.mean(axis=0)
        dev = float(np.max(np.abs((pts - centre) @ normal)))
        if dev <= self.tol.confusion * max(1.0, size):
            polys = [pts]
        else:
            self.report.warning(Code.BREP_POLYGON_NONPLANAR,
                                f"face of {len(pts)} vertices is not planar (deviation "
                                f"{dev:.3g}); triangulated", loc)
            polys = [pts[list(t)] for t in _ear_clip(pts, normal)]
        out = []
        for poly in polys:
            face = self._planar_face(poly, loc)
            if face is not None:
                out.append(face)
        return out

    def _planar_face(self, pts: np.ndarray, loc: Location):
        k = occ()
        normal = _newell(pts)
        nn = float(np.linalg.norm(normal))
        if nn <= 1e-300:
            return None
        normal /= nn
        centre = pts.mean(axis=0)
        mp = k.BRepBuilderAPI_MakePolygon()
        for p in pts:
            mp.Add(k.gp_Pnt(*map(float, p)))
        mp.Close()
        if not mp.IsDone():
            self.report.warning(Code.BREP_FACE_INVALID, "polygon wire not built; skipped", loc)
            return None
        pln = k.gp_Pln(k.gp_Pnt(*map(float, centre)), k.gp_Dir(*map(float, normal)))
        try:
            mf = kernel_call("f: planar face", loc, k.BRepBuilderAPI_MakeFace, pln, mp.Wire(),
                             True, code=Code.BREP_FACE_INVALID)
        except ConversionError as exc:
            self.report.warning(Code.BREP_FACE_INVALID, f"{_plain(exc)}; skipped", loc)
            return None
        if not mf.IsDone():
            self.report.warning(Code.BREP_FACE_INVALID,
                                f"planar face not built ({mf.Error().name}); skipped", loc)
            return None
        face = mf.Face()
        problems = check_shape(face)
        if problems:
            self.report.warning(Code.BREP_FACE_INVALID,
                                f"planar face invalid ({', '.join(problems)}); skipped", loc)
            return None
        return face

    def polyline(self, v: np.ndarray, idx: np.ndarray, loc: Location):
        k = occ()
        pts = [v[idx[0]]]
        for i in idx[1:]:
            if np.linalg.norm(v[i] - pts[-1]) > self.tol.confusion:
                pts.append(v[i])
        if len(pts) < 2:
            self.report.warning(Code.BREP_CURVE_FAILED,
                                "line has fewer than 2 distinct vertices; skipped", loc)
            return None
        closed = len(pts) > 2 and np.linalg.norm(pts[-1] - pts[0]) <= self.tol.confusion
        if closed:
            pts.pop()
        mp = k.BRepBuilderAPI_MakePolygon()
        for p in pts:
            mp.Add(k.gp_Pnt(*map(float, p)))
        if closed:
            mp.Close()
        if not mp.IsDone():
            self.report.warning(Code.BREP_CURVE_FAILED, "polyline not built; skipped", loc)
            return None
        return mp.Wire()


# --------------------------------------------------------------------------- small helpers


def _plain(exc: BaseException) -> str:
    d = getattr(exc, "diagnostic", None)
    return d.message if d is not None else str(exc)


def _key(shape) -> int:
    """Identity of a shape regardless of orientation (OCP hashes TShape and location)."""
    return hash(shape)


def _children(shape) -> list:
    k = occ()
    from OCP.TopoDS import TopoDS_Iterator

    del k
    it = TopoDS_Iterator(shape, False, False)
    out = []
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def _xyz(p) -> tuple[float, float, float]:
    return (p.X(), p.Y(), p.Z())


def _max_tolerance(shape) -> float:
    k = occ()
    t = 0.0
    for e in _explore(shape, k.TopAbs_EDGE):
        t = max(t, k.BRep_Tool.Tolerance_s(k.TopoDS.Edge_s(e)))
    for v in _explore(shape, k.TopAbs_VERTEX):
        t = max(t, k.BRep_Tool.Tolerance_s(k.TopoDS.Vertex_s(v)))
    return t


def _point_polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline (vectorised over segments)."""
    a = poly[:-1][None, :, :]
    ab = (poly[1:] - poly[:-1])[None, :, :]
    p = points[:, None, :]
    denom = np.maximum(np.sum(ab * ab, axis=2), 1e-300)
    t = np.clip(np.sum((p - a) * ab, axis=2) / denom, 0.0, 1.0)
    d = np.linalg.norm(p - (a + t[..., None] * ab), axis=2)
    return d.min(axis=1)


def _newell(pts: np.ndarray) -> np.ndarray:
    nxt = np.roll(pts, -1, axis=0)
    return np.array([
        np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
        np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
        np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1])),
    ])


def _ear_clip(pts: np.ndarray, normal: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangles (index triples, CCW about ``normal``) of a simple polygon.

    Projects onto the best-fit plane and clips ears; falls back to a fan when the
    projection is not simple.
    """
    n = len(pts)
    if n == 3:
        return [(0, 1, 2)]
    ax = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(normal, ax)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    q = np.stack([(pts - pts[0]) @ e1, (pts - pts[0]) @ e2], axis=1)
    idx = list(range(n))
    tris: list[tuple[int, int, int]] = []

    def cross(o, a, b) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    guard = 0
    while len(idx) > 3 and guard < 4 * n * n:
        guard += 1
        found = False
        m = len(idx)
        for j in range(m):
            i0, i1, i2 = idx[j - 1], idx[j], idx[(j + 1) % m]
            a, b, c = q[i0], q[i1], q[i2]
            if cross(a, b, c) <= 0:
                continue
            inside = False
            for other in idx:
                if other in (i0, i1, i2):
                    continue
                p = q[other]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if inside:
                continue
            tris.append((i0, i1, i2))
            idx.pop(j)
            found = True
            break
        if not found:
            return [(0, i, i + 1) for i in range(1, n - 1)]
    tris.append((idx[0], idx[1], idx[2]))
    return tris
