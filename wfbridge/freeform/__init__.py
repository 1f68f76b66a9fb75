"""Free-form mathematics of OBJ 3.0: the five curve and surface types and their exact
B-spline (NURBS) forms (docs/reference.md sections 4 and 5; see ``docs/freeform.md``).

Public API::

    Direction(cstype, degree, parm, bmat=None, step=None)
    check_direction(direction, n_points) -> list[(Code, message)]
    check_range(direction, lo, hi) -> list[(Code, message)]
    FreeformCurve(direction, points, weights, range)
    FreeformSurface(direction_u, direction_v, points, weights, range,
                    control_texcoords=None, control_normals=None)
    NurbsCurve, NurbsSurface (the exact B-spline forms, ``to_nurbs()``)

Modules, bottom to top (each imports only those before it, and ``diagnostics``,
``tolerance``, ``limits``): ``knots`` (merging, spans, insertion, restriction) <-
``basis`` (CSTYPES, the count rule, Direction) <- ``homogeneous`` (homogeneous
coordinates, gathering) <- ``nurbs`` <- ``convert`` (exact conversion) <- ``checks``
(section-4 rules) <- ``validate`` <- ``curve`` <- ``surface``. ``tensor`` (above
``homogeneous``) evaluates a surface fast at many points that share parameter values,
and gives the one-sided limits from below at segment breaks
(``basis.basis_from_below``) that the tessellator uses at jumps.

Only numpy and the standard library are imported.
"""

from __future__ import annotations

from .basis import CSTYPES, Direction, min_points, parm_for_points, points_for_parm
from .checks import check_direction, check_range
from .curve import FreeformCurve
from .knots import merge_knots
from .nurbs import NurbsCurve, NurbsSurface
from .surface import FreeformSurface

__all__ = [
    "CSTYPES",
    "Direction",
    "FreeformCurve",
    "FreeformSurface",
    "NurbsCurve",
    "NurbsSurface",
    "check_direction",
    "check_range",
    "merge_knots",
    "min_points",
    "parm_for_points",
    "points_for_parm",
]
