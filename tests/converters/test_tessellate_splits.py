"""Refinement points put into a triangulation where they are (converters/mesh/tessellate/
splits.py): the triangles still tile the same region, keep their orientation, and a
triangle takes at most one point per pass (the others are checked again)."""

from __future__ import annotations

import numpy as np

from wfbridge.converters.mesh.tessellate.splits import split_locally


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of unit squares, two counter-clockwise triangles each."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    uv = np.stack([i.ravel(), j.ravel()], 1).astype(np.float64)
    a = (i[:-1, :-1] * (n + 1) + j[:-1, :-1]).ravel()
    b, c, d = a + n + 1, a + n + 2, a + 1
    return uv, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _areas(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    p = uv[tris]
    return 0.5 * ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                  - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))


def test_split_edges_and_centroids_in_place():
    uv, tris = _grid(3)
    n, m = len(uv), len(tris)
    # an interior diagonal (two triangles), a border side (one), a centroid elsewhere, and
    # a centroid in a triangle an edge already takes (left for the next pass)
    diag = tris[4, [0, 2]]
    border = np.array([0, 4])
    free_tri = 17
    busy = 4
    tris2, ins_e, ins_c, again = split_locally(
        tris, n, np.stack([diag, border]), np.array([free_tri, busy]))
    assert ins_e.tolist() == [True, True] and ins_c.tolist() == [True, False]
    mids = 0.5 * (uv[[diag[0], border[0]]] + uv[[diag[1], border[1]]])
    cen = uv[tris[free_tri]].mean(axis=0)
    uv2 = np.concatenate([uv, mids, cen[None]])
    # 2 + 1 triangles more for the edges, 2 for the centroid
    assert len(tris2) == m + 3 + 2
    area = _areas(uv2, tris2)
    assert np.all(area > 0) and np.isclose(area.sum(), 9.0)
    # the new vertices are used, the split edges are gone
    assert {n, n + 1, n + 2} <= set(tris2.ravel().tolist())
    keys = {tuple(sorted(e)) for t in tris2.tolist() for e in ((t[0], t[1]), (t[1], t[2]),
                                                            (t[2], t[0]))}
    assert tuple(sorted(diag.tolist())) not in keys and (0, 4) not in keys
    # checked again: every changed or added triangle, and the one whose point waited
    changed = np.nonzero((tris2[:m] != tris).any(axis=1))[0]
    assert set(changed.tolist()) | set(range(m, len(tris2))) | {busy} <= set(again.tolist())


def test_split_nothing():
    uv, tris = _grid(2)
    tris2, ins_e, ins_c, again = split_locally(tris, len(uv), np.zeros((0, 2), np.int64),
                                               np.zeros(0, np.int64))
    assert np.array_equal(tris2, tris) and len(again) == 0
    assert len(ins_e) == 0 and len(ins_c) == 0
