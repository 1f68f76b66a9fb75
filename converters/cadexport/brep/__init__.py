"""OBJ 3.0 elements to an exact OCCT B-rep (``pip install 'wfbridge[cad]'``).

One pass, :func:`build`, takes a :class:`wfbridge.model.Document` and a report
and returns a :class:`BrepModel`: named parts (one per ``o`` object and ``g``
group set) holding OCCT shapes, and a record of every free-form face.

What maps to what (``docs/step.md`` has the full table):

* ``surf`` -> ``Geom_BSplineSurface`` (rational when weighted) from the exact
  NURBS form (``surface.to_nurbs()``), in the ORIGINAL global parameters;
  one face per trimming region (``surface.regions()``), bounded by the element
  range when the region has no ``trim``.
* loop piece ``u0 u1 curv2`` -> an edge whose p-curve is the exact
  ``Geom2d_BSplineCurve`` of that curv2 restricted to [min, max] (the edge is
  REVERSED when u0 > u1); 3D curves from the p-curves
  (``BRepLib.BuildCurves3d_s``); loops re-oriented when needed (outer CCW,
  holes CW in (u, v)); every face checked with ``BRepCheck_Analyzer``.
* ``scrv`` -> INTERNAL edges of the face, ``sp`` -> INTERNAL vertices; special
  points of a curv2 (1D ``vp``) split the trim edges that use it.
* ``curv`` -> B-spline edges (a wire when ``sp`` splits it).
* ``mg`` merging groups and ``con`` pairs -> ``BRepBuilderAPI_Sewing`` with
  the merge resolution as tolerance; closed shells -> solids.
* polygons: ``f`` -> planar faces sewn per part (non-planar ones triangulated),
  ``l`` -> polyline wires, ``p`` -> vertices.

Nothing here changes OCCT global state. OCCT exceptions are wrapped into
:class:`wfbridge.diagnostics.ConversionError` carrying the element's code and
location; every problem of one element becomes a diagnostic and the rest of the
file still converts.

The package follows the phases of :func:`build`: ``kernel`` (OCCT errors, NURBS to
OCCT geometry, shape queries), ``results`` (what build returns), ``context`` (the
state the phases share), ``faces`` and ``loops`` (surf to trimmed faces), ``pending``
(their checks, a few hundred surfaces at a time), ``curves`` (curv), ``sewing`` (mg
and con) and ``polygons`` (f, l, p). The OCP names come from the one table of the
converters, :mod:`wfbridge.converters.ocp`. Importing the package does not load OCP;
the first conversion does.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import NOWHERE, Code, Report
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance
from wfbridge.upgrade import upgraded

from .batch import prepare_curves3d
from .context import BuildContext, without_gc
from .curves import space_curve
from .kernel import (
    check_shape,
    compound_of,
    count_shapes,
    curve2d_to_occ,
    curve_to_occ,
    is_kernel_error,
    kernel_call,
    surface_to_occ,
)
from .pending import finish_all, finish_if_full, start_surface
from .polygons import polygon_elements
from .results import BrepModel, FaceRecord, Part
from .sewing import sew_freeform

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

#: the old name of :func:`ocp`
occ = ocp

__all__ = [
    "BrepModel",
    "FaceRecord",
    "Part",
    "build",
    "check_shape",
    "compound_of",
    "count_shapes",
    "curve2d_to_occ",
    "curve_to_occ",
    "explore",
    "is_kernel_error",
    "kernel_call",
    "occ",
    "ocp",
    "surface_to_occ",
]


def start_context(doc: Document, report: Report | None, polygons: bool,
                  sew_tolerance: float | None, tolerance: Tolerance, limits: Limits
                  ) -> BuildContext:
    """The build context of a document: OCP present, 2.11 statements upgraded (on a
    copy), the ``con`` splits registered; ``report`` (or a new one) collects."""
    ocp()
    rep = report if report is not None else Report()
    ctx = BuildContext(upgraded(doc, rep), rep, polygons, sew_tolerance, tolerance, limits)
    for c in ctx.doc.connections:
        ctx.register_con_splits(c)
    return ctx


@without_gc
def build(doc: Document, *, report: Report | None = None, polygons: bool = True,
          sew_tolerance: float | None = None, tolerance: Tolerance = DEFAULT,
          limits: Limits = DEFAULT_LIMITS) -> BrepModel:
    """Convert a document to an exact B-rep.

    Args:
        doc: the document (``wfbridge.read(path)``); a 2.11 document is converted
            in its 3.0 form, on a copy (the caller's document is left as it is).
        report: diagnostics are added here (a new Report when None).
        polygons: convert ``f``/``l``/``p`` elements too.
        sew_tolerance: sewing tolerance for every sewing; when None, merging
            groups use their merge resolution and everything else (``con``
            pairs, polygons) ``tolerance.merge * max(1, model size)``.
        tolerance: the project tolerances (the ``brep_*`` fields and ``confusion``,
            ``merge``, ``closure``, ``knot``).
        limits: the sample budgets (the ``brep_*`` fields).

    Returns:
        The :class:`BrepModel`; ``model.report`` is ``report``.

    Raises:
        MissingExtraError: OCP is not installed.
    """
    ctx = start_context(doc, report, polygons, sew_tolerance, tolerance, limits)
    doc = ctx.doc
    prepare_curves3d(ctx)
    for i, surf in enumerate(doc.surfaces):
        start_surface(ctx, i, surf)
        finish_if_full(ctx)
    finish_all(ctx)
    for i, curve in enumerate(doc.curves):
        ctx.guard(f"curv {i + 1}", curve.location, Code.BREP_CURVE_FAILED, space_curve,
                  i, curve)
    ctx.guard("sewing", NOWHERE, Code.BREP_SEW, sew_freeform)
    if polygons:
        ctx.guard("polygons", NOWHERE, Code.BREP_FACE_INVALID, polygon_elements)
    name = "wfbridge"
    if doc.path:
        name = os.path.splitext(os.path.basename(doc.path))[0] or name
    return BrepModel(ctx.parts, ctx.faces, ctx.report, name)
