"""Budgets and hard bounds for data from strangers, in one object.

Every count, size, depth and byte bound wfbridge enforces is a field of
:class:`Limits`. Functions that do bounded work take ``limits: Limits``
(default :data:`DEFAULT_LIMITS`); a caller raises a bound with
``dataclasses.replace(DEFAULT_LIMITS, max_calls=...)``. The diagnostic that a
bound produces names the field, so a user knows what to raise. The table is in
docs/format.md ("Limits").
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Every budget and hard bound, named.

    Attributes:
        max_degree: the highest degree of a free-form direction (code 308 above it).
        max_call_depth: how deep ``call`` may nest.
        max_calls: how many files one read may ``call`` in all.
        max_call_bytes: how many bytes (after ``$n`` substitution) a read may take in
            through ``call``.
        max_statement_args: the most arguments one statement may have.
        max_mtl_bytes: the largest ``.mtl`` file read.
        brep_piece_samples: the fewest (u, v) samples of a trim piece (loop checks and
            vertices; more for curves of high degree and many spans).
        brep_con_samples: points of the first side of a ``con`` checked against the
            second.
        brep_con_reference_samples: points of the polyline of the second side.
        brep_curve3d_max_degree: the highest degree of a 3D edge curve computed from
            a p-curve (``BRepLib.BuildCurves3d_s``).
        brep_curve3d_max_segments: the most segments of such a curve.
        loop_check_samples: points per trim piece sampled by the audit's loop checks.
        con_check_samples: points per side sampled by the audit's ``con`` check.
        gather_budget: the most float64 values one vectorised evaluation gathers at
            once (larger requests are done in chunks).
        max_curve_points: points one tessellated curve may have.
        max_surface_points: points one tessellated surface may have.
        max_refine_passes: refinement passes of one surface.
        max_quadtree_depth: depth of the adaptive quadtree.
        max_quadtree_leaves: leaves of the adaptive quadtree.
        max_tech_curve_points: the cap on a technique's samples per curve or segment.
        max_tech_grid_lines: the cap on a technique's grid lines per direction.
        min_relative_space: the finest ``cspace`` length, relative to the diagonal.
        min_relative_chord: the finest ``curv`` distance, relative to the diagonal.
        min_angle: the finest ``curv`` angle, in degrees.
        max_sample_rounds: bisection rounds of one adaptive curve sampling.
        pair_budget: the most point-edge pairs one vectorised point-in-loop test
            evaluates at once (distance tests take half as many point-segment pairs).
        clean_state_passes: passes that give faces added by a clean-up step the state of
            a neighbouring face.
        max_document_points: mesh vertices one tessellation may make in all, over every
            surface and curve of the document (code 608 beyond it).
        max_document_triangles: triangles one tessellation may make in all.
        max_document_seconds: wall-clock seconds one tessellation may take (a monotonic
            deadline checked between surfaces and between refinement steps).
        max_surface_pairs: point-segment pairs one surface's point-in-region and
            distance tests may evaluate in all (the inputs are reduced by a sweep first).
    """

    # -- core: reader, call, audit
    max_call_depth: int = 16
    max_calls: int = 10_000
    max_call_bytes: int = 1 << 30
    max_statement_args: int = 10_000_000
    loop_check_samples: int = 33
    con_check_samples: int = 65

    # -- freeform mathematics (wfbridge.freeform)
    max_degree: int = 20
    gather_budget: int = 1 << 22

    # -- mesh (converters.tessellate)
    max_curve_points: int = 5_000
    max_surface_points: int = 100_000
    max_refine_passes: int = 10
    max_quadtree_depth: int = 14
    max_quadtree_leaves: int = 25_000
    max_tech_curve_points: int = 1_000
    max_tech_grid_lines: int = 300
    min_relative_space: float = 1e-2
    min_relative_chord: float = 1e-6
    min_angle: float = 0.5
    max_sample_rounds: int = 60
    pair_budget: int = 4_000_000
    clean_state_passes: int = 8

    # -- B-rep (converters.brep, converters.step, converters.mtl)
    max_mtl_bytes: int = 64 << 20
    brep_piece_samples: int = 17
    brep_con_samples: int = 33
    brep_con_reference_samples: int = 257
    brep_curve3d_max_degree: int = 14
    brep_curve3d_max_segments: int = 200

    # -- command line and batch (wfbridge.cli, converters.batch)

    # -- mesh: whole-document budgets (converters.tessellate, issue 10)
    max_document_points: int = 500_000
    max_document_triangles: int = 1_000_000
    max_document_seconds: float = 10.0
    max_surface_pairs: int = 400_000_000


DEFAULT_LIMITS = Limits()

# Module-level names kept for existing imports (wfbridge.tolerance re-exports them).
MAX_DEGREE = DEFAULT_LIMITS.max_degree
MAX_CALL_DEPTH = DEFAULT_LIMITS.max_call_depth
MAX_STATEMENT_ARGS = DEFAULT_LIMITS.max_statement_args
