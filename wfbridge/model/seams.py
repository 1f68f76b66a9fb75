"""The trim-loop rule for closed surfaces (project decision, docs/reference.md
"Trimming loops"): on a surface closed in u (its boundary curves u = s0 and u = s1
coincide) or in v, a loop whose consecutive pieces jump from one boundary to the
opposite one at the same other coordinate (they meet in 3D across the seam) is closed,
provided it comes back across each seam as often as it left. Used by the audit
(LOOP_ACROSS_SEAM), the B-rep and the tessellator (both cut the region along the seam)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..diagnostics import WfbridgeError
from ..geometry import clearly_within
from ..limits import DEFAULT_LIMITS
from ..tolerance import DEFAULT, Tolerance
from .elements import Curve2D, Loop, Surface

__all__ = ["closed_directions", "loop_crosses_seam", "seam_shifts", "seam_step"]

_SAMPLES = DEFAULT_LIMITS.loop_check_samples


def closed_directions(surf: Surface, tol: Tolerance = DEFAULT,
                      samples: int = _SAMPLES) -> tuple[bool, bool]:
    """(closed in u, closed in v): the boundary curves u = s0 and u = s1 (v = t0 and
    v = t1) of the surface coincide at ``samples`` points within ``tol.closure`` times
    the extent of their points."""
    s0, s1, t0, t1 = surf.range
    geom = surf.geometry()
    out = []
    for fixed, free, lo, hi in ((0, 1, t0, t1), (1, 0, s0, s1)):
        q = np.linspace(lo, hi, samples)
        a, b = np.empty((samples, 2)), np.empty((samples, 2))
        a[:, free] = b[:, free] = q
        a[:, fixed], b[:, fixed] = surf.range[2 * fixed], surf.range[2 * fixed + 1]
        pa, pb = geom.evaluate(a[:, 0], a[:, 1]), geom.evaluate(b[:, 0], b[:, 1])
        both = np.vstack([pa, pb])
        size = float(np.ptp(both, axis=0).max()) if np.all(np.isfinite(both)) else 0.0
        out.append(size > 0 and float(np.max(np.linalg.norm(pa - pb, axis=1)))
                   <= tol.closure * size)
    return out[0], out[1]


def seam_step(rng: tuple[float, float, float, float], closed: tuple[bool, bool],
              end: np.ndarray, start: np.ndarray, eps: float) -> np.ndarray | None:
    """The (du, dv) that carries ``start`` onto ``end`` across the seams of a surface
    closed in u and/or v (``end`` on one boundary, ``start`` on the opposite one, the
    other coordinate within ``eps``), or None when end -> start is not such a jump."""
    d = np.zeros(2)
    for axis in (0, 1):
        lo, hi = rng[2 * axis], rng[2 * axis + 1]
        gap = float(end[axis] - start[axis])
        if abs(gap) <= eps:
            continue
        if not closed[axis]:
            return None
        if abs(end[axis] - hi) <= eps and abs(start[axis] - lo) <= eps:
            d[axis] = hi - lo
        elif abs(end[axis] - lo) <= eps and abs(start[axis] - hi) <= eps:
            d[axis] = lo - hi
        else:
            return None
    return d if np.any(d) else None


def seam_shifts(surf: Surface, ends: list[tuple[np.ndarray, np.ndarray]], closed: bool,
                eps: float, tol: Tolerance = DEFAULT, samples: int = _SAMPLES
                ) -> list[np.ndarray] | None:
    """Per piece of a loop ((start, end) in (u, v) each), the (du, dv) that unwraps it
    across the seams of a closed surface so that consecutive pieces join; None when
    every gap is within ``eps`` (nothing to unwrap), a gap is not a seam crossing, or a
    closed loop does not come back across the seams as often as it left (it winds
    around the surface)."""
    n = len(ends)
    pairs = range(n if closed else n - 1)
    if all(clearly_within(ends[k][1], ends[(k + 1) % n][0], eps) for k in pairs):
        return None  # every gap within eps: nothing to unwrap
    gaps = [float(np.hypot(*(ends[k][1] - ends[(k + 1) % n][0]))) > eps for k in pairs]
    if not any(gaps):
        return None
    directions = closed_directions(surf, tol, samples)
    if not any(directions):
        return None
    shifts = [np.zeros(2)]
    for k in pairs:
        step = np.zeros(2)
        if gaps[k]:
            found = seam_step(surf.range, directions, ends[k][1], ends[(k + 1) % n][0], eps)
            if found is None:
                return None
            step = found
        shifts.append(shifts[-1] + step)
    if closed and np.any(shifts.pop()):
        return None
    return shifts


def loop_crosses_seam(surf: Surface, loop: Loop, curves2d: Sequence[Curve2D],
                      tol: Tolerance = DEFAULT, samples: int = _SAMPLES) -> bool:
    """True when the pieces of a closed loop, as written, join only across the seams of
    the (closed) surface (:func:`seam_shifts`); False when a piece cannot be evaluated."""
    s0, s1, t0, t1 = surf.range
    eps = tol.closure * (float(np.hypot(s1 - s0, t1 - t0)) or 1.0)
    ends = []
    for p in loop.pieces:
        if not 0 <= p.curve < len(curves2d):
            return False
        try:
            uv = curves2d[p.curve].geometry().evaluate(np.array([p.u0, p.u1], dtype=float))
        except WfbridgeError:
            return False
        ends.append((uv[0, :2], uv[1, :2]))
    return bool(ends) and seam_shifts(surf, ends, True, eps, tol, samples) is not None
