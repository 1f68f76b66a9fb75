"""Work done for all the surfaces at once, before their faces are built: the trim
pieces of every loop (their samples evaluated together, :mod:`.samples`), their p-curve
NURBS and, in one vectorised pass
(:func:`.compose.compose_many`), the exact 3D curves of their edges. The build then
takes them from the context's caches (``split_cache``, ``normal_cache``,
``exact_cache``, ``patches_cache``) instead of computing them one edge at a time;
nothing is reported here (a loop with a problem is left out and the build finds and
reports it as before), so the diagnostics are those of the build alone."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from wfbridge.diagnostics import FreeformError

from . import streams
from .compose import compose_many, surface_patches_many
from .context import BuildContext
from .jumps import surface_jumps
from .loops import (
    NUMERIC_ERRORS,
    exact_degree,
    piece_is_whole,
    prepare_normal,
    prepare_pieces_many,
    restrict_ahead,
)

__all__ = ["prepare_curves3d"]


def prepare_curves3d(ctx: BuildContext, indices: Iterable[int] | None = None) -> None:
    """Fill the context's caches for every surface (or those of ``indices``) without
    discontinuities (a discontinuous one is cut into cells first; its edges are made
    one at a time)."""
    smooth: list[tuple[int, Any]] = []
    for index in (range(len(ctx.surfaces)) if indices is None else indices):
        try:
            ns = ctx.surface_nurbs(index)
        except FreeformError:
            continue
        jumps = ctx.jumps_cache[index] = any(surface_jumps(ns, ctx.tol))
        if not jumps:
            smooth.append((index, ns))
    pcurves: list[tuple[tuple[int, float, float], Any]] = []   # one per edge to make
    try:
        _ahead(ctx, smooth, pcurves)
    finally:
        # the OCCT surfaces and p-curves last, when the numpy work is done and freed
        # (made before it, they added to the build's peak memory)
        made = streams.nurbs_surfaces([ns for _, ns in smooth], ctx.tol)
        if made is not None:
            ctx.surfaces_made.update((index, g) for (index, _), g in
                                     zip(smooth, made, strict=True) if g is not None)
        _make_ahead(ctx.pcurves_made, [key for key, _ in pcurves],
                    streams.nurbs_curves2d([nc for _, nc in pcurves], ctx.tol))


def _ahead(ctx: BuildContext, smooth: list[tuple[int, Any]],
           pcurves: list[tuple[tuple[int, float, float], Any]]) -> None:
    """The pieces, p-curve NURBS (``pcurves``: the ones piece_edge converts, filled
    here) and exact 3D curves of the ``smooth`` surfaces into the context's caches."""
    jobs: list[tuple[Any, Any, float, float]] = []
    keys: list[tuple[int, int, float, float]] = []
    seen: set[tuple[int, int, float, float]] = set()
    try:
        with np.errstate(all="ignore"):
            patches = surface_patches_many([ns for _, ns in smooth], ctx.tol)
    except NUMERIC_ERRORS:
        return                         # each edge tries again on its own
    todo: list[tuple[int, Any]] = []
    owners: list[Any] = []
    for (index, _), pat in zip(smooth, patches, strict=True):
        ctx.patches_cache[index] = pat
        el = ctx.surfaces[index]
        loops = [loop for outer, holes in el.regions()
                 for loop in ([outer] if outer is not None else []) + list(holes)]
        for loop in [*loops, *el.special_curves]:
            todo.append((index, loop))
            owners.append(pat)
    every = [(pat, piece) for pat, pieces in zip(owners, prepare_pieces_many(ctx, todo),
                                                 strict=True) for piece in pieces or ()]
    ahead = restrict_ahead(ctx, [piece for _, piece in every])
    uses: list[tuple[int, int, float, float]] = []
    for pat, piece in every:
        got = prepare_normal(ctx, piece, ahead)
        if got is None:
            continue
        nc, lo, hi = got
        if not (nc is piece.nc and piece_is_whole(ctx, piece, lo, hi)):
            pcurves.append(((piece.curve, lo, hi), nc))    # piece_edge's curve_to_occ
        key = (id(pat), id(nc), lo, hi)
        uses.append(key)
        if key not in seen:
            seen.add(key)
            jobs.append((pat, nc, lo, hi))
            keys.append(key)
    if not jobs:
        return
    try:
        with np.errstate(all="ignore"):
            made = compose_many(jobs, exact_degree(ctx), ctx.tol)
    except NUMERIC_ERRORS:
        return                         # each edge tries again on its own
    ctx.exact_cache.update(zip(keys, made, strict=True))
    ready = [key for key in uses if ctx.exact_cache[key] is not None]
    comps = [ctx.exact_cache[key] for key in ready]
    _make_ahead(ctx.curves3d_made, ready, streams.bspline_curves(
        [(c.degree, c.knots, c.mults, c.poles, c.weights) for c in comps]))


def _make_ahead(into: dict[Any, list[Any]], keys: list[Any], curves: list[Any] | None
                ) -> None:
    """The OCCT curves made in one stream, a list by key, one curve for each edge that
    will ask (none when the stream gave None: each edge then makes its own)."""
    if curves is not None:
        for key, c in zip(keys, curves, strict=True):
            if c is not None:
                into.setdefault(key, []).append(c)
