"""The B-rep build's lean paths give the numbers of the general ones, bit for bit:
``reparam.restrict_curve`` against ``NurbsCurve.restrict``, the batched trim samples
against one evaluation per piece, the vectorised knot refinement against one linspace
per span."""

from __future__ import annotations

import numpy as np
import pytest

from wfbridge.diagnostics import FreeformError
from wfbridge.nurbs import NurbsCurve
from wfbridge.tolerance import DEFAULT

pytest.importorskip("OCP")

from wfbridge.converters.brep import loops, reparam  # noqa: E402


def _same_curve(a: NurbsCurve, b: NurbsCurve) -> bool:
    def same(x, y):
        if x is None or y is None:
            return x is None and y is None
        x, y = np.asarray(x), np.asarray(y)
        return (x.dtype == y.dtype and x.shape == y.shape
                and np.array_equal(x, y, equal_nan=True)
                and np.array_equal(np.signbit(x), np.signbit(y)))
    return (a.degree == b.degree and a.range == b.range and same(a.knots, b.knots)
            and same(a.poles, b.poles) and same(a.weights, b.weights))


def _random_curve(rng) -> NurbsCurve:
    p = int(rng.integers(1, 5))
    n = int(rng.integers(p + 1, p + 8))
    inner = np.sort(rng.uniform(0.0, 1.0, n - p - 1))
    if inner.size > 1 and rng.random() < 0.5:   # a repeated knot, up to C0
        j = int(rng.integers(0, inner.size - 1))
        inner[j:j + int(rng.integers(1, p + 1))] = inner[j]
        inner = np.sort(inner)
    scale = 10.0 ** int(rng.integers(-2, 3))
    knots = np.concatenate([[0.0] * (p + 1), inner, [1.0] * (p + 1)]) * scale \
        + float(rng.normal()) * scale
    poles = rng.normal(size=(n, 2))
    poles[int(rng.integers(0, n))] = -0.0       # signed zeros must survive as they do
    weights = rng.uniform(0.3, 2.0, n) if rng.random() < 0.7 else None
    return NurbsCurve(p, knots, poles, weights, (float(knots[p]), float(knots[-p - 1])))


def test_restrict_curve_is_restrict_bit_for_bit():
    rng = np.random.default_rng(11)
    valid = 0
    for _ in range(4000):
        nc = _random_curve(rng)
        k = nc.knots
        span = float(k[-1] - k[0])
        candidates = [*map(float, k), *rng.uniform(k[0] - 0.01 * span, k[-1] + 0.01 * span, 4),
                      *(float(x) + 1e-14 for x in k[:3])]      # snapped onto a knot
        u0, u1 = sorted(map(float, rng.choice(candidates, 2)))
        if rng.random() < 0.1:
            u0, u1 = u1, u0
        try:
            want = nc.restrict(u0, u1, DEFAULT)
        except FreeformError as exc:
            with pytest.raises(FreeformError) as got:
                reparam.restrict_curve(nc, u0, u1, DEFAULT)
            assert str(got.value) == str(exc)
            continue
        valid += 1
        assert _same_curve(reparam.restrict_curve(nc, u0, u1, DEFAULT), want), (nc, u0, u1)
    assert valid > 1500


def test_batched_trim_samples_are_the_samples_of_each_piece():
    rng = np.random.default_rng(12)
    for _ in range(300):
        nc = _random_curve(rng)
        lo, hi = nc.range
        cuts = np.sort(rng.uniform(lo, hi, int(rng.integers(1, 6))))
        ends = list(zip([lo, *cuts], [*cuts, hi], strict=True))
        if rng.random() < 0.5:
            ends = [(b, a) for a, b in reversed(ends)]
        got = loops._sample_many(nc, ends, 16)
        for (a, b), uv in zip(ends, got, strict=True):
            want = loops._sample(nc, a, b, 16)
            assert uv.shape == want.shape and np.array_equal(uv, want)


def test_vectorised_knot_refinement_is_one_linspace_per_span():
    rng = np.random.default_rng(13)
    for _ in range(2000):
        n = int(rng.integers(2, 12))
        knots = np.sort(rng.normal(size=n) * 10.0 ** int(rng.integers(-3, 4)))
        if rng.random() < 0.3:
            knots[1] = knots[0]                   # an empty span gets no knots
        per_span = int(rng.integers(1, 5))
        eps = DEFAULT.knot * max(1.0, *(abs(x) for x in knots))
        want = [float(t) for a, b in zip(knots[:-1], knots[1:], strict=True)
                if (b - a) / (per_span + 1) > eps
                for t in np.linspace(a, b, per_span + 2)[1:-1]]
        assert reparam._refinement(knots.tolist(), per_span, DEFAULT) == (want, eps)
