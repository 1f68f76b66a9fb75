"""Free-form curves: ``curv`` (d = 3) and ``curv2`` (d = 2)."""

from __future__ import annotations

import numpy as np

from ..diagnostics import Code
from ..nurbs import NurbsCurve
from .basis import Direction
from .checks import Problem, check_direction, check_range
from .convert import direction_poles
from .ops import (
    as_params,
    cartesian,
    curve_combine,
    fail,
    homogeneous,
    project,
    project_deriv,
    restrict_axis,
)


def _validate_points(
    points, weights, dims: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise fail(Code.BAD_NUMBER, f"control points are not numeric: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] not in dims:
        raise fail(
            Code.COUNT_MISMATCH,
            f"control points must be an (n, d) array with d in {dims}, got shape {pts.shape}",
        )
    if not np.all(np.isfinite(pts)):
        raise fail(Code.BAD_NUMBER, "control points must be finite")
    w = None
    if weights is not None:
        try:
            w = np.array(weights, dtype=np.float64).ravel()
        except (TypeError, ValueError) as exc:
            raise fail(Code.BAD_NUMBER, f"weights are not numeric: {exc}") from None
        if w.shape != (pts.shape[0],):
            raise fail(
                Code.COUNT_MISMATCH,
                f"{w.size} weights for {pts.shape[0]} control points",
            )
        if not np.all(np.isfinite(w)):
            raise fail(Code.BAD_NUMBER, "weights must be finite")
    return pts, w


def _validate_range(rng, size: int) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in rng)
    except (TypeError, ValueError):
        raise fail(Code.BAD_NUMBER, f"range {rng!r} is not numeric") from None
    if len(vals) != size:
        raise fail(Code.ARG_COUNT, f"range needs {size} values, got {len(vals)}")
    if not all(np.isfinite(vals)):
        raise fail(Code.BAD_NUMBER, f"range {rng!r} is not finite")
    return vals


def raise_first(problems: list[Problem], what: str) -> None:
    if problems:
        code, msg = problems[0]
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise fail(code, f"{what}: {msg}{more}")


class FreeformCurve:
    """A free-form curve of any OBJ type, rational when ``weights`` is not None.

    Args:
        direction: the curve's parameter direction (type, degree, parm, bmat, step).
        points: (K+1, d) control points, d = 3 for ``curv``, 2 for ``curv2``.
        weights: (K+1,) weights, or None for a non-rational curve.
        range: (u0, u1), the part that is evaluated, in global parameters.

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
    ):
        pts, w = _validate_points(points, weights, (2, 3))
        raise_first(check_direction(direction, pts.shape[0]), "curve")
        self.direction = direction
        self.points = pts
        self.weights = w
        self.range = _validate_range(range, 2)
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
        out = check_direction(self.direction, self.points.shape[0])
        out += check_range(self.direction, *self.range)
        if self.weights is not None and np.any(self.weights <= 0):
            out.append((Code.WEIGHT_NONPOSITIVE, "zero or negative weights"))
        return out

    def segment_breaks(self) -> np.ndarray:
        """Segment breaks within the curve's range (for ctech cparm)."""
        return self.direction.segment_breaks(self.range)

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
        knots, hp = direction_poles(self.direction, self._h, axis=0)
        if restrict:
            knots, hp = restrict_axis(knots, hp, self.degree, *self.range)
        poles, w = cartesian(hp, self.rational)
        rng = (float(self.range[0]), float(self.range[1]))
        return NurbsCurve(self.degree, knots, poles, w, rng)
