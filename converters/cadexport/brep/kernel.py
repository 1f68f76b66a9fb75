"""Kernel access: OCCT error handling, NURBS data to OCCT geometry, shape checks and the
small shape queries every phase uses (the OCP names: :mod:`wfbridge.converters.ocp`)."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    Report,
    diagnostic_of,
    make_error,
)
from wfbridge.freeform.knots import merge_knots
from wfbridge.tolerance import DEFAULT, Tolerance

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface

__all__ = [
    "bspline_curve",
    "check_shape",
    "children",
    "compound_of",
    "count_shapes",
    "curve2d_to_occ",
    "curve_to_occ",
    "is_kernel_error",
    "kernel_call",
    "max_tolerance",
    "surface_to_occ",
]


# --------------------------------------------------------------------------- errors


def is_kernel_error(exc: BaseException) -> bool:
    """True for exceptions raised by OCCT through OCP (``Standard_Failure`` and kin).

    OCP maps each OCCT exception class to its own Python class (for example
    ``Standard_ConstructionError`` is not a Python subclass of ``Standard_Failure``),
    so the test is on the defining module.
    """
    return type(exc).__module__.startswith("OCP")


def kernel_call(what: str, location: Location, fn: Callable[..., Any], *args: Any,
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
        raise make_error(code, f"{what}: {type(exc).__name__}: {exc}", location,
                         cls=ConversionError) from exc


def at(location: Location, element: str) -> Location:
    """``location`` naming the element it is inside (``"surf 3"``)."""
    return dataclasses.replace(location, element=element)


def reemit(report: Report, exc: BaseException, code: Code, location: Location,
           suffix: str = "", prefix: str = "") -> None:
    """Add the error ``exc`` carries to ``report`` (its own code and location; ``code`` and
    ``location`` only for an exception without a diagnostic), the message between
    ``prefix`` and ``suffix`` (e.g. ``"; region skipped"``)."""
    d = diagnostic_of(exc, code, location)
    report.add(dataclasses.replace(d, message=prefix + d.message + suffix))


def plain(exc: BaseException) -> str:
    """The message of an error without its location prefix."""
    d = getattr(exc, "diagnostic", None)
    return d.message if d is not None else str(exc)


# --------------------------------------------------------------------------- geometry


def _array1(cls: Any, convert: Callable[[Any], Any], values: Iterable[Any]) -> Any:
    """A 1-based OCCT TColStd array of the given class from Python values."""
    items = (values.astype(np.float64 if convert is float else np.int64).tolist()
             if isinstance(values, np.ndarray) else [convert(x) for x in values])
    arr = cls(1, len(items))
    set_value = arr.SetValue
    for i, x in enumerate(items, 1):
        set_value(i, x)
    return arr


def real_array(values: Iterable[float]) -> Any:
    return _array1(ocp().TColStd_Array1OfReal, float, values)


def int_array(values: Iterable[int]) -> Any:
    return _array1(ocp().TColStd_Array1OfInteger, int, values)


def surface_to_occ(ns: NurbsSurface, tol: Tolerance = DEFAULT) -> Any:
    """``Geom_BSplineSurface`` of an exact NURBS form, in its own parameters.

    Raises:
        Standard_Failure (OCP): OCCT refuses the data (e.g. non-positive weights).
            Use :func:`kernel_call` to turn it into a ConversionError.
    """
    k = ocp()
    poles = np.asarray(ns.poles, dtype=np.float64)
    nu, nv = poles.shape[:2]
    arr = k.TColgp_Array2OfPnt(1, nu, 1, nv)
    pnt = k.gp_Pnt()                   # one point, set and copied in for every pole
    set_coord, set_value = pnt.SetCoord, arr.SetValue
    for i, row in enumerate(poles[:, :, :3].tolist(), 1):
        for j, (x, y, z) in enumerate(row, 1):
            set_coord(x, y, z)
            set_value(i, j, pnt)
    ku, mu = _knot_arrays(np.asarray(ns.knots_u, dtype=np.float64).tobytes(), tol.knot)
    kv, mv = _knot_arrays(np.asarray(ns.knots_v, dtype=np.float64).tobytes(), tol.knot)
    args = (ku, kv, mu, mv, int(ns.degree_u), int(ns.degree_v))
    if ns.weights is None:
        return k.Geom_BSplineSurface(arr, *args)
    warr = k.TColStd_Array2OfReal(1, nu, 1, nv)
    set_weight = warr.SetValue
    for i, row in enumerate(np.asarray(ns.weights, dtype=np.float64).tolist(), 1):
        for j, x in enumerate(row, 1):
            set_weight(i, j, x)
    return k.Geom_BSplineSurface(arr, warr, *args)


def curve_to_occ(nc: NurbsCurve, tol: Tolerance = DEFAULT, *, dim: int = 3) -> Any:
    """The OCCT B-spline of an exact NURBS form of a curve: ``Geom_BSplineCurve`` of a
    curv (poles (n, 3)) for ``dim=3``, ``Geom2d_BSplineCurve`` of a curv2 (poles (n, 2))
    for ``dim=2``."""
    k = ocp()
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, not {dim!r}")
    point, points, bspline = ((k.gp_Pnt2d, k.TColgp_Array1OfPnt2d, k.Geom2d_BSplineCurve)
                              if dim == 2 else
                              (k.gp_Pnt, k.TColgp_Array1OfPnt, k.Geom_BSplineCurve))
    poles = np.asarray(nc.poles, dtype=np.float64)[:, :dim].tolist()
    arr = points(1, len(poles))
    pnt = point()                      # one point, set and copied in for every pole
    set_coord, set_value = pnt.SetCoord, arr.SetValue
    for i, p in enumerate(poles, 1):
        set_coord(*p)
        set_value(i, pnt)
    kn, m = _knot_arrays(np.asarray(nc.knots, dtype=np.float64).tobytes(), tol.knot)
    if nc.weights is None:
        return bspline(arr, kn, m, int(nc.degree))
    return bspline(arr, real_array(nc.weights), kn, m, int(nc.degree))


#: bytes: knot vectors of up to 256 knots are kept by the caches below (the curves of
#: one file share a few); longer ones are made each time, so the caches stay small
_KEEP_KNOTS = 8 * 256


def _kept_when_short(fn: Callable[[bytes, float], Any]) -> Callable[[bytes, float], Any]:
    """``fn(knots, knot_tol)`` kept in a cache of 256 for knot vectors (float64 bytes) of
    up to 256 knots, made each time for longer ones."""
    kept = functools.lru_cache(maxsize=256)(fn)

    @functools.wraps(fn)
    def run(knots: bytes, knot_tol: float) -> Any:
        return fn(knots, knot_tol) if len(knots) > _KEEP_KNOTS else kept(knots, knot_tol)
    return run


@_kept_when_short
def merged_knots(knots: bytes, knot_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """The distinct knots and multiplicities (``merge_knots``) of a full knot vector (its
    float64 bytes)."""
    return merge_knots(np.frombuffer(knots, dtype=np.float64), knot_tol)


@_kept_when_short
def _knot_arrays(knots: bytes, knot_tol: float) -> tuple[Any, Any]:
    """:func:`merged_knots` as OCCT arrays (OCCT copies them into each curve)."""
    kn, m = merged_knots(knots, knot_tol)
    return real_array(kn), int_array(m)


def bspline_curve(degree: int, knots: np.ndarray, mults: np.ndarray, poles: np.ndarray,
                  weights: np.ndarray | None) -> Any:
    """``Geom_BSplineCurve`` from distinct knots and multiplicities as given (no merging)."""
    k = ocp()
    pts = np.asarray(poles, dtype=np.float64)[:, :3].tolist()
    arr = k.TColgp_Array1OfPnt(1, len(pts))
    pnt = k.gp_Pnt()                   # one point, set and copied in for every pole
    set_coord, set_value = pnt.SetCoord, arr.SetValue
    ws = None if weights is None else np.asarray(weights, dtype=np.float64).tolist()
    if ws is not None and len(ws) == len(pts):   # poles and weights in one pass
        warr = k.TColStd_Array1OfReal(1, len(ws))
        set_weight = warr.SetValue
        for i, (x, y, z) in enumerate(pts, 1):
            set_coord(x, y, z)
            set_value(i, pnt)
            set_weight(i, ws[i - 1])
    else:
        for i, (x, y, z) in enumerate(pts, 1):
            set_coord(x, y, z)
            set_value(i, pnt)
        warr = None if ws is None else real_array(ws)
    kn = real_array(knots)
    m = int_array(mults)
    if warr is None:
        return k.Geom_BSplineCurve(arr, kn, m, int(degree))
    return k.Geom_BSplineCurve(arr, warr, kn, m, int(degree))


def curve2d_to_occ(nc: NurbsCurve, tol: Tolerance = DEFAULT) -> Any:
    """``Geom2d_BSplineCurve`` of a curv2: :func:`curve_to_occ` with ``dim=2``."""
    return curve_to_occ(nc, tol, dim=2)


# --------------------------------------------------------------------------- shapes


def check_shape(shape: Any) -> list[str]:
    """BRepCheck_Analyzer problems of a shape, as ``"FACE: BRepCheck_..."`` strings.

    Returns:
        An empty list when the shape is valid.
    """
    k = ocp()
    an = k.BRepCheck_Analyzer(shape)
    if an.IsValid():
        return []
    out: list[str] = []
    no_error = k.BRepCheck_Status.BRepCheck_NoError
    for kind, label in ((k.TopAbs_FACE, "FACE"), (k.TopAbs_WIRE, "WIRE"),
                        (k.TopAbs_EDGE, "EDGE"), (k.TopAbs_VERTEX, "VERTEX")):
        for sub in explore(shape, kind):
            res = an.Result(sub)
            if res is None:
                continue
            out.extend(f"{label}: {st.name}" for st in res.Status() if st != no_error)
            res.InitContextIterator()
            while res.MoreShapeInContext():
                out.extend(f"{label} in context: {st.name}" for st in res.StatusOnShape()
                           if st != no_error)
                res.NextShapeInContext()
    return sorted(set(out)) or ["invalid"]


def _explorer(shape: Any, kind: Any, avoid: Any = None) -> Any:
    k = ocp()
    return k.TopExp_Explorer(shape, kind) if avoid is None else k.TopExp_Explorer(shape, kind,
                                                                                    avoid)


def count_shapes(shape: Any, kind: Any, avoid: Any = None) -> int:
    """How many sub-shapes :func:`explore` finds."""
    ex = _explorer(shape, kind, avoid)
    n = 0
    while ex.More():
        n += 1
        ex.Next()
    return n


def children(shape: Any) -> list[Any]:
    """The direct sub-shapes of ``shape`` (orientation and location kept)."""
    it = ocp().TopoDS_Iterator(shape, False, False)
    out = []
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def compound_of(shapes: Iterable[Any]) -> Any:
    """One TopoDS_Compound of ``shapes``."""
    k = ocp()
    comp = k.TopoDS_Compound()
    b = k.BRep_Builder()
    b.MakeCompound(comp)
    for s in shapes:
        b.Add(comp, s)
    return comp


def xyz(p: Any) -> tuple[float, float, float]:
    return (p.X(), p.Y(), p.Z())


def max_tolerance(shape: Any) -> float:
    """The largest edge or vertex tolerance of a shape."""
    k = ocp()
    st = k.ShapeAnalysis_ShapeTolerance()   # the largest BRep_Tool.Tolerance of the kind
    return max(0.0, st.Tolerance(shape, 1, k.TopAbs_EDGE), st.Tolerance(shape, 1, k.TopAbs_VERTEX))


def shape_key(shape: Any) -> int:
    """Identity of a shape regardless of orientation (OCP hashes TShape and location)."""
    return hash(shape)
