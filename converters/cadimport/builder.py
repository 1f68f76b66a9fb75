"""CAD parts to an OBJ 3.0 document: faces to ``surf``, wires to trim loops,
shared edges to ``con``, shells to merging groups, names and colours to state.

The shape of each part goes through OCCT's ``BRepBuilderAPI_NurbsConvert``
(a ``BRepTools_Modifier``: topology and edge sharing are kept), which turns every
surface into a ``Geom_BSplineSurface`` with ``GeomConvert`` (exact for planes,
quadrics, tori, surfaces of revolution and extrusion of conics and B-splines,
B-spline and Bezier surfaces; infinite surfaces are cut to the face's (u, v)
bounds) and recomputes the p-curves in the new parameters. The data are then
written exactly as they are (shortest round-trip floats).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import Code, Location, Report
from wfbridge.model import Document, Loop, Piece
from wfbridge.tolerance import DEFAULT, Tolerance

from . import geometry as g
from .deferred import DeferredDocument


@dataclass(eq=False)
class PartSpec:
    """One part to import: its shape (located), names and colours.

    ``object`` becomes ``o``, ``name`` becomes ``g``; ``colour`` (sRGB 0..1) the
    material of the part, ``face_colours`` [(face, rgb)] overrides it per face."""

    shape: object
    name: str | None = None
    object: str | None = None
    colour: tuple[float, float, float] | None = None
    face_colours: list = field(default_factory=list)


@dataclass
class ImportStats:
    """Counts and figures of one import (see ``ImportSummary``)."""

    parts: int = 0
    faces_in: int = 0
    faces: int = 0
    shells: int = 0
    curves2d: int = 0
    connections: int = 0
    free_edges: int = 0
    free_vertices: int = 0
    approximated: int = 0
    skipped: int = 0
    tolerance_in: float = 0.0
    tolerance_out: float = 0.0
    materials: dict = field(default_factory=dict)
    empty_parts: list = field(default_factory=list)   # names of parts without a shape


def clean_name(name: str | None, what: str, report: Report, where: str) -> str | None:
    """A name as OBJ can hold it: white space and '#' become '_' (with a warning)."""
    if name is None:
        return None
    text = "_".join(name.replace("#", "_").split())
    if not text:
        return None
    if text != name:
        report.warning(Code.IMPORT_NAME_CHANGED,
                       f"{what} name {name!r} written as {text!r} (OBJ names hold no white "
                       "space or '#')", Location(where))
    return text


class DocBuilder:
    """Builds one :class:`Document` from :class:`PartSpec` values (see module doc)."""

    def __init__(self, *, path: str, units: str, factor: float, tolerance: float | None,
                 approximate: bool, report: Report, tol: Tolerance = DEFAULT,
                 mtllib: str | None = None):
        self.path = path
        self.factor = float(factor)
        self.tolerance = tolerance
        self.approximate = approximate
        self.report = report
        self.tol = tol
        self.doc = DeferredDocument()
        self.stats = ImportStats()
        self.doc.comment(f"wfbridge import of {path}; units: {units} "
                         "(OBJ carries no units)")
        self.mtllib = mtllib
        self._mg = 0
        self._face_no = 0
        self._surfaces = 0
        self._curves2d = 0
        # edge index (per part) -> [(surface, curv2, q0, q1)]
        self._edge_uses: dict[tuple[int, int], list[tuple[int, int, float, float]]] = {}

    def finish(self) -> Document:
        """The document (vertices first, then the statements in order). Every face
        read is written or reported: faces neither written nor left out with a
        diagnostic are an IMPORT_NOT_CONVERTED error (a bug, never silent)."""
        s = self.stats
        lost = s.faces_in - s.faces - s.skipped
        if lost > 0:
            self.report.error(Code.IMPORT_NOT_CONVERTED,
                              f"{lost} of {s.faces_in} faces read were neither written nor "
                              "reported", self.where())
        return self.doc.build()

    # -- helpers -------------------------------------------------------------------
    def where(self, element: str = "") -> Location:
        return Location(self.path, 0, 0, element=element)

    def use_material(self, name: str | None) -> None:
        """``usemtl`` when the material changes; an uncoloured element after a
        coloured one gets ``default`` (a material with no colour in the .mtl)."""
        current = self.doc.material
        if name is None:
            if current is None or current == "default":
                return
            name = "default"
            if name not in self.stats.materials:
                self._register("default", None)
        if name != current:
            self.doc.set("usemtl", name)

    def _register(self, name: str, rgb) -> None:
        if not self.stats.materials and self.mtllib:
            self.doc.set("mtllib", self.mtllib)
        self.stats.materials[name] = rgb

    def material(self, rgb) -> str | None:
        if rgb is None:
            return None
        rgb = tuple(float(min(1.0, max(0.0, c))) for c in rgb)
        for name, value in self.stats.materials.items():
            if value == rgb:
                return name
        base = "colour_" + "".join(f"{round(c * 255):02x}" for c in rgb)
        name, n = base, 1
        while name in self.stats.materials:
            n += 1
            name = f"{base}_{n}"
        self._register(name, rgb)
        return name

    # -- parts ---------------------------------------------------------------------
    def add_part(self, part: PartSpec) -> None:
        k = ocp()
        if part.shape is None:
            self.stats.empty_parts.append(part.name or "(unnamed)")
            return
        self.stats.parts += 1
        name = clean_name(part.name, "part", self.report, self.path) or "default"
        obj = clean_name(part.object, "object", self.report, self.path)
        mat = self.material(part.colour)
        self.doc.use(groups=[name], object=obj)
        shape = part.shape
        faces_in = explore(shape, k.TopAbs_FACE)
        self.stats.faces_in += len(unique(faces_in))
        if faces_in:
            before = _max_tolerance(shape)
            self.stats.tolerance_in = max(self.stats.tolerance_in, before)
            converted, modified = self.convert(shape)
            if converted is None:
                self.stats.skipped += len(unique(faces_in))
            else:
                after = _max_tolerance(converted)
                self.stats.tolerance_out = max(self.stats.tolerance_out, after)
                if after > before * (1.0 + DEFAULT.import_growth):
                    self.report.warning(
                        Code.IMPORT_PCURVE_COMPUTED,
                        f"part {name}: p-curves recomputed on the B-spline surfaces need a "
                        f"larger edge tolerance: {before:.3g} -> {after:.3g}", self.where())
                self.faces_of(shape, converted, modified, part, mat)
        self.use_material(mat)
        self.free_edges(shape)
        self.free_vertices(shape)

    def convert(self, shape):
        k = ocp()
        try:
            nc = k.BRepBuilderAPI_NurbsConvert(shape, True)
            converted = nc.Shape()
        except Exception as exc:
            from wfbridge.converters.cadexport.brep import is_kernel_error

            if not is_kernel_error(exc):
                raise
            self.report.error(Code.IMPORT_NOT_CONVERTED,
                              f"NurbsConvert failed on a part: {exc}; its faces are left out",
                              self.where())
            return None, None
        return converted, nc.ModifiedShape

    def faces_of(self, shape, converted, modified, part: PartSpec, mat: str | None) -> None:
        k = ocp()
        self._edge_uses = {}
        emap = k.TopTools_IndexedMapOfShape()
        k.TopExp.MapShapes_s(converted, k.TopAbs_EDGE, emap)
        colours = [(f, self.material(rgb)) for f, rgb in part.face_colours]
        groups = [(s, explore(s, k.TopAbs_FACE)) for s in unique(explore(shape, k.TopAbs_SHELL))]
        groups.append((None, explore(shape, k.TopAbs_FACE, k.TopAbs_SHELL)))
        for shell, faces in groups:
            if not faces:
                continue
            if shell is not None:
                self._mg += 1
                self.stats.shells += 1
                res = self.tolerance if self.tolerance is not None else \
                    max(_max_tolerance(modified(shell)), self.tol.confusion) * self.factor
                self.doc.set("mg", self._mg, float(res))
            elif self._mg:
                self.doc.set("mg", "off")
            for face in faces:
                face = k.TopoDS.Face_s(face)
                self.use_material(next((m for f, m in colours if f.IsSame(face)), mat))
                self.guarded(self.face, face, k.TopoDS.Face_s(modified(face)), emap)
        self.connections()

    def guarded(self, fn, *args) -> None:
        """``fn(*args)``; an OCCT exception becomes an IMPORT_NOT_CONVERTED error for
        that face or edge (the rest of the model is converted)."""
        from wfbridge.converters.cadexport.brep import is_kernel_error

        try:
            fn(*args)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            self.stats.skipped += 1
            self.report.error(Code.IMPORT_NOT_CONVERTED,
                              f"OCCT failed ({type(exc).__name__}: {exc}); left out",
                              self.where(f"face {self._face_no}"))

    def finite(self, what: str, where: Location, *arrays) -> bool:
        """True when every number is finite; else an IMPORT_NOT_FINITE error (the
        element is left out: ``nan`` and ``inf`` are never written)."""
        for arr in arrays:
            if arr is not None and not np.all(np.isfinite(np.asarray(arr, dtype=float))):
                self.report.error(Code.IMPORT_NOT_FINITE,
                                  f"a {what} with a nan or infinite number: left out", where)
                return False
        return True

    # -- one face ------------------------------------------------------------------
    def face(self, orig, conv, emap) -> None:
        k = ocp()
        self._face_no += 1
        where = self.where(f"face {self._face_no}")
        reversed_ = orig.Orientation() == k.TopAbs_REVERSED
        fwd = k.TopoDS.Face_s(conv.Oriented(k.TopAbs_FORWARD))
        data = self.surface_data(orig, fwd, where)
        if data is not None and not self.finite(
                "surface", where, data.poles, data.weights, data.knots_u, data.knots_v,
                data.range):
            data = None
        if data is None:
            self.stats.skipped += 1
            return
        loops: list[Loop] = []
        uses: list[tuple[tuple[int, int], int, float, float]] = []
        outer_curves: list[g.CurveData] | None = None
        outer = k.BRepTools.OuterWire_s(fwd)
        for wire in explore(fwd, k.TopAbs_WIRE):
            special = self.special_curves(wire, fwd, reversed_, where)
            if special is not None:
                loops.extend(special)
                continue
            kind = "trim" if wire.IsSame(outer) else "hole"
            found = self.wire_pieces(k.TopoDS.Wire_s(wire), fwd, reversed_, emap, uses, where)
            if found is None:
                self.stats.skipped += 1
                return
            pieces, curves, _ = found
            if kind == "trim":
                outer_curves = curves
            if pieces:
                # the outer wire is the trim, written before the holes whatever
                # OCCT's wire order (docs/reference.md 5.10: holes belong to the
                # trim before them; holes before any trim cut the whole range)
                loops.insert(0 if kind == "trim" else len(loops), Loop(kind, pieces))
        if reversed_:
            # u and v swap: the normal flips to the face's side, the loops run the
            # other way round; reverse them so that outer loops stay counter-clockwise
            # (the curv2 coordinates were swapped as they were written)
            data = data.transposed()
            loops = [Loop(lp.kind, [Piece(p.u1, p.u0, p.curve) for p in reversed(lp.pieces)])
                     for lp in loops]
        s0, s1, t0, t1 = data.range
        eps = self.tol.closure * float(np.hypot(s1 - s0, t1 - t0))
        if (outer_curves is not None and data.covers_natural_range(eps)
                and on_range_boundary(outer_curves, data.range, self.tol)):
            # the outer loop is the boundary of the whole surface: the surface untrimmed
            # is the same face, its range sides the exact boundary (degenerate sides at
            # poles included); holes, if any, are cut from the range. The curv2 of its
            # edges stay in the file for the con statements. A trim that only lies on
            # its own (u, v) box inside a larger surface is kept as a trim
            loops = [lp for lp in loops if lp.kind != "trim"]
        self.write_surface(data, loops, self.special_points(fwd, reversed_))
        for edge, c2, q0, q1 in uses:
            self._edge_uses.setdefault(edge, []).append((self._surfaces - 1, c2, q0, q1))
        self.stats.faces += 1

    def surface_data(self, orig, fwd, where: Location) -> g.SurfaceData | None:
        k = ocp()
        surf_orig = k.BRep_Tool.Surface_s(orig)
        if surf_orig is None:
            mesh = k.BRep_Tool.Triangulation_s(orig, k.TopLoc_Location()) is not None
            self.report.error(Code.IMPORT_NO_SURFACE,
                              "a face without a surface" + (
                                  " (triangles only: a STEP TRIANGULATED_FACE or a mesh)"
                                  if mesh else "") + ": left out", where)
            return None
        bounds = k.BRepTools.UVBounds_s(fwd)
        reason = g.inexact_reason(surf_orig)
        if reason is not None:
            if not self.approximate:
                self.report.error(Code.IMPORT_SURFACE_INEXACT,
                                  f"{reason}: left out (approximate=True / --approximate "
                                  "writes an approximation)", where)
                return None
            tol3d = self.tol.import_approx if self.tolerance is None else \
                self.tolerance / self.factor      # in the CAD model's units
            data = g.approximate_surface(surf_orig, bounds, tol3d)
            if data is None:
                self.report.error(Code.IMPORT_SURFACE_INEXACT,
                                  f"{reason}: OCCT found no approximation within {tol3d}",
                                  where)
                return None
            self.stats.approximated += 1
            self.report.warning(Code.IMPORT_SURFACE_INEXACT,
                                f"{reason}: approximated, error {data.approximated:.3g}", where)
            return data
        surf = k.BRep_Tool.Surface_s(fwd)
        if surf is None or g.type_name(surf) != "Geom_BSplineSurface":
            what = "no surface" if surf is None else f"a {g.type_name(surf)}"
            self.report.error(Code.IMPORT_NOT_CONVERTED,
                              f"NurbsConvert left {what}: left out", where)
            return None
        base = surf_orig.BasisSurface() if g.type_name(surf_orig) == \
            "Geom_RectangularTrimmedSurface" else surf_orig
        data = g.bspline_surface(surf, bounds)
        if g.type_name(base) == "Geom_BezierSurface" and len(np.unique(data.knots_u)) == 2 \
                and len(np.unique(data.knots_v)) == 2:
            data.kind = "bezier"
        return data

    def wire_pieces(self, wire, face, reversed_: bool, emap, uses: list, where: Location
                    ) -> tuple[list[Piece], list[g.CurveData], bool] | None:
        """The loop of one wire: one curv2 per edge, run backwards for a REVERSED
        edge. A closed edge (one vertex) becomes two pieces of its curv2, split at
        the middle of the edge's range, so that every piece has two end points."""
        k = ocp()
        pieces: list[Piece] = []
        curves: list[g.CurveData] = []
        any_degenerate = False
        ex = k.BRepTools_WireExplorer(wire, face)
        while ex.More():
            edge = ex.Current()
            ex.Next()
            c2 = self.pcurve(edge, face, where)
            if c2 is None:
                return None
            data, c2d, first, last = c2
            if not self.finite("p-curve", where, data.poles, data.weights, data.knots,
                               data.range):
                return None
            if reversed_:
                data = data.swapped()
            index = self.write_curve2d(data)
            curves.append(data)
            a, b = data.range
            cuts = [a, b]
            degenerate = k.BRep_Tool.Degenerated_s(edge)
            any_degenerate = any_degenerate or degenerate
            if not degenerate and k.TopExp.FirstVertex_s(edge).IsSame(
                    k.TopExp.LastVertex_s(edge)):
                cuts = [a, g.curve_parameter(data, c2d, 0.5 * (first + last)), b]
            spans = list(zip(cuts[:-1], cuts[1:], strict=True))
            if edge.Orientation() == k.TopAbs_REVERSED:
                pieces.extend(Piece(q1, q0, index) for q0, q1 in reversed(spans))
            else:
                pieces.extend(Piece(q0, q1, index) for q0, q1 in spans)
            if not degenerate:
                e = emap.FindIndex(edge)
                uses.extend(((e, n), index, q0, q1) for n, (q0, q1) in enumerate(spans))
        return pieces, curves, any_degenerate

    def special_curves(self, wire, face, reversed_: bool, where: Location
                       ) -> list[Loop] | None:
        """A wire of INTERNAL / EXTERNAL edges (what the export makes of ``scrv``):
        one ``scrv`` per edge, or None for an ordinary wire."""
        k = ocp()
        edges = [k.TopoDS.Edge_s(e) for e in explore(wire, k.TopAbs_EDGE)]
        inside = (k.TopAbs_INTERNAL, k.TopAbs_EXTERNAL)
        if not edges or any(e.Orientation() not in inside for e in edges):
            return None
        loops = []
        for edge in edges:
            found = self.pcurve(edge, face, where)
            if found is None or not self.finite("special curve", where, found[0].poles,
                                                found[0].weights, found[0].knots,
                                                found[0].range):
                continue
            data = found[0].swapped() if reversed_ else found[0]
            index = self.write_curve2d(data)
            loops.append(Loop("scrv", [Piece(data.range[0], data.range[1], index)]))
        return loops

    def special_points(self, face, reversed_: bool):
        """References of ``vp`` rows for the INTERNAL vertices of a face (``sp``)."""
        k = ocp()
        uv = []
        for vertex in explore(face, k.TopAbs_VERTEX, k.TopAbs_EDGE):
            if vertex.Orientation() == k.TopAbs_INTERNAL:
                p = k.BRep_Tool.Parameters_s(k.TopoDS.Vertex_s(vertex), face)
                uv.append((p.Y(), p.X()) if reversed_ else (p.X(), p.Y()))
        return self.doc.rows("vp", uv) if uv else None

    def pcurve(self, edge, face, where: Location):
        """(CurveData, first, last) of the edge's p-curve on the face; one is computed
        (ShapeFix_Edge) when the edge has none, with the achieved tolerance reported."""
        k = ocp()
        c2 = k.BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
        if c2 is None:
            fixer = k.ShapeFix_Edge()
            tol = self.tol.confusion if self.tolerance is None else self.tolerance / self.factor
            fixer.FixAddPCurve(edge, face, False, tol)
            c2 = k.BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
            if c2 is None:
                self.report.error(Code.IMPORT_PCURVE_COMPUTED,
                                  "an edge has no p-curve and none could be computed: "
                                  "face left out", where)
                return None
            self.report.warning(Code.IMPORT_PCURVE_COMPUTED,
                                "an edge had no p-curve: computed, edge tolerance "
                                f"{k.BRep_Tool.Tolerance_s(edge):.3g}", where)
        first, last = k.BRep_Tool.Range_s(edge, face)
        return g.curve2d(c2, first, last), c2, first, last

    # -- writing ---------------------------------------------------------------------
    def write_curve2d(self, data: g.CurveData) -> int:
        rows = data.poles if data.weights is None else \
            np.column_stack([data.poles, data.weights])
        refs = self.doc.rows("vp", rows)
        self.doc.call("add_curve2d", "bspline", int(data.degree), refs, data.knots,
                      rational=data.weights is not None)
        self._curves2d += 1
        self.stats.curves2d += 1
        return self._curves2d - 1

    def write_surface(self, data: g.SurfaceData, loops: list[Loop], points=None) -> None:
        pts = data.poles.transpose(1, 0, 2).reshape(-1, 3) * self.factor
        rational = data.weights is not None
        rows = pts if data.weights is None else \
            np.column_stack([pts, data.weights.T.reshape(-1)])
        refs = self.doc.rows("v", rows)
        pu, pv = data.knots_u, data.knots_v
        if data.kind == "bezier":
            pu, pv = pu[[0, -1]], pv[[0, -1]]
        self.doc.call("add_surface", data.kind, data.degree, refs, pu, pv, data.range,
                      rational=rational, trims=loops, special_points=points)
        self._surfaces += 1

    def connections(self) -> None:
        """``con`` for every edge used exactly twice (two faces, or a seam)."""
        for uses in self._edge_uses.values():
            if len(uses) != 2:
                continue
            (s1, c1, a1, b1), (s2, c2, a2, b2) = uses
            self.doc.call("add_connect", s1, a1, b1, c1, s2, a2, b2, c2)
            self.stats.connections += 1

    # -- free edges and vertices ---------------------------------------------------
    def free_edges(self, shape) -> None:
        k = ocp()
        for edge in unique(explore(shape, k.TopAbs_EDGE, k.TopAbs_FACE)):
            edge = k.TopoDS.Edge_s(edge)
            if k.BRep_Tool.Degenerated_s(edge):
                continue
            c3 = k.BRep_Tool.Curve_s(edge, 0.0, 0.0)
            if c3 is None:
                continue
            first, last = k.BRep_Tool.Range_s(edge)
            data = g.curve3d(c3, first, last)
            if not self.finite("free edge", self.where(), data.poles, data.weights,
                               data.knots, data.range):
                continue
            rows = data.poles * self.factor
            if data.weights is not None:
                rows = np.column_stack([rows, data.weights])
            refs = self.doc.rows("v", rows)
            self.doc.call("add_curve", "bspline", int(data.degree), refs, data.knots,
                          data.range, rational=data.weights is not None)
            self.stats.free_edges += 1

    def free_vertices(self, shape) -> None:
        k = ocp()
        for vertex in unique(explore(shape, k.TopAbs_VERTEX, k.TopAbs_EDGE)):
            p = k.BRep_Tool.Pnt_s(k.TopoDS.Vertex_s(vertex))
            if not self.finite("free vertex", self.where(), (p.X(), p.Y(), p.Z())):
                continue
            refs = self.doc.rows("v", [[p.X() * self.factor, p.Y() * self.factor,
                                        p.Z() * self.factor]])
            self.doc.call("add_points", refs)
            self.stats.free_vertices += 1


def on_range_boundary(curves: list[g.CurveData], rng, tol: Tolerance) -> bool:
    """True when every curve lies on one side of the (u, v) range rectangle (its
    control points within ``tol.closure`` times the range diagonal of that side)."""
    s0, s1, t0, t1 = rng
    eps = tol.closure * float(np.hypot(s1 - s0, t1 - t0))
    for c in curves:
        u, v = c.poles[:, 0], c.poles[:, 1]
        if not any(bool(np.all(np.abs(x - side) <= eps))
                   for x, side in ((u, s0), (u, s1), (v, t0), (v, t1))):
            return False
    return True


def _max_tolerance(shape) -> float:
    k = ocp()
    return float(k.ShapeAnalysis_ShapeTolerance().Tolerance(shape, 1))


def unique(shapes: list) -> list:
    """The shapes without repeats (``IsSame``: same TShape and location)."""
    out: list = []
    seen: dict[int, list] = {}
    for s in shapes:
        bucket = seen.setdefault(hash(s), [])
        if any(s.IsSame(o) for o in bucket):
            continue
        bucket.append(s)
        out.append(s)
    return out
