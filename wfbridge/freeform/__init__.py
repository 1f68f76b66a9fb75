"""Free-form mathematics of OBJ 3.0: the five curve and surface types and their exact
B-spline (NURBS) forms (docs/reference.md sections 4 and 5; see ``docs/freeform.md``).

Public API::

    Direction(cstype, degree, parm, bmat=None, step=None)
    check_direction(direction, n_points) -> list[(Code, message)]
    check_range(direction, lo, hi) -> list[(Code, message)]
    FreeformCurve(direction, points, weights, range)
    FreeformSurface(direction_u, direction_v, points, weights, range,
                    texcoords=None, normals=None)

Only numpy and the standard library are imported.
"""

from __future__ import annotations

from .basis import CSTYPES, Direction
from .checks import check_direction, check_range
from .curve import FreeformCurve
from .surface import FreeformSurface

__all__ = [
    "CSTYPES",
    "Direction",
    "FreeformCurve",
    "FreeformSurface",
    "check_direction",
    "check_range",
]
