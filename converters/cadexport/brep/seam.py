"""Trims across the seam of a closed surface (project decision, docs/reference.md
"Trimming loops"): on a surface closed in u (its boundary curves u = s0 and u = s1
coincide, :func:`wfbridge.audit.closed_directions`) or in v, a loop whose consecutive
pieces jump from one boundary to the opposite one at the same other coordinate is
closed across the seam (:func:`wfbridge.audit.seam_shifts`).

Such a region is split along the seam into faces sewn together, each exact: the loops,
unwrapped (the pieces after a crossing moved by the period, an exact translation of
their poles), are drawn in the (u, v) plane; the region is cut by the copies of the
surface's range one period apart (:func:`.clip.cut_by_cells`, a boolean common) and each
piece is moved back by its copy's period onto the surface, the cut along the seam
becoming straight p-curves on the boundary lines u = s0 and u = s1 (or v)."""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import Code, ConversionError, FreeformError, WfbridgeError
from wfbridge.geometry import signed_area
from wfbridge.model.seams import closed_directions, seam_shifts

from .clip import cut_by_cells, plane_wire
from .context import BuildContext, LoopError, SurfaceGeom, TrimPiece
from .kernel import check_shape, is_kernel_error, plain
from .loops import _split_pieces

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Callable

    from wfbridge.model import Loop, Surface

__all__ = ["seam_faces"]

_Shifted = tuple[list[TrimPiece], list[tuple[float, float]]]


def _ends(ctx: BuildContext, loop: Loop) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """(start, end) in (u, v) of each piece as written (cheap: two evaluations a
    piece); None when a piece cannot be evaluated (the usual path reports it)."""
    out = []
    try:
        for p in loop.pieces:
            uv = ctx.ends_cache.get((p.curve, float(p.u0), float(p.u1)))
            if uv is None:
                nc, _ = ctx.curve2d(p.curve)
                uv = np.asarray(nc.evaluate([float(p.u0), float(p.u1)]), dtype=np.float64)
            out.append((uv[0, :2], uv[1, :2]))
    except (LoopError, WfbridgeError, IndexError, ValueError):
        return None
    return out


def _crosses(ctx: BuildContext, el: Surface, loops: list[Loop], eps: float) -> bool:
    """True when some loop has a gap that is a seam crossing (only then is the surface
    evaluated to test it is closed)."""
    for loop in loops:
        ends = _ends(ctx, loop)
        if ends and seam_shifts(el, ends, True, eps, ctx.tol,
                                ctx.limits.loop_check_samples) is not None:
            return True
    return False


def _unwrap(ctx: BuildContext, index: int, el: Surface, loop: Loop, hole: bool,
            eps: float) -> _Shifted:
    """The loop's pieces (split as every trim) with their seam shifts, oriented as
    wanted (outer CCW, hole CW in the unwrapped plane)."""
    pieces = _split_pieces(ctx, index, loop)
    if not pieces:
        raise LoopError(f"{loop.kind} loop has no usable pieces")
    ends = [(p.uv[0], p.uv[-1]) for p in pieces]
    found = seam_shifts(el, ends, True, eps, ctx.tol, ctx.limits.loop_check_samples)
    shifts = [(0.0, 0.0)] * len(pieces) if found is None else \
        [(float(d[0]), float(d[1])) for d in found]
    gap = max(float(np.hypot(*(pieces[i].uv[-1] + shifts[i]
                               - pieces[(i + 1) % len(pieces)].uv[0]
                               - shifts[(i + 1) % len(pieces)])))
              for i in range(len(pieces)))
    if gap > eps:
        raise LoopError(f"{loop.kind} loop is open (gap {gap:.3g}, also across the seam)")
    area = signed_area(np.concatenate([p.uv[:-1] + d for p, d in zip(pieces, shifts,
                                                                       strict=True)]))
    if (area > 0) == hole:
        pieces = [TrimPiece(p.curve, p.b, p.a, p.nc, p.uv[::-1]) for p in reversed(pieces)]
        shifts = shifts[::-1]
    return pieces, shifts


def _bounds(loop: _Shifted) -> np.ndarray:
    pts = np.concatenate([p.uv + d for p, d in zip(*loop, strict=True)])
    return np.array([pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()])


def _inside(hole: _Shifted, box: np.ndarray, period: tuple[float, float]) -> _Shifted:
    """The hole moved by whole periods so that its centre lies in the box (of the outer
    loop), when that is possible."""
    b = _bounds(hole)
    move = [0.0, 0.0]
    for axis in (0, 1):
        if period[axis]:
            centre = 0.5 * (b[2 * axis] + b[2 * axis + 1])
            lo, hi = box[2 * axis], box[2 * axis + 1]
            n = math.floor((0.5 * (lo + hi) - centre) / period[axis] + 0.5)
            move[axis] = n * period[axis]
    pieces, shifts = hole
    return pieces, [(du + move[0], dv + move[1]) for du, dv in shifts]


def _region(ctx: BuildContext, index: int, el: Surface, outer: Loop | None,
            holes: list[Loop], period: tuple[float, float], eps: float
            ) -> tuple[Any, np.ndarray]:
    """The region as a shape of the (u, v) plane (unwrapped) and its bounding box."""
    k = ocp()
    if outer is None:
        # the range less every copy (one period apart) of each hole that meets it
        box = np.array(el.range, dtype=np.float64)
        region = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), *map(float, box)).Face()
        for h in holes:
            pieces, shifts = _unwrap(ctx, index, el, h, False, eps)
            for _, _, (du, dv) in _cells(None, el.range, _bounds((pieces, shifts)), period):
                moved = [(a + du, b + dv) for a, b in shifts]
                hole = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), plane_wire(ctx, pieces, moved))
                cut = k.BRepAlgoAPI_Cut(region, hole.Face())
                if not cut.IsDone():
                    raise LoopError("the hole could not be cut from the range")
                region = cut.Shape()
        return region, box
    loop = _unwrap(ctx, index, el, outer, False, eps)
    box = _bounds(loop)
    mf = k.BRepBuilderAPI_MakeFace(k.gp_Pln(), plane_wire(ctx, *loop))
    for h in holes:
        mf.Add(plane_wire(ctx, *_inside(_unwrap(ctx, index, el, h, True, eps), box, period)))
    if not mf.IsDone():
        raise LoopError("the unwrapped region is not a face of the (u, v) plane")
    return mf.Face(), box


def _cells(rec: SurfaceGeom | None, rng: tuple[float, float, float, float], box: np.ndarray,
           period: tuple[float, float]) -> list[Any]:
    """The copies of the range (one period apart) that meet the box, each with the
    shift that moves it back onto the range."""
    s0, s1, t0, t1 = rng
    spans = []
    for axis, lo in enumerate((s0, t0)):
        p = period[axis]
        if not p:
            spans.append([0])
            continue
        spans.append(list(range(math.floor((box[2 * axis] - lo) / p),
                                math.floor((box[2 * axis + 1] - lo) / p) + 1)))
    return [((s0 + i * period[0], s1 + i * period[0], t0 + j * period[1],
              t1 + j * period[1]), rec, (-i * period[0], -j * period[1]))
            for i, j in itertools.product(*spans)]


def seam_faces(ctx: BuildContext, index: int, el: Surface, rec: SurfaceGeom, r: int,
               outer: Loop | None, holes: list[Loop],
               finish: Callable[[BuildContext, Any, SurfaceGeom], None]) -> list[Any] | None:
    """None when no loop of region ``r`` crosses a seam of the surface (the caller
    builds its face as usual); else the region's faces split along the seam (a
    BREP_TRIM_FAILED error and [] when that fails). ``finish`` computes the 3D edge
    curves of a face. The surface is marked for sewing (``ctx.split``)."""
    s0, s1, t0, t1 = el.range
    eps = ctx.tol.closure * max(math.hypot(s1 - s0, t1 - t0), ctx.tol.brep_tiny)
    loops = ([outer] if outer is not None else []) + list(holes)
    if not _crosses(ctx, el, loops, eps):
        return None
    what = f"surf {index + 1} region {r + 1}"
    closed_u, closed_v = closed_directions(el, ctx.tol, ctx.limits.loop_check_samples)
    period = (s1 - s0 if closed_u else 0.0, t1 - t0 if closed_v else 0.0)
    try:
        region, box = _region(ctx, index, el, outer, holes, period, eps)
        faces = cut_by_cells(ctx, region, _cells(rec, el.range, box, period), finish)
    except (LoopError, ConversionError, FreeformError, ValueError) as exc:
        ctx.report.error(Code.BREP_TRIM_FAILED, f"{what}: its trims cross the seam of the "
                         f"closed surface and could not be split along it ({plain(exc)}); "
                         "region skipped", getattr(exc, "location", None) or el.location)
        return []
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        ctx.report.error(Code.BREP_TRIM_FAILED, f"{what}: splitting its trims along the "
                         f"seam failed ({type(exc).__name__}: {exc}); region skipped",
                         el.location)
        return []
    if not faces:
        ctx.report.error(Code.BREP_TRIM_FAILED, f"{what}: splitting its trims along the "
                         "seam gave no valid face; region skipped", el.location)
    ctx.split.add(index)
    return _sewn(faces, ctx.tol.closure * max(rec.size, 1.0))


def _sewn(faces: list[Any], tol: float) -> list[Any]:
    """The faces sewn along the seam (a face that meets itself there gets a seam edge:
    one edge with a p-curve on each side); the faces as they are when sewing does not
    give the same number of valid faces."""
    if not faces:
        return faces
    k = ocp()
    try:
        sew = k.BRepBuilderAPI_Sewing(tol)
        for f in faces:
            sew.Add(f)
        sew.Perform()
        out = [k.TopoDS.Face_s(f) for f in explore(sew.SewedShape(), k.TopAbs_FACE)]
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return faces
    if len(out) != len(faces) or any(check_shape(f) for f in out):
        return faces
    return out
