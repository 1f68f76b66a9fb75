"""Section-4 rules: check_direction / check_range codes, and constructor errors."""

from __future__ import annotations

import numpy as np
import pytest

from tests.reference.freeform import BMAT_BEZIER3, BMAT_HERMITE
from wfbridge.diagnostics import Code, FreeformError
from wfbridge.freeform import (
    Direction,
    FreeformCurve,
    FreeformSurface,
    check_direction,
    check_range,
)


def codes(problems) -> list[Code]:
    return [c for c, _ in problems]


# -- consistent directions -------------------------------------------------------

CONSISTENT = [
    (Direction("bezier", 3, [0, 1, 2, 3, 4]), 13),  # bezier-curve.obj
    (Direction("cardinal", 3, [0, 1, 2, 3]), 6),  # legacy-cardinal-curve-30.obj
    (Direction("cardinal", 3, [0, 1]), 4),  # cardinal-surface.obj
    (Direction("taylor", 4, [0, 2]), 5),  # taylor-curve.obj
    (Direction("bspline", 3, [-3, -2, -1, 0, 1, 2, 3, 4]), 4),  # bspline-surface.obj
    (Direction("bspline", 2, [0, 0, 0, 1, 1, 1]), 3),  # rational-bspline-surface.obj
    (Direction("bspline", 2, [-1, -1, -1, 2.5, 2.5, 2.5]), 3),  # trimmed-nurbs.obj
    (Direction("bezier", 3, [0, 1, 2]), 7),  # trimmed-nurbs.obj curv2 (rat bezier)
    (Direction("bmatrix", 3, [0, 1], BMAT_HERMITE, 2), 4),
    (Direction("bmatrix", 3, [0, 1, 2], BMAT_HERMITE, 2), 6),
    (Direction("bmatrix", 3, [0, 1, 2], BMAT_BEZIER3, 3), 7),
    (Direction("bmatrix", 3, [0, 1, 2, 3], BMAT_BEZIER3.ravel(), 1), 6),  # flat bmat list
    (Direction("bspline", 3, [0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2]), 7),  # interior mult n
    (Direction("bezier", 20, [0, 1]), 21),
]


@pytest.mark.parametrize("direction,n", CONSISTENT)
def test_consistent_directions(direction, n):
    assert check_direction(direction, n) == []


# -- each rule, one code ---------------------------------------------------------

BAD = [
    (Direction("bezier", 3, [0, 1, 2, 3]), 13, Code.COUNT_MISMATCH),
    (Direction("bezier", 3, [0, 1, 2, 3, 4]), 12, Code.COUNT_MISMATCH),  # K not divisible
    (Direction("cardinal", 3, [0, 1, 2]), 6, Code.COUNT_MISMATCH),
    (Direction("taylor", 4, [0, 1, 2]), 5, Code.COUNT_MISMATCH),
    (Direction("taylor", 4, [0, 1]), 6, Code.COUNT_MISMATCH),
    (Direction("bspline", 3, [0, 1, 2, 3, 4, 5, 6]), 4, Code.COUNT_MISMATCH),
    (Direction("bmatrix", 3, [0, 1, 2], BMAT_HERMITE, 2), 7, Code.COUNT_MISMATCH),
    (Direction("bmatrix", 3, [0, 1, 2, 3], BMAT_HERMITE, 2), 6, Code.COUNT_MISMATCH),
    (Direction("bmatrix", 3, [0, 1], np.ones(15), 2), 4, Code.BMAT_SIZE),
    (Direction("bmatrix", 3, [0, 1], np.ones((3, 3)), 2), 4, Code.BMAT_SIZE),
    (Direction("bmatrix", 2, [0, 1], BMAT_HERMITE, 2), 3, Code.BMAT_SIZE),
    (Direction("bmatrix", 3, [0, 1], None, 2), 4, Code.MISSING_BMAT),
    (Direction("bmatrix", 3, [0, 1], BMAT_HERMITE, None), 4, Code.MISSING_STEP),
    (Direction("bmatrix", 3, [0, 1], BMAT_HERMITE, 0), 4, Code.STEP_INVALID),
    (Direction("bmatrix", 3, [0, 1], BMAT_HERMITE, -2), 4, Code.STEP_INVALID),
    (Direction("bmatrix", 3, [0, 1], BMAT_HERMITE, 1.5), 4, Code.STEP_INVALID),
    (Direction("bezier", 21, [0, 1]), 22, Code.DEGREE_TOO_HIGH),
    (Direction("bspline", 25, list(range(52))), 26, Code.DEGREE_TOO_HIGH),
    (Direction("bezier", 0, [0, 1]), 1, Code.BAD_DEGREE),
    (Direction("taylor", -1, [0, 1]), 2, Code.BAD_DEGREE),
    (Direction("bezier", 3, [0, 2, 1]), 7, Code.PARM_DECREASING),
    (Direction("bspline", 1, [0, 1, 0.5, 2]), 2, Code.PARM_DECREASING),
    (Direction("bezier", 3, [0, 1, 1]), 7, Code.PARM_NOT_STRICT),
    (Direction("cardinal", 3, [0, 0]), 4, Code.PARM_NOT_STRICT),
    (Direction("taylor", 1, [0, 1 + 1e-14, 1]), 4, Code.PARM_DECREASING),
    (Direction("taylor", 1, [0, 1, 1 + 1e-13]), 4, Code.PARM_NOT_STRICT),  # within knot tol
    (Direction("bspline", 2, [0, 0, 0, 0, 1, 1, 1]), 4, Code.KNOT_MULTIPLICITY),  # end n+2
    (Direction("bspline", 2, [0, 0, 0, 0.5, 0.5, 0.5, 1, 1, 1]), 6, Code.KNOT_MULTIPLICITY),
    (Direction("bspline", 3, [0, 1, 2, 3, 3, 4, 5, 6]), 4, Code.EMPTY_RANGE),
    (Direction("bezier", 3, None), 4, Code.MISSING_PARM),
    (Direction("bezier", 3, []), 4, Code.MISSING_PARM),
    (Direction("bezier", 3, [0.0]), 4, Code.COUNT_MISMATCH),
    (Direction("bezier", 3, [0, float("nan")]), 4, Code.BAD_NUMBER),
    (Direction("bezier", 3, [0, 1]), 1, Code.TOO_FEW_POINTS),
    (Direction("bezier", 3, [0, 1]), 3, Code.TOO_FEW_POINTS),
    (Direction("cardinal", 3, [0, 1]), 3, Code.TOO_FEW_POINTS),
    (Direction("bspline", 3, [0, 1, 2, 3, 4, 5]), 2, Code.TOO_FEW_POINTS),
    (Direction("nurbs", 3, [0, 1]), 4, Code.MISSING_CSTYPE),
    (Direction("bezier", None, [0, 1]), 4, Code.MISSING_DEGREE),
]


@pytest.mark.parametrize("direction,n,code", BAD)
def test_each_rule_has_its_code(direction, n, code):
    got = check_direction(direction, n)
    assert got, f"{direction!r} with {n} points passed"
    assert codes(got)[0] == code, got
    assert all(isinstance(m, str) and m for _, m in got)


@pytest.mark.parametrize("direction,n,code", BAD)
def test_constructor_raises_freeform_error_with_the_code(direction, n, code):
    pts = np.zeros((max(n, 0), 3))
    with pytest.raises(FreeformError) as e:
        FreeformCurve(direction, pts, None, (0, 1))
    assert e.value.code == code
    assert e.value.diagnostic is not None and e.value.diagnostic.code == code
    assert isinstance(e.value, ValueError)  # FreeformError speaks the builtin too


def test_surface_reports_the_failing_direction():
    good = Direction("bezier", 3, [0, 1])
    bad = Direction("bezier", 3, [0, 1, 2])
    with pytest.raises(FreeformError) as e:
        FreeformSurface(good, bad, np.zeros((4, 4, 3)), None, (0, 1, 0, 1))
    assert e.value.code == Code.COUNT_MISMATCH
    assert "v direction" in str(e.value)
    with pytest.raises(FreeformError) as e:
        FreeformSurface(Direction("bezier", 21, [0, 1]), good, np.zeros((22, 4, 3)), None,
                        (0, 1, 0, 1))
    assert e.value.code == Code.DEGREE_TOO_HIGH


@pytest.mark.parametrize(
    "make",
    [
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros((2, 4)), None, (0, 1)),
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros(6), None, (0, 1)),
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros((2, 3)), [1.0], (0, 1)),
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), [["a", "b", "c"]] * 2, None,
                              (0, 1)),
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros((2, 3)), None, (0,)),
        lambda: FreeformCurve(Direction("bezier", 1, [0, 1]), np.full((2, 3), np.inf), None,
                              (0, 1)),
        lambda: FreeformSurface(Direction("bezier", 1, [0, 1]), Direction("bezier", 1, [0, 1]),
                                np.zeros((2, 3, 3)), None, (0, 1, 0, 1)),
        lambda: FreeformSurface(Direction("bezier", 1, [0, 1]), Direction("bezier", 1, [0, 1]),
                                np.zeros((2, 2, 3)), np.ones((2, 3)), (0, 1, 0, 1)),
        lambda: FreeformSurface(Direction("bezier", 1, [0, 1]), Direction("bezier", 1, [0, 1]),
                                np.zeros((2, 2, 3)), None, (0, 1, 0, 1),
                                texcoords=np.zeros((3, 2, 2))),
        lambda: FreeformCurve(Direction("bezier", 1, ["x", 1]), np.zeros((2, 3)), None,
                              (0, 1)),
        lambda: FreeformCurve(Direction("bmatrix", 1, [0, 1], [["a", 0], [0, 1]], 1),
                              np.zeros((2, 3)), None, (0, 1)),
    ],
)
def test_malformed_arrays_raise_freeform_error_not_numpy_errors(make):
    with pytest.raises(FreeformError) as e:
        make()
    assert e.value.code is not None


def test_check_range():
    d = Direction("bspline", 3, [-3, -2, -1, 0, 1, 2, 3, 4])
    assert d.valid_range() == (0.0, 1.0)
    assert check_range(d, 0, 1) == []
    assert check_range(d, 0.25, 0.5) == []
    assert codes(check_range(d, -0.5, 1)) == [Code.RANGE_OUTSIDE]
    assert codes(check_range(d, 0, 1.5)) == [Code.RANGE_OUTSIDE]
    assert codes(check_range(d, 0.5, 0.5)) == [Code.EMPTY_RANGE]
    assert Code.EMPTY_RANGE in codes(check_range(d, 0.75, 0.25))
    t = Direction("taylor", 4, [0, 2])
    assert check_range(t, 0.5, 1.6) == []  # taylor-curve.obj
    assert codes(check_range(t, 0.5, 2.5)) == [Code.RANGE_OUTSIDE]
    assert check_range(t, 0, 2 + 1e-12) == []  # within the knot tolerance
    assert codes(check_range(t, 0, float("inf"))) == [Code.BAD_NUMBER]
    # a broken direction has no valid range; only the range itself is checked
    assert check_range(Direction("bezier", 3, None), 0, 1) == []


def test_element_check_collects_range_and_weights():
    d = Direction("bezier", 1, [0, 1])
    c = FreeformCurve(d, np.zeros((2, 3)), [1.0, -1.0], (0.5, 3))
    assert set(codes(c.check())) == {Code.RANGE_OUTSIDE, Code.WEIGHT_NONPOSITIVE}
    s = FreeformSurface(d, d, np.zeros((2, 2, 3)), None, (0, 1, 1, 1))
    assert codes(s.check()) == [Code.EMPTY_RANGE]
    assert FreeformCurve(d, np.zeros((2, 2)), None, (0, 1)).check() == []


def test_segment_breaks_and_valid_range():
    d = Direction("bezier", 3, [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(d.segment_breaks(), [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(d.segment_breaks((0.5, 3)), [0.5, 1, 2, 3])
    np.testing.assert_array_equal(d.segment_breaks((1, 2)), [1, 2])
    assert d.valid_range() == (0.0, 4.0)
    b = Direction("bspline", 2, [-1, 0, 0, 1, 1, 2, 3, 3, 3])  # 6 poles, range x2..x6 = 0..3
    assert b.valid_range() == (0.0, 3.0)
    np.testing.assert_array_equal(b.segment_breaks(), [0, 1, 2, 3])
    np.testing.assert_array_equal(b.segment_breaks((0.5, 2.5)), [0.5, 1, 2, 2.5])
    assert b.n_segments == 3
    t = Direction("taylor", 4, [0, 2])
    np.testing.assert_array_equal(t.segment_breaks((0.5, 1.6)), [0.5, 1.6])
