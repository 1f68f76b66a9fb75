"""Exact conversion of free-form directions to B-spline (NURBS) form (docs/reference.md 5.9).

A non-bspline direction with segments on [tau_i, tau_(i+1)] becomes a B-spline of the
same degree whose knot vector, in the ORIGINAL global parameters, is

    tau_0 (n+1 times), tau_1 (n times), ..., tau_(p-2) (n times), tau_(p-1) (n+1 times)

and whose poles are the Bernstein coefficients of each segment (``Direction.bezier_matrix``:
identity for bezier, the Catmull-Rom matrix for cardinal, power-to-Bernstein times
``bmat.T`` for bmatrix, power-to-Bernstein for taylor), neighbouring segments sharing
their end pole. Rational data convert in homogeneous coordinates (w d, w).

Segments that do not meet (taylor segments share no control points, and a bmatrix
basis need not join either) cannot share a pole: there the knot gets multiplicity n+1
and both end poles are kept, which is still exact (the B-spline jumps where the OBJ
curve jumps; ``NurbsCurve.check`` reports the interior multiplicity n+1). Segments
join when the basis guarantees it for any data (``Direction.structural_joins``) or when
the two homogeneous end coefficients agree within ``Tolerance.segment_join`` (1e-12) of
the data's size.
"""

from __future__ import annotations

import numpy as np

from ..tolerance import DEFAULT, Tolerance
from .basis import Direction

#: Deprecated alias of ``Tolerance.segment_join`` (``wfbridge.tolerance.DEFAULT``).
JOIN_TOL = DEFAULT.segment_join


def _block(a: np.ndarray, i: int, width: int, axis: int) -> np.ndarray:
    sl = [slice(None)] * a.ndim
    sl[axis] = slice(i * width, (i + 1) * width)
    return a[tuple(sl)]


def _index(a: np.ndarray, i: int, axis: int) -> np.ndarray:
    sl: list[slice | int] = [slice(None)] * a.ndim
    sl[axis] = i
    return a[tuple(sl)]


def join_segments(direction: Direction, stacked: np.ndarray, axis: int,
                  tol: Tolerance = DEFAULT):
    """Merge stacked per-segment Bernstein coefficients along ``axis`` into B-spline poles.

    Returns:
        (knots, poles, joined) with ``joined`` a bool array, one per interior break.
    """
    n = int(direction.degree)
    parm = direction.parm_values
    nseg = parm.size - 1
    structural = direction.structural_joins(tol)
    scale = max(1.0, float(np.max(np.abs(stacked)))) if stacked.size else 1.0
    blocks = [_block(stacked, i, n + 1, axis) for i in range(nseg)]
    knots: list[float] = [float(parm[0])] * (n + 1)
    pieces = [blocks[0]]
    joined = np.zeros(max(0, nseg - 1), dtype=bool)
    for i in range(1, nseg):
        prev = pieces[-1]
        last = _index(prev, prev.shape[axis] - 1, axis)
        first = _index(blocks[i], 0, axis)
        diff = np.abs(last - first)
        ok = structural or bool(np.all(diff <= tol.segment_join * scale))
        if ok and not np.all(np.isfinite(diff)):
            ok = False
        if ok:
            joined[i - 1] = True
            prev = prev.copy()
            sl: list[slice | int] = [slice(None)] * prev.ndim
            sl[axis] = prev.shape[axis] - 1
            prev[tuple(sl)] = 0.5 * (last + first)
            pieces[-1] = prev
            rest = np.take(blocks[i], np.arange(1, n + 1), axis=axis)
            pieces.append(rest)
            knots += [float(parm[i])] * n
        else:
            pieces.append(blocks[i])
            knots += [float(parm[i])] * (n + 1)
    knots += [float(parm[-1])] * (n + 1)
    return np.array(knots, dtype=np.float64), np.concatenate(pieces, axis=axis), joined


def direction_poles(direction: Direction, h: np.ndarray, axis: int,
                    tol: Tolerance = DEFAULT):
    """Knots and poles of one direction of homogeneous (or plain) control data h.

    bspline keeps its knots and control points; every other type is converted.
    """
    if direction.is_bspline:
        return np.array(direction.parm_values, dtype=np.float64), np.array(h, dtype=np.float64)
    fast = bezier_poles(direction, h, axis)
    if fast is not None:
        return fast
    a = direction.bezier_operator(h.shape[axis])
    stacked = np.moveaxis(np.tensordot(a, np.moveaxis(h, axis, 0), axes=(1, 0)), 0, axis)
    knots, poles, _ = join_segments(direction, stacked, axis, tol)
    return knots, poles


#: below this size ``0.5 * (x + x)`` (how :func:`join_segments` averages a shared end
#: pole) is ``x`` exactly; at 2**1023 and above the sum overflows
_HALF_MAX = 2.0 ** 1022


def bezier_poles(direction: Direction, h: np.ndarray, axis: int
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`direction_poles` of a ``bezier`` direction without the general operator:
    its Bernstein coefficients are the control points, and neighbours share their end
    point, so the poles are the control points and each interior ``parm`` value is a
    knot of multiplicity n. The same numbers as the general conversion, which adds
    zeros (so a -0.0 comes out +0.0, as from its sums) and averages equal end poles:
    None (use it) unless every value is finite and below 2**1022 in size, the matrix is
    the identity and the points fill the segments exactly."""
    if direction.cstype != "bezier":
        return None
    n = int(direction.degree)
    parm = direction.parm_values
    nseg = parm.size - 1
    h = np.asarray(h, dtype=np.float64)
    if n < 1 or nseg < 1 or h.shape[axis] != nseg * n + 1:
        return None
    e = direction.bezier_matrix()
    if e.shape != (n + 1, n + 1) or not np.array_equal(e, np.eye(n + 1)):
        return None
    if not bool(np.all(np.abs(h) < _HALF_MAX)):      # also False for inf and nan
        return None
    p = parm.astype(np.float64, copy=False)
    mult = np.full(nseg + 1, n)
    mult[0] = mult[-1] = n + 1
    # + 0.0: a -0.0 comes out of the operator's sums as +0.0 (they start from +0.0, in
    # numpy's loops and in BLAS); every other value is unchanged
    return np.repeat(p, mult), h + 0.0
