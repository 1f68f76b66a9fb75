"""``surf`` to trimmed faces: one face per trimming region, checked (and repaired by
ShapeFix where it can), with the ``scrv`` and ``sp`` of the surface embedded."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import Code, ConversionError, FreeformError, make_error

from .clip import clipped_faces
from .context import BuildContext, LoopError, PendingSurface, SurfaceGeom
from .jumps import split_surface, surface_jumps
from .kernel import (
    at,
    check_shape,
    children,
    is_kernel_error,
    kernel_call,
    max_tolerance,
    plain,
    reemit,
    surface_to_occ,
)
from .loops import _split_pieces, loop_pieces, loop_wire, pieces_wire
from .reparam import refine_surface
from .results import FaceRecord
from .seam import seam_faces

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Loop, Surface

__all__ = ["region_face", "region_shape", "settle_face", "special_records",
           "split_surface_faces", "surface_faces"]


def surface_faces(ctx: BuildContext, index: int, el: Surface) -> None:
    """The faces of surface ``index`` (one per trimming region), built and queued in
    ``ctx.pending``: their check, their ``scrv`` and ``sp`` and their records come in
    :func:`.pending.finish_pending`. A surface with discontinuities goes to
    :func:`split_surface_faces`."""
    try:
        ns = ctx.surface_nurbs(index)
    except FreeformError:
        ns = None                      # ctx.surface_geom reports it
    if ns is not None and ctx.jumps_cache.get(index, None) is not False and \
            any(surface_jumps(ns, ctx.tol)):
        split_surface_faces(ctx, index, el, ns)
        return
    rec = ctx.surface_geom(index)
    if rec is None:
        return
    part = ctx.part_for(el.state)
    built: list[tuple[Any, int, bool, tuple[int, int, int]]] = []
    for r, (outer, holes) in enumerate(el.regions()):
        across = seam_faces(ctx, index, el, rec, r, outer, holes, curves3d)  # seam.py
        if across is not None:
            built.extend((f, r, True, ctx.report.counts()) for f in across)  # checked there
            continue
        face = region_shape(ctx, index, el, rec, r, outer, holes)
        if face is not None:
            built.append((face, r, False, ctx.report.counts()))
    if built:
        ctx.pending.append(PendingSurface(index, el, ctx.report, rec, part, built))


def special_records(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom, part: int,
                    built: list[tuple[Any, int]]) -> None:
    """The ``scrv`` and ``sp`` of surface ``index`` embedded in its checked faces
    ``built`` ((face, region)), and their records into ``ctx.faces``."""
    faces = [f for f, _ in built]
    try:
        n_sc, n_sp = embed_specials(ctx, index, el, rec, faces)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"surf {index + 1}: special curves/points skipped: "
                           f"{type(exc).__name__}: {exc}", el.location)
        n_sc, n_sp = [0] * len(faces), [0] * len(faces)
    for (_, r), face, sc, sp in zip(built, faces, n_sc, n_sp, strict=True):
        ctx.faces.append(FaceRecord(face, index, r, el.location, max_tolerance(face), part,
                                    el.state.material, sc, sp))


def split_surface_faces(ctx: BuildContext, index: int, el: Surface, ns: Any) -> None:
    """A surface whose segments do not join: one exact B-spline piece per cell between
    the jumps (a located BREP_DISCONTINUOUS warning names them), a face per cell for an
    untrimmed region, the trimmed face on the one cell that holds all of a region's
    loops (a region whose loops cross a jump is an error: not split yet). The faces of
    the cells are sewn where they meet (``ctx.split``)."""
    what = f"surf {index + 1}"
    where = at(el.location, what)
    ju, jv = surface_jumps(ns, ctx.tol)
    names = [f"u={t:.17g}" for t in ju] + [f"v={t:.17g}" for t in jv]
    cells = []
    try:
        for box, piece in split_surface(ns, ctx.tol):
            geom = kernel_call(f"{what}: Geom_BSplineSurface", where, surface_to_occ, piece,
                               ctx.tol)
            refine_surface(geom, ctx.limits.brep_surface_refine, ctx.tol)
            poles = np.asarray(piece.poles).reshape(-1, 3)
            size = max(float(np.linalg.norm(np.ptp(poles, axis=0))), ctx.tol.brep_tiny)
            cells.append((box, SurfaceGeom(piece, geom, size, where)))
    except (FreeformError, ConversionError) as exc:
        ctx.report.error(Code.BREP_SURFACE_FAILED,
                         f"{what} cannot become B-spline surfaces: {plain(exc)}", el.location)
        return
    ctx.report.warning(Code.BREP_DISCONTINUOUS,
                       f"{what}: discontinuous at {', '.join(names)}; written as "
                       f"{len(cells)} exact faces, sewn where they meet", el.location)
    if el.special_curves or len(el.special_points):
        ctx.report.warning(Code.BREP_DISCONTINUOUS,
                           f"{what}: special curves and points of a discontinuous surface "
                           "are not embedded; skipped", el.location)
    part = ctx.part_for(el.state)
    records: list[FaceRecord] = []
    try:
        for r, (outer, holes) in enumerate(el.regions()):
            targets = cells if outer is None and not holes else \
                _cell_of(ctx, index, cells, [outer, *holes] if outer else holes)
            if targets:
                made = [region_face(ctx, index, el, rec, r, outer, holes)
                        for _, rec in targets]
            else:
                made = _clipped(ctx, index, el, ns, cells, r, outer, holes, names)
            records.extend(FaceRecord(face, index, r, el.location, max_tolerance(face), part,
                                      el.state.material) for face in made if face is not None)
    finally:
        # queued also when a region raises: the faces made before it are kept (the
        # guard reports the rest skipped), as when they went to ctx.faces one by one
        ctx.pending.append(PendingSurface(index, el, ctx.report, records=records))
    ctx.split.add(index)


def _clipped(ctx: BuildContext, index: int, el: Surface, ns: Any, cells: list[Any], r: int,
             outer: Loop | None, holes: list[Loop], names: list[str]) -> list[Any]:
    """Region ``r`` whose loops cross a jump: its trims split along the cuts
    (:mod:`.clip`), one face per piece; [] with a BREP_TRIM_FAILED error when that
    fails."""
    what = f"surf {index + 1} region {r + 1}"
    full = SurfaceGeom(ns, None, cells[0][1].size, cells[0][1].location)
    try:
        faces = clipped_faces(ctx, index, full, cells, outer, holes, curves3d)
    except (LoopError, ConversionError, FreeformError, ValueError) as exc:
        ctx.report.error(Code.BREP_TRIM_FAILED,
                         f"{what}: its trims cross the discontinuity at {', '.join(names)} "
                         f"and could not be split along it ({plain(exc)}); region skipped",
                         el.location)
        return []
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        ctx.report.error(Code.BREP_TRIM_FAILED,
                         f"{what}: splitting its trims along the discontinuity failed "
                         f"({type(exc).__name__}: {exc}); region skipped", el.location)
        return []
    if not faces:
        ctx.report.error(Code.BREP_TRIM_FAILED,
                         f"{what}: splitting its trims along the discontinuity at "
                         f"{', '.join(names)} gave no valid face; region skipped", el.location)
    return faces


def _cell_of(ctx: BuildContext, index: int, cells: list[Any], loops: list[Loop]
             ) -> list[Any]:
    """[the cell whose box holds every sample of ``loops``], or []."""
    try:
        uv = np.concatenate([p.uv for loop in loops for p in _split_pieces(ctx, index, loop)])
    except (LoopError, ConversionError, FreeformError):
        return cells[:1]               # region_face reports the loop's own problem
    for box, rec in cells:
        s0, s1, t0, t1 = box
        eps = ctx.tol.closure * max(math.hypot(s1 - s0, t1 - t0), ctx.tol.brep_tiny)
        if np.all((uv[:, 0] >= s0 - eps) & (uv[:, 0] <= s1 + eps)
                  & (uv[:, 1] >= t0 - eps) & (uv[:, 1] <= t1 + eps)):
            return [(box, rec)]
    return []


def _region_wires(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom, what: str,
                  outer: Loop | None, holes: list[Loop]) -> list[Any] | None:
    """The wires of a region's loops, or None (with an error) when one cannot be built."""
    skipped = "; region skipped"
    try:
        wires = []
        if outer is not None:
            wires.append(loop_wire(ctx, index, rec, outer, hole=False))
        for h in holes:
            wires.append(loop_wire(ctx, index, rec, h, hole=True))
        return wires
    except LoopError as exc:
        ctx.report.error(Code.BREP_TRIM_FAILED, f"{what}: {exc}{skipped}",
                         exc.location or el.location)
    except ConversionError as exc:
        reemit(ctx.report, exc, Code.BREP_TRIM_FAILED, el.location, skipped)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        ctx.report.error(Code.BREP_TRIM_FAILED, f"{what}: {type(exc).__name__}: {exc}{skipped}",
                         el.location)
    return None


def region_face(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom, r: int,
                outer: Loop | None, holes: list[Loop]) -> Any:
    """The checked face of trimming region ``r``, or None (with a diagnostic)."""
    face = region_shape(ctx, index, el, rec, r, outer, holes)
    if face is None:
        return None
    return settle_face(ctx, index, el, r, face, check_shape(face))


def region_shape(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom, r: int,
                 outer: Loop | None, holes: list[Loop]) -> Any:
    """The face of trimming region ``r``, not checked yet, or None (with a diagnostic)."""
    what = f"surf {index + 1} region {r + 1}"
    wires = _region_wires(ctx, index, el, rec, what, outer, holes)
    if wires is None:
        return None
    try:
        return kernel_call(f"{what}: face", at(el.location, f"surf {index + 1}"),
                           _assemble_face, ctx, rec, outer is None, wires,
                           code=Code.BREP_FACE_INVALID)
    except ConversionError as exc:
        reemit(ctx.report, exc, Code.BREP_FACE_INVALID, el.location, "; region skipped")
        return None


def settle_face(ctx: BuildContext, index: int, el: Surface, r: int, face: Any,
                problems: list[str]) -> Any:
    """The face of region ``r`` after its check found ``problems``: itself when there
    are none, else ShapeFix's repair (reported) or None (with an error)."""
    if not problems:
        return face
    what = f"surf {index + 1} region {r + 1}"
    fixed = _try_fix(face)
    if fixed is not None:
        ctx.report.fix(Code.BREP_FIXED,
                       f"{what}: ShapeFix repaired the face ({', '.join(problems)})",
                       el.location)
        return fixed
    ctx.report.error(Code.BREP_FACE_INVALID,
                     f"{what}: face fails BRepCheck_Analyzer ({', '.join(problems)}); "
                     "region skipped", el.location)
    return None


def _try_fix(face: Any) -> Any:
    k = ocp()
    try:
        fix = k.ShapeFix_Shape(face)
        fix.Perform()
        shape = fix.Shape()
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return None
    faces = explore(shape, k.TopAbs_FACE)
    if len(faces) != 1 or check_shape(shape):
        return None
    return k.TopoDS.Face_s(faces[0])


def _assemble_face(ctx: BuildContext, rec: SurfaceGeom, range_boundary: bool,
                   wires: list[Any]) -> Any:
    k = ocp()
    b = k.BRep_Builder()
    face = k.TopoDS_Face()
    b.MakeFace(face, rec.geom, ctx.tol.confusion)
    if range_boundary:
        s0, s1, t0, t1 = rec.ns.range
        mf = k.BRepBuilderAPI_MakeFace(rec.geom, s0, s1, t0, t1, ctx.tol.confusion)
        if not mf.IsDone():
            raise make_error(Code.BREP_FACE_INVALID, f"range face failed: {mf.Error().name}",
                             rec.location, cls=ConversionError)
        b.Add(face, k.BRepTools.OuterWire_s(mf.Face()))
    for w in wires:
        b.Add(face, w)
    curves3d(ctx, face, rec)
    return face


def curves3d(ctx: BuildContext, shape: Any, rec: SurfaceGeom) -> None:
    """Compute the 3D curves of the edges of ``shape`` from their p-curves on ``rec``."""
    k = ocp()
    tol3d = max(ctx.tol.confusion, ctx.tol.brep_curve3d * rec.size)
    lim = ctx.limits
    for e in explore(shape, k.TopAbs_EDGE):
        edge = k.TopoDS.Edge_s(e)
        if k.BRep_Tool.Degenerated_s(edge):
            continue                   # a pole: no 3D curve
        if not k.BRepLib.BuildCurve3d_s(edge, tol3d, k.GeomAbs_C1,
                                        lim.brep_curve3d_max_degree,
                                        lim.brep_curve3d_max_segments):
            raise make_error(Code.BREP_TRIM_FAILED,
                             "BRepLib.BuildCurve3d_s could not compute a 3D edge curve",
                             rec.location, cls=ConversionError)


# --------------------------------------------------------------------------- scrv and sp


class _Owners:
    """Which of a surface's faces contains a (u, v) point (INSIDE or ON)."""

    def __init__(self, ctx: BuildContext, faces: list[Any]):
        self.tol = ctx.tol.confusion
        self.classifiers = [ocp().BRepTopAdaptor_FClass2d(f, self.tol) for f in faces]

    def __call__(self, u: float, v: float) -> int | None:
        k = ocp()
        for i, c in enumerate(self.classifiers):
            if c.Perform(k.gp_Pnt2d(u, v)) in (k.TopAbs_IN, k.TopAbs_ON):
                return i
        return None

    def update(self, i: int, face: Any) -> None:
        self.classifiers[i] = ocp().BRepTopAdaptor_FClass2d(face, self.tol)


def embed_specials(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom,
                   faces: list[Any]) -> tuple[list[int], list[int]]:
    """Add ``scrv`` edges and ``sp`` vertices (INTERNAL) to the faces containing them.

    ``faces`` is updated in place when a face is rebuilt. Returns the number of special
    curves and of special points embedded in each face.
    """
    n_sc = [0] * len(faces)
    n_sp = [0] * len(faces)
    if not el.special_curves and not len(el.special_points):
        return n_sc, n_sp
    owner = _Owners(ctx, faces)
    for loop in el.special_curves:
        i = _embed_curve(ctx, index, rec, faces, owner, loop)
        if i is not None:
            n_sc[i] += 1
    for ref in el.special_points:
        i = _embed_point(ctx, index, el, rec, faces, owner, int(ref))
        if i is not None:
            n_sp[i] += 1
    return n_sc, n_sp


def _embed_curve(ctx: BuildContext, index: int, rec: SurfaceGeom, faces: list[Any],
                 owner: _Owners, loop: Loop) -> int | None:
    """Embed one ``scrv``; the index of its face, or None (with a warning)."""
    k = ocp()
    what = f"surf {index + 1}"
    try:
        pieces = loop_pieces(ctx, index, rec, loop, None)
    except (LoopError, ConversionError) as exc:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special curve skipped: {plain(exc)}", loop.location)
        return None
    mid = pieces[len(pieces) // 2].uv
    i = owner(*mid[len(mid) // 2])
    if i is None:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special curve lies outside every trimmed face; skipped",
                           loop.location)
        return None
    try:
        wire = pieces_wire(ctx, rec, pieces, closed=False, orientation=k.TopAbs_INTERNAL)
        trial = _with_internal(ctx, faces[i], rec, wire=wire)
    except (LoopError, ConversionError) as exc:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special curve skipped: {plain(exc)}", loop.location)
        return None
    problems = check_shape(trial)
    if problems:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special curve makes the face invalid "
                           f"({', '.join(problems)}); skipped", loop.location)
        return None
    faces[i] = trial
    owner.update(i, trial)
    return i


def _embed_point(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom,
                 faces: list[Any], owner: _Owners, r: int) -> int | None:
    """Embed one ``sp`` (vp ``r``, 0-based); the index of its face, or None."""
    k = ocp()
    what = f"surf {index + 1}"
    vp = ctx.doc.vp
    arity = ctx.doc.vp_arity
    if not 0 <= r < len(vp):
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: sp references vp {r + 1}, which does not exist; skipped",
                           el.location)
        return None
    if len(arity) > r and arity[r] < 2:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: sp vp {r + 1} is 1D; a surface needs (u v); skipped",
                           el.location)
        return None
    u, v = float(vp[r, 0]), float(vp[r, 1])
    i = owner(u, v)
    if i is None:
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special point ({u:g}, {v:g}) lies outside every trimmed "
                           "face; skipped", el.location)
        return None
    vert = k.TopoDS_Vertex()
    k.BRep_Builder().MakeVertex(vert, rec.geom.Value(u, v), ctx.tol.confusion)
    trial = _with_internal(ctx, faces[i], rec, vertex=(vert, u, v))
    if check_shape(trial):
        ctx.report.warning(Code.BREP_TRIM_FAILED,
                           f"{what}: special point ({u:g}, {v:g}) makes the face invalid; "
                           "skipped", el.location)
        return None
    faces[i] = trial
    return i


def _with_internal(ctx: BuildContext, face: Any, rec: SurfaceGeom, wire: Any = None,
                   vertex: tuple[Any, float, float] | None = None) -> Any:
    """A copy of ``face`` (same sub-shapes) with an INTERNAL wire or vertex added."""
    k = ocp()
    b = k.BRep_Builder()
    new = k.TopoDS_Face()
    b.MakeFace(new, rec.geom, ctx.tol.confusion)
    new.Orientation(face.Orientation())
    for sub in children(face):
        b.Add(new, sub)
    if wire is not None:
        b.Add(new, wire)
        curves3d(ctx, wire, rec)
    if vertex is not None:
        vert, u, v = vertex
        b.UpdateVertex(vert, u, v, new, ctx.tol.confusion)
        b.Add(new, vert.Oriented(k.TopAbs_INTERNAL))
    return new
