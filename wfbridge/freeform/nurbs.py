"""Exact NURBS forms of OBJ free-form curves and surfaces.

These are plain data (numpy arrays), the common currency between the format
core (the free-form elements build them with ``to_nurbs()``) and the engines in
``wfbridge.converters`` (OCCT ``Geom_BSplineSurface``, ``Geom2d_BSplineCurve``).

Conventions (fixed; converters rely on them):

* ``degree`` is the polynomial degree (never "order").
* ``knots`` is the full, flat, non-decreasing knot vector with
  ``len(knots) == len(poles) + degree + 1`` (OBJ's own count convention).
  ``multiplicities()`` merges knots within ``tol * max(1, max |knot|)`` (the knot
  tolerance, ``Tolerance.knot``) and gives the (distinct knots, multiplicities) pair
  OCCT wants.
* ``poles`` are Cartesian points: (n, d) for curves (d = 2 for ``curv2``,
  3 for ``curv``); (nu, nv, 3) for surfaces, indexed ``poles[i, j]`` with i
  along u and j along v.
* ``weights`` is ``None`` for a non-rational form, else (n,) or (nu, nv).
  The rational point is sum(w P N) / sum(w N) with the Cartesian P above.
* ``range`` is the element's own evaluation range in the ORIGINAL global
  parameters: (u0, u1) for curves, (s0, s1, t0, t1) for surfaces. Parameter
  domains are never normalised, because trim curves live in the surface's
  parameter space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..diagnostics import Code
from ..tolerance import DEFAULT, Tolerance
from .basis import bspline_basis, points_for_parm
from .homogeneous import (
    as_params,
    as_surface_params,
    cartesian,
    curve_combine,
    homogeneous,
    project,
    project_deriv,
    surface_combine,
)
from .knots import merge_knots, multiplicity_problems, restrict_axis

Problem = tuple[Code, str]

#: Deprecated private name of :func:`wfbridge.freeform.knots.merge_knots`.
_merge_knots = merge_knots


@dataclass(eq=False)
class NurbsCurve:
    """A B-spline curve, rational when ``weights`` is not None."""

    degree: int
    knots: np.ndarray
    poles: np.ndarray
    weights: np.ndarray | None
    range: tuple[float, float]

    @property
    def rational(self) -> bool:
        return self.weights is not None

    @property
    def dimension(self) -> int:
        return int(self.poles.shape[-1])

    def multiplicities(self, tol: float = DEFAULT.knot) -> tuple[np.ndarray, np.ndarray]:
        """(distinct knots, multiplicities): knots within ``tol * max(1, max |knot|)``
        are one knot (``tol`` is the relative knot tolerance, ``Tolerance.knot``)."""
        return merge_knots(self.knots, tol)

    def _homogeneous(self) -> np.ndarray:
        return homogeneous(np.asarray(self.poles, dtype=np.float64), self.weights)

    def evaluate(self, u) -> np.ndarray:
        """Points at parameters u (flattened): (m, d). Outside the knot vector's valid
        range the end pieces are extrapolated."""
        first, vals = bspline_basis(self.knots, self.degree, as_params(u))
        return project(curve_combine(self._homogeneous(), first, vals), self.rational)

    def derivatives(self, u) -> tuple[np.ndarray, np.ndarray]:
        """(points (m, d), first derivatives d/du (m, d))."""
        first, vals, dvals = bspline_basis(self.knots, self.degree, as_params(u), deriv=True)
        h = self._homogeneous()
        return project_deriv(curve_combine(h, first, vals), curve_combine(h, first, dvals),
                             self.rational)

    def restrict(self, u0: float, u1: float, tol: Tolerance = DEFAULT) -> NurbsCurve:
        """The same curve cut exactly to [u0, u1] by knot insertion (clamped ends); u0
        and u1 snap to a knot within ``tol.knot``.

        Raises:
            FreeformError: EMPTY_RANGE when not u0 < u1, RANGE_OUTSIDE when [u0, u1]
                leaves the valid range.
        """
        knots, h = restrict_axis(self.knots, self._homogeneous(), self.degree, u0, u1, tol)
        poles, w = cartesian(h, self.rational)
        return NurbsCurve(self.degree, knots, poles, w, (float(u0), float(u1)))

    def check(self, tol: Tolerance = DEFAULT) -> list[Problem]:
        """Problems of this B-spline as data: list of (Code, message).

        COUNT_MISMATCH (knots != poles + degree + 1), PARM_DECREASING, KNOT_MULTIPLICITY
        (interior knots above the degree: a discontinuous conversion),
        WEIGHT_NONPOSITIVE (zero or negative weights, possible after converting taylor or
        bmatrix rational data; a zero weight leaves a NaN pole).
        """
        return _check_nurbs(self.degree, self.knots, self.poles.shape[0], self.weights, "", tol)


@dataclass(eq=False)
class NurbsSurface:
    """A B-spline surface, rational when ``weights`` is not None."""

    degree_u: int
    degree_v: int
    knots_u: np.ndarray
    knots_v: np.ndarray
    poles: np.ndarray
    weights: np.ndarray | None
    range: tuple[float, float, float, float]

    @property
    def rational(self) -> bool:
        return self.weights is not None

    def multiplicities_u(self, tol: float = DEFAULT.knot) -> tuple[np.ndarray, np.ndarray]:
        """(distinct knots, multiplicities) along u (see ``NurbsCurve.multiplicities``)."""
        return merge_knots(self.knots_u, tol)

    def multiplicities_v(self, tol: float = DEFAULT.knot) -> tuple[np.ndarray, np.ndarray]:
        """(distinct knots, multiplicities) along v (see ``NurbsCurve.multiplicities``)."""
        return merge_knots(self.knots_v, tol)

    def _homogeneous(self) -> np.ndarray:
        return homogeneous(np.asarray(self.poles, dtype=np.float64), self.weights)

    def _params(self, u, v):
        return as_surface_params(u, v)

    def evaluate(self, u, v) -> np.ndarray:
        """Points at parameters (u, v) (same shape, flattened): (m, 3)."""
        u, v = self._params(u, v)
        fu, bu = bspline_basis(self.knots_u, self.degree_u, u)
        fv, bv = bspline_basis(self.knots_v, self.degree_v, v)
        (a,) = surface_combine(self._homogeneous(), fu, [bu], fv, [bv])
        return project(a, self.rational)

    def derivatives(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, Su, Sv), each (m, 3)."""
        u, v = self._params(u, v)
        fu, bu, dbu = bspline_basis(self.knots_u, self.degree_u, u, deriv=True)
        fv, bv, dbv = bspline_basis(self.knots_v, self.degree_v, v, deriv=True)
        a, au, av = surface_combine(self._homogeneous(), fu, [bu, dbu, bu], fv, [bv, bv, dbv])
        p, su = project_deriv(a, au, self.rational)
        _, sv = project_deriv(a, av, self.rational)
        return p, su, sv

    def restrict(self, s0: float, s1: float, t0: float, t1: float,
                 tol: Tolerance = DEFAULT) -> NurbsSurface:
        """The same surface cut exactly to [s0, s1] x [t0, t1] by knot insertion.

        Raises:
            FreeformError: EMPTY_RANGE or RANGE_OUTSIDE.
        """
        ku, h = restrict_axis(self.knots_u, self._homogeneous(), self.degree_u, s0, s1, tol)
        kv, ht = restrict_axis(self.knots_v, np.swapaxes(h, 0, 1), self.degree_v, t0, t1, tol)
        poles, w = cartesian(np.ascontiguousarray(np.swapaxes(ht, 0, 1)), self.rational)
        return NurbsSurface(self.degree_u, self.degree_v, ku, kv, poles, w,
                            (float(s0), float(s1), float(t0), float(t1)))

    def check(self, tol: Tolerance = DEFAULT) -> list[Problem]:
        """Problems of this B-spline surface as data (see ``NurbsCurve.check``)."""
        out = _check_nurbs(self.degree_u, self.knots_u, self.poles.shape[0], None, "u: ", tol)
        out += _check_nurbs(self.degree_v, self.knots_v, self.poles.shape[1], None, "v: ", tol)
        out += _check_weights(self.weights)
        return out


def _check_weights(weights) -> list[Problem]:
    if weights is None:
        return []
    w = np.asarray(weights, dtype=np.float64)
    out: list[Problem] = []
    if np.any(w == 0.0):
        out.append((Code.WEIGHT_NONPOSITIVE,
                    f"{int(np.count_nonzero(w == 0.0))} zero weights (poles at infinity, "
                    "stored as NaN)"))
    if np.any(w < 0.0):
        out.append((Code.WEIGHT_NONPOSITIVE, f"{int(np.count_nonzero(w < 0.0))} negative weights"))
    return out


def _check_nurbs(degree: int, knots, n_poles: int, weights, prefix: str,
                 tol: Tolerance = DEFAULT) -> list[Problem]:
    """The bspline count rule (knots = poles + degree + 1, :func:`points_for_parm`), knot
    order, the knot multiplicity rule (:func:`multiplicity_problems`) and the weights."""
    knots = np.asarray(knots, dtype=np.float64)
    out: list[Problem] = []
    if points_for_parm("bspline", degree, knots.size) != n_poles:
        out.append((Code.COUNT_MISMATCH, f"{prefix}{knots.size} knots for {n_poles} poles of "
                    f"degree {degree} (needs {n_poles + degree + 1})"))
        return out
    if np.any(np.diff(knots) < 0):
        out.append((Code.PARM_DECREASING, f"{prefix}knots decrease"))
        return out
    out += multiplicity_problems(knots, degree, tol, prefix)
    out += _check_weights(weights)
    return out
