"""Grids in parameter space: the ``cparma`` lines, the adaptive quadtree of ``cspace`` and
``curv``, the structured grid, and the point-in-region and grid-crossing tests."""

from __future__ import annotations

import numpy as np

from wfbridge.geometry import angle_between, points_in_polygon_sweep
from wfbridge.limits import DEFAULT_LIMITS, Limits

from .cdt import unique_inverse, unique_sorted
from .job import SurfaceJob

#: A trimmed region: (outer loop (k, 2), [hole loops]).
Region = tuple[np.ndarray, list[np.ndarray]]


def cparma_lines(breaks: np.ndarray, res: float, degree: int,
                 limits: Limits = DEFAULT_LIMITS) -> np.ndarray:
    """The grid lines of ``cparma``: ``round(res * degree)`` equal pieces per segment."""
    top = limits.max_tech_grid_lines
    n = max(1, int(round(min(res * degree, top))))
    n = min(n, max(1, top // max(1, len(breaks) - 1)))
    f = np.arange(n) / n
    lines = (breaks[:-1, None] + (breaks[1:, None] - breaks[:-1, None]) * f[None, :]).ravel()
    return np.concatenate([lines, breaks[-1:]])


def in_domain(points: np.ndarray, regions: list[Region],
              limits: Limits = DEFAULT_LIMITS) -> np.ndarray:
    """Which points lie in one of the regions (inside its outer loop, outside its holes)."""
    inside = np.zeros(len(points), dtype=bool)
    for outer, holes in regions:
        r = points_in_polygon_sweep(points, outer, budget=limits.pair_budget)
        for h in holes:
            r &= ~points_in_polygon_sweep(points, h, budget=limits.pair_budget)
        inside |= r
    return inside


def _cspace_splits(p: np.ndarray, lim: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split masks (u, v) of the cells whose sides or diagonals are longer than ``lim``,
    and how far each cell is from the criterion (longest / lim)."""
    p00, p10, p01, p11, pb, pt, pl, pr, _ = (p[:, i] for i in range(9))
    len_u = np.maximum(np.linalg.norm(pb - p00, axis=1) + np.linalg.norm(p10 - pb, axis=1),
                       np.linalg.norm(pt - p01, axis=1) + np.linalg.norm(p11 - pt, axis=1))
    len_v = np.maximum(np.linalg.norm(pl - p00, axis=1) + np.linalg.norm(p01 - pl, axis=1),
                       np.linalg.norm(pr - p10, axis=1) + np.linalg.norm(p11 - pr, axis=1))
    diag = np.maximum(np.linalg.norm(p11 - p00, axis=1), np.linalg.norm(p01 - p10, axis=1))
    split_u = len_u > lim
    split_v = len_v > lim
    both_ok = ~split_u & ~split_v & (diag > lim)
    split_u |= both_ok & (len_u >= len_v)
    split_v |= both_ok & (len_v > len_u)
    return split_u, split_v, np.maximum.reduce([len_u, len_v, diag]) / lim


def _side_dev(a: np.ndarray, b: np.ndarray, mid: np.ndarray, q1: np.ndarray,
              q3: np.ndarray) -> np.ndarray:
    """The largest distance of a side's points at 1/4, 1/2, 3/4 from the same parameters
    on its chord a -> b (the quarter points catch an inflection the midpoint misses)."""
    return np.maximum.reduce([np.linalg.norm(mid - 0.5 * (a + b), axis=1),
                              np.linalg.norm(q1 - 0.75 * a - 0.25 * b, axis=1),
                              np.linalg.norm(q3 - 0.25 * a - 0.75 * b, axis=1)])


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def inner_error(e1: np.ndarray, e2: np.ndarray, e3: np.ndarray) -> np.ndarray:
    """How far a triangle whose sides' midpoints are off the surface by the vectors
    ``e1``, ``e2``, ``e3`` (surface minus chord) is off it at the three inner points
    (1/2, 1/4, 1/4) of the measure, where a quadratic surface is off by 1/2, 1/2, 1/4 of
    the sides' vectors."""
    return np.maximum.reduce([_norm(0.5 * (e1 + e2) + 0.25 * e3),
                              _norm(0.5 * (e1 + e3) + 0.25 * e2),
                              _norm(0.5 * (e2 + e3) + 0.25 * e1)])


def triangle_error(e1: np.ndarray, e2: np.ndarray, e3: np.ndarray) -> np.ndarray:
    """The largest of :func:`inner_error` and the sides' midpoint distances."""
    return np.maximum.reduce([_norm(e1), _norm(e2), _norm(e3), inner_error(e1, e2, e3)])


def _diagonal_errors(mb, mt, ml, mr, m1, m2) -> tuple[np.ndarray, np.ndarray]:
    """The errors of a cell's two triangles on the diagonal 00-11 and on 10-01, from the
    midpoint vectors of its bottom, top, left, right sides and of the two diagonals."""
    e1 = np.maximum(triangle_error(mb, mr, m1), triangle_error(m1, mt, ml))
    e2 = np.maximum(triangle_error(mb, m2, ml), triangle_error(mr, mt, m2))
    return e1, e2


#: the most pieces a quadtree cell is cut into in one direction and level
MAX_PIECES = 16
#: the extra pieces per direction tried beyond those the sides need
_EXTRA = 2
#: a cell that needs more pieces than this in a direction is cut into half as many (its
#: pieces are judged again: where the surface bends less they need fewer)
_AT_ONCE = 3


def _pieces(dev: np.ndarray, ang_: np.ndarray, lim: float, ang: float) -> np.ndarray:
    """Into how many equal pieces a side must be cut so that each meets the criterion, as
    the side's deviation goes with the square of its length and the angle with the length
    (at least 1, at most :data:`MAX_PIECES`)."""
    with np.errstate(all="ignore"):
        k = np.maximum(np.ceil(np.sqrt(dev / lim)), np.ceil(ang_ / np.float64(ang)))
    k = np.nan_to_num(k, nan=2.0, posinf=MAX_PIECES)
    return np.clip(k, 1, MAX_PIECES).astype(np.int64)


def _curv_pieces(ku0, kv0, mb, mt, ml, mr, m1, m2, lim: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The fewest pieces (ku, kv) >= (ku0, kv0) whose triangles meet ``lim`` under the
    quadratic model of the cell (a side's vector goes with the square of its length, the
    twist with the product of both); the least bad when none does."""
    a = 0.5 * (mb + mt)
    c = 0.5 * (ml + mr)
    t = 0.5 * (m1 - m2)
    best_n = np.full(len(ku0), np.inf)
    best_e = np.full(len(ku0), np.inf)
    ku, kv = ku0.copy(), kv0.copy()
    for du in range(_EXTRA):
        for dv in range(_EXTRA):
            cu = np.minimum(ku0 + du, MAX_PIECES)
            cv = np.minimum(kv0 + dv, MAX_PIECES)
            fu = (1.0 / cu**2)[:, None]
            fv = (1.0 / cv**2)[:, None]
            ft = (1.0 / (cu * cv))[:, None]
            sa, sc, st = a * fu, c * fv, t * ft
            err = np.minimum(*_diagonal_errors(sa, sa, sc, sc, sa + sc + st, sa + sc - st))
            cnt = (cu * cv).astype(np.float64)
            ok = err <= lim
            # feasible and fewer pieces, or nothing feasible yet and a smaller error
            take = np.where(ok, cnt < best_n, (best_n == np.inf) & (err < best_e))
            take |= ok & (cnt == best_n) & (err < best_e)
            ku = np.where(take, cu, ku)
            kv = np.where(take, cv, kv)
            best_n = np.where(take & ok, cnt, best_n)
            best_e = np.where(take, err, best_e)
    return ku, kv


def _curv_splits(p: np.ndarray, nrm: np.ndarray, q: np.ndarray, lim: float, ang: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Into how many pieces (u, v) each cell is cut (1: not) whose sides are off the
    surface by more than ``lim``, whose corner normals differ by more than ``ang`` degrees,
    or whose two triangles on the better diagonal are off by more than ``lim``, and how
    far each is from the criterion; ``q`` (n, 8, 3) are the points at 1/4 and 3/4 of the
    bottom, top, left and right sides."""
    p00, p10, p01, p11, pb, pt, pl, pr, pc = (p[:, i] for i in range(9))
    dev_u = np.maximum(_side_dev(p00, p10, pb, q[:, 0], q[:, 1]),
                       _side_dev(p01, p11, pt, q[:, 2], q[:, 3]))
    dev_v = np.maximum(_side_dev(p00, p01, pl, q[:, 4], q[:, 5]),
                       _side_dev(p10, p11, pr, q[:, 6], q[:, 7]))
    mb, mt = pb - 0.5 * (p00 + p10), pt - 0.5 * (p01 + p11)
    ml, mr = pl - 0.5 * (p00 + p01), pr - 0.5 * (p10 + p11)
    m1, m2 = pc - 0.5 * (p00 + p11), pc - 0.5 * (p10 + p01)
    dev_c = np.minimum(*_diagonal_errors(mb, mt, ml, mr, m1, m2))
    n00, n10, n01, n11 = (nrm[:, i] for i in range(4))
    ang_u = np.maximum(angle_between(n00, n10), angle_between(n01, n11))
    ang_v = np.maximum(angle_between(n00, n01), angle_between(n10, n11))
    split = (dev_u > lim) | (ang_u > ang) | (dev_v > lim) | (ang_v > ang) | (dev_c > lim)
    score = np.maximum(np.maximum.reduce([dev_u, dev_v, dev_c]) / lim,
                       np.maximum(ang_u, ang_v) / max(ang, 1.0))
    ku = np.ones(len(p), dtype=np.int64)
    kv = np.ones(len(p), dtype=np.int64)
    s = np.nonzero(split)[0]
    if len(s):
        pu, pv = _curv_pieces(_pieces(dev_u[s], ang_u[s], lim, ang),
                              _pieces(dev_v[s], ang_v[s], lim, ang),
                              mb[s], mt[s], ml[s], mr[s], m1[s], m2[s], lim)
        ku[s] = np.where(pu > _AT_ONCE, (pu + 1) // 2, pu)
        kv[s] = np.where(pv > _AT_ONCE, (pv + 1) // 2, pv)
        # a cell that fails is cut, even where the model says it need not be
        none = (ku[s] == 1) & (kv[s] == 1)
        ku[s[none]] = kv[s[none]] = 2
    return ku, kv, score


def _child_values(a: np.ndarray, corners: np.ndarray, mids: np.ndarray,
                  split_u: np.ndarray, split_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The halves or quarters of the split cells ``a`` (n, 4) and the values (positions,
    normals) at their corners, taken from the parents' corners (n, 4, k) = 00, 10, 01, 11
    and midpoints (n, 5, k) = bottom, top, left, right, centre."""
    c00, c10, c01, c11 = (corners[:, i] for i in range(4))
    mb, mt, ml, mr, mc = (mids[:, i] for i in range(5))
    cells, vals = [], []
    su = split_u & ~split_v
    if su.any():
        x = a[su]
        m = 0.5 * (x[:, 0] + x[:, 1])
        cells += [np.stack([x[:, 0], m, x[:, 2], x[:, 3]], 1),
                  np.stack([m, x[:, 1], x[:, 2], x[:, 3]], 1)]
        vals += [np.stack([c00[su], mb[su], c01[su], mt[su]], 1),
                 np.stack([mb[su], c10[su], mt[su], c11[su]], 1)]
    sv = split_v & ~split_u
    if sv.any():
        x = a[sv]
        m = 0.5 * (x[:, 2] + x[:, 3])
        cells += [np.stack([x[:, 0], x[:, 1], x[:, 2], m], 1),
                  np.stack([x[:, 0], x[:, 1], m, x[:, 3]], 1)]
        vals += [np.stack([c00[sv], c10[sv], ml[sv], mr[sv]], 1),
                 np.stack([ml[sv], mr[sv], c01[sv], c11[sv]], 1)]
    sb = split_u & split_v
    if sb.any():
        x = a[sb]
        mu = 0.5 * (x[:, 0] + x[:, 1])
        mv = 0.5 * (x[:, 2] + x[:, 3])
        cells += [np.stack([x[:, 0], mu, x[:, 2], mv], 1),
                  np.stack([mu, x[:, 1], x[:, 2], mv], 1),
                  np.stack([x[:, 0], mu, mv, x[:, 3]], 1),
                  np.stack([mu, x[:, 1], mv, x[:, 3]], 1)]
        vals += [np.stack([c00[sb], mb[sb], ml[sb], mc[sb]], 1),
                 np.stack([mb[sb], c10[sb], mc[sb], mr[sb]], 1),
                 np.stack([ml[sb], mc[sb], c01[sb], mt[sb]], 1),
                 np.stack([mc[sb], mr[sb], mt[sb], c11[sb]], 1)]
    if not cells:
        return np.zeros((0, 4)), np.zeros((0,) + corners.shape[1:])
    return np.concatenate(cells), np.concatenate(vals)


def _children(job: SurfaceJob, a: np.ndarray, corners: np.ndarray, mids: np.ndarray,
              ku: np.ndarray, kv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of the split cells ``a`` (n, 4): ``ku`` x ``kv`` equal ones each, and the
    values at their corners (halves and quarters from the parents' corners and
    midpoints, the other corners evaluated, all in one call)."""
    small = (ku <= 2) & (kv <= 2)
    cells, vals = [], []
    if small.any():
        c, w = _child_values(a[small], corners[small], mids[small], ku[small] == 2,
                             kv[small] == 2)
        cells.append(c)
        vals.append(w)
    big = ~small
    if big.any():
        plans = [_grid_plan(a[sel], p, q) + (sel,)
                 for p, q, sel in _groups(ku, kv, big)]
        eu = np.concatenate([pl[2] for pl in plans])
        ev_ = np.concatenate([pl[3] for pl in plans])
        hu = np.concatenate([pl[4] for pl in plans])
        hv = np.concatenate([pl[5] for pl in plans])
        lu, lv = _high_side(job, eu, ev_, hu, hv)
        got = _evaluate(job, eu, ev_, job.stech[0] == "curv", lu, lv)
        start = 0
        for gu, gv, pu, _, _, _, new, sel in plans:
            k = len(pu)
            c, w = _grid_children(gu, gv, new, got[start:start + k], corners[sel])
            start += k
            cells.append(c)
            vals.append(w)
    if not cells:
        return np.zeros((0, 4)), np.zeros((0,) + corners.shape[1:])
    return np.concatenate(cells), np.concatenate(vals)


def _groups(ku: np.ndarray, kv: np.ndarray, sel: np.ndarray):
    """(p, q, mask) of the cells in ``sel`` cut into p x q pieces, per distinct (p, q)."""
    key = ku * (MAX_PIECES + 1) + kv
    for k in np.unique(key[sel]):
        yield int(k) // (MAX_PIECES + 1), int(k) % (MAX_PIECES + 1), sel & (key == k)


def _grid_plan(x: np.ndarray, p: int, q: int):
    """The corners (gu, gv) (m, p + 1, q + 1) of the cells ``x`` (m, 4) each cut into
    ``p`` x ``q`` equal pieces, the (u, v) of the new ones and whether they lie on the
    cells' high sides (u, v), and which corners are new."""
    m = len(x)
    uu = x[:, :1] + (x[:, 1:2] - x[:, :1]) * (np.arange(p + 1) / p)[None, :]
    vv = x[:, 2:3] + (x[:, 3:4] - x[:, 2:3]) * (np.arange(q + 1) / q)[None, :]
    uu[:, 0], uu[:, p], vv[:, 0], vv[:, q] = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
    gu = np.broadcast_to(uu[:, :, None], (m, p + 1, q + 1))
    gv = np.broadcast_to(vv[:, None, :], (m, p + 1, q + 1))
    ii, jj = np.meshgrid(np.arange(p + 1), np.arange(q + 1), indexing="ij")
    new = ~(((ii == 0) | (ii == p)) & ((jj == 0) | (jj == q)))
    return (gu, gv, gu[:, new].ravel(), gv[:, new].ravel(), np.tile((ii == p)[new], m),
            np.tile((jj == q)[new], m), new)


def _grid_children(gu: np.ndarray, gv: np.ndarray, new: np.ndarray, got: np.ndarray,
                   corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of :func:`_grid_plan` and the values at their corners: the parents'
    ``corners`` and the evaluated ``got`` at the new ones."""
    m, p1, q1 = gu.shape
    p, q = p1 - 1, q1 - 1
    vals = np.empty((m, p1, q1, corners.shape[2]))
    vals[:, new] = got.reshape(m, int(new.sum()), -1)
    vals[:, 0, 0], vals[:, p, 0] = corners[:, 0], corners[:, 1]
    vals[:, 0, q], vals[:, p, q] = corners[:, 2], corners[:, 3]
    cells = np.stack([gu[:, :-1, :-1], gu[:, 1:, :-1], gv[:, :-1, :-1], gv[:, :-1, 1:]],
                     axis=-1).reshape(-1, 4)
    cv = np.stack([vals[:, :-1, :-1], vals[:, 1:, :-1], vals[:, :-1, 1:], vals[:, 1:, 1:]],
                  axis=3).reshape(-1, 4, corners.shape[2])
    return cells, cv


def _evaluate(job: SurfaceJob, u: np.ndarray, v: np.ndarray, curv: bool, lu=None,
              lv=None) -> np.ndarray:
    """Positions (m, 3), with ``curv`` positions and normals (m, 6), at (u, v) (from
    below where ``lu`` / ``lv`` say so: a cell's high side on a jump line)."""
    ev = job.evaluator
    if not curv:
        return ev.evaluate(u, v, lu, lv)
    p, su, sv = ev.derivatives(u, v, lu, lv)
    return np.concatenate([p, np.cross(su, sv)], axis=1)


def _high_side(job: SurfaceJob, u: np.ndarray, v: np.ndarray, on_u1: np.ndarray,
               on_v1: np.ndarray):
    """(from below in u, in v) for points on a cell's high sides that lie on a jump line,
    or (None, None) without jumps."""
    ju, jv = job.jumps
    if len(ju) == 0 and len(jv) == 0:
        return None, None
    return on_u1 & np.isin(u, ju), on_v1 & np.isin(v, jv)


def _cell_splits(job: SurfaceJob, active: np.ndarray, corners: np.ndarray, ub, vb
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Into how many pieces (u, v) each active cell is cut under the job's cspace or curv
    criterion (1: not), the values at their midpoints (n, 5, k): bottom, top, left,
    right, centre, and how far each cell is from the criterion (1: just met)."""
    tech = job.stech
    curv = tech[0] == "curv"
    u0, u1, v0, v1 = active.T
    um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    us = np.stack([um, um, u0, u1, um], axis=1)
    vs = np.stack([v0, v1, vm, vm, vm], axis=1)
    n = len(active)
    lu, lv = _high_side(job, us.ravel(), vs.ravel(), np.tile([0, 0, 0, 1, 0], n) > 0,
                        np.tile([0, 1, 0, 0, 0], n) > 0)
    mids = _evaluate(job, us.ravel(), vs.ravel(), curv, lu, lv).reshape(n, 5, -1)
    p = np.concatenate([corners[:, :, :3], mids[:, :, :3]], axis=1)
    if curv:
        uq1, uq3 = 0.75 * u0 + 0.25 * u1, 0.25 * u0 + 0.75 * u1
        vq1, vq3 = 0.75 * v0 + 0.25 * v1, 0.25 * v0 + 0.75 * v1
        qu = np.stack([uq1, uq3, uq1, uq3, u0, u0, u1, u1], axis=1)
        qv = np.stack([v0, v0, v1, v1, vq1, vq3, vq1, vq3], axis=1)
        lu, lv = _high_side(job, qu.ravel(), qv.ravel(),
                            np.tile([0, 0, 0, 0, 0, 0, 1, 1], n) > 0,
                            np.tile([0, 0, 1, 1, 0, 0, 0, 0], n) > 0)
        q = job.evaluator.evaluate(qu.ravel(), qv.ravel(), lu, lv).reshape(n, 8, 3)
        ku, kv, score = _curv_splits(p, corners[:, :, 3:], q, tech[1], tech[2])
    else:
        split_u, split_v, score = _cspace_splits(p, tech[1])
        ku, kv = np.where(split_u, 2, 1), np.where(split_v, 2, 1)
    min_split = job.tol.min_split
    tiny_u = (u1 - u0) <= min_split * max(1.0, abs(float(ub[-1] - ub[0])))
    tiny_v = (v1 - v0) <= min_split * max(1.0, abs(float(vb[-1] - vb[0])))
    # a pole (rational weights 0 or of mixed sign) is not refined towards
    finite = np.isfinite(p).all(axis=(1, 2))
    return (np.where(tiny_u | ~finite, 1, ku), np.where(tiny_v | ~finite, 1, kv), mids,
            score)


def quadtree(job: SurfaceJob, ub: np.ndarray, vb: np.ndarray, bbox) -> np.ndarray:
    """Leaves (n, 4) = (u0, u1, v0, v1) split until the cspace or curv criterion holds
    (only the cells that meet ``bbox`` (u0, u1, v0, v1), when given, are refined).

    The surface is evaluated once at the patch corners, then at the five midpoints of
    each cell of a level; children take their corner values from their parent. ``cspace``
    halves a cell; ``curv`` cuts it into as many equal pieces per direction as its
    quadratic model says the sides and the two triangles on the better diagonal need
    (halved again where that is more than ``_AT_ONCE``: the pieces are judged anew), so
    that leaves come near maxdist instead of a quarter of it after a last halving."""
    curv = job.stech[0] == "curv"
    uu0, vv0 = np.meshgrid(ub[:-1], vb[:-1], indexing="ij")
    uu1, vv1 = np.meshgrid(ub[1:], vb[1:], indexing="ij")
    active = np.stack([uu0.ravel(), uu1.ravel(), vv0.ravel(), vv1.ravel()], axis=1)
    done = []
    if bbox is not None:
        over = ((active[:, 1] >= bbox[0]) & (active[:, 0] <= bbox[1])
                & (active[:, 3] >= bbox[2]) & (active[:, 2] <= bbox[3]))
        done.append(active[~over])
        active = active[over]
    gu, gv = np.meshgrid(ub, vb, indexing="ij")
    shape = (len(ub), len(vb), -1)
    ones = np.ones(gu.size, dtype=bool)
    # the patch corners, and where a jump line passes, their limits from below
    grids = {(a, b): _evaluate(job, gu.ravel(), gv.ravel(), curv, ones if a else None,
                               ones if b else None).reshape(shape)
             for a in (False, True) for b in (False, True)
             if (not a or len(job.jumps[0])) and (not b or len(job.jumps[1]))}
    iu0 = np.searchsorted(ub, active[:, 0])
    iv0 = np.searchsorted(vb, active[:, 2])
    ju1 = np.isin(ub[iu0 + 1], job.jumps[0])[:, None]
    jv1 = np.isin(vb[iv0 + 1], job.jumps[1])[:, None]

    def corner(i, j, low_u, low_v):
        g = grids[(False, False)][i, j]
        for (a, b), gr in grids.items():
            if a or b:
                sel = (low_u if a else ~low_u) & (low_v if b else ~low_v)
                g = np.where(sel, gr[i, j], g)
        return g

    no = np.zeros_like(ju1)
    corners = np.stack([corner(iu0, iv0, no, no), corner(iu0 + 1, iv0, ju1, no),
                        corner(iu0, iv0 + 1, no, jv1),
                        corner(iu0 + 1, iv0 + 1, ju1, jv1)], axis=1)
    limits = job.limits
    n_done = sum(len(d) for d in done)
    for _depth in range(limits.max_quadtree_depth + 1):
        if len(active) == 0:
            break
        job.check_time()
        ku, kv, mids, score = _cell_splits(job, active, corners, ub, vb)
        keep = (ku == 1) & (kv == 1)
        grow = ku * kv - 1
        room = limits.max_quadtree_leaves - n_done - len(active)
        if int(grow.sum()) > room:
            # at the limit: the cells farthest from the criterion split, as many as fit
            order = np.argsort(-np.where(keep, -np.inf, score), kind="stable")
            fits = np.cumsum(grow[order]) <= room
            allowed = np.zeros(len(active), dtype=bool)
            allowed[order[fits]] = True
            ku, kv = np.where(allowed, ku, 1), np.where(allowed, kv, 1)
            keep = (ku == 1) & (kv == 1)
            children, child_corners = _children(job, active[~keep], corners[~keep],
                                                mids[~keep], ku[~keep], kv[~keep])
            done += [active[keep], children]
            job.stopped("quadtree refinement stopped at the size limit",
                        "max_quadtree_leaves")
            active = np.zeros((0, 4))
            break
        children, child_corners = _children(job, active[~keep], corners[~keep],
                                            mids[~keep], ku[~keep], kv[~keep])
        done.append(active[keep])
        n_done += int(keep.sum())
        active, corners = children, child_corners
    else:
        if len(active):
            job.stopped("quadtree refinement stopped at the depth limit",
                        "max_quadtree_depth")
    done.append(active)
    return np.concatenate(done)


def crossing(gpts: np.ndarray, gsegs: np.ndarray, ca: np.ndarray, cb: np.ndarray
             ) -> np.ndarray:
    """Mask of the axis-parallel grid segments that touch or cross a constraint segment
    (ca -> cb): those are left out so that constraints are never split by the grid."""
    hit = np.zeros(len(gsegs), dtype=bool)
    pa, pb = gpts[gsegs[:, 0]], gpts[gsegs[:, 1]]
    for axis in (1, 0):          # axis 1: horizontal segments (v constant)
        other = 1 - axis
        sel = np.nonzero(pa[:, axis] == pb[:, axis])[0]
        if len(sel) == 0:
            continue
        line = pa[sel, axis]
        lo = np.minimum(pa[sel, other], pb[sel, other])
        hi = np.maximum(pa[sel, other], pb[sel, other])
        order = np.lexsort((lo, line))
        sel, line, lo, hi = sel[order], line[order], lo[order], hi[order]
        lines, start = np.unique(line, return_index=True)
        stop = np.append(start[1:], len(line))
        for a, b in zip(ca, cb, strict=True):
            y0, y1 = sorted((a[axis], b[axis]))
            i0 = np.searchsorted(lines, y0, side="left")
            i1 = np.searchsorted(lines, y1, side="right")
            for li in range(i0, i1):
                y = lines[li]
                if b[axis] != a[axis]:
                    x = a[other] + (y - a[axis]) * (b[other] - a[other]) / (b[axis] - a[axis])
                    x0 = x1 = x
                else:
                    x0, x1 = sorted((a[other], b[other]))
                s_, e_ = start[li], stop[li]
                m = (lo[s_:e_] <= x1) & (hi[s_:e_] >= x0)
                hit[sel[s_:e_][m]] = True
    return hit


def leaf_graph(leaves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique corners of the leaves, their sides as segments, and per corner the smallest
    adjacent leaf size (for the distance-to-boundary filter)."""
    u0, u1, v0, v1 = leaves.T
    uvals, iu = np.unique(np.concatenate([u0, u1]), return_inverse=True)
    vvals, iv = np.unique(np.concatenate([v0, v1]), return_inverse=True)
    n = len(leaves)
    iu, iv = iu.ravel(), iv.ravel()
    nv = np.int64(len(vvals))
    # corners 00, 10, 11, 01 as integer keys (u index * nv + v index)
    keys = np.concatenate([iu[:n] * nv + iv[:n], iu[n:] * nv + iv[:n],
                           iu[n:] * nv + iv[n:], iu[:n] * nv + iv[n:]])
    ukeys, inv = unique_inverse(keys)
    pts = np.stack([uvals[ukeys // nv], vvals[ukeys % nv]], axis=1)
    c = inv.reshape(4, n)
    segs = np.concatenate([np.stack([c[0], c[1]], 1), np.stack([c[1], c[2]], 1),
                           np.stack([c[2], c[3]], 1), np.stack([c[3], c[0]], 1)])
    segs.sort(axis=1)
    m = np.int64(len(pts))
    sk = unique_sorted(segs[:, 0] * m + segs[:, 1])
    segs = np.stack([sk // m, sk % m], axis=1)
    size = np.full((len(pts), 2), np.inf)
    wh = np.stack([u1 - u0, v1 - v0], 1)
    for k in range(4):
        np.minimum.at(size, c[k], wh)
    return pts, segs, size


def structured(ulines: np.ndarray, vlines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (u, v) points and triangles of the grid ``ulines`` x ``vlines``, two triangles
    per cell (neighbours in the list)."""
    uu, vv = np.meshgrid(ulines, vlines, indexing="ij")
    uv = np.stack([uu.ravel(), vv.ravel()], axis=1)
    nu, nv = len(ulines), len(vlines)
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    a = (i * nv + j).ravel()
    b = ((i + 1) * nv + j).ravel()
    c = ((i + 1) * nv + j + 1).ravel()
    d = (i * nv + j + 1).ravel()
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    # interleave so that the two triangles of a cell are neighbours in the list
    k = len(a)
    order = np.empty(2 * k, dtype=np.int64)
    order[0::2] = np.arange(k)
    order[1::2] = np.arange(k) + k
    return uv, tris[order]
