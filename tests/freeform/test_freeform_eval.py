"""Evaluation of every free-form type against the independent reference of
``tests/reference/freeform.py`` (formulas of docs/reference.md 5), and against scipy for bspline."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from scipy.interpolate import BSpline

from tests.reference.freeform import (
    BMAT_BEZIER3,
    BMAT_BSPLINE3,
    BMAT_HERMITE,
    bezier_bmat,
    direction_of,
    make_spec,
    ref_basis,
    ref_catmull_rom,
    ref_curve,
    ref_surface,
    sample_params,
    spec_points,
    spec_range,
)
from wfbridge.freeform import Direction, FreeformCurve, FreeformSurface

TYPES = ["bezier", "bspline", "cardinal", "taylor", "bmatrix"]


def _spec(rng, cstype, degree, n_seg=3, step=None, repeat=False):
    bmat = None
    if cstype == "bmatrix":
        step = step or max(1, degree - 1)
        bmat = rng.uniform(-1, 1, size=(degree + 1, degree + 1))
    return make_spec(rng, cstype, degree, n_seg, step, bmat, repeat=repeat)


def _scale(points) -> float:
    pts = np.asarray(points).reshape(-1, np.asarray(points).shape[-1])
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0


TYPE_DEGREES = [(c, n) for c in TYPES for n in range(1, 8) if c != "cardinal"] + [("cardinal", 3)]


@pytest.mark.parametrize("cstype,degree", TYPE_DEGREES)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("rational", [False, True])
def test_curve_matches_reference(cstype, degree, dim, rational):
    rng = np.random.default_rng(zlib.crc32(repr((cstype, degree, dim, rational)).encode()))
    spec = _spec(rng, cstype, degree, repeat=(degree % 2 == 0))
    k = spec_points(spec)
    pts = rng.normal(size=(k, dim))
    w = rng.uniform(0.3, 3.0, size=k) if rational else None
    rng_lo, rng_hi = spec_range(spec)
    curve = FreeformCurve(direction_of(spec), pts, w, (rng_lo, rng_hi))
    taus = sample_params(spec, 25, rng)
    got = curve.evaluate(taus)
    want = ref_curve(spec, pts, w, taus)
    assert got.shape == (taus.size, dim)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("cstype", ["bezier", "bspline", "taylor", "bmatrix", "bmatrix-random"])
@pytest.mark.parametrize("rational", [False, True])
def test_curve_degree_20(cstype, rational):
    """The degree bound, against the EXACT values of the float data (Fractions)."""
    rng = np.random.default_rng(20)
    bmat = step = None
    if cstype == "bmatrix":
        # the Bernstein basis in power form: entries up to ~5e7, a float power-form
        # evaluation loses ~1e-9 here; the library must not
        bmat, step = bezier_bmat(20), 20
    elif cstype == "bmatrix-random":
        cstype, step = "bmatrix", 7
        bmat = bezier_bmat(20) + 1e-3 * rng.uniform(-1, 1, size=(21, 21))
    spec = make_spec(rng, cstype, 20, 2, step=step, bmat=bmat)
    k = spec_points(spec)
    pts = rng.normal(size=(k, 3))
    w = rng.uniform(0.5, 2.0, size=k) if rational else None
    curve = FreeformCurve(direction_of(spec), pts, w, spec_range(spec))
    taus = sample_params(spec, 8, rng)
    want = ref_curve(spec, pts, w, taus, exact=True)
    size = max(_scale(pts), np.abs(want).max())
    assert np.abs(curve.evaluate(taus) - want).max() / size <= 1e-13
    assert np.abs(curve.to_nurbs().evaluate(taus) - want).max() / size <= 1e-13


def test_exact_reference_agrees_with_float_reference():
    rng = np.random.default_rng(7)
    spec = make_spec(rng, "bmatrix", 3, 3, 1, BMAT_BSPLINE3)
    pts = rng.normal(size=(spec_points(spec), 2))
    taus = sample_params(spec, 5, rng)
    np.testing.assert_allclose(ref_curve(spec, pts, None, taus, exact=True),
                               ref_curve(spec, pts, None, taus), atol=1e-14)


@pytest.mark.parametrize("cu,cv", [("bezier", "bspline"), ("cardinal", "taylor"),
                                   ("bmatrix", "bezier"), ("bspline", "bspline"),
                                   ("taylor", "bmatrix"), ("cardinal", "cardinal")])
@pytest.mark.parametrize("rational", [False, True])
def test_surface_matches_reference(cu, cv, rational):
    rng = np.random.default_rng(zlib.crc32(repr((cu, cv, rational)).encode()))
    su = _spec(rng, cu, 3 if cu == "cardinal" else 2, n_seg=2)
    sv = _spec(rng, cv, 3, n_seg=2, repeat=True)
    nu, nv = spec_points(su), spec_points(sv)
    pts = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.3, 3.0, size=(nu, nv)) if rational else None
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, w,
                           spec_range(su) + spec_range(sv))
    us = sample_params(su, 6, rng)
    vs = sample_params(sv, 6, rng)
    uu, vv = (x.ravel() for x in np.meshgrid(us, vs, indexing="ij"))
    got = surf.evaluate(uu, vv)
    want = ref_surface(su, sv, pts, w, uu, vv)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))


def test_surface_different_bmatrix_in_u_and_v():
    """The spec's example 3: a cubic Bezier in u and a uniform cubic B-spline in v, made
    with basis matrices (different step in each direction)."""
    rng = np.random.default_rng(3)
    du = Direction("bmatrix", 3, [0.0, 1.0, 2.0], BMAT_BEZIER3, 3)  # 7 points
    dv = Direction("bmatrix", 3, [0.0, 1.0, 2.0, 3.0], BMAT_BSPLINE3, 1)  # 6 points
    pts = rng.normal(size=(7, 6, 3))
    surf = FreeformSurface(du, dv, pts, None, (0, 2, 0, 3))
    # the same surface as a bezier x bspline surface with uniform knots
    ref = FreeformSurface(Direction("bezier", 3, [0.0, 1.0, 2.0]),
                          Direction("bspline", 3, np.arange(-3.0, 7.0)), pts, None,
                          (0, 2, 0, 3))
    u = rng.uniform(0, 2, 200)
    v = rng.uniform(0, 3, 200)
    np.testing.assert_allclose(surf.evaluate(u, v), ref.evaluate(u, v), atol=1e-12)


@pytest.mark.parametrize("degree", [1, 2, 3, 5])
@pytest.mark.parametrize("clamped", [True, False])
def test_bspline_curve_matches_scipy(degree, clamped):
    rng = np.random.default_rng(degree)
    spec = make_spec(rng, "bspline", degree, 5, clamped=clamped, repeat=True)
    k = spec_points(spec)
    pts = rng.normal(size=(k, 3))
    lo, hi = spec_range(spec)
    curve = FreeformCurve(direction_of(spec), pts, None, (lo, hi))
    x = np.concatenate([rng.uniform(lo, hi, 2000), [lo], spec["parm"][degree:-degree - 1]])
    want = BSpline(spec["parm"], pts, degree, extrapolate=False)(x)
    np.testing.assert_allclose(curve.evaluate(x), want, atol=1e-12)
    # derivative too
    dwant = BSpline(spec["parm"], pts, degree).derivative()(x)
    np.testing.assert_allclose(curve.derivatives(x)[1], dwant, atol=1e-10)


def test_bspline_surface_matches_scipy():
    rng = np.random.default_rng(11)
    su = make_spec(rng, "bspline", 3, 4, clamped=False, repeat=True)
    sv = make_spec(rng, "bspline", 2, 3, clamped=True)
    nu, nv = spec_points(su), spec_points(sv)
    pts = rng.normal(size=(nu, nv, 3))
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, None,
                           spec_range(su) + spec_range(sv))
    (u0, u1), (v0, v1) = spec_range(su), spec_range(sv)
    u = rng.uniform(u0, u1, 500)
    v = rng.uniform(v0, v1, 500)
    bu = BSpline.design_matrix(u, su["parm"], 3).toarray()
    bv = BSpline.design_matrix(v, sv["parm"], 2).toarray()
    want = np.einsum("mi,mj,ijc->mc", bu, bv, pts)
    np.testing.assert_allclose(surf.evaluate(u, v), want, atol=1e-12)


def test_cardinal_is_catmull_rom():
    """The Bezier equivalence of 5.5 is the textbook Catmull-Rom spline."""
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(8, 3))
    parm = np.array([0.0, 0.5, 1.5, 2.0, 4.0, 4.5])
    curve = FreeformCurve(Direction("cardinal", 3, parm), pts, None, (0.0, 4.5))
    for i in range(5):
        t = np.linspace(0, 1, 9)
        tau = parm[i] + t * (parm[i + 1] - parm[i])
        want = np.array([ref_catmull_rom(*pts[i:i + 4], tt) for tt in t])
        np.testing.assert_allclose(curve.evaluate(tau), want, atol=1e-13)
    # interpolates every control point but the first and the last
    np.testing.assert_allclose(curve.evaluate(parm), pts[1:-1], atol=1e-14)


def test_cardinal_declared_degree_is_ignored():
    d = Direction("cardinal", 5, [0.0, 1.0])
    assert d.degree == 3 and d.declared_degree == 5
    pts = np.arange(12.0).reshape(4, 3) ** 2
    a = FreeformCurve(d, pts, None, (0, 1)).evaluate([0.3])
    b = FreeformCurve(Direction("cardinal", 3, [0.0, 1.0]), pts, None, (0, 1)).evaluate([0.3])
    np.testing.assert_array_equal(a, b)


def test_bezier_segments_share_end_points():
    """Segment i uses d_(in)..d_(in+n): the curve passes through every n-th point."""
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(13, 2))
    parm = np.array([0.0, 1.0, 3.0, 3.5, 5.0])
    curve = FreeformCurve(Direction("bezier", 3, parm), pts, None, (0, 5))
    np.testing.assert_allclose(curve.evaluate(parm), pts[::3], atol=1e-15)


def test_taylor_segments_do_not_share():
    """Taylor segment i uses d_(i(n+1))..d_(i(n+1)+n); at the segment start the value is
    the constant coefficient of that segment (right-continuous at breaks)."""
    pts = np.arange(18.0).reshape(6, 3)  # degree 2, two segments
    curve = FreeformCurve(Direction("taylor", 2, [0.0, 1.0, 3.0]), pts, None, (0, 3))
    np.testing.assert_allclose(curve.evaluate([0.0, 1.0]), pts[[0, 3]])
    # end of segment 0 from the left: sum of its coefficients
    np.testing.assert_allclose(curve.evaluate([1.0 - 1e-12])[0], pts[0:3].sum(axis=0),
                               rtol=1e-9)
    np.testing.assert_allclose(curve.evaluate([3.0])[0], pts[3:6].sum(axis=0))


def test_hermite_bmat_literal_formula():
    """Hermite bmat of the spec with one segment: N_0 = 1-3t^2+2t^3 (point at 0),
    N_1 = 3t^2-2t^3 (point at 1), N_2 = t-2t^2+t^3 (tangent at 0), N_3 = t^3-t^2."""
    p0, p1, r0, r1 = np.array([[0.0, 0, 0], [4, 1, 0], [3, 3, 0], [0, -2, 1]])
    d = Direction("bmatrix", 3, [2.0, 4.0], BMAT_HERMITE, 2)
    curve = FreeformCurve(d, np.array([p0, p1, r0, r1]), None, (2.0, 4.0))
    pts, der = curve.derivatives([2.0, 3.0, 4.0])
    np.testing.assert_allclose(pts[0], p0)
    np.testing.assert_allclose(pts[2], p1)
    # t = 0.5: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8
    np.testing.assert_allclose(pts[1], 0.5 * p0 + 0.5 * p1 + 0.125 * r0 - 0.125 * r1)
    # d/dtau = d/dt / (tau_1 - tau_0) = tangent / 2
    np.testing.assert_allclose(der[0], r0 / 2.0)
    np.testing.assert_allclose(der[2], r1 / 2.0)


def test_basis_values_against_reference():
    """Direction.basis returns the same numbers as the full reference basis vector."""
    rng = np.random.default_rng(8)
    for cstype in TYPES:
        spec = _spec(rng, cstype, 4 if cstype != "cardinal" else 3, n_seg=3)
        k = spec_points(spec)
        d = direction_of(spec)
        taus = sample_params(spec, 10, rng)
        first, vals = d.basis(taus)
        for m, tau in enumerate(taus):
            full = np.zeros(k)
            full[first[m]:first[m] + vals.shape[1]] = vals[m]
            want = ref_basis(spec["cstype"], spec["degree"], spec["parm"], k, tau,
                             spec.get("bmat"), spec.get("step"))
            np.testing.assert_allclose(full, want, atol=1e-13)


def test_bezier_and_bspline_bases_sum_to_one():
    rng = np.random.default_rng(9)
    for cstype in ("bezier", "bspline", "cardinal"):
        spec = _spec(rng, cstype, 5 if cstype != "cardinal" else 3, n_seg=4, repeat=True)
        _, vals = direction_of(spec).basis(sample_params(spec, 200, rng))
        np.testing.assert_allclose(vals.sum(axis=1), 1.0, atol=1e-14)


def _python_calls(func) -> int:
    """How many Python functions ``func()`` calls (numpy's C loops are not calls)."""
    import sys

    calls = 0

    def count(frame, event, arg):
        nonlocal calls
        calls += event == "call"

    sys.setprofile(count)
    try:
        func()
    finally:
        sys.setprofile(None)
    return calls


def test_evaluate_is_vectorised_and_fast():
    # vectorised is counted, not timed: evaluating 50,000 parameters makes as many
    # Python calls as 1,000 (85 for this curve, 151 for this surface), so no
    # Python loop runs per parameter
    rng = np.random.default_rng(0)
    spec = make_spec(rng, "bspline", 5, 40)
    k = spec_points(spec)
    curve = FreeformCurve(direction_of(spec), rng.normal(size=(k, 3)), rng.uniform(1, 2, k),
                          spec_range(spec))
    u = rng.uniform(*spec_range(spec), 50_000)
    assert curve.evaluate(u).shape == (50_000, 3)
    few = curve.evaluate(u[:1000])                  # each size once: caches are filled
    many = _python_calls(lambda: curve.evaluate(u))
    assert many == _python_calls(lambda: curve.evaluate(u[:1000])) and many < 500
    assert few.shape == (1000, 3)
    su = make_spec(rng, "bezier", 3, 8)
    surf = FreeformSurface(direction_of(su), direction_of(su),
                           rng.normal(size=(spec_points(su), spec_points(su), 3)), None,
                           spec_range(su) * 2)
    uv = rng.uniform(*spec_range(su), size=(2, 50_000))
    assert surf.evaluate(uv[0], uv[1]).shape == (50_000, 3)
    assert surf.evaluate(uv[0, :1000], uv[1, :1000]).shape == (1000, 3)
    many = _python_calls(lambda: surf.evaluate(uv[0], uv[1]))
    assert many == _python_calls(lambda: surf.evaluate(uv[0, :1000], uv[1, :1000]))
    assert many < 1000
