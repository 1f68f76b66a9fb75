"""Hypothesis properties: random control nets, weights, parm vectors and steps for every
type; evaluation equals the independent reference, conversion equals evaluation."""

from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.reference.freeform import (
    direction_of,
    ref_curve,
    ref_surface,
    sample_params,
    spec_range,
    specs,
)
from wfbridge.diagnostics import Code, FreeformError
from wfbridge.freeform import Direction, FreeformCurve, FreeformSurface, check_direction

# WFBRIDGE_HYPOTHESIS_SCALE=50 runs a long campaign (the default keeps the run short).
SCALE = int(os.environ.get("WFBRIDGE_HYPOTHESIS_SCALE", "1"))
FAST = settings(max_examples=150 * SCALE, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def _size(points, values) -> float:
    pts = np.asarray(points).reshape(-1, np.asarray(points).shape[-1])
    poly = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    return max(poly, float(np.abs(values).max()), 1e-300)


@FAST
@given(specs(max_degree=7, generic_bmat=False), st.booleans(), st.sampled_from([2, 3]))
def test_curve_evaluate_matches_reference_and_conversion(drawn, rational, dim):
    spec, k, seed = drawn
    rng = np.random.default_rng(seed + 1)
    pts = rng.uniform(-10, 10, size=(k, dim))
    w = rng.uniform(0.5, 2.0, size=k) if rational else None
    curve = FreeformCurve(direction_of(spec), pts, w, spec_range(spec))
    u = sample_params(spec, 12, rng)
    got = curve.evaluate(u)
    want = ref_curve(spec, pts, w, u)
    size = _size(pts, want)
    assert np.abs(got - want).max() / size <= 1e-12
    nc = curve.to_nurbs()
    u = sample_params(spec, 200, rng)
    assert np.abs(nc.evaluate(u) - curve.evaluate(u)).max() / size <= 1e-12


@FAST
@given(specs(max_degree=6), st.sampled_from([2, 3]))
def test_non_rational_generic_bmatrix_and_all_types(drawn, dim):
    """Non-rational data also with generic (random) basis matrices and steps."""
    spec, k, seed = drawn
    rng = np.random.default_rng(seed + 2)
    pts = rng.uniform(-10, 10, size=(k, dim))
    curve = FreeformCurve(direction_of(spec), pts, None, spec_range(spec))
    u = sample_params(spec, 150, rng)
    want = curve.evaluate(u)
    size = _size(pts, want)
    assert np.abs(curve.to_nurbs().evaluate(u) - want).max() / size <= 1e-12
    assert np.abs(ref_curve(spec, pts, None, u[:10]) - want[:10]).max() / size <= 1e-12


@FAST
@given(specs(max_degree=6, generic_bmat=False), st.booleans(), st.data())
def test_restrict_is_exact(drawn, rational, data):
    spec, k, seed = drawn
    rng = np.random.default_rng(seed + 3)
    lo, hi = spec_range(spec)
    a = data.draw(st.floats(lo, hi))
    b = data.draw(st.floats(lo, hi))
    if b - a < 1e-6 * (hi - lo):
        a, b = lo, hi
    pts = rng.uniform(-10, 10, size=(k, 3))
    w = rng.uniform(0.5, 2.0, size=k) if rational else None
    curve = FreeformCurve(direction_of(spec), pts, w, (a, b))
    r = curve.to_nurbs(restrict=True)
    # ends within the knot tolerance of an existing knot snap to it
    tol = 1e-10 * max(1.0, abs(lo), abs(hi))
    assert abs(r.knots[0] - a) <= tol and abs(r.knots[-1] - b) <= tol
    assert r.range == (a, b)
    u = np.concatenate([[a, b], rng.uniform(a, b, 100)])
    want = curve.evaluate(u)
    assert np.abs(r.evaluate(u) - want).max() / _size(pts, want) <= 1e-11


@settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs(max_degree=4, max_segments=2, generic_bmat=False),
       specs(max_degree=4, max_segments=2, generic_bmat=False), st.booleans())
def test_surface_matches_reference_and_conversion(drawn_u, drawn_v, rational):
    (su, nu, seed_u), (sv, nv, seed_v) = drawn_u, drawn_v
    rng = np.random.default_rng(seed_u ^ seed_v)
    pts = rng.uniform(-10, 10, size=(nu, nv, 3))
    w = rng.uniform(0.5, 2.0, size=(nu, nv)) if rational else None
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, w,
                           spec_range(su) + spec_range(sv))
    us, vs = sample_params(su, 3, rng), sample_params(sv, 3, rng)
    uu, vv = (x.ravel() for x in np.meshgrid(us, vs, indexing="ij"))
    got = surf.evaluate(uu, vv)
    want = ref_surface(su, sv, pts, w, uu, vv)
    size = _size(pts, want)
    assert np.abs(got - want).max() / size <= 1e-12
    ns = surf.to_nurbs()
    u = rng.uniform(*spec_range(su), 200)
    v = rng.uniform(*spec_range(sv), 200)
    assert np.abs(ns.evaluate(u, v) - surf.evaluate(u, v)).max() / size <= 1e-12


@settings(max_examples=300 * SCALE, deadline=None)
@given(
    st.sampled_from(["bezier", "bspline", "cardinal", "taylor", "bmatrix", "rat", ""]),
    st.one_of(st.none(), st.integers(-3, 25)),
    st.one_of(st.none(), st.lists(st.one_of(st.floats(-5, 5), st.sampled_from(
        [0.0, 1.0, float("nan"), float("inf")])), max_size=12)),
    st.one_of(st.none(), st.integers(-1, 4)),
    st.one_of(st.none(), st.integers(0, 30)),
    st.integers(0, 14),
)
def test_garbage_never_escapes_as_numpy_errors(cstype, degree, parm, step, bmat_size, n):
    """Any combination is either consistent (and evaluates) or a FreeformError with a code."""
    bmat = None if bmat_size is None else np.linspace(-1, 1, bmat_size)
    d = Direction(cstype, degree, parm, bmat, step)
    problems = check_direction(d, n)
    assert all(isinstance(c, Code) and isinstance(m, str) for c, m in problems)
    pts = np.linspace(0, 1, 3 * n).reshape(n, 3)
    try:
        curve = FreeformCurve(d, pts, None, (0.0, 1.0))
    except FreeformError as e:
        assert problems and e.code == problems[0][0]
        return
    assert problems == []
    lo, hi = d.valid_range()
    u = np.linspace(lo, hi, 7)
    assert np.all(np.isfinite(curve.evaluate(u)))
    nc = curve.to_nurbs()
    np.testing.assert_allclose(nc.evaluate(u), curve.evaluate(u),
                               atol=1e-9 * max(1.0, np.abs(curve.evaluate(u)).max()))
