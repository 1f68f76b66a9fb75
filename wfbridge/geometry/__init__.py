"""Shared plane and space geometry (numpy only).

The B-rep path (``wfbridge.converters.cadexport.brep``), the mesh path
(``wfbridge.converters.mesh.tessellate``, ``manifold``) and the audit use these
helpers; each one exists here once so that, for example, a non-planar polygon
is triangulated the same way in a STEP file and in a mesh. The polyline crossing
check is in :mod:`wfbridge.geometry.crossings`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..limits import DEFAULT_LIMITS
from ..tolerance import DEFAULT, ROUNDING_MARGIN, SQUARE_RANGE, Tolerance

__all__ = [
    "UnionFind",
    "angle_between",
    "clearly_within",
    "component_labels",
    "min_scaled_distance",
    "newell_normal",
    "numpy_quiet",
    "printable",
    "point_polyline_distance",
    "point_segment_distance",
    "polyline_crossing",
    "polyline_crossings",
    "stack_alike",
    "points_in_polygon",
    "points_in_polygon_sweep",
    "points_near_segments",
    "signed_area",
    "triangulate_polygon",
]


F = TypeVar("F", bound=Callable[..., Any])


def clearly_within(p: np.ndarray, q: np.ndarray, eps: float, *, squares: bool = False
                   ) -> bool:
    """True when the distance of the (u, v) float points ``p`` and ``q`` is surely at most
    ``eps``: ``np.hypot(*(p - q))``, and with ``squares`` also ``sqrt((p - q) . (p - q))``
    (the audit's norm), are at most the differences' sum of magnitudes, rounded up by far
    less than ``tolerance.ROUNDING_MARGIN``; with ``squares`` that sum must lie within
    ``tolerance.SQUARE_RANGE`` (or be 0), where no square overflows or loses digits below
    the normal range. False when not sure (then the distance itself decides)."""
    if p.shape != (2,) or q.shape != (2,) or p.dtype != np.float64 or q.dtype != np.float64:
        return False
    (px, py), (qx, qy) = p.tolist(), q.tolist()
    total = abs(px - qx) + abs(py - qy)
    if squares:
        lo, hi = SQUARE_RANGE
        if not (total == 0.0 or lo < total < hi):
            return False
    return total * (1.0 + ROUNDING_MARGIN) < eps


def numpy_quiet(fn: F) -> F:
    """Run ``fn`` under ``np.errstate(all="ignore")``: the mesh code checks its results
    for finite values itself, so numpy's RuntimeWarnings never reach a user's stderr."""

    @functools.wraps(fn)
    def quiet(*args: Any, **kwargs: Any) -> Any:
        with np.errstate(all="ignore"):
            return fn(*args, **kwargs)

    return quiet  # type: ignore[return-value]


def printable(text: object) -> str:
    """``str(text)`` with every control or non-printable character escaped (``\\x1b``),
    so that a name from a file cannot drive a terminal when a message is printed."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(c if c.isprintable() else repr(c)[1:-1] if c not in "'\"" else c
                   for c in s)


class UnionFind:
    """Disjoint sets over ``0..n-1`` with path halving; the root of a set is its smallest
    member, so results do not depend on the order of the unions."""

    def __init__(self, n: int):
        self.parent = np.arange(n)

    def find(self, i: int) -> int:
        p = self.parent
        while p[i] != i:
            p[i] = p[p[i]]
            i = int(p[i])
        return int(i)

    def union(self, a: int, b: int) -> bool:
        """Join the sets of ``a`` and ``b``; True when they were apart."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        if ra < rb:
            self.parent[rb] = ra
        else:
            self.parent[ra] = rb
        return True

    def roots(self) -> np.ndarray:
        """The root of every member, as an array."""
        return np.array([self.find(i) for i in range(len(self.parent))], dtype=np.int64)

    def count(self) -> int:
        """The number of sets."""
        return len({self.find(i) for i in range(len(self.parent))})


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``p`` from segments ``a``-``b`` (row-wise, broadcast, any
    dimension). A degenerate segment is its point ``a``."""
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.einsum("...i,...i->...", p - a, ab) / denom
    s = np.where(denom > 0, np.clip(s, 0.0, 1.0), 0.0)
    foot = a + s[..., None] * ab
    return np.linalg.norm(p - foot, axis=-1)


def point_polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` (n, d) to the polyline ``poly`` (m, d), m >= 2."""
    points = np.asarray(points, dtype=float)
    poly = np.asarray(poly, dtype=float)
    d = point_segment_distance(points[:, None, :], poly[None, :-1, :], poly[None, 1:, :])
    return d.min(axis=1)


def newell_normal(pts: np.ndarray) -> np.ndarray:
    """Newell's normal of a closed 3D polygon (not normalised; zero when degenerate)."""
    pts = np.asarray(pts, dtype=float)
    nxt = np.roll(pts, -1, axis=0)
    return np.array([
        np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
        np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
        np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1])),
    ])


def signed_area(uv: np.ndarray) -> float:
    """Signed area of a closed 2D polygon (positive when counter-clockwise)."""
    x, y = uv[:, 0], uv[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _plane_coordinates(pts: np.ndarray, normal: np.ndarray) -> np.ndarray:
    ax = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(normal, ax)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    rel = pts - pts[0]
    return np.stack([rel @ e1, rel @ e2], axis=1)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _ear_clip(q: np.ndarray) -> list[tuple[int, int, int]] | None:
    """Ears of a counter-clockwise simple 2D polygon, or None where none is found."""
    n = len(q)
    idx = list(range(n))
    tris: list[tuple[int, int, int]] = []
    while len(idx) > 3:
        m = len(idx)
        for j in range(m):
            i0, i1, i2 = idx[j - 1], idx[j], idx[(j + 1) % m]
            a, b, c = q[i0], q[i1], q[i2]
            if _cross(a, b, c) <= 0:
                continue
            if any(_cross(a, b, q[o]) >= 0 and _cross(b, c, q[o]) >= 0
                   and _cross(c, a, q[o]) >= 0 for o in idx if o not in (i0, i1, i2)):
                continue
            tris.append((i0, i1, i2))
            idx.pop(j)
            break
        else:
            return None
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def triangulate_polygon(pts: np.ndarray, tol: Tolerance = DEFAULT) -> np.ndarray:
    """Triangles (local index triples, counter-clockwise about the polygon's Newell
    normal, so the polygon's orientation is kept) of one polygon given its corners.

    A convex polygon (and a degenerate one) becomes a fan from its first corner; any
    other is projected onto its best-fit plane and ear-clipped, falling back to the fan
    where the projection is not a simple polygon.
    """
    pts = np.asarray(pts, dtype=float)
    n = len(pts)
    fan = np.stack([np.zeros(max(n - 2, 0), dtype=np.int64), np.arange(1, n - 1),
                    np.arange(2, n)], axis=1)
    if n <= 3:
        return fan
    normal = newell_normal(pts)
    length = float(np.linalg.norm(normal))
    if not np.isfinite(length) or length == 0.0:
        return fan
    q = _plane_coordinates(pts, normal / length)
    d = np.roll(q, -1, axis=0) - q
    turn = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    if np.all(turn >= -tol.convexity * (np.abs(turn).max() + np.finfo(float).tiny)):
        return fan
    tris = _ear_clip(q)
    if tris is None:
        return fan
    return np.array(tris, dtype=np.int64)


def points_in_polygon(points: np.ndarray, loop: np.ndarray, *,
                      budget: int = DEFAULT_LIMITS.pair_budget) -> np.ndarray:
    """Even-odd point-in-polygon of 2D ``points`` (n, 2) for the closed polyline ``loop``
    (k, 2); at most ``budget`` point-edge pairs are evaluated at once."""
    n = len(points)
    out = np.zeros(n, dtype=bool)
    if len(loop) < 3 or n == 0:
        return out
    a = loop
    b = np.roll(loop, -1, axis=0)
    ay, by, ax, bx = a[:, 1], b[:, 1], a[:, 0], b[:, 0]
    chunk = max(1, budget // len(loop))
    for s in range(0, n, chunk):
        p = points[s:s + chunk]
        x, y = p[:, :1], p[:, 1:2]
        cond = (ay[None, :] > y) != (by[None, :] > y)
        with np.errstate(invalid="ignore", divide="ignore"):
            xi = ax[None, :] + (y - ay[None, :]) * (bx - ax)[None, :] / (by - ay)[None, :]
        crossing = cond & (x < xi)
        out[s:s + chunk] = (np.count_nonzero(crossing, axis=1) % 2) == 1
    return out


def min_scaled_distance(points: np.ndarray, scale: np.ndarray, a: np.ndarray, b: np.ndarray,
                        *, budget: int = DEFAULT_LIMITS.pair_budget // 2) -> np.ndarray:
    """Per point (n, d), the smallest distance to the segments ``a``-``b`` (k, d) measured
    in coordinates divided by that point's ``scale`` (n, d); inf when there are no
    segments. At most ``budget`` point-segment pairs are evaluated at once."""
    n = len(points)
    out = np.full(n, np.inf)
    if len(a) == 0 or n == 0:
        return out
    chunk = max(1, budget // len(a))
    for s in range(0, n, chunk):
        p = points[s:s + chunk, None, :]
        sc = scale[s:s + chunk, None, :]
        aa = (a[None, :, :] - p) / sc
        bb = (b[None, :, :] - p) / sc
        d = point_segment_distance(np.zeros_like(aa), aa, bb)
        out[s:s + chunk] = d.min(axis=1)
    return out


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles in degrees between the rows of ``a`` and ``b`` (0 where either is zero)."""
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    dot = np.einsum("...i,...i->...", a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = dot / (na * nb)
    c = np.where((na > 0) & (nb > 0), np.clip(c, -1.0, 1.0), 1.0)
    return np.degrees(np.arccos(c))


# --------------------------------------------------------------------------- sweeps
# The point-in-polygon and near-segment tests of a surface's grid compare every grid
# point with the constraint polylines. Done pair by pair that is n x k work (10^5 grid
# points x 10^4 polyline points is 10^9 pairs); these versions bucket first (slabs of
# the loop's edges, cells of the segments' pieces) so that each point meets only the
# few edges or pieces near it.


def _ranges(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For owners with item ranges ``starts[i] .. starts[i] + counts[i]``: the owner and
    the item of every pair."""
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    if total == 0:
        return owner, np.zeros(0, dtype=np.int64)
    first = np.cumsum(counts) - counts
    item = np.arange(total, dtype=np.int64) - np.repeat(first - starts, counts)
    return owner, item


def _chunks(counts: np.ndarray, budget: int) -> list[tuple[int, int]]:
    """Consecutive owner ranges whose pair counts add up to about ``budget`` each."""
    ends = np.cumsum(counts)
    out = []
    start, base = 0, 0
    while start < len(counts):
        stop = int(np.searchsorted(ends, base + max(1, budget), side="right"))
        stop = max(stop, start + 1)
        out.append((start, stop))
        base = int(ends[stop - 1])
        start = stop
    return out


def points_in_polygon_sweep(points: np.ndarray, loop: np.ndarray, *,
                            budget: int = DEFAULT_LIMITS.pair_budget) -> np.ndarray:
    """:func:`points_in_polygon` (even-odd, the same answer) with the loop's edges put in
    horizontal slabs first: a point is tested against the edges of its slab only."""
    n, k = len(points), len(loop)
    if k < 3 or n == 0:
        return np.zeros(n, dtype=bool)
    a = np.asarray(loop, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    keep = a[:, 1] != b[:, 1]          # horizontal edges are never crossed
    a, b = a[keep], b[keep]
    y = points[:, 1]
    ylo, yhi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    y0, y1 = float(ylo.min()), float(yhi.max())
    out = np.zeros(n, dtype=bool)
    if len(a) == 0 or not y1 > y0:
        return out
    slabs = max(1, min(len(a), 1 << 20))
    h = (y1 - y0) / slabs
    s_lo = np.clip(((ylo - y0) / h).astype(np.int64), 0, slabs - 1)
    s_hi = np.clip(((yhi - y0) / h).astype(np.int64), 0, slabs - 1)
    e_owner, e_off = _ranges(s_lo, s_hi - s_lo + 1)
    reg_slab = e_off                     # the slab of each registration
    order = np.argsort(reg_slab, kind="stable")
    reg_edge, reg_slab = e_owner[order], reg_slab[order]
    inside = (y >= y0) & (y <= y1)
    pid = np.nonzero(inside)[0]
    ps = np.clip(((y[pid] - y0) / h).astype(np.int64), 0, slabs - 1)
    lo = np.searchsorted(reg_slab, ps, side="left")
    hi = np.searchsorted(reg_slab, ps, side="right")
    cnt = hi - lo
    for c0, c1 in _chunks(cnt, budget):
        own, it = _ranges(lo[c0:c1], cnt[c0:c1])
        e = reg_edge[it]
        p = points[pid[c0:c1][own]]
        ay, by, ax, bx = a[e, 1], b[e, 1], a[e, 0], b[e, 0]
        cond = (ay > p[:, 1]) != (by > p[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            xi = ax + (p[:, 1] - ay) * (bx - ax) / (by - ay)
        hits = np.bincount(own[cond & (p[:, 0] < xi)], minlength=c1 - c0)
        out[pid[c0:c1]] = (hits % 2) == 1
    return out


def points_near_segments(points: np.ndarray, scale: np.ndarray, a: np.ndarray,
                         b: np.ndarray, reach: float, *,
                         budget: int = DEFAULT_LIMITS.pair_budget // 2) -> np.ndarray:
    """Which 2D points lie closer than ``reach`` to one of the segments ``a``-``b``,
    distances measured in coordinates divided by the point's ``scale`` (n, 2) (as
    :func:`min_scaled_distance` ``< reach``). Points are grouped by scale (powers of two),
    the segments cut into pieces no longer than a group's reach and put in a grid of
    cells that size; a point meets the pieces of its cell and the cells around it only.
    Falls back to the pairwise test when the pieces would exceed ``budget``."""
    n = len(points)
    out = np.zeros(n, dtype=bool)
    if n == 0 or len(a) == 0 or not reach > 0:
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        level = np.floor(np.log2(scale)).astype(np.int64) if np.all(scale > 0) else None
    if level is None or not np.isfinite(points).all():
        return min_scaled_distance(points, scale, a, b, budget=budget) < reach
    groups, ginv = np.unique(level, axis=0, return_inverse=True)
    ginv = ginv.ravel()
    for g in range(len(groups)):
        idx = np.nonzero(ginv == g)[0]
        cell = reach * np.max(scale[idx], axis=0)
        out[idx] = _near_in_cells(points[idx], scale[idx], a, b, reach, cell, budget)
    return out


def _near_in_cells(p: np.ndarray, sc: np.ndarray, a: np.ndarray, b: np.ndarray,
                   reach: float, cell: np.ndarray, budget: int) -> np.ndarray:
    """:func:`points_near_segments` for points whose scale is at most ``cell / reach``."""
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.ceil(np.max(np.abs(d) / cell, axis=1))
    m = np.where(np.isfinite(m), np.maximum(m, 1), -1).astype(np.int64)
    if (m < 0).any() or int(m.sum()) > budget:
        return min_scaled_distance(p, sc, a, b, budget=budget) < reach
    seg, k = _ranges(np.zeros(len(m), dtype=np.int64), m)
    f0 = (k / m[seg])[:, None]
    f1 = ((k + 1) / m[seg])[:, None]
    pa, pb = a[seg] + f0 * d[seg], a[seg] + f1 * d[seg]
    base = np.floor(np.minimum(pa, pb) / cell).astype(np.int64) - 1
    top = np.floor(np.maximum(pa, pb) / cell).astype(np.int64) + 1
    pc = np.floor(p / cell).astype(np.int64)
    lo = np.minimum(base.min(axis=0), pc.min(axis=0))
    span = np.maximum(top.max(axis=0), pc.max(axis=0)) - lo + 1
    if float(span[0]) * float(span[1]) >= 2.0 ** 62:
        return min_scaled_distance(p, sc, a, b, budget=budget) < reach
    # every piece in each cell of its box (at most 4 x 4: a piece spans one cell)
    regs_piece, regs_key = [], []
    for du in range(4):
        for dv in range(4):
            cu, cv = base[:, 0] + du, base[:, 1] + dv
            ok = (cu <= top[:, 0]) & (cv <= top[:, 1])
            regs_piece.append(np.nonzero(ok)[0])
            regs_key.append((cu[ok] - lo[0]) * span[1] + (cv[ok] - lo[1]))
    piece = np.concatenate(regs_piece)
    key = np.concatenate(regs_key)
    order = np.argsort(key, kind="stable")
    piece, key = piece[order], key[order]
    pkey = (pc[:, 0] - lo[0]) * span[1] + (pc[:, 1] - lo[1])
    s = np.searchsorted(key, pkey, side="left")
    cnt = np.searchsorted(key, pkey, side="right") - s
    near = np.zeros(len(p), dtype=bool)
    for c0, c1 in _chunks(cnt, budget):
        own, it = _ranges(s[c0:c1], cnt[c0:c1])
        q = own + c0
        pp = piece[it]
        dist = point_segment_distance(np.zeros((len(q), 2)), (pa[pp] - p[q]) / sc[q],
                                      (pb[pp] - p[q]) / sc[q])
        near[np.unique(q[dist < reach])] = True
    return near


def component_labels(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected components of ``n`` nodes joined by the pairs ``a[k]``-``b[k]``: per node
    the smallest node of its component (vectorised hooking and pointer jumping, the
    component count at least halves each round; :class:`UnionFind` one pair at a time)."""
    labels = np.arange(n, dtype=np.int64)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    while len(a):
        la, lb = labels[a], labels[b]
        diff = la != lb
        if not diff.any():
            break
        la, lb = la[diff], lb[diff]
        a, b = a[diff], b[diff]
        np.minimum.at(labels, np.maximum(la, lb), np.minimum(la, lb))
        while True:
            nxt = labels[labels]
            if np.array_equal(nxt, labels):
                break
            labels = nxt
    return labels


from .crossings import polyline_crossing, polyline_crossings, stack_alike  # noqa: E402
