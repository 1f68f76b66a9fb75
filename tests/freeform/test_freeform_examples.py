"""The spec's example files, checked by hand calculation.

The control arrays are built here from the numbers in /work/shared/spec/examples
(not through the reader, which is a separate pass).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.reference.freeform import BMAT_BEZIER3, BMAT_BSPLINE3_SPEC, BMAT_HERMITE
from wfbridge.freeform import Direction, FreeformCurve, FreeformSurface, check_direction


def surf_grid(vertices: np.ndarray, refs: list[int], nu: int, nv: int) -> np.ndarray:
    """``surf`` lists d_ij with i (u) fastest; points[i, j]."""
    flat = vertices[np.array(refs) - 1]
    return flat.reshape(nv, nu, -1).transpose(1, 0, 2)


# ---------------------------------------------------------------------------
# taylor-curve.obj
# ---------------------------------------------------------------------------

TAYLOR = np.array([
    [3.000, 1.000, -2.500],
    [2.300, -10.100, 0.500],
    [7.980, 5.400, -7.000],
    [8.300, -4.700, 18.100],
    [6.340, 2.030, 0.080],
])


def taylor_curve() -> FreeformCurve:
    return FreeformCurve(Direction("taylor", 4, [0.0, 2.0]), TAYLOR, None, (0.5, 1.6))


def test_taylor_example_at_range_start():
    # tau = 0.5 -> t = (0.5 - 0) / (2 - 0) = 0.25
    # x = 3 + 2.3/4 + 7.98/16 + 8.3/64 + 6.34/256 = 4.228203...
    got = taylor_curve().evaluate([0.5])[0]
    np.testing.assert_allclose(got, [4.228203, -1.253008, -2.529375], atol=5e-7)
    t = 0.25
    x = 3 + 2.3 * t + 7.98 * t**2 + 8.3 * t**3 + 6.34 * t**4
    y = 1 - 10.1 * t + 5.4 * t**2 - 4.7 * t**3 + 2.03 * t**4
    z = -2.5 + 0.5 * t - 7.0 * t**2 + 18.1 * t**3 + 0.08 * t**4
    np.testing.assert_allclose(got, [x, y, z], rtol=1e-15)


def test_taylor_example_at_range_end_and_conversion():
    c = taylor_curve()
    t = 0.8  # tau = 1.6
    want = [3 + 2.3 * t + 7.98 * t**2 + 8.3 * t**3 + 6.34 * t**4,
            1 - 10.1 * t + 5.4 * t**2 - 4.7 * t**3 + 2.03 * t**4,
            -2.5 + 0.5 * t - 7.0 * t**2 + 18.1 * t**3 + 0.08 * t**4]
    np.testing.assert_allclose(c.evaluate([1.6])[0], want, rtol=1e-14)
    # the B-spline form: one Bezier segment over the ORIGINAL parameters 0..2;
    # its first pole is the constant term, the last the sum of the coefficients
    nc = c.to_nurbs()
    np.testing.assert_array_equal(nc.knots, [0, 0, 0, 0, 0, 2, 2, 2, 2, 2])
    np.testing.assert_allclose(nc.poles[0], TAYLOR[0])
    np.testing.assert_allclose(nc.poles[-1], TAYLOR.sum(axis=0))
    # second Bernstein coefficient b1 = a0 + a1/4
    np.testing.assert_allclose(nc.poles[1], TAYLOR[0] + TAYLOR[1] / 4)
    assert nc.range == (0.5, 1.6)
    r = c.to_nurbs(restrict=True)
    np.testing.assert_allclose(r.poles[0], [4.228203, -1.253008, -2.529375], atol=5e-7)
    np.testing.assert_allclose(r.poles[-1], want, rtol=1e-13)


# ---------------------------------------------------------------------------
# bezier-curve.obj
# ---------------------------------------------------------------------------

BEZIER = np.array([
    [-2.3, 1.95, 0], [-2.2, 0.79, 0], [-2.34, -1.51, 0], [-1.53, -1.49, 0],
    [-0.72, -1.47, 0], [-0.78, 0.23, 0], [0.07, 0.25, 0], [0.92, 0.27, 0],
    [0.8, -1.61, 0], [1.62, -1.59, 0], [2.44, -1.57, 0], [2.69, 0.67, 0],
    [2.9, 1.98, 0],
])


def test_bezier_curve_example():
    d = Direction("bezier", 3, [0.0, 1.0, 2.0, 3.0, 4.0])
    assert check_direction(d, 13) == []
    c = FreeformCurve(d, BEZIER, None, (0.0, 4.0))
    # through d0, d3, d6, d9, d12 at the parm values
    np.testing.assert_allclose(c.evaluate([0, 1, 2, 3, 4]), BEZIER[::3], atol=1e-15)
    # tau = 0.5: (d0 + 3 d1 + 3 d2 + d3) / 8
    np.testing.assert_allclose(c.evaluate([0.5])[0], [-2.18125, -0.2125, 0.0], atol=1e-15)
    # tau = 2.5 (segment 2, t = 1/2): (d6 + 3 d7 + 3 d8 + d9) / 8
    x = (0.07 + 3 * 0.92 + 3 * 0.8 + 1.62) / 8
    y = (0.25 + 3 * 0.27 + 3 * -1.61 + -1.59) / 8
    np.testing.assert_allclose(c.evaluate([2.5])[0], [x, y, 0.0], atol=1e-15)
    # tangent at tau = 0: 3 (d1 - d0) / (tau_1 - tau_0)
    np.testing.assert_allclose(c.derivatives([0.0])[1][0], 3 * (BEZIER[1] - BEZIER[0]))
    assert c.segment_breaks().tolist() == [0, 1, 2, 3, 4]
    nc = c.to_nurbs()
    np.testing.assert_allclose(nc.poles, BEZIER)
    assert nc.multiplicities()[1].tolist() == [4, 3, 3, 3, 4]


# ---------------------------------------------------------------------------
# cardinal-surface.obj and legacy-cardinal-curve-30.obj
# ---------------------------------------------------------------------------

GRID16 = np.array([
    [-5.000000, -5.000000, 0.0], [-5.000000, -1.666667, 0.0], [-5.000000, 1.666667, 0.0],
    [-5.000000, 5.000000, 0.0], [-1.666667, -5.000000, 0.0], [-1.666667, -1.666667, 0.0],
    [-1.666667, 1.666667, 0.0], [-1.666667, 5.000000, 0.0], [1.666667, -5.000000, 0.0],
    [1.666667, -1.666667, 0.0], [1.666667, 1.666667, 0.0], [1.666667, 5.000000, 0.0],
    [5.000000, -5.000000, 0.0], [5.000000, -1.666667, 0.0], [5.000000, 1.666667, 0.0],
    [5.000000, 5.000000, 0.0],
])
SURF16 = [13, 14, 15, 16, 9, 10, 11, 12, 5, 6, 7, 8, 1, 2, 3, 4]


def test_cardinal_surface_example():
    pts = surf_grid(GRID16, SURF16, 4, 4)
    # point (i, j) is v[4(3-j) + i + 1]: x falls with j, y rises with i
    np.testing.assert_array_equal(pts[0, 0], [5, -5, 0])
    np.testing.assert_array_equal(pts[3, 0], [5, 5, 0])
    np.testing.assert_array_equal(pts[0, 3], [-5, -5, 0])
    d = Direction("cardinal", 3, [0.0, 1.0])
    s = FreeformSurface(d, d, pts, None, (0, 1, 0, 1))
    # interpolates the inner control points at the corners of the range
    np.testing.assert_allclose(s.evaluate([0, 1, 0, 1], [0, 0, 1, 1]),
                               [pts[1, 1], pts[2, 1], pts[1, 2], pts[2, 2]], atol=1e-15)
    # the middle: by symmetry of the data, (0, 0, 0)
    np.testing.assert_allclose(s.evaluate([0.5], [0.5])[0], [0, 0, 0], atol=1e-15)
    # Catmull-Rom reproduces linear data: y = -5/3 + 10/3 u, x = 5/3 - 10/3 v
    # (the file's 1.666667 is 5/3 to 6 digits)
    u = np.array([0.1, 0.25, 0.8])
    v = np.array([0.3, 0.6, 0.95])
    want = np.stack([5 / 3 - 10 / 3 * v, -5 / 3 + 10 / 3 * u, 0 * u], axis=1)
    np.testing.assert_allclose(s.evaluate(u, v), want, atol=2e-6)
    # the front faces +z? u runs along +y, v along -x: Su x Sv = (+y) x (-x) = +z
    np.testing.assert_allclose(s.normals([0.5], [0.5]), [[0, 0, 1]], atol=1e-15)


def test_legacy_cardinal_curve_example():
    pts = np.array([[2.57, 1.28, 0], [0.94, 1.34, 0], [-0.67, 0.82, 0],
                    [-0.77, -0.94, 0], [1.03, -1.35, 0], [3.07, -1.31, 0]])
    c = FreeformCurve(Direction("cardinal", 3, [0.0, 1.0, 2.0, 3.0]), pts, None, (0, 3))
    np.testing.assert_allclose(c.evaluate([0, 1, 2, 3]), pts[1:5], atol=1e-15)
    # tau = 0.5: Bezier points b0 = c1, b1 = c1 + (c2 - c0)/6, b2 = c2 - (c3 - c1)/6, b3 = c2
    b0, b3 = pts[1], pts[2]
    b1 = pts[1] + (pts[2] - pts[0]) / 6
    b2 = pts[2] - (pts[3] - pts[1]) / 6
    np.testing.assert_allclose(c.evaluate([0.5])[0], (b0 + 3 * b1 + 3 * b2 + b3) / 8,
                               atol=1e-15)
    # tangent at a control point: (c_(i+1) - c_(i-1)) / 2 per unit parameter
    np.testing.assert_allclose(c.derivatives([1.0])[1][0], (pts[3] - pts[1]) / 2, atol=1e-14)


# ---------------------------------------------------------------------------
# bspline-surface.obj (uniform cubic, one span)
# ---------------------------------------------------------------------------


def test_bspline_surface_example():
    z_in, z_out = 11.977780, -7.808327
    verts = GRID16.copy()
    verts[:, 2] = z_out
    verts[[5, 6, 9, 10], 2] = z_in  # v6, v7, v10, v11
    pts = surf_grid(verts, SURF16, 4, 4)
    knots = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    d = Direction("bspline", 3, knots)
    assert d.valid_range() == (0.0, 1.0)
    s = FreeformSurface(d, d, pts, None, (0, 1, 0, 1))
    # uniform cubic basis at t = 0: (1/6, 2/3, 1/6, 0); the inner four points weigh
    # (2/3 + 1/6)^2 = 25/36
    z00 = z_out + 25 / 36 * (z_in - z_out)
    # at t = 1/2: (1/48, 23/48, 23/48, 1/48), inner weight (46/48)^2
    zmid = z_out + (46 / 48) ** 2 * (z_in - z_out)
    got = s.evaluate([0, 0.5, 1], [0, 0.5, 0])
    np.testing.assert_allclose(got[0], [5 / 3, -5 / 3, z00], atol=1e-6)
    np.testing.assert_allclose(got[1], [0, 0, zmid], atol=1e-6)
    np.testing.assert_allclose(got[0, 2], 5.932025, atol=5e-7)
    np.testing.assert_allclose(got[1, 2], 10.363289, atol=5e-7)
    # symmetric data: (1, 0) mirrors (0, 0) in y
    np.testing.assert_allclose(got[2], [5 / 3, 5 / 3, z00], atol=1e-6)
    # the exact B-spline form keeps the knots; restricted it is one Bezier patch
    ns = s.to_nurbs()
    np.testing.assert_array_equal(ns.knots_u, knots)
    r = s.to_nurbs(restrict=True)
    np.testing.assert_array_equal(r.knots_u, [0, 0, 0, 0, 1, 1, 1, 1])
    np.testing.assert_allclose(r.poles[0, 0], got[0], atol=1e-12)


# ---------------------------------------------------------------------------
# rational-bspline-surface.obj and trimmed-nurbs.obj
# ---------------------------------------------------------------------------

RAT_V = np.array([
    [-1.3, -1.0, 0.0, 1.0], [0.1, -1.0, 0.4, 7.6], [1.4, -1.0, 0.0, 2.3],
    [-1.4, 0.0, 0.2, 1.0], [0.1, 0.0, 0.9, 0.5], [1.3, 0.0, 0.4, 1.5],
    [-1.4, 1.0, 0.0, 2.3], [0.1, 1.0, 0.3, 6.1], [1.1, 1.0, 0.0, 3.3],
])
RAT_VT = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 0.5], [0.5, 0.5], [1.0, 0.5],
                   [0.0, 1.0], [0.5, 1.0], [1.0, 1.0]])


def rational_surface() -> FreeformSurface:
    refs = list(range(1, 10))
    grid = surf_grid(RAT_V, refs, 3, 3)
    tex = surf_grid(RAT_VT, refs, 3, 3)
    d = Direction("bspline", 2, [0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    return FreeformSurface(d, d, grid[..., :3], grid[..., 3], (0, 1, 0, 1), texcoords=tex)


def test_rational_bspline_surface_example():
    s = rational_surface()
    got = s.evaluate([0, 1, 0.5], [0, 1, 0.5])
    np.testing.assert_allclose(got[0], [-1.3, -1.0, 0.0])  # corner d00
    np.testing.assert_allclose(got[1], [1.1, 1.0, 0.0])  # corner d22
    # (1/2, 1/2): Bernstein (1/4, 1/2, 1/4) each way; corners 1/16, edges 1/8, centre 1/4
    w = (1 + 2.3 + 2.3 + 3.3) / 16 + (7.6 + 1 + 1.5 + 6.1) / 8 + 0.5 / 4
    x = ((-1.3 * 1 + 1.4 * 2.3 - 1.4 * 2.3 + 1.1 * 3.3) / 16
         + (0.1 * 7.6 - 1.4 * 1 + 1.3 * 1.5 + 0.1 * 6.1) / 8 + 0.1 * 0.5 / 4)
    y = ((-1.0 * 1 - 1.0 * 2.3 + 1.0 * 2.3 + 1.0 * 3.3) / 16
         + (-1.0 * 7.6 + 0.0 + 0.0 + 1.0 * 6.1) / 8 + 0.0)
    z = ((0.0 + 0.0 + 0.0 + 0.0) / 16 + (0.4 * 7.6 + 0.2 * 1 + 0.4 * 1.5 + 0.3 * 6.1) / 8
         + 0.9 * 0.5 / 4)
    assert w == pytest.approx(2.70625)
    np.testing.assert_allclose(got[2], [x / w, y / w, z / w], rtol=1e-14)
    # texture vertices on a regular grid, interpolated NON-rationally: T = (u, v, 0)
    u = np.array([0.1, 0.3, 0.9])
    v = np.array([0.7, 0.2, 0.5])
    np.testing.assert_allclose(s.texture(u, v), np.stack([u, v, 0 * u], axis=1), atol=1e-15)
    nc = s.to_nurbs()
    assert nc.rational and nc.weights[1, 0] == 7.6
    np.testing.assert_allclose(nc.evaluate([0.5], [0.5])[0], got[2], rtol=1e-14)


def test_trimmed_nurbs_trim_curve_example():
    """The curv2 of trimmed-nurbs.obj: rational Bezier, degree 3, 7 points (the first vp
    reused at the end), parm 0 1 2; closed."""
    vp = np.array([[-0.675, 1.850, 3.000], [0.915, 1.930, 1.0], [2.485, 0.470, 2.000],
                   [2.485, -1.030, 1.0], [1.605, -1.890, 10.700], [-0.745, -0.654, 0.500]])
    refs = [0, 1, 2, 3, 4, 5, 0]
    c = FreeformCurve(Direction("bezier", 3, [0.0, 1.0, 2.0]), vp[refs, :2], vp[refs, 2],
                      (0.0, 2.0))
    ends = c.evaluate([0.0, 1.0, 2.0])
    np.testing.assert_allclose(ends, vp[[0, 3, 0], :2], atol=1e-15)
    # t = 1/2 in segment 0: weights 3, 1, 2, 1 with Bernstein 1/8, 3/8, 3/8, 1/8
    b = np.array([1, 3, 3, 1]) / 8
    w = vp[:4, 2]
    want = (b * w) @ vp[:4, :2] / (b @ w)
    np.testing.assert_allclose(c.evaluate([0.5])[0], want, rtol=1e-14)


# ---------------------------------------------------------------------------
# bmatrix attribute snippets
# ---------------------------------------------------------------------------


def test_bmatrix_bezier_surface_equals_bezier():
    """bmatrix-bezier-surface-attrs.obj: the Bezier matrix with step 3 is cstype bezier."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(7, 4, 3))
    du = Direction("bmatrix", 3, [0.0, 1.0, 2.0], BMAT_BEZIER3.ravel(), 3)
    dv = Direction("bmatrix", 3, [0.0, 1.0], BMAT_BEZIER3.ravel(), 3)
    s = FreeformSurface(du, dv, pts, None, (0, 2, 0, 1))
    ref = FreeformSurface(Direction("bezier", 3, [0.0, 1.0, 2.0]),
                          Direction("bezier", 3, [0.0, 1.0]), pts, None, (0, 2, 0, 1))
    u = rng.uniform(0, 2, 100)
    v = rng.uniform(0, 1, 100)
    np.testing.assert_allclose(s.evaluate(u, v), ref.evaluate(u, v), atol=1e-14)
    np.testing.assert_allclose(s.to_nurbs().poles, ref.to_nurbs().poles, atol=1e-14)


def test_bmatrix_bezier_bspline_surface_example():
    """bmatrix-bezier-bspline-attrs.obj: Bezier in u (step 3), uniform cubic B-spline in v
    (step 1) with the spec's 5-digit matrix (0.16666 for 1/6): equal to the exact
    B-spline to about 1e-4 of the data."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, size=(4, 6, 3))
    du = Direction("bmatrix", 3, [0.0, 1.0], BMAT_BEZIER3, 3)
    dv = Direction("bmatrix", 3, [0.0, 1.0, 2.0, 3.0], BMAT_BSPLINE3_SPEC, 1)
    assert check_direction(du, 4) == [] and check_direction(dv, 6) == []
    s = FreeformSurface(du, dv, pts, None, (0, 1, 0, 3))
    ref = FreeformSurface(Direction("bezier", 3, [0.0, 1.0]),
                          Direction("bspline", 3, np.arange(-3.0, 7.0)), pts, None, (0, 1, 0, 3))
    u = rng.uniform(0, 1, 100)
    v = rng.uniform(0, 3, 100)
    dev = np.abs(s.evaluate(u, v) - ref.evaluate(u, v)).max()
    assert 1e-6 < dev < 1e-4  # the truncation of 1/6 and 2/3 shows, and no more
    # continuity holds structurally, so the conversion joins with multiplicity 3
    assert dv.structural_joins()
    assert s.to_nurbs().multiplicities_v()[1].tolist() == [4, 3, 3, 4]


def test_hermite_curve_example():
    """bmatrix-hermite-curve-attrs.obj with one segment: points p0, p1, tangents r0, r1."""
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, -3.0, 0.0]])
    d = Direction("bmatrix", 3, [0.0, 1.0], BMAT_HERMITE.ravel(), 2)
    c = FreeformCurve(d, pts, None, (0, 1))
    p, dp = c.derivatives([0.0, 0.5, 1.0])
    np.testing.assert_allclose(p[[0, 2]], pts[[0, 1]], atol=1e-15)
    np.testing.assert_allclose(dp[[0, 2]], pts[[2, 3]], atol=1e-14)
    # t = 1/2: (p0 + p1)/2 + (r0 - r1)/8 = (1.5, 0.75, 0)
    np.testing.assert_allclose(p[1], [1.5, 0.75, 0.0], atol=1e-15)
    # Bezier form: b1 = p0 + r0/3, b2 = p1 - r1/3
    nc = c.to_nurbs()
    np.testing.assert_allclose(nc.poles, [[0, 0, 0], [0, 1, 0], [3, 1, 0], [3, 0, 0]],
                               atol=1e-15)
