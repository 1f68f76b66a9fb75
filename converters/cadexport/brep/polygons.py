"""Polygons: ``f`` to planar faces sewn per object (``o``, else the whole file; group
names and materials kept per face) (non-planar ones triangulated with
:func:`wfbridge.geometry.triangulate_polygon`, as the mesh path does), ``l`` to polyline
wires, ``p`` to vertices."""

from __future__ import annotations

from typing import Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import NOWHERE, Code, ConversionError, Location
from wfbridge.geometry import newell_normal, triangulate_polygon

from .context import BuildContext
from .kernel import check_shape, is_kernel_error, kernel_call, plain, shape_key
from .sewing import sew_faces, shells_to_part

__all__ = ["lines_and_points", "polygon_elements", "polygon_faces", "polyline", "sew_polygons"]


def polygon_elements(ctx: BuildContext) -> None:
    """Every ``f``, ``l`` and ``p`` of the document into its part."""
    doc = ctx.doc
    v = doc.v[:, :3]
    by_part: dict[int, list[tuple[Any, str | None, str]]] = {}
    faces = doc.faces
    for e in range(len(faces)):
        state = doc.states[int(faces.state[e])]
        loc = ctx.loc(faces.line[e])
        try:
            made = polygon_faces(ctx, v, faces.element(e)[:, 0], loc)
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
            ctx.report.error(Code.BREP_FACE_INVALID, f"f: {type(exc).__name__}: {exc}; skipped",
                             loc)
            continue
        group = " ".join(state.groups) or "default"
        for face in made:
            by_part.setdefault(ctx.polygon_part_for(state), []).append(
                (face, state.material, group))
    for pi, items in by_part.items():
        part = ctx.parts[pi]
        if len(items) == 1:
            face, material, group = items[0]
            part.add(face, material)
            part.face_names.append((face, group))
            continue
        sew_polygons(ctx, pi, items, ctx.sew_tolerance_or())
    lines_and_points(ctx)


def lines_and_points(ctx: BuildContext) -> None:
    """The document's ``l`` (wires) and ``p`` (vertices) into their parts."""
    doc = ctx.doc
    v = doc.v[:, :3]
    lines = doc.lines
    for e in range(len(lines)):
        state = doc.states[int(lines.state[e])]
        wire = polyline(ctx, v, lines.element(e)[:, 0], ctx.loc(lines.line[e]))
        if wire is not None:
            ctx.parts[ctx.part_for(state)].add(wire, state.material)
    k = ocp()
    b = k.BRep_Builder()
    points = doc.points
    for e in range(len(points)):
        state = doc.states[int(points.state[e])]
        part = ctx.parts[ctx.part_for(state)]
        for i in points.element(e)[:, 0]:
            vert = k.TopoDS_Vertex()
            b.MakeVertex(vert, k.gp_Pnt(*map(float, v[i])), ctx.tol.confusion)
            part.add(vert, state.material)


def sew_polygons(ctx: BuildContext, part_index: int,
                 items: list[tuple[Any, str | None, str]], tol: float) -> None:
    """Sew the planar faces of one object (closed shells become solids); each face
    keeps its material and its group names (``part.face_names``)."""
    k = ocp()
    part = ctx.parts[part_index]
    faces = [f for f, _, _ in items]
    sew = sew_faces(ctx, part, faces, [m for _, m, _ in items], tol, NOWHERE,
                    what="polygon sewing", prefix=f"part {part.label}: ")
    if sew is None:
        part.face_names.extend((f, g) for f, _, g in items)
        return
    mats: dict[int, str | None] = {}
    names: dict[int, str] = {}
    for f, m, g in items:
        new = k.TopoDS.Face_s(sew.Modified(f)) if sew.IsModified(f) else f
        mats[shape_key(new)] = m
        names[shape_key(new)] = g
    result = sew.SewedShape()
    shells_to_part(ctx, part, result, lambda f: mats.get(shape_key(f)), tol, NOWHERE)
    for f in explore(result, k.TopAbs_FACE):
        group = names.get(shape_key(f))
        if group is not None:
            part.face_names.append((k.TopoDS.Face_s(f), group))


def _distinct_corners(ctx: BuildContext, pts: np.ndarray) -> np.ndarray:
    """The corners without repeats (within confusion), the closing repeat included."""
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) > ctx.tol.confusion:
            keep.append(i)
    if len(keep) > 1 and np.linalg.norm(pts[keep[-1]] - pts[keep[0]]) <= ctx.tol.confusion:
        keep.pop()
    return pts[keep]


def polygon_faces(ctx: BuildContext, v: np.ndarray, idx: np.ndarray, loc: Location
                  ) -> list[Any]:
    """Planar faces of one ``f``: itself when planar, else triangles (with a warning)."""
    pts = _distinct_corners(ctx, v[idx])
    if len(pts) < 3 or not np.all(np.isfinite(pts)):
        ctx.report.warning(Code.BREP_FACE_INVALID,
                           "face has fewer than 3 distinct vertices; skipped", loc)
        return []
    normal = newell_normal(pts)
    nn = float(np.linalg.norm(normal))
    size = float(np.linalg.norm(np.ptp(pts, axis=0)))
    if nn <= ctx.tol.brep_tiny or nn <= ctx.tol.brep_polygon_area * size * size:
        ctx.report.warning(Code.BREP_FACE_INVALID, "face has no area; skipped", loc)
        return []
    normal /= nn
    dev = float(np.max(np.abs((pts - pts.mean(axis=0)) @ normal)))
    if dev <= ctx.tol.confusion * max(1.0, size):
        polys = [pts]
    else:
        ctx.report.warning(Code.BREP_POLYGON_NONPLANAR,
                           f"face of {len(pts)} vertices is not planar (deviation "
                           f"{dev:.3g}); triangulated", loc)
        polys = [pts[t] for t in triangulate_polygon(pts, ctx.tol)]
    out = []
    for poly in polys:
        face = _planar_face(ctx, poly, loc)
        if face is not None:
            out.append(face)
    return out


def _planar_face(ctx: BuildContext, pts: np.ndarray, loc: Location) -> Any:
    k = ocp()
    normal = newell_normal(pts)
    nn = float(np.linalg.norm(normal))
    if nn <= ctx.tol.brep_tiny:
        return None
    normal /= nn
    centre = pts.mean(axis=0)
    mp = k.BRepBuilderAPI_MakePolygon()
    for p in pts:
        mp.Add(k.gp_Pnt(*map(float, p)))
    mp.Close()
    if not mp.IsDone():
        ctx.report.warning(Code.BREP_FACE_INVALID, "polygon wire not built; skipped", loc)
        return None
    pln = k.gp_Pln(k.gp_Pnt(*map(float, centre)), k.gp_Dir(*map(float, normal)))
    try:
        mf = kernel_call("f: planar face", loc, k.BRepBuilderAPI_MakeFace, pln, mp.Wire(),
                         True, code=Code.BREP_FACE_INVALID)
    except ConversionError as exc:
        ctx.report.warning(Code.BREP_FACE_INVALID, f"{plain(exc)}; skipped", loc)
        return None
    if not mf.IsDone():
        ctx.report.warning(Code.BREP_FACE_INVALID,
                           f"planar face not built ({mf.Error().name}); skipped", loc)
        return None
    face = mf.Face()
    problems = check_shape(face)
    if problems:
        ctx.report.warning(Code.BREP_FACE_INVALID,
                           f"planar face invalid ({', '.join(problems)}); skipped", loc)
        return None
    return face


def polyline(ctx: BuildContext, v: np.ndarray, idx: np.ndarray, loc: Location) -> Any:
    """The wire of one ``l`` (closed when it ends where it starts), or None."""
    k = ocp()
    pts = [v[idx[0]]]
    for i in idx[1:]:
        if np.linalg.norm(v[i] - pts[-1]) > ctx.tol.confusion:
            pts.append(v[i])
    if len(pts) < 2:
        ctx.report.warning(Code.BREP_CURVE_FAILED,
                           "line has fewer than 2 distinct vertices; skipped", loc)
        return None
    closed = len(pts) > 2 and np.linalg.norm(pts[-1] - pts[0]) <= ctx.tol.confusion
    if closed:
        pts.pop()
    mp = k.BRepBuilderAPI_MakePolygon()
    for p in pts:
        mp.Add(k.gp_Pnt(*map(float, p)))
    if closed:
        mp.Close()
    if not mp.IsDone():
        ctx.report.warning(Code.BREP_CURVE_FAILED, "polyline not built; skipped", loc)
        return None
    return mp.Wire()
