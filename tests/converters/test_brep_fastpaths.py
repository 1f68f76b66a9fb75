"""The B-rep build's lean paths give the numbers of the general ones, bit for bit:
``reparam.restrict_curve`` against ``NurbsCurve.restrict``, the batched trim samples
against one evaluation per piece, the vectorised knot refinement against one linspace
per span."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from tests.helpers import ROOT
from wfbridge.diagnostics import FreeformError
from wfbridge.freeform.nurbs import NurbsCurve
from wfbridge.tolerance import DEFAULT

pytest.importorskip("OCP")

from wfbridge.converters.cadexport.brep import loops, reparam, samples  # noqa: E402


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
    fast = 0
    for _ in range(600):
        nc = _random_curve(rng)
        lo, hi = nc.range
        if rng.random() < 0.5:       # cut at the curve's own knots: no knot inside a piece
            cuts = np.unique(nc.knots[(nc.knots > lo) & (nc.knots < hi)])
        else:
            cuts = np.sort(rng.uniform(lo, hi, int(rng.integers(1, 6))))
        ends = list(zip([lo, *cuts], [*cuts, hi], strict=True))
        if rng.random() < 0.5:
            ends = [(b, a) for a, b in reversed(ends)]
        extra = tuple(map(float, rng.uniform(lo - 0.1, hi + 0.1, 2)))
        params = samples.sample_params_many(nc, ends, 16)
        got, at_extra = samples.sample_many([(nc, ends, extra)], 16)[0]
        knots = np.asarray(nc.knots)
        fast += len(ends) > 1 and not any(np.any((knots > min(e)) & (knots < max(e)))
                                          for e in ends)
        for (a, b), t, uv in zip(ends, params, got, strict=True):
            want_t = samples.sample_params(nc, a, b, 16)
            assert t.shape == want_t.shape and np.array_equal(t, want_t)
            want = np.asarray(nc.evaluate(want_t))[:, :2]
            assert uv.shape == want.shape and np.array_equal(uv, want)
        assert np.array_equal(at_extra, np.asarray(nc.evaluate(list(extra)))[:, :2])
    assert fast > 100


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


# ------------------------------------------------------- p-curve pieces of compose_many


def _cuts_one(values, lo, hi, eps):
    """The cuts of one job as compose.py made them one job at a time."""
    t = np.unique(np.concatenate([[lo, hi], values[(values > lo + eps) & (values < hi - eps)]]))
    t = t[np.concatenate([[True], np.diff(t) > eps])]
    t[-1] = hi
    return t


def _gather_one(knots, hc, t, d):
    """The Bezier pieces of one job's p-curve between its cuts, one job at a time."""
    from wfbridge.converters.cadexport.brep.compose import _spans
    from wfbridge.converters.cadexport.brep.compose_pieces import blossom

    a, b = t[:-1], t[1:]
    spans = _spans(knots, d, 0.5 * (a + b))
    return blossom(hc[spans[:, None] - d + np.arange(d + 1)],
                   knots[spans[:, None] - d + 1 + np.arange(2 * d)], a, b, d), a, b


def test_cuts_and_pieces_of_all_jobs_are_those_of_each_job():
    from wfbridge.converters.cadexport.brep.compose import _recut
    from wfbridge.converters.cadexport.brep.compose_pieces import (
        cut_rows,
        gather_pieces,
        job_curves,
    )

    rng = np.random.default_rng(14)
    for _ in range(40):
        d = int(rng.integers(1, 4))
        curves = []
        while len(curves) < int(rng.integers(1, 30)):
            nc = _random_curve(rng)
            if nc.degree == d:
                curves.append(nc)
        lo, hi = [], []
        for nc in curves:
            k = nc.knots
            pick = sorted(rng.choice(np.concatenate([k, rng.uniform(k[0], k[-1], 3)]), 2,
                                     replace=False))
            if pick[0] == pick[1]:
                pick = [float(k[0]), float(k[-1])]
            lo.append(float(pick[0]))
            hi.append(float(pick[1]))
        lo_, hi_ = np.array(lo), np.array(hi)
        eps = DEFAULT.brep_parameter_exact * np.maximum(1.0, np.maximum(abs(lo_), abs(hi_)))
        jc = job_curves(curves, d)
        cuts = cut_rows(jc.knots, lo_, hi_, eps)
        want = [_cuts_one(np.asarray(nc.knots), lo[j], hi[j], float(eps[j]))
                for j, nc in enumerate(curves)]
        for j in range(len(curves)):
            assert np.array_equal(cuts.row(j), want[j])
        # extra cuts on some jobs (the surface knot lines they cross)
        jobs_x = rng.integers(0, len(curves), int(rng.integers(1, 10)))
        tc = rng.uniform(lo_[jobs_x], hi_[jobs_x])
        cuts = _recut(cuts, tc, jobs_x, lo_, hi_, eps)
        for j in np.unique(jobs_x):
            want[j] = _cuts_one(np.concatenate([want[j], tc[jobs_x == j]]), lo[j], hi[j],
                                float(eps[j]))
        bez, a, b, owner = gather_pieces(jc, cuts)
        for j, nc in enumerate(curves):
            assert np.array_equal(cuts.row(j), want[j])
            hc = np.ones((len(nc.poles), 3))
            w = np.ones(len(nc.poles)) if nc.weights is None else nc.weights
            hc[:, :2] = nc.poles[:, :2] * (w[:, None] if nc.weights is not None else 1.0)
            if nc.weights is not None:
                hc[:, 2] = w
            wb, wa, wbb = _gather_one(np.asarray(nc.knots), hc, want[j], d)
            assert np.array_equal(bez[owner == j], wb)
            assert np.array_equal(a[owner == j], wa) and np.array_equal(b[owner == j], wbb)


def test_composed_curves_of_all_jobs_at_once_are_those_of_each_job():
    import wfbridge
    from wfbridge.converters.cadexport.brep.compose import compose, compose_many, surface_patches

    sys.path.insert(0, str(ROOT / "bench"))
    import bench_brep

    text, _ = bench_brep.generate(12, seed=5)
    doc = wfbridge.loads(text)
    jobs = []
    for s, c in zip(doc.surfaces, doc.curves2d, strict=True):
        pat = surface_patches(s.to_nurbs())
        nc = c.to_nurbs()
        for lo, hi in ((0.0, 4.0), (0.0, 1.0), (1.0, 2.0), (0.5, 3.25)):
            jobs.append((pat, nc.restrict(lo, hi) if (lo, hi) != (0.0, 4.0) else nc, lo, hi))
    many = compose_many(jobs, 25)
    for job, got in zip(jobs, many, strict=True):
        one = compose(*job, 25)
        assert got is not None and one is not None
        assert got.degree == one.degree and got.deviation == one.deviation
        for x, y in ((got.knots, one.knots), (got.mults, one.mults), (got.poles, one.poles),
                     (got.weights, one.weights)):
            assert np.array_equal(x, y)


def test_kept_knot_arrays_are_copied_by_occt():
    """The OCCT knot arrays kept across curves (kernel._knot_arrays, reparam._insertion)
    are copied into each curve: refining one curve leaves the next one, and the kept
    arrays, as they were."""
    from wfbridge.converters.cadexport.brep import kernel

    nc = NurbsCurve(2, np.array([0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]),
                    np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
                    np.array([1.0, 0.7, 1.3, 1.0]), (0.0, 1.0))
    first = kernel.curve_to_occ(nc, DEFAULT, dim=2)
    reparam.refine_knots(first, 3, DEFAULT)
    second = kernel.curve_to_occ(nc, DEFAULT, dim=2)
    assert first.NbKnots() == 3 + 3 * 2 and second.NbKnots() == 3
    assert [second.Knot(i) for i in (1, 2, 3)] == [0.0, 0.5, 1.0]
    reparam.refine_knots(second, 3, DEFAULT)
    assert [first.Knot(i) for i in range(1, 10)] == [second.Knot(i) for i in range(1, 10)]
    kn, m = kernel._knot_arrays(nc.knots.tobytes(), DEFAULT.knot)
    assert [kn.Value(i) for i in (1, 2, 3)] == [0.0, 0.5, 1.0]
    assert [m.Value(i) for i in (1, 2, 3)] == [3, 1, 3]


def test_loop_area_is_geometry_signed_area():
    from wfbridge.geometry import signed_area

    rng = np.random.default_rng(15)
    for _ in range(500):
        n = int(rng.integers(3, 400))
        uv = rng.normal(size=(n, 2)) * 10.0 ** int(rng.integers(-6, 6))
        assert loops._signed_area(uv) == signed_area(uv)
        assert loops._signed_area(uv[::-1]) == signed_area(uv[::-1])


def test_junction_vertices_of_a_closed_loop_at_once_are_those_of_each_junction():
    """The vertices of a closed loop's junctions, all at once: at the mean of the two
    surface points, tolerance covering both, as one junction at a time."""
    from types import SimpleNamespace

    from wfbridge.converters.cadexport.brep import kernel
    from wfbridge.converters.cadexport.brep.context import TrimPiece
    from wfbridge.freeform.nurbs import NurbsSurface

    k = kernel.ocp()
    rng = np.random.default_rng(16)
    ku = np.array([0, 0, 0, 0, 0.4, 1, 1, 1, 1], float)
    ns = NurbsSurface(3, 3, ku, ku, rng.normal(size=(5, 5, 3)),
                      rng.uniform(0.5, 2.0, (5, 5)), (0.0, 1.0, 0.0, 1.0))
    rec = SimpleNamespace(geom=kernel.surface_to_occ(ns, DEFAULT))
    ctx = SimpleNamespace(tol=DEFAULT)
    for _ in range(50):
        n = int(rng.integers(1, 7))
        pieces = [TrimPiece(0, 0.0, 1.0, None, rng.uniform(0, 1, (int(rng.integers(2, 9)), 2)))
                  for _ in range(n)]
        ends = loops._surface_ends(rec, pieces)
        verts = loops._junction_vertices(ctx, rec, pieces, True, ends)
        for j, v in enumerate(verts):
            pts = []
            for q in (pieces[j - 1].uv[-1], pieces[j].uv[0]):
                p = rec.geom.Value(float(q[0]), float(q[1]))
                pts.append((p.X(), p.Y(), p.Z()))
            p3 = np.array(pts)
            mid = p3.mean(axis=0)
            spread = float(np.max(np.linalg.norm(p3 - mid, axis=1)))
            at = k.BRep_Tool.Pnt_s(v)
            assert (at.X(), at.Y(), at.Z()) == tuple(map(float, mid))
            assert k.BRep_Tool.Tolerance_s(v) == max(DEFAULT.confusion,
                                                     1.01 * spread + DEFAULT.confusion)


def test_samples_of_curves_sharing_a_knot_vector_are_those_of_each_curve():
    """sample_many over loop pieces of many curves (some sharing a knot vector, degree and
    pole layout: one basis evaluation for them) gives each curve's own evaluate."""
    rng = np.random.default_rng(17)
    for _ in range(30):
        base = _random_curve(rng)
        items = []
        for _ in range(int(rng.integers(1, 12))):
            if rng.random() < 0.7:       # the same knots and layout, other poles
                w = None if base.weights is None else rng.uniform(0.3, 2.0, len(base.poles))
                nc = NurbsCurve(base.degree, base.knots.copy(),
                                rng.normal(size=base.poles.shape), w, base.range)
            else:
                nc = _random_curve(rng)
            lo, hi = nc.range
            cuts = np.sort(rng.uniform(lo, hi, int(rng.integers(0, 4))))
            ends = list(zip([lo, *cuts], [*cuts, hi], strict=True))
            extra = tuple(map(float, rng.uniform(lo, hi, int(rng.integers(0, 3)))))
            items.append((nc, ends, extra))
        for (nc, ends, extra), (uvs, at_extra) in zip(items, samples.sample_many(items, 16),
                                                      strict=True):
            for (a, b), uv in zip(ends, uvs, strict=True):
                want = np.asarray(nc.evaluate(samples.sample_params(nc, a, b, 16)))[:, :2]
                assert np.array_equal(uv, want)
            want = np.asarray(nc.evaluate(np.asarray(extra, dtype=float)))[:, :2]
            assert at_extra.shape == (len(extra), 2) and np.array_equal(at_extra, want)


def test_patches_of_surfaces_sharing_knot_vectors_are_those_of_each_surface():
    """surface_patches_many over surfaces of a few shapes and knot vectors (those sharing
    both are gathered together) gives each surface's patches as it alone gives them."""
    from wfbridge.converters.cadexport.brep.compose import surface_patches_many
    from wfbridge.freeform.nurbs import NurbsSurface

    rng = np.random.default_rng(18)
    shapes = [(3, 2, np.array([0, 0, 0, 0, 0.4, 0.4, 1.3, 2, 2, 2, 2], float),
               np.array([-1, -1, -1, 0.5, 3, 3, 3], float)),
              (3, 3, np.array([0, 0, 0, 0, 0.5, 1, 1, 1, 1], float),
               np.array([0, 0, 0, 0, 0.5, 1, 1, 1, 1], float)),
              (1, 2, np.array([0, 0, 1, 2, 2], float), np.array([0, 0, 0, 1, 1, 1], float))]
    surfaces = []
    for _ in range(40):
        du, dv, ku, kv = shapes[int(rng.integers(0, len(shapes)))]
        if rng.random() < 0.3:          # the same shape, other knots
            ku = ku.copy()
            ku[du + 1] = ku[du + 1] + 0.01 * rng.random()
        nu, nv = len(ku) - du - 1, len(kv) - dv - 1
        w = rng.uniform(0.3, 3.0, (nu, nv)) if rng.random() < 0.7 else None
        surfaces.append(NurbsSurface(du, dv, ku, kv, rng.normal(size=(nu, nv, 3)), w,
                                     (float(ku[du]), float(ku[-du - 1]), float(kv[dv]),
                                      float(kv[-dv - 1]))))
    many = surface_patches_many(surfaces, DEFAULT)
    for ns, pat in zip(surfaces, many, strict=True):
        alone = surface_patches_many([ns], DEFAULT)[0]
        assert (pat.p, pat.q, pat.rational) == (alone.p, alone.q, alone.rational)
        for x, y in ((pat.ku, alone.ku), (pat.kv, alone.kv), (pat.h, alone.h)):
            assert x.shape == y.shape and np.array_equal(x, y)


def test_restrictions_of_curves_alike_together_are_restrict_bit_for_bit():
    """reparam.restrict_many: curves with one knot vector and layout, restricted to one
    range together, give each curve's own restrict (an item it leaves out is None)."""
    rng = np.random.default_rng(19)
    together = 0
    for _ in range(300):
        base = _random_curve(rng)
        k = base.knots
        candidates = [*map(float, k), *rng.uniform(k[0], k[-1], 3)]
        ranges = [tuple(sorted(map(float, rng.choice(candidates, 2)))) for _ in range(3)]
        items = []
        for _ in range(int(rng.integers(1, 10))):
            w = None if base.weights is None else rng.uniform(0.3, 2.0, len(base.poles))
            nc = NurbsCurve(base.degree, base.knots.copy(), rng.normal(size=base.poles.shape),
                            w, base.range)
            if rng.random() < 0.3:
                nc.poles[0, 0] = -0.0
            items.extend((nc, u0, u1) for u0, u1 in ranges)
        for (nc, u0, u1), got in zip(items, reparam.restrict_many(items, DEFAULT),
                                     strict=True):
            if got is not None:
                together += 1
                assert _same_curve(got, nc.restrict(u0, u1, DEFAULT))
    assert together > 1000
