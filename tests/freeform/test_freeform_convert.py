"""Exact NURBS conversion, restriction, derivatives and normals."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from tests.reference.freeform import (
    BMAT_BEZIER3,
    BMAT_BSPLINE3,
    BMAT_HERMITE,
    bezier_bmat,
    direction_of,
    make_spec,
    sample_params,
    spec_points,
    spec_range,
)
from wfbridge.diagnostics import Code, FreeformError
from wfbridge.freeform import Direction, FreeformCurve, FreeformSurface
from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface

TYPES = ["bezier", "bspline", "cardinal", "taylor", "bmatrix"]
TYPE_DEGREES = [(c, n) for c in TYPES for n in range(1, 8) if c != "cardinal"] + [("cardinal", 3)]


def _seed(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def _scale(points) -> float:
    pts = np.asarray(points)
    pts = pts.reshape(-1, pts.shape[-1])
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0


def _bmat_for(rng, cstype, degree, step=None, rational=False):
    """Continuous bases (Bezier matrix, step n) for odd degrees, generic ones for even.

    A generic matrix for rational data is a perturbed Bezier matrix, so that the
    denominator sum(w N) keeps away from zero (near a pole of the rational function
    every evaluation loses accuracy, converted or not)."""
    if cstype != "bmatrix":
        return None, None
    if degree % 2:
        return bezier_bmat(degree), degree
    if rational:
        b = bezier_bmat(degree) + 1e-3 * rng.uniform(-1, 1, size=(degree + 1, degree + 1))
    else:
        b = rng.uniform(-1, 1, size=(degree + 1, degree + 1))
    return b, step or max(1, degree - 1)


def _curve(rng, cstype, degree, n_seg, dim, rational, repeat=False):
    bmat, step = _bmat_for(rng, cstype, degree, rational=rational)
    spec = make_spec(rng, cstype, degree, n_seg, step, bmat, repeat=repeat)
    k = spec_points(spec)
    pts = rng.normal(size=(k, dim))
    w = rng.uniform(0.3, 3.0, size=k) if rational else None
    return spec, FreeformCurve(direction_of(spec), pts, w, spec_range(spec))


# ---------------------------------------------------------------------------
# to_nurbs == evaluate
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("cstype,degree", TYPE_DEGREES)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("rational", [False, True])
def test_curve_to_nurbs_equals_evaluate(cstype, degree, dim, rational):
    rng = _seed("curve", cstype, degree, dim, rational)
    spec, curve = _curve(rng, cstype, degree, 3, dim, rational, repeat=True)
    nc = curve.to_nurbs()
    assert isinstance(nc, NurbsCurve)
    assert nc.degree == curve.degree
    assert nc.range == curve.range
    assert nc.rational == rational
    assert nc.knots.size == nc.poles.shape[0] + nc.degree + 1
    assert nc.poles.shape[1] == dim
    u = sample_params(spec, 300, rng)
    want = curve.evaluate(u)
    # relative to the control polygon, or to the curve itself where a rational curve with
    # a generic basis matrix runs far outside it (its denominator nearly vanishes)
    dev = np.abs(nc.evaluate(u) - want).max() / max(_scale(curve.points), np.abs(want).max())
    assert dev <= 1e-12
    # the knots are in the ORIGINAL global parameters
    lo, hi = spec_range(spec)
    assert nc.knots[nc.degree] == lo and nc.knots[-nc.degree - 1] == hi


@pytest.mark.parametrize("cstype", ["bezier", "cardinal", "taylor", "bmatrix"])
def test_non_bspline_knots_have_multiplicity_n_inside_and_n_plus_1_at_ends(cstype):
    rng = _seed("knots", cstype)
    degree = 3
    bmat = BMAT_BSPLINE3 if cstype == "bmatrix" else None
    spec = make_spec(rng, cstype, degree, 4, 1 if bmat is not None else None, bmat)
    k = spec_points(spec)
    pts = rng.normal(size=(k, 3))
    if cstype == "taylor":
        # make the taylor segments meet: segment i+1 starts where segment i ends
        for i in range(3):
            pts[4 * (i + 1)] = pts[4 * i:4 * i + 4].sum(axis=0)
    nc = FreeformCurve(direction_of(spec), pts, None, spec_range(spec)).to_nurbs()
    distinct, mult = nc.multiplicities()
    np.testing.assert_allclose(distinct, spec["parm"])
    assert mult.tolist() == [4, 3, 3, 3, 4]
    assert nc.poles.shape[0] == 4 * 3 + 1
    assert nc.check() == []


def test_bspline_keeps_knots_and_poles():
    rng = _seed("bspline-keep")
    spec = make_spec(rng, "bspline", 3, 4, clamped=False, repeat=True)
    k = spec_points(spec)
    pts = rng.normal(size=(k, 3))
    w = rng.uniform(0.5, 2, k)
    nc = FreeformCurve(direction_of(spec), pts, w, spec_range(spec)).to_nurbs()
    np.testing.assert_array_equal(nc.knots, spec["parm"])
    np.testing.assert_allclose(nc.poles, pts, rtol=1e-15)
    np.testing.assert_array_equal(nc.weights, w)


def test_discontinuous_taylor_converts_exactly_with_full_multiplicity():
    """Taylor segments share nothing; where they do not meet the B-spline has an
    interior knot of multiplicity n+1 (reported by check) and stays exact."""
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0],  # segment 0 ends at (1, 1, 0)
                    [5.0, 5, 5], [1, 0, 0], [0, 0, 1]])  # segment 1 starts at (5, 5, 5)
    curve = FreeformCurve(Direction("taylor", 2, [0.0, 1.0, 2.0]), pts, None, (0, 2))
    nc = curve.to_nurbs()
    _, mult = nc.multiplicities()
    assert mult.tolist() == [3, 3, 3]
    assert (Code.KNOT_MULTIPLICITY, ) == tuple(c for c, _ in nc.check())
    u = np.concatenate([np.linspace(0, 2, 101), [1.0]])
    np.testing.assert_allclose(nc.evaluate(u), curve.evaluate(u), atol=1e-14)
    np.testing.assert_allclose(nc.evaluate([1.0 - 1e-13])[0], [1, 1, 0], atol=1e-9)
    np.testing.assert_allclose(nc.evaluate([1.0])[0], [5, 5, 5])


def test_hermite_step2_does_not_join_structurally():
    """With the spec's Hermite matrix and step 2, segment i+1 starts at d_(2i+2), which
    is segment i's start tangent: only data that happen to meet are joined."""
    d = Direction("bmatrix", 3, [0.0, 1.0, 2.0], BMAT_HERMITE, 2)
    assert not d.structural_joins()
    assert Direction("bmatrix", 3, [0.0, 1.0], BMAT_BEZIER3, 3).structural_joins()
    assert Direction("bmatrix", 3, [0.0, 1.0], BMAT_BSPLINE3, 1).structural_joins()
    rng = _seed("hermite")
    pts = rng.normal(size=(6, 3))
    curve = FreeformCurve(d, pts, None, (0, 2))
    nc = curve.to_nurbs()
    u = np.linspace(0, 2, 41)
    np.testing.assert_allclose(nc.evaluate(u), curve.evaluate(u), atol=1e-13)
    # make them meet (p1 of segment 0 == p0 of segment 1, i.e. d1 == d2): joined
    pts[2] = pts[1]
    nc2 = FreeformCurve(d, pts, None, (0, 2)).to_nurbs()
    assert nc2.multiplicities()[1].tolist() == [4, 3, 4]


def test_rational_taylor_weights_can_become_nonpositive():
    """Power-basis weights w = (1, -1) on [0, 1] give Bernstein weights (1, 0): a zero
    weight; the NURBS keeps it as data (NaN pole) and check() reports it."""
    pts = np.array([[1.0, 2.0], [3.0, 4.0]])
    curve = FreeformCurve(Direction("taylor", 1, [0.0, 1.0]), pts, np.array([1.0, -1.0]),
                          (0.0, 0.5))
    nc = curve.to_nurbs()
    np.testing.assert_array_equal(nc.weights, [1.0, 0.0])
    assert np.isnan(nc.poles[1]).all()
    assert Code.WEIGHT_NONPOSITIVE in {c for c, _ in nc.check()}
    assert Code.WEIGHT_NONPOSITIVE in {c for c, _ in curve.check()}
    # w = (1, -3): Bernstein (1, -2), negative but representable and still exact
    curve = FreeformCurve(Direction("taylor", 1, [0.0, 1.0]), pts, np.array([1.0, -3.0]),
                          (0.0, 0.2))
    nc = curve.to_nurbs()
    np.testing.assert_allclose(nc.weights, [1.0, -2.0])
    u = np.linspace(0, 0.3, 31)
    np.testing.assert_allclose(nc.evaluate(u), curve.evaluate(u), atol=1e-13)
    assert Code.WEIGHT_NONPOSITIVE in {c for c, _ in nc.check()}


SURF_PAIRS = [("bezier", 3, "bspline", 2), ("cardinal", 3, "taylor", 2),
              ("bmatrix", 3, "bezier", 4), ("bspline", 5, "bspline", 1),
              ("taylor", 1, "bmatrix", 2), ("cardinal", 3, "cardinal", 3),
              ("bmatrix", 7, "bspline", 7)]


@pytest.mark.parametrize("cu,nu_deg,cv,nv_deg", SURF_PAIRS)
@pytest.mark.parametrize("rational", [False, True])
def test_surface_to_nurbs_equals_evaluate(cu, nu_deg, cv, nv_deg, rational):
    rng = _seed("surf", cu, nu_deg, cv, nv_deg, rational)
    bu, stu = _bmat_for(rng, cu, nu_deg, rational=rational)
    bv, stv = _bmat_for(rng, cv, nv_deg, rational=rational)
    su = make_spec(rng, cu, nu_deg, 2, stu, bu, repeat=True)
    sv = make_spec(rng, cv, nv_deg, 3, stv, bv, repeat=True)
    nu, nv = spec_points(su), spec_points(sv)
    pts = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.3, 3.0, size=(nu, nv)) if rational else None
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, w,
                           spec_range(su) + spec_range(sv))
    ns = surf.to_nurbs()
    assert isinstance(ns, NurbsSurface)
    assert (ns.degree_u, ns.degree_v) == surf.degrees
    assert ns.range == surf.range
    assert ns.poles.shape[:2] == (ns.knots_u.size - ns.degree_u - 1,
                                  ns.knots_v.size - ns.degree_v - 1)
    us = sample_params(su, 30, rng)
    vs = sample_params(sv, 30, rng)
    uu, vv = (x.ravel() for x in np.meshgrid(us, vs, indexing="ij"))
    want = surf.evaluate(uu, vv)
    dev = np.abs(ns.evaluate(uu, vv) - want).max() / max(_scale(pts), np.abs(want).max())
    assert dev <= 1e-12
    # derivatives of the conversion agree too (away from the breaks)
    u = rng.uniform(*spec_range(su), 200)
    v = rng.uniform(*spec_range(sv), 200)
    _, a_u, a_v = surf.derivatives(u, v)
    _, b_u, b_v = ns.derivatives(u, v)
    size = max(1.0, np.abs(a_u).max(), np.abs(a_v).max())
    assert np.abs(a_u - b_u).max() / size <= 1e-10
    assert np.abs(a_v - b_v).max() / size <= 1e-10


# ---------------------------------------------------------------------------
# restrict
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("cstype", TYPES)
@pytest.mark.parametrize("rational", [False, True])
def test_curve_restrict_is_exact(cstype, rational):
    rng = _seed("restrict", cstype, rational)
    degree = 3 if cstype in ("cardinal", "bmatrix") else 4
    spec, curve = _curve(rng, cstype, degree, 4, 3, rational, repeat=True)
    lo, hi = spec_range(spec)
    a, b = np.sort(rng.uniform(lo, hi, 2))
    parm = np.asarray(spec["parm"])
    for u0, u1 in [(a, b), (lo, hi), (float(parm[degree + 1] if cstype == "bspline"
                                             else parm[1]), b)]:
        if not u0 < u1:
            continue
        curve = FreeformCurve(curve.direction, curve.points, curve.weights, (u0, u1))
        r = curve.to_nurbs(restrict=True)
        assert r.range == (u0, u1)
        # clamped to the range: the first and last poles are the end points
        assert r.knots[0] == u0 and r.knots[-1] == u1
        _, mult = r.multiplicities()
        assert mult[0] == degree + 1 and mult[-1] == degree + 1
        u = np.concatenate([[u0, u1], rng.uniform(u0, u1, 200)])
        want = curve.evaluate(u)
        size = max(_scale(curve.points), np.abs(want).max())
        assert np.abs(r.evaluate(u) - want).max() / size <= 1e-12
        np.testing.assert_allclose(r.poles[[0, -1]], want[:2], atol=1e-12 * size)
        # restricting the unrestricted NURBS gives the same thing
        r2 = curve.to_nurbs().restrict(u0, u1)
        np.testing.assert_allclose(r2.evaluate(u), r.evaluate(u), atol=1e-12 * size)


def test_surface_restrict_is_exact():
    rng = _seed("surf-restrict")
    su = make_spec(rng, "bspline", 3, 4, clamped=False, repeat=True)
    sv = make_spec(rng, "bezier", 2, 3)
    nu, nv = spec_points(su), spec_points(sv)
    pts = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.5, 2, size=(nu, nv))
    (u0, u1), (v0, v1) = spec_range(su), spec_range(sv)
    s0, s1 = np.sort(rng.uniform(u0, u1, 2))
    t0, t1 = np.sort(rng.uniform(v0, v1, 2))
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, w, (s0, s1, t0, t1))
    r = surf.to_nurbs(restrict=True)
    assert (r.knots_u[0], r.knots_u[-1], r.knots_v[0], r.knots_v[-1]) == (s0, s1, t0, t1)
    u = rng.uniform(s0, s1, 300)
    v = rng.uniform(t0, t1, 300)
    dev = np.abs(r.evaluate(u, v) - surf.evaluate(u, v)).max() / _scale(pts)
    assert dev <= 1e-12
    r2 = surf.to_nurbs().restrict(s0, s1, t0, t1)
    np.testing.assert_allclose(r2.poles, r.poles, atol=1e-12)


def test_restrict_errors():
    nc = FreeformCurve(Direction("bezier", 2, [0.0, 1.0]), np.eye(3), None, (0, 1)).to_nurbs()
    with pytest.raises(FreeformError) as e:
        nc.restrict(0.5, 0.5)
    assert e.value.code == Code.EMPTY_RANGE
    with pytest.raises(FreeformError) as e:
        nc.restrict(-0.5, 0.5)
    assert e.value.code == Code.RANGE_OUTSIDE
    curve = FreeformCurve(Direction("bezier", 2, [0.0, 1.0]), np.eye(3), None, (0, 2))
    curve.to_nurbs()  # fine unrestricted
    with pytest.raises(FreeformError) as e:
        curve.to_nurbs(restrict=True)
    assert e.value.code == Code.RANGE_OUTSIDE


# ---------------------------------------------------------------------------
# derivatives and normals
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("cstype", TYPES)
@pytest.mark.parametrize("rational", [False, True])
def test_curve_derivatives_vs_finite_differences(cstype, rational):
    rng = _seed("fd", cstype, rational)
    spec, curve = _curve(rng, cstype, 3 if cstype == "cardinal" else 4, 3, 3, rational)
    parm = np.asarray(spec["parm"])
    lo, hi = spec_range(spec)
    u = rng.uniform(lo, hi, 100)
    # stay away from breaks (taylor and generic bmatrix may have kinks there)
    gap = np.min(np.abs(u[:, None] - parm[None, :]), axis=1)
    u = u[gap > 1e-3]
    h = 1e-6
    p, d = curve.derivatives(u)
    np.testing.assert_allclose(p, curve.evaluate(u), atol=1e-13)
    fd = (curve.evaluate(u + h) - curve.evaluate(u - h)) / (2 * h)
    np.testing.assert_allclose(d, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(d).max()))
    nc = curve.to_nurbs()
    np.testing.assert_allclose(nc.derivatives(u)[1], d, atol=1e-10 * max(1.0, np.abs(d).max()))


@pytest.mark.parametrize("rational", [False, True])
def test_surface_derivatives_and_normals(rational):
    rng = _seed("surf-fd", rational)
    su = make_spec(rng, "bspline", 3, 3)
    sv = make_spec(rng, "cardinal", 3, 3)
    nu, nv = spec_points(su), spec_points(sv)
    pts = rng.normal(size=(nu, nv, 3))
    w = rng.uniform(0.5, 2, size=(nu, nv)) if rational else None
    surf = FreeformSurface(direction_of(su), direction_of(sv), pts, w,
                           spec_range(su) + spec_range(sv))
    u = rng.uniform(*spec_range(su), 100)
    v = rng.uniform(*spec_range(sv), 100)
    h = 1e-6
    p, su_, sv_ = surf.derivatives(u, v)
    np.testing.assert_allclose(p, surf.evaluate(u, v), atol=1e-13)
    fdu = (surf.evaluate(u + h, v) - surf.evaluate(u - h, v)) / (2 * h)
    fdv = (surf.evaluate(u, v + h) - surf.evaluate(u, v - h)) / (2 * h)
    np.testing.assert_allclose(su_, fdu, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(sv_, fdv, rtol=1e-5, atol=1e-5)
    nrm = surf.normals(u, v)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-14)
    cross = np.cross(fdu, fdv)
    want = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    np.testing.assert_allclose(nrm, want, atol=1e-5)
    # without vertex normals, vertex_normals are the true normals
    np.testing.assert_allclose(surf.vertex_normals(u, v), nrm)


def test_plane_normal_points_to_the_front():
    """The front is where u increases to the right and v upwards: for the xy-plane with
    x = u and y = v the normal is +z."""
    x, y = np.meshgrid([0.0, 1.0], [0.0, 1.0], indexing="ij")
    pts = np.stack([x, y, np.zeros_like(x)], axis=-1)
    d = Direction("bezier", 1, [0.0, 1.0])
    surf = FreeformSurface(d, d, pts, None, (0, 1, 0, 1))
    np.testing.assert_allclose(surf.normals([0.2, 0.7], [0.4, 0.9]), [[0, 0, 1], [0, 0, 1]])


def test_texture_and_vertex_normals_use_the_non_rational_basis():
    rng = _seed("tex")
    d = Direction("bezier", 2, [0.0, 1.0])
    pts = rng.normal(size=(3, 3, 3))
    w = rng.uniform(0.5, 5.0, size=(3, 3))
    tex = rng.uniform(size=(3, 3, 2))
    nrm = rng.normal(size=(3, 3, 3))
    surf = FreeformSurface(d, d, pts, w, (0, 1, 0, 1), texcoords=tex, normals=nrm)
    u = rng.uniform(0, 1, 50)
    v = rng.uniform(0, 1, 50)
    from math import comb

    def b(t):
        return np.array([[comb(2, k) * tt**k * (1 - tt) ** (2 - k) for k in range(3)] for tt in t])

    bu, bv = b(u), b(v)
    want_t = np.einsum("mi,mj,ijc->mc", bu, bv, tex)
    got_t = surf.texture(u, v)
    assert got_t.shape == (50, 3)
    np.testing.assert_allclose(got_t[:, :2], want_t, atol=1e-14)
    np.testing.assert_array_equal(got_t[:, 2], 0.0)
    q = np.einsum("mi,mj,ijc->mc", bu, bv, nrm)
    np.testing.assert_allclose(surf.vertex_normals(u, v),
                               q / np.linalg.norm(q, axis=1, keepdims=True), atol=1e-14)
    # without texture vertices: (u, v, 0)
    plain = FreeformSurface(d, d, pts, w, (0, 1, 0, 1))
    np.testing.assert_array_equal(plain.texture(u, v), np.stack([u, v, 0 * u], axis=1))


def _general_poles(direction, h, axis):
    """direction_poles' general form: the Bernstein operator, then join_segments."""
    from wfbridge.freeform.convert import join_segments

    a = direction.bezier_operator(h.shape[axis])
    stacked = np.moveaxis(np.tensordot(a, np.moveaxis(h, axis, 0), axes=(1, 0)), 0, axis)
    knots, poles, _ = join_segments(direction, stacked, axis)
    return knots, poles


@pytest.mark.parametrize("degree", [1, 2, 3, 5, 9])
@pytest.mark.parametrize("nseg", [1, 2, 4])
def test_bezier_shortcut_gives_the_general_numbers(degree, nseg):
    # convert.bezier_poles (the control points as poles) against the operator and the
    # joins, bit for bit, on curve data (rational or not) and along either axis of a
    # surface's control net; values near and above the overflow bound, inf and nan go
    # the general way (the shortcut declines them)
    from wfbridge.freeform.convert import bezier_poles, direction_poles

    rng = _seed("bezier-shortcut", degree, nseg)
    parm = np.cumsum(rng.uniform(0.1, 2.0, nseg + 1)) - 1.0
    d = Direction("bezier", degree, parm)
    m = nseg * degree + 1
    signed = rng.normal(size=(m, 3))
    signed[:, 0] = -np.abs(signed[:, 0])       # a column all negative, one -0.0 in it
    signed[m // 2, :] = -0.0                    # and -0.0 in columns of either sign
    signed[0, 2] = 0.0
    cases = [(rng.normal(size=(m, 3)) * 10.0 ** rng.integers(-3, 4), 0),
             (np.column_stack([rng.normal(size=(m, 2)), rng.uniform(0.5, 2.0, m)]), 0),
             (rng.normal(size=(m, 4, 4)), 0), (rng.normal(size=(4, m, 4)), 1),
             (signed, 0), (np.stack([signed, -signed], axis=1), 0),
             (np.stack([signed, -signed], axis=0), 1)]
    for h, axis in cases:
        fast = bezier_poles(d, h, axis)
        assert fast is not None
        knots, poles = _general_poles(d, h, axis)
        assert fast[0].tobytes() == knots.tobytes()
        assert fast[1].shape == poles.shape and fast[1].tobytes() == poles.tobytes()
        got = direction_poles(d, h, axis)
        assert got[0].tobytes() == knots.tobytes() and got[1].tobytes() == poles.tobytes()
    h = rng.normal(size=(m, 3))
    for bad in (np.inf, np.nan, 2.0 ** 1022):
        odd = h.copy()
        odd[m // 2, 1] = bad
        assert bezier_poles(d, odd, 0) is None
        with np.errstate(invalid="ignore", over="ignore"):
            knots, poles = direction_poles(d, odd, 0)
            ref = _general_poles(d, odd, 0)
        assert knots.tobytes() == ref[0].tobytes()
        assert np.array_equal(poles, ref[1], equal_nan=True)
    # too many or too few points for the segments: the general path decides
    assert bezier_poles(d, rng.normal(size=(m + 1, 3)), 0) is None
    assert bezier_poles(Direction("cardinal", 3, parm), rng.normal(size=(nseg + 3, 3)),
                        0) is None
