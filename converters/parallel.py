"""Both cores for one export: the faces of many ``surf`` built in worker processes.

:func:`build` is :func:`wfbridge.converters.brep.build` with the surfaces shared out:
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

from wfbridge.diagnostics import NOWHERE, Code, Diagnostic, Report
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance
from wfbridge.upgrade import upgraded

from .brep import BrepModel, ocp
from .brep import build as build_serial
from .brep.context import BuildContext
from .brep.curves import space_curve
from .brep.faces import surface_faces
from .brep.polygons import polygon_elements
from .brep.results import FaceRecord
from .brep.sewing import sew_freeform

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = ["SurfaceResult", "build", "build_chunk", "parallel_share"]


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
    """One surface, exactly as the one-process build does it."""
    surf = ctx.doc.surfaces[i]
    ctx.guard(f"surf {i + 1}", surf.location, Code.BREP_SURFACE_FAILED, surface_faces,
              i, surf)


def build_chunk(indices: list[int]) -> tuple[bytes, list[SurfaceResult]]:
    """(the chunk's faces as one BinTools stream, per-surface results); runs in a
    worker process after :func:`_init`."""
    ocp()
    from OCP.BinTools import BinTools
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    doc = _WORKER["doc"]
    ctx = _context(doc, Report(), _WORKER["options"])
    results = []
    builder = BRep_Builder()
    compound = TopoDS_Compound()
    builder.MakeCompound(compound)
    for i in indices:
        rep = ctx.report
        marks = (len(rep.errors), len(rep.fixes), len(rep.warnings))
        n_faces, n_parts = len(ctx.faces), len(ctx.parts)
        _surface(ctx, i)
        records = []
        for rec in ctx.faces[n_faces:]:
            builder.Add(compound, rec.face)
            records.append(replace(rec, face=None))
        added = [d for kind, k in zip((rep.errors, rep.fixes, rep.warnings), marks,
                                      strict=True) for d in kind[k:]]
        results.append(SurfaceResult(i, len(ctx.parts) > n_parts, records, i in ctx.split,
                                     added))
    stream = io.BytesIO()
    BinTools.Write_s(compound, stream)
    return stream.getvalue(), results


def _faces_of(data: bytes) -> list[Any]:
    """The faces of a chunk's stream, in the order they were added."""
    from OCP.BinTools import BinTools
    from OCP.TopoDS import TopoDS_Iterator, TopoDS_Shape

    shape = TopoDS_Shape()
    BinTools.Read_s(shape, io.BytesIO(data))
    out = []
    it = TopoDS_Iterator(shape)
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
    size = max(1, min(limits.parallel_chunk_surfaces,
                      -(-len(indices) // max(1, 2 * (workers - 1)))))
    return [indices[k:k + size] for k in range(0, len(indices), size)]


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
                parts[len(parts)] = ctx.part_for(ctx.doc.surfaces[res.index].state)
            for d in res.diagnostics:
                ctx.report.add(d)
            for rec in res.records:
                ctx.faces.append(replace(rec, face=next(faces), part=parts[rec.part]))
            if res.split:
                ctx.split.add(res.index)

    def lost(self, index: int, exc: BaseException) -> None:
        el = self.ctx.doc.surfaces[index]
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
        for i in range(n):
            _surface(ctx, i)
        return
    chunks = _chunks(rest, workers, ctx.limits)
    # the first surface imports every module the build uses: forked workers inherit them
    _surface(ctx, 0)
    pool = _pool(workers - 1, ctx.doc, options)
    try:
        futures: list[Future] = [pool.submit(build_chunk, c) for c in chunks]
        for i in range(1, own):
            _surface(ctx, i)
        replay = _Replay(ctx)
        pending = {c[0]: (c, f) for c, f in zip(chunks, futures, strict=True)}
        for i in range(own, n):
            if i in in_con:
                _surface(ctx, i)
            elif i in pending:
                chunk, fut = pending.pop(i)
                try:
                    data, results = fut.result()
                except BrokenProcessPool:
                    _isolated(chunk, ctx.doc, options, replay)
                    continue
                replay.chunk(data, results)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def build(doc: Document, *, report: Report | None = None, polygons: bool = True,
          sew_tolerance: float | None = None, tolerance: Tolerance = DEFAULT,
          limits: Limits = DEFAULT_LIMITS, workers: int = 1) -> BrepModel:
    """:func:`wfbridge.converters.brep.build` on ``workers`` processes (this one
    included): the same model and report. Fewer surfaces than
    ``limits.parallel_min_surfaces``, or ``workers`` 1, run the one-process build.

    Raises:
        MissingExtraError: OCP is not installed.
    """
    if parallel_share(len(doc.surfaces), workers, limits) >= len(doc.surfaces):
        return build_serial(doc, report=report, polygons=polygons,
                            sew_tolerance=sew_tolerance, tolerance=tolerance, limits=limits)
    ocp()
    rep = report if report is not None else Report()
    ctx = BuildContext(upgraded(doc, rep), rep, polygons, sew_tolerance, tolerance, limits)
    doc = ctx.doc
    for c in doc.connections:
        ctx.register_con_splits(c)
    options = {"polygons": polygons, "sew_tolerance": sew_tolerance, "tolerance": tolerance,
               "limits": limits}
    _surfaces(ctx, workers, options)
    for i, curve in enumerate(doc.curves):
        ctx.guard(f"curv {i + 1}", curve.location, Code.BREP_CURVE_FAILED, space_curve,
                  i, curve)
    ctx.guard("sewing", NOWHERE, Code.BREP_SEW, sew_freeform)
    if polygons:
        ctx.guard("polygons", NOWHERE, Code.BREP_FACE_INVALID, polygon_elements)
    name = "wfbridge"
    if doc.path:
        name = os.path.splitext(os.path.basename(doc.path))[0] or name
    return BrepModel(ctx.parts, ctx.faces, rep, name)
