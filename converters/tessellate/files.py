"""A file (or a Document) tessellated and written in the format its output suffix names."""

from __future__ import annotations

import os

import wfbridge
from wfbridge.diagnostics import Report

from ..formats import write_mesh
from .document import tessellate_document
from .options import TessellateOptions
from .results import TessellateSummary


def tessellate_file(source, out_path: str | os.PathLike,
                    options: TessellateOptions | None = None, *,
                    report: Report | None = None, **keywords) -> TessellateSummary:
    """Tessellate an OBJ file (or a Document) and write the result.

    ``.obj`` output is written by :func:`wfbridge.write` (groups, objects, materials,
    vt and vn kept); other extensions (``.ply``, ``.stl``, ``.off``, ``.3mf`` ...)
    by pymeshlab, see :func:`wfbridge.converters.meshlab.save` (the registry is
    :mod:`wfbridge.converters.formats`).

    Args:
        source: a path (read with :func:`wfbridge.read`) or a Document.
        out_path: the file to write; the format comes from the extension.
        options, keywords: as for :func:`tessellate_document`.

    Returns:
        TessellateSummary (``.report`` has the diagnostics: errors for surfaces that
        were left out, MESH_WRITE_FAILED when writing failed).

    Raises:
        ConversionError: the output cannot be written (MESH_WRITE_FAILED).
    """
    report = report if report is not None else Report()
    doc = source if hasattr(source, "items") else wfbridge.read(source)
    tess = tessellate_document(doc, options, report=report, **keywords)
    out = tess.document
    write_mesh(out, out_path, report=report)
    ok = [m for m in tess.surfaces if m is not None]
    return TessellateSummary(str(out_path), len(ok), len(tess.surfaces) - len(ok),
                             len(tess.curves), len(out.v), sum(m.n_triangles for m in ok),
                             len(out.faces), report)
