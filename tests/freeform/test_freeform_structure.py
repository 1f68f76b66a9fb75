"""The free-form package's seams: one count rule, one multiplicity rule, tolerances and
limits that reach the rules, errors with codes and locations, and the old names."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import wfbridge.freeform as ff
from wfbridge.diagnostics import Code, FreeformError, Location
from wfbridge.freeform import (
    CSTYPES,
    Direction,
    FreeformCurve,
    FreeformSurface,
    basis,
    check_direction,
    check_range,
    parm_for_points,
    points_for_parm,
)
from wfbridge.freeform import nurbs as ff_nurbs
from wfbridge.freeform.convert import JOIN_TOL
from wfbridge.freeform.knots import merge_knots, multiplicity_problems
from wfbridge.freeform.nurbs import NurbsCurve
from wfbridge.limits import DEFAULT_LIMITS
from wfbridge.tolerance import DEFAULT

FREEFORM = Path(ff.__file__).parent

# -- one count rule ------------------------------------------------------------------


@pytest.mark.parametrize("cstype", CSTYPES)
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
@pytest.mark.parametrize("step", [1, 2, 4])
def test_count_rule_is_one_rule_both_ways(cstype, degree, step):
    n = 3 if cstype == "cardinal" else degree
    for p in range(2, 8):
        k = points_for_parm(cstype, n, p, step)
        assert k is not None
        assert parm_for_points(cstype, n, k, step) == p
        parm = np.arange(p, dtype=float)
        d = Direction(cstype, n, parm, None, step)
        assert d.expected_points() == k
        if cstype == "bspline" or k < n + 1:
            continue
        # a consistent count passes check_direction's count rule; one more point fails it
        bmat = np.eye(n + 1) if cstype == "bmatrix" else None
        d = Direction(cstype, n, parm, bmat, step)
        assert Code.COUNT_MISMATCH not in [c for c, _ in check_direction(d, k)]
        assert Code.COUNT_MISMATCH in [c for c, _ in check_direction(d, k + 1)]


def test_count_rule_unknown_for_bmatrix_without_step():
    assert points_for_parm("bmatrix", 3, 4, None) is None
    assert Direction("bmatrix", 3, [0, 1, 2]).expected_points() is None


def test_one_cstypes_tuple():
    assert ff.CSTYPES is basis.CSTYPES
    assert set(CSTYPES) == {"bezier", "bspline", "cardinal", "taylor", "bmatrix"}


# -- one knot multiplicity rule ------------------------------------------------------


def test_nurbs_check_and_check_direction_share_the_multiplicity_rule():
    knots = np.array([0, 0, 0, 1, 1, 1, 2, 2, 2], dtype=float)  # interior 1 three times
    d = Direction("bspline", 2, knots)
    from_direction = [p for p in check_direction(d, 6) if p[0] is Code.KNOT_MULTIPLICITY]
    nc = NurbsCurve(2, knots, np.zeros((6, 3)), None, (0.0, 2.0))
    from_nurbs = [p for p in nc.check() if p[0] is Code.KNOT_MULTIPLICITY]
    assert from_direction == from_nurbs == multiplicity_problems(knots, 2)
    assert len(from_direction) == 1


def test_knot_merge_scale_is_max_abs_knot():
    # knots around 1000 with span 1: eps = 1e-10 * 1000, not 1e-10 * span
    distinct, mult = merge_knots(np.array([1000.0, 1000.0 + 5e-8, 1001.0]))
    assert distinct.size == 2 and list(mult) == [2, 1]


# -- tolerances and limits reach the rules -------------------------------------------


def test_callers_tolerance_reaches_check_direction_and_check_range():
    d = Direction("bezier", 1, [0.0, 1e-6, 1.0])
    assert check_direction(d, 3) == []
    loose = dataclasses.replace(DEFAULT, knot=1e-5)
    assert [c for c, _ in check_direction(d, 3, loose)] == [Code.PARM_NOT_STRICT]
    assert check_range(d, 0.0, 1.0 + 1e-7) != []
    assert check_range(d, 0.0, 1.0 + 1e-7, loose) == []


def test_callers_limits_reach_the_degree_rule():
    d = Direction("bezier", 4, [0.0, 1.0])
    assert check_direction(d, 5) == []
    low = dataclasses.replace(DEFAULT_LIMITS, max_degree=3)
    assert [c for c, _ in check_direction(d, 5, limits=low)] == [Code.DEGREE_TOO_HIGH]
    with pytest.raises(FreeformError) as e:
        FreeformCurve(d, np.zeros((5, 3)), None, (0, 1), limits=low)
    assert e.value.code is Code.DEGREE_TOO_HIGH


def test_segment_join_tolerance_is_a_field():
    assert JOIN_TOL == DEFAULT.segment_join == 1e-12
    # taylor segments share no control points: joined only when the data meet
    d = Direction("taylor", 1, [0.0, 1.0, 2.0])
    pts = np.array([[0, 0, 0], [1, 0, 0], [1 + 1e-9, 0, 0], [1, 0, 0]], dtype=float)
    strict = FreeformCurve(d, pts, None, (0, 2)).to_nurbs()
    loose = FreeformCurve(d, pts, None, (0, 2),
                          tol=dataclasses.replace(DEFAULT, segment_join=1e-6)).to_nurbs()
    assert strict.poles.shape[0] == 4 and loose.poles.shape[0] == 3


def test_gather_budget_from_limits_gives_the_same_values():
    d = Direction("bezier", 3, [0.0, 1.0])
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (4, 4, 3))
    u, v = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50)
    tiny = dataclasses.replace(DEFAULT_LIMITS, gather_budget=1)
    a = FreeformSurface(d, d, pts, None, (0, 1, 0, 1)).evaluate(u, v)
    b = FreeformSurface(d, d, pts, None, (0, 1, 0, 1), limits=tiny).evaluate(u, v)
    assert np.array_equal(a, b)


# -- errors carry a code and the element's location ----------------------------------


def test_constructor_errors_carry_code_and_location():
    loc = Location("a.obj", 7, 1, "curv 2")
    with pytest.raises(FreeformError) as e:
        FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros((3, 3)), None, (0, 1),
                      location=loc)
    assert e.value.code is Code.COUNT_MISMATCH
    assert e.value.location == loc
    with pytest.raises(FreeformError) as e:
        FreeformCurve(Direction("bezier", 1, [0, 1]), np.zeros((2, 3)), None, (0,),
                      location=loc)
    assert e.value.code is Code.ARG_COUNT and e.value.location == loc


def test_restrict_and_valid_range_errors_carry_codes():
    nc = FreeformCurve(Direction("bezier", 1, [0, 1]), np.eye(3)[:2], None, (0, 1)).to_nurbs()
    with pytest.raises(FreeformError) as e:
        nc.restrict(0.5, 0.5)
    assert e.value.code is Code.EMPTY_RANGE
    with pytest.raises(FreeformError) as e:
        Direction("bspline", 2, [0, 0, 1]).valid_range()
    assert e.value.code is Code.MISSING_PARM
    with pytest.raises(FreeformError) as e:
        Direction("bezier", 1, None).valid_range()
    assert e.value.code is Code.MISSING_PARM


# -- names -----------------------------------------------------------------------------


def test_control_normals_and_texcoords_with_old_names_as_aliases():
    d = Direction("bezier", 1, [0, 1])
    pts = np.zeros((2, 2, 3))
    pts[1, :, 0] = 1
    pts[:, 1, 1] = 1
    nrm = np.zeros((2, 2, 3))
    nrm[..., 2] = 1
    tex = np.zeros((2, 2, 2))
    new = FreeformSurface(d, d, pts, None, (0, 1, 0, 1), control_texcoords=tex,
                          control_normals=nrm)
    old = FreeformSurface(d, d, pts, None, (0, 1, 0, 1), texcoords=tex, normals=nrm)
    for s in (new, old):
        assert np.array_equal(s.control_normals, nrm)
        assert s.normals_data is s.control_normals
        assert np.array_equal(s.control_texcoords, tex)
        assert s.texcoords is s.control_texcoords
    assert np.array_equal(new.vertex_normals([0.5], [0.5]), old.vertex_normals([0.5], [0.5]))
    assert callable(new.normals)


def test_nurbs_forms_are_public_from_wfbridge_and_the_old_homes_are_gone():
    import importlib.util

    import wfbridge

    assert wfbridge.NurbsCurve is ff.NurbsCurve is ff_nurbs.NurbsCurve
    assert wfbridge.NurbsSurface is ff.NurbsSurface is ff_nurbs.NurbsSurface
    assert {"NurbsCurve", "NurbsSurface"} <= set(wfbridge.__all__)
    # the re-export modules were removed: one home for each name (issue 20)
    for gone in ("wfbridge.nurbs", "wfbridge.fastpath", "wfbridge.freeform.ops"):
        assert importlib.util.find_spec(gone) is None, gone


# -- layering --------------------------------------------------------------------------

ORDER = ["knots", "basis", "homogeneous", "nurbs", "convert", "checks", "validate", "curve",
         "surface", "__init__"]
ALLOWED_CORE = {"diagnostics", "tolerance", "limits"}


def _imports(path: Path) -> list[tuple[int, str]]:
    """(level, module) of every import anywhere in the file, functions included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            out.append((node.level, node.module or ""))
        elif isinstance(node, ast.Import):
            out.extend((0, a.name) for a in node.names)
    return out


@pytest.mark.parametrize("name", ORDER)
def test_freeform_imports_only_below_itself(name):
    for level, module in _imports(FREEFORM / f"{name}.py"):
        if level == 0:
            assert not module.startswith("wfbridge"), module
        elif level == 1:
            assert ORDER.index(module) < ORDER.index(name), (name, module)
        else:
            assert module in ALLOWED_CORE, (name, module)
