"""Section-4 consistency rules of one free-form parameter direction.

:func:`check_direction` is THE single place where the count, degree, ``bmat``,
``step``, ``parm`` order and knot multiplicity rules live; the audit and the
element constructors both call it. :func:`check_range` checks an element's
evaluation range against the direction's valid range.

Both return a list of ``(Code, message)`` pairs; an empty list means consistent.
"""

from __future__ import annotations

from math import isfinite
from operator import sub

import numpy as np

from ..diagnostics import Code
from ..limits import DEFAULT_LIMITS, Limits
from ..tolerance import DEFAULT, Tolerance
from .basis import CSTYPES, Direction, min_points, parm_for_points
from .knots import Problem, knot_eps, multiplicity_problems


def _is_int(x) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def _as_int(x):
    """x as an int when it is an integer or an integral float, else x unchanged."""
    if isinstance(x, float) and x.is_integer():
        return int(x)
    return x


def check_direction(direction: Direction, n_points: int, tol: Tolerance = DEFAULT,
                    limits: Limits = DEFAULT_LIMITS) -> list[Problem]:
    """Consistency of one direction with ``n_points`` control points in it.

    Codes: MISSING_CSTYPE (unknown or missing type), MISSING_DEGREE, BAD_DEGREE (< 1),
    DEGREE_TOO_HIGH (> ``limits.max_degree``, 20), MISSING_PARM, BAD_NUMBER (non-finite
    parm or bmat values), PARM_DECREASING, PARM_NOT_STRICT (equal values for a
    non-bspline type, within ``tol.knot * max(1, max |parm|)``), KNOT_MULTIPLICITY
    (bspline: end knots more than n+1, interior knots more than n), MISSING_BMAT,
    BMAT_SIZE, MISSING_STEP, STEP_INVALID, TOO_FEW_POINTS (fewer than 2, or fewer than
    one segment needs), COUNT_MISMATCH (points, parm values, degree and step disagree
    with the type's rule, 5.3-5.7), EMPTY_RANGE (bspline whose valid range
    x_n..x_(K+1) is empty).

    A cardinal direction's degree is always 3 (``Direction`` sets it); a different
    declared degree is not reported here: the spec says it is ignored, and an audit
    that wants to warn can compare ``direction.declared_degree``.

    The answer depends on these inputs only, and files repeat the same few directions
    (the reader checks each element, the loop checks and the B-rep build construct
    its curve again): it is remembered per distinct direction (values, types and
    bytes of the parm and bmat arrays), and a new list is returned each time.
    """
    key = _direction_key(direction, n_points, tol, limits)
    if key is not None:
        hit = _CHECKED.get(key)
        if hit is not None and hit[0] is tol and hit[1] is limits:
            return list(hit[2])
    out = _check_direction(direction, n_points, tol, limits)
    if key is not None:
        if len(_CHECKED) >= 4096:
            _CHECKED.clear()
        _CHECKED[key] = (tol, limits, tuple(out))
    return out


# distinct direction -> (tol, limits, problems); tol and limits by identity, kept alive
_CHECKED: dict[tuple, tuple[Tolerance, Limits, tuple[Problem, ...]]] = {}


def _array_key(a) -> tuple | None:
    if a is None:
        return ()
    if isinstance(a, np.ndarray) and a.dtype == np.float64:
        return (a.shape, a.tobytes())
    return None


def _direction_key(direction: Direction, n_points: int, tol: Tolerance,
                   limits: Limits) -> tuple | None:
    """The inputs of :func:`check_direction` as a dict key, or None when one is not a
    plain value (then nothing is remembered)."""
    parm, bmat = _array_key(direction.parm), _array_key(direction.bmat)
    if parm is None or bmat is None:
        return None
    d, step = direction.degree, direction.step
    key = (direction.cstype, type(d), d, parm, bmat, type(step), step, n_points,
           type(n_points), id(tol), id(limits))
    try:
        hash(key)
    except TypeError:
        return None
    return key


def _check_direction(direction: Direction, n_points: int, tol: Tolerance,
                     limits: Limits) -> list[Problem]:
    cs = direction.cstype
    if cs not in CSTYPES:
        return [(Code.MISSING_CSTYPE, f"no valid cstype (got {cs!r})")]
    out, n = _check_degree(direction.degree, limits)
    if n is None:
        return out
    parm_out, parm_ok = _check_parm(cs, n, direction.parm, tol)
    out += parm_out
    step_ok = True
    if cs == "bmatrix":
        bmat_out, step_ok = _check_bmat_step(direction, n)
        out += bmat_out
    out += _check_counts(direction, n, n_points, parm_ok, step_ok)
    return out


def _check_degree(degree, limits: Limits) -> tuple[list[Problem], int | None]:
    """MISSING_DEGREE, BAD_DEGREE, DEGREE_TOO_HIGH; the degree as an int when usable."""
    if degree is None:
        return [(Code.MISSING_DEGREE, "no degree")], None
    n = _as_int(degree)
    if not _is_int(n):
        return [(Code.BAD_DEGREE, f"degree {n!r} is not an integer")], None
    n = int(n)
    if n < 1:
        return [(Code.BAD_DEGREE, f"degree {n} is below 1")], None
    if n > limits.max_degree:
        return [(Code.DEGREE_TOO_HIGH,
                 f"degree {n} is above the maximum {limits.max_degree}")], None
    return [], n


def _check_parm(cs: str, n: int, parm: np.ndarray | None,
                tol: Tolerance) -> tuple[list[Problem], bool]:
    """The parm list: present, finite, ordered (strictly for non-bspline), knot
    multiplicities (bspline), at least 2 values. Returns (problems, parm usable)."""
    if parm is None or parm.size == 0:
        return [(Code.MISSING_PARM, "no parm values")], False
    if parm.dtype == np.float64 and parm.ndim == 1:
        return _check_parm_list(cs, n, parm, parm.tolist(), tol)
    return _check_parm_array(cs, n, parm, tol)


def _check_parm_array(cs: str, n: int, parm: np.ndarray,
                      tol: Tolerance) -> tuple[list[Problem], bool]:
    """:func:`_check_parm` of a non-empty parm of any dtype, with numpy."""
    if parm.dtype == object or not np.all(np.isfinite(parm)):
        return [(Code.BAD_NUMBER, "parm values must be finite numbers")], False
    out: list[Problem] = []
    parm_ok = False
    d = np.diff(parm)
    if np.any(d < 0):
        k = int(np.argmax(d < 0))
        out.append((Code.PARM_DECREASING,
                    f"parm values decrease: {float(parm[k]):g} then {float(parm[k + 1]):g} "
                    f"(values {k + 1} and {k + 2})"))
    elif cs != "bspline":
        eps = knot_eps(parm, tol)
        if np.any(d <= eps):
            k = int(np.argmax(d <= eps))
            out.append((Code.PARM_NOT_STRICT,
                        f"{cs} parm values must increase strictly: values {k + 1} and "
                        f"{k + 2} are both {float(parm[k]):g}"))
        else:
            parm_ok = True
    else:
        mult = multiplicity_problems(parm, n, tol)
        out += mult
        parm_ok = not mult
    if parm.size < 2:
        out.append((Code.COUNT_MISMATCH, "parm needs at least 2 values"))
        parm_ok = False
    return out, parm_ok


def _check_parm_list(cs: str, n: int, parm: np.ndarray, vals: list[float],
                     tol: Tolerance) -> tuple[list[Problem], bool]:
    """:func:`_check_parm` of a 1-D float64 parm with plain floats (``vals``: the same
    values; parm vectors are short, and numpy's per-call cost dominated): the same
    arithmetic (IEEE subtraction and comparison), the same problems in the same order."""
    if not all(map(isfinite, vals)):
        return [(Code.BAD_NUMBER, "parm values must be finite numbers")], False
    out: list[Problem] = []
    parm_ok = False
    d = list(map(sub, vals[1:], vals))  # np.diff
    if d and min(d) < 0:
        k = next(k for k, x in enumerate(d) if x < 0)
        out.append((Code.PARM_DECREASING,
                    f"parm values decrease: {vals[k]:g} then {vals[k + 1]:g} "
                    f"(values {k + 1} and {k + 2})"))
    elif cs != "bspline":
        eps = tol.knot * max(1.0, max(map(abs, vals)))  # knot_eps, on the same floats
        if d and min(d) <= eps:
            k = next(k for k, x in enumerate(d) if x <= eps)
            out.append((Code.PARM_NOT_STRICT,
                        f"{cs} parm values must increase strictly: values {k + 1} and "
                        f"{k + 2} are both {vals[k]:g}"))
        else:
            parm_ok = True
    else:
        mult = multiplicity_problems(parm, n, tol) if _may_repeat(vals, n, tol) else []
        out += mult
        parm_ok = not mult
    if len(vals) < 2:
        out.append((Code.COUNT_MISMATCH, "parm needs at least 2 values"))
        parm_ok = False
    return out, parm_ok


def _may_repeat(vals: list[float], n: int, tol: Tolerance) -> bool:
    """False when no knot can exceed its multiplicity limit (:func:`multiplicity_problems`
    finds nothing): the runs of knots within the merge distance of the first of their
    run (the merge of :func:`wfbridge.freeform.knots.merge_knots`, same floats), at most
    n + 1 long at the ends and n inside. Only a filter: the rule and its messages stay
    in ``knots``."""
    eps = tol.knot * max(1.0, max(map(abs, vals)))
    runs = [1]
    head = vals[0]
    for x in vals[1:]:
        if abs(x - head) <= eps:
            runs[-1] += 1
        else:
            head = x
            runs.append(1)
    if runs[0] > n + 1 or runs[-1] > n + 1:
        return True
    return any(m > n for m in runs[1:-1])


def _check_bmat_step(direction: Direction, n: int) -> tuple[list[Problem], bool]:
    """bmatrix only: the bmat (present, numeric, (n+1) x (n+1), finite) and the step (a
    positive integer). Returns (problems, step usable)."""
    out: list[Problem] = []
    bm = direction.bmat
    if bm is None:
        out.append((Code.MISSING_BMAT, "bmatrix needs a bmat"))
    elif bm.dtype == object:
        out.append((Code.BAD_NUMBER, "bmat values must be numbers"))
    elif bm.shape != (n + 1, n + 1):
        out.append((Code.BMAT_SIZE,
                    f"bmat for degree {n} needs ({n + 1}) x ({n + 1}) = {(n + 1) ** 2} "
                    f"values, got {bm.size}"))
    elif not np.all(np.isfinite(bm)):
        out.append((Code.BAD_NUMBER, "bmat values must be finite"))
    if direction.step is None:
        out.append((Code.MISSING_STEP, "bmatrix needs a step"))
        return out, False
    s = _as_int(direction.step)
    if not _is_int(s) or s < 1:
        out.append((Code.STEP_INVALID, f"step must be a positive integer, got {s!r}"))
        return out, False
    return out, True


def _divisibility_message(cs: str, n: int, n_points: int, step: int) -> str:
    """Why ``n_points`` control points do not make whole segments (not for cardinal or
    bspline, whose counts always divide)."""
    k = n_points - 1
    if cs == "bezier":
        return (f"bezier of degree {n}: {n_points} control points, K = {k} is not "
                f"divisible by {n}")
    if cs == "taylor":
        return (f"taylor of degree {n}: {n_points} control points is not a multiple "
                f"of {n + 1}")
    return (f"bmatrix of degree {n}, step {step}: K - n = {k - n} is not divisible "
            f"by the step")


def _count_message(cs: str, n: int, n_points: int, step: int, need: int, got: int) -> str:
    """The parm count ``need`` that ``n_points`` control points need, in the type's terms."""
    if cs == "bspline":
        return (f"bspline of degree {n} with {n_points} control points needs "
                f"{need} knots (points + degree + 1), got {got}")
    if cs == "bezier":
        rule = "K/n + 1"
        what = f"bezier of degree {n} with {n_points} control points"
    elif cs == "cardinal":
        rule = "K - 1"
        what = f"cardinal with {n_points} control points"
    elif cs == "taylor":
        rule = "(K+1)/(n+1) + 1"
        what = f"taylor of degree {n} with {n_points} control points"
    else:
        rule = "(K-n)/s + 2"
        what = f"bmatrix of degree {n}, step {step} with {n_points} control points"
    return f"{what} needs {rule} = {need} parm values, got {got}"


def _check_counts(direction: Direction, n: int, n_points: int, parm_ok: bool,
                  step_ok: bool) -> list[Problem]:
    """TOO_FEW_POINTS, then the count rule (:func:`parm_for_points`): COUNT_MISMATCH,
    and EMPTY_RANGE for a bspline whose valid range is empty."""
    cs = direction.cstype
    need_points = max(2, min_points(cs, n))
    if n_points < need_points:
        return [(Code.TOO_FEW_POINTS,
                 f"{n_points} control points; {cs} of degree {n} needs at least "
                 f"{need_points}")]
    parm = direction.parm
    if parm is None or parm.size < 2 or parm.dtype == object or not step_ok:
        return []
    p = int(parm.size)
    step = int(_as_int(direction.step)) if cs == "bmatrix" else 0
    need = parm_for_points(cs, n, n_points, step)
    if need is None:
        return [(Code.COUNT_MISMATCH, _divisibility_message(cs, n, n_points, step))]
    if p != need:
        return [(Code.COUNT_MISMATCH, _count_message(cs, n, n_points, step, need, p))]
    k = n_points - 1
    if cs == "bspline" and parm_ok and not parm[k + 1] > parm[n]:
        return [(Code.EMPTY_RANGE,
                 f"valid range x_{n}..x_{k + 1} = {float(parm[n]):g}..{float(parm[k + 1]):g} "
                 "is empty")]
    return []


def check_range(direction: Direction, lo: float, hi: float,
                tol: Tolerance = DEFAULT) -> list[Problem]:
    """The evaluation range lo..hi of an element against the direction's valid range.

    EMPTY_RANGE when not lo < hi; RANGE_OUTSIDE when it leaves parm[0]..parm[-1]
    (x_n..x_(K+1) for bspline) by more than ``tol.knot * max(1, |a|, |b|)``. Returns [] when the
    direction itself is too broken to have a valid range (check_direction says why).
    """
    out: list[Problem] = []
    try:
        lo = float(lo)
        hi = float(hi)
    except (TypeError, ValueError):
        return [(Code.BAD_NUMBER, f"range {lo!r}..{hi!r} is not numeric")]
    if not (isfinite(lo) and isfinite(hi)):
        return [(Code.BAD_NUMBER, f"range {lo!r}..{hi!r} is not finite")]
    if not lo < hi:
        out.append((Code.EMPTY_RANGE, f"range {float(lo):g}..{float(hi):g} is empty"))
    try:
        a, b = direction.valid_range()
    except (TypeError, ValueError, IndexError, AttributeError):
        return out
    if not (isfinite(a) and isfinite(b)):
        return out
    eps = tol.knot * max(1.0, abs(a), abs(b))
    if min(lo, hi) < a - eps or max(lo, hi) > b + eps:
        out.append(
            (
                Code.RANGE_OUTSIDE,
                f"range {float(lo):g}..{float(hi):g} is outside the valid parameter range "
                f"{float(a):g}..{float(b):g}",
            )
        )
    return out
