"""Trim loops across the seam of a closed surface (docs/reference.md, "Trimming",
project decision): the loop's pieces jump from one boundary of the range to the
opposite one where they meet in 3D. The tessellator cuts the region along the seam:

* the constraint polylines are the loop's runs between seam crossings (open
  polylines from one seam line to the same or the other one), their ends snapped onto
  the seam line and added to the range loop's points there, so that the range loop
  closes each part of the region along the seam;
* which points are in the region is decided on the loop unwrapped across the seams
  (each piece shifted by the period its crossings add, :func:`seam_shifts`): a point
  of the range is inside when one of the unwrapped loop's copies shifted back by one
  of those periods contains it. The copies are joined into one even-odd polygon by
  bridges walked there and back (they cancel).

The vertices on the seam are not welded (as on an untrimmed closed surface)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, make_error
from wfbridge.model import Curve2D
from wfbridge.model.seams import loop_crosses_seam, seam_shifts

from .boundary import Polyline, loop_polyline, piece_points
from .job import SurfaceJob

__all__ = ["SeamLoop", "loop_shape", "seam_loop"]


@dataclass
class SeamLoop:
    """A loop across the seam: ``chains`` (open constraint polylines inside the range),
    ``region`` (the even-odd polygon that tells its inside) and ``ends`` (per side of
    the range, bottom, right, top, left as in the range loop, the free parameters of the
    chain ends on that side)."""

    chains: list[Polyline]
    region: np.ndarray
    ends: tuple[list[float], list[float], list[float], list[float]]


def loop_shape(job: SurfaceJob, loop, *, quiet: bool = False) -> Polyline | SeamLoop:
    """A ``trim`` or ``hole`` loop as the tessellator uses it: its :func:`seam_loop`
    when it joins only across the seams of the closed surface
    (:func:`~wfbridge.model.seams.loop_crosses_seam`), else its closed
    :func:`~.boundary.loop_polyline`."""
    if loop_crosses_seam(job.surface, loop, job.doc.shared(Curve2D), job.tol):
        return seam_loop(job, loop, quiet=quiet)
    return loop_polyline(job, loop, quiet=quiet)


def seam_loop(job: SurfaceJob, loop, *, quiet: bool = False) -> SeamLoop:
    """The chains, the region polygon and the seam ends of a loop that crosses the seam.

    Raises:
        ConversionError: a curve of the loop is missing or cannot be evaluated, or the
            sampled loop no longer joins across the seam (MESH_TRIM_FAILED).
    """
    s0, s1, t0, t1 = rng = job.geom.range
    pts = [p.copy() for p in piece_points(job, loop, quiet=quiet)]
    eps = job.tol.closure * (float(np.hypot(s1 - s0, t1 - t0)) or 1.0)
    shifts = None
    if pts and all(len(p) for p in pts):
        shifts = seam_shifts(job.surface, [(p[0], p[-1]) for p in pts], True, eps, job.tol)
    if shifts is None:
        raise make_error(Code.MESH_TRIM_FAILED, f"{loop.kind} loop across the seam: its "
                         "samples do not join across it", job.at(loop), cls=ConversionError)
    n = len(pts)
    ends: tuple[list[float], ...] = ([], [], [], [])
    steps = []
    for k in range(n):
        d = shifts[(k + 1) % n] - shifts[k] if k + 1 < n else -shifts[k]
        if not np.any(d):
            continue
        steps.append(k)
        nxt = pts[(k + 1) % n]
        for axis in (0, 1):
            if d[axis] == 0:
                continue
            lo, hi = rng[2 * axis], rng[2 * axis + 1]
            end_at, start_at = (hi, lo) if d[axis] > 0 else (lo, hi)
            pts[k][-1, axis], nxt[0, axis] = end_at, start_at
        _add_end(ends, rng, pts[k][-1])
        _add_end(ends, rng, nxt[0])
    # runs of pieces between crossings, each one open chain inside the range
    first = (steps[0] + 1) % n
    order = [(first + i) % n for i in range(n)]
    chains: list[Polyline] = []
    run: list[np.ndarray] = []
    for k in order:
        run.append(pts[k] if not run else pts[k][1:])
        if k in steps:
            uv = np.concatenate(run)
            chains.append(Polyline(uv, False, loop.kind, [None] * len(uv)))
            run = []
    # the loop unwrapped, and its copies shifted back by each period it reaches
    ring = np.concatenate([pts[k] + shifts[k] if k == 0 else (pts[k] + shifts[k])[1:]
                           for k in range(n)])
    if np.linalg.norm(ring[-1] - ring[0]) <= eps:
        ring = ring[:-1]
    periods = np.unique(np.asarray(shifts), axis=0)
    copies = [np.vstack([ring - d, (ring - d)[:1]]) for d in periods]
    region = copies[0]
    for c in copies[1:]:            # bridge from the first copy's start and back
        region = np.vstack([region, c, copies[0][:1]])
    return SeamLoop(chains, region, ends)  # type: ignore[arg-type]


def _add_end(ends: tuple[list[float], ...], rng, p: np.ndarray) -> None:
    """Record a chain end on the side of the range it lies on (snapped exactly)."""
    s0, s1, t0, t1 = rng
    if p[1] == t0:
        ends[0].append(float(p[0]))
    if p[0] == s1:
        ends[1].append(float(p[1]))
    if p[1] == t1:
        ends[2].append(float(p[0]))
    if p[0] == s0:
        ends[3].append(float(p[1]))
