"""Free-form curves: ``curv`` (d = 3) and ``curv2`` (d = 2)."""

from __future__ import annotations

import numpy as np

from ..diagnostics import NOWHERE, Code, Location
from ..limits import DEFAULT_LIMITS, Limits
from ..tolerance import DEFAULT, Tolerance
from .basis import Direction
from .checks import Problem, check_direction, check_range
from .convert import direction_poles
from .homogeneous import as_params, cartesian, curve_combine, homogeneous, project, project_deriv
from .knots import restrict_axis
from .nurbs import NurbsCurve
from .validate import curve_points, raise_first, range_values

#: Old private names of the shared validation (``validate.py``), kept for imports.
_validate_points = curve_points
_validate_range = range_values


class FreeformCurve:
    """A free-form curve of any OBJ type, rational when ``weights`` is not None.

    Args:
        direction: the curve's parameter direction (type, degree, parm, bmat, step).
        points: (K+1, d) control points, d = 3 for ``curv``, 2 for ``curv2``.
        weights: (K+1,) weights, or None for a non-rational curve.
        range: (u0, u1), the part that is evaluated, in global parameters.
        tol: the tolerances of the checks, segment breaks and conversion.
        limits: the bounds of the checks (``max_degree``).
        location: where the element is, carried by every error it raises.

    Raises:
        FreeformError: when the direction and the points are inconsistent (section 4; the
            error's ``code`` says which rule). A range outside the valid range is not an
            error here (``check()`` reports it; evaluation extrapolates the end segments).
    """

    def __init__(
        self,
        direction: Direction,
        points: np.ndarray,
        weights: np.ndarray | None,
        range: tuple[float, float],  # noqa: A002
        *,
        tol: Tolerance = DEFAULT,
        limits: Limits = DEFAULT_LIMITS,
        location: Location = NOWHERE,
    ):
        pts, w = curve_points(points, weights, (2, 3), location)
        raise_first(check_direction(direction, pts.shape[0], tol, limits), "curve", location)
        self.direction = direction
        self.points = pts
        self.weights = w
        self.range = range_values(range, 2, location)
        self.tol = tol
        self.limits = limits
        self.location = location
        self._h = homogeneous(pts, w)

    def __repr__(self) -> str:
        return (
            f"FreeformCurve({self.direction!r}, {self.points.shape[0]} points, "
            f"d={self.dimension}, rational={self.rational}, range={self.range})"
        )

    @property
    def rational(self) -> bool:
        return self.weights is not None

    @property
    def dimension(self) -> int:
        return int(self.points.shape[1])

    @property
    def degree(self) -> int:
        return int(self.direction.degree)

    def check(self) -> list[Problem]:
        """Everything section 4 says about this curve: direction, range, weights."""
        out = check_direction(self.direction, self.points.shape[0], self.tol, self.limits)
        out += check_range(self.direction, self.range[0], self.range[1], self.tol)
        if self.weights is not None and np.any(self.weights <= 0):
            out.append((Code.WEIGHT_NONPOSITIVE, "zero or negative weights"))
        return out

    def segment_breaks(self) -> np.ndarray:
        """Segment breaks within the curve's range (for ctech cparm)."""
        return self.direction.segment_breaks(self.range, self.tol)

    def evaluate(self, u) -> np.ndarray:
        """Points at global parameters u (flattened): (m, d)."""
        u = as_params(u)
        first, vals = self.direction.basis(u)
        return project(curve_combine(self._h, first, vals), self.rational)

    def derivatives(self, u) -> tuple[np.ndarray, np.ndarray]:
        """(points (m, d), first derivatives d/du (m, d)) at global parameters u."""
        u = as_params(u)
        first, vals, dvals = self.direction.basis(u, deriv=True)
        a = curve_combine(self._h, first, vals)
        da = curve_combine(self._h, first, dvals)
        return project_deriv(a, da, self.rational)

    def to_nurbs(self, restrict: bool = False) -> NurbsCurve:
        """The exact B-spline form, in the original global parameters.

        Args:
            restrict: cut the result exactly to the curve's range by knot insertion.

        Returns:
            NurbsCurve with ``range`` = this curve's range. For taylor and bmatrix the
            converted weights can be zero or negative; ``NurbsCurve.check()`` reports it.
        """
        knots, hp = direction_poles(self.direction, self._h, axis=0, tol=self.tol)
        if restrict:
            knots, hp = restrict_axis(knots, hp, self.degree, self.range[0], self.range[1],
                                      self.tol)
        poles, w = cartesian(hp, self.rational)
        rng = (float(self.range[0]), float(self.range[1]))
        return NurbsCurve(self.degree, knots, poles, w, rng)
