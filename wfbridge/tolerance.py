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
        brep_parameter: relative slack on curve and surface parameters (a range end,
            a trim piece end, a split point or a ``con`` range within
            ``brep_parameter * max(1, |bounds|)`` of the bounds counts as inside).
        brep_parameter_exact: relative distance below which a trim piece spans its
            whole curv2 (the curve is used as it is, not restricted).
        brep_loop_area: a trim loop whose (u, v) area is below ``brep_loop_area *
            diagonal**2`` of the surface range encloses nothing.
        brep_curve3d: 3D edge curves are computed from p-curves within
            ``max(confusion, brep_curve3d * surface size)``.
        brep_polygon_area: a polygon whose Newell area is below ``brep_polygon_area *
            size**2`` has no area.
        brep_tiny: the floor of lengths and areas divided by (and a Newell normal at
            most this long has no direction).
        convexity: relative turn (cross product over the largest one) below which a
            polygon corner still counts as convex.
    """

    # -- core: reader, audit
    closure: float = 1e-6
    convexity: float = 1e-15

    # -- freeform mathematics (wfbridge.freeform)
    knot: float = 1e-10

    # -- B-rep (converters.brep, converters.step)
    confusion: float = 1e-7
    merge: float = 1e-6
    brep_parameter: float = 1e-9
    brep_parameter_exact: float = 1e-12
    brep_loop_area: float = 1e-12
    brep_curve3d: float = 1e-9
    brep_polygon_area: float = 1e-14
    brep_tiny: float = 1e-300

    # -- mesh (converters.tessellate, converters.meshlab, converters.manifold)


DEFAULT = Tolerance()

__all__ = ["DEFAULT", "MAX_CALL_DEPTH", "MAX_DEGREE", "MAX_STATEMENT_ARGS", "Tolerance"]
