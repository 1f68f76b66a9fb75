"""A file (or a Document) tessellated and written in the format its output suffix names."""

from __future__ import annotations

import os

import wfbridge
from wfbridge.atomic import refuse_overwrite_of_input
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error
from wfbridge.geometry import numpy_quiet

from ..formats import write_mesh
from .document import tessellate_document
from .options import TessellateOptions
from .results import TessellateSummary


@numpy_quiet
def tessellate_file(source, out_path: str | os.PathLike,
                    options: TessellateOptions | None = None, *,
                    report: Report | None = None, **keywords) -> TessellateSummary:
    """Tessellate an OBJ file (or a Document) and write the result.

    ``.obj`` output is written by :func:`wfbridge.write` (groups, objects, materials,
    vt and vn kept); other extensions (``.ply``, ``.stl``, ``.off``, ``.3mf`` ...)
    by pymeshlab, see :func:`wfbridge.converters.mesh.meshlab.save` (the registry is
    :mod:`wfbridge.converters.mesh.formats`).

    Args:
        source: a path (read with :func:`wfbridge.read`) or a Document.
        out_path: the file to write; the format comes from the extension.
        options, keywords: as for :func:`tessellate_document`.

    Returns:
        TessellateSummary (``.report`` has the diagnostics: errors for surfaces that
        were left out, MESH_WRITE_FAILED when writing failed).

    The output is written all or nothing (a temporary beside it, renamed over it), and
    only when there is something in it.

    Raises:
        ObjFileError: the output is the input (OUTPUT_IS_INPUT, a usage error).
        ConversionError: the output cannot be written (MESH_WRITE_FAILED); the input has
            nothing to convert, or every element of it was left out
            (MESH_NOTHING_TO_CONVERT, nothing written).
    """
    report = report if report is not None else Report()
    input_path = getattr(source, "path", None) if hasattr(source, "items") else source
    if input_path:
        refuse_overwrite_of_input(out_path, [input_path])    # never replace the exact input
    doc = source if hasattr(source, "items") else wfbridge.read(source)
    tess = tessellate_document(doc, options, report=report, **keywords)
    out = tess.document
    if len(out.faces) == 0 and len(out.lines) == 0 and len(out.points) == 0:
        named = source if not hasattr(source, "items") else "<document>"
        where = Location(str(getattr(doc, "path", None) or named))
        why = (f"every element was left out ({len(report.errors)} error(s), the first: "
               f"{report.errors[0]})" if report.errors
               else "it has no surfaces, curves or polygons")
        raise make_error(Code.MESH_NOTHING_TO_CONVERT, f"nothing to tessellate: {why}; "
                         f"{out_path} was not written", where, cls=ConversionError)
    if getattr(out, "path", None) is None:  # its mtllib resolves beside the input
        out.path = getattr(doc, "path", None)
    write_mesh(out, out_path, report=report)
    ok = [m for m in tess.surfaces if m is not None]
    return TessellateSummary(str(out_path), len(ok), len(tess.surfaces) - len(ok),
                             len(tess.curves), len(out.v), sum(m.n_triangles for m in ok),
                             len(out.faces), report)
