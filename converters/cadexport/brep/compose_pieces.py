"""The p-curve side of :func:`.compose.compose_many`, for all the jobs of one degree at
once: where each job's p-curve is cut (its knots inside the edge's range, later the knot
lines of the surface it crosses) and its Bezier pieces between those cuts.

The jobs' knot vectors and homogeneous poles are stacked in padded arrays (knots padded
with +inf, so that a count of the knots at or below t is the span search of the job's
own knot vector), the cuts of every job are the rows of one padded array, and the
pieces of all the jobs are gathered in one pass, job by job and in order along each
job: the same numbers, in the same order, as cutting and gathering one job at a time
(``tests/converters/test_brep_fastpaths.py`` compares the two)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.freeform.nurbs import NurbsCurve

__all__ = ["Cuts", "JobCurves", "blossom", "cut_rows", "gather_pieces", "job_curves"]


@dataclass
class JobCurves:
    """The p-curves of J jobs of one degree d, stacked.

    Attributes:
        knots: (J, K) full knot vectors, padded with +inf.
        sizes: (J,) the length of each knot vector.
        hc: (J, n, 3) homogeneous poles (w u, w v, w), padded with zeros.
        d: the degree.
    """

    knots: np.ndarray
    sizes: np.ndarray
    hc: np.ndarray
    d: int


@dataclass
class Cuts:
    """Sorted cut parameters of J jobs: row j holds ``count[j]`` of them (its first is
    the job's lo, its last its hi), then +inf."""

    t: np.ndarray
    count: np.ndarray

    def row(self, j: int) -> np.ndarray:
        return self.t[j, :self.count[j]].copy()


def job_curves(curves: list[NurbsCurve], d: int) -> JobCurves:
    """The stacked p-curves (each of degree ``d``)."""
    sizes = [len(nc.knots) for nc in curves]
    counts = [len(nc.poles) for nc in curves]
    knots = np.full((len(curves), max(sizes)), np.inf)
    hc = np.zeros((len(curves), max(counts), 3))
    hc[:, :, 2] = 1.0
    for j, nc in enumerate(curves):
        knots[j, :sizes[j]] = nc.knots
        poles = np.asarray(nc.poles, dtype=np.float64)
        if nc.weights is None:
            hc[j, :counts[j], :2] = poles[:, :2]
        else:
            w = np.asarray(nc.weights, dtype=np.float64)
            hc[j, :counts[j], :2] = poles[:, :2] * w[:, None]
            hc[j, :counts[j], 2] = w
    return JobCurves(knots, np.array(sizes), hc, d)


def cut_rows(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, eps: np.ndarray) -> Cuts:
    """For each row j: the sorted distinct parameters lo[j], hi[j] and those of
    ``values[j]`` (any width, NaN or inf where a row has fewer) strictly inside
    (lo + eps, hi - eps), none closer than eps[j] to the one before it, the last one
    hi[j] (``np.unique`` of them, then ``np.diff > eps``, row by row)."""
    lo_, hi_, eps_ = lo[:, None], hi[:, None], eps[:, None]
    with np.errstate(invalid="ignore"):
        inside = (values > lo_ + eps_) & (values < hi_ - eps_)
    rows = np.sort(np.concatenate([lo_, hi_, np.where(inside, values, np.inf)], axis=1),
                   axis=1)
    with np.errstate(invalid="ignore"):
        # a repeated value has a difference 0 (eps >= 0): dropped, as np.unique drops it
        keep = np.concatenate([np.ones_like(lo_, dtype=bool), np.diff(rows, axis=1) > eps_],
                              axis=1) & np.isfinite(rows)
    count = keep.sum(axis=1)
    width = int(count.max()) if count.size else 0
    col = np.cumsum(keep, axis=1) - 1
    t = np.full((rows.shape[0], max(width, 2)), np.inf)
    r, c = np.nonzero(keep)
    t[r, col[r, c]] = rows[r, c]
    t[np.arange(t.shape[0]), count - 1] = hi
    return Cuts(t, count)


def gather_pieces(jc: JobCurves, cuts: Cuts
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bezier pieces (m, d + 1, 3) of every job's p-curve between its cuts, with the
    piece bounds a, b and the job of each piece (jobs in order, pieces along each)."""
    d = jc.d
    valid = np.arange(cuts.t.shape[1] - 1)[None, :] < (cuts.count - 1)[:, None]
    owner, col = np.nonzero(valid)
    a = cuts.t[owner, col]
    b = cuts.t[owner, col + 1]
    mid = 0.5 * (a + b)
    kn = jc.knots[owner]
    size = jc.sizes[owner]
    # searchsorted(knots, mid, "right") - 1 of each job's own knots (a NaN at the end)
    above = (kn > mid[:, None]) & (np.arange(kn.shape[1])[None, :] < size[:, None])
    spans = np.minimum(np.maximum(size - np.sum(above, axis=1) - 1, d), size - d - 2)
    polys = jc.hc[owner[:, None], spans[:, None] - d + np.arange(d + 1)]
    tts = np.take_along_axis(kn, spans[:, None] - d + 1 + np.arange(2 * d), axis=1)
    return blossom(polys, tts, a, b, d), a, b, owner


def blossom(poly: np.ndarray, tt: np.ndarray, a: np.ndarray, b: np.ndarray, d: int
            ) -> np.ndarray:
    """Bezier control points of the polynomial pieces with de Boor points ``poly``
    (m, d + 1, D) and knots ``tt`` (m, 2d) on [a, b]: point j is the blossom at
    (a, .., a, b, .., b) (d - j times a)."""
    m = poly.shape[0]
    dd = np.broadcast_to(poly[:, None], (m, d + 1) + poly.shape[1:]).copy()
    j = np.arange(d + 1)
    for r in range(1, d + 1):
        x = np.where(r <= d - j, a[:, None], b[:, None])             # (m, d + 1)
        left = tt[:, r - 1:d]
        right = tt[:, d:2 * d - r + 1]
        alpha = ((x[:, :, None] - left[:, None, :]) / (right - left)[:, None, :])[..., None]
        dd[:, :, r:] = (1.0 - alpha) * dd[:, :, r - 1:d] + alpha * dd[:, :, r:]
    return dd[:, :, d]
