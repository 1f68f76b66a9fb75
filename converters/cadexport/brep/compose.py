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

Which is used when (:func:`wfbridge.converters.cadexport.brep.loops.piece_edge` and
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

from .compose_pieces import Cuts, cut_rows, gather_pieces, job_curves
from .compose_pieces import blossom as _blossom

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface

__all__ = ["Composed", "Patches", "compose", "compose_many", "surface_patches",
           "surface_patches_many"]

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
    return np.minimum(np.maximum(k, p), n_poles - 1)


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


def surface_patches_many(surfaces: list[NurbsSurface], tol: Tolerance = DEFAULT
                         ) -> list[Patches]:
    """:func:`surface_patches` of every surface, vectorised over the spans of all the
    surfaces of one shape (degrees and pole counts) at once; the surfaces of one shape
    and one pair of knot vectors (often all of a file's) share their spans, their knots
    and the gathering of their poles."""
    out: list[Patches | None] = [None] * len(surfaces)
    groups: dict[tuple[int, ...], dict[tuple[bytes, bytes], list[int]]] = {}
    for i, ns in enumerate(surfaces):
        key = (int(ns.degree_u), int(ns.degree_v), *np.shape(ns.poles)[:2])
        knots = (np.asarray(ns.knots_u, dtype=np.float64).tobytes(),
                 np.asarray(ns.knots_v, dtype=np.float64).tobytes())
        groups.setdefault(key, {}).setdefault(knots, []).append(i)
    for (p, q, nu, nv), by_knots in groups.items():
        blocks = [_Block(surfaces, members, p, q, tol) for members in by_knots.values()]
        # u: the Bezier rows of every u span of every surface, (sum S mu, p + 1, nv * 4)
        hu = _blossom_blocks([(b.h.reshape(b.n, nu, nv * 4), b.ku_all, b.bu) for b in blocks],
                             p, axis=1)
        # v: every row of those along v, (sum S mu (p + 1) mv, q + 1, 4)
        rows, start = [], 0
        for b in blocks:
            n = b.n * (b.bu.size - 1)
            rows.append((hu[start:start + n].reshape(1, n * (p + 1), nv, 4), b.kv_all, b.bv))
            start += n
        hv = _blossom_blocks(rows, q, axis=2)
        start = 0
        for b in blocks:
            mu, mv = b.bu.size - 1, b.bv.size - 1
            n = b.n * mu * (p + 1) * mv
            part = hv[start:start + n].reshape(b.n, mu, p + 1, mv, q + 1, 4)
            start += n
            for s, i in enumerate(b.members):
                out[i] = Patches(b.bu.copy(), b.bv.copy(),
                                 np.ascontiguousarray(part[s].transpose(0, 2, 1, 3, 4)), p, q,
                                 surfaces[i].weights is not None)
    return [x for x in out if x is not None]


class _Block:
    """Surfaces of one shape and one pair of knot vectors: the knots, the patch breaks
    and the homogeneous poles (S, nu, nv, 4) of all of them."""

    def __init__(self, surfaces: list[NurbsSurface], members: list[int], p: int, q: int,
                 tol: Tolerance):
        first = surfaces[members[0]]
        self.members = members
        self.n = len(members)
        self.ku_all = np.asarray(first.knots_u, dtype=np.float64)
        self.kv_all = np.asarray(first.knots_v, dtype=np.float64)
        self.bu = _valid_breaks(self.ku_all, p, tol)
        self.bv = _valid_breaks(self.kv_all, q, tol)
        poles = np.stack([np.asarray(surfaces[i].poles, dtype=np.float64)[..., :3]
                          for i in members])
        w = np.stack([np.ones(poles.shape[1:3]) if surfaces[i].weights is None else
                      np.asarray(surfaces[i].weights, dtype=np.float64) for i in members])
        self.h = np.concatenate([poles * w[..., None], w[..., None]], axis=-1)


def _blossom_blocks(blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]], p: int,
                    axis: int) -> np.ndarray:
    """Bezier control points along ``axis`` (1 or 2) of every array h of the blocks
    (h, full knots, breaks) on the breaks, for every leading index (and, for axis 2,
    every row) and span: (sum of the pieces, p + 1, *rest), blocks in order, the
    leading index outer, spans inner."""
    polys, tts, los, his = [], [], [], []
    for h, kn, br in blocks:
        a, b = br[:-1], br[1:]
        spans = _spans(kn, p, 0.5 * (a + b))
        idx = spans[:, None] - p + np.arange(p + 1)                   # (m, p + 1)
        got = h[:, idx] if axis == 1 else h[:, :, idx]
        polys.append(got.reshape((-1, p + 1) + h.shape[axis + 1:]))
        lead = h.shape[0] * (h.shape[1] if axis == 2 else 1)
        tt = kn[spans[:, None] - p + 1 + np.arange(2 * p)] if p else np.zeros((a.size, 0))
        tts.append(np.tile(tt, (lead, 1)))
        los.append(np.tile(a, lead))
        his.append(np.tile(b, lead))
    poly = np.concatenate(polys)
    if p == 0:
        return poly.copy()
    return _blossom(poly, np.concatenate(tts), np.concatenate(los), np.concatenate(his), p)


@functools.lru_cache(maxsize=64)
def _binom(n: int) -> np.ndarray:
    return np.array([math.comb(n, i) for i in range(n + 1)], dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _bernstein_at(n: int, s: tuple[float, ...]) -> np.ndarray:
    """Bernstein basis of degree n at the parameters s, (len(s), n + 1)."""
    x = np.array(s)[:, None]
    k = np.arange(n + 1)
    return _binom(n) * x ** k * (1.0 - x) ** (n - k)


def _power(z1: np.ndarray, p: int, d: int) -> np.ndarray:
    """(lambda A + A')^p for z1 = [A', A] (m, 2, d + 1) in scaled Bernstein form: the
    coefficients of lambda^k, (m, p + 1, d p + 1) = C(p, k) A^k A'^(p - k). Products of
    polynomials by shifted sums (no BLAS: these arrays are small and many)."""
    m = z1.shape[0]
    z = np.ones((m, 1, 1))
    for r in range(p):
        n = r * d + 1
        new = np.zeros((m, r + 2, n + d))
        for j in range(d + 1):
            new[:, :-1, j:j + n] += z1[:, 0, j, None, None] * z
            new[:, 1:, j:j + n] += z1[:, 1, j, None, None] * z
        z = new
    return z


def _crossings(q: np.ndarray, lines: np.ndarray, coord: int, d: int, tol: Tolerance
               ) -> tuple[np.ndarray, np.ndarray]:
    """(piece index, local s) where Bezier pieces q (m, d + 1, 3) cross the knot lines
    ``X_coord / W = k`` (k in ``lines[piece]``, (m, nk), NaN for none) strictly inside
    (0, 1)."""
    none = np.zeros(0, dtype=np.int64), np.zeros(0)
    if lines.size == 0:
        return none
    g = q[:, None, :, coord] - lines[:, :, None] * q[:, None, :, 2]      # (m, nk, d+1)
    with np.errstate(invalid="ignore"):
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
    approximates instead). :func:`compose_many` of one job."""
    return compose_many([(pat, nc, lo, hi)], max_degree, tol)[0]


def compose_many(jobs: list[tuple[Patches, NurbsCurve, float, float]], max_degree: int,
                 tol: Tolerance = DEFAULT) -> list[Composed | None]:
    """:func:`compose` of every job (patches, p-curve, lo, hi), vectorised over all the
    pieces of the jobs of one degree signature (d, p, q) at once."""
    out: list[Composed | None] = [None] * len(jobs)
    groups: dict[tuple[int, int, int], list[int]] = {}
    for i, (pat, nc, lo, hi) in enumerate(jobs):
        d = int(nc.degree)
        if d >= 1 and 1 <= d * (pat.p + pat.q) <= max_degree and lo < hi:
            groups.setdefault((d, pat.p, pat.q), []).append(i)
    for (d, p, q), idx in groups.items():
        got = _compose_group([jobs[i] for i in idx], d, p, q, tol)
        for i, c in zip(idx, got, strict=True):
            out[i] = c
    return out


def _padded(arrays: list[np.ndarray], fill: float) -> np.ndarray:
    width = max(a.size for a in arrays)
    out = np.full((len(arrays), max(width, 1)), fill)
    for i, a in enumerate(arrays):
        out[i, :a.size] = a
    return out


def _compose_group(jobs: list[tuple[Patches, NurbsCurve, float, float]], d: int, p: int,
                   q: int, tol: Tolerance) -> list[Composed | None]:
    jc = job_curves([nc for _, nc, _, _ in jobs], d)
    lo = np.array([job[2] for job in jobs], dtype=np.float64)
    hi = np.array([job[3] for job in jobs], dtype=np.float64)
    eps = tol.brep_parameter_exact * np.maximum(1.0, np.maximum(np.abs(lo), np.abs(hi)))
    cuts = cut_rows(jc.knots, lo, hi, eps)
    pats: dict[int, int] = {}
    for pat, _, _, _ in jobs:
        pats.setdefault(id(pat), len(pats))
    plist = list({id(pat): pat for pat, _, _, _ in jobs}.values())
    pk = np.array([pats[id(pat)] for pat, _, _, _ in jobs])
    ku = _padded([pt.ku for pt in plist], np.inf)
    kv = _padded([pt.kv for pt in plist], np.inf)
    inner_u = _padded([pt.ku[1:-1] for pt in plist], np.nan)
    inner_v = _padded([pt.kv[1:-1] for pt in plist], np.nan)
    bez, a, b, owner = gather_pieces(jc, cuts)
    found = [_crossings(bez, inner_u[pk[owner]], 0, d, tol),
             _crossings(bez, inner_v[pk[owner]], 1, d, tol)]
    piece = np.concatenate([f[0] for f in found])
    if piece.size:
        s = np.concatenate([f[1] for f in found])
        cuts = _recut(cuts, a[piece] + s * (b[piece] - a[piece]), owner[piece], lo, hi, eps)
        bez, a, b, owner = gather_pieces(jc, cuts)
    m_ = bez.shape[0]
    mid = np.einsum("j,mjc->mc", _bernstein_at(d, (0.5,))[0], bez)  # (M, 3)
    kp = pk[owner]
    nbu = np.array([pt.ku.size - 1 for pt in plist])[kp]
    nbv = np.array([pt.kv.size - 1 for pt in plist])[kp]
    iu = np.minimum(np.maximum(
        np.sum(ku[kp] <= (mid[:, 0] / mid[:, 2])[:, None], axis=1) - 1, 0), nbu - 1)
    iv = np.minimum(np.maximum(
        np.sum(kv[kp] <= (mid[:, 1] / mid[:, 2])[:, None], axis=1) - 1, 0), nbv - 1)
    offsets = np.cumsum([0] + [pt.h.shape[0] * pt.h.shape[1] for pt in plist])[:-1]
    h_all = np.concatenate([pt.h.reshape(-1, p + 1, q + 1, 4) for pt in plist])
    h = h_all[offsets[kp] + iu * nbv + iv]                           # (M, p+1, q+1, 4)
    box = (ku[kp, iu], ku[kp, iu + 1], kv[kp, iv], kv[kp, iv + 1])
    hh = _composed_pieces(bez, h, box, d, p, q)                      # (M, N+1, 4)
    dev = _deviation(bez, hh, h, box, p, q)
    starts = np.concatenate([[0], np.flatnonzero(np.diff(owner)) + 1])
    positive = np.logical_and.reduceat(np.all(hh[:, :, 3] > 0.0, axis=1), starts)
    worst = np.maximum.reduceat(dev, starts)
    # joined: the shared end of consecutive pieces of one job is their (homogeneous) mean
    same = owner[:-1] == owner[1:]
    ends = 0.5 * (hh[:-1, -1] + hh[1:, 0])
    hh[:-1, -1][same] = ends[same]
    hh[1:, 0][same] = ends[same]
    n_deg = d * (p + q)
    # every job's poles: each piece's first N, then its last piece's end, all at once
    last = np.append(~same, True)
    take = np.ones((m_, n_deg + 1), dtype=bool)
    take[:, -1] = last
    allh = hh[take]
    poles = allh[:, :3] / allh[:, 3:]
    weights = allh[:, 3].copy()
    first = np.concatenate([[0], np.cumsum(np.sum(take, axis=1))])[np.append(starts, m_)]
    out: list[Composed | None] = []
    for j, (pat, nc, _, _) in enumerate(jobs):
        if not positive[j]:
            out.append(None)
            continue
        knots = cuts.row(j)
        mults = np.full(knots.size, n_deg, dtype=np.int64)
        mults[0] = mults[-1] = n_deg + 1
        rational = pat.rational or nc.weights is not None
        lo_j, hi_j = first[j], first[j + 1]
        out.append(Composed(n_deg, knots, mults, poles[lo_j:hi_j],
                            weights[lo_j:hi_j] if rational else None, float(worst[j])))
    return out


def _recut(cuts: Cuts, tc: np.ndarray, jc: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           eps: np.ndarray) -> Cuts:
    """The cuts with the crossing parameters ``tc`` of jobs ``jc`` added (the rows of
    the jobs with crossings are cut again, the others kept)."""
    rows = np.unique(jc)
    order = np.argsort(jc, kind="stable")
    jc, tc = jc[order], tc[order]
    rank = np.arange(jc.size) - np.searchsorted(jc, jc, side="left")
    extra = np.full((rows.size, int(rank.max()) + 1), np.nan)
    extra[np.searchsorted(rows, jc), rank] = tc
    new = cut_rows(np.concatenate([cuts.t[rows], extra], axis=1), lo[rows], hi[rows],
                   eps[rows])
    width = max(cuts.t.shape[1], new.t.shape[1])
    t = np.full((cuts.t.shape[0], width), np.inf)
    t[:, :cuts.t.shape[1]] = cuts.t
    t[rows] = np.inf
    t[rows, :new.t.shape[1]] = new.t
    count = cuts.count.copy()
    count[rows] = new.count
    return Cuts(t, count)


def _composed_pieces(bez: np.ndarray, h: np.ndarray, box: tuple[np.ndarray, ...], d: int,
                     p: int, q: int) -> np.ndarray:
    """Homogeneous Bezier control points (M, d (p + q) + 1, 4) of S(C(s)) on every piece
    (p-curve piece ``bez``, its patch ``h`` on ``box`` = (u0, u1, v0, v1))."""
    m_ = bez.shape[0]
    bd = _binom(d)
    u0, u1, v0, v1 = (x[:, None] for x in box)
    x, y, wq = bez[:, :, 0], bez[:, :, 1], bez[:, :, 2]
    zu = np.empty((m_, 2, d + 1))
    zu[:, 1] = (x - u0 * wq) * (bd / (u1 - u0))
    zu[:, 0] = (u1 * wq - x) * (bd / (u1 - u0))
    zv = np.empty((m_, 2, d + 1))
    zv[:, 1] = (y - v0 * wq) * (bd / (v1 - v0))
    zv[:, 0] = (v1 * wq - y) * (bd / (v1 - v0))
    e = _power(zu, p, d)                                             # (M, p+1, dp+1)
    f = _power(zv, q, d)                                             # (M, q+1, dq+1)
    g = np.einsum("mki,mklc->milc", e, h)                            # (M, dp+1, q+1, 4)
    # sum over l of G[i, l] F[l, j], placed at i + j
    o = np.einsum("milc,mlj->mijc", g, f)                            # (M, dp+1, dq+1, 4)
    hh = np.zeros((m_, d * (p + q) + 1, 4))
    for i in range(d * p + 1):
        hh[:, i:i + d * q + 1] += o[:, i]
    return hh / _binom(d * (p + q))[None, :, None]


def _deviation(bez: np.ndarray, hh: np.ndarray, h: np.ndarray,
               box: tuple[np.ndarray, ...], p: int, q: int) -> np.ndarray:
    """Per piece, the largest distance at interior samples between the composed curve
    and the surface patch evaluated at the p-curve's point."""
    d = bez.shape[1] - 1
    n_deg = hh.shape[1] - 1
    u0, u1, v0, v1 = (x[:, None] for x in box)
    uvw = np.einsum("sj,mjc->msc", _bernstein_at(d, _SAMPLES), bez)
    su = (uvw[:, :, 0] / uvw[:, :, 2] - u0) / (u1 - u0)
    sv = (uvw[:, :, 1] / uvw[:, :, 2] - v0) / (v1 - v0)
    sh = np.einsum("msl,mslc->msc", _bernstein(q, sv),
                   np.einsum("msk,mklc->mslc", _bernstein(p, su), h))
    surf = sh[..., :3] / sh[..., 3:]
    ch = np.einsum("sj,mjc->msc", _bernstein_at(n_deg, _SAMPLES), hh)
    curve = ch[..., :3] / ch[..., 3:]
    return np.max(np.linalg.norm(curve - surf, axis=-1), axis=1)


def _bernstein(n: int, s: np.ndarray) -> np.ndarray:
    """Bernstein basis of degree n at the parameters s (any shape), (*s.shape, n + 1)."""
    x = s[..., None]
    k = np.arange(n + 1)
    return _binom(n) * x ** k * (1.0 - x) ** (n - k)
