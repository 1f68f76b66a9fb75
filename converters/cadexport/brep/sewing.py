"""Sewing: faces of one merging group (``mg``) or joined by a checked ``con`` are sewn
with ``BRepBuilderAPI_Sewing``; closed shells become solids."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import Code, ConversionError, Location
from wfbridge.geometry import UnionFind, point_polyline_distance

from .context import BuildContext, LoopError, SurfaceGeom
from .kernel import is_kernel_error, kernel_call, max_tolerance, reemit, shape_key
from .results import FaceRecord, Part, lost_message, sewing_lost

__all__ = ["check_con", "sew_faces", "sew_freeform", "sew_into", "shells_to_part"]


def _clusters(ctx: BuildContext) -> dict[int, list[FaceRecord]]:
    """The faces grouped by what joins their surfaces: a merging group or a ``con``."""
    surfaces = ctx.doc.surfaces
    uf = UnionFind(len(surfaces))
    first_of_group: dict[int, int] = {}
    for i, s in enumerate(surfaces):
        g = s.state.merge_group
        if g:
            if g in first_of_group:
                uf.union(i, first_of_group[g])
            else:
                first_of_group[g] = i
    for c in ctx.doc.connections:
        if check_con(ctx, c):
            g1 = surfaces[c.surf1].state.merge_group
            g2 = surfaces[c.surf2].state.merge_group
            if g1 and g2 and g1 != g2:
                ctx.report.warning(
                    Code.BREP_SEW,
                    f"con joins surf {c.surf1 + 1} (merging group {g1}) and surf "
                    f"{c.surf2 + 1} (merging group {g2}); different merging groups are "
                    "never sewn", c.location)
                continue
            uf.union(c.surf1, c.surf2)
    clusters: dict[int, list[FaceRecord]] = {}
    for rec in ctx.faces:
        clusters.setdefault(uf.find(rec.surface), []).append(rec)
    return clusters


def sew_freeform(ctx: BuildContext) -> None:
    """Sew faces of one merging group or joined by ``con``; closed shells -> solids."""
    surfaces = ctx.doc.surfaces
    res = {i: float(s.state.merge_resolution) for i, s in enumerate(surfaces)
           if s.state.merge_group}
    for recs in _clusters(ctx).values():
        members = {r.surface for r in recs}
        part = ctx.parts[recs[0].part]
        if len(members) == 1 and (len(recs) < 2 or recs[0].surface not in ctx.split):
            # one surface (maybe several trimming regions): nothing to sew
            for r in recs:
                part.add(r.face, r.material)
            continue
        if ctx.sew_tolerance is not None:
            tol = float(ctx.sew_tolerance)
        else:
            given = [res[m] for m in members if res.get(m, 0.0) > 0]
            tol = max(given) if given else ctx.tol.merge * max(1.0, ctx.model_size)
        sew_into(ctx, part, recs, tol, surfaces[min(members)].location)


def sew_faces(ctx: BuildContext, part: Part, faces: list[Any], materials: list[str | None],
              tol: float, where: Location, what: str = "sewing", prefix: str = "") -> Any:
    """Sew ``faces``; the sewing (for ``Modified`` and ``SewedShape``), or None when it
    failed or lost faces: then they are added to ``part`` unsewn, with a BREP_SEW error
    whose message starts with ``prefix``."""
    k = ocp()
    sew = k.BRepBuilderAPI_Sewing(tol)
    for f in faces:
        sew.Add(f)
    try:
        kernel_call(what, where, sew.Perform, code=Code.BREP_SEW)
        lost = sewing_lost(sew, sew.SewedShape(), faces)
        if lost:
            ctx.report.error(Code.BREP_SEW, prefix + lost_message(tol, lost, len(faces)), where)
    except ConversionError as exc:
        reemit(ctx.report, exc, Code.BREP_SEW, where, "; faces kept unsewn", prefix)
        lost = len(faces)
    if lost:
        for f, m in zip(faces, materials, strict=True):
            part.add(f, m)
        return None
    return sew


def sew_into(ctx: BuildContext, part: Part, recs: list[FaceRecord], tol: float,
             where: Location) -> None:
    """Sew the faces of ``recs`` into ``part``; updates each record's face."""
    k = ocp()
    sew = sew_faces(ctx, part, [r.face for r in recs], [r.material for r in recs], tol, where)
    if sew is None:
        return
    by_face = {}
    for r in recs:
        new = r.face
        if sew.IsModified(r.face):
            new = k.TopoDS.Face_s(sew.Modified(r.face))
        r.face = new
        r.tolerance = max_tolerance(new)
        by_face[shape_key(new)] = r

    def material_of(f: Any) -> str | None:
        r = by_face.get(shape_key(f))
        return r.material if r is not None else None

    shells_to_part(ctx, part, sew.SewedShape(), material_of, tol, where)


def _solid_or_shell(shell: Any, faces: list[Any]) -> Any:
    """A closed shell of several faces as an oriented solid, else the shell."""
    k = ocp()
    if len(faces) > 1 and k.BRep_Tool.IsClosed_s(shell):
        try:
            ms = k.BRepBuilderAPI_MakeSolid(shell)
            if ms.IsDone():
                solid = ms.Solid()
                if k.BRepLib.OrientClosedSolid_s(solid):
                    return solid
        except Exception as exc:
            if not is_kernel_error(exc):
                raise
    return shell


def shells_to_part(ctx: BuildContext, part: Part, result: Any,
                   material_of: Callable[[Any], str | None], tol: float,
                   where: Location) -> None:
    """The shells (solids when closed) and loose faces of a sewn shape into ``part``."""
    k = ocp()
    shells = explore(result, k.TopAbs_SHELL)
    loose = explore(result, k.TopAbs_FACE, k.TopAbs_SHELL)
    for sh in shells:
        shell = k.TopoDS.Shell_s(sh)
        faces = [k.TopoDS.Face_s(f) for f in explore(shell, k.TopAbs_FACE)]
        shape = _solid_or_shell(shell, faces)
        mats = [material_of(f) for f in faces]
        if len(set(mats)) == 1:
            part.add(shape, mats[0])
        else:
            part.add(shape, None)
            part.face_materials.extend((f, m) for f, m in zip(faces, mats, strict=True)
                                       if m is not None)
    for f in loose:
        face = k.TopoDS.Face_s(f)
        part.add(face, material_of(face))
    if len(shells) == 0 and len(loose) > 1:
        ctx.report.warning(Code.BREP_SEW,
                           f"sewing with tolerance {tol:g} joined none of {len(loose)} faces",
                           where)


# --------------------------------------------------------------------------- con


def check_con(ctx: BuildContext, c: Any) -> bool:
    """Check a ``con``: both sides map to the same 3D curve within tolerance."""
    what = (f"con {c.surf1 + 1} {c.q0_1:g} {c.q1_1:g} {c.curve1 + 1} "
            f"{c.surf2 + 1} {c.q0_2:g} {c.q1_2:g} {c.curve2 + 1}")

    def refuse(why: str) -> bool:
        ctx.report.warning(Code.BREP_CON_MISMATCH, f"{what}: {why}", c.location)
        return False

    surfaces = ctx.doc.surfaces
    if not (0 <= c.surf1 < len(surfaces) and 0 <= c.surf2 < len(surfaces)):
        return refuse("surface does not exist")
    for q0, q1 in ((c.q0_1, c.q1_1), (c.q0_2, c.q1_2)):
        if q0 == q1:
            return refuse(f"empty range {q0:g}..{q1:g}; not joined")
    s1 = ctx.surface_geom(c.surf1)
    s2 = ctx.surface_geom(c.surf2)
    if s1 is None or s2 is None:
        return refuse("a surface could not be converted; not joined")
    try:
        nc1, _ = ctx.curve2d(c.curve1)
        nc2, _ = ctx.curve2d(c.curve2)
    except LoopError as exc:
        return refuse(f"{exc}; not joined")
    for nc, q0, q1 in ((nc1, c.q0_1, c.q1_1), (nc2, c.q0_2, c.q1_2)):
        lo, hi = nc.range
        eps = ctx.tol.brep_parameter * max(1.0, abs(lo), abs(hi))
        if min(q0, q1) < lo - eps or max(q0, q1) > hi + eps:
            return refuse(f"{q0:g}..{q1:g} leaves the curv2 range {lo:g}..{hi:g}; not joined")
    a = _con_points(s1, nc1, c.q0_1, c.q1_1, ctx.limits.brep_con_samples)
    bpts = _con_points(s2, nc2, c.q0_2, c.q1_2, ctx.limits.brep_con_reference_samples)
    state = surfaces[c.surf1].state
    tol = ctx.sew_tolerance_or(state.merge_resolution if state.merge_group else 0.0)
    d_ends = max(float(np.linalg.norm(a[0] - bpts[0])), float(np.linalg.norm(a[-1] - bpts[-1])))
    d_mid = float(np.max(point_polyline_distance(a, bpts)))
    if d_ends > tol or d_mid > tol:
        return refuse(f"the two sides are {max(d_ends, d_mid):.3g} apart "
                      f"(tolerance {tol:.3g}); not joined")
    return True


def _con_points(s: SurfaceGeom, nc: Any, q0: float, q1: float, m: int) -> np.ndarray:
    uv = np.asarray(nc.evaluate(np.linspace(q0, q1, m)))[:, :2]
    return np.asarray(s.ns.evaluate(uv[:, 0], uv[:, 1])).reshape(-1, 3)


