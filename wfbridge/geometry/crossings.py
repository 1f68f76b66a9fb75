"""The polyline crossing check: does a trim loop cross or touch itself?

:func:`polyline_crossings` checks many polylines: those of up to 128 segments all
pairs at once (grouped by size), longer ones with a sweep over the segments' boxes
(memory linear in the segments); :func:`polyline_crossing` checks one.
"""

from __future__ import annotations

import numpy as np

from .. import native

# the native check of small polylines (the same arithmetic as _bucket_hits)
_NATIVE_FIRST = getattr(native.MODULE, "first_crossings", None)


def stack_alike(arrays: list) -> np.ndarray:
    """``np.stack(arrays)``, the same array: when all are ndarrays of one shape and dtype
    (at least 1-D), by one ``np.concatenate`` (np.stack first makes a view of each one
    with a new axis); anything else by ``np.stack`` itself."""
    if arrays:
        first = arrays[0]
        if type(first) is np.ndarray and first.ndim >= 1:
            shape, dtype = first.shape, first.dtype
            if all(type(a) is np.ndarray and a.shape == shape and a.dtype == dtype
                   for a in arrays):
                return np.concatenate(arrays).reshape(len(arrays), *shape)
    return np.stack(arrays)


def _native_first():
    """``_fastobj.first_crossings``, or None (not built, ``WFBRIDGE_NO_NATIVE=1``, or the
    fast path off, ``WFBRIDGE_FASTPATH=0``: the equality tests of the reader's modes then
    compare it with the numpy form too)."""
    if native.module() is None or not native.fastpath_enabled():
        return None
    return _NATIVE_FIRST


def _cross_rows(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


_PAIR_CHUNK = 1 << 18  # candidate pairs tested per vectorised step (memory: ~30 MB)


def _candidate_pairs(lo: np.ndarray, hi: np.ndarray, max_pairs: int):
    """Pairs (i, j) of segments whose boxes overlap in x and y, in chunks: a sweep over
    the boxes sorted by their low end along x or y, whichever has fewer overlaps
    (never n x n). None when there are more than ``max_pairs`` pairs that overlap
    along that axis."""
    n = len(lo)
    first = np.arange(1, n + 1)
    best = None
    for axis in (0, 1):  # sweep along the axis where fewer boxes overlap
        order = np.argsort(lo[:, axis], kind="stable")
        stop = np.searchsorted(lo[order, axis], hi[order, axis], side="right")
        count = np.maximum(stop - first, 0)
        if best is None or int(count.sum()) < int(best[1].sum()):
            best = (order, count, axis)
    assert best is not None
    order, count, axis = best
    other = 1 - axis
    if int(count.sum()) > max_pairs:
        return None
    bounds = np.cumsum(count)

    def chunks():
        row = 0
        while row < n:
            base = int(bounds[row - 1]) if row else 0
            last = int(np.searchsorted(bounds, base + _PAIR_CHUNK, side="right"))
            last = min(max(last, row + 1), n)
            rows = np.arange(row, last)
            cnt = count[row:last]
            total = int(cnt.sum())
            if total:
                ii = np.repeat(rows, cnt)
                start = np.repeat(np.cumsum(cnt) - cnt, cnt)
                jj = np.repeat(first[row:last], cnt) + (np.arange(total) - start)
                i, j = order[ii], order[jj]
                keep = (lo[j, other] <= hi[i, other]) & (lo[i, other] <= hi[j, other])
                i, j = i[keep], j[keep]
                yield np.minimum(i, j), np.maximum(i, j)
            row = last

    return chunks()


_ALL_PAIRS_MAX = 128  # segments up to which all pairs are tested at once
_NORMAL_ROOT = float(np.sqrt(np.finfo(np.float64).tiny))  # x >= this: x * x is normal
_TRIU: dict[tuple[int, bool], np.ndarray] = {}  # (n, closed) -> the pairs to test


def _segments(poly: np.ndarray, closed: bool, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """The segments (starts, ends) of a polyline without its steps of at most eps."""
    keep = np.ones(len(poly), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(poly, axis=0), axis=1) > eps
    poly = poly[keep]
    if closed and len(poly) > 1 and np.linalg.norm(poly[-1] - poly[0]) <= eps:
        poly = poly[:-1]
    b = np.concatenate((poly[1:], poly[:1])) if closed else poly[1:]  # np.roll(poly, -1)
    return poly[:len(b)], b


def _segments_many(polys: list[np.ndarray], closed: list[bool], eps: list[float]
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`_segments` of each polyline, the same values: float polylines of one shape
    together (their step lengths and closing gaps at once). One that loses a step, or
    whose closing gap is neither clearly longer than eps (a coordinate's difference
    above it; norms are at least that) nor zero, is made by :func:`_segments` itself."""
    out: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(polys)
    groups: dict[tuple, list[int]] = {}
    for k, (poly, e) in enumerate(zip(polys, eps, strict=True)):
        if isinstance(poly, np.ndarray) and poly.ndim == 2 and poly.dtype == np.float64 \
                and len(poly) >= 2 and type(e) in (float, int):
            groups.setdefault(poly.shape, []).append(k)
        else:
            out[k] = _segments(poly, closed[k], e)
    for ks in groups.values():
        p = stack_alike([polys[k] for k in ks])  # (polylines, points, coordinates)
        tol = np.array([eps[k] for k in ks], dtype=np.float64)
        steps = (np.linalg.norm(np.diff(p, axis=1), axis=2) > tol[:, None]).all(axis=1)
        gap = np.abs(p[:, -1] - p[:, 0])
        big = gap.max(axis=1)
        longer = (big > tol) & (big >= _NORMAL_ROOT)  # its square is a normal float
        zero = ~gap.any(axis=1) & (tol >= 0.0)
        cases: dict[str, list[int]] = {"open": [], "keep": [], "drop": []}
        for g, (k, step, far, none) in enumerate(zip(ks, steps.tolist(), longer.tolist(),
                                                     zero.tolist(), strict=True)):
            if not step:
                out[k] = _segments(polys[k], closed[k], eps[k])
            elif not closed[k]:
                cases["open"].append(g)
            elif far or none:
                cases["keep" if far else "drop"].append(g)
            else:
                out[k] = _segments(polys[k], closed[k], eps[k])
        for case, rows in cases.items():
            if not rows:
                continue
            q = p[rows] if case != "drop" else p[rows, :-1]
            b = q[:, 1:] if case == "open" else np.concatenate((q[:, 1:], q[:, :1]), axis=1)
            a = q[:, :b.shape[1]]
            for g, sa, sb in zip(rows, a, b, strict=True):  # rows of the stacks (views)
                out[ks[g]] = (sa, sb)
    return out  # type: ignore[return-value]


def polyline_crossing(poly: np.ndarray, closed: bool, eps: float,
                      max_pairs: int) -> tuple[np.ndarray | None, bool]:
    """(a point where two non-adjacent segments of a polyline cross or touch, or None;
    False when the loop has too many candidate pairs to be checked). A sweep over the
    segments' boxes finds the candidates; memory stays linear in the segments."""
    return polyline_crossings([poly], [closed], [eps], max_pairs)[0]


def polyline_crossings(polys: list[np.ndarray], closed: list[bool], eps: list[float],
                       max_pairs: int) -> list[tuple[np.ndarray | None, bool]]:
    """:func:`polyline_crossing` of many polylines, the same results: those of up to 128
    segments are tested together (all pairs at once), longer ones with the sweep."""
    out: list[tuple[np.ndarray | None, bool]] = [(None, True)] * len(polys)
    small: list[tuple[int, np.ndarray, np.ndarray]] = []
    segments = _segments_many(polys, closed, eps)
    for k, ((a, b), shut, e) in enumerate(zip(segments, closed, eps, strict=True)):
        if 4 <= len(a) <= _ALL_PAIRS_MAX and len(a) ** 2 // 2 <= max_pairs:
            small.append((k, a, b))
        elif len(a) >= 4:
            out[k] = _sweep_crossing(a, b, shut, e, max_pairs)
    if small:
        found = _first_hits([a for _, a, _ in small], [b for _, _, b in small],
                            [eps[k] for k, _, _ in small], [closed[k] for k, _, _ in small])
        for (k, _, _), hit in zip(small, found, strict=True):
            out[k] = (hit, True)
    return out


def _hits(a, b, d, i, j, tol):
    """Orientations of the pairs (i, j), and which cross or touch (not collinear runs)."""
    o1 = _cross_rows(d[i], a[j] - a[i])
    o2 = _cross_rows(d[i], b[j] - a[i])
    o3 = _cross_rows(d[j], a[i] - a[j])
    o4 = _cross_rows(d[j], b[i] - a[j])
    collinear = ((np.abs(o1) <= tol) & (np.abs(o2) <= tol) & (np.abs(o3) <= tol)
                 & (np.abs(o4) <= tol))
    return o1, o2, np.flatnonzero((o1 * o2 <= tol) & (o3 * o4 <= tol) & ~collinear)


def _sweep_crossing(a: np.ndarray, b: np.ndarray, closed: bool, eps: float,
                    max_pairs: int) -> tuple[np.ndarray | None, bool]:
    n, d = len(a), b - a
    pairs = _candidate_pairs(np.minimum(a, b) - eps, np.maximum(a, b) + eps, max_pairs)
    if pairs is None:
        return None, False
    best: tuple[int, int, float] | None = None
    for i, j in pairs:
        near = j - i >= 2
        if closed:
            near &= ~((i == 0) & (j == n - 1))  # neighbours through the closing point
        i, j = i[near], j[near]
        o1, o2, hit = _hits(a, b, d, i, j, eps * eps)
        if not len(hit):
            continue
        k = hit[np.lexsort((j[hit], i[hit]))[0]]  # the first pair in segment order
        if best is None or (int(i[k]), int(j[k])) < best[:2]:
            den = float(o1[k] - o2[k])
            best = (int(i[k]), int(j[k]), float(o1[k]) / den if den else 0.0)
    if best is None:
        return None, True
    return a[best[1]] + best[2] * d[best[1]], True


def _pair_mask(n: int, closed: bool) -> np.ndarray:
    """(n, n): the pairs i < j of segments that are not neighbours (closed: end to end)."""
    if (n, closed) not in _TRIU:
        i, j = np.indices((n, n))
        _TRIU[n, closed] = (j - i >= 2) & ~((i == 0) & (j == n - 1) & closed)
    return _TRIU[n, closed]


def _first_hits(segs_a: list[np.ndarray], segs_b: list[np.ndarray], eps: list[float],
                closed: list[bool]) -> list[np.ndarray | None]:
    """The first crossing (in segment pair order) of each group of segments, or None: all
    pairs at once, the sweep's candidates (boxes grown by eps meet) and arithmetic."""
    found: list[np.ndarray | None] = [None] * len(segs_a)
    buckets: dict[tuple[int, bool], list[int]] = {}
    for g, (a, shut) in enumerate(zip(segs_a, closed, strict=True)):
        buckets.setdefault((len(a), shut), []).append(g)
    for (n, shut), same in buckets.items():
        step = max(1, _PAIR_CHUNK // (n * n))  # (groups, n, n) arrays of at most ~2^18
        for k in range(0, len(same), step):
            _bucket_hits(segs_a, segs_b, eps, same[k:k + step], n, shut, found)
    return found


def _bucket_hits(segs_a, segs_b, eps, groups: list[int], n: int, shut: bool,
                 found: list[np.ndarray | None]) -> None:
    """:func:`_first_hits` of groups of n segments each (all closed or all open); by the
    native code when it is there and the values are plain (float64 points in the plane,
    float tolerances, finite and at most 1e75), with the same arithmetic."""
    a = stack_alike([segs_a[g] for g in groups])  # (G, n, 2)
    b = stack_alike([segs_b[g] for g in groups])
    native = _native_first()
    if native is not None and a.dtype == np.float64 and b.dtype == np.float64 and \
            a.shape[-1] == 2 and b.shape == a.shape and \
            all(type(eps[g]) is float for g in groups):
        got = native(a, b, np.array([eps[g] for g in groups], dtype=np.float64), n, shut)
        if got is not None:
            for q, point in enumerate(got):
                if point is not None:
                    found[groups[q]] = np.array(point, dtype=np.float64)
            return
    e = np.array([eps[g] for g in groups])[:, None]
    lo_x, hi_x = np.minimum(a[..., 0], b[..., 0]) - e, np.maximum(a[..., 0], b[..., 0]) + e
    lo_y, hi_y = np.minimum(a[..., 1], b[..., 1]) - e, np.maximum(a[..., 1], b[..., 1]) + e
    keep = ((lo_x[:, None, :] <= hi_x[:, :, None]) & (lo_x[:, :, None] <= hi_x[:, None, :])
            & (lo_y[:, None, :] <= hi_y[:, :, None]) & (lo_y[:, :, None] <= hi_y[:, None, :])
            & _pair_mask(n, shut))
    g, i, j = np.nonzero(keep)  # in (group, i, j) order: segment pair order
    a, b, i, j = a.reshape(-1, 2), b.reshape(-1, 2), g * n + i, g * n + j
    o1, o2, hit = _hits(a, b, b - a, i, j, e[g, 0] * e[g, 0])
    first_of, first = np.unique(g[hit], return_index=True)
    for q, k in zip(first_of.tolist(), hit[first].tolist(), strict=True):
        den = float(o1[k] - o2[k])
        found[groups[q]] = a[j[k]] + (float(o1[k]) / den if den else 0.0) * (b - a)[j[k]]
