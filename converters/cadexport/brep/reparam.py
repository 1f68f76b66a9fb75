"""Exact re-parametrisations of trim p-curves and edge curves for the clients' fixed-order
integration: the C0 corners where an edge must end, and a Moebius (linear rational)
re-parametrisation that makes the end weights of a rational piece 1.

For a clamped NURBS of degree p on [a, b] and the map u = f(s) that fixes a and b,
with t = (s - a) / (b - a), x = (u - a) / (b - a) and x = lam t / (1 - t + lam t),
the same curve in s has the knots s_j = f^-1(u_j) and the weights
w_i * prod_{j=i+1..i+p} D(s_j), D(s) = 1 - t + lam t (D(a) = 1, D(b) = lam).
lam = (w_0 / w_n) ** (1 / p) gives equal end weights; dividing by w_0 makes them 1.
The end parameters do not move, so the vertices, the ``sp`` and ``con`` split points
(always edge ends) and the face's parameters are unchanged; only the parameter inside
one edge is remapped, consistently for its p-curve and its 3D curve (built from it)."""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from wfbridge.freeform.homogeneous import cartesian, homogeneous
from wfbridge.freeform.knots import merge_knots
from wfbridge.freeform.nurbs import NurbsCurve
from wfbridge.tolerance import DEFAULT, Tolerance

from .kernel import int_array, is_kernel_error, real_array

__all__ = ["corner_params", "normalise_end_weights", "refine_knots", "refine_surface",
           "restrict_curve", "restrict_many"]


def corner_params(nc: NurbsCurve, tol: Tolerance = DEFAULT, *,
                  every_c0: bool = False) -> list[float]:
    """Interior knots inside the curve's range where it has a corner: multiplicity above
    the degree (a jump), or equal to it (the curve passes through pole P[j-1], j the
    knot's first index) with one-sided tangents P[j-1] - P[j-2] and P[j] - P[j-1] whose
    directions differ by more than ``tol.brep_corner`` (1 - cos of the angle; a
    zero-length leg counts as a corner). A C0 knot where the curve is smooth (G1, as
    the spec's bezier curve with collinear poles) is not a corner, unless ``every_c0``:
    trim p-curves end an edge at every C0 knot, smooth or not, because the clients'
    fixed-order area integration over an edge is exact only where the edge's curve is
    one polynomial piece at most C1-joined (a G1 knot inside a trim edge left a curved
    test trim 2e-3 off with OCCT's default integration, 1e-16 when split)."""
    u0, u1 = nc.range
    lo, hi = min(u0, u1), max(u0, u1)
    knots = np.asarray(nc.knots, dtype=np.float64)
    kn, mult = merge_knots(knots, tol.knot)
    eps = tol.brep_parameter * max(1.0, abs(lo), abs(hi))
    p = int(nc.degree)
    poles = np.asarray(nc.poles, dtype=np.float64)
    out = []
    for k, m in zip(kn, mult, strict=True):
        if m < p or not lo + eps < k < hi - eps:
            continue
        j = int(np.argmin(np.abs(knots - k)))
        while j > 0 and abs(knots[j - 1] - k) <= eps:
            j -= 1
        if every_c0 or m > p or j < 2 or j >= len(poles):
            out.append(float(k))
            continue
        a = poles[j - 1] - poles[j - 2]
        b = poles[j] - poles[j - 1]
        na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        if na <= tol.brep_tiny or nb <= tol.brep_tiny or \
                1.0 - float(a @ b) / (na * nb) > tol.brep_corner:
            out.append(float(k))
    return out


def restrict_curve(nc: NurbsCurve, u0: float, u1: float, tol: Tolerance = DEFAULT
                   ) -> NurbsCurve:
    """``nc.restrict(u0, u1, tol)``, the same numbers, with less overhead a call: the same
    snapping, Boehm insertions (the same arithmetic, on Python floats: a trim p-curve
    has a few poles) and slicing as ``wfbridge.freeform.knots.restrict_axis``. A curve
    with a knot that is not finite, a zero weight, and every case ``restrict`` raises for
    are left to it."""
    kl = np.asarray(nc.knots, dtype=np.float64).tolist()
    p = nc.degree
    n_poles = len(kl) - p - 1
    if not kl or n_poles < 1 or not all(map(math.isfinite, kl)):
        return nc.restrict(u0, u1, tol)
    lo, hi = kl[p], kl[n_poles]
    scale = tol.knot * max(1.0, max(map(abs, kl)))
    a, b = _snap(kl, float(u0), scale), _snap(kl, float(u1), scale)
    eps = tol.knot * max(1.0, abs(lo), abs(hi))
    if not a < b or a < lo - eps or b > hi + eps:
        return nc.restrict(u0, u1, tol)
    a, b = max(a, lo), min(b, hi)
    h = homogeneous(np.asarray(nc.poles, dtype=np.float64), nc.weights).tolist()
    try:
        for u in (a, b):
            while kl.count(u) < p + 1:
                kl, h = _insert_knot(kl, h, p, u)
    except ZeroDivisionError:
        return nc.restrict(u0, u1, tol)
    first = bisect.bisect_right(kl, a) - 1 - p
    last = bisect.bisect_left(kl, b)
    hh = np.array(h[first:last], dtype=np.float64)
    if nc.rational and not np.all(hh[:, -1] != 0.0):
        return nc.restrict(u0, u1, tol)
    poles, w = cartesian(hh, nc.rational)
    return NurbsCurve(nc.degree, np.array(kl[first:last + p + 1], dtype=np.float64), poles, w,
                      (float(u0), float(u1)))


def restrict_many(items: list[tuple[NurbsCurve, float, float]], tol: Tolerance = DEFAULT
                  ) -> list[NurbsCurve | None]:
    """:func:`restrict_curve` of each (curve, u0, u1), those of curves with one knot
    vector, degree and pole layout restricted to one range together (the same snapping
    and knot insertions, the pole arithmetic on their stacked poles: the same numbers);
    None for an item left to :func:`restrict_curve` (alone in its group, or a case it
    hands to ``restrict``)."""
    out: list[NurbsCurve | None] = [None] * len(items)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, (nc, u0, u1) in enumerate(items):
        poles = np.asarray(nc.poles)
        groups.setdefault((np.asarray(nc.knots, dtype=np.float64).tobytes(), nc.degree,
                           nc.weights is None, poles.shape, poles.dtype.str,
                           np.float64(u0).tobytes(), np.float64(u1).tobytes()), []).append(i)
    for idx in groups.values():
        if len(idx) > 1:
            _, u0, u1 = items[idx[0]]
            got = _restrict_alike([items[i][0] for i in idx], u0, u1, tol)
            if got is not None:
                for i, c in zip(idx, got, strict=True):
                    out[i] = c
    return out


def _restrict_alike(curves: list[NurbsCurve], u0: float, u1: float, tol: Tolerance
                    ) -> list[NurbsCurve] | None:
    nc = curves[0]
    kl = np.asarray(nc.knots, dtype=np.float64).tolist()
    p = nc.degree
    n_poles = len(kl) - p - 1
    if not kl or n_poles < 1 or not all(map(math.isfinite, kl)):
        return None
    lo, hi = kl[p], kl[n_poles]
    scale = tol.knot * max(1.0, max(map(abs, kl)))
    a, b = _snap(kl, float(u0), scale), _snap(kl, float(u1), scale)
    eps = tol.knot * max(1.0, abs(lo), abs(hi))
    if not a < b or a < lo - eps or b > hi + eps:
        return None
    a, b = max(a, lo), min(b, hi)
    h = np.stack([homogeneous(np.asarray(c.poles, dtype=np.float64), c.weights)
                  for c in curves])
    try:
        for u in (a, b):
            while kl.count(u) < p + 1:
                kl, h = _insert_knot_stacked(kl, h, p, u)
    except ZeroDivisionError:
        return None
    first = bisect.bisect_right(kl, a) - 1 - p
    last = bisect.bisect_left(kl, b)
    hh = h[:, first:last]
    if nc.rational and not np.all(hh[..., -1] != 0.0):
        return None
    poles, w = cartesian(hh.copy(), nc.rational)
    knots = kl[first:last + p + 1]
    return [NurbsCurve(c.degree, np.array(knots, dtype=np.float64), poles[j].copy(),
                       None if w is None else w[j].copy(), (float(u0), float(u1)))
            for j, c in enumerate(curves)]


def _span(kl: list[float], p: int, u: float) -> int:
    """The knot span a knot ``u`` is inserted into (``insert_knot``'s rule: the last
    non-empty span starting at or before u, clamped to the curve's non-empty spans)."""
    n_poles = len(kl) - p - 1
    nonempty = [s for s in range(p, n_poles) if kl[s + 1] > kl[s]] or [p]
    return min(max(bisect.bisect_right(kl, u) - 1, nonempty[0]), nonempty[-1])


def _insert_knot_stacked(kl: list[float], h: np.ndarray, p: int, u: float
                         ) -> tuple[list[float], np.ndarray]:
    """:func:`_insert_knot` of curves with the knots ``kl``, their homogeneous poles
    stacked (C, n, c): the same operations, elementwise."""
    k = _span(kl, p, u)
    new = []
    for i in range(k - p + 1, k + 1):
        alpha = (u - kl[i]) / (kl[i + p] - kl[i])
        new.append(alpha * h[:, i] + (1.0 - alpha) * h[:, i - 1])
    return (kl[:k + 1] + [u] + kl[k + 1:],
            np.concatenate([h[:, :k - p + 1], np.stack(new, axis=1), h[:, k:]], axis=1))


def _snap(kl: list[float], u: float, scale: float) -> float:
    """``wfbridge.freeform.knots.snap``: u onto the first nearest knot within ``scale``."""
    if u in kl:                        # at a knot: the first one equal to it
        return kl[kl.index(u)]
    j = min(range(len(kl)), key=lambda i: abs(kl[i] - u))
    return kl[j] if abs(kl[j] - u) <= scale else u


def _insert_knot(kl: list[float], h: list[list[float]], p: int, u: float
                 ) -> tuple[list[float], list[list[float]]]:
    """``wfbridge.freeform.knots.insert_knot`` on lists: the new poles
    ``alpha * h[i] + (1 - alpha) * h[i - 1]`` in the same order of operations."""
    k = _span(kl, p, u)
    new = []
    for i in range(k - p + 1, k + 1):
        alpha = (u - kl[i]) / (kl[i + p] - kl[i])
        new.append([alpha * x + (1.0 - alpha) * y for x, y in zip(h[i], h[i - 1], strict=True)])
    return kl[:k + 1] + [u] + kl[k + 1:], h[:k - p + 1] + new + h[k:]


def normalise_end_weights(nc: NurbsCurve, tol: Tolerance = DEFAULT) -> NurbsCurve:
    """The same rational curve with end weights 1 (the Moebius re-parametrisation of the
    module docstring) on the same range; ``nc`` itself when it is not rational, its end
    weights are already equal within ``tol.brep_weight_ratio``, or it is not clamped."""
    if nc.weights is None:
        return nc
    p = int(nc.degree)
    w = np.asarray(nc.weights, dtype=np.float64)
    kn = np.asarray(nc.knots, dtype=np.float64)
    a, b = float(kn[p]), float(kn[-p - 1])
    kl = kn.tolist()
    clamped = all(x == a for x in kl[:p + 1]) and all(x == b for x in kl[-p - 1:]) and b > a
    if not clamped or p < 1:
        return nc
    ratio = w[0] / w[-1]
    if abs(ratio - 1.0) <= tol.brep_weight_ratio:
        if w[0] == 1.0:
            return nc
        return NurbsCurve(p, kn.copy(), np.asarray(nc.poles), w / w[0], nc.range)
    lam = ratio ** (1.0 / p)
    x = (kn - a) / (b - a)
    t = x / (lam - lam * x + x)
    s = a + t * (b - a)
    s[:p + 1], s[-p - 1:] = a, b
    d = 1.0 - t + lam * t
    n = len(w)
    logw = np.log(w) + np.array([np.sum(np.log(d[i + 1:i + p + 1])) for i in range(n)])
    neww = np.exp(logw - logw[0])
    neww[0], neww[-1] = 1.0, 1.0
    return NurbsCurve(p, s, np.asarray(nc.poles), neww, nc.range)


@dataclass(frozen=True)
class _KnotTolerance:
    """The one field of a Tolerance that :func:`_refinement` reads."""

    knot: float


def _refinement(knots: list[float], per_span: int, tol: Tolerance | _KnotTolerance
                ) -> tuple[list[float], float]:
    """(the knots to insert: ``per_span`` evenly spaced ones inside every span, the
    insertion tolerance ``tol.knot * max(1, max |knot|)``); a span too short for its new
    knots to stay apart from its ends by that tolerance gets none."""
    eps = tol.knot * max(1.0, *(abs(x) for x in knots))
    kn = np.asarray(knots, dtype=np.float64)
    a, b = kn[:-1], kn[1:]
    keep = (b - a) / (per_span + 1) > eps
    if not keep.any():
        return [], eps
    # every span at once: np.linspace is elementwise in its ends, so these are the
    # values of one linspace(a, b, per_span + 2) per span, in span order
    inner = np.linspace(a[keep], b[keep], per_span + 2, axis=1)[:, 1:-1]
    return inner.ravel().tolist(), eps


def _insertion(knots: tuple[float, ...], per_span: int, tol: Tolerance
               ) -> tuple[Any, Any, float] | None:
    """:func:`_refinement` of these knots as the OCCT arrays ``InsertKnots`` takes (kept:
    the pieces of one file share a few knot vectors; OCCT copies what it inserts), or
    None when there is nothing to insert."""
    return _insertion_kept(knots, per_span, tol.knot)


@functools.lru_cache(maxsize=256)
def _insertion_kept(knots: tuple[float, ...], per_span: int, knot_tol: float
                    ) -> tuple[Any, Any, float] | None:
    new, eps = _refinement(list(knots), per_span, _KnotTolerance(knot_tol))
    if not new:
        return None
    return real_array(new), int_array([1] * len(new)), eps


def refine_knots(geom: Any, per_span: int, tol: Tolerance = DEFAULT) -> None:
    """Insert ``per_span`` evenly spaced knots into every knot span of an OCCT B-spline
    curve (2D or 3D), in place, in one ``InsertKnots`` call. Knot insertion is exact (the
    curve does not change); it gives the clients' fixed-order integration (``BRepGProp``
    without a tolerance: FreeCAD, build123d, cadquery) more intervals: the area of the
    spec's trimmed NURB goes from -6.4% to within 3e-6 with 3 knots per span."""
    if per_span <= 0:
        return
    got = _insertion(tuple(geom.Knot(i) for i in range(1, geom.NbKnots() + 1)), per_span, tol)
    if got is not None:
        geom.InsertKnots(got[0], got[1], got[2], True)


def refine_surface(geom: Any, per_span: int, tol: Tolerance = DEFAULT) -> None:
    """:func:`refine_knots` for both directions of a ``Geom_BSplineSurface``, in place
    (exact). A rational surface only: its fixed-order integration is what needs the
    intervals (the spec's rational B-spline patch: -5.5e-4 without, see docs/step.md)."""
    if per_span <= 0 or not (geom.IsURational() or geom.IsVRational()):
        return
    for nb, knot, insert, one in ((geom.NbUKnots, geom.UKnot, geom.InsertUKnots,
                                   geom.InsertUKnot),
                                  (geom.NbVKnots, geom.VKnot, geom.InsertVKnots,
                                   geom.InsertVKnot)):
        knots = [knot(i) for i in range(1, nb() + 1)]
        got = _insertion(tuple(knots), per_span, tol)
        if got is None:
            continue
        try:
            insert(got[0], got[1], got[2], True)
            continue
        except Exception as exc:  # OCCT refuses some knots (e.g. periodic surfaces):
            if not is_kernel_error(exc):  # then one at a time, as far as it goes
                raise
        for a, b in zip(knots[:-1], knots[1:], strict=True):
            for t in np.linspace(a, b, per_span + 2)[1:-1]:
                try:
                    one(float(t), 1, tol.knot * max(1.0, abs(a), abs(b)), True)
                except Exception as exc:  # the refinement only helps clients'
                    # integration, the surface stays exact without it
                    if not is_kernel_error(exc):
                        raise
                    break
