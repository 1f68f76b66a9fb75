"""Knot vectors: merging, snapping, span search, knot insertion and exact restriction.

The bottom of ``wfbridge.freeform``: it imports only numpy, diagnostics and
tolerance. Two knots are one knot of higher multiplicity when they are closer than
``tol.knot * max(1, max |knot|)`` (:func:`knot_eps`); every merge, snap and
multiplicity rule here and in the rest of the package uses that one scale.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Code, FreeformError, make_error
from ..tolerance import DEFAULT, Tolerance

Problem = tuple[Code, str]


def knot_eps(values: np.ndarray, tol: Tolerance = DEFAULT) -> float:
    """The merge distance for these knots: ``tol.knot * max(1, max |knot|)``."""
    values = np.asarray(values, dtype=np.float64)
    return tol.knot * max(1.0, float(np.max(np.abs(values))) if values.size else 1.0)


def merge_knots(knots: np.ndarray, tol: float = DEFAULT.knot) -> tuple[np.ndarray, np.ndarray]:
    """Distinct knots and multiplicities, merging neighbours within
    ``tol * max(1, max |knot|)`` (``tol`` is the relative knot tolerance, a float)."""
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


def multiplicity_problems(knots: np.ndarray, degree: int, tol: Tolerance = DEFAULT,
                          prefix: str = "") -> list[Problem]:
    """THE knot multiplicity rule: an end knot at most degree+1 times, an interior knot
    at most degree times (more is a discontinuity). KNOT_MULTIPLICITY per knot over it."""
    distinct, mult = merge_knots(knots, tol.knot)
    out: list[Problem] = []
    for idx, (x, m) in enumerate(zip(distinct, mult, strict=True)):
        end = idx == 0 or idx == distinct.size - 1
        limit = degree + 1 if end else degree
        if m > limit:
            where = "end" if end else "interior"
            out.append((Code.KNOT_MULTIPLICITY,
                        f"{prefix}{where} knot {float(x):g} has multiplicity {int(m)}, "
                        f"at most {limit} allowed for degree {degree}"))
    return out


def snap(knots: np.ndarray, u: float, tol: Tolerance = DEFAULT) -> float:
    """u moved onto the nearest knot when it is within the knot tolerance of it."""
    eps = tol.knot * max(1.0, float(np.max(np.abs(knots))))
    j = int(np.argmin(np.abs(knots - u)))
    return float(knots[j]) if abs(knots[j] - u) <= eps else u


def bspline_spans(knots: np.ndarray, degree: int, tau: np.ndarray) -> np.ndarray:
    """Knot span k (x_k <= tau < x_(k+1), never of zero width) for each tau.

    Parameters at or beyond the end of the valid range x_n .. x_(K+1) use the first or
    last non-empty span (so the end point is the limit from the inside, and values
    outside the range extrapolate the end polynomial pieces).
    """
    knots = np.asarray(knots, dtype=np.float64)
    n_poles = knots.size - degree - 1
    spans = np.arange(degree, n_poles)
    nonempty = spans[knots[spans + 1] > knots[spans]]
    if nonempty.size == 0:
        nonempty = np.array([degree])
    k = np.searchsorted(knots, tau, side="right") - 1
    return np.clip(k, nonempty[0], nonempty[-1])


def insert_knot(knots: np.ndarray, h: np.ndarray, degree: int, u: float):
    """Boehm insertion of one knot u along axis 0 of the homogeneous poles h.

    Returns (new knots, new poles); the curve (or surface) is unchanged.
    """
    p = degree
    k = int(bspline_spans(knots, p, np.array([u]))[0])
    n_old = h.shape[0]
    q = np.empty((n_old + 1,) + h.shape[1:])
    q[: k - p + 1] = h[: k - p + 1]
    q[k + 1 :] = h[k:]
    i = np.arange(k - p + 1, k + 1)
    alpha = (u - knots[i]) / (knots[i + p] - knots[i])
    alpha = alpha.reshape((-1,) + (1,) * (h.ndim - 1))
    q[k - p + 1 : k + 1] = alpha * h[i] + (1.0 - alpha) * h[i - 1]
    return np.insert(knots, k + 1, u), q


def restrict_axis(knots: np.ndarray, h: np.ndarray, degree: int, u0: float, u1: float,
                  tol: Tolerance = DEFAULT):
    """Exact restriction of a B-spline (poles h along axis 0) to [u0, u1].

    Inserts u0 and u1 until each has multiplicity degree+1, then keeps the knots and
    poles of [u0, u1] only. Raises FreeformError (EMPTY_RANGE, RANGE_OUTSIDE).
    """
    knots = np.asarray(knots, dtype=np.float64)
    p = degree
    n_poles = knots.size - p - 1
    lo, hi = float(knots[p]), float(knots[n_poles])
    u0 = snap(knots, float(u0), tol)
    u1 = snap(knots, float(u1), tol)
    if not u0 < u1:
        raise make_error(Code.EMPTY_RANGE, f"cannot restrict to the empty range {u0!r}..{u1!r}",
                         cls=FreeformError)
    eps = tol.knot * max(1.0, abs(lo), abs(hi))
    if u0 < lo - eps or u1 > hi + eps:
        raise make_error(Code.RANGE_OUTSIDE,
                         f"range {u0!r}..{u1!r} is outside the valid range {lo!r}..{hi!r}",
                         cls=FreeformError)
    u0 = max(u0, lo)
    u1 = min(u1, hi)
    for u in (u0, u1):
        while int(np.count_nonzero(knots == u)) < p + 1:
            knots, h = insert_knot(knots, h, p, u)
    last0 = int(np.searchsorted(knots, u0, side="right")) - 1
    a = last0 - p
    c = int(np.searchsorted(knots, u1, side="left"))
    return knots[a : c + p + 1].copy(), h[a:c].copy()
