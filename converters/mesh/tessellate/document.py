"""A whole document: every surface and curve tessellated, seams welded, polygons passed
through, into one polygon document."""

from __future__ import annotations

import dataclasses

import numpy as np

from wfbridge.diagnostics import (
    Code,
    Diagnostic,
    Location,
    MissingExtraError,
    Report,
    WfbridgeError,
    diagnostic_of,
)
from wfbridge.geometry import numpy_quiet, printable
from wfbridge.model import Attribute, Curve, Document, Legacy, PolygonBlock, Surface
from wfbridge.upgrade import upgraded

from .budget import Budget
from .cdt import unique_sorted
from .emit import PolygonCopier, add_triangles, use_state
from .options import TessellateOptions
from .results import SurfaceMesh, Tessellation
from .sampling import element_location, tessellate_curve
from .seams import con_forced, merge_seams, vertex_offsets, weld
from .surface import surface_mesh


def _left_out(exc: Exception, code: Code, location) -> Diagnostic:
    """The error of an element that was left out: the one its exception carries."""
    d = diagnostic_of(exc, code, location)
    return Diagnostic(d.code, d.severity, f"left out: {printable(d.message)}", d.location)


def _surface_meshes(doc: Document, surfaces: list, options: TessellateOptions,
                    report: Report, budget: Budget) -> list[SurfaceMesh | None]:
    """One mesh per surface (None where it failed: reported and left out). Each surface
    gets its share of the document's budget before it is tessellated; once the budget
    is spent, the surfaces left are reported in one error."""
    forced = con_forced(doc, surfaces, options, report) if options.merge else {}
    meshes: list[SurfaceMesh | None] = []
    skipped: list[Location] = []
    for si, s in enumerate(surfaces):
        loc = element_location(s, si + 1)
        m: SurfaceMesh | None = None
        if budget.spent is not None:
            skipped.append(loc)
            meshes.append(None)
            continue
        try:
            budget.check_left(loc)
            limits, field = budget.limits_for(options.limits)
            m = surface_mesh(
                s, loc, stech=options.stech, ctech=options.ctech,
                default_stech=options.default_stech, default_ctech=options.default_ctech,
                forced=forced.get(si, ()), report=report, tol=options.tol,
                limits=limits, budget=budget, budget_field=field)
            budget.charge(m.n_vertices, m.n_triangles, loc)
        except MissingExtraError:
            raise                       # not the surface's fault: no mesh without it
        except (WfbridgeError, ValueError) as exc:
            report.add(_left_out(exc, Code.MESH_TESSELLATION_FAILED, loc))
            m = None
        meshes.append(m)
    if skipped:
        field = budget.spent or "max_document_points"
        report.error(Code.MESH_BUDGET_EXCEEDED,
                     f"{len(skipped)} more surface(s) left out ({skipped[0].element} to "
                     f"{skipped[-1].element}): Limits.{field} is spent", skipped[0])
    return meshes


def _libraries(doc: Document, out: Document) -> None:
    """Carry ``mtllib`` and ``maplib`` over (each name once)."""
    libs: dict[str, list[str]] = {"mtllib": [], "maplib": []}
    for item in doc.iter_items():
        if isinstance(item, Attribute) and item.keyword in libs:
            have = libs[item.keyword]
            have += [str(x) for x in item.values if str(x) not in have]
    for keyword, names in libs.items():
        if names:
            out.set(keyword, *names)


class _Emitter:
    """Builds the polygon document item by item, in the source's order."""

    def __init__(self, doc: Document, meshes: list[SurfaceMesh | None], offsets: np.ndarray,
                 rep: np.ndarray, merged_pts: np.ndarray, options: TessellateOptions,
                 report: Report, budget: Budget):
        self.doc, self.meshes, self.offsets, self.budget = doc, meshes, offsets, budget
        self.rep, self.merged_pts, self.options, self.report = rep, merged_pts, options, report
        self.out = Document()
        self.polygons = PolygonCopier(doc, self.out, options.triangulate, options.tol, report)
        self.outv = np.full(len(rep), -1, dtype=np.int64)  # global mesh vertex -> out v
        self.vertex_maps: list = []
        self.curves: list = []

    def surface(self, item: Surface, si: int) -> None:
        out, m = self.out, self.meshes[si]
        if m is None:
            self.vertex_maps.append(None)
            return
        use_state(out, item.state)
        r = self.rep[np.arange(m.n_vertices) + self.offsets[si]]
        new = unique_sorted(r[self.outv[r] < 0])
        if len(new):
            start, _ = out.add_vertices("v", self.merged_pts[new])
            self.outv[new] = np.arange(start, start + len(new))
        vi = self.outv[r]
        t0, _ = out.add_vertices("vt", m.texcoords)
        n0, _ = out.add_vertices("vn", m.normals)
        tri = m.triangles
        fv = vi[tri]
        ok = (fv[:, 0] != fv[:, 1]) & (fv[:, 1] != fv[:, 2]) & (fv[:, 0] != fv[:, 2])
        tri, fv = tri[ok], fv[ok]
        if len(tri):
            add_triangles(out, np.stack([fv, tri + t0, tri + n0], axis=2))
        self.vertex_maps.append(vi)

    def curve(self, item: Curve, number: int) -> None:
        o = self.options
        loc = element_location(item, number)
        try:
            self.budget.check_left(loc)
            pts, _ = self.budget.share()
            limits = dataclasses.replace(
                o.limits, max_curve_points=max(2, min(o.limits.max_curve_points, pts)),
                max_tech_curve_points=max(2, min(o.limits.max_tech_curve_points, pts)))
            t, p = tessellate_curve(item, ctech=o.ctech, default_ctech=o.default_ctech,
                                    report=self.report, tol=o.tol, limits=limits,
                                    location=loc)
            self.budget.charge(len(p), 0, loc)
        except MissingExtraError:
            raise
        except (WfbridgeError, ValueError) as exc:
            self.report.add(_left_out(exc, Code.MESH_TESSELLATION_FAILED, loc))
            return
        if not np.isfinite(p).all():
            self.report.error(Code.MESH_TESSELLATION_FAILED, "left out: the curve does not "
                              "evaluate to finite points", loc)
            return
        use_state(self.out, item.state)
        # one l per piece: a repeated parameter is a jump of the curve
        cuts = np.nonzero(np.diff(t) == 0)[0] + 1
        if len(cuts) == 0 and _closed(p, o.tol.closure):
            # a closed curve is a closed polyline: its l ends at its start vertex
            start, _ = self.out.add_vertices("v", p[:-1])
            self.out.add_line(np.append(np.arange(start, start + len(p) - 1), start))
            self.curves.append((t, p))
            return
        start, stop = self.out.add_vertices("v", p)
        for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(t)]]),
                        strict=True):
            if b - a >= 2:
                self.out.add_line(np.arange(start + a, start + b))
        self.curves.append((t, p))

    def run(self, surfaces: list) -> None:
        surf_index = {id(s): k for k, s in enumerate(surfaces)}
        n_curves = 0
        for item in list(self.doc.iter_items()):
            if isinstance(item, PolygonBlock):
                self.polygons.copy(item)
            elif isinstance(item, Surface):
                self.surface(item, surf_index[id(item)])
            elif isinstance(item, Curve):
                n_curves += 1
                if self.options.curves:
                    self.curve(item, n_curves)
            elif isinstance(item, Legacy):
                self.report.warning(Code.MESH_TESSELLATION_FAILED,
                                    f"{printable(item.keyword)} could not be upgraded "
                                    "and was left out",
                                    item.location)


@numpy_quiet
def tessellate_document(doc: Document, options: TessellateOptions | None = None, *,
                        report: Report | None = None, **keywords) -> Tessellation:
    """Tessellate every free-form element of a document into a polygon document.

    Args:
        doc: a :class:`wfbridge.Document` (2.11 patches are upgraded on a copy first).
        options: a :class:`TessellateOptions`; its fields can also be given (or
            overridden) as keywords: ``stech``, ``ctech``, ``default_stech``,
            ``default_ctech``, ``triangulate``, ``merge``, ``curves``, ``tol``, ``limits``.
        report: collects diagnostics; a surface that fails is reported with the code
            its error carries (MESH_TESSELLATION_FAILED / MESH_TRIM_FAILED, located at
            the surface or its loop, ``element="surf N"``) and left out.

    Returns:
        Tessellation (``.document`` is the polygon document).

    Raises:
        ValueError: a technique given is not valid.
        TypeError: a keyword that is not an option.
        MissingExtraError: ``pythoncdt`` is not installed.
    """
    opts = TessellateOptions.of(options, **keywords)
    report = report if report is not None else Report()
    doc = upgraded(doc, report)
    surfaces = doc.surfaces
    n_curves = len(doc.curves) if opts.curves else 0
    budget = Budget(opts.limits, len(surfaces) + n_curves)
    meshes = _surface_meshes(doc, surfaces, opts, report, budget)
    originals = [None if m is None else m.copy() for m in meshes]
    if opts.merge:
        offsets, pairs = merge_seams(doc, surfaces, meshes, opts.tol, budget, report)
    else:
        offsets, pairs = vertex_offsets(meshes), []
    rep, merged_pts = weld(meshes, pairs)
    emitter = _Emitter(doc, meshes, offsets, rep, merged_pts, opts, report, budget)
    _libraries(doc, emitter.out)
    emitter.run(surfaces)
    return Tessellation(emitter.out, originals, emitter.curves, emitter.vertex_maps, report)


def tessellate(doc: Document, options: TessellateOptions | None = None, *,
               report: Report | None = None, **keywords) -> Document:
    """Tessellate a document: the polygon :class:`wfbridge.Document`.

    Same arguments as :func:`tessellate_document`.
    """
    return tessellate_document(doc, options, report=report, **keywords).document


def _closed(p: np.ndarray, closure: float) -> bool:
    """Whether a polyline of three points or more ends where it starts, within
    ``closure`` times its extent (Tolerance.closure, the rule of loops and con)."""
    if len(p) < 4:
        return False
    extent = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    return extent > 0 and float(np.linalg.norm(p[-1] - p[0])) <= closure * extent
