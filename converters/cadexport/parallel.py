"""Both cores for one export: the faces of many ``surf`` built in worker processes.

:func:`build` is :func:`wfbridge.converters.cadexport.brep.build` with the surfaces shared out:
this process builds the first share itself while worker processes build the others
in chunks of consecutive surfaces, each in a context of its own, and send back the
faces (one OCCT binary stream per chunk, ``BinTools``, so the faces of one surface
keep their shared edges), what each surface added to the model (face records, new
parts, the split flag) and its diagnostics. Those are then replayed surface by surface
in file order, so the model, the part order and the report are the ones the one-process
build makes: same faces, same names and materials, same diagnostics at the same lines.

Surfaces a ``con`` names are built here (the con check reuses their conversions);
free curves, sewing and polygons run here after the surfaces, as in the one-process
build. A worker that dies takes its chunk with it: the chunk is built again one
surface at a time in a fresh worker, and the surface that kills it becomes a
WORKER_FAILED error at its ``surf`` statement (the others are kept).

Worker processes are forked where the platform allows (the document is shared, not
copied), else spawned with the document pickled once per worker. OCCT objects are
never shared between processes.
"""

from __future__ import annotations

import io
import multiprocessing as mp
import os
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from wfbridge.converters.ocp import ocp
from wfbridge.diagnostics import NOWHERE, Code, Diagnostic, Report
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .brep import BrepModel, is_kernel_error, start_context
from .brep import build as build_serial
from .brep.batch import prepare_curves3d
from .brep.context import BuildContext, without_gc
from .brep.curves import space_curve
from .brep.faces import surface_faces
from .brep.pending import (
    finish_all,
    finish_if_full,
    finish_pending,
    queue_full,
    start_surface,
)
from .brep.polygons import lines_and_points, polygon_elements, polygon_faces, sew_polygons
from .brep.results import FaceRecord
from .brep.sewing import sew_freeform

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = ["SurfaceResult", "build", "build_chunk", "build_objects", "parallel_share",
           "polygon_objects", "polygons_in_workers"]


@dataclass
class SurfaceResult:
    """What building one surface added to a context (the faces travel apart).

    Attributes:
        index: the surface (0-based).
        new_part: building it created a part (the part of its state).
        records: its face records with ``face`` None, ``part`` an index into the
            parts of the chunk's own context.
        split: the surface was cut at discontinuities (its faces are sewn).
        diagnostics: what it reported: its errors, fixes, warnings, each in order
            (the order of each kind of a Report).
    """

    index: int
    new_part: bool
    records: list[FaceRecord] = field(default_factory=list)
    split: bool = False
    diagnostics: list[Diagnostic] = field(default_factory=list)


# state of a worker process: (document, options) set by _init
_WORKER: dict[str, Any] = {}


def _init(doc: Document, options: dict) -> None:
    _WORKER["doc"] = doc
    _WORKER["options"] = options


def _context(doc: Document, report: Report, options: dict) -> BuildContext:
    ctx = BuildContext(doc, report, options["polygons"], options["sew_tolerance"],
                       options["tolerance"], options["limits"])
    for c in doc.connections:
        ctx.register_con_splits(c)
    return ctx


def _surface(ctx: BuildContext, i: int) -> None:
    """One surface, exactly as the one-process build does it: built and queued
    (``brep.pending``); the queue is finished when it is full."""
    start_surface(ctx, i, ctx.surfaces[i], surface_faces)
    finish_if_full(ctx)


@without_gc
def build_chunk(indices: list[int]) -> tuple[bytes, list[SurfaceResult]]:
    """(the chunk's faces as one BinTools stream, per-surface results); runs in a
    worker process after :func:`_init`."""
    k = ocp()
    doc = _WORKER["doc"]
    ctx = _context(doc, Report(), _WORKER["options"])
    results: list[SurfaceResult] = []
    new_part: dict[int, bool] = {}
    builder = k.BRep_Builder()
    compound = k.TopoDS_Compound()
    builder.MakeCompound(compound)

    def finish() -> None:
        """The queued surfaces finished, each one's records and diagnostics apart."""
        marks, n_faces = ctx.report.counts(), len(ctx.faces)
        for i in finish_pending(ctx):
            records = []
            for rec in ctx.faces[n_faces:]:
                builder.Add(compound, rec.face)
                records.append(replace(rec, face=None))
            results.append(SurfaceResult(i, new_part[i], records, i in ctx.split,
                                         ctx.report.since(marks)))
            marks, n_faces = ctx.report.counts(), len(ctx.faces)

    prepare_curves3d(ctx, indices)
    for i in indices:
        n_parts = len(ctx.parts)
        start_surface(ctx, i, ctx.surfaces[i], surface_faces)
        new_part[i] = len(ctx.parts) > n_parts   # parts are made while building
        if queue_full(ctx):
            finish()
    finish()
    stream = io.BytesIO()
    k.BinTools.Write_s(compound, stream)
    return stream.getvalue(), results


def _faces_of(data: bytes) -> list[Any]:
    """The faces of a chunk's stream, in the order they were added."""
    k = ocp()
    shape = k.TopoDS_Shape()
    k.BinTools.Read_s(shape, io.BytesIO(data))
    out = []
    it = k.TopoDS_Iterator(shape)
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def parallel_share(n_surfaces: int, workers: int, limits: Limits = DEFAULT_LIMITS
                   ) -> int:
    """How many of the first surfaces this process builds itself (``n_surfaces``: all
    of them, no worker): the rest goes to ``workers - 1`` processes. Reading their
    faces back costs little (about 1 % of building them), so by default
    (``limits.parallel_own_share`` 1) this process takes an even share."""
    if workers <= 1 or n_surfaces < limits.parallel_min_surfaces:
        return n_surfaces
    return int(n_surfaces * limits.parallel_own_share / workers)


def _chunks(indices: list[int], workers: int, limits: Limits) -> list[list[int]]:
    """``indices`` (ascending) cut into chunks of consecutive surfaces: a gap (a
    surface built here) always ends a chunk, so each chunk replays in its place."""
    size = max(1, min(limits.parallel_chunk_surfaces,
                      -(-len(indices) // max(1, workers - 1))))
    out: list[list[int]] = []
    for i in indices:
        if out and len(out[-1]) < size and out[-1][-1] == i - 1:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def _pool(workers: int, doc: Document, options: dict) -> ProcessPoolExecutor:
    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method),
                               initializer=_init, initargs=(doc, options))


class _Replay:
    """Replays chunk results into the real context, in surface order."""

    def __init__(self, ctx: BuildContext):
        self.ctx = ctx

    def chunk(self, data: bytes, results: list[SurfaceResult]) -> None:
        ctx = self.ctx
        faces = iter(_faces_of(data))
        parts: dict[int, int] = {}  # the chunk's part index -> ctx's
        for res in results:
            if res.new_part:  # the chunk's parts come one per such surface, in order
                parts[len(parts)] = ctx.part_for(ctx.surfaces[res.index].state)
            for d in res.diagnostics:
                ctx.report.add(d)
            for rec in res.records:
                ctx.faces.append(replace(rec, face=next(faces), part=parts[rec.part]))
            if res.split:
                ctx.split.add(res.index)

    def lost(self, index: int, exc: BaseException) -> None:
        el = self.ctx.surfaces[index]
        self.ctx.report.error(
            Code.WORKER_FAILED,
            f"surf {index + 1}: the worker process died while converting it (out of "
            f"memory or a crash in native code: {type(exc).__name__}); skipped", el.location)


def _isolated(chunk: list[int], doc: Document, options: dict, replay: _Replay) -> None:
    """Build a lost chunk one surface at a time, each in a worker of its own pool until
    one dies (that surface becomes WORKER_FAILED)."""
    pool = None
    try:
        for i in chunk:
            if pool is None:
                pool = _pool(1, doc, options)
            try:
                data, results = pool.submit(build_chunk, [i]).result()
            except BrokenProcessPool as exc:
                replay.lost(i, exc)
                pool.shutdown(wait=True, cancel_futures=True)
                pool = None
                continue
            replay.chunk(data, results)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)


def _surfaces(ctx: BuildContext, workers: int, options: dict) -> None:
    """Every surface into ``ctx``: the first share here, the rest in workers."""
    n = len(ctx.doc.surfaces)
    own = parallel_share(n, workers, ctx.limits)
    in_con = {s for c in ctx.doc.connections for s in (c.surf1, c.surf2)}
    rest = [i for i in range(own, n) if i not in in_con]
    if not rest:
        prepare_curves3d(ctx)
        for i in range(n):
            _surface(ctx, i)
        finish_all(ctx)
        return
    chunks = _chunks(rest, workers, ctx.limits)
    # the first surface imports every module the build uses: forked workers inherit them
    prepare_curves3d(ctx, [0])
    _surface(ctx, 0)
    pool = _pool(workers - 1, ctx.doc, options)
    try:
        futures: list[Future] = [pool.submit(build_chunk, c) for c in chunks]
        # this process's share: its pieces and exact 3D curves in one pass, as brep.build
        prepare_curves3d(ctx, [i for i in range(1, n) if i < own or i in in_con])
        for i in range(1, own):
            _surface(ctx, i)
        replay = _Replay(ctx)
        pending = {c[0]: (c, f) for c, f in zip(chunks, futures, strict=True)}
        for i in range(own, n):
            if i in in_con:
                _surface(ctx, i)
            elif i in pending:
                finish_all(ctx)        # the surfaces before the chunk's, in order
                chunk, fut = pending.pop(i)
                try:
                    data, results = fut.result()
                except BrokenProcessPool:
                    _isolated(chunk, ctx.doc, options, replay)
                    continue
                replay.chunk(data, results)
        finish_all(ctx)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@without_gc
def build(doc: Document, *, report: Report | None = None, polygons: bool = True,
          sew_tolerance: float | None = None, tolerance: Tolerance = DEFAULT,
          limits: Limits = DEFAULT_LIMITS, workers: int = 1) -> BrepModel:
    """:func:`wfbridge.converters.cadexport.brep.build` on ``workers`` processes (this one
    included): the same model and report. The surfaces go to workers from
    ``limits.parallel_min_surfaces`` on, the polygon faces of distinct objects from
    ``limits.parallel_min_polygons`` faces on; ``workers`` 1 is the one-process build.

    Raises:
        MissingExtraError: OCP is not installed.
    """
    if parallel_share(len(doc.surfaces), workers, limits) >= len(doc.surfaces) and not (
            polygons and len(polygon_objects(doc, workers, limits)) > 1):
        return build_serial(doc, report=report, polygons=polygons,
                            sew_tolerance=sew_tolerance, tolerance=tolerance, limits=limits)
    ctx = start_context(doc, report, polygons, sew_tolerance, tolerance, limits)
    doc = ctx.doc
    options = {"polygons": polygons, "sew_tolerance": sew_tolerance, "tolerance": tolerance,
               "limits": limits}
    if parallel_share(len(doc.surfaces), workers, limits) < len(doc.surfaces):
        _surfaces(ctx, workers, options)
    else:
        for i in range(len(doc.surfaces)):
            _surface(ctx, i)
        finish_all(ctx)
    for i, curve in enumerate(doc.curves):
        ctx.guard(f"curv {i + 1}", curve.location, Code.BREP_CURVE_FAILED, space_curve,
                  i, curve)
    ctx.guard("sewing", NOWHERE, Code.BREP_SEW, sew_freeform)
    if polygons and not polygons_in_workers(ctx, workers, options):
        ctx.guard("polygons", NOWHERE, Code.BREP_FACE_INVALID, polygon_elements)
    name = "wfbridge"
    if doc.path:
        name = os.path.splitext(os.path.basename(doc.path))[0] or name
    return BrepModel(ctx.parts, ctx.faces, ctx.report, name)


# --------------------------------------------------------------------------- polygons


def polygon_objects(doc: Document, workers: int, limits: Limits = DEFAULT_LIMITS
                    ) -> list[list[int]]:
    """The ``f`` elements (indices) shared out by object (``o``) into ``workers`` bins
    of about equal face counts, the first for this process; one bin (nothing to share)
    below ``limits.parallel_min_polygons`` faces, with one object or one worker."""
    faces = doc.faces
    if workers <= 1 or len(faces) < limits.parallel_min_polygons:
        return [list(range(len(faces)))]
    objects: dict[str | None, list[int]] = {}
    for e, sid in enumerate(faces.state.tolist()):
        objects.setdefault(doc.states[sid].object, []).append(e)
    if len(objects) < 2:
        return [list(range(len(faces)))]
    bins: list[list[int]] = [[] for _ in range(min(workers, len(objects)))]
    for elements in sorted(objects.values(), key=len, reverse=True):
        min(bins, key=len).extend(elements)
    return [sorted(b) for b in bins if b]


@dataclass
class ObjectsResult:
    """What building the polygon faces of some objects gave (see :func:`build_objects`).

    Attributes:
        made: per element of the bin, whether it made a face.
        diagnostics: per element of the bin, what it reported.
        parts: per polygon part of the bin, in the order it was first hit: (its
            sewing diagnostics, the materials of its shapes, of its
            ``face_materials``, the groups of its ``face_names``); the stream holds
            the shapes, then those faces, part after part.
        failed: a kernel exception escaped (the one-process build is run instead).
    """

    made: list[bool] = field(default_factory=list)
    diagnostics: list[list[Diagnostic]] = field(default_factory=list)
    parts: list[tuple[Any, ...]] = field(default_factory=list)
    failed: bool = False


def _object_faces(ctx: BuildContext, elements: list[int], res: ObjectsResult
                  ) -> dict[int, list[tuple[Any, str | None, str]]]:
    """The faces of ``elements`` by part, as :func:`polygon_elements` makes them."""
    doc = ctx.doc
    v = doc.v[:, :3]
    by_part: dict[int, list[tuple[Any, str | None, str]]] = {}
    for e in elements:
        state = doc.states[int(doc.faces.state[e])]
        loc = ctx.loc(doc.faces.line[e])
        marks = ctx.report.counts()
        try:
            made = polygon_faces(ctx, v, doc.faces.element(e)[:, 0], loc)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            ctx.report.error(Code.BREP_FACE_INVALID, f"f: {type(exc).__name__}: {exc}; skipped",
                             loc)
            made = []
        res.made.append(bool(made))
        res.diagnostics.append(ctx.report.since(marks))
        group = " ".join(state.groups) or "default"
        for face in made:
            by_part.setdefault(ctx.polygon_part_for(state), []).append(
                (face, state.material, group))
    return by_part


def build_objects(doc: Document, options: dict, elements: list[int]) -> tuple[bytes,
                                                                             ObjectsResult]:
    """The polygon faces of ``elements`` (whole objects), sewn per object as
    :func:`polygon_elements` does: (one BinTools stream of every part's shapes, then
    its face_materials faces, then its face_names faces; the rest)."""
    k = ocp()
    ctx = _context(doc, Report(), options)
    res = ObjectsResult()
    builder = k.BRep_Builder()
    compound = k.TopoDS_Compound()
    builder.MakeCompound(compound)
    try:
        by_part = _object_faces(ctx, elements, res)
        for pi, items in by_part.items():
            part = ctx.parts[pi]
            marks = ctx.report.counts()
            if len(items) == 1:
                face, material, group = items[0]
                part.add(face, material)
                part.face_names.append((face, group))
            else:
                sew_polygons(ctx, pi, items, ctx.sew_tolerance_or())
            for shape in [*part.shapes, *(f for f, _ in part.face_materials),
                          *(f for f, _ in part.face_names)]:
                builder.Add(compound, shape)
            res.parts.append((ctx.report.since(marks), list(part.materials),
                              [m for _, m in part.face_materials],
                              [g for _, g in part.face_names]))
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return b"", ObjectsResult(failed=True)
    stream = io.BytesIO()
    k.BinTools.Write_s(compound, stream)
    return stream.getvalue(), res


def _objects_worker(elements: list[int]) -> tuple[bytes, ObjectsResult]:
    return build_objects(_WORKER["doc"], _WORKER["options"], elements)


def _replay_objects(ctx: BuildContext, bins: list[list[int]],
                    results: list[tuple[bytes, ObjectsResult] | None]) -> None:
    """The bins' results into ``ctx`` in the one-process order: the elements'
    diagnostics and parts in element order, then each part's shapes and sewing
    diagnostics in the order the parts were first hit; a lost bin (its worker died)
    is a WORKER_FAILED error at its first face."""
    doc = ctx.doc
    where: dict[int, tuple[int, int]] = {}  # element -> (bin, position in the bin)
    for b, elements in enumerate(bins):
        for k, e in enumerate(elements):
            where[e] = (b, k)
    order: list[tuple[int, int]] = []  # (ctx part, bin) in the order parts are first hit
    seen: set[int] = set()
    for e in range(len(doc.faces)):
        b, k = where[e]
        got = results[b]
        if got is None:
            if k == 0:
                ctx.report.error(Code.WORKER_FAILED, "f: the worker process building the "
                                 "faces of this object (and others) died (out of memory or "
                                 "a crash in native code); those faces are skipped",
                                 ctx.loc(doc.faces.line[e]))
            continue
        res = got[1]
        for d in res.diagnostics[k]:
            ctx.report.add(d)
        if res.made[k]:
            pi = ctx.polygon_part_for(doc.states[int(doc.faces.state[e])])
            if pi not in seen:
                seen.add(pi)
                order.append((pi, b))
    streams = {b: iter(_faces_of(got[0])) for b, got in enumerate(results)
               if got is not None}
    taken = {b: iter(got[1].parts) for b, got in enumerate(results) if got is not None}
    for pi, b in order:
        diags, materials, face_mats, face_groups = next(taken[b])
        part = ctx.parts[pi]
        for d in diags:
            ctx.report.add(d)
        shapes = streams[b]
        for m in materials:
            part.add(next(shapes), m)
        part.face_materials.extend((next(shapes), m) for m in face_mats)
        part.face_names.extend((next(shapes), g) for g in face_groups)


def polygons_in_workers(ctx: BuildContext, workers: int, options: dict) -> bool:
    """The polygons of ``ctx.doc`` into ``ctx`` with the objects shared out over
    ``workers`` processes; False (nothing done) when there is nothing to share or a
    kernel exception escaped a bin (the caller runs the one-process pass)."""
    bins = polygon_objects(ctx.doc, workers, ctx.limits)
    if len(bins) < 2:
        return False
    doc = ctx.doc
    # one face first, thrown away: imports what the build needs before the fork
    scratch = _context(doc, Report(), options)
    first = bins[0][0]
    polygon_faces(scratch, doc.v[:, :3], doc.faces.element(first)[:, 0],
                  scratch.loc(doc.faces.line[first]))
    results: list[tuple[bytes, ObjectsResult] | None] = [None] * len(bins)
    pool = _pool(len(bins) - 1, doc, options)
    try:
        futures = [pool.submit(_objects_worker, b) for b in bins[1:]]
        results[0] = build_objects(doc, options, bins[0])
        for k, fut in enumerate(futures, 1):
            try:
                results[k] = fut.result()
            except BrokenProcessPool:
                results[k] = None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    if any(r is not None and r[1].failed for r in results):
        return False
    try:
        _replay_objects(ctx, bins, results)
        lines_and_points(ctx)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        ctx.report.error(Code.BREP_FACE_INVALID, f"polygons: {type(exc).__name__}: {exc}; "
                         "skipped", NOWHERE)
    return True
