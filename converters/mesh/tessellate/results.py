"""What the tessellator returns: one surface's mesh, a document's, a file's summary."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wfbridge.diagnostics import Report
from wfbridge.geometry import printable
from wfbridge.model import Document


@dataclass(eq=False)
class SurfaceMesh:
    """The triangulation of one surface.

    Attributes:
        uv: (n, 2) parameters of the vertices (global parameters of the surface).
        points: (n, 3) positions S(u, v).
        texcoords: (n, 3) texture coordinates (surf vt refs interpolated, else (u, v, 0)).
        normals: (n, 3) unit normals (surf vn refs interpolated, else true normals).
        triangles: (m, 3) int64 vertex indices, counter-clockwise in (u, v).
        technique: the stech used; ``ctech`` the ctech used for its curves.
        structured: True when the cparma grid path was used (exact counts).
        tags: {seam tag: vertex index} for vertices shared with other surfaces.
        boundary: list of (k, 2) polylines in (u, v) that were constraints
            (loops closed implicitly, special curves open, a loop across the seam of a
            closed surface as its open runs between crossings), kinds in
            ``boundary_kinds``.
        surface: the ``surf`` element; ``geometry`` its evaluable surface.
    """

    uv: np.ndarray
    points: np.ndarray
    texcoords: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    technique: tuple
    ctech: tuple
    structured: bool = False
    tags: dict = field(default_factory=dict)
    boundary: list = field(default_factory=list)
    boundary_kinds: list = field(default_factory=list)
    surface: Any = None
    geometry: Any = None

    @property
    def n_vertices(self) -> int:
        return len(self.uv)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def area(self) -> float:
        p = self.points[self.triangles]
        return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                          axis=1).sum())

    def copy(self) -> SurfaceMesh:
        """A copy whose arrays and tags can be changed without touching this one."""
        return SurfaceMesh(self.uv.copy(), self.points.copy(), self.texcoords.copy(),
                           self.normals.copy(), self.triangles.copy(), self.technique,
                           self.ctech, self.structured, dict(self.tags), self.boundary,
                           self.boundary_kinds, self.surface, self.geometry)


@dataclass(eq=False)
class Tessellation:
    """Everything :func:`tessellate_document` made.

    Attributes:
        document: the polygon document (v, vt, vn, f, l, p) with the source's state.
        surfaces: one :class:`SurfaceMesh` per tessellated ``surf`` (None for a failure),
            in ``doc.surfaces`` order, before seams were welded.
        curves: (params, points) per ``curv``.
        vertex_map: per surface, the index in ``document.v`` of each mesh vertex.
        report: diagnostics (MESH_* codes).
    """

    document: Document
    surfaces: list
    curves: list
    vertex_map: list
    report: Report


@dataclass
class TessellateSummary:
    """What :func:`tessellate_file` wrote; ``str()`` is a one-line summary."""

    output: str
    surfaces: int
    failed: int
    curves: int
    vertices: int
    triangles: int
    faces: int
    report: Report

    @property
    def ok(self) -> bool:
        return self.report.ok

    def __str__(self) -> str:
        left = f", {self.failed} left out" if self.failed else ""
        return (f"{printable(self.output)}: {self.surfaces} surface(s){left}, "
                f"{self.curves} curve(s), "
                f"{self.vertices} vertices, {self.faces} faces ({self.triangles} triangles "
                "from surfaces)")
