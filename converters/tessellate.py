"""Tessellation of OBJ 3.0 free-form geometry with the approximation techniques.

``ctech`` (curves, trim/hole/special curves) and ``stech`` (surfaces) follow
docs/reference.md section 6; see ``docs/mesh.md`` for the rules, the defaults and the
``[wfbridge]`` decisions. Evaluation is done by :mod:`wfbridge.freeform` only.

Public API::

    tessellate(doc, *, stech=None, ctech=None, default_stech=None, default_ctech=None,
               triangulate=False, merge=True, report=None) -> Document
    tessellate_document(doc, ...same...) -> Tessellation   # with per-surface meshes
    tessellate_surface(surface, *, stech=None, ctech=None, ...) -> SurfaceMesh
    tessellate_curve(curve, *, ctech=None) -> (params, points)
    tessellate_file(in_path, out_path, *, stech=None, ctech=None, triangulate=False,
                    report=None) -> Report
    parse_technique(text_or_tuple, kind) -> tuple

Parameter-space work:

* ``cparma`` on an untrimmed surface without special curves or points is a
  structured grid (exact counts: each patch ``ures*degu`` by ``vres*degv``
  cells, two triangles each).
* everything else is a constrained Delaunay triangulation in (u, v) with the
  trim, hole and special-curve polylines as constraint segments, special points
  as vertices, and the grid or quadtree of the technique inside (``pythoncdt``,
  the bindings of artem-ogre/CDT, MPL-2.0). Triangles are kept by region (trim
  minus holes).
* ``cparmb``, ``cspace`` and ``curv`` refine the triangulation (Delaunay
  refinement by edge midpoints and centroids) until their criterion holds on
  every edge that is not a constraint.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    MissingExtraError,
    Report,
    WfbridgeError,
    require,
)

__all__ = [
    "SurfaceMesh",
    "TessellateSummary",
    "Tessellation",
    "parse_technique",
    "tessellate",
    "tessellate_curve",
    "tessellate_document",
    "tessellate_file",
    "tessellate_surface",
]

EXTRA = "mesh"

#: Relative chord tolerance of the default technique (times the bounding-box diagonal
#: of the element's control points) and its angle in degrees.
DEFAULT_RELATIVE_DISTANCE = 1e-3
DEFAULT_ANGLE = 10.0

#: Safety limits for data from strangers.
MAX_CURVE_POINTS = 5_000
MAX_SURFACE_POINTS = 400_000
MAX_REFINE_PASSES = 10
MAX_QUADTREE_DEPTH = 14
MAX_QUADTREE_LEAVES = 100_000
#: Bounds on what a technique may ask for (values from the file are capped to these,
#: with a MESH_TESSELLATION_FAILED warning): samples per curve and grid lines per
#: surface direction of the parametric techniques, and the finest distance of
#: ``cspace`` / ``curv`` relative to the element's bounding-box diagonal.
MAX_TECH_CURVE_POINTS = 1_000
MAX_TECH_GRID_LINES = 300
MIN_RELATIVE_SPACE = 1e-2
MIN_RELATIVE_CHORD = 1e-6
MIN_ANGLE = 0.5

_STECH_ARGS = {"cparma": 2, "cparmb": 1, "cspace": 1, "curv": 2}
_CTECH_ARGS = {"cparm": 1, "cspace": 1, "curv": 2}


# --------------------------------------------------------------------------- techniques


def parse_technique(value, kind: str = "stech") -> tuple | None:
    """A technique as the tuple the document model uses.

    Args:
        value: ``"cparma 2 2"``, ``["cparma", 2, 2]``, ``("curv", 0.1, 10)`` or None.
        kind: ``"stech"`` or ``"ctech"``.

    Returns:
        ``("cparma", 2.0, 2.0)`` style tuple, or None for None.

    Raises:
        ValueError: unknown technique name or wrong number of values.
    """
    if value is None:
        return None
    if isinstance(value, str):
        parts: list = value.replace(",", " ").split()
    else:
        parts = list(value)
    if not parts:
        raise ValueError(f"empty {kind}")
    name = str(parts[0])
    table = _STECH_ARGS if kind == "stech" else _CTECH_ARGS
    if name not in table:
        raise ValueError(f"unknown {kind} {name!r}; one of {', '.join(table)}")
    if len(parts) - 1 != table[name]:
        raise ValueError(f"{kind} {name} takes {table[name]} value(s), got {len(parts) - 1}")
    try:
        nums = tuple(float(x) for x in parts[1:])
    except (TypeError, ValueError):
        raise ValueError(f"{kind} {name}: values must be numbers: {parts[1:]}") from None
    if any(not math.isfinite(x) or x < 0 for x in nums):
        raise ValueError(f"{kind} {name}: values must be finite and >= 0: {nums}")
    if name in ("cspace", "curv") and nums[0] <= 0:
        raise ValueError(f"{kind} {name}: the distance must be > 0")
    return (name, *nums)


def _diag(points: np.ndarray) -> float:
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return 1.0
    ext = pts.max(axis=0) - pts.min(axis=0)
    m = float(np.max(np.abs(ext)))
    if not m > 0 or not math.isfinite(m):
        return 1.0 if not m > 0 else float(np.finfo(np.float64).max)
    d = m * float(np.linalg.norm(ext / m))  # scaled: no overflow for huge coordinates
    return d if math.isfinite(d) and d > 0 else m


def _cap_technique(tech: tuple, kind: str, diag: float, nseg: int, degree: int,
                   report: Report | None, location) -> tuple:
    """``tech`` with its values bounded so that one element never asks for more than
    MAX_TECH_CURVE_POINTS samples per curve (MAX_TECH_GRID_LINES per surface direction)
    or distances finer than MIN_RELATIVE_* x diag; a warning says when it was capped."""
    name = tech[0]
    vals = list(tech[1:])
    nseg = max(1, int(nseg))
    degree = max(1, int(degree))
    limit = MAX_TECH_CURVE_POINTS if kind == "ctech" else MAX_TECH_GRID_LINES
    if name == "cparmb":
        limit //= 4   # edge-length refinement: several points per grid cell
    if name in ("cparm", "cparma", "cparmb"):
        top = max(1.0, limit / (nseg * degree))
        vals = [min(x, top) for x in vals]
    elif name == "cspace":
        floor = MIN_RELATIVE_SPACE * diag
        vals[0] = max(vals[0], floor)
    elif name == "curv":
        vals[0] = max(vals[0], MIN_RELATIVE_CHORD * diag)
        vals[1] = max(vals[1], MIN_ANGLE)
    capped = (name, *vals)
    if capped != tuple(tech) and report is not None:
        report.warning(Code.MESH_TESSELLATION_FAILED,
                       f"{kind} {name} {' '.join(f'{x:g}' for x in tech[1:])} asks for too fine a "
                       f"tessellation; capped to {kind} {name} "
                       f"{' '.join(f'{x:g}' for x in vals)}", location)
    return capped


def _default_stech(points: np.ndarray) -> tuple:
    return ("curv", DEFAULT_RELATIVE_DISTANCE * _diag(points), DEFAULT_ANGLE)


def _ctech_from_stech(stech: tuple) -> tuple:
    """The ctech used for a surface's curves when no ctech is in force: it follows the stech."""
    name = stech[0]
    if name == "cparma":
        return ("cparm", max(1.0, stech[1], stech[2]))
    if name == "cparmb":
        return ("cparm", max(1.0, stech[1]))
    if name == "cspace":
        return ("cspace", stech[1])
    return ("curv", stech[1], stech[2])


def _angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles in degrees between rows of a and b (0 where either is zero)."""
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    dot = np.einsum("...i,...i->...", a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = dot / (na * nb)
    c = np.where((na > 0) & (nb > 0), np.clip(c, -1.0, 1.0), 1.0)
    return np.degrees(np.arccos(c))


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points p from segments a-b (row-wise, any dimension)."""
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.einsum("...i,...i->...", p - a, ab) / denom
    s = np.where(denom > 0, np.clip(s, 0.0, 1.0), 0.0)
    foot = a + s[..., None] * ab
    return np.linalg.norm(p - foot, axis=-1)


# --------------------------------------------------------------------------- curve sampling


def _sample(
    breaks: np.ndarray,
    degree: int,
    tech: tuple | None,
    evalf: Callable[[np.ndarray], np.ndarray],
    tangentf: Callable[[np.ndarray], np.ndarray] | None,
    *,
    extra: np.ndarray | None = None,
    uvf: Callable[[np.ndarray], np.ndarray] | None = None,
    uv_scale: tuple[float, float] | None = None,
    length: float | None = None,
    surface_eval: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    max_points: int = MAX_CURVE_POINTS,
) -> tuple[np.ndarray, bool]:
    """Parameters of a polyline approximating a parametric curve.

    Args:
        breaks: polynomial segment breaks in traversal order (first and last are the ends).
        degree: the curve's degree (``cparm``: res x degree pieces per segment).
        tech: ctech tuple or None (breaks only).
        evalf: t -> (m, 3) object-space points.
        tangentf: t -> (m, 3) object-space tangents (``curv``); None estimates them.
        extra: parameters that must be vertices (special points, seams).
        uvf, uv_scale: t -> (m, 2) parameter-space points; pieces are split until no
            piece is longer than 1 in (u / su, v / sv) (``cparmb``).
        length: an additional maximum object-space chord length.
        surface_eval: for curves on a surface, S(u, v); with ``curv`` the surface along
            the parameter-space chord must also stay within maxdist of the 3D chord, so
            that the triangles along the curve can meet the surface's criterion.

    Returns:
        (parameters in traversal order, capped) where capped says the point limit hit.
    """
    breaks = np.asarray(breaks, dtype=np.float64)
    reverse = len(breaks) > 1 and breaks[-1] < breaks[0]
    b = np.sort(breaks)
    lo, hi = float(b[0]), float(b[-1])
    capped = False
    if tech is not None and tech[0] == "cparm":
        n = max(1, int(round(min(tech[1] * degree, max_points))))
        per = max(1, min(max_points, MAX_TECH_CURVE_POINTS) // max(1, len(b) - 1))
        if n > per:
            n, capped = per, True
        if n > 1:
            f = np.arange(1, n) / n
            mids = (b[:-1, None] + (b[1:, None] - b[:-1, None]) * f[None, :]).ravel()
            b = np.concatenate([b, mids])
    if extra is not None and len(extra):
        e = np.asarray(extra, dtype=np.float64)
        e = e[(e >= lo) & (e <= hi)]
        b = np.concatenate([b, e])
    t = np.unique(b)
    # merge parameters closer than a tolerance (keeps the ends)
    eps = 1e-12 * max(1.0, abs(lo), abs(hi))
    if len(t) > 2:
        keep = np.concatenate([[True], np.diff(t) > eps])
        t = t[keep]
        t[-1] = hi
    adaptive = tech is not None and tech[0] in ("cspace", "curv")
    if adaptive or uv_scale is not None or length is not None:
        for _ in range(60):
            if len(t) >= max_points:
                capped = True
                break
            a, c = t[:-1], t[1:]
            split = np.zeros(len(a), dtype=bool)
            p = evalf(t)
            mid = 0.5 * (a + c)
            pm = evalf(mid)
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
                q1 = evalf(0.75 * a + 0.25 * c)
                q3 = evalf(0.25 * a + 0.75 * c)
                dev = np.maximum.reduce([
                    _point_segment_distance(pm, p[:-1], p[1:]),
                    _point_segment_distance(q1, p[:-1], p[1:]),
                    _point_segment_distance(q3, p[:-1], p[1:]),
                ])
                if surface_eval is not None and uvf is not None:
                    uvt = uvf(t)
                    uvm = 0.5 * (uvt[:-1] + uvt[1:])
                    sm = surface_eval(uvm[:, 0], uvm[:, 1])
                    dev = np.maximum(dev, np.linalg.norm(sm - 0.5 * (p[:-1] + p[1:]), axis=1))
                split |= dev > tech[1]
                h = 1e-7 * (c - a)
                if tangentf is not None:
                    ta, tc = tangentf(a + h), tangentf(c - h)
                else:
                    ta = evalf(a + 2 * h) - evalf(a + h)
                    tc = evalf(c - h) - evalf(c - 2 * h)
                split |= _angle_between(ta, tc) > tech[2]
            if uv_scale is not None and uvf is not None:
                uv = uvf(t) / np.asarray(uv_scale)[None, :]
                split |= np.linalg.norm(np.diff(uv, axis=0), axis=1) > 1.0 + 1e-9
            split &= (c - a) > 1e-9 * max(1.0, hi - lo)
            if not split.any():
                break
            t = np.sort(np.concatenate([t, mid[split]]))
        else:
            capped = True
    return (t[::-1].copy() if reverse else t), capped


# --------------------------------------------------------------------------- results


@dataclass(eq=False)
class SurfaceMesh:
    """The triangulation of one surface.

    Attributes:
        uv: (n, 2) parameters of the vertices (global parameters of the surface).
        points: (n, 3) positions S(u, v).
        texcoords: (n, 3) texture coordinates (surf vt refs interpolated, else (u, v, 0)).
        normals: (n, 3) unit normals (surf vn refs interpolated, else true normals).
        triangles: (m, 3) int64 vertex indices, counter-clockwise in (u, v).
        technique: the stech used; ``ctech`` the ctech used for its curves.
        structured: True when the cparma grid path was used (exact counts).
        tags: {seam tag: vertex index} for vertices shared with other surfaces.
        boundary: list of (k, 2) polylines in (u, v) that were constraints
            (loops closed implicitly, special curves open), kinds in ``boundary_kinds``.
    """

    uv: np.ndarray
    points: np.ndarray
    texcoords: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    technique: tuple
    ctech: tuple
    structured: bool = False
    tags: dict = field(default_factory=dict)
    boundary: list = field(default_factory=list)
    boundary_kinds: list = field(default_factory=list)
    surface: object = None
    geometry: object = None

    @property
    def n_vertices(self) -> int:
        return len(self.uv)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def area(self) -> float:
        p = self.points[self.triangles]
        return float(0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                          axis=1).sum())


@dataclass(eq=False)
class Tessellation:
    """Everything :func:`tessellate_document` made.

    Attributes:
        document: the polygon document (v, vt, vn, f, l, p) with the source's state.
        surfaces: one :class:`SurfaceMesh` per tessellated ``surf`` (None for a failure),
            in ``doc.surfaces`` order, before seams were welded.
        curves: (params, points) per ``curv``.
        vertex_map: per surface, the index in ``document.v`` of each mesh vertex.
        report: diagnostics (MESH_* codes).
    """

    document: object
    surfaces: list
    curves: list
    vertex_map: list
    report: Report


# --------------------------------------------------------------------------- geometry helpers


def _geometry_or_fail(el, report: Report | None):
    try:
        return el.geometry()
    except WfbridgeError as exc:
        raise ConversionError(f"{el.keyword} at {el.location}: cannot be evaluated: {exc}",
                              exc.diagnostic) from exc
    except (IndexError, ValueError, ZeroDivisionError, FloatingPointError) as exc:
        # malformed element (e.g. a curv2 without `parm u`): not a crash
        raise ConversionError(f"{el.keyword} at {el.location}: cannot be evaluated: "
                              f"{exc or type(exc).__name__}") from exc


def _surface_curve_funcs(geom, g2):
    def uvf(t):
        return g2.evaluate(t)[:, :2]

    def evalf(t):
        uv = uvf(t)
        return geom.evaluate(uv[:, 0], uv[:, 1])

    def tanf(t):
        _, d = g2.derivatives(t)
        uv = uvf(t)
        _, su, sv = geom.derivatives(uv[:, 0], uv[:, 1])
        return su * d[:, :1] + sv * d[:, 1:2]

    return uvf, evalf, tanf


@dataclass
class _Polyline:
    uv: np.ndarray          # (k, 2)
    closed: bool
    kind: str               # "trim", "hole", "range", "scrv"
    tags: list              # per point: tag or None


def _curve_sp_params(doc, curve2d) -> np.ndarray:
    refs = curve2d.special_points
    if len(refs) == 0:
        return np.zeros(0)
    return np.asarray(doc.vp[refs, 0], dtype=np.float64)


def _loop_polyline(surface, loop, geom, ctech, doc, extra_len, uv_scale, report,
                   capped_flag) -> _Polyline:
    pts = []
    curves2d = doc.curves2d
    for piece in loop.pieces:
        if not 0 <= piece.curve < len(curves2d):
            raise ConversionError(f"{loop.kind} at {loop.location}: curv2 {piece.curve + 1} "
                                  "does not exist")
        c2 = curves2d[piece.curve]
        g2 = _geometry_or_fail(c2, report)
        breaks = g2.direction.segment_breaks((piece.u0, piece.u1))
        uvf, evalf, tanf = _surface_curve_funcs(geom, g2)
        t, capped = _sample(breaks, g2.degree, ctech, evalf, tanf,
                            extra=_curve_sp_params(doc, c2), uvf=uvf, uv_scale=uv_scale,
                            length=extra_len, surface_eval=geom.evaluate)
        capped_flag[0] |= capped
        uv = uvf(t)
        if pts:
            uv = uv[1:]
        pts.append(uv)
    uv = np.concatenate(pts) if pts else np.zeros((0, 2))
    closed = loop.kind != "scrv"
    if closed and len(uv) > 1:
        scale = max(1e-300, float(np.ptp(uv, axis=0).max()))
        if np.linalg.norm(uv[-1] - uv[0]) <= 1e-6 * scale:
            uv = uv[:-1]
        else:
            if report is not None:
                report.warning(Code.MESH_TRIM_FAILED,
                               f"{loop.kind} loop does not close; closed with a straight edge",
                               loop.location)
    s0, s1, t0, t1 = geom.range
    tol = 1e-9 * max(1.0, s1 - s0, t1 - t0)
    if len(uv) and ((uv[:, 0] < s0 - tol).any() or (uv[:, 0] > s1 + tol).any()
                    or (uv[:, 1] < t0 - tol).any() or (uv[:, 1] > t1 + tol).any()):
        if report is not None:
            report.warning(Code.MESH_TRIM_FAILED,
                           f"{loop.kind} loop leaves the surface's range "
                           f"u {s0:g}..{s1:g}, v {t0:g}..{t1:g}; clipped to the range",
                           loop.location)
        uv = _clip_to_range(uv, (s0, s1, t0, t1), closed)
    if closed and len(uv) < 3:
        raise ConversionError(f"{loop.kind} at {loop.location}: its approximation has only "
                              f"{len(uv)} point(s); use a finer ctech")
    return _Polyline(uv, closed, loop.kind, [None] * len(uv))


def _clip_to_range(uv: np.ndarray, rng, closed: bool) -> np.ndarray:
    """A polyline clipped to the range rectangle: Sutherland-Hodgman for a closed loop,
    clamping for an open one; consecutive duplicates removed."""
    s0, s1, t0, t1 = rng
    if not closed:
        out = np.stack([np.clip(uv[:, 0], s0, s1), np.clip(uv[:, 1], t0, t1)], axis=1)
    else:
        pts = [tuple(p) for p in uv]
        for axis, bound, keep_ge in ((0, s0, True), (0, s1, False), (1, t0, True),
                                     (1, t1, False)):
            if not pts:
                break
            res = []
            for i, cur in enumerate(pts):
                prev = pts[i - 1]
                cin = cur[axis] >= bound if keep_ge else cur[axis] <= bound
                pin = prev[axis] >= bound if keep_ge else prev[axis] <= bound
                if cin != pin:
                    d = cur[axis] - prev[axis]
                    f = (bound - prev[axis]) / d if d != 0 else 0.0
                    x = (prev[0] + f * (cur[0] - prev[0]), prev[1] + f * (cur[1] - prev[1]))
                    x = (bound, x[1]) if axis == 0 else (x[0], bound)
                    res.append(x)
                if cin:
                    res.append(cur)
            pts = res
        out = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if len(out) > 1:
        keep = np.concatenate([[True], np.any(np.diff(out, axis=0) != 0, axis=1)])
        out = out[keep]
        if closed and len(out) > 1 and np.all(out[-1] == out[0]):
            out = out[:-1]
    return out


def _range_polyline(geom, border, ctech, explicit: bool, extra_len, uv_scale,
                    capped_flag) -> _Polyline:
    """The implicit loop along the range, counter-clockwise, through the grid's border points
    (and, when a ctech is in force, its samples of the border iso-curves)."""
    s0, s1, t0, t1 = geom.range
    du, dv = geom.degrees
    sides = []

    def side(fixed_is_u: bool, fixed: float, a: float, b: float, lines: np.ndarray, deg: int):
        lines = np.asarray(lines, dtype=np.float64)
        lo, hi = min(a, b), max(a, b)
        inner = lines[(lines > lo) & (lines < hi)]
        if fixed_is_u:
            breaks = geom.direction_v.segment_breaks((a, b))

            def evalf(t):
                return geom.evaluate(np.full_like(t, fixed), t)

            def tanf(t):
                return geom.derivatives(np.full_like(t, fixed), t)[2]

            def uvf(t):
                return np.stack([np.full_like(t, fixed), t], axis=1)
        else:
            breaks = geom.direction_u.segment_breaks((a, b))

            def evalf(t):
                return geom.evaluate(t, np.full_like(t, fixed))

            def tanf(t):
                return geom.derivatives(t, np.full_like(t, fixed))[1]

            def uvf(t):
                return np.stack([t, np.full_like(t, fixed)], axis=1)
        tech = ctech if explicit else None
        t, capped = _sample(breaks, deg, tech, evalf, tanf, extra=inner, uvf=uvf,
                            uv_scale=uv_scale, length=extra_len, surface_eval=geom.evaluate)
        capped_flag[0] |= capped
        return uvf(t)[:-1]

    bottom, right, top, left = border
    sides.append(side(False, t0, s0, s1, bottom, du))   # bottom, u increasing
    sides.append(side(True, s1, t0, t1, right, dv))     # right, v increasing
    sides.append(side(False, t1, s1, s0, top, du))      # top, u decreasing
    sides.append(side(True, s0, t1, t0, left, dv))      # left, v decreasing
    uv = np.concatenate(sides)
    return _Polyline(uv, True, "range", [None] * len(uv))


def _insert_forced(polys: list[_Polyline], forced: list[tuple[np.ndarray, object]],
                   report, location) -> None:
    """Insert seam points (uv, tag) into the polyline they lie on (nearest segment)."""
    for uv, tag in forced:
        best = None
        for pi, pl in enumerate(polys):
            k = len(pl.uv)
            if k < 2:
                continue
            a = pl.uv
            b = np.roll(pl.uv, -1, axis=0) if pl.closed else pl.uv[1:]
            a = a[: len(b)]
            d = _point_segment_distance(uv[None, :], a, b)
            seg_len = np.linalg.norm(b - a, axis=1)
            j = int(np.argmin(d))
            if d[j] <= 0.25 * seg_len[j] + 1e-9 and (best is None or d[j] < best[0]):
                best = (float(d[j]), pi, j, float(seg_len[j]))
        if best is None:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED,
                               "a con seam point is not on the surface's boundary", location)
            continue
        _, pi, j, seg_len = best
        pl = polys[pi]
        a = pl.uv[j]
        b = pl.uv[(j + 1) % len(pl.uv)]
        snap = max(1e-3 * seg_len, 1e-12)
        if np.linalg.norm(uv - a) <= snap and pl.tags[j] is None:
            pl.uv[j] = uv
            pl.tags[j] = tag
        elif np.linalg.norm(uv - b) <= snap and pl.tags[(j + 1) % len(pl.uv)] is None:
            jj = (j + 1) % len(pl.uv)
            pl.uv[jj] = uv
            pl.tags[jj] = tag
        else:
            pl.uv = np.insert(pl.uv, j + 1, uv, axis=0)
            pl.tags.insert(j + 1, tag)


# --------------------------------------------------------------------------- point-in-region


def _inside_loop(points: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon for a closed polyline (k, 2)."""
    n = len(points)
    out = np.zeros(n, dtype=bool)
    if len(loop) < 3 or n == 0:
        return out
    a = loop
    b = np.roll(loop, -1, axis=0)
    ay, by, ax, bx = a[:, 1], b[:, 1], a[:, 0], b[:, 0]
    chunk = max(1, 4_000_000 // len(loop))
    for s in range(0, n, chunk):
        p = points[s:s + chunk]
        x, y = p[:, :1], p[:, 1:2]
        cond = (ay[None, :] > y) != (by[None, :] > y)
        with np.errstate(invalid="ignore", divide="ignore"):
            xi = ax[None, :] + (y - ay[None, :]) * (bx - ax)[None, :] / (by - ay)[None, :]
        crossing = cond & (x < xi)
        out[s:s + chunk] = (np.count_nonzero(crossing, axis=1) % 2) == 1
    return out


def _in_domain(points: np.ndarray, regions: list[tuple[np.ndarray, list[np.ndarray]]]
               ) -> np.ndarray:
    inside = np.zeros(len(points), dtype=bool)
    for outer, holes in regions:
        r = _inside_loop(points, outer)
        for h in holes:
            r &= ~_inside_loop(points, h)
        inside |= r
    return inside


def _min_scaled_distance(points: np.ndarray, scale: np.ndarray, a: np.ndarray,
                         b: np.ndarray) -> np.ndarray:
    """Per point, the smallest distance to the segments a-b in coordinates divided by
    that point's scale (2,)."""
    n = len(points)
    out = np.full(n, np.inf)
    if len(a) == 0 or n == 0:
        return out
    chunk = max(1, 2_000_000 // len(a))
    for s in range(0, n, chunk):
        p = points[s:s + chunk, None, :]
        sc = scale[s:s + chunk, None, :]
        aa = (a[None, :, :] - p) / sc
        bb = (b[None, :, :] - p) / sc
        d = _point_segment_distance(np.zeros_like(aa), aa, bb)
        out[s:s + chunk] = d.min(axis=1)
    return out


# --------------------------------------------------------------------------- grids


def _cparma_lines(breaks: np.ndarray, res: float, degree: int) -> np.ndarray:
    n = max(1, int(round(min(res * degree, MAX_TECH_GRID_LINES))))
    n = min(n, max(1, MAX_TECH_GRID_LINES // max(1, len(breaks) - 1)))
    f = np.arange(n) / n
    lines = (breaks[:-1, None] + (breaks[1:, None] - breaks[:-1, None]) * f[None, :]).ravel()
    return np.concatenate([lines, breaks[-1:]])


def _quadtree(geom, ub, vb, tech, bbox, report, location) -> np.ndarray:
    """Leaves (n, 4) = (u0, u1, v0, v1) split until the cspace or curv criterion holds."""
    uu0, vv0 = np.meshgrid(ub[:-1], vb[:-1], indexing="ij")
    uu1, vv1 = np.meshgrid(ub[1:], vb[1:], indexing="ij")
    leaves = np.stack([uu0.ravel(), uu1.ravel(), vv0.ravel(), vv1.ravel()], axis=1)
    done = []
    active = leaves
    if bbox is not None:
        over = ((active[:, 1] >= bbox[0]) & (active[:, 0] <= bbox[1])
                & (active[:, 3] >= bbox[2]) & (active[:, 2] <= bbox[3]))
        done.append(active[~over])
        active = active[over]
    name = tech[0]
    for _depth in range(MAX_QUADTREE_DEPTH + 1):
        if len(active) == 0:
            break
        u0, u1, v0, v1 = active.T
        um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        us = np.stack([u0, u1, u0, u1, um, um, u0, u1, um], axis=1)
        vs = np.stack([v0, v0, v1, v1, v0, v1, vm, vm, vm], axis=1)
        if name == "curv":
            p, su, sv = geom.derivatives(us.ravel(), vs.ravel())
            nrm = np.cross(su, sv).reshape(-1, 9, 3)
        else:
            p = geom.evaluate(us.ravel(), vs.ravel())
        p = p.reshape(-1, 9, 3)
        p00, p10, p01, p11, pb, pt, pl, pr, pc = (p[:, i] for i in range(9))
        if name == "cspace":
            lim = tech[1]
            len_u = np.maximum(np.linalg.norm(pb - p00, axis=1) + np.linalg.norm(p10 - pb, axis=1),
                               np.linalg.norm(pt - p01, axis=1) + np.linalg.norm(p11 - pt, axis=1))
            len_v = np.maximum(np.linalg.norm(pl - p00, axis=1) + np.linalg.norm(p01 - pl, axis=1),
                               np.linalg.norm(pr - p10, axis=1) + np.linalg.norm(p11 - pr, axis=1))
            diag = np.maximum(np.linalg.norm(p11 - p00, axis=1), np.linalg.norm(p01 - p10, axis=1))
            split_u = len_u > lim
            split_v = len_v > lim
            both_ok = ~split_u & ~split_v & (diag > lim)
            split_u |= both_ok & (len_u >= len_v)
            split_v |= both_ok & (len_v > len_u)
        else:
            lim, ang = tech[1], tech[2]
            dev_u = np.maximum(np.linalg.norm(pb - 0.5 * (p00 + p10), axis=1),
                               np.linalg.norm(pt - 0.5 * (p01 + p11), axis=1))
            dev_v = np.maximum(np.linalg.norm(pl - 0.5 * (p00 + p01), axis=1),
                               np.linalg.norm(pr - 0.5 * (p10 + p11), axis=1))
            dev_c = np.maximum(np.linalg.norm(pc - 0.5 * (p00 + p11), axis=1),
                               np.linalg.norm(pc - 0.5 * (p10 + p01), axis=1))
            n00, n10, n01, n11 = (nrm[:, i] for i in range(4))
            ang_u = np.maximum(_angle_between(n00, n10), _angle_between(n01, n11))
            ang_v = np.maximum(_angle_between(n00, n01), _angle_between(n10, n11))
            split_u = (dev_u > lim) | (ang_u > ang)
            split_v = (dev_v > lim) | (ang_v > ang)
            centre = ~split_u & ~split_v & (dev_c > lim)
            split_u |= centre
            split_v |= centre
        tiny_u = (u1 - u0) <= 1e-9 * max(1.0, abs(float(ub[-1] - ub[0])))
        tiny_v = (v1 - v0) <= 1e-9 * max(1.0, abs(float(vb[-1] - vb[0])))
        # a pole (rational weights 0 or of mixed sign) is not refined towards
        finite = np.isfinite(p).all(axis=(1, 2))
        split_u &= ~tiny_u & finite
        split_v &= ~tiny_v & finite
        keep = ~(split_u | split_v)
        done.append(active[keep])
        nxt = []
        su_only = split_u & ~split_v
        sv_only = split_v & ~split_u
        sb = split_u & split_v
        a = active[su_only]
        if len(a):
            m = 0.5 * (a[:, 0] + a[:, 1])
            nxt += [np.stack([a[:, 0], m, a[:, 2], a[:, 3]], 1),
                    np.stack([m, a[:, 1], a[:, 2], a[:, 3]], 1)]
        a = active[sv_only]
        if len(a):
            m = 0.5 * (a[:, 2] + a[:, 3])
            nxt += [np.stack([a[:, 0], a[:, 1], a[:, 2], m], 1),
                    np.stack([a[:, 0], a[:, 1], m, a[:, 3]], 1)]
        a = active[sb]
        if len(a):
            mu = 0.5 * (a[:, 0] + a[:, 1])
            mv = 0.5 * (a[:, 2] + a[:, 3])
            nxt += [np.stack([a[:, 0], mu, a[:, 2], mv], 1),
                    np.stack([mu, a[:, 1], a[:, 2], mv], 1),
                    np.stack([a[:, 0], mu, mv, a[:, 3]], 1),
                    np.stack([mu, a[:, 1], mv, a[:, 3]], 1)]
        active = np.concatenate(nxt) if nxt else np.zeros((0, 4))
        if sum(len(d) for d in done) + len(active) > MAX_QUADTREE_LEAVES:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED,
                               "quadtree refinement stopped at the size limit", location)
            break
    else:
        if report is not None and len(active):
            report.warning(Code.MESH_TESSELLATION_FAILED,
                           "quadtree refinement stopped at the depth limit", location)
    done.append(active)
    return np.concatenate(done)


# --------------------------------------------------------------------------- triangulation


#: ``min_dist_to_constraint_edge`` of CDT (relative to the length of the edge being
#: inserted) for the tries of a triangulation with constraints: exact first (as
#: Shewchuk's Triangle did), then within rounding errors.
_CDT_EDGE_TOLERANCES = (0.0, 1e-14, 1e-12)


def _cdt(vertices: np.ndarray, segments: np.ndarray):
    """Constrained Delaunay triangulation in the plane (``pythoncdt``, artem-ogre/CDT).

    Args:
        vertices: (n, 2) points; exact duplicates are allowed (they are inserted once,
            and the first of them is the one the triangles use).
        segments: (k, 2) indices into ``vertices``: constraint edges. Edges that cross
            are split at their intersection (a new vertex), an edge through a vertex
            is split there.

    Returns:
        (points, triangles, constraint edges): ``points`` are the n input points
        followed by the intersection points CDT added; ``triangles`` (counter-clockwise)
        and the constraint edges (split as in the mesh) index into it. With segments,
        the triangles outside the outermost constraints are left out (the triangulation
        of the convex hull eaten from outside up to the first constraint); without, the
        triangulation of the convex hull is returned.
    """
    cdt = require("pythoncdt", EXTRA)
    pts = np.ascontiguousarray(np.asarray(vertices, dtype=np.float64).reshape(-1, 2))
    n = len(pts)
    if n < 3:
        raise ConversionError("fewer than three points to triangulate")
    # CDT refuses duplicated points: insert each position once (the first seen)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    srt = pts[order]
    dup = np.zeros(n, dtype=bool)
    dup[1:] = (srt[1:] == srt[:-1]).all(axis=1)
    if not dup.any():
        rep = np.arange(n, dtype=np.int64)
        ins = pts
        to_ins = None
    else:
        grp = np.cumsum(~dup) - 1                    # position group, in sorted order
        first = np.full(int(grp[-1]) + 1, n, dtype=np.int64)
        np.minimum.at(first, grp, order)
        go = np.argsort(first)
        rep = first[go]                              # inserted vertex -> input index
        rank = np.empty(len(go), dtype=np.int64)
        rank[go] = np.arange(len(go))
        to_ins = np.empty(n, dtype=np.int64)
        to_ins[order] = rank[grp]                    # input index -> inserted vertex
        ins = np.ascontiguousarray(pts[rep])
    if len(ins) < 3:
        raise ConversionError("fewer than three distinct points to triangulate")
    segs = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
    if len(segs):
        if to_ins is not None:
            segs = to_ins[segs]
        segs = segs[segs[:, 0] != segs[:, 1]]
    segs_c = np.ascontiguousarray(segs, dtype=np.uintc)
    for k, tol in enumerate(_CDT_EDGE_TOLERANCES):
        t = cdt.Triangulation(cdt.VertexInsertionOrder.AUTO,
                              cdt.IntersectingConstraintEdges.TRY_RESOLVE, tol)
        t.insert_vertices(ins)
        if not len(segs):
            t.erase_super_triangle()
            break
        try:
            t.insert_edges(segs_c)
        except RuntimeError:
            # e.g. "computed split vertex is invalid": crossing constraints where one
            # of them runs exactly through a vertex; a vertex within a rounding error
            # of the edge counts as on it in the next try
            if k == len(_CDT_EDGE_TOLERANCES) - 1:
                raise
            continue
        t.erase_outer_triangles()
        break
    va = t.vertices_array(copy=False)
    out_v = np.stack([va["x"], va["y"]], axis=1)
    m = len(ins)
    # inserted vertex -> output index (input points first, then the added ones)
    remap = np.concatenate([rep, n + np.arange(len(out_v) - m, dtype=np.int64)])
    tris = remap[np.asarray(t.triangles_array(copy=False)["vertices"], dtype=np.int64)
                 .reshape(-1, 3)]
    fixed = np.zeros((0, 2), dtype=np.int64)
    if len(segs) and len(tris):
        # the constraint edges: the input segments that are still whole, and the pieces
        # of those CDT split (at a vertex on them or a crossing), as far as they are
        # edges of the triangles kept (CDT also keeps those of erased triangles)
        cand = [segs]
        pieces = [(e.v1, e.v2) for e, _ in t.piece_to_originals_iter()]
        if pieces:
            cand.append(np.asarray(pieces, dtype=np.int64))
        cand = remap[np.concatenate(cand)]
        nv = len(pts) + len(out_v) - m
        ck = _edge_keys(cand, nv)
        tk = np.sort(_edge_keys(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]],
                                                tris[:, [2, 0]]]), nv))
        pos = np.minimum(np.searchsorted(tk, ck), len(tk) - 1)
        keep = np.nonzero(tk[pos] == ck)[0]
        _, first_k = np.unique(ck[keep], return_index=True)
        fixed = cand[keep[np.sort(first_k)]]
    return np.concatenate([pts, out_v[m:]]), tris, fixed


def _edges(tris: np.ndarray) -> np.ndarray:
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def _edge_keys(e: np.ndarray, n: int) -> np.ndarray:
    e = np.sort(e, axis=1)
    return e[:, 0] * np.int64(n + 1) + e[:, 1]


def _dedupe_points(uv: np.ndarray, scale: float):
    """Merge points closer than 1e-11 * scale; returns (unique points, inverse)."""
    if len(uv) == 0:
        return uv, np.zeros(0, dtype=np.int64)
    q = np.round(uv / (1e-11 * scale)).astype(np.int64)
    _, first, inv = np.unique(q, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)            # keep first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return uv[first[order]], rank[inv.ravel()]


def _structured(geom, ulines, vlines):
    uu, vv = np.meshgrid(ulines, vlines, indexing="ij")
    uv = np.stack([uu.ravel(), vv.ravel()], axis=1)
    nu, nv = len(ulines), len(vlines)
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    a = (i * nv + j).ravel()
    b = ((i + 1) * nv + j).ravel()
    c = ((i + 1) * nv + j + 1).ravel()
    d = (i * nv + j + 1).ravel()
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    # interleave so that the two triangles of a cell are neighbours in the list
    k = len(a)
    order = np.empty(2 * k, dtype=np.int64)
    order[0::2] = np.arange(k)
    order[1::2] = np.arange(k) + k
    return uv, tris[order]


def _fill_normals(points, tris, normals):
    """Replace zero normals (degenerate points) by the mean of adjacent face normals."""
    bad = np.linalg.norm(normals, axis=1) < 0.5
    if not bad.any() or len(tris) == 0:
        return normals
    p = points[tris]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    acc = np.zeros_like(points)
    for k in range(3):
        np.add.at(acc, tris[:, k], fn)
    ln = np.linalg.norm(acc, axis=1)
    fix = bad & (ln > 0)
    normals = normals.copy()
    normals[fix] = acc[fix] / ln[fix, None]
    return normals


def tessellate_surface(
    surface,
    *,
    stech=None,
    ctech=None,
    default_stech=None,
    default_ctech=None,
    forced: Sequence[tuple[np.ndarray, object]] = (),
    report: Report | None = None,
) -> SurfaceMesh:
    """Triangulate one ``surf`` with its approximation technique.

    Args:
        surface: a :class:`wfbridge.Surface` that belongs to a document.
        stech, ctech: override the technique in force (string or tuple, see
            :func:`parse_technique`).
        default_stech, default_ctech: used when no technique is in force; by default
            ``curv`` with maxdist = 1e-3 x the control points' bounding-box diagonal
            and maxangle 10 degrees, and a ctech that follows the stech.
        forced: (uv, tag) seam points that must be boundary vertices (``con``).
        report: collects warnings.

    Returns:
        SurfaceMesh.

    Raises:
        ConversionError: the surface cannot be evaluated or triangulated (MESH_* code).
        MissingExtraError: ``pythoncdt`` is not installed.
    """
    doc = surface.doc
    loc = surface.location
    geom = _geometry_or_fail(surface, report)
    w = getattr(geom, "weights", None)
    if w is not None and len(np.ravel(w)):
        w = np.asarray(w, dtype=np.float64)
        if not (np.all(w > 0) or np.all(w < 0)):
            # the denominator reaches 0 on the surface: a pole, no finite tessellation
            raise ConversionError(f"surf at {loc}: rational weights are 0 or of mixed sign "
                                  "(the surface has a pole); not tessellated")
    stech_t = parse_technique(stech, "stech") or surface.state.stech \
        or parse_technique(default_stech, "stech") or _default_stech(geom.points)
    stech_t = parse_technique(stech_t, "stech")
    explicit_ctech = parse_technique(ctech, "ctech") or surface.state.ctech
    ctech_t = parse_technique(explicit_ctech, "ctech") if explicit_ctech else (
        parse_technique(default_ctech, "ctech") or _ctech_from_stech(stech_t))
    ub, vb = geom.patches
    ub = np.asarray(ub, dtype=np.float64)
    vb = np.asarray(vb, dtype=np.float64)
    diag = _diag(geom.points)
    nseg = max(len(ub), len(vb)) - 1
    deg = max(geom.degrees)
    stech_t = _cap_technique(stech_t, "stech", diag, nseg, deg, report, loc)
    # a ctech that follows the stech is capped with it (one warning, the stech's)
    ctech_t = _cap_technique(ctech_t, "ctech", diag, nseg, deg,
                             report if explicit_ctech else None, loc)
    s0, s1, t0, t1 = geom.range
    if not (s1 > s0 and t1 > t0):
        raise ConversionError(f"surf at {loc}: empty range {geom.range}")
    du, dv = geom.degrees
    name = stech_t[0]
    regions = surface.regions()
    trimmed = any(o is not None or h for o, h in regions)
    scrvs = surface.special_curves
    sp_refs = surface.special_points
    capped = [False]

    uv_scale = None
    extra_len = None
    if name == "cparmb":
        n = max(1.0, stech_t[1] * max(du, dv))
        uv_scale = (float(np.min(np.diff(ub))) / n, float(np.min(np.diff(vb))) / n)
    elif name == "cspace":
        extra_len = stech_t[1]

    # -- grid of the technique ------------------------------------------------------
    ulines = vlines = None
    leaves = None
    if name == "cparma":
        ulines = _cparma_lines(ub, stech_t[1], du)
        vlines = _cparma_lines(vb, stech_t[2], dv)
        if (not trimmed and not scrvs and len(sp_refs) == 0 and not forced
                and not explicit_ctech):
            if len(ulines) * len(vlines) > MAX_SURFACE_POINTS:
                raise ConversionError(f"surf at {loc}: {len(ulines) * len(vlines)} grid points "
                                      "exceed the limit")
            uv, tris = _structured(geom, ulines, vlines)
            return _finish(surface, geom, uv, tris, stech_t, ctech_t, True, {}, [], [])
    elif name == "cparmb":
        ulines, vlines = ub, vb
    # -- boundary polylines -----------------------------------------------------------
    polys: list[_Polyline] = []
    region_idx: list[tuple[int, list[int]]] = []
    need_range = any(o is None for o, _ in regions)
    if name in ("cspace", "curv"):
        bbox = None
        if not need_range:
            # refine only where the trims are
            tmp = [_loop_polyline(surface, o, geom, ctech_t, doc, extra_len, uv_scale, None,
                                  [False]) for o, _ in regions]
            allp = np.concatenate([p.uv for p in tmp])
            bbox = (allp[:, 0].min(), allp[:, 0].max(), allp[:, 1].min(), allp[:, 1].max())
        leaves = _quadtree(geom, ub, vb, stech_t, bbox, report, loc)
        border = (
            np.unique(leaves[leaves[:, 2] == t0][:, :2].ravel()),
            np.unique(leaves[leaves[:, 1] == s1][:, 2:].ravel()),
            np.unique(leaves[leaves[:, 3] == t1][:, :2].ravel()),
            np.unique(leaves[leaves[:, 0] == s0][:, 2:].ravel()),
        )
    else:
        border = (ulines, vlines, ulines, vlines)
    if need_range:
        polys.append(_range_polyline(geom, border, ctech_t, bool(explicit_ctech),
                                     extra_len, uv_scale, capped))
        range_index = 0
    for outer, holes in regions:
        if outer is None:
            oi = range_index
        else:
            polys.append(_loop_polyline(surface, outer, geom, ctech_t, doc, extra_len,
                                        uv_scale, report, capped))
            oi = len(polys) - 1
        hi = []
        for h in holes:
            polys.append(_loop_polyline(surface, h, geom, ctech_t, doc, extra_len, uv_scale,
                                        report, capped))
            hi.append(len(polys) - 1)
        region_idx.append((oi, hi))
    for sc in scrvs:
        polys.append(_loop_polyline(surface, sc, geom, ctech_t, doc, extra_len, uv_scale,
                                    report, capped))
    if forced:
        _insert_forced(polys, list(forced), report, loc)
    if capped[0] and report is not None:
        report.warning(Code.MESH_TESSELLATION_FAILED,
                       "curve sampling stopped at the point limit", loc)
    region_loops = [(polys[o].uv, [polys[h].uv for h in hs]) for o, hs in region_idx]

    # -- special points -----------------------------------------------------------
    sp_uv = np.asarray(doc.vp[sp_refs, :2], dtype=np.float64) if len(sp_refs) else np.zeros((0, 2))
    if len(sp_uv):
        ok = _in_domain(sp_uv, region_loops)
        if not ok.all() and report is not None:
            report.warning(Code.MESH_TRIM_FAILED,
                           f"{int((~ok).sum())} special point(s) outside the trimmed surface "
                           "were left out", loc)
        sp_uv = sp_uv[ok]

    # -- constraint segments from polylines ---------------------------------------------
    bpts, bsegs, btags = [], [], []
    off = 0
    for pl in polys:
        k = len(pl.uv)
        if k == 0:
            continue
        bpts.append(pl.uv)
        btags.extend(pl.tags)
        idx = np.arange(k) + off
        if pl.closed:
            bsegs.append(np.stack([idx, np.roll(idx, -1)], 1))
        elif k > 1:
            bsegs.append(np.stack([idx[:-1], idx[1:]], 1))
        off += k
    bpts_a = np.concatenate(bpts) if bpts else np.zeros((0, 2))
    bsegs_a = np.concatenate(bsegs) if bsegs else np.zeros((0, 2), dtype=np.int64)

    # -- grid points and segments inside the domain ----------------------------------
    gpts = np.zeros((0, 2))
    gsegs = np.zeros((0, 2), dtype=np.int64)
    if name in ("cparma", "cspace", "curv"):
        if leaves is None:
            U0, V0 = np.meshgrid(ulines[:-1], vlines[:-1], indexing="ij")
            U1, V1 = np.meshgrid(ulines[1:], vlines[1:], indexing="ij")
            leaves = np.stack([U0.ravel(), U1.ravel(), V0.ravel(), V1.ravel()], axis=1)
        gpts, gsegs, gscale = _leaf_graph(leaves)
        inside = _in_domain(gpts, region_loops)
        # not on the range border (the range polyline has those points)
        eps_u = 1e-12 * max(1.0, abs(s0), abs(s1))
        eps_v = 1e-12 * max(1.0, abs(t0), abs(t1))
        border = ((np.abs(gpts[:, 0] - s0) <= eps_u) | (np.abs(gpts[:, 0] - s1) <= eps_u)
                  | (np.abs(gpts[:, 1] - t0) <= eps_v) | (np.abs(gpts[:, 1] - t1) <= eps_v))
        keep = inside & ~border
        cand = np.nonzero(keep)[0]
        if len(cand) and (len(bsegs_a) or len(sp_uv)):
            a = np.concatenate([bpts_a[bsegs_a[:, 0]], sp_uv])
            b = np.concatenate([bpts_a[bsegs_a[:, 1]], sp_uv])
            d = _min_scaled_distance(gpts[cand], gscale[cand], a, b)
            keep[cand[d < 0.3]] = False
        newidx = np.full(len(gpts), -1, dtype=np.int64)
        newidx[keep] = np.arange(int(keep.sum()))
        if len(gsegs):
            m = keep[gsegs[:, 0]] & keep[gsegs[:, 1]]
            gsegs = gsegs[m]
            if len(gsegs) and len(bsegs_a):
                gsegs = gsegs[~_crossing(gpts, gsegs, bpts_a[bsegs_a[:, 0]],
                                         bpts_a[bsegs_a[:, 1]])]
            gsegs = newidx[gsegs]
        gpts = gpts[keep]

    # -- assemble, triangulate, refine ------------------------------------------------
    scale = max(s1 - s0, t1 - t0)
    n_b = len(bpts_a)
    allpts = np.concatenate([bpts_a, sp_uv, gpts])
    segs = np.concatenate([bsegs_a, gsegs + n_b + len(sp_uv)]) if len(gsegs) else bsegs_a
    upts, inv = _dedupe_points(allpts, scale)
    segs = inv[segs] if len(segs) else segs
    if len(segs):
        segs = segs[segs[:, 0] != segs[:, 1]]
        segs = np.unique(np.sort(segs, axis=1), axis=0)
    tags = {}
    for i, tg in enumerate(btags):
        if tg is not None:
            tags[tg] = int(inv[i])
    steiner = np.zeros((0, 2))
    for _pass in range(MAX_REFINE_PASSES + 1):
        verts = np.concatenate([upts, steiner])
        try:
            vv, tris, osegs = _cdt(verts, segs)
        except (ConversionError, MissingExtraError):
            raise
        except Exception as exc:  # CDT failures (RuntimeError from the C++ side)
            raise ConversionError(f"surf at {loc}: triangulation failed: {exc}") from exc
        if len(tris) == 0:
            break
        cen = vv[tris].mean(axis=1)
        tris = tris[_in_domain(cen, region_loops)]
        if name == "cparma" or len(tris) == 0:
            break
        add = _refine_points(geom, vv, tris, osegs, stech_t, uv_scale)
        if len(add) == 0:
            break
        if len(vv) + len(add) > MAX_SURFACE_POINTS:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED,
                               "refinement stopped at the size limit", loc)
            break
        # points CDT added (segment intersections) become explicit Steiner points
        steiner = np.concatenate([vv[len(upts):], add])
    else:
        if report is not None:
            report.warning(Code.MESH_TESSELLATION_FAILED,
                           "refinement stopped after the maximum number of passes", loc)
    if len(tris) == 0:
        raise ConversionError(f"surf at {loc}: the trimmed region is empty",
                              None)
    return _finish(surface, geom, vv, tris, stech_t, ctech_t, False, tags,
                   [p.uv for p in polys], [p.kind for p in polys])


def _crossing(gpts: np.ndarray, gsegs: np.ndarray, ca: np.ndarray, cb: np.ndarray
              ) -> np.ndarray:
    """Mask of the axis-parallel grid segments that touch or cross a constraint segment
    (ca -> cb): those are left out so that constraints are never split by the grid."""
    hit = np.zeros(len(gsegs), dtype=bool)
    pa, pb = gpts[gsegs[:, 0]], gpts[gsegs[:, 1]]
    for axis in (1, 0):          # axis 1: horizontal segments (v constant)
        other = 1 - axis
        sel = np.nonzero(pa[:, axis] == pb[:, axis])[0]
        if len(sel) == 0:
            continue
        line = pa[sel, axis]
        lo = np.minimum(pa[sel, other], pb[sel, other])
        hi = np.maximum(pa[sel, other], pb[sel, other])
        order = np.lexsort((lo, line))
        sel, line, lo, hi = sel[order], line[order], lo[order], hi[order]
        lines, start = np.unique(line, return_index=True)
        stop = np.append(start[1:], len(line))
        for a, b in zip(ca, cb, strict=True):
            y0, y1 = sorted((a[axis], b[axis]))
            i0 = np.searchsorted(lines, y0, side="left")
            i1 = np.searchsorted(lines, y1, side="right")
            for li in range(i0, i1):
                y = lines[li]
                if b[axis] != a[axis]:
                    x = a[other] + (y - a[axis]) * (b[other] - a[other]) / (b[axis] - a[axis])
                    x0 = x1 = x
                else:
                    x0, x1 = sorted((a[other], b[other]))
                s_, e_ = start[li], stop[li]
                m = (lo[s_:e_] <= x1) & (hi[s_:e_] >= x0)
                hit[sel[s_:e_][m]] = True
    return hit


def _leaf_graph(leaves: np.ndarray):
    """Unique corners of the leaves, their sides as segments, and per corner the smallest
    adjacent leaf size (for the distance-to-boundary filter)."""
    u0, u1, v0, v1 = leaves.T
    corners = np.concatenate([np.stack([u0, v0], 1), np.stack([u1, v0], 1),
                              np.stack([u1, v1], 1), np.stack([u0, v1], 1)])
    pts, inv = np.unique(corners, axis=0, return_inverse=True)
    inv = inv.ravel()
    n = len(leaves)
    c = inv.reshape(4, n)
    segs = np.concatenate([np.stack([c[0], c[1]], 1), np.stack([c[1], c[2]], 1),
                           np.stack([c[2], c[3]], 1), np.stack([c[3], c[0]], 1)])
    segs = np.unique(np.sort(segs, axis=1), axis=0)
    size = np.full((len(pts), 2), np.inf)
    wh = np.stack([u1 - u0, v1 - v0], 1)
    for k in range(4):
        np.minimum.at(size, c[k], wh)
    return pts, segs, size


def _refine_points(geom, uv, tris, osegs, stech, uv_scale) -> np.ndarray:
    """Steiner points (uv) for edges and triangles that break the technique's criterion."""
    n = len(uv)
    edges = _edges(tris)
    if len(osegs):
        ek = _edge_keys(edges, n)
        sk = _edge_keys(osegs, n)
        edges = edges[~np.isin(ek, sk)]
    name = stech[0]
    if len(edges) == 0 and name != "curv":
        return np.zeros((0, 2))
    a, b = uv[edges[:, 0]], uv[edges[:, 1]]
    mid = 0.5 * (a + b)
    if name == "cparmb":
        d = np.linalg.norm((b - a) / np.asarray(uv_scale)[None, :], axis=1)
        return mid[d > 1.0 + 1e-9]
    used = np.unique(tris)
    pts = np.zeros((n, 3))
    if name == "cspace":
        pts[used] = geom.evaluate(uv[used, 0], uv[used, 1])
        d = np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)
        return mid[d > stech[1]]
    # curv
    p, su, sv = geom.derivatives(uv[used, 0], uv[used, 1])
    pts[used] = p
    nrm = np.zeros((n, 3))
    nrm[used] = np.cross(su, sv)
    lim, ang = stech[1], stech[2]
    te = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    exempt_tri = np.zeros(len(tris), dtype=bool)
    if len(osegs):
        # a triangle on a constraint edge that itself is off the surface by more than
        # maxdist (the curve's ctech is coarser than the stech) cannot be fixed inside
        sm = 0.5 * (uv[osegs[:, 0]] + uv[osegs[:, 1]])
        sdev = np.linalg.norm(geom.evaluate(sm[:, 0], sm[:, 1])
                              - 0.5 * (pts[osegs[:, 0]] + pts[osegs[:, 1]]), axis=1)
        coarse = _edge_keys(osegs[sdev > lim], n)
        if len(coarse):
            exempt_tri = np.isin(_edge_keys(te, n), coarse).reshape(3, -1).any(axis=0)
    out = []
    if len(edges):
        if exempt_tri.any():
            ex = _edge_keys(te.reshape(3, -1, 2)[:, exempt_tri].reshape(-1, 2), n)
            edges = edges[~np.isin(_edge_keys(edges, n), ex)]
            mid = 0.5 * (uv[edges[:, 0]] + uv[edges[:, 1]])
        pm = geom.evaluate(mid[:, 0], mid[:, 1])
        dev = np.linalg.norm(pm - 0.5 * (pts[edges[:, 0]] + pts[edges[:, 1]]), axis=1)
        bad = (dev > lim) | (_angle_between(nrm[edges[:, 0]], nrm[edges[:, 1]]) > ang)
        out.append(mid[bad])
    cen = uv[tris].mean(axis=1)
    pc = geom.evaluate(cen[:, 0], cen[:, 1])
    devc = np.linalg.norm(pc - pts[tris].mean(axis=1), axis=1)
    badc = (devc > lim) & ~exempt_tri
    if badc.any():
        out.append(cen[badc])
    if not out:
        return np.zeros((0, 2))
    return np.concatenate(out)


def _finish(surface, geom, uv, tris, stech, ctech, structured, tags, boundary, kinds):
    used = np.unique(tris)
    remap = np.full(len(uv), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    uv = uv[used]
    tris = remap[tris]
    tags = {k: int(remap[v]) for k, v in tags.items() if remap[v] >= 0}
    u, v = uv[:, 0], uv[:, 1]
    pts = geom.evaluate(u, v)
    if not np.isfinite(pts).all():
        raise ConversionError(f"surf at {surface.location}: the surface does not evaluate to "
                              "finite points (rational weights 0 or of mixed sign?)")
    tex = geom.texture(u, v)
    nrm = geom.vertex_normals(u, v)
    nrm = _fill_normals(pts, tris, nrm)
    return SurfaceMesh(uv, pts, tex, nrm, tris.astype(np.int64), stech, ctech, structured,
                       tags, boundary, kinds, surface, geom)


# --------------------------------------------------------------------------- curves


def tessellate_curve(curve, *, ctech=None, default_ctech=None, report: Report | None = None):
    """Polyline of a ``curv`` with the ctech in force (or ``ctech`` to override).

    Returns:
        (params (k,), points (k, 3)); special points of the curve are vertices.
    """
    geom = _geometry_or_fail(curve, report)
    tech = parse_technique(ctech, "ctech") or curve.state.ctech \
        or parse_technique(default_ctech, "ctech") \
        or ("curv", DEFAULT_RELATIVE_DISTANCE * _diag(geom.points), DEFAULT_ANGLE)
    tech = parse_technique(tech, "ctech")
    tech = _cap_technique(tech, "ctech", _diag(geom.points), len(geom.segment_breaks()) - 1,
                          geom.degree, report, curve.location)
    doc = curve.doc
    refs = curve.special_points
    extra = np.asarray(doc.vp[refs, 0], dtype=np.float64) if len(refs) else None

    def tanf(t):
        return geom.derivatives(t)[1]

    t, capped = _sample(geom.segment_breaks(), geom.degree, tech, geom.evaluate, tanf,
                        extra=extra)
    if capped and report is not None:
        report.warning(Code.MESH_TESSELLATION_FAILED, "curve sampling stopped at the point "
                       "limit", curve.location)
    return t, geom.evaluate(t)


# --------------------------------------------------------------------------- seams


class _UnionFind:
    def __init__(self, n: int):
        self.parent = np.arange(n)

    def find(self, i: int) -> int:
        p = self.parent
        root = i
        while p[root] != root:
            root = p[root]
        while p[i] != root:
            p[i], i = root, p[i]
        return root

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            if ra < rb:
                self.parent[rb] = ra
            else:
                self.parent[ra] = rb


def _boundary_edges(tris: np.ndarray) -> np.ndarray:
    """Directed boundary edges (edges used by one triangle), in triangle orientation."""
    if len(tris) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    s = np.sort(e, axis=1)
    _, inv, cnt = np.unique(s, axis=0, return_inverse=True, return_counts=True)
    return e[cnt[inv.ravel()] == 1]


def _split_edges(mesh: SurfaceMesh, splits: dict) -> dict:
    """Split boundary edges of a mesh: splits {(a, b): [(s, key), ...]} (a->b directed as in
    its triangle, s in (0, 1)). Returns {key: new vertex index}."""
    if not splits:
        return {}
    geom = mesh.geometry
    n0 = len(mesh.uv)
    new_uv = []
    made = {}
    chains = {}
    for (a, b), lst in splits.items():
        ids = []
        for s, key in sorted(lst):
            if key in made:
                continue
            made[key] = n0 + len(new_uv)
            ids.append(n0 + len(new_uv))
            new_uv.append((1 - s) * mesh.uv[a] + s * mesh.uv[b])
        chains[(a, b)] = ids
    new_uv_a = np.array(new_uv).reshape(-1, 2)
    all_uv = np.concatenate([mesh.uv, new_uv_a])
    tri = mesh.triangles
    keep = np.ones(len(tri), dtype=bool)
    out = []
    for t_i in range(len(tri)):
        x, y, z = (int(q) for q in tri[t_i])
        hits = [(p, q) for p, q in ((x, y), (y, z), (z, x)) if (p, q) in chains]
        if not hits:
            continue
        keep[t_i] = False
        if len(hits) == 1:
            p, q = hits[0]
            r = ({x, y, z} - {p, q}).pop()
            seq = [p, *chains[(p, q)], q]
            out += [[seq[j], seq[j + 1], r] for j in range(len(seq) - 1)]
            continue
        poly = []
        for p, q in ((x, y), (y, z), (z, x)):
            poly += [p, *chains.get((p, q), [])]
        pts = all_uv[poly]
        k = len(poly)
        try:
            vv, tt, _ = _cdt(pts, np.stack([np.arange(k), np.roll(np.arange(k), -1)], 1))
        except MissingExtraError:
            raise
        except Exception:
            tt = np.zeros((0, 3), dtype=np.int64)
            vv = pts
        if len(vv) != k or len(tt) != k - 2:
            c = len(all_uv) + 0  # fall back: fan from the first corner (may be degenerate)
            del c
            tt = np.stack([np.zeros(k - 2, dtype=np.int64), np.arange(1, k - 1),
                           np.arange(2, k)], 1)
        poly_a = np.asarray(poly)
        out += poly_a[tt].tolist()
    u, v = new_uv_a[:, 0], new_uv_a[:, 1]
    mesh.uv = all_uv
    mesh.points = np.concatenate([mesh.points, geom.evaluate(u, v)])
    mesh.texcoords = np.concatenate([mesh.texcoords, geom.texture(u, v)])
    mesh.normals = np.concatenate([mesh.normals, geom.vertex_normals(u, v)])
    mesh.triangles = np.concatenate([tri[keep], np.asarray(out, dtype=np.int64).reshape(-1, 3)])
    return made


def _stitch(ma: SurfaceMesh, mb: SurfaceMesh, tol: float, pairs: list, paired_a: set,
            paired_b: set) -> None:
    """Make every boundary vertex of ``ma`` within ``tol`` of ``mb``'s boundary a vertex of
    ``mb`` (splitting its edges) and record the pairs (index in ma, index in mb)."""
    ea = _boundary_edges(ma.triangles)
    eb = _boundary_edges(mb.triangles)
    if len(ea) == 0 or len(eb) == 0:
        return
    va = np.unique(ea)
    va = np.array([i for i in va if i not in paired_a], dtype=np.int64)
    if len(va) == 0:
        return
    lo_b = mb.points.min(axis=0) - tol
    hi_b = mb.points.max(axis=0) + tol
    pa = ma.points[va]
    near = np.all((pa >= lo_b) & (pa <= hi_b), axis=1)
    va, pa = va[near], pa[near]
    if len(va) == 0:
        return
    A = mb.points[eb[:, 0]]
    B = mb.points[eb[:, 1]]
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    splits: dict = {}
    for k, i in enumerate(va):
        p = pa[k]
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.einsum("ij,ij->i", p - A, AB) / L2
        s = np.where(L2 > 0, np.clip(s, 0, 1), 0)
        foot = A + s[:, None] * AB
        d = np.linalg.norm(foot - p, axis=1)
        j = int(np.argmin(d))
        if d[j] > tol:
            continue
        L = math.sqrt(L2[j])
        snap = max(0.05 * L, 1e-12)
        if s[j] * L <= snap or (1 - s[j]) * L <= snap:
            vb = int(eb[j, 0] if s[j] * L <= snap else eb[j, 1])
            if vb in paired_b:
                continue
            pairs.append((int(i), vb))
            paired_a.add(int(i))
            paired_b.add(vb)
        else:
            splits.setdefault((int(eb[j, 0]), int(eb[j, 1])), []).append((float(s[j]), int(i)))
    made = _split_edges(mb, splits)
    for i, vb in made.items():
        pairs.append((i, vb))
        paired_a.add(i)
        paired_b.add(vb)


# --------------------------------------------------------------------------- polygons


def _triangulate_polygon(pts: np.ndarray) -> np.ndarray:
    """Triangles (local indices) of one polygon given its 3D corner points."""
    n = len(pts)
    if n == 3:
        return np.array([[0, 1, 2]])
    nrm = np.zeros(3)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        nrm += np.array([(a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                         (a[0] - b[0]) * (a[1] + b[1])])
    fan = np.stack([np.zeros(n - 2, dtype=np.int64), np.arange(1, n - 1), np.arange(2, n)], 1)
    ln = np.linalg.norm(nrm)
    if ln == 0:
        return fan
    nrm /= ln
    ax = np.array([1.0, 0, 0]) if abs(nrm[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(nrm, ax)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    p2 = np.stack([pts @ e1, pts @ e2], 1)
    d = np.roll(p2, -1, axis=0) - p2
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    if np.all(cross >= -1e-15 * (np.abs(cross).max() + 1e-300)):
        return fan
    try:
        vv, tris, _ = _cdt(p2, np.stack([np.arange(n), np.roll(np.arange(n), -1)], 1))
    except MissingExtraError:
        raise
    except Exception:
        return fan
    if len(vv) != n or len(tris) != n - 2:
        return fan
    # keep the polygon's orientation
    t2 = p2[tris]
    area = ((t2[:, 1, 0] - t2[:, 0, 0]) * (t2[:, 2, 1] - t2[:, 0, 1])
            - (t2[:, 1, 1] - t2[:, 0, 1]) * (t2[:, 2, 0] - t2[:, 0, 0]))
    tris = np.where(area[:, None] < 0, tris[:, ::-1], tris)
    return tris


# --------------------------------------------------------------------------- document


def _con_forced(doc, surfaces, meshes_opts, report):
    """Seam points for ``con``: per surface index a list of (uv, tag)."""
    forced: dict[int, list] = {}
    curves2d = doc.curves2d
    for ci, con in enumerate(doc.connections):
        try:
            s1, s2 = surfaces[con.surf1], surfaces[con.surf2]
            c1, c2 = curves2d[con.curve1], curves2d[con.curve2]
            g1, g2 = s1.geometry(), s2.geometry()
            k1, k2 = c1.geometry(), c2.geometry()
        except (IndexError, WfbridgeError) as exc:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED, f"con ignored: {exc}",
                               con.location)
            continue
        if con.q1_1 == con.q0_1 or con.q1_2 == con.q0_2:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED, "con with an empty range ignored",
                               con.location)
            continue

        def to2(t, c=con):
            return c.q0_2 + (t - c.q0_1) * (c.q1_2 - c.q0_2) / (c.q1_1 - c.q0_1)

        def to1(t, c=con):
            return c.q0_1 + (t - c.q0_2) * (c.q1_1 - c.q0_1) / (c.q1_2 - c.q0_2)

        params = []
        for surf, geom, kc, q0, q1, back in ((s1, g1, k1, con.q0_1, con.q1_1, None),
                                             (s2, g2, k2, con.q0_2, con.q1_2, to1)):
            try:
                stech = meshes_opts["stech"] or surf.state.stech \
                    or meshes_opts["default_stech"] or _default_stech(geom.points)
                stech = parse_technique(stech, "stech")
                ct = meshes_opts["ctech"] or surf.state.ctech or meshes_opts["default_ctech"] \
                    or _ctech_from_stech(stech)
                ct = parse_technique(ct, "ctech")
            except ValueError:
                # the surface itself reports its invalid technique
                break
            diag = _diag(geom.points)
            nseg = max(len(geom.patches[0]), len(geom.patches[1])) - 1
            stech = _cap_technique(stech, "stech", diag, nseg, max(geom.degrees), None, None)
            ct = _cap_technique(ct, "ctech", diag, nseg, max(geom.degrees), None, None)
            uvf, evalf, tanf = _surface_curve_funcs(geom, kc)
            extra_len = stech[1] if stech[0] == "cspace" else None
            own = curves2d[con.curve1 if back is None else con.curve2]
            t, _ = _sample(kc.direction.segment_breaks((q0, q1)), kc.degree, ct, evalf, tanf,
                           extra=_curve_sp_params(doc, own), uvf=uvf, length=extra_len,
                           surface_eval=geom.evaluate)
            params.append(t if back is None else back(t))
        if len(params) < 2:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED,
                               "con ignored: invalid technique", con.location)
            continue
        t = np.unique(np.concatenate(params))
        span = abs(con.q1_1 - con.q0_1)
        keep = np.concatenate([[True], np.diff(t) > 1e-9 * span])
        t = t[keep]
        uv1 = k1.evaluate(t)[:, :2]
        uv2 = k2.evaluate(to2(t))[:, :2]
        for k in range(len(t)):
            tag = ("con", ci, k)
            forced.setdefault(con.surf1, []).append((uv1[k], tag))
            forced.setdefault(con.surf2, []).append((uv2[k], tag))
    return forced


def tessellate_document(
    doc,
    *,
    stech=None,
    ctech=None,
    default_stech=None,
    default_ctech=None,
    triangulate: bool = False,
    merge: bool = True,
    curves: bool = True,
    report: Report | None = None,
) -> Tessellation:
    """Tessellate every free-form element of a document into a polygon document.

    Args:
        doc: a :class:`wfbridge.Document` (2.11 patches are upgraded on a copy first).
        stech, ctech: override the techniques of the file (for every element).
        default_stech, default_ctech: used where the file sets none.
        triangulate: split polygon faces with more than three corners into triangles.
        merge: weld seams of surfaces joined by ``con`` or in one merging group.
        curves: tessellate ``curv`` elements into ``l`` polylines.
        report: collects diagnostics; a surface that fails is reported
            (MESH_TESSELLATION_FAILED / MESH_TRIM_FAILED) and left out.

    Returns:
        Tessellation (``.document`` is the polygon document).
    """
    from wfbridge.model import (
        Attribute,
        Curve,
        Document,
        Legacy,
        PolygonBlock,
        Surface,
    )

    report = report if report is not None else Report()
    stech = parse_technique(stech, "stech")
    ctech = parse_technique(ctech, "ctech")
    default_stech = parse_technique(default_stech, "stech")
    default_ctech = parse_technique(default_ctech, "ctech")
    if doc.legacy:
        import copy

        from wfbridge import upgrade

        doc = copy.deepcopy(doc)
        upgrade(doc, report)
    surfaces = doc.surfaces
    opts = dict(stech=stech, ctech=ctech, default_stech=default_stech,
                default_ctech=default_ctech)
    forced = _con_forced(doc, surfaces, opts, report) if merge else {}
    meshes: list[SurfaceMesh | None] = []
    for si, s in enumerate(surfaces):
        try:
            m = tessellate_surface(s, stech=stech, ctech=ctech, default_stech=default_stech,
                                   default_ctech=default_ctech, forced=forced.get(si, ()),
                                   report=report)
        except MissingExtraError:
            raise                       # not the surface's fault: no mesh without it
        except (ConversionError, WfbridgeError, ValueError) as exc:
            code = Code.MESH_TRIM_FAILED if s.loops else Code.MESH_TESSELLATION_FAILED
            report.error(code, f"surf {si + 1} left out: {exc}", s.location)
            m = None
        meshes.append(m)
    originals = [None if m is None else _copy_mesh(m) for m in meshes]

    # -- seams ------------------------------------------------------------------------
    offsets = np.cumsum([0] + [0 if m is None else m.n_vertices for m in meshes])
    pair_list: list[tuple[int, int]] = []
    if merge:
        # merging groups
        groups: dict[int, list[int]] = {}
        for si, s in enumerate(surfaces):
            if meshes[si] is not None and s.state.merge_group:
                groups.setdefault(s.state.merge_group, []).append(si)
        con_pairs = set()
        for con in doc.connections:
            a, b = con.surf1, con.surf2
            if 0 <= a < len(meshes) and 0 <= b < len(meshes) and meshes[a] and meshes[b]:
                con_pairs.add((min(a, b), max(a, b)))
        jobs = []
        for members in groups.values():
            res = max(surfaces[members[0]].state.merge_resolution, 0.0)
            for x in range(len(members)):
                for y in range(x + 1, len(members)):
                    jobs.append((members[x], members[y], res))
        for a, b in sorted(con_pairs):
            diag = max(_diag(meshes[a].points), _diag(meshes[b].points))
            jobs.append((a, b, 1e-6 * diag))
        local_pairs = []
        for a, b, tol in jobs:
            if a == b or tol <= 0:
                continue
            ma, mb = meshes[a], meshes[b]
            pa: set = set()
            pb: set = set()
            pr: list = []
            _stitch(ma, mb, tol, pr, pa, pb)
            local_pairs += [(a, i, b, j) for i, j in pr]
            pr2: list = []
            _stitch(mb, ma, tol, pr2, pb, pa)
            local_pairs += [(b, i, a, j) for i, j in pr2]
        offsets = np.cumsum([0] + [0 if m is None else m.n_vertices for m in meshes])
        for a, i, b, j in local_pairs:
            pair_list.append((int(offsets[a] + i), int(offsets[b] + j)))
        # con tags
        tagged: dict = {}
        for si, m in enumerate(meshes):
            if m is None:
                continue
            for tag, vi in m.tags.items():
                tagged.setdefault(tag, []).append(int(offsets[si] + vi))
        for ids in tagged.values():
            for x in ids[1:]:
                pair_list.append((ids[0], x))
    total = int(offsets[-1])
    uf = _UnionFind(total)
    for a, b in pair_list:
        uf.union(a, b)
    rep = np.array([uf.find(i) for i in range(total)], dtype=np.int64)
    allpts = np.concatenate([m.points for m in meshes if m is not None]) if total else \
        np.zeros((0, 3))
    if total:
        acc = np.zeros((total, 3))
        cnt = np.zeros(total)
        np.add.at(acc, rep, allpts)
        np.add.at(cnt, rep, 1)
        merged_pts = acc[rep] / cnt[rep, None]
    else:
        merged_pts = allpts

    # -- the output document --------------------------------------------------------
    out = Document()
    mtllibs: list[str] = []
    maplibs: list[str] = []
    for item in doc.iter_items():
        if isinstance(item, Attribute) and item.keyword == "mtllib":
            mtllibs += [str(x) for x in item.values if str(x) not in mtllibs]
        if isinstance(item, Attribute) and item.keyword == "maplib":
            maplibs += [str(x) for x in item.values if str(x) not in maplibs]
    if mtllibs:
        out.set("mtllib", *mtllibs)
    if maplibs:
        out.set("maplib", *maplibs)
    vmap = np.full(len(doc.v), -1, dtype=np.int64)
    vtmap = np.full(len(doc.vt), -1, dtype=np.int64)
    vnmap = np.full(len(doc.vn), -1, dtype=np.int64)
    outv = np.full(total, -1, dtype=np.int64)     # global mesh vertex -> out v index
    vertex_maps: list = []
    curve_results: list = []
    surf_index = {id(s): k for k, s in enumerate(surfaces)}
    items = list(doc.iter_items())
    for item in items:
        if isinstance(item, PolygonBlock):
            _emit_polygons(doc, out, item, vmap, vtmap, vnmap, triangulate)
        elif isinstance(item, Surface):
            si = surf_index[id(item)]
            m = meshes[si]
            if m is None:
                vertex_maps.append(None)
                continue
            _use_state(out, item.state)
            g = np.arange(m.n_vertices) + offsets[si]
            r = rep[g]
            new = np.unique(r[outv[r] < 0])
            if len(new):
                start, _ = out.add_vertices("v", merged_pts[new])
                outv[new] = np.arange(start, start + len(new))
            vi = outv[r]
            t0, _ = out.add_vertices("vt", m.texcoords)
            n0, _ = out.add_vertices("vn", m.normals)
            tri = m.triangles
            fv = vi[tri]
            ok = (fv[:, 0] != fv[:, 1]) & (fv[:, 1] != fv[:, 2]) & (fv[:, 0] != fv[:, 2])
            tri, fv = tri[ok], fv[ok]
            if len(tri):
                out.add_faces(fv, tri + t0, tri + n0)
            vertex_maps.append(vi)
        elif isinstance(item, Curve) and curves:
            try:
                t, p = tessellate_curve(item, ctech=ctech, default_ctech=default_ctech,
                                        report=report)
            except (ConversionError, WfbridgeError, ValueError) as exc:
                report.error(Code.MESH_TESSELLATION_FAILED, f"curv left out: {exc}",
                             item.location)
                continue
            _use_state(out, item.state)
            start, stop = out.add_vertices("v", p)
            out.add_line(np.arange(start, stop))
            curve_results.append((t, p))
        elif isinstance(item, Legacy):
            report.warning(Code.MESH_TESSELLATION_FAILED,
                           f"{item.keyword} could not be upgraded and was left out",
                           item.location)
    return Tessellation(out, originals, curve_results, vertex_maps, report)


def _copy_mesh(m: SurfaceMesh) -> SurfaceMesh:
    return SurfaceMesh(m.uv.copy(), m.points.copy(), m.texcoords.copy(), m.normals.copy(),
                       m.triangles.copy(), m.technique, m.ctech, m.structured, dict(m.tags),
                       m.boundary, m.boundary_kinds, m.surface, m.geometry)


def _use_state(out, state) -> None:
    out.use(groups=state.groups, material=state.material, object=state.object,
            smoothing=state.smoothing)
    if state.texture_map != out.current_state.texture_map:
        out.set("usemap", state.texture_map if state.texture_map else "off")


def _lazy_map(doc_arr: np.ndarray, mapping: np.ndarray, idx: np.ndarray, out, kind: str,
              color: np.ndarray | None = None, arity: np.ndarray | None = None) -> np.ndarray:
    idx = idx[idx >= 0]
    need = np.unique(idx[mapping[idx] < 0])
    if len(need):
        rows = doc_arr[need]
        if kind == "v":
            ar = arity[need] if arity is not None else np.full(len(need), 3)
            has_w = bool(np.any((ar == 4) | (ar == 7)) or np.any(rows[:, 3] != 1.0))
            data = rows if has_w else rows[:, :3]
            col = None
            if color is not None:
                c = color[need]
                if np.all(np.isfinite(c)):
                    col = c
            start, _ = out.add_vertices("v", data, color=col)
        elif kind == "vt":
            ar = arity[need] if arity is not None else np.full(len(need), 3)
            k = int(ar.max()) if len(ar) else 3
            start, _ = out.add_vertices("vt", rows[:, :max(1, min(3, k))])
        else:
            start, _ = out.add_vertices(kind, rows)
        mapping[need] = np.arange(start, start + len(need))
    return mapping


def _emit_polygons(doc, out, block, vmap, vtmap, vnmap, triangulate: bool) -> None:
    kind = {"fo": "f"}.get(block.kind, block.kind)
    data = doc.points if kind == "p" else doc.lines if kind == "l" else doc.faces
    lo, hi = block.start, block.stop
    if hi <= lo:
        return
    c0, c1 = data.offsets[lo], data.offsets[hi]
    corners = data.corners[c0:c1]
    _lazy_map(doc.v, vmap, corners[:, 0], out, "v", doc.v_color, doc.v_arity)
    _lazy_map(doc.vt, vtmap, corners[:, 1], out, "vt", arity=doc.vt_arity)
    _lazy_map(doc.vn, vnmap, corners[:, 2], out, "vn")
    def look(mapping, idx):
        out_idx = np.full(len(idx), -1, dtype=np.int64)
        ok = idx >= 0
        out_idx[ok] = mapping[idx[ok]]
        return out_idx

    mapped = np.stack([look(vmap, corners[:, 0]), look(vtmap, corners[:, 1]),
                       look(vnmap, corners[:, 2])], 1)
    offs = data.offsets[lo:hi + 1] - c0
    k = lo
    while k < hi:
        j = k
        while j < hi and data.state[j] == data.state[k]:
            j += 1
        _use_state(out, doc.states[int(data.state[k])])
        rows = []
        for e in range(k, j):
            r = mapped[offs[e - lo]:offs[e - lo + 1]]
            if kind == "f" and triangulate and len(r) > 3:
                c = corners[offs[e - lo]:offs[e - lo + 1]]
                tris = _triangulate_polygon(doc.v[c[:, 0], :3])
                rows.extend(r[t] for t in tris)
            else:
                rows.append(r)
        _add_rows(out, kind, rows)
        k = j


def _add_rows(out, kind: str, rows: list) -> None:
    """Append polygon elements with their own v/vt/vn corner rows."""
    add = getattr(out, "_add_polygons", None)
    if add is not None:
        add(kind, rows)
        return
    for r in rows:  # pragma: no cover - fallback for a builder without the bulk method
        if kind == "f":
            out.add_face(r[:, 0], r[:, 1], r[:, 2])
        elif kind == "l":
            out.add_line(r[:, 0], r[:, 1])
        else:
            out.add_points(r[:, 0])


def tessellate(doc, **options):
    """Tessellate a document: the polygon :class:`wfbridge.Document`.

    Same arguments as :func:`tessellate_document`.
    """
    return tessellate_document(doc, **options).document


@dataclass
class TessellateSummary:
    """What :func:`tessellate_file` wrote; ``str()`` is a one-line summary."""

    output: str
    surfaces: int
    failed: int
    curves: int
    vertices: int
    triangles: int
    faces: int
    report: Report

    @property
    def ok(self) -> bool:
        return self.report.ok

    def __str__(self) -> str:
        left = f", {self.failed} left out" if self.failed else ""
        return (f"{self.output}: {self.surfaces} surface(s){left}, {self.curves} curve(s), "
                f"{self.vertices} vertices, {self.faces} faces ({self.triangles} triangles "
                "from surfaces)")


def tessellate_file(
    source,
    out_path: str | os.PathLike,
    *,
    stech=None,
    ctech=None,
    default_stech=None,
    default_ctech=None,
    triangulate: bool = False,
    merge: bool = True,
    report: Report | None = None,
) -> TessellateSummary:
    """Tessellate an OBJ file (or a Document) and write the result.

    ``.obj`` output is written by :func:`wfbridge.write` (groups, objects, materials,
    vt and vn kept); other extensions (``.ply``, ``.stl``, ``.off``, ``.3mf`` ...)
    by pymeshlab, see :func:`wfbridge.converters.meshlab.save`.

    Args:
        source: a path (read with :func:`wfbridge.read`) or a Document.
        out_path: the file to write; the format comes from the extension.

    Returns:
        TessellateSummary (``.report`` has the diagnostics: errors for surfaces that
        were left out, MESH_WRITE_FAILED when writing failed).

    Raises:
        ConversionError: the output cannot be written.
    """
    import wfbridge

    report = report if report is not None else Report()
    doc = source if hasattr(source, "items") else wfbridge.read(source)
    tess = tessellate_document(doc, stech=stech, ctech=ctech, default_stech=default_stech,
                               default_ctech=default_ctech, triangulate=triangulate,
                               merge=merge, report=report)
    out = tess.document
    if str(out_path).lower().endswith(".obj"):
        try:
            wfbridge.write(out, out_path)
        except OSError as exc:
            report.error(Code.MESH_WRITE_FAILED, f"cannot write {out_path}: {exc}",
                         Location(str(out_path)))
            raise ConversionError(f"cannot write {out_path}: {exc}") from exc
    else:
        from .meshlab import save

        save(out, out_path, report=report)
    ok = [m for m in tess.surfaces if m is not None]
    return TessellateSummary(str(out_path), len(ok), len(tess.surfaces) - len(ok),
                             len(tess.curves), len(out.v), sum(m.n_triangles for m in ok),
                             len(out.faces), report)
