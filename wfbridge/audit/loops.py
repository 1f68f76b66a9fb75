"""The audit's trim loop checks: pieces in range, joined end to end, closed, not
crossing themselves (a mixin of the auditor, :mod:`wfbridge.audit`).

The loop checks of all surfaces are queued (:meth:`LoopChecks.all_loops`): the pieces
are sampled together (:class:`~wfbridge.audit.pieces.PieceSampler`: one basis per
distinct curve direction and parameter pair, the control data of curves alike
gathered at once), the range and self-intersection checks of all loops are made
together when the queue is flushed; the diagnostics are those, in the order, of the
checks made surface by surface, one piece and one loop at a time.
"""

from __future__ import annotations

import math

import numpy as np

from ..diagnostics import Code, Location, Severity, WfbridgeError
from ..geometry import clearly_within, polyline_crossing, polyline_crossings, stack_alike
from ..limits import DEFAULT_LIMITS, Limits
from ..model import Curve2D, Loop, Surface
from ..model.seams import seam_shifts
from ..tolerance import Tolerance
from .pieces import PieceSampler

_SAMPLES = DEFAULT_LIMITS.loop_check_samples  # the default (the name stays for imports)
# a piece's range check: loop, points, bounds (x0, x1, y0, y1), curv2, parameters, surf
_RangeJob = tuple[Loop, np.ndarray, tuple[float, float, float, float], int, np.ndarray,
                  Surface]


class LoopChecks:
    """The loop checks of :class:`~wfbridge.audit._Auditor` (its emit, tolerances and
    limits)."""

    tol: Tolerance
    limits: Limits
    strict: bool
    remember: bool
    _queue: list | None
    _crossings: list[tuple[np.ndarray, bool, float, Loop]]
    _ranges: list[_RangeJob]
    _sampler: PieceSampler | None

    def emit(self, code: Code, message: str, loc: Location,
             severity: Severity = Severity.ERROR) -> None:  # pragma: no cover - the auditor's
        raise NotImplementedError

    def all_loops(self, surfaces: list[Surface], curves2d: list[Curve2D],
                  good2d: set[int]) -> None:
        """The loop checks of every surface, diagnostics in the order of the checks; the
        pieces' range checks and the loops' self-intersection checks are made together
        (:func:`wfbridge.geometry.polyline_crossings`) when the queue is flushed."""
        self._queue = []
        if self.remember:
            self._sampler = PieceSampler(curves2d, self.limits.loop_check_samples)
            self._sampler.prepare(surfaces, good2d, self.tol)
        try:
            for surf in surfaces:
                self.loops(surf, curves2d, good2d)
            self._flush()
        finally:
            self._queue = None
            self._sampler = None
            self._crossings, self._ranges = [], []

    def _flush(self) -> None:
        """Emit the queued diagnostics in order, with the results of the queued checks."""
        queue, self._queue = self._queue or [], None
        jobs, self._crossings = self._crossings, []
        ranges, self._ranges = self._ranges, []
        found = polyline_crossings([j[0] for j in jobs], [j[1] for j in jobs],
                                   [j[2] for j in jobs], self.limits.max_loop_pairs)
        outside = _first_outside([r[1] for r in ranges], [r[2] for r in ranges])
        try:
            for item in queue:
                if len(item) == 4:
                    self.emit(*item)
                elif item[0] == "cross":
                    self._crossing_result(jobs[item[1]][3], *found[item[1]])
                elif outside[item[1]] >= 0:
                    loop, pts, _, curve, us, surf = ranges[item[1]]
                    self._outside_result(loop, pts, curve, us, surf, outside[item[1]])
        finally:
            self._queue = []

    def _crossing(self, loop: Loop, poly: np.ndarray, closed: bool, eps: float) -> None:
        if self._queue is None:
            hit, complete = polyline_crossing(poly, closed, eps, self.limits.max_loop_pairs)
            self._crossing_result(loop, hit, complete)
            return
        self._queue.append(("cross", len(self._crossings)))
        self._crossings.append((poly, closed, eps, loop))

    def _crossing_result(self, loop: Loop, hit: np.ndarray | None, complete: bool) -> None:
        if not complete:
            self.emit(Code.LIMIT_EXCEEDED, f"{loop.kind} loop: the self-intersection "
                      f"check needs more than {self.limits.max_loop_pairs} segment "
                      "pairs (Limits.max_loop_pairs; raise it with limits=); not "
                      "checked", loop.location, Severity.WARNING)
        if hit is not None:
            self.emit(Code.LOOP_SELF_INTERSECTS, f"{loop.kind} loop crosses itself near "
                      f"{_pt(hit)} (sampled at {_SAMPLES} points a piece)",
                      loop.location, Severity.WARNING)

    def _outside(self, job: _RangeJob) -> None:
        """LOOP_OUTSIDE_RANGE of a piece: job = (loop, pts, bounds, curve, us, surface)."""
        if self._queue is None:
            k = _first_outside([job[1]], [job[2]])[0]
            if k >= 0:
                self._outside_result(job[0], job[1], job[3], job[4], job[5], k)
            return
        self._queue.append(("range", len(self._ranges)))
        self._ranges.append(job)

    def _outside_result(self, loop: Loop, pts, curve: int, us, surf: Surface, k: int) -> None:
        s0, s1, t0, t1 = surf.range
        self.emit(Code.LOOP_OUTSIDE_RANGE, f"{loop.kind}: curv2 {curve + 1} at "
                  f"{us[k]:g} is at {_pt(pts[k])}, outside the surface range "
                  f"{s0:g}..{s1:g} x {t0:g}..{t1:g}", loop.location)

    def loops(self, surf: Surface, curves2d: list[Curve2D], good2d: set[int]) -> None:
        s0, s1, t0, t1 = surf.range
        hyp = _hypot(s1 - s0, t1 - t0)
        size = hyp or 1.0
        eps = self.tol.closure * size
        # a piece's points may leave the range by closure * max(size, 1)
        grow = self.tol.closure * max(hyp, 1.0)
        bounds = (min(s0, s1) - grow, max(s0, s1) + grow, min(t0, t1) - grow,
                  max(t0, t1) + grow)
        for loop in surf.loops:
            ends = [self.piece(loop, piece, curves2d, good2d, surf, bounds)
                    for piece in loop.pieces]
            if any(e is None for e in ends) or not ends:
                continue
            ends = self.across_seam(surf, loop, ends, eps)
            joined = True
            for k in range(len(ends) - 1):
                gap = _norm(ends[k][-1] - ends[k + 1][0])
                if gap > eps:
                    joined = False
                    self.emit(Code.LOOP_GAP, f"{loop.kind}: piece {k + 1} ends at "
                              f"{_pt(ends[k][-1])} but piece {k + 2} starts at "
                              f"{_pt(ends[k + 1][0])} (gap {gap:.3g})", loop.location)
            closed = loop.kind in ("trim", "hole")
            if closed and not clearly_within(ends[-1][-1], ends[0][0], eps, squares=True):
                gap = _norm(ends[-1][-1] - ends[0][0])
                if gap > eps:
                    joined = False
                    self.emit(Code.LOOP_NOT_CLOSED, f"{loop.kind} loop does not close: it ends "
                              f"at {_pt(ends[-1][-1])}, {gap:.3g} from its start "
                              f"{_pt(ends[0][0])}", loop.location)
            if joined:
                # one piece: its own points (the check does not change them)
                poly = ends[0] if len(ends) == 1 else \
                    np.vstack([e[:-1] for e in ends] + [ends[-1][-1:]])
                self._crossing(loop, poly, closed, eps)

    def across_seam(self, surf: Surface, loop: Loop, ends: list[np.ndarray], eps: float
                    ) -> list[np.ndarray]:
        """The pieces' samples unwrapped across the seams of a closed surface (project
        decision, docs/reference.md: a loop whose consecutive pieces meet in 3D across
        the seam is closed; a LOOP_ACROSS_SEAM warning names each crossing); ``ends``
        itself when no gap is a seam crossing or the loop does not come back across
        (the gap checks then report it as before)."""
        try:
            shifts = seam_shifts(surf, [(e[0], e[-1]) for e in ends],
                                 loop.kind in ("trim", "hole"), eps, self.tol,
                                 self.limits.loop_check_samples)
        except WfbridgeError:
            # the surface has no geometry (its own check reported why): no seam to cross
            return ends
        if shifts is None:
            return ends
        n = len(ends)
        steps = [(k, shifts[(k + 1) % n] - shifts[k]) for k in range(n)]
        where = [(f"after piece {k + 1}" if k < n - 1 else "between its last and first "
                  "piece") + f" (seam in {'u' if d[0] else 'v'})" for k, d in steps if d.any()]
        self.emit(Code.LOOP_ACROSS_SEAM, f"{loop.kind} loop crosses the seam of the closed "
                  f"surface {', '.join(where)}; joined across it (split at the seam in "
                  "B-rep output)", loop.location, Severity.WARNING)
        return [e + d for e, d in zip(ends, shifts, strict=True)]

    def piece(self, loop: Loop, piece, curves2d, good2d, surf: Surface,
              bounds: tuple[float, float, float, float]):
        if not 0 <= piece.curve < len(curves2d):
            self.emit(Code.ELEMENT_REF_OUT_OF_RANGE, f"{loop.kind}: curv2 {piece.curve + 1} "
                      f"does not exist ({len(curves2d)} in the document)", loop.location)
            return None
        if piece.curve not in good2d:
            self.emit(Code.PIECE_NOT_EVALUABLE, f"{loop.kind}: curv2 {piece.curve + 1} is "
                      "not consistent (see its own diagnostics)", loop.location,
                      Severity.WARNING)
            return None
        sampler = self._sampler
        try:
            if sampler is not None:
                lo, hi = sampler.range(piece.curve)
            else:
                geom = curves2d[piece.curve].geometry()
                lo, hi = geom.range
        except WfbridgeError as exc:  # e.g. control points that are not finite
            self.emit(Code.PIECE_NOT_EVALUABLE, f"{loop.kind}: curv2 {piece.curve + 1} cannot "
                      f"be evaluated: {_why(exc)}", loop.location, Severity.WARNING)
            good2d.discard(piece.curve)
            return None
        span = max(abs(hi - lo), 1.0)
        for u in (piece.u0, piece.u1):
            if u < lo - self.tol.parameter * span or u > hi + self.tol.parameter * span:
                self.emit(Code.PIECE_OUTSIDE_CURVE, f"{loop.kind}: parameter {u:g} is outside "
                          f"curv2 {piece.curve + 1}'s range {lo:g}..{hi:g}", loop.location)
                return None
        if sampler is not None:
            us, pts = sampler.sample(piece.curve, piece.u0, piece.u1)
        else:
            us = np.linspace(piece.u0, piece.u1, self.limits.loop_check_samples)
            pts = geom.evaluate(us)
        self._outside((loop, pts, bounds, piece.curve, us, surf))
        return pts


def _first_outside(pts: list[np.ndarray], bounds: list[tuple[float, float, float, float]]
                   ) -> list[int]:
    """For each (m, 2) point array, the first point outside its bounds (x0, x1, y0, y1),
    or -1; arrays of one size are compared together."""
    out = [-1] * len(pts)
    sizes: dict[int, list[int]] = {}
    for k, p in enumerate(pts):
        sizes.setdefault(len(p), []).append(k)
    for m, group in sizes.items():
        if not m:
            continue
        p = stack_alike([pts[k] for k in group])
        b = np.array([bounds[k] for k in group], dtype=np.float64)
        x, y = p[:, :, 0], p[:, :, 1]
        bad = ((x < b[:, 0:1]) | (x > b[:, 1:2]) | (y < b[:, 2:3]) | (y > b[:, 3:4]))
        first = np.where(bad.any(axis=1), np.argmax(bad, axis=1), -1)
        for k, f in zip(group, first.tolist(), strict=True):
            out[k] = f
    return out


_HYPOT: dict[tuple[float, float], float] = {}  # surfaces repeat the same few ranges


def _hypot(du: float, dv: float) -> float:
    """``float(np.hypot(du, dv))``, remembered per (du, dv) (bounded)."""
    key = (du, dv)
    h = _HYPOT.get(key)
    if h is None or type(du) is not float or type(dv) is not float:
        h = float(np.hypot(du, dv))
        if len(_HYPOT) >= 1024:
            _HYPOT.clear()
        _HYPOT[key] = h
    return h


def _norm(x: np.ndarray) -> float:
    """``float(np.linalg.norm(x))``, the same value: for a float vector that is
    ``sqrt(x.dot(x))`` (numpy's own steps; both square roots are correctly rounded)."""
    if x.dtype == np.float64 and x.ndim == 1:
        return math.sqrt(x.dot(x))
    return float(np.linalg.norm(x))


def _why(exc: WfbridgeError) -> str:
    return exc.diagnostic.message if exc.diagnostic is not None else str(exc)


def _pt(p) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in p) + ")"
