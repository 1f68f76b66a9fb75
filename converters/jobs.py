"""One file's work per verb, shared by ``wfbridge VERB`` and ``wfbridge batch VERB``.

Each job is ``job(in_path, out_path, options, report=None) -> dict`` with the keys
``report`` (a :class:`Report`), ``details`` (JSON-ready, for the batch report) and
``result`` (the converter's own result, for the command line; never sent back
from a worker). ``options`` is a plain dict (it crosses process boundaries); a
missing key takes the same default on the command line and in a batch:

* reading (every job that reads OBJ): ``root``, ``allow_outside_root``,
  ``allow_csh`` (see :func:`wfbridge.read`) and ``strict``. OBJ input is read
  leniently (every problem reported, the rest converted); ``strict`` refuses a
  file at its first error. ``clean`` reads meshes strictly in any case.
* ``upgrade``: ``inline_calls``.
* ``export``: ``schema``, ``units``, ``sew_tolerance``, ``polygons``, ``workers``
  (processes building the faces of one file; default 1).
* ``tessellate``: ``stech``, ``ctech``, ``default_stech``, ``default_ctech``,
  ``triangulate``, ``merge``.
* ``clean``: ``steps``, ``skip``, ``merge_tolerance``, ``max_hole_size``,
  ``non_manifold_method``.

``validate_*(options, suffix)`` checks the options once, before any file runs,
and raises :class:`OptionError` (a ValueError) for a bad one: a usage error, not
a failure of each file.
Engines are imported inside the jobs, so importing this module stays cheap.
"""

from __future__ import annotations

import os

from wfbridge.diagnostics import (
    Code,
    MissingExtraError,
    ObjFileError,
    Report,
    WfbridgeError,
    make_error,
)

__all__ = [
    "READER_OPTIONS",
    "OptionError",
    "clean",
    "export",
    "read_input",
    "reader_options",
    "tessellate",
    "upgrade",
    "validate_clean",
    "validate_export",
    "validate_tessellate",
]

class OptionError(WfbridgeError, ValueError):
    """An option refused before any work (OPTION_INVALID): a usage error."""


def option_error(message: str) -> OptionError:
    """The error for a bad option (code OPTION_INVALID, no location in a file)."""
    exc = make_error(Code.OPTION_INVALID, message, cls=OptionError)
    assert isinstance(exc, OptionError)
    return exc


#: The option keys passed on to :func:`wfbridge.read` / :func:`wfbridge.read_lenient`.
READER_OPTIONS = ("root", "allow_outside_root", "allow_csh")

_EXPORT_KEYS = ("schema", "units", "sew_tolerance", "polygons", "workers")
_TESSELLATE_KEYS = ("stech", "ctech", "default_stech", "default_ctech", "triangulate", "merge")
_CLEAN_KEYS = ("steps", "skip", "merge_tolerance", "max_hole_size", "non_manifold_method")


def reader_options(options: dict) -> dict:
    """The reader's keyword arguments among ``options`` (those that are set)."""
    return {k: options[k] for k in READER_OPTIONS if options.get(k)}


def read_input(path: str, options: dict, report: Report | None = None):
    """Read an OBJ file by the one read policy: (document or None, report).

    Lenient by default; with ``options["strict"]`` the first error of a readable
    file is the one entry of the report and the document is None.

    Raises:
        ObjFileError: the file itself cannot be read (missing, refused, not a file).
    """
    from wfbridge.reader import read, read_lenient

    report = report if report is not None else Report()
    opts = reader_options(options)
    if not options.get("strict"):
        doc, rep = read_lenient(path, **opts)
        report.extend(rep)
        return doc, report
    try:
        doc = read(path, **opts)
    except ObjFileError as exc:
        d = exc.diagnostic
        if d is None or d.location.line == 0:
            raise  # the file itself cannot be read
        report.add(d)  # a failed call inside a readable file is an error of that file
        return None, report
    except WfbridgeError as exc:
        if exc.diagnostic is not None:
            report.add(exc.diagnostic)
        return None, report
    report.extend(doc.report)
    return doc, report


def _picked(options: dict, keys: tuple[str, ...]) -> dict:
    return {k: options[k] for k in keys if options.get(k) is not None}


#: the document budgets a command line may raise (option key -> Limits field)
BUDGET_KEYS = {"max_points": "max_document_points", "max_triangles": "max_document_triangles",
               "max_seconds": "max_document_seconds"}


def budget_limits(options: dict):
    """The Limits for a job: the defaults with the budgets the options raise."""
    from dataclasses import replace

    from wfbridge.limits import DEFAULT_LIMITS

    changes = {field: options[key] for key, field in BUDGET_KEYS.items()
               if options.get(key) is not None}
    return replace(DEFAULT_LIMITS, **changes) if changes else DEFAULT_LIMITS


# --------------------------------------------------------------------------- upgrade


def upgrade(in_path: str, out_path: str | None, options: dict,
            report: Report | None = None) -> dict:
    """Upgrade 2.11 statements and write canonical 3.0 (``out_path`` None: no file;
    the document is ``result``)."""
    from wfbridge.upgrade import upgrade as upgrade_document
    from wfbridge.writer import write

    doc, report = read_input(in_path, options, report)
    if doc is None:
        return {"report": report, "result": None}
    upgrade_document(doc, report)
    if out_path is not None:
        write(doc, out_path, inline_calls=bool(options.get("inline_calls")))
    return {"report": report, "result": doc}


# --------------------------------------------------------------------------- export


def _step_module():
    try:
        from .cadexport import step
    except ImportError as exc:  # the B-rep side or OCP is missing
        raise make_error(Code.EXTRA_MISSING,
                         f"export needs the cad extra: pip install 'wfbridge[cad]' ({exc})",
                         cls=MissingExtraError) from exc
    return step


def validate_export(options: dict, suffix: str, output: str | None = None) -> None:
    """Refuse an unknown output format, schema or units (OptionError); ``output`` is the
    output as the user named it (a batch has only the suffix)."""
    try:
        step = _step_module()
    except MissingExtraError:  # reported per file by export()
        return
    try:
        step.check_options(output or f"*{suffix}", schema=options.get("schema") or "AP214",
                           units=options.get("units") or "mm")
    except ValueError as exc:
        raise option_error(str(exc)) from exc


def export(in_path: str, out_path: str, options: dict, report: Report | None = None) -> dict:
    """Exact B-rep: STEP, IGES or .brep by the suffix of ``out_path``."""
    step = _step_module()
    doc, report = read_input(in_path, options, report)
    if doc is None:
        return {"report": report, "result": None}
    # out_path is the temporary of the command's (or the batch's) own atomic write
    summary = step.export(doc, out_path, report=report, atomic=False,
                          **_picked(options, _EXPORT_KEYS))
    return {"report": report, "details": {"summary": str(summary)}, "result": summary}


# --------------------------------------------------------------------------- tessellate


def validate_tessellate(options: dict, suffix: str, output: str | None = None) -> None:
    """Refuse a technique that does not parse (OptionError naming the option)."""
    from .mesh.tessellate import parse_technique

    for kind in ("stech", "ctech", "default_stech", "default_ctech"):
        value = options.get(kind)
        if isinstance(value, str):
            try:
                parse_technique(value, kind.replace("default_", ""))
            except ValueError as exc:
                raise option_error(f"--{kind.replace('_', '-')}: {exc}") from exc


def tessellate(in_path: str, out_path: str, options: dict,
               report: Report | None = None) -> dict:
    """Free-form to polylines and triangles, written as .obj or a pymeshlab format."""
    from .mesh.tessellate import tessellate_file

    if os.path.splitext(str(in_path))[1].lower() in CAD_EXTENSIONS:
        return _tessellate_cad(in_path, out_path, options, report)
    doc, report = read_input(in_path, options, report)
    if doc is None:
        return {"report": report, "result": None}
    res = tessellate_file(doc, out_path, report=report, limits=budget_limits(options),
                          **_picked(options, _TESSELLATE_KEYS))
    return {"report": report, "result": res,
            "details": {"surfaces": res.surfaces, "left_out": res.failed,
                        "triangles": res.triangles, "vertices": res.vertices}}


def _tessellate_cad(in_path: str, out_path: str, options: dict,
                    report: Report | None) -> dict:
    """A STEP, IGES or BRep file straight to a mesh: imported exactly in memory
    (docs/import.md), then tessellated; its colours become materials (a .mtl beside an
    OBJ output, named after it; glTF carries them inside)."""
    import shutil
    import tempfile

    from wfbridge.atomic import atomic_path, final_name

    from . import cadimport
    from .mesh.tessellate import tessellate_file

    report = report if report is not None else Report()
    final = final_name(out_path)
    mtl_name = os.path.splitext(os.path.basename(final))[0] + ".mtl"
    with tempfile.TemporaryDirectory(prefix=".wfbridge-cad-") as tmp:
        inner = Report()
        doc, colours = cadimport.read_cad_coloured(in_path, report=inner, mtllib=mtl_name)
        mtl = os.path.join(tmp, mtl_name)
        if colours:
            cadimport.write_mtl(mtl, colours)
        doc.path = os.path.join(tmp, os.path.basename(str(in_path)) + ".obj")
        try:
            res = tessellate_file(doc, out_path, report=inner,
                                  limits=budget_limits(options),
                                  **_picked(options, _TESSELLATE_KEYS))
        except WfbridgeError as exc:
            raise _relocated_error(exc, doc.path, str(in_path)) from None
        finally:
            _relocate(inner, doc.path, str(in_path), report)
        if colours and final.lower().endswith(".obj"):
            target = os.path.join(os.path.dirname(final), mtl_name)
            if not (os.path.exists(target) and os.path.samefile(target, in_path)):
                with atomic_path(target) as dst:
                    shutil.copyfile(mtl, dst)
    return {"report": report, "result": res,
            "details": {"surfaces": res.surfaces, "left_out": res.failed,
                        "triangles": res.triangles, "vertices": res.vertices,
                        "mtl": mtl_name if colours else None}}


def _relocated_error(exc: WfbridgeError, temporary: str, source: str) -> WfbridgeError:
    """``exc`` located at the CAD file, not at the intermediate OBJ."""
    from wfbridge.diagnostics import Location

    d = exc.diagnostic
    if d is None:
        return exc
    where = d.location
    if where.path == temporary:
        where = Location(source, 0, 0, where.element)
    return make_error(d.code, d.message.replace(temporary, source), where, cls=type(exc))


def _relocate(found: Report, temporary: str, source: str, report: Report) -> None:
    """The diagnostics of ``found`` into ``report``, those located in the intermediate
    OBJ at the CAD file instead (by element: its lines are not the user's)."""
    from dataclasses import replace

    from wfbridge.diagnostics import Location

    for d in found.since((0, 0, 0)):
        if d.location.path == temporary:
            d = replace(d, location=Location(source, 0, 0, d.location.element))
        report.add(d)


# --------------------------------------------------------------------------- clean


def validate_clean(options: dict, suffix: str, output: str | None = None) -> None:
    """Refuse an unknown clean-up step name (OptionError)."""
    from .mesh.meshlab import STEP_NAMES

    named = set(options.get("steps") or ()) | set(options.get("skip") or ())
    unknown = named - set(STEP_NAMES)
    if unknown:
        raise option_error(f"unknown clean step(s): {', '.join(sorted(unknown))}; "
                         f"steps are {', '.join(STEP_NAMES)}")


def _clean_source(in_path: str, options: dict):
    """The path itself, or (with reader options) the OBJ read with them, free-form
    tessellated as :func:`meshlab.load` does."""
    ropts = reader_options(options)
    if not ropts or not str(in_path).lower().endswith(".obj"):
        return in_path
    from wfbridge.reader import read

    from .mesh.tessellate import tessellate as tessellate_document

    doc = read(in_path, **ropts)
    return tessellate_document(doc) if (doc.surfaces or doc.curves) else doc


def clean(in_path: str, out_path: str | None, options: dict,
          report: Report | None = None) -> dict:
    """The pymeshlab clean-up pipeline (``out_path`` None: nothing written)."""
    from .mesh.meshlab import clean as clean_mesh

    report = report if report is not None else Report()
    # a progress callback comes from the single-file command only (batch options
    # cross process boundaries and carry none)
    res = clean_mesh(_clean_source(in_path, options), out_path, report=report,
                     progress=options.get("progress"), **_picked(options, _CLEAN_KEYS))
    return {"report": report, "result": res,
            "details": {"steps": {s.name: s.describe() for s in res.steps},
                        "manifold": res.after.manifold, "genus": res.after.genus,
                        "volume": res.after.volume}}


# --------------------------------------------------------------------------- import

#: the CAD files ``batch import`` picks up in folders
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
_IMPORT_KEYS = ("units", "tolerance", "approximate")


def validate_import(options: dict, suffix: str, output: str | None = None) -> None:
    """Refuse an output that is not .obj, unknown units or a bad tolerance."""
    if suffix not in ("", ".obj"):
        raise option_error(f"import writes OBJ: the output must be .obj, not {suffix!r}")
    units = options.get("units")
    if units is not None and units.lower() not in ("mm", "cm", "m", "in", "ft"):
        raise option_error(f"--units: {units!r} is not one of mm, cm, m, in, ft")
    tol = options.get("tolerance")
    if tol is not None and not (isinstance(tol, float | int) and tol > 0):
        raise option_error(f"--tolerance: {tol!r} must be a positive number")


def import_cad(in_path: str, out_path: str, options: dict,
               report: Report | None = None) -> dict:
    """CAD (STEP, IGES, BRep) to exact OBJ 3.0 free-form, with a .mtl for colours."""
    try:
        from . import cadimport
    except ImportError as exc:  # pragma: no cover - the cad extra is missing
        raise make_error(Code.EXTRA_MISSING,
                         f"import needs the cad extra: pip install 'wfbridge[cad]' ({exc})",
                         cls=MissingExtraError) from exc
    report = report if report is not None else Report()
    picked = _picked(options, _IMPORT_KEYS)
    if "units" in picked:
        picked["units"] = picked["units"].lower()
    summary = cadimport.import_cad(in_path, out_path, report=report, **picked)
    return {"report": report, "result": summary,
            "details": {"faces": summary.stats.faces, "mtl": summary.mtl}}
