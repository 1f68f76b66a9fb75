"""Homogeneous coordinates and the gathering of control data by basis values.

Used by the free-form elements (``curve.py``, ``surface.py``) and by the methods of
:class:`~wfbridge.freeform.nurbs.NurbsCurve` / :class:`~wfbridge.freeform.nurbs.NurbsSurface`.
Knot work (insertion, restriction) is in ``knots.py``.
"""

from __future__ import annotations

import numpy as np

from ..limits import DEFAULT_LIMITS, Limits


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


def surface_combine(h, fu, nu_list, fv, nv_list,
                    limits: Limits = DEFAULT_LIMITS) -> list[np.ndarray]:
    """Tensor-product sums for several (Nu, Nv) pairs sharing the same gather.

    ``nu_list`` and ``nv_list`` are equally long lists of (m, p+1) and (m, q+1) arrays;
    returns [sum_kl Nu[m,k] Nv[m,l] h[fu+k, fv+l] for each pair], each (m, c). One
    gather holds at most ``limits.gather_budget`` float64 values (points x (p+1) x
    (q+1) x coordinates); larger requests are done in chunks.
    """
    m = fu.size
    pu = nu_list[0].shape[1]
    pv = nv_list[0].shape[1]
    c = h.shape[-1]
    out = [np.empty((m, c)) for _ in nu_list]
    chunk = max(1, limits.gather_budget // (pu * pv * c))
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
