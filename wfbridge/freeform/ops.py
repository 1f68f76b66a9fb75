"""Shared numerics: homogeneous coordinates, tensor-product gathering, knot insertion.

Used by the free-form elements (``curve.py``, ``surface.py``) and by the methods of
:class:`wfbridge.nurbs.NurbsCurve` / :class:`wfbridge.nurbs.NurbsSurface`.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Code, Diagnostic, FreeformError, Severity
from ..tolerance import DEFAULT
from .basis import bspline_spans

#: Upper bound on the number of float64 values one gather of a surface evaluation
#: holds at once (points x (nu+1) x (nv+1) x coordinates); evaluation is chunked.
GATHER_BUDGET = 1 << 22


def fail(code: Code, message: str) -> FreeformError:
    """A FreeformError carrying its diagnostic."""
    return FreeformError(message, Diagnostic(code, Severity.ERROR, message))


def homogeneous(points: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """(w d, w) for rational data (one more coordinate), else the points themselves."""
    if weights is None:
        return np.asarray(points, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)[..., None]
    return np.concatenate([points * w, w], axis=-1)


def cartesian(h: np.ndarray, rational: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Inverse of :func:`homogeneous`: (poles, weights). A zero weight gives a NaN pole
    (a point at infinity has no Cartesian form; ``NurbsCurve.check`` reports it)."""
    if not rational:
        return h, None
    w = h[..., -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = h[..., :-1] / w[..., None]
    p[w == 0.0] = np.nan
    return p, w.copy()


def project(a: np.ndarray, rational: bool) -> np.ndarray:
    """Homogeneous evaluated values (m, d+1) to Cartesian (m, d)."""
    if not rational:
        return a
    return a[:, :-1] / a[:, -1:]


def project_deriv(a: np.ndarray, da: np.ndarray, rational: bool):
    """Cartesian point and derivative from homogeneous A, A': C = A/W, C' = (A' - C W')/W."""
    if not rational:
        return a, da
    w = a[:, -1:]
    c = a[:, :-1] / w
    dc = (da[:, :-1] - c * da[:, -1:]) / w
    return c, dc


def as_params(u) -> np.ndarray:
    u = np.asarray(u, dtype=np.float64)
    return u.ravel()


def as_surface_params(u, v) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) flattened to two 1-D arrays of one length (broadcast when shapes differ)."""
    u = as_params(u)
    v = as_params(v)
    if u.shape != v.shape:
        u, v = (x.ravel() for x in np.broadcast_arrays(u, v))
    return u, v


def curve_combine(h: np.ndarray, first: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """sum_k vals[m, k] h[first[m] + k] -> (m, c)."""
    idx = first[:, None] + np.arange(vals.shape[1])
    return np.einsum("mk,mkc->mc", vals, h[idx])


def surface_combine(h, fu, nu_list, fv, nv_list) -> list[np.ndarray]:
    """Tensor-product sums for several (Nu, Nv) pairs sharing the same gather.

    ``nu_list`` and ``nv_list`` are equally long lists of (m, p+1) and (m, q+1) arrays;
    returns [sum_kl Nu[m,k] Nv[m,l] h[fu+k, fv+l] for each pair], each (m, c).
    """
    m = fu.size
    pu = nu_list[0].shape[1]
    pv = nv_list[0].shape[1]
    c = h.shape[-1]
    out = [np.empty((m, c)) for _ in nu_list]
    chunk = max(1, GATHER_BUDGET // (pu * pv * c))
    ku = np.arange(pu)
    kv = np.arange(pv)
    for s in range(0, m, chunk):
        e = min(m, s + chunk)
        iu = fu[s:e, None] + ku
        iv = fv[s:e, None] + kv
        g = h[iu[:, :, None], iv[:, None, :]]  # (mc, pu, pv, c)
        for o, a, b in zip(out, nu_list, nv_list, strict=True):
            o[s:e] = np.einsum("mk,ml,mklc->mc", a[s:e], b[s:e], g, optimize=True)
    return out


# ---------------------------------------------------------------------------
# knot insertion and exact restriction
# ---------------------------------------------------------------------------


def _snap(knots: np.ndarray, u: float) -> float:
    eps = DEFAULT.knot * max(1.0, float(np.max(np.abs(knots))))
    j = int(np.argmin(np.abs(knots - u)))
    return float(knots[j]) if abs(knots[j] - u) <= eps else u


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


def restrict_axis(knots: np.ndarray, h: np.ndarray, degree: int, u0: float, u1: float):
    """Exact restriction of a B-spline (poles h along axis 0) to [u0, u1].

    Inserts u0 and u1 until each has multiplicity degree+1, then keeps the knots and
    poles of [u0, u1] only. Raises FreeformError (EMPTY_RANGE, RANGE_OUTSIDE).
    """
    knots = np.asarray(knots, dtype=np.float64)
    p = degree
    n_poles = knots.size - p - 1
    lo, hi = float(knots[p]), float(knots[n_poles])
    u0 = _snap(knots, float(u0))
    u1 = _snap(knots, float(u1))
    if not u0 < u1:
        raise fail(Code.EMPTY_RANGE, f"cannot restrict to the empty range {u0!r}..{u1!r}")
    eps = DEFAULT.knot * max(1.0, abs(lo), abs(hi))
    if u0 < lo - eps or u1 > hi + eps:
        raise fail(
            Code.RANGE_OUTSIDE,
            f"range {u0!r}..{u1!r} is outside the valid range {lo!r}..{hi!r}",
        )
    u0 = max(u0, lo)
    u1 = min(u1, hi)
    for u in (u0, u1):
        while int(np.count_nonzero(knots == u)) < p + 1:
            knots, h = insert_knot(knots, h, p, u)
    last0 = int(np.searchsorted(knots, u0, side="right")) - 1
    a = last0 - p
    c = int(np.searchsorted(knots, u1, side="left"))
    return knots[a : c + p + 1].copy(), h[a:c].copy()
