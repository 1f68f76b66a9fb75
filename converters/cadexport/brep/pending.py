"""Surfaces built first, their faces checked later, many at a time.

``BRepCheck_Analyzer`` on the trimmed faces is the largest single step of a B-rep
build. Run back to back over the faces of a few hundred surfaces, the same checks
cost about a third less than each run between the building of the next faces
(measured in ``docs/performance.md``, B-rep section). So :func:`start_surface`
builds a surface's faces and queues them (``ctx.pending``), and
:func:`finish_pending` checks every queued face in one loop, then finishes the
surfaces in order: ShapeFix or an error for a face that fails, the ``scrv`` and
``sp`` embedded, the face records. Every check is still made, on the same faces.

What a surface reports while it is built is held with it and joins the real
report when the surface is finished, so the report and the faces come in
surface order, the same for any batch size (and in the worker processes of
:mod:`wfbridge.converters.cadexport.parallel`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from wfbridge.diagnostics import Code, Report

from .context import BuildContext, PendingSurface
from .faces import settle_face, special_records, surface_faces
from .kernel import check_shape, is_kernel_error

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Surface

__all__ = ["finish_all", "finish_if_full", "finish_pending", "queue_full", "start_surface"]


def start_surface(ctx: BuildContext, index: int, el: Surface,
                  build: Callable[..., None] = surface_faces) -> None:
    """Build surface ``index`` (``build``, :func:`.faces.surface_faces`) and queue it,
    with what it reported, in ``ctx.pending``; a surface that failed or made no face
    is queued too, so its diagnostics keep their place."""
    real, mine = ctx.report, Report()
    ctx.report = mine
    n = len(ctx.pending)
    try:
        ctx.guard(f"surf {index + 1}", el.location, Code.BREP_SURFACE_FAILED, build,
                  index, el)
    finally:
        ctx.report = real
    if len(ctx.pending) > n:
        ctx.pending[-1].report = mine
    else:
        ctx.pending.append(PendingSurface(index, el, mine))


def finish_pending(ctx: BuildContext) -> Iterator[int]:
    """Check every queued face in one loop, then finish the queued surfaces in order,
    yielding each one's index once its diagnostics and records are in ``ctx``."""
    items, ctx.pending = ctx.pending, []
    for p in items:
        p.problems = [[] if checked else _check(face) for face, _, checked, _ in p.built]
    for p in items:
        ctx.guard(f"surf {p.index + 1}", p.el.location, Code.BREP_SURFACE_FAILED,
                  _finish, p)
        yield p.index


def queue_full(ctx: BuildContext) -> bool:
    """Whether ``ctx.limits.brep_check_batch`` surfaces wait (the gain grows up to a
    few hundred; the queue holds only faces the build keeps)."""
    return len(ctx.pending) >= ctx.limits.brep_check_batch


def finish_if_full(ctx: BuildContext) -> None:
    """:func:`finish_all` once the queue is full (:func:`queue_full`)."""
    if queue_full(ctx):
        finish_all(ctx)


def finish_all(ctx: BuildContext) -> None:
    """:func:`finish_pending`, to the end."""
    for _ in finish_pending(ctx):
        pass


def _check(face: Any) -> Any:
    try:
        return check_shape(face)
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return exc


def _finish(ctx: BuildContext, p: PendingSurface) -> None:
    """The surface's diagnostics, each face's check's in the place it had when the face
    was checked as soon as it was built (after what its building reported), then its
    ``scrv``/``sp`` and records."""
    at = (0, 0, 0)
    kept = []
    for (face, r, _, marks), problems in zip(p.built, p.problems, strict=True):
        at = _replay(ctx.report, p.report, at, marks)
        # an exception (the check's, kept; or ShapeFix's) ends the surface here, with
        # what it had reported so far, as when the surface stopped at this face: the
        # regions after it were never built then, so what they report is dropped
        if isinstance(problems, BaseException):
            raise problems             # the guard reports the surface skipped
        face = settle_face(ctx, p.index, p.el, r, face, problems)
        if face is not None:
            kept.append((face, r))
    _replay(ctx.report, p.report, at, None)
    if p.records is not None:
        ctx.faces.extend(p.records)
    elif kept and p.rec is not None:
        special_records(ctx, p.index, p.el, p.rec, p.part, kept)


def _replay(real: Report, held: Report, start: tuple[int, int, int],
            stop: tuple[int, int, int] | None) -> tuple[int, int, int]:
    """Move ``held``'s errors, fixes and warnings from ``start`` up to ``stop`` (their
    counts; None: to the end) into ``real``; returns where it stopped."""
    kinds = ((real.errors, held.errors), (real.fixes, held.fixes),
             (real.warnings, held.warnings))
    end = held.counts() if stop is None else stop
    for (r, h), a, b in zip(kinds, start, end, strict=True):
        r.extend(h[a:b])
    return end
