"""OCCT geometry to plain numpy data: B-spline surfaces and curves, exactly.

The data follow the conventions of :mod:`wfbridge.freeform.nurbs`: ``degree`` is the
polynomial degree, ``knots`` the full flat knot vector (multiplicities expanded,
``len(knots) == len(poles) + degree + 1``), poles Cartesian (``(nu, nv, 3)`` for
surfaces, indexed ``[i, j]`` with i along u), weights ``None`` or the same shape
without the last axis. Parameters are OCCT's own, never normalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfbridge.converters.ocp import ocp
from wfbridge.tolerance import DEFAULT

# surface types GeomConvert turns into B-splines exactly
_EXACT_SURFACES = frozenset({
    "Geom_Plane", "Geom_CylindricalSurface", "Geom_ConicalSurface", "Geom_SphericalSurface",
    "Geom_ToroidalSurface", "Geom_BSplineSurface", "Geom_BezierSurface",
})
# curve types GeomConvert / Geom2dConvert turn into B-splines exactly
_EXACT_CURVES = frozenset({
    "Geom_Line", "Geom_Circle", "Geom_Ellipse", "Geom_Hyperbola", "Geom_Parabola",
    "Geom_BSplineCurve", "Geom_BezierCurve",
})


@dataclass(eq=False)
class SurfaceData:
    """One B-spline (or Bezier) surface, ready to be written as ``surf``."""

    kind: str                      # "bspline" or "bezier"
    degree: tuple[int, int]
    knots_u: np.ndarray
    knots_v: np.ndarray
    poles: np.ndarray              # (nu, nv, 3)
    weights: np.ndarray | None     # (nu, nv)
    range: tuple[float, float, float, float]
    approximated: float | None = None   # the approximation's error, when not exact

    def natural_range(self) -> tuple[float, float, float, float]:
        """The surface's own (u, v) range, from its clamped knot vectors."""
        p, q = self.degree
        return (float(self.knots_u[p]), float(self.knots_u[-p - 1]),
                float(self.knots_v[q]), float(self.knots_v[-q - 1]))

    def covers_natural_range(self, eps: float) -> bool:
        """True when the element range is the whole surface (the face is not cut
        inside it)."""
        return all(abs(a - b) <= eps for a, b in zip(self.range, self.natural_range(),
                                                     strict=True))

    def transposed(self) -> SurfaceData:
        """The same surface with u and v swapped (its normal flips: S_v x S_u)."""
        s0, s1, t0, t1 = self.range
        return SurfaceData(self.kind, (self.degree[1], self.degree[0]), self.knots_v,
                           self.knots_u, np.ascontiguousarray(self.poles.transpose(1, 0, 2)),
                           None if self.weights is None else self.weights.T.copy(),
                           (t0, t1, s0, s1), self.approximated)


@dataclass(eq=False)
class CurveData:
    """One B-spline curve in 2D (a p-curve) or 3D; ``range`` is the used part."""

    degree: int
    knots: np.ndarray
    poles: np.ndarray              # (n, 2) or (n, 3)
    weights: np.ndarray | None
    range: tuple[float, float]
    same_parameter: bool = True    # the parameters are those of the OCCT curve given
    handle: object = None          # the converted OCCT curve when they are not

    def swapped(self) -> CurveData:
        """A 2D curve with its two coordinates swapped (for a transposed surface)."""
        return CurveData(self.degree, self.knots, self.poles[:, ::-1].copy(), self.weights,
                         self.range, self.same_parameter, self.handle)


def type_name(geom) -> str:
    return geom.DynamicType().Name()


def inexact_reason(surface) -> str | None:
    """Why GeomConvert cannot convert this surface exactly, or None when it can."""
    k = ocp()
    name = type_name(surface)
    if name == "Geom_RectangularTrimmedSurface":
        return inexact_reason(surface.BasisSurface())
    if name in _EXACT_SURFACES:
        return None
    if name == "Geom_OffsetSurface":
        basic = surface.Surface()   # an equivalent elementary surface, when there is one
        if basic is not None and not _is_null(basic):
            return inexact_reason(basic)
        return (f"offset surface of a {type_name(surface.BasisSurface())} "
                "(no exact NURBS form)")
    if name in ("Geom_SurfaceOfRevolution", "Geom_SurfaceOfLinearExtrusion"):
        reason = inexact_curve_reason(surface.BasisCurve())
        return None if reason is None else f"{name} of {reason}"
    del k
    return f"{name} (no exact NURBS form)"


def inexact_curve_reason(curve) -> str | None:
    name = type_name(curve)
    if name == "Geom_TrimmedCurve":
        return inexact_curve_reason(curve.BasisCurve())
    return None if name in _EXACT_CURVES else f"a {name}"


def _is_null(handle) -> bool:
    try:
        return bool(handle.IsNull())
    except AttributeError:
        return False


def _reals(arr) -> np.ndarray:
    return np.array([arr.Value(i) for i in range(arr.Lower(), arr.Upper() + 1)],
                    dtype=np.float64)


def bspline_surface(bs, bounds: tuple[float, float, float, float] | None = None,
                    kind: str = "bspline") -> SurfaceData:
    """The data of a ``Geom_BSplineSurface`` as it is (a periodic one in its clamped,
    non-periodic form, which is the same surface). ``bounds`` (the face's (u, v) box)
    becomes the element range, clipped to the surface's own valid range."""
    if bs.IsUPeriodic() or bs.IsVPeriodic():
        bs = _not_periodic(bs, bounds)
    nu, nv = bs.NbUPoles(), bs.NbVPoles()
    poles = np.empty((nu, nv, 3))
    for i in range(nu):
        for j in range(nv):
            p = bs.Pole(i + 1, j + 1)
            poles[i, j] = (p.X(), p.Y(), p.Z())
    weights = None
    if bs.IsURational() or bs.IsVRational():
        weights = np.array([[bs.Weight(i + 1, j + 1) for j in range(nv)] for i in range(nu)])
    u0, u1, v0, v1 = bs.Bounds()
    if bounds is not None:
        bu0, bu1, bv0, bv1 = bounds
        rng = (max(u0, bu0), min(u1, bu1), max(v0, bv0), min(v1, bv1))
        if not (rng[0] < rng[1] and rng[2] < rng[3]):
            rng = (u0, u1, v0, v1)
    else:
        rng = (u0, u1, v0, v1)
    return SurfaceData(kind, (bs.UDegree(), bs.VDegree()), _reals(bs.UKnotSequence()),
                       _reals(bs.VKnotSequence()), poles, weights,
                       tuple(float(x) for x in rng))  # type: ignore[arg-type]


def _not_periodic(bs, bounds):
    """A non-periodic copy of a periodic B-spline surface: its clamped form, or,
    when the face's (u, v) bounds cross the period's ends (a loop over the seam),
    the segment over those bounds (``Segment`` of a periodic surface, knot
    insertion: the same surface, shifted parameters kept)."""
    bs = bs.Copy()
    u0, u1, v0, v1 = bs.Bounds()
    if bounds is not None:
        bu0, bu1, bv0, bv1 = bounds
        eps = DEFAULT.import_bounds * max(1.0, abs(u0), abs(u1), abs(v0), abs(v1))
        su = bs.IsUPeriodic() and (bu0 < u0 - eps or bu1 > u1 + eps)
        sv = bs.IsVPeriodic() and (bv0 < v0 - eps or bv1 > v1 + eps)
        if su or sv:
            bs.Segment(bu0 if su else u0, bu1 if su else u1,
                       bv0 if sv else v0, bv1 if sv else v1)
    if bs.IsUPeriodic():
        bs.SetUNotPeriodic()
    if bs.IsVPeriodic():
        bs.SetVNotPeriodic()
    return bs


def approximate_surface(surface, bounds, tol3d: float, max_degree: int = 9,
                        max_segments: int = 100) -> SurfaceData | None:
    """GeomConvert_ApproxSurface of ``surface`` over ``bounds`` (same parameters), or
    None when OCCT finds no approximation."""
    k = ocp()
    u0, u1, v0, v1 = bounds
    trimmed = k.Geom_RectangularTrimmedSurface(surface, u0, u1, v0, v1)
    approx = k.GeomConvert_ApproxSurface(trimmed, tol3d, k.GeomAbs_C2, k.GeomAbs_C2,
                                         max_degree, max_degree, max_segments, 0)
    if not approx.HasResult():
        return None
    data = bspline_surface(approx.Surface(), bounds)
    data.approximated = float(approx.MaxError())
    return data


def bspline_curve(bs, first: float, last: float, dim: int) -> CurveData:
    """The data of a non-periodic ``Geom(2d)_BSplineCurve`` as it is, used over
    first..last (its own parameters)."""
    n = bs.NbPoles()
    poles = np.empty((n, dim))
    for i in range(n):
        p = bs.Pole(i + 1)
        poles[i] = (p.X(), p.Y()) if dim == 2 else (p.X(), p.Y(), p.Z())
    weights = None
    if bs.IsRational():
        weights = np.array([bs.Weight(i + 1) for i in range(n)])
    return CurveData(bs.Degree(), _reals(bs.KnotSequence()), poles, weights,
                     (float(first), float(last)))


def curve_parameter(data: CurveData, c2d, t: float) -> float:
    """The parameter of ``data`` (a conversion of ``c2d``) at the point c2d(t)."""
    if data.same_parameter:
        return float(t)
    bs = data.handle
    proj = ocp().Geom2dAPI_ProjectPointOnCurve(c2d.Value(t), bs)
    return float(proj.LowerDistanceParameter())


def curve2d(c2d, first: float, last: float) -> CurveData:
    """An exact B-spline of the 2D curve ``c2d`` over first..last.

    A non-periodic B-spline is kept as it is (the piece uses first..last of it);
    anything else goes through ``Geom2dConvert`` on the trimmed curve (exact for
    lines, conics, Bezier and B-spline curves; conics get the rational
    parametrisation, and the range is that of the result)."""
    k = ocp()
    if type_name(c2d) == "Geom2d_BSplineCurve" and not c2d.IsPeriodic():
        return bspline_curve(c2d, first, last, 2)
    bs = k.Geom2dConvert.CurveToBSplineCurve_s(k.Geom2d_TrimmedCurve(c2d, first, last))
    data = bspline_curve(bs, bs.FirstParameter(), bs.LastParameter(), 2)
    data.same_parameter = abs(data.range[0] - first) + abs(data.range[1] - last) == 0.0 and \
        type_name(c2d) in ("Geom2d_Line", "Geom2d_BSplineCurve", "Geom2d_TrimmedCurve")
    data.handle = bs
    return data


def curve3d(c3d, first: float, last: float) -> CurveData:
    """An exact B-spline of the 3D curve ``c3d`` over first..last (as :func:`curve2d`)."""
    k = ocp()
    if type_name(c3d) == "Geom_BSplineCurve" and not c3d.IsPeriodic():
        return bspline_curve(c3d, first, last, 3)
    bs = k.GeomConvert.CurveToBSplineCurve_s(k.Geom_TrimmedCurve(c3d, first, last))
    return bspline_curve(bs, bs.FirstParameter(), bs.LastParameter(), 3)
