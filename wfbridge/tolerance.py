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
            size is the diagonal of the surface's parameter range; the two sides of a
            ``con`` must meet within ``closure * size`` (size: their extent), or the
            merge resolution when that is larger.
        parameter: a parameter may lie ``parameter * max(1, span)`` outside a curve's
            range (trim pieces, ``con``) before it counts as outside.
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
        segment_join: two neighbouring segments of a converted free-form direction share
            one pole when their homogeneous end coefficients agree within
            ``segment_join * max(1, max |coefficient|)``.
        structural_join: a basis joins its segments for any data (bezier, cardinal, the
            Bezier or B-spline ``bmat``) when the two end rows of its Bezier matrix agree
            within ``structural_join * max(1, max |entry|)``.
        default_chord: the ``curv`` maxdist of the default technique, relative to the
            diagonal of the element's control-point bounding box.
        default_angle: the ``curv`` maxangle (degrees) of the default technique.
        sample_merge: curve-sample parameters closer than ``sample_merge * max(1, |end|)``
            are one sample; grid points that near the range border are on it.
        tangent_step: finite-difference step, relative to the piece, for the tangents
            just inside the ends of a curve piece.
        min_split: a curve piece or quadtree cell no wider than ``min_split * max(1,
            span)`` is not split further.
        length_slack: relative slack of the ``cparmb`` parameter-length test.
        loop_close: a sampled loop whose last point is within ``loop_close`` times the
            loop's extent of its first is closed.
        range_slack: a loop point is outside the surface's range only beyond
            ``range_slack * max(1, range width)``.
        seam_reach: a ``con`` seam point belongs to a boundary segment within a quarter of
            the segment's length plus ``seam_reach`` (parameter units).
        seam_snap: a seam point within ``seam_snap`` times the segment's length of a
            boundary point replaces that point.
        snap_floor: the smallest snap distance of seam points and stitched vertices.
        cdt_edge: CDT's ``min_dist_to_constraint_edge`` (relative to the edge) for each
            try of a constrained triangulation, exact first.
        point_merge: parameter points closer than ``point_merge`` times the range size are
            one vertex of the triangulation.
        grid_gap: interior grid points closer to a constraint than ``grid_gap`` times their
            cell size are left out.
        con_merge: seam parameters of one ``con`` closer than ``con_merge`` times its range
            are one.
        seam: surfaces joined by ``con`` are welded within ``seam`` times the larger
            bounding-box diagonal.
        stitch_snap: a boundary vertex within ``stitch_snap`` times the edge's length of an
            edge end is welded to that end instead of splitting the edge.
        clean_merge: the default ``merge_close_vertices`` distance of the clean-up,
            relative to the bounding-box diagonal.
        render_deflection: linear deflection of the meshes pictures are made from
            (CAD files meshed by BRepMesh), relative to the shape's diagonal.
        render_angle: their angular deflection, in radians.
        picture_span: a trim diagram's domain is at least ``picture_span * max(1, |bound|)``
            wide in each direction.
        picture_scale: a picture's view is at least ``picture_scale`` times the diagonal.
        import_approx: 3D tolerance (model units) of ``GeomConvert_ApproxSurface`` when
            the CAD import approximates a surface with no exact NURBS form (only with
            ``approximate=True`` and no ``tolerance`` given).
        import_growth: an edge tolerance grown by more than this relative amount in the
            NURBS conversion is reported (IMPORT_PCURVE_COMPUTED).
        import_bounds: a face's (u, v) bounds cross a periodic surface's ends when they
            pass them by more than ``import_bounds * max(1, |bound|)``.
        brep_iges_resolution: the resolution of an IGES file is at least
            ``brep_iges_resolution * max(1, model size)`` (and at least the greatest edge
            or vertex tolerance).
        brep_weight_ratio: a rational p-curve or edge curve whose end weights differ by
            more than this (relative) is re-parametrised to end weights 1 (exact Moebius).
        brep_corner: a C0 knot of a trim p-curve or a ``curv`` is a corner (an edge ends
            there) when 1 - cos of the angle between its one-sided tangents exceeds this.
        hole_outer: a boundary loop whose length is within ``hole_outer`` (relative) of
            the longest loop of its component is an outer boundary: ``close_holes``
            leaves it open.
        hole_single_area: the one boundary loop of a component is a hole (closed by
            ``close_holes``) when its filling covers at most this fraction of the
            component's area; else it is the rim of an open sheet and stays open.
        brep_root_lead: the exact 3D trim curves (``converters.brep.compose``): a
            knot-line crossing polynomial whose leading coefficient is below this (its
            coefficients scaled to at most 1) has a lower degree.
        brep_root_imag: a crossing root whose imaginary part is below this (relative)
            counts as real (a split too many is harmless, a crossing missed is not).
        mesh_jump: the one-sided limits of a taylor or bmatrix curve or surface at a
            segment break are different points (a jump: each piece of the tessellation
            ends at its own limit) when they are farther apart than ``mesh_jump`` times
            the diagonal of the control points' bounding box.
    """

    # -- core: reader, audit
    closure: float = 1e-6
    convexity: float = 1e-15
    parameter: float = 1e-12

    # -- freeform mathematics (wfbridge.freeform)
    knot: float = 1e-10
    segment_join: float = 1e-12
    structural_join: float = 1e-13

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
    default_chord: float = 1e-3
    default_angle: float = 10.0
    sample_merge: float = 1e-12
    tangent_step: float = 1e-7
    min_split: float = 1e-9
    length_slack: float = 1e-9
    loop_close: float = 1e-6
    range_slack: float = 1e-9
    seam_reach: float = 1e-9
    seam_snap: float = 1e-3
    snap_floor: float = 1e-12
    cdt_edge: tuple[float, ...] = (0.0, 1e-14, 1e-12)
    point_merge: float = 1e-11
    grid_gap: float = 0.3
    con_merge: float = 1e-9
    seam: float = 1e-6
    stitch_snap: float = 0.05
    clean_merge: float = 1e-6

    # -- pictures (converters.render, converters.domain, converters.htmlreport)
    render_deflection: float = 1e-3
    render_angle: float = 0.5
    picture_span: float = 1e-12
    picture_scale: float = 1e-9

    # -- CAD import (converters.cadimport)
    import_approx: float = 1e-6
    import_growth: float = 1e-9
    import_bounds: float = 1e-12
    # -- B-rep exchange, issue 11 (converters.brep, converters.step)
    brep_iges_resolution: float = 1e-7
    brep_weight_ratio: float = 1e-12
    brep_corner: float = 1e-9
    # -- mesh: clean-up holes (converters.holes, issue 10)
    hole_outer: float = 1e-9
    hole_single_area: float = 0.05
    # -- B-rep build speed, issue 13 (converters.brep.compose)
    brep_root_lead: float = 1e-13
    brep_root_imag: float = 1e-6
    # -- mesh: adaptive tessellation and jumps (converters.tessellate, issues 11 and 13)
    mesh_jump: float = 1e-12


DEFAULT = Tolerance()

# Rounding bounds of exact shortcuts (not tolerances: the shortcuts give the results of
# the full computation only with these, so they are not options). A float sum, hypot or
# sqrt of a dot product is within a few ulps (1e-15 relative) of its exact value;
# squares of magnitudes within SQUARE_RANGE neither overflow nor fall below the normal
# range (the "clearly within eps" test, wfbridge.geometry.clearly_within).
ROUNDING_MARGIN = 1e-14
SQUARE_RANGE = (1e-140, 1e150)

__all__ = ["DEFAULT", "MAX_CALL_DEPTH", "MAX_DEGREE", "MAX_STATEMENT_ARGS", "ROUNDING_MARGIN",
           "SQUARE_RANGE", "Tolerance"]
