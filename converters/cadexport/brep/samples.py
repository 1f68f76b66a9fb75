"""The (u, v) samples of trim pieces: their parameters, and the points of every piece of
many loops evaluated together.

A loop piece is sampled between each pair of its cuts (:func:`sample_params`: at least
``limits.brep_piece_samples`` points, every inner knot). :func:`sample_many` evaluates
the samples of many loop pieces at once: those of curves with the same knot vector,
degree and pole layout share one basis evaluation (``bspline_basis`` of all their
parameters) and one combination (their homogeneous poles stacked); the points are those
of ``NurbsCurve.evaluate`` of each piece alone (the evaluation is point by point;
``tests/converters/test_brep_fastpaths.py`` compares them)."""

from __future__ import annotations

from typing import Any

import numpy as np

from wfbridge.freeform.basis import bspline_basis
from wfbridge.freeform.homogeneous import homogeneous, project

__all__ = ["sample_many", "sample_params", "sample_params_many"]

#: one loop piece to sample: (its curve, the (a, b) of its sub-pieces, extra parameters)
Item = tuple[Any, list[tuple[float, float]], tuple[float, ...]]


def sample_many(items: list[Item], fewest: int) -> list[tuple[list[np.ndarray], np.ndarray]]:
    """For each (curve, ends, extra): ((u, v) samples (m, 2) of each sub-piece, from its a
    to its b; the (u, v) (k, 2) at the ``extra`` parameters)."""
    params = [sample_params_many(nc, ends, fewest) for nc, ends, _ in items]
    flat = [np.concatenate([*ts, np.asarray(extra, dtype=np.float64)])
            for ts, (_, _, extra) in zip(params, items, strict=True)]
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, (nc, _, _) in enumerate(items):
        knots = np.asarray(nc.knots, dtype=np.float64)
        poles = np.asarray(nc.poles)
        groups.setdefault((knots.tobytes(), int(nc.degree), nc.weights is None, poles.shape,
                           poles.dtype.str), []).append(i)
    points: list[np.ndarray] = [np.empty((0, 2))] * len(items)
    for idx in groups.values():
        for i, uv in zip(idx, _evaluate_alike([items[i][0] for i in idx],
                                              [flat[i] for i in idx]), strict=True):
            points[i] = uv
    out = []
    for ts, uv in zip(params, points, strict=True):
        n = sum(t.size for t in ts)
        out.append((np.split(uv[:n], np.cumsum([t.size for t in ts[:-1]])), uv[n:]))
    return out


def _evaluate_alike(curves: list[Any], ts: list[np.ndarray]) -> list[np.ndarray]:
    """``np.asarray(nc.evaluate(t))[:, :2]`` of each curve at its t, for curves of one
    knot vector, degree and pole layout: ``NurbsCurve.evaluate``'s basis, combination
    and projection, over all of them at once."""
    if len(curves) == 1:
        return [np.asarray(curves[0].evaluate(ts[0]), dtype=np.float64)[:, :2]]
    nc = curves[0]
    t = np.concatenate(ts)
    first, vals = bspline_basis(nc.knots, nc.degree, t)
    h = np.stack([homogeneous(np.asarray(c.poles, dtype=np.float64), c.weights)
                  for c in curves])                              # (C, n, c)
    owner = np.repeat(np.arange(len(curves)), [x.size for x in ts])
    rows = h[owner[:, None], first[:, None] + np.arange(vals.shape[1])]
    pts = np.asarray(project(np.einsum("mk,mkc->mc", vals, rows), nc.rational),
                     dtype=np.float64)[:, :2]
    return np.split(pts, np.cumsum([x.size for x in ts[:-1]]))


def sample_params_many(nc: Any, ends: list[tuple[float, float]], fewest: int
                        ) -> list[np.ndarray]:
    """:func:`sample_params` of each (a, b) of ``ends``; when no knot of the curve is
    inside any of them (the pieces between its C0 knots), all in one linspace (it is
    elementwise in its ends)."""
    knots = np.asarray(nc.knots, dtype=np.float64)
    e = np.array(ends, dtype=np.float64).reshape(-1, 2)
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    m = max(fewest, 4 * (nc.degree + 1))
    if len(ends) < 2 or m < 2 or np.any((hi - lo) / (m - 1) == 0.0) or \
            np.any((knots[None, :] > lo[:, None]) & (knots[None, :] < hi[:, None])):
        return [sample_params(nc, a, b, fewest) for a, b in ends]
    rows = np.linspace(lo, hi, m, axis=1)
    if not np.all(rows[:, 1:] > rows[:, :-1]):   # np.unique would drop a point
        return [sample_params(nc, a, b, fewest) for a, b in ends]
    back = e[:, 0] > e[:, 1]
    rows[back] = rows[back, ::-1]
    rows[:, 0], rows[:, -1] = e[:, 0], e[:, 1]
    return list(rows)


def sample_params(nc: Any, a: float, b: float, fewest: int) -> np.ndarray:
    """The sample parameters of a trim piece from ``a`` to ``b``: at least ``fewest``,
    more for high degree and many knot spans, every inner knot included."""
    lo, hi = min(a, b), max(a, b)
    knots = np.asarray(nc.knots, dtype=np.float64)
    inner = knots[(knots > lo) & (knots < hi)]
    spans = len(np.unique(inner)) + 1
    m = max(fewest, 4 * (nc.degree + 1) * spans)
    t = np.unique(np.concatenate([np.linspace(lo, hi, m), inner]))
    if a > b:
        t = t[::-1]
    t[0], t[-1] = a, b
    return t
