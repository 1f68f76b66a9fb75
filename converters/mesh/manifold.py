"""Manifold inspection with manifold3d: manifold or not, genus, volume.

Public API::

    inspect(mesh) -> ManifoldInfo          # check / ManifoldReport: the old names
    triangles_of(doc) -> (vertices (n, 3), triangles (m, 3))
    edge_topology(triangles) -> (boundary edges, non-manifold edges, components)

``mesh`` is a polygon :class:`wfbridge.Document`, a ``(vertices, triangles)`` pair, or
a pymeshlab ``Mesh``. This module sits below the tessellator: a document with free-form
surfaces is tessellated first (``wfbridge.converters.mesh.tessellate.tessellate``, as
``meshlab.clean`` does), else it is refused with MESH_TESSELLATION_FAILED.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass

import numpy as np

from wfbridge.atomic import atomic_open
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error, require
from wfbridge.geometry import component_labels, numpy_quiet, triangulate_polygon
from wfbridge.tolerance import DEFAULT, Tolerance

__all__ = ["ManifoldInfo", "ManifoldReport", "boundary_loops", "check", "edge_topology",
           "face_components", "inspect", "triangles_of", "why_not"]

EXTRA = "mesh"


@dataclass
class ManifoldInfo:
    """What manifold3d and a plain edge count say about a triangle mesh.

    Attributes:
        manifold: manifold3d accepts the mesh as a closed 2-manifold (a solid).
        status: manifold3d's status name (``NoError``, ``NotManifold`` ...).
        genus: manifold3d's genus (None when not manifold).
        volume, surface_area: of the solid (None when not manifold).
        vertices, triangles: counts of the checked mesh.
        boundary_edges: edges used by one triangle (holes).
        nonmanifold_edges: edges used by more than two triangles.
        components: edge-connected components of the triangles.
    """

    manifold: bool
    status: str
    genus: int | None
    volume: float | None
    surface_area: float | None
    vertices: int
    triangles: int
    boundary_edges: int
    nonmanifold_edges: int
    components: int

    def as_dict(self) -> dict:
        return asdict(self)

    def write_json(self, path: str | os.PathLike) -> None:
        """Write :meth:`as_dict` as JSON, all or nothing (:func:`wfbridge.atomic.atomic_open`).

        Raises:
            ObjFileError: the folder is missing or the target is a folder (FILE_UNWRITABLE).
            OSError: the disk is full (the target is untouched).
        """
        with atomic_open(path, "w", encoding="utf-8") as fh:
            json.dump(self.as_dict(), fh, indent=1)
            fh.write("\n")


#: The old name of :class:`ManifoldInfo`.
ManifoldReport = ManifoldInfo


@numpy_quiet
def triangles_of(doc, tol: Tolerance = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of a polygon document's faces (polygons split
    by :func:`wfbridge.geometry.triangulate_polygon`).

    Raises:
        ConversionError: the document has free-form surfaces; tessellate it first
            (MESH_TESSELLATION_FAILED).
    """
    if doc.surfaces:
        raise make_error(Code.MESH_TESSELLATION_FAILED,
                         "the document has free-form surfaces: tessellate it first "
                         "(wfbridge.converters.mesh.tessellate.tessellate)",
                         Location(getattr(doc, "path", None) or "<document>"),
                         cls=ConversionError)
    v = np.asarray(doc.v[:, :3], dtype=np.float64)
    faces = doc.faces
    sizes = faces.sizes
    tris = []
    if len(faces) and np.all(sizes == 3):
        return v, faces.corners[:, 0].reshape(-1, 3).astype(np.int64)
    for f in faces:
        idx = f[:, 0]
        if len(idx) == 3:
            tris.append(idx[None, :])
        else:
            tris.append(idx[triangulate_polygon(v[idx], tol)])
    t = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    return v, t.astype(np.int64)


def edge_topology(triangles: np.ndarray) -> tuple[int, int, int]:
    """(boundary edges, non-manifold edges, edge-connected components)."""
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return 0, 0, 0
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    lo, hi = e.min(axis=1), e.max(axis=1)
    key = lo * (int(hi.max()) + 1) + hi          # one int64 per undirected edge
    order = np.argsort(key, kind="stable")
    sk = key[order]
    start = np.concatenate([[True], sk[1:] != sk[:-1]])
    cnt = np.diff(np.append(np.nonzero(start)[0], len(sk)))
    labels = _labels(len(tri), order, start)
    comps = int(np.count_nonzero(labels == np.arange(len(tri))))
    return int((cnt == 1).sum()), int((cnt > 2).sum()), comps


def face_components(triangles: np.ndarray) -> np.ndarray:
    """The edge-connected component of each triangle, labelled by its smallest
    triangle index (the labels of :func:`boundary_loops`)."""
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return np.zeros(0, dtype=np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    lo, hi = e.min(axis=1), e.max(axis=1)
    key = lo * (int(hi.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    return _labels(len(tri), order, np.concatenate([[True], sk[1:] != sk[:-1]]))


def _labels(n: int, order: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Components over triangles sharing an edge, from the edges sorted by key
    (``order``) and the first edge of each key (``start``)."""
    face = np.tile(np.arange(n), 3)[order]
    same = ~start[1:]
    return component_labels(n, face[:-1][same], face[1:][same])


@numpy_quiet
def inspect(mesh, *, report: Report | None = None, location: Location | None = None
            ) -> ManifoldInfo:
    """Ask manifold3d whether a triangle mesh is a closed manifold, with genus and volume.

    Args:
        mesh: a Document, a (vertices, triangles) pair or a pymeshlab Mesh.
        report: a not-manifold result is added as a MESH_NOT_MANIFOLD warning.
        location: where that warning points (the mesh's file); default the document's path.

    Raises:
        MissingExtraError: manifold3d is not installed.
        ConversionError: a document with free-form surfaces (see :func:`triangles_of`).
    """
    m3 = require("manifold3d", EXTRA)
    if isinstance(mesh, tuple):
        v, t = mesh
    elif hasattr(mesh, "vertex_matrix"):
        v, t = mesh.vertex_matrix(), mesh.face_matrix()
    else:
        v, t = triangles_of(mesh)
    v = np.ascontiguousarray(np.asarray(v, dtype=np.float64)[:, :3])
    t = np.ascontiguousarray(np.asarray(t, dtype=np.int64).reshape(-1, 3))
    boundary, nonmanifold, comps = edge_topology(t)
    used = np.unique(t) if len(t) else np.zeros(0, dtype=np.int64)
    status = "Empty"
    genus = volume = area = None
    ok = False
    if len(t) and (boundary or nonmanifold):
        status = "NotManifold"          # open or branching: no solid, manifold3d not asked
    elif len(t):
        # manifold3d wants only referenced vertices
        remap = np.full(len(v), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        mesh_cls = getattr(m3, "Mesh64", None)
        if mesh_cls is not None:
            mm = mesh_cls(vert_properties=np.ascontiguousarray(v[used], dtype=np.float64),
                          tri_verts=np.ascontiguousarray(remap[t], dtype=np.uint64))
        else:  # pragma: no cover - older manifold3d
            mm = m3.Mesh(vert_properties=np.ascontiguousarray(v[used], dtype=np.float32),
                         tri_verts=np.ascontiguousarray(remap[t], dtype=np.uint32))
        solid = m3.Manifold(mm)
        st = solid.status()
        status = getattr(st, "name", str(st)).split(".")[-1]
        ok = status == "NoError" and not solid.is_empty()
        if ok:
            genus = int(solid.genus())
            volume = float(solid.volume())
            area = float(solid.surface_area())
    out = ManifoldInfo(ok, status, genus, volume, area, int(len(used)), int(len(t)),
                         boundary, nonmanifold, comps)
    if report is not None and not ok:
        if location is None:
            location = Location(getattr(mesh, "path", None) or "<mesh>")
        report.warning(Code.MESH_NOT_MANIFOLD, f"not a closed manifold: {why_not(out)}",
                       location)
    return out


def why_not(info: ManifoldInfo) -> str:
    """Why a mesh is not a closed manifold, in words that agree with its counts."""
    if info.triangles == 0:
        return "no triangles"
    if info.boundary_edges or info.nonmanifold_edges:
        return (f"{info.boundary_edges} boundary edge(s), {info.nonmanifold_edges} "
                f"non-manifold edge(s)")
    if info.status == "NoError":
        return ("every edge joins two triangles, but they enclose no volume (a flat or "
                "double-sided sheet)")
    return (f"every edge joins two triangles, but manifold3d refuses it ({info.status}: "
            "inconsistent orientation or a pinched vertex)")


#: The old name of :func:`inspect`.
check = inspect


def boundary_loops(triangles: np.ndarray, components: bool = True
                   ) -> tuple[list[np.ndarray], np.ndarray]:
    """The boundary loops of a triangle mesh and the edge-connected component of each.

    Returns:
        (loops, component per loop): each loop the vertex indices in the order of its
        boundary edges as their triangles run them (a hole is filled by the reverse
        order); components are labelled by their smallest triangle index (all 0 when
        ``components`` is False: not computed).
    """
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        return [], np.zeros(0, dtype=np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    lo, hi = e.min(axis=1), e.max(axis=1)
    key = lo * (int(hi.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    sk = key[order]
    start = np.concatenate([[True], sk[1:] != sk[:-1]])
    group = np.cumsum(start) - 1
    cnt = np.diff(np.append(np.nonzero(start)[0], len(sk)))
    single = np.zeros(len(e), dtype=bool)
    single[order] = cnt[group] == 1
    bnd = np.nonzero(single)[0]
    if len(bnd) == 0:
        return [], np.zeros(0, dtype=np.int64)
    loops = _walk(e, bnd)
    if not components:
        return [lp for lp, _ in loops], np.zeros(len(loops), dtype=np.int64)
    n = len(tri)
    face = np.tile(np.arange(n), 3)
    labels = _labels(n, order, start)
    return [lp for lp, _ in loops], np.array([labels[face[k]] for _, k in loops],
                                             dtype=np.int64)


def _walk(e: np.ndarray, bnd: np.ndarray) -> list[tuple[np.ndarray, int]]:
    """Chain the boundary half-edges ``e[bnd]`` into loops: (vertices, first edge)."""
    starts = e[bnd, 0]
    by_start = np.argsort(starts, kind="stable")
    sorted_starts = starts[by_start]
    used = np.zeros(len(bnd), dtype=bool)
    out: list[tuple[np.ndarray, int]] = []
    for k0 in range(len(bnd)):
        if used[k0]:
            continue
        loop = []
        k = k0
        while not used[k]:
            used[k] = True
            a, b = e[bnd[k]]
            loop.append(int(a))
            i = int(np.searchsorted(sorted_starts, b))
            nxt = -1
            while i < len(sorted_starts) and sorted_starts[i] == b:
                if not used[by_start[i]]:
                    nxt = int(by_start[i])
                    break
                i += 1
            if nxt < 0:
                break
            k = nxt
        out.append((np.asarray(loop, dtype=np.int64), int(bnd[k0])))
    return out
