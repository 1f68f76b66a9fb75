"""The ``curv`` check of a triangulation: which edges and triangles are off the surface by
more than maxdist (or whose normals differ by more than maxangle), and, after the first
triangulation, the diagonals flipped that lie nearer the surface.

The error is the issue's measure: the distance between the triangle and the surface at
the interpolated (u, v), at the 12 points (i, j, k) / 4 of every triangle. Every edge's
midpoint is evaluated; a quadratic model of each triangle (:func:`~.grids.triangle_error`)
gives the inner points from those, and the triangles that the model puts near maxdist
are evaluated at their quarter and inner points too.

The constrained Delaunay triangulation picks the diagonal of a quadrilateral of two
triangles by its shape in (u, v), not by the surface: on a quadtree cell whose one
diagonal is within maxdist and the other is not, it may take the wrong one. Edges that
are not constraints are flipped where both triangles are off by more than maxdist and
the other diagonal makes two that are nearer (and its normals differ by no more than
maxangle, or no more than the edge's own).
"""

from __future__ import annotations

import numpy as np

from wfbridge.geometry import angle_between

from .cdt import edge_keys, unique_sorted
from .grids import inner_error, triangle_error
from .job import SurfaceJob

#: a flip must bring the two triangles' error below this fraction of the old one (no
#: flip back and forth on rounding)
GAIN = 0.999
#: triangles whose modelled error is above this fraction of maxdist are evaluated at
#: their quarter and inner points
NEAR = 0.95
#: barycentric quarter points of the sides (k, k + 1) of a triangle, then its inner points
_QUARTERS = np.array([[0.75, 0.25, 0], [0.25, 0.75, 0], [0, 0.75, 0.25], [0, 0.25, 0.75],
                      [0.25, 0, 0.75], [0.75, 0, 0.25]])
_INNER = np.array([[0.5, 0.25, 0.25], [0.25, 0.5, 0.25], [0.25, 0.25, 0.5]])


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


class _Edges:
    """The edges of a triangulation once each: ``ends`` (e, 2), ``keys`` (sorted),
    ``eid`` (3, m): the edge of side k (vertices k, k + 1) of every triangle, and the
    ``pairs`` of triangle sides that share an edge (first, second: index k * m + t)."""

    def __init__(self, tris: np.ndarray, n: int):
        m = len(tris)
        te = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
        keys = edge_keys(te, n)
        order = np.argsort(keys, kind="stable")
        ks = keys[order]
        new = np.empty(len(ks), dtype=bool)
        new[:1] = True
        np.not_equal(ks[1:], ks[:-1], out=new[1:])
        eid = np.empty(len(ks), dtype=np.int64)
        eid[order] = np.cumsum(new) - 1
        self.ends = te[order[new]]
        self.keys = ks[new]
        self.eid = eid.reshape(3, m)
        pair = np.nonzero(~new[1:])[0]
        self.pairs = (order[pair], order[pair + 1])


def _midpoint_vectors(ev, uv, pts, ends: np.ndarray) -> np.ndarray:
    """Surface minus chord at the midpoints of the edges ``ends``."""
    mid = 0.5 * (uv[ends[:, 0]] + uv[ends[:, 1]])
    return ev.evaluate(mid[:, 0], mid[:, 1]) - 0.5 * (pts[ends[:, 0]] + pts[ends[:, 1]])


def _flip(job: SurfaceJob, uv, tris, pts, nrm, e: _Edges, vec, free_e, terr):
    """(triangles, edges, their midpoint vectors) with the flips done (see the module)."""
    ev, (lim, ang) = job.evaluator, job.stech[1:3]
    m, n = len(tris), len(uv)
    fa, fb = e.pairs
    t1, k1, t2, k2 = fa % m, fa // m, fb % m, fb // m
    ok = free_e[e.eid[k1, t1]] & (np.maximum(terr[t1], terr[t2]) > lim)
    t1, k1, t2, k2 = t1[ok], k1[ok], t2[ok], k2[ok]
    a, b = tris[t1, k1], tris[t1, (k1 + 1) % 3]
    o1, o2 = tris[t1, (k1 + 2) % 3], tris[t2, (k2 + 2) % 3]
    # the quadrilateral a, o2, b, o1 is strictly convex: o1 and o2 lie on either side of
    # a -> b (they do) and a and b on either side of o1 -> o2
    ok = (_orient(uv[o1], uv[o2], uv[a]) * _orient(uv[o1], uv[o2], uv[b])) < 0
    a_new = angle_between(nrm[o1], nrm[o2])
    ok &= (a_new <= ang) | (a_new <= angle_between(nrm[a], nrm[b]))
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:
        return tris, e, vec
    a, b, o1, o2 = a[idx], b[idx], o1[idx], o2[idx]
    t1, k1, t2, k2 = t1[idx], k1[idx], t2[idx], k2[idx]
    m_new = _midpoint_vectors(ev, uv, pts, np.stack([o1, o2], 1))
    m_bo1, m_o1a = vec[e.eid[(k1 + 1) % 3, t1]], vec[e.eid[(k1 + 2) % 3, t1]]
    m_ao2, m_o2b = vec[e.eid[(k2 + 1) % 3, t2]], vec[e.eid[(k2 + 2) % 3, t2]]
    d_old = np.maximum(terr[t1], terr[t2])
    d_new = np.maximum(triangle_error(m_ao2, m_new, m_o1a),
                       triangle_error(m_o2b, m_bo1, m_new))
    g = np.nonzero((d_new < GAIN * d_old) & np.isfinite(d_new))[0]
    if len(g) == 0:
        return tris, e, vec
    # one flip per triangle: an edge flips when it is the best of both its triangles
    rank = np.empty(len(g), dtype=np.int64)
    rank[np.argsort(-(d_old - d_new)[g], kind="stable")] = np.arange(len(g))
    best = np.full(m, len(g), dtype=np.int64)
    np.minimum.at(best, t1[g], rank)
    np.minimum.at(best, t2[g], rank)
    sel = g[(best[t1[g]] == rank) & (best[t2[g]] == rank)]
    tris = tris.copy()
    tris[t1[sel]] = np.stack([a[sel], o2[sel], o1[sel]], 1)
    tris[t2[sel]] = np.stack([o2[sel], b[sel], o1[sel]], 1)
    e2 = _Edges(tris, n)
    # the old edges keep their vectors, the new diagonals get theirs
    known = np.concatenate([e.keys, edge_keys(np.stack([o1[sel], o2[sel]], 1), n)])
    kvec = np.concatenate([vec, m_new[sel]])
    order = np.argsort(known, kind="stable")
    pos = order[np.searchsorted(known[order], e2.keys)]
    return tris, e2, kvec[pos]


def curv_check(job: SurfaceJob, uv, tris, osegs, base, sides, flip: bool = False,
               where: list | None = None):
    """(triangles, points): the triangles (with the diagonals flipped when ``flip``) and
    the Steiner points (uv) of the free edges (midpoints) and triangles (centroids) off
    the surface by more than maxdist or whose normals differ by more than maxangle.
    ``uv`` / ``tris`` have one vertex per side of a jump line (``base``: the original
    vertex of each, ``sides``: the one-sided flags), ``osegs`` index the original
    vertices; ``where``, when given, gets the edges (k, 2) and the triangles (indices)
    the points are in. Triangles on a constraint edge that itself is off the surface by
    more than maxdist (the curve's ctech is coarser than the stech) are left as they
    are: they cannot be fixed inside."""
    ev, (lim, ang) = job.evaluator, job.stech[1:3]
    n = len(uv)
    n0 = int(base.max()) + 1 if len(base) else 0
    used = unique_sorted(tris)
    pts = np.zeros((n, 3))
    nrm = np.zeros((n, 3))
    lu, lv = (None, None) if sides[0] is None else (sides[0][used], sides[1][used])
    p, su, sv = ev.derivatives(uv[used, 0], uv[used, 1], lu, lv)
    pts[used] = p
    nrm[used] = np.cross(su, sv)
    e = _Edges(tris, n)
    vec = _midpoint_vectors(ev, uv, pts, e.ends)
    ok_keys = np.sort(edge_keys(osegs, n0)) if len(osegs) else np.zeros(0, dtype=np.int64)

    def free_of(edges: _Edges) -> np.ndarray:
        if not len(ok_keys):
            return np.ones(len(edges.keys), dtype=bool)
        keys = edge_keys(base[edges.ends], n0)
        pos = np.minimum(np.searchsorted(ok_keys, keys), len(ok_keys) - 1)
        return ok_keys[pos] != keys

    free_e = free_of(e)
    if flip:
        terr = triangle_error(vec[e.eid[0]], vec[e.eid[1]], vec[e.eid[2]])
        tris, e2, vec = _flip(job, uv, tris, pts, nrm, e, vec, free_e, terr)
        if e2 is not e:
            e = e2
            free_e = free_of(e)
    dev = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    # triangles on a coarse constraint edge are exempt, and so are their free edges
    coarse = ~free_e & (dev > lim)
    exempt = coarse[e.eid].any(axis=0)
    ex_edge = np.zeros(len(dev), dtype=bool)
    ex_edge[e.eid[:, exempt].ravel()] = True
    bad_e = free_e & ~ex_edge & ((dev > lim)
                                 | (angle_between(nrm[e.ends[:, 0]], nrm[e.ends[:, 1]]) > ang))
    # the free edges' quarter points (an inflection the midpoint misses); how far they
    # are from the quadratic model (1/4, 3/4 off by 3/4 of the midpoint's vector) says
    # how far the model of their triangles can be trusted
    fe = np.nonzero(free_e & ~ex_edge & ~bad_e)[0]
    a, b = uv[e.ends[fe, 0]], uv[e.ends[fe, 1]]
    pa, pb = pts[e.ends[fe, 0]], pts[e.ends[fe, 1]]
    qq = np.concatenate([0.75 * a + 0.25 * b, 0.25 * a + 0.75 * b])
    sq = ev.evaluate(qq[:, 0], qq[:, 1])
    k = len(fe)
    d1, d3 = sq[:k] - (0.75 * pa + 0.25 * pb), sq[k:] - (0.25 * pa + 0.75 * pb)
    bad_e[fe[(np.linalg.norm(d1, axis=1) > lim) | (np.linalg.norm(d3, axis=1) > lim)]] = True
    off = np.zeros(len(dev))
    off[fe] = np.maximum(np.linalg.norm(d1 - 0.75 * vec[fe], axis=1),
                         np.linalg.norm(d3 - 0.75 * vec[fe], axis=1))
    has_bad = bad_e[e.eid].any(axis=0)
    v0, v1, v2 = vec[e.eid[0]], vec[e.eid[1]], vec[e.eid[2]]
    inner = inner_error(v0, v1, v2)
    cand = ~exempt & ~has_bad
    bad_t = cand & (inner > lim)
    model = np.maximum(inner, dev[e.eid].max(axis=0)) + 2.0 * off[e.eid].max(axis=0)
    near = np.nonzero(cand & ~bad_t & (model > NEAR * lim))[0]
    if len(near):
        # the quarter points of the sides and the inner points, evaluated
        w = np.concatenate([_QUARTERS, _INNER])
        t = tris[near]
        q = np.einsum("pk,tkd->tpd", w, uv[t])
        lin = np.einsum("pk,tkd->tpd", w, pts[t])
        d = np.linalg.norm(ev.evaluate(q[..., 0].ravel(), q[..., 1].ravel())
                           .reshape(lin.shape) - lin, axis=2)
        over = d > lim
        bad_t[near[over[:, 6:].any(axis=1)]] = True
        for k in range(3):
            side = over[:, 2 * k] | over[:, 2 * k + 1]
            ids = e.eid[k, near[side]]
            bad_e[ids[free_e[ids]]] = True
        bad_t &= ~bad_e[e.eid].any(axis=0)
    edges_out = e.ends[bad_e]
    tri_out = np.nonzero(bad_t)[0]
    out = [0.5 * (uv[edges_out[:, 0]] + uv[edges_out[:, 1]]), uv[tris[tri_out]].mean(axis=1)]
    if where is not None:
        where[0], where[1] = edges_out, tri_out
    return tris, np.concatenate(out)
