"""Input validation shared by the free-form elements (``curve.py``, ``surface.py``).

Every failure is a FreeformError built by :func:`wfbridge.diagnostics.make_error`, so it
carries its code (BAD_NUMBER, COUNT_MISMATCH, ARG_COUNT or the first rule a check
found) and the element's location when the caller knows it.
"""

from __future__ import annotations

from math import isfinite

import numpy as np

from ..diagnostics import NOWHERE, Code, FreeformError, Location, make_error
from .knots import Problem


def _error(code: Code, message: str, loc: Location) -> FreeformError:
    err = make_error(code, message, loc, cls=FreeformError)
    assert isinstance(err, FreeformError)
    return err


def curve_points(points, weights, dims: tuple[int, ...], loc: Location = NOWHERE
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """(K+1, d) finite control points with d in ``dims``, and (K+1,) finite weights or
    None."""
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _error(Code.BAD_NUMBER, f"control points are not numeric: {exc}", loc) from None
    if pts.ndim != 2 or pts.shape[1] not in dims:
        raise _error(Code.COUNT_MISMATCH, "control points must be an (n, d) array with d in "
                     f"{dims}, got shape {pts.shape}", loc)
    if not np.all(np.isfinite(pts)):
        raise _error(Code.BAD_NUMBER, "control points must be finite", loc)
    w = None
    if weights is not None:
        try:
            w = np.array(weights, dtype=np.float64).ravel()
        except (TypeError, ValueError) as exc:
            raise _error(Code.BAD_NUMBER, f"weights are not numeric: {exc}", loc) from None
        if w.shape != (pts.shape[0],):
            raise _error(Code.COUNT_MISMATCH,
                         f"{w.size} weights for {pts.shape[0]} control points", loc)
        if not np.all(np.isfinite(w)):
            raise _error(Code.BAD_NUMBER, "weights must be finite", loc)
    return pts, w


def surface_points(points, loc: Location = NOWHERE) -> np.ndarray:
    """(nu, nv, 3) finite control points."""
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _error(Code.BAD_NUMBER, f"control points are not numeric: {exc}", loc) from None
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise _error(Code.COUNT_MISMATCH,
                     f"surface control points must be (nu, nv, 3), got shape {pts.shape}", loc)
    if not np.all(np.isfinite(pts)):
        raise _error(Code.BAD_NUMBER, "control points must be finite", loc)
    return pts


def grid(name: str, arr, shape2: tuple[int, int], last: tuple[int, ...] | None,
         loc: Location = NOWHERE) -> np.ndarray:
    """A finite (nu, nv) grid (``last`` None) or (nu, nv, k) grid with k in ``last``."""
    try:
        a = np.array(arr, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _error(Code.BAD_NUMBER, f"{name} are not numeric: {exc}", loc) from None
    ok = a.shape[:2] == shape2 and (a.ndim == 2 if last is None else a.ndim == 3)
    if ok and last is not None:
        ok = a.shape[2] in last
    if not ok:
        raise _error(Code.COUNT_MISMATCH,
                     f"{name} have shape {a.shape}, expected {shape2} grid", loc)
    if not np.all(np.isfinite(a)):
        raise _error(Code.BAD_NUMBER, f"{name} must be finite", loc)
    return a


def range_values(rng, size: int, loc: Location = NOWHERE) -> tuple[float, ...]:
    """``size`` finite floats."""
    try:
        vals = tuple(float(x) for x in rng)
    except (TypeError, ValueError):
        raise _error(Code.BAD_NUMBER, f"range {rng!r} is not numeric", loc) from None
    if len(vals) != size:
        raise _error(Code.ARG_COUNT, f"range needs {size} values, got {len(vals)}", loc)
    if not all(map(isfinite, vals)):
        raise _error(Code.BAD_NUMBER, f"range {rng!r} is not finite", loc)
    return vals


def raise_first(problems: list[Problem], what: str, loc: Location = NOWHERE) -> None:
    """Raise the first problem (its code; the count of the others in the message)."""
    if problems:
        code, msg = problems[0]
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise _error(code, f"{what}: {msg}{more}", loc)
