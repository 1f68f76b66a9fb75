"""STEP, IGES and .brep writers for the exact B-rep of an OBJ document.

    from wfbridge.converters.cadexport import step
    summary = step.export(doc, "part.step", schema="AP242", units="mm")
    print(summary)      # part.step: 3 faces, 1 shells, 0 solids, 0 diagnostics

Objects (``o``) and groups (``g``) become named parts of an XCAF document
(an assembly per object, a part per group set); ``usemtl`` materials take their
diffuse colour from the ``mtllib`` libraries next to the OBJ file. STEP goes
through ``STEPCAFControl_Writer`` (names, colours, p-curves), IGES through
``IGESCAFControl_Writer``, ``.brep`` through ``BRepTools.Write_s``. Every
writer's status is checked.

OCCT keeps its exchange settings in process-wide ``Interface_Static`` values;
:func:`interface_static` sets them for one call and restores them afterwards
(build123d's ``export_step`` leaves them changed), and :func:`quiet_messenger`
does the same for the trace level of OCCT's console printers.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import wfbridge
from wfbridge.atomic import atomic_path
from wfbridge.converters.ocp import ocp
from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    Report,
    WfbridgeError,
    make_error,
)
from wfbridge.tolerance import DEFAULT, Tolerance

from ..mtl import material_colours
from .brep import BrepModel, build, count_shapes, is_kernel_error
from .brep.kernel import max_tolerance
from .brep.xcaf import UNITS, close_xcaf, make_xcaf

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = [
    "SCHEMAS",
    "UNITS",
    "ExportSummary",
    "check_options",
    "validate_options",
    "close_xcaf",
    "export",
    "interface_static",
    "make_xcaf",
    "quiet_messenger",
    "write_brep",
    "iges_part_labels",
    "write_iges",
    "write_step",
]

#: schema option -> ``write.step.schema`` value
SCHEMAS = {"AP203": "AP203", "AP214": "AP214IS", "AP242": "AP242DIS"}


# Interface_Static and the messenger are process-wide: one writer at a time per process
# (threads of a dask worker, for example), so that no write sees another's settings.
_GLOBAL_LOCK = threading.RLock()

FORMATS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges",
           ".brep": "brep", ".brp": "brep"}


# --------------------------------------------------------------------------- global settings


def _init_controllers() -> None:
    """Register the STEP and IGES controllers (their statics exist only afterwards)."""
    k = ocp()
    k.STEPControl_Controller.Init_s()
    k.STEPCAFControl_Controller.Init_s()
    k.IGESControl_Controller.Init_s()


def static_values(names: Iterable[str]) -> dict[str, Any]:
    """Current values of ``Interface_Static`` settings (None for unknown names)."""
    _init_controllers()
    k = ocp()
    out: dict[str, Any] = {}
    for name in names:
        if not k.Interface_Static.IsPresent_s(name):
            out[name] = None
            continue
        kind = k.Interface_Static.Static_s(name).Type()
        if kind in (k.Interface_ParamType.Interface_ParamInteger,
                    k.Interface_ParamType.Interface_ParamEnum,
                    k.Interface_ParamType.Interface_ParamLogical):
            out[name] = k.Interface_Static.IVal_s(name)
        elif kind == k.Interface_ParamType.Interface_ParamReal:
            out[name] = k.Interface_Static.RVal_s(name)
        else:
            out[name] = k.Interface_Static.CVal_s(name)
    return out


def _set_static(name: str, value: Any) -> None:
    k = ocp()
    if isinstance(value, bool):
        value = int(value)
    if isinstance(value, int):
        ok = k.Interface_Static.SetIVal_s(name, value)
    elif isinstance(value, float):
        ok = k.Interface_Static.SetRVal_s(name, value)
    else:
        ok = k.Interface_Static.SetCVal_s(name, str(value))
    if not ok:
        raise make_error(Code.BREP_WRITE_FAILED,
                         f"OCCT setting {name} refused the value {value!r}", cls=ConversionError)


@contextmanager
def interface_static(settings: Mapping[str, Any]) -> Iterator[dict[str, Any]]:
    """Set ``Interface_Static`` values for the duration of a block, then restore them.

    Args:
        settings: {name: value}; ints/bools go through SetIVal, floats SetRVal,
            strings SetCVal (enum statics accept their text, e.g. ``"AP242DIS"``).

    Yields:
        The values that were in force before.

    Raises:
        ConversionError: an unknown setting or a refused value (nothing stays changed).

    The block holds a process-wide lock: concurrent writers in threads take turns
    instead of seeing each other's settings.
    """
    with _GLOBAL_LOCK:
        before = static_values(settings)
        unknown = [n for n, v in before.items() if v is None]
        if unknown:
            raise make_error(Code.BREP_WRITE_FAILED, f"unknown OCCT settings: {', '.join(unknown)}",
                             cls=ConversionError)
        try:
            for name, value in settings.items():
                _set_static(name, value)
            yield dict(before)
        finally:
            for name, value in before.items():
                _set_static(name, value)


@contextmanager
def quiet_messenger() -> Iterator[None]:
    """Silence OCCT's console printers (transfer statistics) for a block, then restore."""
    k = ocp()
    with _GLOBAL_LOCK:
        printers = list(k.Message.DefaultMessenger_s().Printers())
        saved = [p.GetTraceLevel() for p in printers]
        try:
            for p in printers:
                p.SetTraceLevel(k.Message_Gravity.Message_Fail)
            yield
        finally:
            for p, level in zip(printers, saved, strict=True):
                p.SetTraceLevel(level)


# --------------------------------------------------------------------------- writers


def _failure(message: str, path: str | os.PathLike[str]) -> WfbridgeError:
    return make_error(Code.BREP_WRITE_FAILED, message, Location(os.fspath(path)),
                      cls=ConversionError)


def _transfer(fmt: str, path: str, transfer: Callable[..., Any], *args: Any) -> None:
    """Run a writer's Transfer; a kernel failure or a False result is BREP_WRITE_FAILED."""
    try:
        ok = transfer(*args)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        raise _failure(f"{fmt} transfer failed: {type(exc).__name__}: {exc}", path) from exc
    if not ok:
        raise _failure(f"{fmt} transfer failed", path)


def _write_xcaf(fmt: str, xcaf: Any, path: str, settings: Mapping[str, Any],
                make_writer: Callable[[Any], Any], *transfer_args: Any) -> Any:
    """What the STEP and IGES writers share: the settings and a quiet messenger for the
    call, a writer on a new work session of the format's norm (selected before the
    writer is made: an IGES session without it writes unit flag 0 and an infinite
    resolution, every coordinate NAN), colours and names on, the checked transfer, the
    write. Returns the writer's ``Write`` status."""
    with interface_static(settings), quiet_messenger():
        session = ocp().XSControl_WorkSession()
        if not session.SelectNorm(fmt):
            raise _failure(f"OCCT has no {fmt} norm", path)
        writer = make_writer(session)
        writer.SetColorMode(True)
        writer.SetNameMode(True)
        if fmt == "STEP":
            writer.SetLayerMode(False)
        _transfer(fmt, path, writer.Transfer, xcaf, *transfer_args)
        return writer.Write(os.fspath(path))


def write_step(xcaf: Any, path: str, *, schema: str = "AP214", units: str = "mm") -> None:
    """Write an XCAF document to STEP with names, colours and p-curves.

    Raises:
        ConversionError: BREP_WRITE_FAILED when the transfer or the write fails.
    """
    _init_controllers()
    k = ocp()
    unit, _ = UNITS[units]
    settings = {
        "write.step.schema": SCHEMAS[schema],
        "write.step.unit": unit,
        "write.surfacecurve.mode": 1,     # write p-curves
        "write.precision.mode": 1,        # uncertainty = the greatest tolerance
        "write.stepcaf.subshapes.name": 1,    # face names (groups of sewn polygons)
    }
    status = _write_xcaf("STEP", xcaf, path, settings,
                         lambda session: k.STEPCAFControl_Writer(session, False),
                         k.STEPControl_StepModelType.STEPControl_AsIs)
    if status != k.IFSelect_ReturnStatus.IFSelect_RetDone:
        raise _failure(f"STEP write failed ({status.name})", path)


def _free_shapes(xcaf: Any) -> list[Any]:
    """The shapes of the free (top) labels of an XCAF document."""
    k = ocp()
    tool = k.XCAFDoc_DocumentTool.ShapeTool_s(xcaf.Main())
    free = k.TDF_LabelSequence()
    tool.GetFreeShapes(free)
    return [tool.GetShape_s(free.Value(i)) for i in range(1, free.Length() + 1)]


def iges_resolution(xcaf: Any, tol: Tolerance = DEFAULT) -> float:
    """The resolution of an IGES global section for the shapes of ``xcaf``: the greatest
    edge or vertex tolerance, at least ``tol.brep_iges_resolution * max(1, model size)``
    (the bounding-box diagonal). IGES readers take it as the precision of the file."""
    k = ocp()
    box = k.Bnd_Box()
    greatest = 0.0
    for shape in _free_shapes(xcaf):
        if count_shapes(shape, k.TopAbs_VERTEX):
            k.BRepBndLib.Add_s(shape, box, False)
            greatest = max(greatest, max_tolerance(shape))
    size = 0.0 if box.IsVoid() else math.sqrt(box.SquareExtent())
    return max(greatest, tol.brep_iges_resolution * max(1.0, size))


def write_iges(xcaf: Any, path: str, *, units: str = "mm", tol: Tolerance = DEFAULT) -> None:
    """Write an XCAF document to IGES (faces as B-rep, names as entity labels, colours),
    under the IGES norm, with the unit declared and the resolution of
    :func:`iges_resolution`.

    Raises:
        ConversionError: BREP_WRITE_FAILED when the transfer or the write fails.
    """
    _init_controllers()
    k = ocp()
    unit, _ = UNITS[units]
    settings = {"write.iges.unit": unit, "write.iges.brep.mode": 1,
                "write.precision.mode": 2,        # the resolution given here
                "write.precision.val": iges_resolution(xcaf, tol)}
    if not _write_xcaf("IGES", iges_part_labels(xcaf), path, settings,
                       lambda session: k.IGESCAFControl_Writer(session, False)):
        raise _failure("IGES write failed", path)


def iges_part_labels(xcaf: Any) -> Any:
    """The part labels (the shapes, not the assemblies) of an XCAF document, as a
    ``TDF_LabelSequence`` for ``IGESCAFControl_Writer.Transfer``: IGES has no assembly,
    and the writer names only the entities of the labels it is given (their compounds
    nested in the root's are flattened into its one group, 402, and lose their names);
    transferred one by one, each part is its own group entity with its name (entity
    label and a 406 form 15 name property), its colours and its faces' names."""
    k = ocp()
    tool = k.XCAFDoc_DocumentTool.ShapeTool_s(xcaf.Main())
    out = k.TDF_LabelSequence()
    seen: set[int] = set()

    def walk(label: Any) -> None:
        ref = k.TDF_Label()
        if k.XCAFDoc_ShapeTool.GetReferredShape_s(label, ref):
            label = ref
        comps = k.TDF_LabelSequence()
        if k.XCAFDoc_ShapeTool.GetComponents_s(label, comps, False) and comps.Length():
            for i in range(1, comps.Length() + 1):
                walk(comps.Value(i))
        elif label.Tag() not in seen:
            seen.add(label.Tag())
            out.Append(label)

    free = k.TDF_LabelSequence()
    tool.GetFreeShapes(free)
    for i in range(1, free.Length() + 1):
        walk(free.Value(i))
    return out


def write_brep(shape: Any, path: str) -> None:
    """Write a shape to OCCT's native .brep format (no names or colours).

    Raises:
        ConversionError: BREP_WRITE_FAILED when the write fails.
    """
    k = ocp()
    try:
        ok = k.BRepTools.Write_s(shape, os.fspath(path))
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        raise _failure(f".brep write failed: {type(exc).__name__}: {exc}", path) from exc
    if not ok:
        raise _failure(".brep write failed", path)


# --------------------------------------------------------------------------- export


@dataclass(frozen=True)
class ExportSummary:
    """What :func:`export` wrote.

    Attributes:
        path: the output file.
        format: ``"step"``, ``"iges"`` or ``"brep"``.
        faces, shells, solids: B-rep counts over all parts.
        edges, vertices: free edges (curv, l) and vertices (p).
        parts: named parts written.
        diagnostics, errors, warnings, fixes: counts in the report after the export.
    """

    path: str
    format: str
    faces: int
    shells: int
    solids: int
    edges: int
    vertices: int
    parts: int
    diagnostics: int
    errors: int
    warnings: int
    fixes: int

    def __str__(self) -> str:
        return (f"{self.path}: {self.faces} faces, {self.shells} shells, {self.solids} solids, "
                f"{self.edges} free edges, {self.vertices} free vertices in {self.parts} "
                f"parts; "
                f"{self.diagnostics} diagnostics ({self.errors} errors, {self.warnings} "
                f"warnings, {self.fixes} fixes)")


def validate_options(out_path: str | os.PathLike[str], *, schema: str = "AP214",
                     units: str = "mm") -> tuple[str, str, str]:
    """Validate export options before any work: (format, schema, units), normalised.

    Used by :func:`export` and by the batch runner (a bad option is a usage error of
    the whole batch, not a failure of every file).

    Raises:
        ValueError: unknown extension, schema or units.
    """
    out = os.fspath(out_path)
    fmt = FORMATS.get(os.path.splitext(out)[1].lower())
    if fmt is None:
        raise ValueError(f"unknown output format {out!r}: use .step/.stp, .iges/.igs or .brep")
    if not isinstance(schema, str) or schema.upper() not in SCHEMAS:
        raise ValueError(f"unknown STEP schema {schema!r}: use one of {', '.join(SCHEMAS)}")
    if not isinstance(units, str) or units.lower() not in UNITS:
        raise ValueError(f"unknown units {units!r}: use one of {', '.join(UNITS)}")
    return fmt, schema.upper(), units.lower()


#: the old name of :func:`validate_options`
check_options = validate_options


def _export_brep(model: BrepModel, doc: Document, out: str, schema: str, units: str,
                 report: Report) -> None:
    write_brep(model.compound(), out)


@contextmanager
def _xcaf_of(model: BrepModel, doc: Document, units: str, report: Report) -> Iterator[Any]:
    """The XCAF document of ``model`` (names; colours from the mtllib libraries) for a
    block, under the process-wide lock (the XCAF application is process-wide too)."""
    colours = material_colours(doc, report)
    with _GLOBAL_LOCK:
        xcaf = make_xcaf(model, colours, units)
        try:
            yield xcaf
        finally:
            close_xcaf(xcaf)


def _export_step(model: BrepModel, doc: Document, out: str, schema: str, units: str,
                 report: Report) -> None:
    with _xcaf_of(model, doc, units, report) as xcaf:
        write_step(xcaf, out, schema=schema, units=units)


def _export_iges(model: BrepModel, doc: Document, out: str, schema: str, units: str,
                 report: Report) -> None:
    with _xcaf_of(model, doc, units, report) as xcaf:
        write_iges(xcaf, out, units=units)


#: format (a value of FORMATS) -> exporter(model, doc, out, schema, units, report)
EXPORTERS: dict[str, Callable[[BrepModel, Document, str, str, str, Report], None]] = {
    "step": _export_step,
    "iges": _export_iges,
    "brep": _export_brep,
}


def export(doc: Document | str | os.PathLike, out_path: str | os.PathLike, *,
           schema: str = "AP214", units: str = "mm", sew_tolerance: float | None = None,
           polygons: bool = True, report: Report | None = None, workers: int = 1,
           atomic: bool = True) -> ExportSummary:
    """Convert a document to an exact B-rep and write it as STEP, IGES or .brep.

    The format comes from the extension of ``out_path``: ``.step``/``.stp``,
    ``.iges``/``.igs``, ``.brep``/``.brp``. Problems of single elements are
    diagnostics in ``report`` and the rest of the file is still written.

    Args:
        doc: a Document (or a path, read with ``wfbridge.read_lenient``; its
            diagnostics join ``report``).
        out_path: the file to write.
        schema: ``"AP214"`` (default), ``"AP242"`` or ``"AP203"`` (STEP only).
        units: ``"mm"`` (default), ``"cm"``, ``"m"``, ``"in"``, ``"ft"``: the unit the
            OBJ coordinates are in; it is declared in the file, the numbers are
            written unscaled.
        sew_tolerance: one sewing tolerance for everything (see
            :func:`wfbridge.converters.cadexport.brep.build`); None uses the merge resolutions.
        polygons: also convert ``f``/``l``/``p`` elements.
        report: diagnostics go here (a new Report when None).
        workers: processes that build the faces (this one included; see
            :mod:`wfbridge.converters.cadexport.parallel`): the same file as with 1.
        atomic: write through a temporary renamed into place (False: ``out_path`` is
            itself the temporary of the caller's atomic write, as the command line and
            batch jobs hand it, so that a killed run leaves one temporary, not two).

    Returns:
        ExportSummary (``str()`` gives a one-line summary).

    Raises:
        ValueError: unknown extension, schema or units.
        ConversionError: BREP_EMPTY when nothing converts to a shape (no file is
            written, for every format), BREP_WRITE_FAILED when the writer fails (also in
            the report).
        ObjFileError: FILE_UNWRITABLE when the output's folder is missing or the rename
            fails (also in the report). The file is written through a temporary in its folder and
            renamed: it is either the old file or the complete new one.
        MissingExtraError: OCP is not installed.
    """
    out = os.fspath(out_path)
    fmt, schema, units = validate_options(out, schema=schema, units=units)
    report = report if report is not None else Report()
    if isinstance(doc, (str, os.PathLike)):
        doc, read_report = wfbridge.read_lenient(os.fspath(doc))
        report.extend(read_report)
    if workers > 1:
        from .parallel import build as build_parallel

        model = build_parallel(doc, report=report, polygons=polygons,
                               sew_tolerance=sew_tolerance, workers=workers)
    else:
        model = build(doc, report=report, polygons=polygons, sew_tolerance=sew_tolerance)
    try:
        if not any(model.counts().values()):
            raise make_error(Code.BREP_EMPTY, f"no geometry to convert; {out} not written",
                             Location(doc.path or "<string>"), cls=ConversionError)
        if not atomic:
            EXPORTERS[fmt](model, doc, out, schema, units, report)
        else:
            with atomic_path(out) as tmp:
                EXPORTERS[fmt](model, doc, tmp, schema, units, report)
    except WfbridgeError as exc:
        if exc.diagnostic is not None:
            report.add(exc.diagnostic)
        raise
    c = model.counts()
    return ExportSummary(out, fmt, c["faces"], c["shells"], c["solids"], c["edges"],
                         c["vertices"], sum(1 for p in model.parts if p.shapes), len(report),
                         len(report.errors), len(report.warnings), len(report.fixes))
