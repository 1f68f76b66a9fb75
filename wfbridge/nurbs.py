"""Exact NURBS forms of OBJ free-form curves and surfaces.

These are plain data (numpy arrays), the common currency between the format
core (``wfbridge.freeform`` builds them with ``to_nurbs()``) and the engines in
``wfbridge.converters`` (OCCT ``Geom_BSplineSurface``, ``Geom2d_BSplineCurve``).

Conventions (fixed; converters rely on them):

* ``degree`` is the polynomial degree (never "order").
* ``knots`` is the full, flat, non-decreasing knot vector with
  ``len(knots) == len(poles) + degree + 1`` (OBJ's own count convention).
  ``multiplicities()`` merges equal knots with the project tolerance and gives
  the (distinct knots, multiplicities) pair OCCT wants.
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

from .tolerance import DEFAULT


def _merge_knots(knots: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Distinct knots and multiplicities, merging knots closer than a tolerance."""
    knots = np.asarray(knots, dtype=np.float64)
    if knots.size == 0:
        return knots.copy(), np.zeros(0, dtype=np.int64)
    scale = max(1.0, float(np.max(np.abs(knots))))
    eps = tol * scale
    distinct = [float(knots[0])]
    mults = [1]
    for k in knots[1:]:
        if abs(float(k) - distinct[-1]) <= eps:
            mults[-1] += 1
        else:
            distinct.append(float(k))
            mults.append(1)
    return np.array(distinct), np.array(mults, dtype=np.int64)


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
        """(distinct knots, multiplicities), equal knots merged with a tolerance."""
        return _merge_knots(self.knots, tol)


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
        return _merge_knots(self.knots_u, tol)

    def multiplicities_v(self, tol: float = DEFAULT.knot) -> tuple[np.ndarray, np.ndarray]:
        return _merge_knots(self.knots_v, tol)
