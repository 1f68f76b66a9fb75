"""Section-4 consistency rules of one free-form parameter direction.

:func:`check_direction` is THE single place where the count, degree, ``bmat``,
``step``, ``parm`` order and knot multiplicity rules live; the audit and the
element constructors both call it. :func:`check_range` checks an element's
evaluation range against the direction's valid range.

Both return a list of ``(Code, message)`` pairs; an empty list means consistent.
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Code
from ..nurbs import _merge_knots
from ..tolerance import DEFAULT, MAX_DEGREE
from .basis import CSTYPES, Direction

Problem = tuple[Code, str]


def _knot_eps(values: np.ndarray) -> float:
    return DEFAULT.knot * max(1.0, float(np.max(np.abs(values))) if values.size else 1.0)


def _is_int(x) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def _min_points(cstype: str, n: int) -> int:
    """Fewest control points that make one segment."""
    if cstype == "cardinal":
        return 4
    return n + 1


def check_direction(direction: Direction, n_points: int) -> list[Problem]:
    """Consistency of one direction with ``n_points`` control points in it.

    Codes: MISSING_CSTYPE (unknown or missing type), MISSING_DEGREE, BAD_DEGREE (< 1),
    DEGREE_TOO_HIGH (> 20), MISSING_PARM, BAD_NUMBER (non-finite parm or bmat values),
    PARM_DECREASING, PARM_NOT_STRICT (equal values for a non-bspline type, compared with
    the project knot tolerance), KNOT_MULTIPLICITY (bspline: end knots more than n+1,
    interior knots more than n), MISSING_BMAT, BMAT_SIZE, MISSING_STEP, STEP_INVALID,
    TOO_FEW_POINTS (fewer than 2, or fewer than one segment needs), COUNT_MISMATCH
    (points, parm values, degree and step disagree with the type's rule, 5.3-5.7),
    EMPTY_RANGE (bspline whose valid range x_n..x_(K+1) is empty).

    A cardinal direction's degree is always 3 (``Direction`` sets it); a different
    declared degree is not reported here: the spec says it is ignored, and an audit
    that wants to warn can compare ``direction.declared_degree``.
    """
    out: list[Problem] = []
    cs = direction.cstype
    if cs not in CSTYPES:
        out.append((Code.MISSING_CSTYPE, f"no valid cstype (got {cs!r})"))
        return out
    n = direction.degree
    if n is None:
        out.append((Code.MISSING_DEGREE, "no degree"))
        return out
    if not _is_int(n):
        if isinstance(n, float) and n.is_integer():
            n = int(n)
        else:
            out.append((Code.BAD_DEGREE, f"degree {n!r} is not an integer"))
            return out
    n = int(n)
    if n < 1:
        out.append((Code.BAD_DEGREE, f"degree {n} is below 1"))
        return out
    if n > MAX_DEGREE:
        out.append((Code.DEGREE_TOO_HIGH, f"degree {n} is above the maximum {MAX_DEGREE}"))
        return out

    # -- parm ------------------------------------------------------------------
    parm = direction.parm
    parm_ok = False
    if parm is None or parm.size == 0:
        out.append((Code.MISSING_PARM, "no parm values"))
    elif parm.dtype == object or not np.all(np.isfinite(parm)):
        out.append((Code.BAD_NUMBER, "parm values must be finite numbers"))
    else:
        d = np.diff(parm)
        if np.any(d < 0):
            k = int(np.argmax(d < 0))
            out.append(
                (
                    Code.PARM_DECREASING,
                    f"parm values decrease: {float(parm[k]):g} then {float(parm[k + 1]):g} "
                    f"(values {k + 1} and {k + 2})",
                )
            )
        elif cs != "bspline":
            eps = _knot_eps(parm)
            if np.any(d <= eps):
                k = int(np.argmax(d <= eps))
                out.append(
                    (
                        Code.PARM_NOT_STRICT,
                        f"{cs} parm values must increase strictly: values {k + 1} and "
                        f"{k + 2} are both {float(parm[k]):g}",
                    )
                )
            else:
                parm_ok = True
        else:
            distinct, mult = _merge_knots(parm, DEFAULT.knot)
            bad = False
            for idx, (x, m) in enumerate(zip(distinct, mult, strict=True)):
                end = idx == 0 or idx == distinct.size - 1
                limit = n + 1 if end else n
                if m > limit:
                    where = "end" if end else "interior"
                    out.append(
                        (
                            Code.KNOT_MULTIPLICITY,
                            f"{where} knot {float(x):g} has multiplicity {int(m)}, "
                            f"at most {limit} allowed for degree {n}",
                        )
                    )
                    bad = True
            parm_ok = not bad
        if parm.size < 2:
            out.append((Code.COUNT_MISMATCH, "parm needs at least 2 values"))
            parm_ok = False

    # -- bmat and step -------------------------------------------------------------
    step_ok = True
    if cs == "bmatrix":
        bm = direction.bmat
        if bm is None:
            out.append((Code.MISSING_BMAT, "bmatrix needs a bmat"))
        elif bm.dtype == object:
            out.append((Code.BAD_NUMBER, "bmat values must be numbers"))
        elif bm.shape != (n + 1, n + 1):
            size = bm.size
            out.append(
                (
                    Code.BMAT_SIZE,
                    f"bmat for degree {n} needs ({n + 1}) x ({n + 1}) = {(n + 1) ** 2} "
                    f"values, got {size}",
                )
            )
        elif not np.all(np.isfinite(bm)):
            out.append((Code.BAD_NUMBER, "bmat values must be finite"))
        s = direction.step
        if s is None:
            out.append((Code.MISSING_STEP, "bmatrix needs a step"))
            step_ok = False
        else:
            if isinstance(s, float) and s.is_integer():
                s = int(s)
            if not _is_int(s) or s < 1:
                out.append((Code.STEP_INVALID, f"step must be a positive integer, got {s!r}"))
                step_ok = False

    # -- points and counts -----------------------------------------------------------
    need = _min_points(cs, n)
    if n_points < max(2, need):
        out.append(
            (
                Code.TOO_FEW_POINTS,
                f"{n_points} control points; {cs} of degree {n} needs at least {max(2, need)}",
            )
        )
        return out
    if parm is None or parm.size < 2 or parm.dtype == object or not step_ok:
        return out
    p = int(parm.size)
    K = n_points - 1
    if cs == "bspline":
        expect = n_points + n + 1
        if p != expect:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"bspline of degree {n} with {n_points} control points needs "
                    f"{expect} knots (points + degree + 1), got {p}",
                )
            )
        elif parm_ok and not parm[K + 1] > parm[n]:
            out.append(
                (
                    Code.EMPTY_RANGE,
                    f"valid range x_{n}..x_{K + 1} = {float(parm[n]):g}..{float(parm[K + 1]):g} is empty",
                )
            )
        return out
    if cs == "bezier":
        if K % n:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"bezier of degree {n}: {n_points} control points, K = {K} is not "
                    f"divisible by {n}",
                )
            )
        elif p != K // n + 1:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"bezier of degree {n} with {n_points} control points needs "
                    f"K/n + 1 = {K // n + 1} parm values, got {p}",
                )
            )
    elif cs == "cardinal":
        if p != K - 1:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"cardinal with {n_points} control points needs K - 1 = {K - 1} "
                    f"parm values, got {p}",
                )
            )
    elif cs == "taylor":
        if (K + 1) % (n + 1):
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"taylor of degree {n}: {n_points} control points is not a multiple "
                    f"of {n + 1}",
                )
            )
        elif p != (K + 1) // (n + 1) + 1:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"taylor of degree {n} with {n_points} control points needs "
                    f"(K+1)/(n+1) + 1 = {(K + 1) // (n + 1) + 1} parm values, got {p}",
                )
            )
    elif cs == "bmatrix":
        s = int(direction.step)
        if (K - n) % s:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"bmatrix of degree {n}, step {s}: K - n = {K - n} is not divisible "
                    f"by the step",
                )
            )
        elif p != (K - n) // s + 2:
            out.append(
                (
                    Code.COUNT_MISMATCH,
                    f"bmatrix of degree {n}, step {s} with {n_points} control points "
                    f"needs (K-n)/s + 2 = {(K - n) // s + 2} parm values, got {p}",
                )
            )
    return out


def check_range(direction: Direction, lo: float, hi: float) -> list[Problem]:
    """The evaluation range lo..hi of an element against the direction's valid range.

    EMPTY_RANGE when not lo < hi; RANGE_OUTSIDE when it leaves parm[0]..parm[-1]
    (x_n..x_(K+1) for bspline) by more than the knot tolerance. Returns [] when the
    direction itself is too broken to have a valid range (check_direction says why).
    """
    out: list[Problem] = []
    try:
        lo = float(lo)
        hi = float(hi)
    except (TypeError, ValueError):
        return [(Code.BAD_NUMBER, f"range {lo!r}..{hi!r} is not numeric")]
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return [(Code.BAD_NUMBER, f"range {lo!r}..{hi!r} is not finite")]
    if not lo < hi:
        out.append((Code.EMPTY_RANGE, f"range {float(lo):g}..{float(hi):g} is empty"))
    try:
        a, b = direction.valid_range()
    except (TypeError, ValueError, IndexError, AttributeError):
        return out
    if not (np.isfinite(a) and np.isfinite(b)):
        return out
    eps = DEFAULT.knot * max(1.0, abs(a), abs(b))
    if min(lo, hi) < a - eps or max(lo, hi) > b + eps:
        out.append(
            (
                Code.RANGE_OUTSIDE,
                f"range {float(lo):g}..{float(hi):g} is outside the valid parameter range {float(a):g}..{float(b):g}",
            )
        )
    return out
