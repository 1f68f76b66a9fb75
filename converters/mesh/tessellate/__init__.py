"""Tessellation of OBJ 3.0 free-form geometry with the approximation techniques.

``ctech`` (curves, trim/hole/special curves) and ``stech`` (surfaces) follow
docs/reference.md section 6; see ``docs/mesh.md`` for the rules, the defaults and the
``[wfbridge]`` decisions. Evaluation is done by :mod:`wfbridge.freeform` only.

Public API::

    tessellate(doc, options=None, *, report=None, **fields) -> Document
    tessellate_document(doc, options=None, *, report=None, **fields) -> Tessellation
    tessellate_file(source, out_path, options=None, *, report=None, **fields)
        -> TessellateSummary
    tessellate_surface(surface, *, stech=None, ctech=None, ..., tol=, limits=) -> SurfaceMesh
    tessellate_curve(curve, *, ctech=None, ...) -> (params, points)
    parse_technique(text_or_tuple, kind) -> tuple
    TessellateOptions(stech=None, ctech=None, default_stech=None, default_ctech=None,
                      triangulate=False, merge=True, curves=True, tol=DEFAULT,
                      limits=DEFAULT_LIMITS)
    use_state(out_doc, state)            # emit the statements that make a state current

The modules, in the order a surface goes through them: ``techniques`` (parsing,
defaults, caps), ``sampling`` (curves), ``boundary`` (constraint polylines) and
``seamloops`` (loops across the seam of a closed surface), ``grids``
(cparma lines, quadtree, point in region), ``cdt`` (the triangulation), ``refine`` and
``surface`` (one ``surf``), ``seams`` (``con`` and merging groups), ``emit`` and
``document`` (the polygon document), ``files`` (read, tessellate, write by suffix).
"""

from __future__ import annotations

from .document import tessellate, tessellate_document
from .emit import add_triangles, use_state
from .files import tessellate_file
from .options import TessellateOptions
from .results import SurfaceMesh, TessellateSummary, Tessellation
from .sampling import tessellate_curve
from .surface import tessellate_surface
from .techniques import (
    DEFAULT_ANGLE,
    DEFAULT_RELATIVE_DISTANCE,
    MAX_CURVE_POINTS,
    MAX_QUADTREE_DEPTH,
    MAX_QUADTREE_LEAVES,
    MAX_REFINE_PASSES,
    MAX_SURFACE_POINTS,
    MAX_TECH_CURVE_POINTS,
    MAX_TECH_GRID_LINES,
    MIN_ANGLE,
    MIN_RELATIVE_CHORD,
    MIN_RELATIVE_SPACE,
    parse_technique,
)

EXTRA = "mesh"

__all__ = [
    "DEFAULT_ANGLE",
    "DEFAULT_RELATIVE_DISTANCE",
    "MAX_CURVE_POINTS",
    "MAX_QUADTREE_DEPTH",
    "MAX_QUADTREE_LEAVES",
    "MAX_REFINE_PASSES",
    "MAX_SURFACE_POINTS",
    "MAX_TECH_CURVE_POINTS",
    "MAX_TECH_GRID_LINES",
    "MIN_ANGLE",
    "MIN_RELATIVE_CHORD",
    "MIN_RELATIVE_SPACE",
    "SurfaceMesh",
    "TessellateOptions",
    "TessellateSummary",
    "add_triangles",
    "Tessellation",
    "parse_technique",
    "tessellate",
    "tessellate_curve",
    "tessellate_document",
    "tessellate_file",
    "tessellate_surface",
    "use_state",
]
