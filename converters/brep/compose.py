"""Exact 3D edge curves: the composition S(C(t)) of a trim p-curve C with its surface S.

A trim edge lies on its surface along its p-curve, so its 3D curve is exactly
``S(C(t))``: for a rational p-curve of degree d and a rational surface of degrees
(p, q) it is a rational B-spline of degree ``N = d (p + q)``, in the p-curve's own
parameter (so the edge is same-parameter and same-range by construction). It is
built here in numpy:

1. the p-curve is cut at its own knots and where it crosses a knot line of the surface
   (a root of ``X(s) - k W(s)``, a polynomial in Bernstein form, for each knot k inside
   the hull of a piece's poles; companion-matrix eigenvalues, polished by Newton
   steps), so that each piece lies in one Bezier patch of the surface;
2. every piece and every patch in Bezier form (blossoms: de Boor's algorithm with the
   ends of the piece as arguments);
3. the patch's homogeneous de Casteljau algorithm run on polynomials: with
   ``A = (X - u0 W) / du`` and ``A' = (u1 W - X) / du`` (the piece's local u in
   homogeneous form, and likewise B, B' in v), each level is
   ``P[k] <- A' * P[k] + A * P[k + 1]`` with polynomial products (convolutions of
   scaled Bernstein coefficients), p levels in u, then q in v; the result is the
   homogeneous Bezier form of ``W^(p+q) S(X/W, Y/W)``, of degree N;
4. the pieces joined into one B-spline (knots of multiplicity N at the cuts).

The deviation from ``S(C(t))`` (the surface patch evaluated at the p-curve's points,
at interior samples of every piece) is measured and returned, for the edge
tolerance.

Which is used when (:func:`wfbridge.converters.brep.loops.piece_edge` and
``faces.curves3d``): this exact curve for every trim and ``scrv`` edge whose p-curve
and surface are B-splines known to wfbridge (every ``surf`` face) and whose
composed degree N is at most ``limits.brep_curve3d_exact_degree`` (at most OCCT's
``Geom_BSplineCurve`` maximum, 25: a quadratic p-curve on a bicubic surface is 12,
a cubic one 18); ``BRepLib.BuildCurve3d_s`` (an approximation within
``tolerance.brep_curve3d``) for the others: a higher composed degree, a composed
weight that is not positive, a deviation above the approximation's own tolerance,
and the edges of faces cut along a discontinuity (:mod:`.clip`), whose p-curves come
from OCCT.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wfbridge.freeform.knots import merge_knots
from wfbridge.tolerance import DEFAULT, Tolerance

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.nurbs import NurbsCurve, NurbsSurface

__all__ = ["Composed", "Patches", "compose", "surface_patches"]

#: interior samples per piece for the measured deviation
_SAMPLES = (0.25, 0.5, 0.75)



@dataclass
class Patches:
    """A surface as Bezier patches.

    Attributes:
        ku, kv: the patch boundaries (distinct knots of the valid range), (nu + 1,), (nv + 1,).
        h: homogeneous patch control points (w x, w y, w z, w), (nu, nv, p + 1, q + 1, 4).
        p, q: the degrees.
        rational: the surface has weights.
    """

    ku: np.ndarray
    kv: np.ndarray
    h: np.ndarray
    p: int
    q: int
    rational: bool


@dataclass
class Composed:
    """The exact 3D curve S(C(t)) of one edge, as B-spline data.

    Attributes:
        degree: N = d (p + q).
        knots, mults: distinct knots (the cuts) and their multiplicities.
        poles: (n, 3); weights: (n,) or None when neither C nor S is rational.
        deviation: the largest distance found between the curve and S(C(t)).
    """

    degree: int
    knots: np.ndarray
    mults: np.ndarray
    poles: np.ndarray
    weights: np.ndarray | None
    deviation: float


def _blossom_pieces(knots: np.ndarray, h: np.ndarray, p: int, breaks: np.ndarray,
                    ) -> np.ndarray:
    """Bezier control points (m, p + 1, *D) of the B-spline of degree p with poles h
    (n, *D) on each [breaks[i], breaks[i + 1]] (inside one knot span each): point j is
    the blossom at (a, .., a, b, .., b) (p - j times a), by de Boor's algorithm."""
    a, b = breaks[:-1], breaks[1:]
    m = a.size
    if p == 0:
        spans = _spans(knots, p, 0.5 * (a + b))
        return h[spans][:, None].copy()
    spans = _spans(knots, p, 0.5 * (a + b))
    tail = h.shape[1:]
    # d[s, j, l]: the p + 1 poles of span s, once for each blossom j
    idx = spans[:, None] - p + np.arange(p + 1)
    d = np.broadcast_to(h[idx][:, None], (m, p + 1, p + 1) + tail).copy()
    tt = knots[spans[:, None] - p + 1 + np.arange(2 * p)]          # (m, 2p)
    j = np.arange(p + 1)
    extra = (None,) * len(tail)
    for r in range(1, p + 1):
        # argument r of blossom j: a for the first p - j levels, b after
        x = np.where(r <= p - j, a[:, None], b[:, None])            # (m, p + 1)
        left = tt[:, r - 1:p]                                       # (m, p - r + 1)
        right = tt[:, p:2 * p - r + 1]
        alpha = (x[:, :, None] - left[:, None, :]) / (right - left)[:, None, :]
        alpha = alpha[(..., *extra)]
        d[:, :, r:] = (1.0 - alpha) * d[:, :, r - 1:p] + alpha * d[:, :, r:]
    return d[:, :, p]


def _spans(knots: np.ndarray, p: int, t: np.ndarray) -> np.ndarray:
    n_poles = knots.size - p - 1
    k = np.searchsorted(knots, t, side="right") - 1
    return np.clip(k, p, n_poles - 1)


def _valid_breaks(knots: np.ndarray, p: int, tol: Tolerance) -> np.ndarray:
    n_poles = knots.size - p - 1
    kn, _ = merge_knots(knots, tol.knot)
    lo, hi = knots[p], knots[n_poles]
    return kn[(kn >= lo) & (kn <= hi)]


def surface_patches(ns: NurbsSurface, tol: Tolerance = DEFAULT) -> Patches:
    """The Bezier patches of a B-spline surface (every span of its valid range)."""
    p, q = int(ns.degree_u), int(ns.degree_v)
    ku_all = np.asarray(ns.knots_u, dtype=np.float64)
    kv_all = np.asarray(ns.knots_v, dtype=np.float64)
    poles = np.asarray(ns.poles, dtype=np.float64)
    nu, nv = poles.shape[:2]
    w = np.ones((nu, nv)) if ns.weights is None else np.asarray(ns.weights, dtype=np.float64)
    h = np.concatenate([poles[..., :3] * w[..., None], w[..., None]], axis=-1)
    ku = _valid_breaks(ku_all, p, tol)
    kv = _valid_breaks(kv_all, q, tol)
    hu = _blossom_pieces(ku_all, h, p, ku)                      # (mu, p+1, nv, 4)
    hv = _blossom_pieces(kv_all, np.moveaxis(hu, 2, 0), q, kv)  # (mv, q+1, mu, p+1, 4)
    return Patches(ku, kv, np.ascontiguousarray(hv.transpose(2, 0, 3, 1, 4)), p, q,
                   ns.weights is not None)


@functools.lru_cache(maxsize=64)
def _binom(n: int) -> np.ndarray:
    return np.array([math.comb(n, i) for i in range(n + 1)], dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _bernstein_at(n: int, s: tuple[float, ...]) -> np.ndarray:
    """Bernstein basis of degree n at the parameters s, (len(s), n + 1)."""
    x = np.array(s)[:, None]
    k = np.arange(n + 1)
    return _binom(n) * x ** k * (1.0 - x) ** (n - k)


@functools.lru_cache(maxsize=256)
def _antidiagonal(a: int, b: int, na: int, nb: int) -> np.ndarray:
    """0/1 matrix summing the products x[i, j] y[k, l] (x: a x na, y: b x nb, flattened
    pairs) into z[i + k, j + l] ((a + b - 1) x (na + nb - 1), flattened): the product of
    polynomials in two variables, here (lambda, s), in scaled Bernstein form."""
    out = np.zeros((a * na * b * nb, (a + b - 1) * (na + nb - 1)))
    ncol = na + nb - 1
    for i in range(a):
        for j in range(na):
            for k in range(b):
                for m in range(nb):
                    row = ((i * na + j) * b + k) * nb + m
                    out[row, (i + k) * ncol + j + m] = 1.0
    return out


def _power(z1: np.ndarray, p: int, d: int) -> np.ndarray:
    """(lambda A + A')^p for z1 = [A', A] (m, 2, d + 1) in scaled Bernstein form: the
    coefficients of lambda^k, (m, p + 1, d p + 1) = C(p, k) A^k A'^(p - k)."""
    m = z1.shape[0]
    if p == 0:
        return np.ones((m, 1, 1))
    z = z1.reshape(m, -1)
    flat1 = z
    for r in range(1, p):
        prod = (z[:, :, None] * flat1[:, None, :]).reshape(m, -1)
        z = prod @ _antidiagonal(r + 1, 2, r * d + 1, d + 1)
    return z.reshape(m, p + 1, p * d + 1)


def _crossings(q: np.ndarray, lines: np.ndarray, coord: int, d: int, tol: Tolerance
               ) -> tuple[np.ndarray, np.ndarray]:
    """(piece index, local s) where Bezier pieces q (m, d + 1, 3) cross the knot lines
    ``X_coord / W = k`` (k in ``lines``) strictly inside (0, 1)."""
    none = np.zeros(0, dtype=np.int64), np.zeros(0)
    if lines.size == 0:
        return none
    g = q[:, None, :, coord] - lines[None, :, None] * q[:, None, :, 2]   # (m, nk, d+1)
    cand = (g.min(axis=2) < 0.0) & (g.max(axis=2) > 0.0)
    if not cand.any():
        return none
    piece, _ = np.nonzero(cand)
    g = g[cand]
    g = g / np.abs(g).max(axis=1, keepdims=True)
    if d <= 2:
        rows, s = _low_roots(g, d)
        return piece[rows], s
    c = g * _binom(d)                # P(x) = sum c_j x^j, x = s / (1 - s)
    flip = np.abs(c[:, 0]) > np.abs(c[:, -1])
    c[flip] = c[flip, ::-1]          # solve in y = 1 / x where the constant term is larger
    roots = _poly_roots(c, tol.brep_root_lead)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = ((np.abs(roots.imag) <= tol.brep_root_imag * (1.0 + np.abs(roots.real)))
              & (roots.real > 0.0))
        x = np.where(ok, roots.real, 1.0)
        x = np.where(flip[:, None], 1.0 / x, x)
    rows, cols = np.nonzero(ok)
    s = (x / (1.0 + x))[rows, cols]
    gr = g[rows]
    k = np.arange(d + 1)
    km = np.arange(d)
    for _ in range(2):               # Newton on the Bernstein form
        t, u = s[:, None], 1.0 - s[:, None]
        f = np.sum(gr * _binom(d) * t ** k * u ** (d - k), axis=1)
        df = d * np.sum((gr[:, 1:] - gr[:, :-1]) * _binom(d - 1) * t ** km * u ** (d - 1 - km),
                        axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(df != 0.0, f / df, 0.0)
        s = np.clip(s - step, 0.0, 1.0)
    return piece[rows], s


def _low_roots(g: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(row, s) of the roots in [0, 1] of Bernstein polynomials g (n, d + 1) of degree
    1 or 2 (each row with a sign change), in closed form: the larger root by the
    stable quadratic formula, the other from the product of the roots."""
    if d == 1:
        s = g[:, 0] / (g[:, 0] - g[:, 1])
        return np.arange(len(g)), s
    g0, g1, g2 = g[:, 0], g[:, 1], g[:, 2]
    a = g0 - 2.0 * g1 + g2                # a s^2 + b s + c
    b = 2.0 * (g1 - g0)
    c = g0
    disc = np.maximum(b * b - 4.0 * a * c, 0.0)
    qq = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(a != 0.0, qq / a, np.nan)
        r2 = np.where(qq != 0.0, c / qq, np.nan)
    r = np.stack([r1, r2], axis=1)
    ok = (r >= 0.0) & (r <= 1.0)
    rows, cols = np.nonzero(ok)
    return rows, r[rows, cols]


def _poly_roots(c: np.ndarray, lead: float) -> np.ndarray:
    """Roots of sum_j c[:, j] x^j by the eigenvalues of the companion matrices, (n, d);
    NaN where a polynomial has fewer."""
    n, dp1 = c.shape
    d = dp1 - 1
    out = np.full((n, d), np.nan, dtype=np.complex128)
    full = np.abs(c[:, -1]) > lead
    for i in np.nonzero(~full)[0]:   # a lower degree (both ends on the line): rare
        r = np.roots(c[i, ::-1])
        out[i, :r.size] = r
    if not full.any():
        return out
    c = c[full]
    if d == 1:
        out[full] = -c[:, :1] / c[:, 1:]
        return out
    comp = np.zeros((c.shape[0], d, d))
    comp[:, 0, :] = -c[:, -2::-1] / c[:, -1:]
    comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
    out[full] = np.linalg.eigvals(comp)
    return out


def compose(pat: Patches, nc: NurbsCurve, lo: float, hi: float, max_degree: int,
            tol: Tolerance = DEFAULT) -> Composed | None:
    """The exact 3D curve S(C(t)), t in [lo, hi], of the p-curve ``nc`` (2D, in the
    surface's parameters) on the surface of ``pat``; None when its degree d (p + q)
    would exceed ``max_degree`` or a composed weight is not positive (the caller
    approximates instead)."""
    d = int(nc.degree)
    p, q_ = pat.p, pat.q
    n_deg = d * (p + q_)
    if not 1 <= n_deg <= max_degree or d < 1 or not lo < hi:
        return None
    knots = np.asarray(nc.knots, dtype=np.float64)
    poles = np.asarray(nc.poles, dtype=np.float64)
    if nc.weights is None:
        hc = np.ones((len(poles), 3))
        hc[:, :2] = poles[:, :2]
    else:
        w = np.asarray(nc.weights, dtype=np.float64)
        hc = np.empty((len(poles), 3))
        hc[:, :2] = poles[:, :2] * w[:, None]
        hc[:, 2] = w
    eps = tol.brep_parameter_exact * max(1.0, abs(lo), abs(hi))
    inner = knots[(knots > lo + eps) & (knots < hi - eps)]
    breaks = np.unique(np.concatenate([[lo], inner, [hi]]))
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > eps])]
    breaks[-1] = hi
    q = _blossom_pieces(knots, hc, d, breaks)                        # (m, d + 1, 3)
    pu, su = _crossings(q, pat.ku[1:-1], 0, d, tol)
    pv, sv = _crossings(q, pat.kv[1:-1], 1, d, tol)
    if pu.size or pv.size:
        piece = np.concatenate([pu, pv])
        s = np.concatenate([su, sv])
        t = np.unique(np.concatenate(
            [breaks, breaks[piece] + s * (breaks[piece + 1] - breaks[piece])]))
        t = t[np.concatenate([[True], np.diff(t) > eps])]
        t[-1] = hi
        q = _blossom_pieces(knots, hc, d, t)                         # (M, d + 1, 3)
    else:
        t = breaks
    m_ = q.shape[0]
    mid = _bernstein_at(d, (0.5,))[0] @ q                            # (M, 3)
    iu = np.clip(np.searchsorted(pat.ku, mid[:, 0] / mid[:, 2], side="right") - 1, 0,
                 pat.ku.size - 2)
    iv = np.clip(np.searchsorted(pat.kv, mid[:, 1] / mid[:, 2], side="right") - 1, 0,
                 pat.kv.size - 2)
    bd = _binom(d)
    x, y, wq = q[:, :, 0], q[:, :, 1], q[:, :, 2]
    u0, u1 = pat.ku[iu, None], pat.ku[iu + 1, None]
    v0, v1 = pat.kv[iv, None], pat.kv[iv + 1, None]
    zu = np.empty((m_, 2, d + 1))
    zu[:, 1] = (x - u0 * wq) * (bd / (u1 - u0))
    zu[:, 0] = (u1 * wq - x) * (bd / (u1 - u0))
    zv = np.empty((m_, 2, d + 1))
    zv[:, 1] = (y - v0 * wq) * (bd / (v1 - v0))
    zv[:, 0] = (v1 * wq - y) * (bd / (v1 - v0))
    e = _power(zu, p, d)                                             # (M, p+1, dp+1)
    f = _power(zv, q_, d)                                            # (M, q+1, dq+1)
    h = pat.h[iu, iv]                                                # (M, p+1, q+1, 4)
    g = np.swapaxes(e, 1, 2) @ h.reshape(m_, p + 1, -1)              # (M, dp+1, (q+1)4)
    # sum over l of G[i, l] F[l, j], placed at i + j
    g = np.swapaxes(g.reshape(m_, d * p + 1, q_ + 1, 4), 2, 3)       # (M, dp+1, 4, q+1)
    o = (g.reshape(m_, -1, q_ + 1) @ f).reshape(m_, d * p + 1, 4, d * q_ + 1)
    o = np.swapaxes(o, 2, 3).reshape(m_, -1, 4)                      # (M, (dp+1)(dq+1), 4)
    hh = _diag_sum(d * p + 1, d * q_ + 1).T @ o
    hh /= _binom(n_deg)[None, :, None]                               # (M, N+1, 4)
    if not np.all(hh[:, :, 3] > 0.0):
        return None
    # joined: the shared end of consecutive pieces is their (homogeneous) mean
    ends = 0.5 * (hh[:-1, -1] + hh[1:, 0])
    hh[:-1, -1] = ends
    hh[1:, 0] = ends
    allh = np.concatenate([hh[:, :-1].reshape(-1, 4), hh[-1:, -1]])
    wts = allh[:, 3]
    pts = allh[:, :3] / wts[:, None]
    mults = np.full(t.size, n_deg, dtype=np.int64)
    mults[0] = mults[-1] = n_deg + 1
    dev = _deviation(pat, q, hh, iu, iv)
    rational = pat.rational or nc.weights is not None
    return Composed(n_deg, t, mults, pts, wts if rational else None, dev)


@functools.lru_cache(maxsize=256)
def _diag_sum(na: int, nb: int) -> np.ndarray:
    """0/1 matrix (na nb, na + nb - 1): entry (i nb + j, i + j) is 1."""
    out = np.zeros((na * nb, na + nb - 1))
    i, j = np.meshgrid(np.arange(na), np.arange(nb), indexing="ij")
    out[(i * nb + j).ravel(), (i + j).ravel()] = 1.0
    return out


def _deviation(pat: Patches, q: np.ndarray, hh: np.ndarray, iu: np.ndarray,
               iv: np.ndarray) -> float:
    """The largest distance, at interior samples of every piece, between the composed
    curve and the surface patch evaluated at the p-curve's point."""
    d = q.shape[1] - 1
    n_deg = hh.shape[1] - 1
    uvw = np.einsum("sj,mjc->msc", _bernstein_at(d, _SAMPLES), q)
    u = uvw[:, :, 0] / uvw[:, :, 2]
    v = uvw[:, :, 1] / uvw[:, :, 2]
    su = (u - pat.ku[iu, None]) / (pat.ku[iu + 1] - pat.ku[iu])[:, None]
    sv = (v - pat.kv[iv, None]) / (pat.kv[iv + 1] - pat.kv[iv])[:, None]
    bu = _bernstein(pat.p, su)
    bv = _bernstein(pat.q, sv)
    sh = np.einsum("msk,msl,mklc->msc", bu, bv, pat.h[iu, iv])
    surf = sh[..., :3] / sh[..., 3:]
    ch = np.einsum("sj,mjc->msc", _bernstein_at(n_deg, _SAMPLES), hh)
    curve = ch[..., :3] / ch[..., 3:]
    return float(np.max(np.linalg.norm(curve - surf, axis=-1)))


def _bernstein(n: int, s: np.ndarray) -> np.ndarray:
    """Bernstein basis of degree n at the parameters s (any shape), (*s.shape, n + 1)."""
    x = s[..., None]
    k = np.arange(n + 1)
    return _binom(n) * x ** k * (1.0 - x) ** (n - k)
