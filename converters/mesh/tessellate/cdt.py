"""Constrained Delaunay triangulation in the plane: the only user of ``pythoncdt``
(the bindings of artem-ogre/CDT, MPL-2.0)."""

from __future__ import annotations

import numpy as np

from wfbridge.diagnostics import NOWHERE, Code, ConversionError, Location, make_error, require
from wfbridge.tolerance import DEFAULT, Tolerance

EXTRA = "mesh"


def _fewer_than_three(what: str, location: Location) -> ConversionError:
    err = make_error(Code.MESH_TESSELLATION_FAILED, f"fewer than three {what} to triangulate",
                     location, cls=ConversionError)
    assert isinstance(err, ConversionError)
    return err


def _unique_positions(pts: np.ndarray):
    """(inserted points, inserted -> input index, input -> inserted or None): CDT refuses
    duplicated points, so each position is inserted once (the first seen)."""
    n = len(pts)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    srt = pts[order]
    dup = np.zeros(n, dtype=bool)
    dup[1:] = (srt[1:] == srt[:-1]).all(axis=1)
    if not dup.any():
        return pts, np.arange(n, dtype=np.int64), None
    grp = np.cumsum(~dup) - 1                    # position group, in sorted order
    first = np.full(int(grp[-1]) + 1, n, dtype=np.int64)
    np.minimum.at(first, grp, order)
    go = np.argsort(first)
    rep = first[go]                              # inserted vertex -> input index
    rank = np.empty(len(go), dtype=np.int64)
    rank[go] = np.arange(len(go))
    to_ins = np.empty(n, dtype=np.int64)
    to_ins[order] = rank[grp]                    # input index -> inserted vertex
    return np.ascontiguousarray(pts[rep]), rep, to_ins


def _triangulation(ins: np.ndarray, segs: np.ndarray, tol: Tolerance):
    """The CDT triangulation object, constraint edges tried with each of ``tol.cdt_edge``."""
    cdt = require("pythoncdt", EXTRA)
    segs_c = np.ascontiguousarray(segs, dtype=np.uintc)
    tries = tol.cdt_edge
    for k, edge_tol in enumerate(tries):
        t = cdt.Triangulation(cdt.VertexInsertionOrder.AUTO,
                              cdt.IntersectingConstraintEdges.TRY_RESOLVE, edge_tol)
        t.insert_vertices(ins)
        if not len(segs):
            t.erase_super_triangle()
            return t
        try:
            t.insert_edges(segs_c)
        except RuntimeError:
            # e.g. "computed split vertex is invalid": crossing constraints where one
            # of them runs exactly through a vertex; a vertex within a rounding error
            # of the edge counts as on it in the next try
            if k == len(tries) - 1:
                raise
            continue
        t.erase_outer_triangles()
        return t
    raise RuntimeError("no constraint-edge tolerance to try")  # pragma: no cover


def cdt(vertices: np.ndarray, segments: np.ndarray, *, tol: Tolerance = DEFAULT,
        location: Location = NOWHERE):
    """Constrained Delaunay triangulation in the plane (``pythoncdt``, artem-ogre/CDT).

    Args:
        vertices: (n, 2) points; exact duplicates are allowed (they are inserted once,
            and the first of them is the one the triangles use).
        segments: (k, 2) indices into ``vertices``: constraint edges. Edges that cross
            are split at their intersection (a new vertex), an edge through a vertex
            is split there.
        tol: ``tol.cdt_edge`` are the tries of CDT's distance to a constraint edge.
        location: where an error points.

    Returns:
        (points, triangles, constraint edges): ``points`` are the n input points
        followed by the intersection points CDT added; ``triangles`` (counter-clockwise)
        and the constraint edges (split as in the mesh) index into it. With segments,
        the triangles outside the outermost constraints are left out (the triangulation
        of the convex hull eaten from outside up to the first constraint); without, the
        triangulation of the convex hull is returned.

    Raises:
        ConversionError: fewer than three distinct points (MESH_TESSELLATION_FAILED).
        RuntimeError: CDT itself failed.
    """
    pts = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64).reshape(-1, 2))
    n = len(pts)
    if n < 3:
        raise _fewer_than_three("points", location)
    ins, rep, to_ins = _unique_positions(pts)
    if len(ins) < 3:
        raise _fewer_than_three("distinct points", location)
    segs = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
    if len(segs):
        if to_ins is not None:
            segs = to_ins[segs]
        segs = segs[segs[:, 0] != segs[:, 1]]
    t = _triangulation(ins, segs, tol)
    va = t.vertices_array(copy=False)
    out_v = np.stack([va["x"], va["y"]], axis=1)
    m = len(ins)
    # inserted vertex -> output index (input points first, then the added ones)
    remap = np.concatenate([rep, n + np.arange(len(out_v) - m, dtype=np.int64)])
    tris = remap[np.asarray(t.triangles_array(copy=False)["vertices"], dtype=np.int64)
                 .reshape(-1, 3)]
    fixed = np.zeros((0, 2), dtype=np.int64)
    if len(segs) and len(tris):
        fixed = _kept_constraints(t, segs, remap, tris, n + len(out_v) - m)
    return np.concatenate([pts, out_v[m:]]), tris, fixed


def _kept_constraints(t, segs: np.ndarray, remap: np.ndarray, tris: np.ndarray,
                      nv: int) -> np.ndarray:
    """The constraint edges: the input segments that are still whole, and the pieces of
    those CDT split (at a vertex on them or a crossing), as far as they are edges of the
    triangles kept (CDT also keeps those of erased triangles)."""
    cand_parts = [segs]
    pieces = [(e.v1, e.v2) for e, _ in t.piece_to_originals_iter()]
    if pieces:
        cand_parts.append(np.asarray(pieces, dtype=np.int64))
    cand = remap[np.concatenate(cand_parts)]
    ck = edge_keys(cand, nv)
    tk = np.sort(edge_keys(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]],
                                           tris[:, [2, 0]]]), nv))
    pos = np.minimum(np.searchsorted(tk, ck), len(tk) - 1)
    keep = np.nonzero(tk[pos] == ck)[0]
    _, first_k = np.unique(ck[keep], return_index=True)
    return cand[keep[np.sort(first_k)]]


def unique_sorted(a: np.ndarray) -> np.ndarray:
    """``np.unique(a)`` of a 1-D array by one sort (numpy 2's hash-based ``np.unique`` of
    integers is many times slower than sorting them)."""
    s = np.sort(np.asarray(a).ravel())
    if len(s) == 0:
        return s
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def unique_inverse(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(a, return_inverse=True)`` of a 1-D array by one stable argsort."""
    a = np.asarray(a).ravel()
    order = np.argsort(a, kind="stable")
    s = a[order]
    if len(s) == 0:
        return s, np.zeros(0, dtype=np.int64)
    new = np.empty(len(s), dtype=bool)
    new[0] = True
    np.not_equal(s[1:], s[:-1], out=new[1:])
    inv = np.empty(len(a), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return s[new], inv


def edges(tris: np.ndarray) -> np.ndarray:
    """The unique undirected edges (sorted pairs) of triangles."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    if len(e) == 0:
        return e.reshape(0, 2)
    e.sort(axis=1)
    n = np.int64(e.max()) + 1
    k = unique_sorted(e[:, 0] * n + e[:, 1])
    return np.stack([k // n, k % n], axis=1)


def edge_keys(e: np.ndarray, n: int) -> np.ndarray:
    """One integer per undirected edge of vertices below ``n``."""
    e = np.sort(e, axis=1)
    return e[:, 0] * np.int64(n + 1) + e[:, 1]


def dedupe_points(uv: np.ndarray, scale: float, tol: Tolerance = DEFAULT):
    """Merge points closer than ``tol.point_merge * scale``; returns (unique points,
    inverse), in first-seen order."""
    if len(uv) == 0:
        return uv, np.zeros(0, dtype=np.int64)
    q = np.round(uv / (tol.point_merge * scale)).astype(np.int64)
    _, first, inv = np.unique(q, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)            # keep first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return uv[first[order]], rank[inv.ravel()]
