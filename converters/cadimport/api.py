"""The public functions of the CAD import: ``read_cad``, ``from_shape``, ``import_cad``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error
from wfbridge.model import Document
from wfbridge.tolerance import DEFAULT, Tolerance

from .builder import DocBuilder, ImportStats, PartSpec
from .sources import FORMATS, read_parts, shape_parts

#: millimetres per unit: STEP and IGES are read in millimetres, then scaled
UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8}


@dataclass
class ImportSummary:
    """What one import wrote (``str()`` is the one-line summary)."""

    path: str
    source: str
    stats: ImportStats
    diagnostics: int
    errors: int
    warnings: int
    mtl: str | None = None

    def __str__(self) -> str:
        s = self.stats
        return (f"{self.path}: {s.faces} of {s.faces_in} faces, {s.shells} shells, "
                f"{s.connections} con, {s.curves2d} curv2, {s.free_edges} curv, "
                f"{s.free_vertices} points in {s.parts} parts; "
                f"{sum(c is not None for c in s.materials.values())} colours; "
                f"{self.diagnostics} diagnostics ({self.errors} errors, "
                f"{self.warnings} warnings)")


def _check(units: str) -> float:
    if units not in UNITS:
        raise ValueError(f"units must be one of {', '.join(UNITS)}, not {units!r}")
    return 1.0 / UNITS[units]


def convert_parts(parts: list[PartSpec], *, path: str, units: str = "mm",
                  tolerance: float | None = None, approximate: bool = False,
                  report: Report | None = None, scale: bool = True,
                  mtllib: str | None = None, tol: Tolerance = DEFAULT
                  ) -> tuple[Document, ImportStats, Report]:
    """The document of a list of parts (the shared core of the public functions).

    ``scale``: the parts are in millimetres and are scaled to ``units`` (STEP, IGES);
    else their numbers are kept (``.brep``, Python shapes: they carry no unit)."""
    factor = _check(units) if scale else 1.0
    report = report if report is not None else Report()
    b = DocBuilder(path=path, units=units, factor=factor, tolerance=tolerance,
                   approximate=approximate, report=report, tol=tol, mtllib=mtllib)
    for part in parts:
        b.add_part(part)
    return b.finish(), b.stats, report


def _format(path: str) -> str:
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise make_error(Code.IMPORT_READ_FAILED,
                         f"{path}: unknown CAD extension (use {', '.join(FORMATS)})",
                         Location(str(path)), cls=ConversionError)
    return fmt


def read_cad(path: str | os.PathLike, *, units: str = "mm", tolerance: float | None = None,
             approximate: bool = False, report: Report | None = None,
             mtllib: str | None = None) -> Document:
    """An OBJ 3.0 document of a STEP (.step/.stp), IGES (.iges/.igs) or OCCT (.brep)
    file: every face an exact ``surf`` with its trims and holes (docs/import.md).

    Args:
        units: the unit of the OBJ numbers (STEP and IGES are converted to it;
            a .brep's numbers are kept).
        tolerance: in the OBJ's units: the merge resolution of every ``mg``
            (default: each shell's largest OCCT tolerance) and the tolerance of
            approximations and computed p-curves.
        approximate: approximate surfaces with no exact NURBS form instead of
            leaving them out (error IMPORT_SURFACE_INEXACT).
        report: collects the diagnostics (default: a new one, kept in ``doc.report``).
        mtllib: write ``mtllib mtllib`` (the library the colours' materials are in).

    Raises:
        ConversionError: IMPORT_READ_FAILED for an unknown extension or a file OCCT
            cannot read. Problems of single faces are diagnostics, never exceptions.
    """
    doc, _, _ = _read(path, units, tolerance, approximate, report, mtllib)
    return doc


def _read(path, units, tolerance, approximate, report, mtllib):
    path = os.fspath(path)
    _check(units)
    fmt = _format(path)
    parts = read_parts(path, fmt)
    doc, stats, report = convert_parts(parts, path=path, units=units, tolerance=tolerance,
                                       approximate=approximate, report=report,
                                       scale=fmt != "brep", mtllib=mtllib)
    if not (stats.faces_in or stats.free_edges or stats.free_vertices):
        raise _no_geometry(path, stats)
    doc.report = report
    return doc, stats, report


def _no_geometry(path: str, stats: ImportStats) -> ConversionError:
    """IMPORT_NO_GEOMETRY: the file has products (or nothing) but no face, edge or
    vertex; the products without a shape are named (external references, empty
    parts)."""
    names = stats.empty_parts
    shown = ", ".join(repr(n) for n in names[:10]) + (" ..." if len(names) > 10 else "")
    why = (f"{len(names)} product(s) without geometry (external references or empty "
           f"parts): {shown}" if names else "no shapes")
    err = make_error(Code.IMPORT_NO_GEOMETRY, f"{path}: nothing to import: {why}",
                     Location(path), cls=ConversionError)
    assert isinstance(err, ConversionError)
    return err


def from_shape(shape, *, units: str = "mm", tolerance: float | None = None,
               approximate: bool = False, report: Report | None = None,
               mtllib: str | None = None) -> Document:
    """An OBJ 3.0 document of an OCP ``TopoDS_Shape``, a build123d shape or compound
    (children with labels and colours: an assembly) or a cadquery Workplane, Shape or
    Assembly. The numbers are kept as they are (``units`` names them). Options as
    :func:`read_cad`."""
    _check(units)
    doc, _, report = convert_parts(shape_parts(shape), path="<shape>", units=units,
                                   tolerance=tolerance, approximate=approximate,
                                   report=report, scale=False, mtllib=mtllib)
    doc.report = report
    return doc


def write_mtl(path: str | os.PathLike, materials: dict) -> None:
    """A .mtl with one ``newmtl`` per material, ``Kd`` its sRGB colour (the mapping
    ``wfbridge export`` reads back)."""
    from wfbridge.atomic import atomic_open

    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("# wfbridge import: colours of the CAD file, Kd in sRGB\n")
        for name, rgb in materials.items():
            if rgb is None:
                fh.write(f"newmtl {name}\n# no colour\n\n")
            else:
                r, g, b = rgb
                fh.write(f"newmtl {name}\nKd {r!r} {g!r} {b!r}\n\n")


def import_cad(in_path: str | os.PathLike, out_path: str | os.PathLike, *,
               units: str = "mm", tolerance: float | None = None, approximate: bool = False,
               report: Report | None = None) -> ImportSummary:
    """Read a CAD file and write it as OBJ 3.0 (``wfbridge.write`` through
    ``wfbridge.atomic``), with a .mtl beside it when the file has colours.

    Raises:
        ConversionError: IMPORT_READ_FAILED (see :func:`read_cad`).
        ObjFileError: OUTPUT_IS_INPUT when ``out_path`` is the input, FILE_UNWRITABLE.
    """
    import wfbridge
    from wfbridge.atomic import atomic_path

    in_path, out_path = os.fspath(in_path), os.fspath(out_path)
    if os.path.exists(out_path) and os.path.samefile(in_path, out_path):
        from wfbridge.diagnostics import ObjFileError

        raise make_error(Code.OUTPUT_IS_INPUT, f"{out_path} is the input file",
                         Location(out_path), cls=ObjFileError)
    from wfbridge.atomic import final_name

    # named after the final OBJ (a command may hand this function a temporary path)
    mtl = str(Path(final_name(out_path)).with_suffix(".mtl"))
    doc, stats, report = _read(in_path, units, tolerance, approximate, report,
                               os.path.basename(mtl))
    if stats.materials:
        write_mtl(mtl, stats.materials)
    with atomic_path(out_path) as tmp:
        wfbridge.write(doc, tmp)
    return ImportSummary(out_path, in_path, stats, len(report), len(report.errors),
                         len(report.warnings), mtl if stats.materials else None)



def read_cad_coloured(path: str | os.PathLike, *, units: str = "mm",
                      tolerance: float | None = None, approximate: bool = False,
                      report: Report | None = None, mtllib: str | None = None
                      ) -> tuple[Document, dict]:
    """:func:`read_cad` and the colours of its materials ({name: (r, g, b) or None}),
    for a caller that writes the .mtl itself (``wfbridge tessellate part.step``)."""
    doc, stats, _ = _read(path, units, tolerance, approximate, report, mtllib)
    return doc, dict(stats.materials)
