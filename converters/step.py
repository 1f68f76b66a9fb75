"""STEP, IGES and .brep writers for the exact B-rep of an OBJ document.

    from wfbridge.converters import step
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

import os
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import wfbridge
from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    Report,
    WfbridgeError,
    make_error,
)

from .brep import BrepModel, Part, build, count_shapes, explore, is_kernel_error, ocp
from .mtl import material_colours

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
    "write_iges",
    "write_step",
]

#: schema option -> ``write.step.schema`` value
SCHEMAS = {"AP203": "AP203", "AP214": "AP214IS", "AP242": "AP242DIS"}

#: units option -> (STEP/IGES unit name, metres per unit)
UNITS = {
    "mm": ("MM", 0.001),
    "cm": ("CM", 0.01),
    "m": ("M", 1.0),
    "in": ("INCH", 0.0254),
    "inch": ("INCH", 0.0254),
    "ft": ("FT", 0.3048),
    "foot": ("FT", 0.3048),
}

# Interface_Static and the messenger are process-wide: one writer at a time per process
# (threads of a dask worker, for example), so that no write sees another's settings.
_GLOBAL_LOCK = threading.RLock()

FORMATS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges",
           ".brep": "brep", ".brp": "brep"}


# --------------------------------------------------------------------------- global settings


def _init_controllers() -> None:
    """Register the STEP and IGES controllers (their statics exist only afterwards)."""
    ocp()
    from OCP.IGESControl import IGESControl_Controller
    from OCP.STEPCAFControl import STEPCAFControl_Controller
    from OCP.STEPControl import STEPControl_Controller

    STEPControl_Controller.Init_s()
    STEPCAFControl_Controller.Init_s()
    IGESControl_Controller.Init_s()


def static_values(names: Iterable[str]) -> dict[str, Any]:
    """Current values of ``Interface_Static`` settings (None for unknown names)."""
    _init_controllers()
    from OCP.Interface import Interface_ParamType, Interface_Static

    out: dict[str, Any] = {}
    for name in names:
        if not Interface_Static.IsPresent_s(name):
            out[name] = None
            continue
        kind = Interface_Static.Static_s(name).Type()
        if kind in (Interface_ParamType.Interface_ParamInteger,
                    Interface_ParamType.Interface_ParamEnum,
                    Interface_ParamType.Interface_ParamLogical):
            out[name] = Interface_Static.IVal_s(name)
        elif kind == Interface_ParamType.Interface_ParamReal:
            out[name] = Interface_Static.RVal_s(name)
        else:
            out[name] = Interface_Static.CVal_s(name)
    return out


def _set_static(name: str, value: Any) -> None:
    from OCP.Interface import Interface_Static

    if isinstance(value, bool):
        value = int(value)
    if isinstance(value, int):
        ok = Interface_Static.SetIVal_s(name, value)
    elif isinstance(value, float):
        ok = Interface_Static.SetRVal_s(name, value)
    else:
        ok = Interface_Static.SetCVal_s(name, str(value))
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
    ocp()
    from OCP.Message import Message, Message_Gravity

    with _GLOBAL_LOCK:
        printers = list(Message.DefaultMessenger_s().Printers())
        saved = [p.GetTraceLevel() for p in printers]
        try:
            for p in printers:
                p.SetTraceLevel(Message_Gravity.Message_Fail)
            yield
        finally:
            for p, level in zip(printers, saved, strict=True):
                p.SetTraceLevel(level)


# --------------------------------------------------------------------------- XCAF


def _colour(rgb: tuple[float, float, float]) -> Any:
    from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor

    r, g, b = (min(1.0, max(0.0, float(x))) for x in rgb)
    # Kd values are written to STEP as they are in the .mtl: sRGB, as build123d does
    return Quantity_Color(r, g, b, Quantity_TypeOfColor.Quantity_TOC_sRGB)


def _part_compound(part: Part, keep_internal: bool) -> Any:
    """The part's shapes; with ``keep_internal``, plus copies of the INTERNAL edges and
    vertices of its faces (``scrv``, ``sp``) as free edges and vertices."""
    comp = part.compound()
    if not keep_internal:
        return comp
    k = ocp()
    extra = []
    for face in explore(comp, k.TopAbs_FACE):
        for e in explore(face, k.TopAbs_EDGE):
            if e.Orientation() == k.TopAbs_INTERNAL:
                extra.append(e.Oriented(k.TopAbs_FORWARD))
        for v in explore(face, k.TopAbs_VERTEX, k.TopAbs_EDGE):
            if v.Orientation() == k.TopAbs_INTERNAL:
                extra.append(v.Oriented(k.TopAbs_FORWARD))
    if not extra:
        return comp
    b = k.BRep_Builder()
    for sh in extra:
        b.Add(comp, sh)
    return comp


def make_xcaf(model: BrepModel, colours: Mapping[str, tuple[float, float, float]],
              units: str = "mm", keep_internal: bool = True) -> Any:
    """An XCAF document of a B-rep model: named parts, colours, the length unit.

    Structure: a root assembly named after the document; under it one
    assembly per ``o`` object (named by it) holding that object's parts; parts
    of elements before any ``o`` hang from the root. Each part is a compound
    named by its group names. A part whose shapes share one material gets that
    colour; otherwise each shape (or face of a sewn shell) is coloured as a
    sub-shape.

    STEP and IGES have no internal edges or vertices inside a face, and OCCT's
    writers drop them; with ``keep_internal`` (default) the special curves
    (``scrv``) and points (``sp``) embedded in faces are also added to their part
    as free edges and vertices, so that they reach the file.

    Returns:
        TDocStd_Document.
    """
    ocp()
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

    _, metres = UNITS[units]
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app = XCAFApp_Application.GetApplication_s()
    # not app.NewDocument(): through OCP its Handle& output is a *new* document that
    # stays registered (open) in the process-wide application and is never used;
    # InitDocument sets up the XCAF tools on our own, unregistered document.
    app.InitDocument(doc)
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, metres)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ctool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    shapes.SetAutoNaming_s(False)

    def name(label: Any, text: str) -> None:
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(text))

    root = shapes.NewShape()
    name(root, model.name)
    objects: dict[str, Any] = {}
    surf = XCAFDoc_ColorType.XCAFDoc_ColorSurf
    curv = XCAFDoc_ColorType.XCAFDoc_ColorCurv
    gen = XCAFDoc_ColorType.XCAFDoc_ColorGen
    for part in model.parts:
        if not part.shapes:
            continue
        label = shapes.AddShape(_part_compound(part, keep_internal), False, False)
        name(label, part.name)
        parent = root
        if part.object is not None:
            if part.object not in objects:
                ob = shapes.NewShape()
                name(ob, part.object)
                objects[part.object] = ob
                comp = shapes.AddComponent(root, ob, TopLoc_Location())
                name(comp, part.object)
            parent = objects[part.object]
        comp = shapes.AddComponent(parent, label, TopLoc_Location())
        name(comp, part.name)
        mat = part.material
        if mat is not None:
            if mat in colours:
                c = _colour(colours[mat])
                ctool.SetColor(label, c, gen)
                ctool.SetColor(label, c, surf)
                ctool.SetColor(label, c, curv)
            continue
        for shape, m in list(zip(part.shapes, part.materials, strict=True)) + part.face_materials:
            if m is None or m not in colours:
                continue
            sub = shapes.AddSubShape(label, shape)
            if sub.IsNull():
                continue
            c = _colour(colours[m])
            ctool.SetColor(sub, c, surf)
            ctool.SetColor(sub, c, curv)
    shapes.UpdateAssemblies()
    return doc


def close_xcaf(doc: Any) -> None:
    """Close an XCAF document of :func:`make_xcaf` in the process-wide application
    (else every export leaves one open: a leak in long-lived workers)."""
    from OCP.XCAFApp import XCAFApp_Application

    app = XCAFApp_Application.GetApplication_s()
    try:
        if doc.IsOpened():
            app.Close(doc)
    except Exception:  # noqa: BLE001 - closing never hides the export's own outcome
        pass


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
    call, a writer on a new work session (made under the settings), colours and names on,
    the checked transfer, the write. Returns the writer's ``Write`` status."""
    from OCP.XSControl import XSControl_WorkSession

    with interface_static(settings), quiet_messenger():
        writer = make_writer(XSControl_WorkSession())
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
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_StepModelType

    unit, _ = UNITS[units]
    settings = {
        "write.step.schema": SCHEMAS[schema],
        "write.step.unit": unit,
        "write.surfacecurve.mode": 1,     # write p-curves
        "write.precision.mode": 1,        # uncertainty = the greatest tolerance
    }
    status = _write_xcaf("STEP", xcaf, path, settings,
                         lambda session: STEPCAFControl_Writer(session, False),
                         STEPControl_StepModelType.STEPControl_AsIs)
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise _failure(f"STEP write failed ({status.name})", path)


def _has_geometry(xcaf: Any) -> bool:
    """True when a free shape of the XCAF document has a vertex."""
    from OCP.TDF import TDF_LabelSequence
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    tool = XCAFDoc_DocumentTool.ShapeTool_s(xcaf.Main())
    free = TDF_LabelSequence()
    tool.GetFreeShapes(free)
    return any(count_shapes(tool.GetShape_s(free.Value(i)), ocp().TopAbs_VERTEX) > 0
               for i in range(1, free.Length() + 1))


def write_iges(xcaf: Any, path: str, *, units: str = "mm") -> None:
    """Write an XCAF document to IGES (faces as B-rep, names and colours).

    Raises:
        ConversionError: BREP_WRITE_FAILED when the transfer or the write fails.
    """
    _init_controllers()
    from OCP.IGESCAFControl import IGESCAFControl_Writer

    unit, _ = UNITS[units]
    settings = {"write.iges.unit": unit, "write.iges.brep.mode": 1}
    if not _write_xcaf("IGES", xcaf, path, settings,
                       lambda session: IGESCAFControl_Writer(session, False)):
        empty = not _has_geometry(xcaf)
        raise _failure("IGES write failed" + (" (the document has no geometry)" if empty
                                              else ""), path)


def write_brep(shape: Any, path: str) -> None:
    """Write a shape to OCCT's native .brep format (no names or colours).

    Raises:
        ConversionError: BREP_WRITE_FAILED when the write fails.
    """
    ocp()
    from OCP.BRepTools import BRepTools

    try:
        ok = BRepTools.Write_s(shape, os.fspath(path))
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
                f"{self.edges} edges, {self.vertices} vertices in {self.parts} parts; "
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
           polygons: bool = True, report: Report | None = None) -> ExportSummary:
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
            :func:`wfbridge.converters.brep.build`); None uses the merge resolutions.
        polygons: also convert ``f``/``l``/``p`` elements.
        report: diagnostics go here (a new Report when None).

    Returns:
        ExportSummary (``str()`` gives a one-line summary).

    Raises:
        ValueError: unknown extension, schema or units.
        ConversionError: BREP_WRITE_FAILED when the writer fails (also in the report).
        MissingExtraError: OCP is not installed.
    """
    out = os.fspath(out_path)
    fmt, schema, units = validate_options(out, schema=schema, units=units)
    report = report if report is not None else Report()
    if isinstance(doc, (str, os.PathLike)):
        doc, read_report = wfbridge.read_lenient(os.fspath(doc))
        report.extend(read_report)
    model = build(doc, report=report, polygons=polygons, sew_tolerance=sew_tolerance)
    try:
        EXPORTERS[fmt](model, doc, out, schema, units, report)
    except ConversionError as exc:
        if exc.diagnostic is not None:
            report.add(exc.diagnostic)
        raise
    c = model.counts()
    return ExportSummary(out, fmt, c["faces"], c["shells"], c["solids"], c["edges"],
                         c["vertices"], sum(1 for p in model.parts if p.shapes), len(report),
                         len(report.errors), len(report.warnings), len(report.fixes))
