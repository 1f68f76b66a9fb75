"""Jumps: segment breaks of a taylor or bmatrix curve or surface where the segments do not
join (docs/reference.md 5.6, 5.7: each segment has its own coefficients).

At a jump each piece of the tessellation ends at its own one-sided limit: the left
segment evaluated at its end parameter, the right one at its start
(:func:`wfbridge.freeform.basis.basis_from_below`). A surface gets the jump lines as
edges of its triangulation, and the vertices on them one copy per side
(:func:`split_at_jumps`); a curve's polyline gets two vertices at the jump, and the
document one ``l`` per piece.
"""

from __future__ import annotations

import numpy as np

from wfbridge.freeform.tensor import curve_from_below
from wfbridge.tolerance import DEFAULT, Tolerance

from .techniques import bbox_diagonal


def _candidates(direction, breaks: np.ndarray) -> np.ndarray:
    """Interior breaks where the segments may not join (none for the types whose
    segments always join: bspline, bezier, cardinal, and bmatrix bases that join)."""
    if direction.is_bspline or len(breaks) < 3 or direction.structural_joins():
        return np.zeros(0)
    return np.sort(np.asarray(breaks, dtype=np.float64))[1:-1]


def _probe(breaks: np.ndarray, degree: int) -> np.ndarray:
    """Parameters along the other direction that tell two rational functions of that
    degree apart: the breaks and 2 degree + 2 points inside every segment."""
    b = np.sort(np.asarray(breaks, dtype=np.float64))
    f = (np.arange(1, 2 * degree + 3) / (2 * degree + 3))
    inner = (b[:-1, None] + (b[1:, None] - b[:-1, None]) * f[None, :]).ravel()
    return np.concatenate([b, inner])


def surface_jumps(geom, evaluator, tol: Tolerance = DEFAULT
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(u values, v values) of the jump lines inside the surface's range."""
    ub, vb = (np.asarray(x, dtype=np.float64) for x in geom.patches)
    gap = tol.mesh_jump * bbox_diagonal(geom.points)
    du, dv = geom.degrees
    out = []
    for cand, other, deg, is_u in ((_candidates(geom.direction_u, ub), vb, dv, True),
                                   (_candidates(geom.direction_v, vb), ub, du, False)):
        found = []
        probe = _probe(other, deg)
        for b in cand:
            fixed = np.full_like(probe, b)
            left = np.ones(len(probe), dtype=bool)
            if is_u:
                pl = evaluator.evaluate(fixed, probe, left_u=left)
                pr = evaluator.evaluate(fixed, probe)
            else:
                pl = evaluator.evaluate(probe, fixed, left_v=left)
                pr = evaluator.evaluate(probe, fixed)
            if not np.all(np.linalg.norm(pl - pr, axis=1) <= gap):
                found.append(float(b))
        out.append(np.asarray(found, dtype=np.float64))
    return out[0], out[1]


def curve_jumps(geom, tol: Tolerance = DEFAULT) -> np.ndarray:
    """The parameters of a curve's jumps inside its range."""
    cand = _candidates(geom.direction, geom.segment_breaks())
    if len(cand) == 0:
        return cand
    gap = np.linalg.norm(curve_from_below(geom, cand) - geom.evaluate(cand), axis=1)
    return cand[~(gap <= tol.mesh_jump * bbox_diagonal(geom.points))]


def split_at_jumps(uv: np.ndarray, tris: np.ndarray, ju: np.ndarray, jv: np.ndarray,
                   eps: tuple[float, float]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None,
                              np.ndarray]:
    """Vertices on a jump line get one copy per side: (uv, triangles, from below in u,
    from below in v, original vertex of each row) where a triangle on the low side of a
    jump uses a copy that is evaluated with the limit from below. Without jumps the
    input comes back (flags None)."""
    if (len(ju) == 0 and len(jv) == 0) or len(tris) == 0:
        return uv, tris, None, None, np.arange(len(uv))
    cen = uv[tris].mean(axis=1)
    corner = tris.ravel()
    cu = np.repeat(cen[:, 0], 3)
    cv = np.repeat(cen[:, 1], 3)
    low_u = np.zeros(len(corner), dtype=bool)
    low_v = np.zeros(len(corner), dtype=bool)
    for jumps, axis, low, c, e in ((ju, 0, low_u, cu, eps[0]), (jv, 1, low_v, cv, eps[1])):
        x = uv[corner, axis]
        for j in jumps:
            low |= (np.abs(x - j) <= e) & (c < j)
    n = len(uv)
    side = low_u.astype(np.int64) + 2 * low_v.astype(np.int64)
    extra = side > 0
    # the originals keep their index (seam tags point at them); the low-side copies
    # are added after them, one per (vertex, side)
    keys, inv = np.unique(corner[extra] + n * side[extra], return_inverse=True)
    index = corner.copy()
    index[extra] = n + inv.ravel()
    out_uv = np.concatenate([uv, uv[keys % n]])
    kind = keys // n
    lu = np.concatenate([np.zeros(n, dtype=bool), (kind & 1).astype(bool)])
    lv = np.concatenate([np.zeros(n, dtype=bool), (kind & 2).astype(bool)])
    return out_uv, index.reshape(-1, 3), lu, lv, np.concatenate([np.arange(n), keys % n])


def cross_jump_lines(polys: list, ju: np.ndarray, jv: np.ndarray) -> tuple[list, list]:
    """Where the constraint polylines ``polys`` cross the jump lines u = ``ju`` and
    v = ``jv``: the crossing points are put into the polylines (in place), and returned
    per jump line with the polylines' own points on it, so that the jump polylines go
    through them too (a jump polyline that crosses a trim segment near its ends leaves
    the triangulation a split vertex it cannot place)."""
    on_u: list = [[] for _ in ju]
    on_v: list = [[] for _ in jv]
    for pl in polys:
        uv = pl.uv
        if len(uv) < 2:
            continue
        for axis, jumps, on in ((0, ju, on_u), (1, jv, on_v)):
            for k, j in enumerate(jumps):
                x = uv[:, axis]
                on[k].append(uv[x == j, 1 - axis])
                a = np.arange(len(uv) if pl.closed else len(uv) - 1)
                b = (a + 1) % len(uv)
                hit = a[((x[a] < j) & (x[b] > j)) | ((x[a] > j) & (x[b] < j))]
                if len(hit) == 0:
                    continue
                nxt = b[hit]
                t = (j - x[hit]) / (x[nxt] - x[hit])
                p = uv[hit] + t[:, None] * (uv[nxt] - uv[hit])
                p[:, axis] = j
                on[k].append(p[:, 1 - axis])
                uv = np.insert(uv, hit + 1, p, axis=0)
                tags = list(pl.tags)
                for h in hit[::-1]:
                    tags.insert(int(h) + 1, None)
                pl.tags = tags
                pl.uv = uv
    cat = [np.concatenate(c) if c else np.zeros(0) for c in on_u]
    cat_v = [np.concatenate(c) if c else np.zeros(0) for c in on_v]
    return cat, cat_v
