"""Curve sampling: the parameters of a polyline that meets a ctech, and ``curv`` elements."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wfbridge.diagnostics import Code, ConversionError, Location, Report, WfbridgeError, make_error
from wfbridge.freeform.tensor import curve_from_below
from wfbridge.geometry import angle_between, numpy_quiet, point_segment_distance
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .jumps import curve_jumps
from .techniques import bbox_diagonal, cap_technique, parse_technique

Func = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class CurveFuncs:
    """A curve to sample: t -> object-space points, tangents (None: estimated) and, for a
    curve on a surface, parameter-space points and the surface S(u, v)."""

    evalf: Func
    tangentf: Func | None = None
    uvf: Func | None = None
    surface_eval: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None


def element_location(el, number: int | None = None) -> Location:
    """The element's location with its name (``surf 3``: the third ``surf`` of its file)."""
    loc = el.location if isinstance(el.location, Location) else Location()
    if number is None:
        doc = el.doc
        same = [] if doc is None else [e for e in doc.iter_items() if type(e) is type(el)]
        number = next((k + 1 for k, e in enumerate(same) if e is el), 0)
    label = f"{el.keyword} {number}" if number else el.keyword
    return Location(loc.path, loc.line, loc.col, label)


def geometry_or_fail(el, location: Location, code: Code = Code.MESH_TESSELLATION_FAILED):
    """``el.geometry()``, or a ConversionError with ``code`` at ``location``."""
    try:
        return el.geometry()
    except WfbridgeError as exc:
        reason = exc.diagnostic.message if exc.diagnostic is not None else str(exc)
        raise make_error(code, f"{el.keyword} cannot be evaluated: {reason}", location,
                         cls=ConversionError) from exc
    except (IndexError, ValueError, ZeroDivisionError, FloatingPointError) as exc:
        # malformed element (e.g. a curv2 without `parm u`): not a crash
        raise make_error(code, f"{el.keyword} cannot be evaluated: "
                         f"{exc or type(exc).__name__}", location, cls=ConversionError) from exc


def _parametric_samples(b: np.ndarray, degree: int, tech: tuple | None,
                        max_points: int, limits: Limits) -> tuple[np.ndarray, bool]:
    """The breaks ``b`` plus the ``cparm`` pieces of every segment."""
    capped = False
    if tech is not None and tech[0] == "cparm":
        n = max(1, int(round(min(tech[1] * degree, max_points))))
        per = max(1, min(max_points, limits.max_tech_curve_points) // max(1, len(b) - 1))
        if n > per:
            n, capped = per, True
        if n > 1:
            f = np.arange(1, n) / n
            mids = (b[:-1, None] + (b[1:, None] - b[:-1, None]) * f[None, :]).ravel()
            b = np.concatenate([b, mids])
    return b, capped


def _split_mask(t: np.ndarray, tech: tuple | None, f: CurveFuncs, uv_scale, length,
                tol: Tolerance) -> np.ndarray:
    """Per piece of ``t``: does it break the technique (or the extra bounds)?"""
    a, c = t[:-1], t[1:]
    split = np.zeros(len(a), dtype=bool)
    p = f.evalf(t)
    mid = 0.5 * (a + c)
    pm = f.evalf(mid)
    maxlen = []
    if tech is not None and tech[0] == "cspace":
        maxlen.append(tech[1])
    if length is not None:
        maxlen.append(length)
    if maxlen:
        lim = min(maxlen)
        arc = np.linalg.norm(pm - p[:-1], axis=1) + np.linalg.norm(p[1:] - pm, axis=1)
        split |= arc > lim
    if tech is not None and tech[0] == "curv":
        q1 = f.evalf(0.75 * a + 0.25 * c)
        q3 = f.evalf(0.25 * a + 0.75 * c)
        dev = np.maximum.reduce([
            point_segment_distance(pm, p[:-1], p[1:]),
            point_segment_distance(q1, p[:-1], p[1:]),
            point_segment_distance(q3, p[:-1], p[1:]),
        ])
        if f.surface_eval is not None and f.uvf is not None:
            uvt = f.uvf(t)
            uvm = 0.5 * (uvt[:-1] + uvt[1:])
            sm = f.surface_eval(uvm[:, 0], uvm[:, 1])
            dev = np.maximum(dev, np.linalg.norm(sm - 0.5 * (p[:-1] + p[1:]), axis=1))
        split |= dev > tech[1]
        h = tol.tangent_step * (c - a)
        if f.tangentf is not None:
            ta, tc = f.tangentf(a + h), f.tangentf(c - h)
        else:
            ta = f.evalf(a + 2 * h) - f.evalf(a + h)
            tc = f.evalf(c - h) - f.evalf(c - 2 * h)
        split |= angle_between(ta, tc) > tech[2]
    if uv_scale is not None and f.uvf is not None:
        uv = f.uvf(t) / np.asarray(uv_scale)[None, :]
        split |= np.linalg.norm(np.diff(uv, axis=0), axis=1) > 1.0 + tol.length_slack
    return split


def sample(
    breaks: np.ndarray,
    degree: int,
    tech: tuple | None,
    funcs: CurveFuncs,
    *,
    extra: np.ndarray | None = None,
    uv_scale: tuple[float, float] | None = None,
    length: float | None = None,
    max_points: int | None = None,
    tol: Tolerance = DEFAULT,
    limits: Limits = DEFAULT_LIMITS,
) -> tuple[np.ndarray, bool]:
    """Parameters of a polyline approximating a parametric curve.

    Args:
        breaks: polynomial segment breaks in traversal order (first and last are the ends).
        degree: the curve's degree (``cparm``: res x degree pieces per segment).
        tech: ctech tuple or None (breaks only).
        funcs: the curve (see :class:`CurveFuncs`); with ``curv`` and a surface, the
            surface along the parameter-space chord must also stay within maxdist of
            the 3D chord, so that the triangles along the curve can meet the surface's
            criterion.
        extra: parameters that must be vertices (special points, seams).
        uv_scale: pieces are split until no piece is longer than 1 in (u / su, v / sv)
            (``cparmb``).
        length: an additional maximum object-space chord length.
        max_points: the point budget (default ``limits.max_curve_points``).

    Returns:
        (parameters in traversal order, capped) where capped says the point limit hit.
    """
    if max_points is None:
        max_points = limits.max_curve_points
    breaks = np.asarray(breaks, dtype=np.float64)
    reverse = len(breaks) > 1 and breaks[-1] < breaks[0]
    b = np.sort(breaks)
    lo, hi = float(b[0]), float(b[-1])
    b, capped = _parametric_samples(b, degree, tech, max_points, limits)
    if extra is not None and len(extra):
        e = np.asarray(extra, dtype=np.float64)
        e = e[(e >= lo) & (e <= hi)]
        b = np.concatenate([b, e])
    t = np.unique(b)
    # merge parameters closer than a tolerance (keeps the ends)
    eps = tol.sample_merge * max(1.0, abs(lo), abs(hi))
    if len(t) > 2:
        keep = np.concatenate([[True], np.diff(t) > eps])
        t = t[keep]
        t[-1] = hi
    adaptive = tech is not None and tech[0] in ("cspace", "curv")
    if adaptive or uv_scale is not None or length is not None:
        for _ in range(limits.max_sample_rounds):
            if len(t) >= max_points:
                capped = True
                break
            split = _split_mask(t, tech, funcs, uv_scale, length, tol)
            a, c = t[:-1], t[1:]
            split &= (c - a) > tol.min_split * max(1.0, hi - lo)
            if not split.any():
                break
            t = np.sort(np.concatenate([t, 0.5 * (a + c)[split]]))
        else:
            capped = True
    return (t[::-1].copy() if reverse else t), capped


@numpy_quiet
def tessellate_curve(curve, *, ctech=None, default_ctech=None, report: Report | None = None,
                     tol: Tolerance = DEFAULT, limits: Limits = DEFAULT_LIMITS,
                     location: Location | None = None):
    """Polyline of a ``curv`` with the ctech in force (or ``ctech`` to override).

    Returns:
        (params (k,), points (k, 3)); special points of the curve are vertices. At a
        jump (segments of a taylor or bmatrix curve that do not join) the parameter is
        there twice, with the left piece's limit from below and the right one's start:
        the pieces are the runs between repeated parameters.

    Raises:
        ConversionError: the curve cannot be evaluated (MESH_TESSELLATION_FAILED).
        ValueError: a technique is not valid.
    """
    loc = location if location is not None else element_location(curve)
    geom = geometry_or_fail(curve, loc)
    diag = bbox_diagonal(geom.points)
    tech = parse_technique(parse_technique(ctech, "ctech") or curve.state.ctech
                           or parse_technique(default_ctech, "ctech")
                           or ("curv", tol.default_chord * diag, tol.default_angle), "ctech")
    assert tech is not None
    tech = cap_technique(tech, "ctech", diag, len(geom.segment_breaks()) - 1, geom.degree,
                         report, loc, limits)
    doc = curve.doc
    refs = curve.special_points
    extra = np.asarray(doc.vp[refs, 0], dtype=np.float64) if len(refs) else None

    t, p, capped = _sample_pieces(geom, tech, extra, tol, limits)
    if capped and report is not None:
        report.warning(Code.MESH_TESSELLATION_FAILED, "curve sampling stopped at the point "
                       "limit", loc)
    return t, p


def _sample_pieces(geom, tech, extra, tol: Tolerance, limits: Limits
                   ) -> tuple[np.ndarray, np.ndarray, bool]:
    """(parameters, points, capped) of a curve sampled piece by piece between its jumps
    (taylor / bmatrix segments that do not join): each piece is sampled with its own
    values, ending at its limit from below, so a jump's parameter comes twice."""
    breaks = geom.segment_breaks()
    jumps = curve_jumps(geom, tol)
    increasing = breaks[-1] >= breaks[0]
    cells = np.split(np.sort(breaks), np.searchsorted(np.sort(breaks), jumps))
    pieces = []
    for k, cell in enumerate(cells):
        # each cell ends where the next one starts (the jump)
        b = np.concatenate([cell, cells[k + 1][:1]]) if k + 1 < len(cells) else cell
        pieces.append(b if increasing else b[::-1])
    if not increasing:
        pieces = pieces[::-1]
    ts, ps, capped = [], [], False
    for b in pieces:
        hi = float(np.max(b))

        def evalf(t, hi=hi):
            p = geom.evaluate(t)
            end = t >= hi
            if end.any():
                p[end] = curve_from_below(geom, t[end])
            return p

        def tanf(t):
            return geom.derivatives(t)[1]

        t, cap = sample(b, geom.degree, tech, CurveFuncs(evalf, tanf), extra=extra, tol=tol,
                        limits=limits)
        capped |= cap
        ts.append(t)
        ps.append(evalf(t))
    return np.concatenate(ts), np.concatenate(ps), capped
