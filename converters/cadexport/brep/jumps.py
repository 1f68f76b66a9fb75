"""Discontinuous segments: a multi-segment ``taylor`` or ``bmatrix`` direction whose
segments do not join converts to a NURBS with an interior knot of multiplicity
degree + 1 (each segment keeps its own coefficients), which OCCT refuses. Such a curve
or surface is cut at those knots into pieces that are each exact (``restrict`` of the
NURBS form: knot insertion, no approximation); the pieces take their one-sided limits
at the cut."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from wfbridge.freeform.knots import merge_knots
from wfbridge.tolerance import DEFAULT, Tolerance

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface

__all__ = ["axis_jumps", "curve_jumps", "jump_gaps", "split_curve", "split_surface",
           "surface_jumps"]


def axis_jumps(knots: np.ndarray, degree: int, lo: float, hi: float,
               tol: Tolerance = DEFAULT) -> list[float]:
    """The knots strictly inside (lo, hi) of multiplicity >= degree + 1: where the
    direction is discontinuous (C-1)."""
    return list(_axis_jumps(np.asarray(knots, dtype=np.float64).tobytes(), int(degree),
                            float(lo), float(hi), tol.knot, tol.brep_parameter))


@functools.lru_cache(maxsize=256)
def _axis_jumps(knots: bytes, degree: int, lo: float, hi: float, knot_tol: float,
                parameter_tol: float) -> tuple[float, ...]:
    """:func:`axis_jumps` of a knot vector (its float64 bytes), kept: the surfaces of one
    file share a few knot vectors."""
    kn, mult = merge_knots(np.frombuffer(knots, dtype=np.float64), knot_tol)
    eps = parameter_tol * max(1.0, abs(lo), abs(hi))
    return tuple(float(k) for k, m in zip(kn, mult, strict=True)
                 if m >= degree + 1 and lo + eps < k < hi - eps)


def curve_jumps(nc: NurbsCurve, tol: Tolerance = DEFAULT) -> list[float]:
    u0, u1 = nc.range
    return axis_jumps(nc.knots, int(nc.degree), min(u0, u1), max(u0, u1), tol)


def _cells(lo: float, hi: float, cuts: list[float]) -> list[tuple[float, float]]:
    edges = [lo, *cuts, hi]
    return list(zip(edges[:-1], edges[1:], strict=True))


def split_curve(nc: NurbsCurve, tol: Tolerance = DEFAULT) -> list[NurbsCurve]:
    """The exact pieces of a curve between its jumps (one piece, the curve itself, when it
    has none), in increasing parameter order over its range."""
    cuts = curve_jumps(nc, tol)
    if not cuts:
        return [nc]
    u0, u1 = nc.range
    return [nc.restrict(a, b, tol) for a, b in _cells(min(u0, u1), max(u0, u1), cuts)]


def surface_jumps(ns: NurbsSurface, tol: Tolerance = DEFAULT
                  ) -> tuple[list[float], list[float]]:
    """(jumps in u, jumps in v) inside the surface's range."""
    s0, s1, t0, t1 = ns.range
    return (axis_jumps(ns.knots_u, int(ns.degree_u), s0, s1, tol),
            axis_jumps(ns.knots_v, int(ns.degree_v), t0, t1, tol))


def split_surface(ns: NurbsSurface, tol: Tolerance = DEFAULT
                  ) -> list[tuple[tuple[float, float, float, float], NurbsSurface]]:
    """((s0, s1, t0, t1), exact piece) for every cell between the jumps in u and v."""
    cu, cv = surface_jumps(ns, tol)
    s0, s1, t0, t1 = ns.range
    out = []
    for a, b in _cells(s0, s1, cu):
        for c, d in _cells(t0, t1, cv):
            out.append(((a, b, c, d), ns.restrict(a, b, c, d, tol)))
    return out


def jump_gaps(pieces: list[NurbsCurve]) -> list[tuple[float, float]]:
    """(parameter, distance between the left and the right limit) at each cut between
    consecutive pieces of :func:`split_curve`."""
    out = []
    for left, right in zip(pieces[:-1], pieces[1:], strict=True):
        t = float(left.range[1])
        a = left.evaluate([t])[0]
        b = right.evaluate([float(right.range[0])])[0]
        out.append((t, float(np.linalg.norm(np.asarray(a) - np.asarray(b)))))
    return out
