"""Closing holes without closing an open sheet (the ``close_holes`` step of the clean-up).

pymeshlab's ``meshing_close_holes`` closes every boundary loop of at most
``maxholesize`` edges, the outer boundary of an open component included: a square
sheet becomes a double-sided pillow of no volume. Here a boundary loop is a hole
only when it has at most ``max_hole_size`` edges *and* is shorter than the longest
boundary loop of its component (that one is the component's outer boundary and
stays open; a component whose loops are all equally long, a tube, keeps them all).
A component with one boundary loop only is a closed surface with one hole when the
loop is small: its filling covers at most ``Tolerance.hole_single_area`` of the
component's area (a sphere with a missing triangle is closed; an open box, a tray,
whose rim would cover a fifth of it, stays open).
Each hole is filled by :func:`wfbridge.geometry.triangulate_polygon` of the loop in
reverse order, so the new triangles run the loop's edges the other way, as a
consistently oriented surface must; ``closed_holes`` counts the loops filled.
"""

from __future__ import annotations

import numpy as np

from wfbridge.geometry import numpy_quiet, triangulate_polygon
from wfbridge.tolerance import DEFAULT, Tolerance

from .manifold import boundary_loops, face_components

__all__ = ["close_holes", "hole_fill"]


@numpy_quiet
def hole_fill(vertices: np.ndarray, triangles: np.ndarray, max_hole_size: int,
              tol: Tolerance = DEFAULT) -> tuple[np.ndarray, dict]:
    """The triangles (k, 3) that close the holes of a mesh, and what was decided.

    Returns:
        (new triangles, details): ``closed_holes`` (loops filled), ``new_faces``,
        ``kept_open`` (loops left open: outer boundaries and loops too large).
    """
    v = np.asarray(vertices, dtype=np.float64)[:, :3]
    loops, comp = boundary_loops(triangles, components=False)
    sizes = np.array([len(lp) for lp in loops], dtype=np.int64)
    if not np.any((sizes <= max_hole_size) & (sizes >= 3)):
        # none small enough: nothing to do
        return np.zeros((0, 3), dtype=np.int64), {"closed_holes": 0, "new_faces": 0,
                                                  "kept_open": len(loops)}
    loops, comp = boundary_loops(triangles)
    single = _single_holes(v, np.asarray(triangles, dtype=np.int64).reshape(-1, 3),
                           loops, comp, tol)
    perim = np.array([float(np.linalg.norm(v[lp] - v[np.roll(lp, -1)], axis=1).sum())
                      for lp in loops])
    longest: dict[int, float] = {}
    for c, p in zip(comp.tolist(), perim.tolist(), strict=True):
        longest[c] = max(longest.get(c, 0.0), p)
    new: list[np.ndarray] = []
    closed = 0
    for k, lp in enumerate(loops):
        outer = perim[k] >= longest[int(comp[k])] * (1.0 - tol.hole_outer)
        if (outer and k not in single) or sizes[k] > max_hole_size or sizes[k] < 3:
            continue
        new.append(single[k] if k in single else _fill(v, lp, tol))
        closed += 1
    tris = np.concatenate(new) if new else np.zeros((0, 3), dtype=np.int64)
    return tris.astype(np.int64), {"closed_holes": closed, "new_faces": int(len(tris)),
                                   "kept_open": len(loops) - closed}


def _fill(v: np.ndarray, loop: np.ndarray, tol: Tolerance) -> np.ndarray:
    """The triangles closing one loop, run against the loop's own edges."""
    ring = loop[::-1]
    return ring[triangulate_polygon(v[ring], tol)]


def _area(v: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """The area of each triangle."""
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _single_holes(v: np.ndarray, tri: np.ndarray, loops: list[np.ndarray],
                  comp: np.ndarray, tol: Tolerance) -> dict[int, np.ndarray]:
    """The fillings of the loops that are the only loop of their component and small
    against it (see the module), by loop index."""
    counts: dict[int, int] = {}
    for c in comp.tolist():
        counts[c] = counts.get(c, 0) + 1
    alone = [k for k, c in enumerate(comp.tolist()) if counts[c] == 1 and len(loops[k]) >= 3]
    if not alone:
        return {}
    labels = face_components(tri)
    area = np.bincount(labels, weights=_area(v, tri), minlength=len(tri))
    out: dict[int, np.ndarray] = {}
    for k in alone:
        fill = _fill(v, loops[k], tol)
        if float(_area(v, fill).sum()) <= tol.hole_single_area * float(area[int(comp[k])]):
            out[k] = fill
    return out


def close_holes(pm, ms, info, max_hole_size: int, tol: Tolerance = DEFAULT) -> dict:
    """Close the holes of the MeshSet's current mesh (see the module); the mesh is
    rebuilt with the new faces (face quality 0: they take a neighbour's OBJ state) and
    the per-vertex normals, colours and per-wedge texture coordinates it carries."""
    m = ms.current_mesh()
    v = np.asarray(m.vertex_matrix(), dtype=np.float64)
    f = np.asarray(m.face_matrix(), dtype=np.int64)
    add, details = hole_fill(v, f, max_hole_size, tol)
    if len(add) == 0:
        return details
    kw: dict = {}
    if m.has_face_scalar():
        q = np.asarray(m.face_scalar_array(), dtype=np.float64)
        kw["f_scalar_array"] = np.concatenate([q, np.zeros(len(add))])
    if getattr(info, "has_normals", False):
        kw["v_normals_matrix"] = np.asarray(m.vertex_normal_matrix(), dtype=np.float64)
    if getattr(info, "has_colors", False) and m.has_vertex_color():
        kw["v_color_matrix"] = np.asarray(m.vertex_color_matrix(), dtype=np.float64)
    if getattr(info, "has_texcoords", False) and m.has_wedge_tex_coord():
        w = np.asarray(m.wedge_tex_coord_matrix(), dtype=np.float64).reshape(-1, 2)
        kw["w_tex_coords_matrix"] = np.concatenate([w, np.zeros((3 * len(add), 2))])
    mesh = pm.Mesh(vertex_matrix=np.ascontiguousarray(v),
                   face_matrix=np.ascontiguousarray(np.concatenate([f, add]), dtype=np.int32),
                   **kw)
    ms.clear()
    ms.add_mesh(mesh)
    return details
