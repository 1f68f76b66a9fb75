"""Points put into a triangulation where they are: an edge's midpoint halves its one or
two triangles, a centroid cuts its triangle in three (the ``curv`` refinement after the
first triangulation, instead of triangulating everything again)."""

from __future__ import annotations

import numpy as np

from .cdt import edge_keys, unique_sorted


def split_locally(tris: np.ndarray, n: int, split_edges: np.ndarray, split_tris: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The triangles with new vertices from ``n`` on: the midpoints of ``split_edges``
    (k, 2) (each of its one or two triangles halved) and the centroids of the triangles
    ``split_tris`` (each cut in three), at most one of them per triangle (the edges
    first); returns (triangles, which edges, which centroids were inserted (masks), the
    triangles to check again: the new ones and those of the points left out)."""
    m = len(tris)
    te = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    keys = edge_keys(te, n)
    order = np.argsort(keys, kind="stable")
    ks = keys[order]
    ek = edge_keys(split_edges, n) if len(split_edges) else np.zeros(0, dtype=np.int64)
    lo = np.searchsorted(ks, ek, side="left")
    hi = np.searchsorted(ks, ek, side="right")
    # the (op, triangle, side) of each edge op's triangles (one or two), then centroids
    ne = len(ek)
    cnt = hi - lo
    op_e = np.repeat(np.arange(ne), cnt)
    pos = order[np.repeat(lo, cnt) + (np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt)
                                                                              - cnt, cnt))]
    tri_e, side_e = pos % m, pos // m
    n_ops = ne + len(split_tris)
    claim = np.full(m, n_ops, dtype=np.int64)
    np.minimum.at(claim, tri_e, op_e)
    np.minimum.at(claim, split_tris, ne + np.arange(len(split_tris)))
    held = np.ones(n_ops, dtype=bool)
    np.logical_and.at(held, op_e, claim[tri_e] == op_e)
    held[ne:] = claim[split_tris] == ne + np.arange(len(split_tris))
    held[:ne] &= cnt > 0
    ins_e, ins_c = held[:ne], held[ne:]
    new_id = np.full(n_ops, -1, dtype=np.int64)
    new_id[held] = n + np.arange(int(held.sum()))
    out = [tris.copy()]
    touched = [tri_e[~held[op_e]], split_tris[~ins_c]]
    # an edge a -> b of a triangle (a, b, c): (a, M, c) in its place, (M, b, c) added
    go = held[op_e]
    t, k = tri_e[go], side_e[go]
    a, b, c = tris[t, k], tris[t, (k + 1) % 3], tris[t, (k + 2) % 3]
    mv = new_id[op_e[go]]
    out[0][t] = np.stack([a, mv, c], 1)
    out.append(np.stack([mv, b, c], 1))
    touched.append(t)
    # a centroid C of (x, y, z): (x, y, C) in its place, (y, z, C) and (z, x, C) added
    t = split_tris[ins_c]
    cv = new_id[ne:][ins_c]
    x, y, z = tris[t, 0], tris[t, 1], tris[t, 2]
    out[0][t] = np.stack([x, y, cv], 1)
    out += [np.stack([y, z, cv], 1), np.stack([z, x, cv], 1)]
    touched.append(t)
    res = np.concatenate(out)
    recheck = np.concatenate(touched + [np.arange(m, len(res))])
    return res, ins_e, ins_c, unique_sorted(recheck)
