"""One tolerance object for the whole project (trimesh's ``ToleranceMesh``).

Every numeric tolerance wfbridge uses is a named field of :class:`Tolerance`; code
outside this module takes a ``tol: Tolerance`` argument (default :data:`DEFAULT`)
instead of writing literals, so a caller's tolerance reaches every layer. Budgets
and hard bounds (counts, bytes, depths) are in :mod:`wfbridge.limits`.
docs/architecture.md lists where each is used.
"""

from __future__ import annotations

from dataclasses import dataclass

# The hard bounds live in wfbridge.limits; these names stay for existing imports.
from .limits import MAX_CALL_DEPTH, MAX_DEGREE, MAX_STATEMENT_ARGS


@dataclass(frozen=True)
class Tolerance:
    """Every tolerance wfbridge uses, in one place.

    Attributes:
        knot: two knots closer than ``knot * max(1, max |knot|)`` are one knot of
            higher multiplicity.
        closure: trim loop pieces must join within ``closure * size`` where
            size is the diagonal of the surface's parameter range.
        confusion: OCCT confusion (model units), used for edges and vertices.
        merge: default merge resolution for sewing when no ``mg`` gives one.
        convexity: relative turn (cross product over the largest one) below which a
            polygon corner still counts as convex.
        import_approx: 3D tolerance (model units) of ``GeomConvert_ApproxSurface`` when
            the CAD import approximates a surface with no exact NURBS form (only with
            ``approximate=True`` and no ``tolerance`` given).
    """

    # -- core: reader, audit
    closure: float = 1e-6
    convexity: float = 1e-15

    # -- freeform mathematics (wfbridge.freeform)
    knot: float = 1e-10

    # -- B-rep (converters.brep, converters.step)
    confusion: float = 1e-7
    merge: float = 1e-6

    # -- mesh (converters.tessellate, converters.meshlab, converters.manifold)

    # -- CAD import (converters.cadimport)
    import_approx: float = 1e-6


DEFAULT = Tolerance()

__all__ = ["DEFAULT", "MAX_CALL_DEPTH", "MAX_DEGREE", "MAX_STATEMENT_ARGS", "Tolerance"]
