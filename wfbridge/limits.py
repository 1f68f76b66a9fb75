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
    """Every budget and hard bound, named, grouped by the layer that enforces it (the
    diagnostic a bound gives names its field).

    Reader and ``call`` (wfbridge.reader): main inputs, statements, called files:
        max_file_bytes: the largest main input file read (checked before it is mapped).
        text_sniff_bytes: how many leading bytes of an input are looked at to tell text
            from binary data.
        max_control_share: the largest share of control bytes (not tab, line feed,
            carriage return, form feed, vertical tab or escape) in those bytes for a
            text file; a NUL byte is never text.
        max_encoding_warnings: BAD_ENCODING warnings given one by one per read (one more
            counts the rest).
        max_statement_args: the most arguments one statement may have.
        max_call_depth: how deep ``call`` may nest.
        max_calls: how many files one read may ``call`` in all.
        max_call_bytes: how many bytes (after ``$n`` substitution) a read may take in
            through ``call``.
        max_substitution_bytes: how many bytes ``$n`` substitution may add to the text
            of called files in all (counted before the text is built).

    Audit (wfbridge.audit): per-document budgets and the loop and con checks:
        max_elements: free-form elements (``curv``, ``curv2``, ``surf``) of a document.
        max_control_points: control point references of all free-form elements of a
            document together (the audit checks it before its loop and con checks).
        max_trim_pieces: ``trim``/``hole``/``scrv`` pieces of a document together.
        loop_check_samples: points per trim piece sampled by the audit's loop checks.
        con_check_samples: points per side sampled by the audit's ``con`` check.
        max_loop_pairs: segment pairs one loop self-intersection check may test (after
            its sweep); a loop that needs more is reported as not checked.

    Free-form mathematics (wfbridge.freeform):
        max_degree: the highest degree of a free-form direction (code 308 above it).
        gather_budget: the most float64 values one vectorised evaluation gathers at once
            (larger requests are done in chunks).

    CAD export: the B-rep build and its writers (converters.cadexport, converters.mtl):
        max_mtl_bytes: the largest ``.mtl`` file read.
        brep_piece_samples: the fewest (u, v) samples of a trim piece (loop checks and
            vertices; more for curves of high degree and many spans).
        brep_con_samples: points of the first side of a ``con`` checked against the
            second.
        brep_con_reference_samples: points of the polyline of the second side.
        brep_curve3d_max_degree: the highest degree of a 3D edge curve computed from a
            p-curve (``BRepLib.BuildCurves3d_s``).
        brep_curve3d_max_segments: the most segments of such a curve.
        brep_curve3d_exact_degree: the highest degree d (p + q) of an exact 3D trim edge
            curve S(C(t)) (p-curve degree d, surface degrees p, q); above it (and never
            above OCCT's 25) the 3D curve is approximated (``BRepLib.BuildCurve3d_s``).
        brep_pcurve_refine: knots inserted (exactly) into every span of a trim edge's
            p-curve, so that fixed-order area integrations (``BRepGProp`` without a
            tolerance: FreeCAD, build123d, cadquery) have enough intervals.
        brep_surface_refine: the same for both directions of a rational surface.
        brep_check_batch: surfaces built before their faces are checked
            (``BRepCheck_Analyzer``) in one loop; 1 checks each surface's faces as soon
            as they are made. Every face is checked either way, with the same model and
            report; the batch only makes the checks cheaper (docs/performance.md).
        parallel_min_surfaces: an export with fewer ``surf`` builds them in one process
            whatever ``workers`` says (starting workers does not pay below).
        parallel_own_share: the part of an even share of the surfaces the exporting
            process builds itself (it also reads the workers' faces back).
        parallel_chunk_surfaces: at most this many consecutive surfaces go to a worker
            at a time (by default each worker gets its whole share in one call: a worker
            waiting for its next chunk waited for the exporting process, whose build
            holds the interpreter lock the pool's feeder thread needs).
        parallel_min_polygons: an export with fewer ``f`` builds the polygon faces in
            one process (with more, the objects are shared out between workers).

    Meshes: tessellation and clean-up (converters.mesh):
        max_document_points: mesh vertices one tessellation may make in all, over every
            surface and curve of the document (code 608 beyond it).
        max_document_triangles: triangles one tessellation may make in all.
        max_document_seconds: wall-clock seconds one tessellation may take (a monotonic
            deadline checked between surfaces and between refinement steps).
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
        max_surface_pairs: point-segment pairs one surface's point-in-region and
            distance tests may evaluate in all (the inputs are reduced by a sweep
            first).
        clean_state_passes: passes that give faces added by a clean-up step the state of
            a neighbouring face.

    Pictures (converters.pictures):
        max_picture_side: the largest width or height of a rendered picture, pixels.
        domain_samples: points per curv2 piece drawn in a trim diagram.
        max_report_diagnostics: diagnostics listed per file in an HTML batch report (the
            rest are counted).

    Engines: the child process of every engine's work (converters.engine):
        engine_memory_bytes: the address space of the child process that runs engine
            work on a file (OCCT, VTK, pymeshlab, manifold3d;
            ``wfbridge.converters.engine``); beyond it the work stops with
            ENGINE_OUT_OF_MEMORY (703).
        engine_cpu_seconds: the CPU time of that child (ENGINE_TIMEOUT, 702, beyond it).
        engine_seconds: the wall-clock time of that child: it is stopped, with every
            process it started, and the file gets ENGINE_TIMEOUT (702).

    Command line and batch (wfbridge.cli, converters.batch):
        max_stdin_bytes: the most bytes ``check -``/``info -`` read from standard input.
        scheduler_connect_seconds: how long ``batch --scheduler`` waits for the dask
            scheduler to answer before a clear error.
        max_message_chars: the width of a failure message in the batch summary (cut at a
            word, never mid-word; the report has the whole message).
    """

    # -- reader and ``call`` (wfbridge.reader): main inputs, statements, called files
    max_file_bytes: int = 8 << 30
    text_sniff_bytes: int = 1 << 16
    max_control_share: float = 0.1
    max_encoding_warnings: int = 1_000
    max_statement_args: int = 10_000_000
    max_call_depth: int = 16
    max_calls: int = 10_000
    max_call_bytes: int = 1 << 30
    max_substitution_bytes: int = 64 << 20

    # -- audit (wfbridge.audit): per-document budgets and the loop and con checks
    max_elements: int = 1_000_000
    max_control_points: int = 10_000_000
    max_trim_pieces: int = 1_000_000
    loop_check_samples: int = 33
    con_check_samples: int = 65
    max_loop_pairs: int = 50_000_000

    # -- free-form mathematics (wfbridge.freeform)
    max_degree: int = 20
    gather_budget: int = 1 << 22

    # -- CAD export: the B-rep build and its writers (converters.cadexport, converters.mtl)
    max_mtl_bytes: int = 64 << 20
    brep_piece_samples: int = 17
    brep_con_samples: int = 33
    brep_con_reference_samples: int = 257
    brep_curve3d_max_degree: int = 14
    brep_curve3d_max_segments: int = 200
    brep_curve3d_exact_degree: int = 25
    brep_pcurve_refine: int = 3
    brep_surface_refine: int = 3
    brep_check_batch: int = 256
    parallel_min_surfaces: int = 200
    parallel_own_share: float = 1.0
    parallel_chunk_surfaces: int = 50_000
    parallel_min_polygons: int = 500

    # -- meshes: tessellation and clean-up (converters.mesh)
    max_document_points: int = 500_000
    max_document_triangles: int = 1_000_000
    max_document_seconds: float = 10.0
    max_curve_points: int = 5_000
    max_surface_points: int = 100_000
    max_refine_passes: int = 10
    max_quadtree_depth: int = 14
    max_quadtree_leaves: int = 100_000
    max_tech_curve_points: int = 1_000
    max_tech_grid_lines: int = 300
    min_relative_space: float = 1e-2
    min_relative_chord: float = 1e-6
    min_angle: float = 0.5
    max_sample_rounds: int = 60
    pair_budget: int = 4_000_000
    max_surface_pairs: int = 400_000_000
    clean_state_passes: int = 8

    # -- pictures (converters.pictures)
    max_picture_side: int = 8192
    domain_samples: int = 65
    max_report_diagnostics: int = 500

    # -- engines: the child process of every engine's work (converters.engine)
    engine_memory_bytes: int = 8 << 30
    engine_cpu_seconds: float = 1800.0
    engine_seconds: float = 900.0

    # -- command line and batch (wfbridge.cli, converters.batch)
    max_stdin_bytes: int = 1 << 30
    scheduler_connect_seconds: float = 5.0
    max_message_chars: int = 100


DEFAULT_LIMITS = Limits()

# Module-level names kept for existing imports (wfbridge.tolerance re-exports them).
MAX_DEGREE = DEFAULT_LIMITS.max_degree
MAX_CALL_DEPTH = DEFAULT_LIMITS.max_call_depth
MAX_STATEMENT_ARGS = DEFAULT_LIMITS.max_statement_args
