"""Trim diagrams: each surface's parameter domain as SVG (numpy and text only).

Public API::

    domain_svg(doc, out_svg, *, surface=None, report=None) -> DomainSummary
    domain_svg_text(doc, *, surface=None, report=None) -> (svg text, DomainSummary)
    LoopPicture, evaluate_loop(surface, loop, curves2d)   # the polyline of a loop

Per surface: its range box; every ``trim``, ``hole`` and ``scrv`` as one
``<path class="loop trim|hole|scrv" id="s1-trim1">`` drawn from its curv2 pieces
(``Curve2D.evaluate``) with arrows showing the direction it runs; special points
of the surface (2D ``vp``) and of its trim curves (1D ``vp`` on a ``curv2``); and
one ``<g class="diagnostic">`` marker per located diagnostic of the lenient read
and of :func:`wfbridge.check`, drawn where it applies (the gap of a 402, the end
of a loop that does not close, the crossing of a 409, the first point outside
the range of a 403, the out-of-range point of a 410, ...), with the code and the
message in its ``<title>``; those with no place in (u, v) in a strip above.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from html import escape
from typing import Any

import numpy as np

from wfbridge.atomic import atomic_open
from wfbridge.diagnostics import Code, Diagnostic, Report, WfbridgeError
from wfbridge.geometry import polyline_crossing
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

__all__ = ["DomainSummary", "LoopPicture", "domain_svg", "domain_svg_text", "evaluate_loop"]

PANEL = 460          # drawing width of one surface, pixels
STRIP = 34           # height of the strip for markers without a place
COLOURS = {"trim": "#1f5fbf", "hole": "#d9730d", "scrv": "#2e8b3a", "sp": "#7b2fa8",
           "error": "#d11a1a", "warning": "#e0a000", "fix": "#2b8a8a"}


@dataclass
class LoopPicture:
    """A loop as drawn: per piece its (k, 2) samples (None when it cannot be evaluated),
    the parameters asked for and those used (clamped to the curve's range)."""

    kind: str
    number: int                     # 1-based among the loops of its kind on the surface
    line: int
    pieces: list = field(default_factory=list)
    asked: list = field(default_factory=list)
    used: list = field(default_factory=list)

    @property
    def ident(self) -> str:
        return f"{self.kind}{self.number}"

    def points(self) -> np.ndarray:
        good = [p for p in self.pieces if p is not None and len(p)]
        return np.vstack(good) if good else np.zeros((0, 2))


@dataclass
class DomainSummary:
    """What :func:`domain_svg` drew; ``str()`` is one line."""

    output: str | None
    surfaces: int = 0
    loops: int = 0
    special_points: int = 0
    markers: int = 0
    report: Report = field(default_factory=Report)

    def __str__(self) -> str:
        return (f"{self.output or '<svg>'}: {self.surfaces} surface(s), {self.loops} loop(s), "
                f"{self.special_points} special point(s), {self.markers} diagnostic marker(s)")


# --------------------------------------------------------------------------- geometry


def _params(geom, u0: float, u1: float, limits: Limits) -> np.ndarray:
    """Sample parameters from u0 to u1 (either order): ``limits.domain_samples`` per
    polynomial segment, within ``limits.max_curve_points``."""
    lo, hi = min(u0, u1), max(u0, u1)
    try:
        brk = np.asarray(geom.segment_breaks(), dtype=float)
    except (WfbridgeError, ValueError, AttributeError):
        brk = np.zeros(0)
    inner = brk[(brk > lo) & (brk < hi)]
    spans = len(inner) + 1
    n = int(min(limits.max_curve_points, max(2, limits.domain_samples * spans)))
    us = np.unique(np.concatenate([np.linspace(lo, hi, n), inner]))
    return us if u0 <= u1 else us[::-1]


def evaluate_loop(surface_loop, curves2d: list, *, kind: str, number: int,
                  limits: Limits = DEFAULT_LIMITS) -> LoopPicture:
    """The polyline of a ``trim``/``hole``/``scrv`` loop, piece by piece."""
    pic = LoopPicture(kind, number, surface_loop.location.line)
    for piece in surface_loop.pieces:
        pic.asked.append((piece.u0, piece.u1))
        if not 0 <= piece.curve < len(curves2d) or curves2d[piece.curve].raw is not None:
            pic.pieces.append(None)
            pic.used.append(None)
            continue
        try:
            geom = curves2d[piece.curve].geometry()
            lo, hi = geom.range
            u0 = float(np.clip(piece.u0, lo, hi))
            u1 = float(np.clip(piece.u1, lo, hi))
            pts = np.asarray(geom.evaluate(_params(geom, u0, u1, limits)), dtype=float)[:, :2]
        except (WfbridgeError, ValueError, IndexError, ZeroDivisionError, FloatingPointError):
            pic.pieces.append(None)
            pic.used.append(None)
            continue
        ok = np.isfinite(pts).all(axis=1)
        pic.pieces.append(pts[ok] if ok.any() else None)
        pic.used.append((u0, u1))
    return pic


# --------------------------------------------------------------------------- placing


@dataclass
class _Panel:
    """One surface: its loops as drawn, its special points, and its diagnostics."""

    index: int
    surface: Any
    loops: list
    sp: list                   # (u, v, label)
    sp_out: list               # (u, v) of surface special points outside the range
    markers: list = field(default_factory=list)     # diagnostics drawn on this panel
    cons: list = field(default_factory=list)        # (line, (k, 2) samples) of its con


def _surface_lines(surf, curves2d: list) -> set[int]:
    lines = {surf.location.line}
    for item in surf.body:
        loc = getattr(item, "location", None)
        if loc is not None and loc.line:
            lines.add(loc.line)
    for loop in surf.loops:
        for piece in loop.pieces:
            if 0 <= piece.curve < len(curves2d):
                lines.add(curves2d[piece.curve].location.line)
    return lines


def _special_points(doc, surf, pics: list) -> tuple[list, list]:
    """Special points of the surface (2D vp) and of the curv2 its loops use (1D vp)."""
    s0, s1, t0, t1 = surf.range
    out, outside = [], []
    for r in surf.special_points.tolist():
        if 0 <= r < len(doc.vp) and np.isfinite(doc.vp[r, :2]).all():
            u, v = (float(x) for x in doc.vp[r, :2])
            out.append((u, v, f"sp vp {r + 1} ({u:g}, {v:g})"))
            if not (min(s0, s1) <= u <= max(s0, s1) and min(t0, t1) <= v <= max(t0, t1)):
                outside.append((u, v))
    curves2d = doc.curves2d
    for pic, loop in zip(pics, surf.loops, strict=True):
        for piece, used in zip(loop.pieces, pic.used, strict=True):
            if used is None:
                continue
            c = curves2d[piece.curve]
            lo, hi = min(used), max(used)
            for r in c.special_points.tolist():
                if not 0 <= r < len(doc.vp):
                    continue
                t = float(doc.vp[r, 0])
                if lo <= t <= hi:
                    uv = np.asarray(c.evaluate(np.array([t])), dtype=float)[0, :2]
                    out.append((float(uv[0]), float(uv[1]),
                                f"sp vp {r + 1} on curv2 {piece.curve + 1} at {t:g}"))
    return out, outside


def _gaps(pic: LoopPicture, eps: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(end of piece k, start of piece k+1) wherever they are more than eps apart."""
    out = []
    for a, b in zip(pic.pieces[:-1], pic.pieces[1:], strict=True):
        if a is not None and b is not None and np.linalg.norm(a[-1] - b[0]) > eps:
            out.append((a[-1], b[0]))
    return out


def _outside(pic: LoopPicture, rng, eps: float) -> list[np.ndarray]:
    """Per piece that leaves the range, its point farthest outside."""
    s0, s1, t0, t1 = rng
    lo = np.array([min(s0, s1), min(t0, t1)])
    hi = np.array([max(s0, s1), max(t0, t1)])
    out = []
    for p in pic.pieces:
        if p is None:
            continue
        far = np.maximum(lo - p, p - hi).max(axis=1)
        if (far > eps).any():
            out.append(p[int(np.argmax(far))])
    return out


def _cons(doc, index: int, limits: Limits) -> list:
    """The curves along which ``con`` statements join surface ``index`` to another."""
    out = []
    curves2d = doc.curves2d
    for con in doc.connections:
        for surf, q0, q1, curve in ((con.surf1, con.q0_1, con.q1_1, con.curve1),
                                    (con.surf2, con.q0_2, con.q1_2, con.curve2)):
            if surf != index or not 0 <= curve < len(curves2d):
                continue
            try:
                geom = curves2d[curve].geometry()
                lo, hi = geom.range
                u0, u1 = float(np.clip(q0, lo, hi)), float(np.clip(q1, lo, hi))
                pts = np.asarray(geom.evaluate(_params(geom, u0, u1, limits)))[:, :2]
            except (WfbridgeError, ValueError, IndexError, ZeroDivisionError):
                continue
            if np.isfinite(pts).all():
                out.append((con.location.line, pts))
    return out


def _place(d: Diagnostic, panel: _Panel, used: dict, eps: float):
    """(u, v) and an optional dashed segment for a diagnostic of this surface, or None."""
    line = d.location.line
    loops = [p for p in panel.loops if p.line == line]
    nth = used.setdefault((d.code, line), 0)
    used[(d.code, line)] = nth + 1
    if d.code == Code.SP_OUTSIDE_RANGE and panel.sp_out:
        u, v = panel.sp_out[min(nth, len(panel.sp_out) - 1)]
        return np.array([u, v]), None
    cons = [pts for ln, pts in panel.cons if ln == line]
    if cons:                       # a con that does not meet: the middle of its curve
        return cons[0][len(cons[0]) // 2], None
    if not loops:
        return None, None
    pic = loops[0]
    pts = pic.points()
    if d.code == Code.LOOP_GAP:
        gaps = _gaps(pic, eps)
        if gaps:
            a, b = gaps[min(nth, len(gaps) - 1)]
            return (a + b) / 2, (a, b)
    elif d.code == Code.LOOP_NOT_CLOSED:
        good = [p for p in pic.pieces if p is not None]
        if good:
            return good[-1][-1], (good[-1][-1], good[0][0])
    elif d.code == Code.LOOP_OUTSIDE_RANGE:
        out = _outside(pic, panel.surface.range, eps)
        if out:
            return out[min(nth, len(out) - 1)], None
    elif d.code == Code.LOOP_SELF_INTERSECTS and len(pts):
        hit, _ = polyline_crossing(pts, pic.kind in ("trim", "hole"), eps,
                                   DEFAULT_LIMITS.max_loop_pairs)
        if hit is not None:
            return hit, None
    elif d.code == Code.PIECE_OUTSIDE_CURVE:
        for p, asked, usedp in zip(pic.pieces, pic.asked, pic.used, strict=True):
            if p is not None and usedp is not None and tuple(asked) != tuple(usedp):
                return (p[0] if asked[0] != usedp[0] else p[-1]), None
    if len(pts):
        return pts[0], None     # at the start of the loop it concerns
    return None, None


# --------------------------------------------------------------------------- drawing


class _Frame:
    """(u, v) to panel pixels: v upwards, uniform scale unless the domain is more than
    four times longer one way than the other."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, x0: float, y0: float):
        span = np.maximum(hi - lo, DEFAULT.picture_span * max(1.0, float(np.abs(hi).max())))
        pad = span * 0.08
        self.lo, self.hi = lo - pad, hi + pad
        du, dv = self.hi - self.lo
        aspect = float(np.clip(du / dv, 0.25, 4.0))
        self.w = float(PANEL)
        self.h = float(np.clip(PANEL / aspect, PANEL / 4, PANEL))
        self.x0, self.y0 = x0, y0

    def xy(self, uv) -> tuple[float, float]:
        u, v = float(uv[0]), float(uv[1])
        x = self.x0 + (u - self.lo[0]) / (self.hi[0] - self.lo[0]) * self.w
        y = self.y0 + (self.hi[1] - v) / (self.hi[1] - self.lo[1]) * self.h
        return x, y

    def path(self, pts: np.ndarray) -> str:
        return " ".join(f"{x:.2f},{y:.2f}" for x, y in (self.xy(p) for p in pts))


def _loop_path(pic: LoopPicture, fr: _Frame, eps: float, sid: str) -> str:
    """One <path> for the loop: pieces joined where they meet, a move where they do not."""
    parts: list[str] = []
    last = None
    for p in pic.pieces:
        if p is None or not len(p):
            last = None
            continue
        cmd = "L" if last is not None and np.linalg.norm(last - p[0]) <= eps else "M"
        parts.append(f"{cmd}{fr.path(p[:1])} L{fr.path(p[1:])}" if len(p) > 1
                     else f"{cmd}{fr.path(p)}")
        last = p[-1]
    good = [p for p in pic.pieces if p is not None and len(p)]
    closed = (pic.kind != "scrv" and len(good) == len(pic.pieces) and good
              and np.linalg.norm(good[-1][-1] - good[0][0]) <= eps
              and not _gaps(pic, eps))
    d = " ".join(parts) + (" Z" if closed else "")
    fill = "none" if pic.kind == "scrv" else ("#dbe6f7" if pic.kind == "trim" else "#ffffff")
    dash = ' stroke-dasharray="6 3"' if pic.kind == "scrv" else ""
    return (f'<path class="loop {pic.kind}" id="{sid}-{pic.ident}" d="{d or "M0,0"}" '
            f'fill="{fill}" fill-opacity="{0.9 if pic.kind == "hole" else 0.6}" '
            f'stroke="{COLOURS[pic.kind]}" stroke-width="2"{dash}>'
            f"<title>{pic.kind} {pic.number} (line {pic.line}): "
            f"{len(pic.pieces)} piece(s)</title></path>")


def _arrows(pic: LoopPicture, fr: _Frame) -> list[str]:
    """A small arrowhead in the middle of each piece, pointing the way it runs."""
    out = []
    for p in pic.pieces:
        if p is None or len(p) < 2:
            continue
        k = len(p) // 2
        a, b = np.array(fr.xy(p[max(k - 1, 0)])), np.array(fr.xy(p[min(k + 1, len(p) - 1)]))
        t = b - a
        n = float(np.linalg.norm(t))
        if n == 0:
            continue
        t /= n
        m = np.array(fr.xy(p[k]))
        nrm = np.array([-t[1], t[0]])
        tip, left, right = m + 7 * t, m - 5 * t + 4.5 * nrm, m - 5 * t - 4.5 * nrm
        pts = " ".join(f"{q[0]:.2f},{q[1]:.2f}" for q in (tip, left, right))
        out.append(f'<polygon class="arrow {pic.kind}" points="{pts}" '
                   f'fill="{COLOURS[pic.kind]}"/>')
    return out


def _marker(d: Diagnostic, k: int, x: float, y: float, segment=None, fr=None) -> str:
    sev = d.severity.value
    col = COLOURS.get(sev, COLOURS["error"])
    title = escape(f"{d.location.line}:{d.location.col}: {sev} {d.code.name}"
                   f"({int(d.code)}): {d.message}")
    seg = ""
    if segment is not None and fr is not None:
        (ax, ay), (bx, by) = fr.xy(segment[0]), fr.xy(segment[1])
        seg = (f'<line x1="{ax:.2f}" y1="{ay:.2f}" x2="{bx:.2f}" y2="{by:.2f}" '
               f'stroke="{col}" stroke-width="1.5" stroke-dasharray="3 2"/>')
    return (f'<g class="diagnostic {sev}" id="d{k}" data-code="{int(d.code)}" '
            f'data-line="{d.location.line}"><title>{title}</title>{seg}'
            f'<circle cx="{x:.2f}" cy="{y:.2f}" r="7" fill="{col}" fill-opacity="0.25" '
            f'stroke="{col}" stroke-width="2"/>'
            f'<text x="{x + 9:.2f}" y="{y - 8:.2f}" font-size="11" fill="{col}">'
            f"{int(d.code)}</text></g>")


def _diagnostics(doc, report: Report | None, tol: Tolerance) -> list[Diagnostic]:
    """The read's diagnostics (``doc.report``) and :func:`wfbridge.check`'s, once each,
    in file order."""
    import wfbridge

    seen: dict[tuple, Diagnostic] = {}
    sources = [getattr(doc, "report", None) or Report(), wfbridge.check(doc, tol=tol)]
    for rep in sources:
        for d in rep:
            key = (int(d.code), d.severity.value, d.location.line, d.location.col, d.message)
            seen.setdefault(key, d)
    out = sorted(seen.values(), key=lambda d: (d.location.line, d.location.col, int(d.code)))
    if report is not None:
        for d in out:
            report.add(d)
    return out


def _build_panels(doc, which, limits: Limits) -> list[_Panel]:
    surfaces = doc.surfaces
    curves2d = doc.curves2d
    if which is None:
        chosen = list(range(len(surfaces)))
    else:
        nums = [which] if isinstance(which, int) else list(which)
        bad = [n for n in nums if not 1 <= int(n) <= len(surfaces)]
        if bad:
            raise ValueError(f"surface {bad[0]} does not exist ({len(surfaces)} in the "
                             "document; surfaces are numbered from 1)")
        chosen = [int(n) - 1 for n in nums]
    panels = []
    for i in chosen:
        surf = surfaces[i]
        counts: dict[str, int] = {}
        pics = []
        for loop in surf.loops:
            counts[loop.kind] = counts.get(loop.kind, 0) + 1
            pics.append(evaluate_loop(loop, curves2d, kind=loop.kind,
                                      number=counts[loop.kind], limits=limits))
        sp, sp_out = _special_points(doc, surf, pics)
        panels.append(_Panel(i, surf, pics, sp, sp_out, cons=_cons(doc, i, limits)))
    return panels


def _extent(panel: _Panel) -> tuple[np.ndarray, np.ndarray]:
    s0, s1, t0, t1 = panel.surface.range
    pts = [np.array([[s0, t0], [s1, t1]], dtype=float)]
    pts += [p.points() for p in panel.loops]
    pts += [c for _, c in panel.cons]
    if panel.sp:
        pts.append(np.array([[u, v] for u, v, _ in panel.sp]))
    allp = np.vstack([p for p in pts if len(p)])
    allp = allp[np.isfinite(allp).all(axis=1)]
    if not len(allp):
        allp = np.array([[0.0, 0.0], [1.0, 1.0]])
    return allp.min(axis=0), allp.max(axis=0)


def _panel_svg(panel: _Panel, y0: float, eps: float, first: int) -> tuple[list[str], float]:
    """SVG elements of one surface panel starting at height y0, and its height."""
    surf = panel.surface
    s0, s1, t0, t1 = surf.range
    sid = f"s{panel.index + 1}"
    kinds = [p.kind for p in panel.loops]
    head = (f"surf {panel.index + 1} (line {surf.location.line}): range {s0:g}..{s1:g} x "
            f"{t0:g}..{t1:g}; {kinds.count('trim')} trim, {kinds.count('hole')} hole, "
            f"{kinds.count('scrv')} scrv, {len(panel.sp)} special point(s)")
    out = [f'<g class="surface" id="{sid}">',
           f'<text x="12" y="{y0 + 16:.0f}" font-size="13" font-weight="bold">'
           f"{escape(head)}</text>"]
    lo, hi = _extent(panel)
    fr = _Frame(lo, hi, 40.0, y0 + 24 + STRIP)
    (rx0, ry1), (rx1, ry0) = fr.xy((min(s0, s1), min(t0, t1))), fr.xy((max(s0, s1),
                                                                        max(t0, t1)))
    trims = [p for p in panel.loops if p.kind == "trim"]
    fill = "#ffffff" if trims else "#dbe6f7"
    out.append(f'<rect class="range" x="{rx0:.2f}" y="{ry0:.2f}" width="{rx1 - rx0:.2f}" '
               f'height="{ry1 - ry0:.2f}" data-range="{s0!r} {s1!r} {t0!r} {t1!r}" '
               f'fill="{fill}" fill-opacity="0.6" stroke="#555" '
               f'stroke-width="1"><title>parameter range {s0:g}..{s1:g} x {t0:g}..{t1:g}'
               "</title></rect>")
    for label, x, y, anchor in ((f"{s0:g}", rx0, ry1 + 14, "middle"),
                                (f"{s1:g}", rx1, ry1 + 14, "middle"),
                                (f"{t0:g}", rx0 - 4, ry1, "end"), (f"{t1:g}", rx0 - 4, ry0 + 4,
                                                                   "end")):
        out.append(f'<text x="{x:.2f}" y="{y:.2f}" font-size="10" text-anchor="{anchor}" '
                   f'fill="#555">{escape(label)}</text>')
    for kind in ("trim", "hole", "scrv"):
        for pic in (p for p in panel.loops if p.kind == kind):
            out.append(_loop_path(pic, fr, eps, sid))
    for pic in panel.loops:
        out.extend(_arrows(pic, fr))
    for line, pts in panel.cons:
        out.append(f'<path class="con" d="M{fr.path(pts[:1])} L{fr.path(pts[1:])}" '
                   'fill="none" stroke="#888" stroke-width="3" stroke-dasharray="2 3">'
                   f"<title>con (line {line})</title></path>")
    for u, v, label in panel.sp:
        x, y = fr.xy((u, v))
        out.append(f'<circle class="sp" cx="{x:.2f}" cy="{y:.2f}" r="4" '
                   f'fill="{COLOURS["sp"]}"><title>{escape(label)}</title></circle>')
    out.extend(_markers(panel, fr, y0 + 24, eps, first))
    out.append("</g>")
    return out, 24 + STRIP + fr.h + 26


def _markers(panel: _Panel, fr: _Frame, strip_y: float, eps: float, first: int) -> list[str]:
    out = []
    used: dict = {}
    loose = 0
    for k, d in enumerate(panel.markers, start=first):
        uv, seg = _place(d, panel, used, eps)
        if uv is not None and np.isfinite(uv).all():
            x, y = fr.xy(uv)
            out.append(_marker(d, k, x, y, seg, fr))
        else:
            out.append(_marker(d, k, 52.0 + 56 * loose, strip_y + STRIP / 2))
            loose += 1
    return out


def domain_svg_text(doc, *, surface=None, report: Report | None = None,
                    tol: Tolerance = DEFAULT, limits: Limits = DEFAULT_LIMITS
                    ) -> tuple[str, DomainSummary]:
    """The trim diagram as SVG text (see :func:`domain_svg`)."""
    import wfbridge

    if isinstance(doc, (str, os.PathLike)):
        doc, _ = wfbridge.read_lenient(os.fspath(doc))
    diags = _diagnostics(doc, report, tol)
    panels = _build_panels(doc, surface, limits)
    by_line: dict[int, _Panel] = {}
    curves2d = doc.curves2d
    for panel in panels:
        for line in _surface_lines(panel.surface, curves2d):
            by_line.setdefault(line, panel)
        for line, _ in panel.cons:
            by_line.setdefault(line, panel)
    loose: list[Diagnostic] = []
    for d in diags:
        owner = by_line.get(d.location.line) if d.location.line else None
        if owner is not None:
            owner.markers.append(d)
        elif surface is None:
            loose.append(d)
    name = escape(os.path.basename(doc.path) if doc.path else "<document>")
    body = [f'<text x="12" y="20" font-size="15" font-weight="bold">{name}: parameter '
            f"domains</text>"]
    y = 30.0
    k = 1
    if loose:
        body.append(f'<g class="file-diagnostics"><text x="12" y="{y + STRIP / 2 + 4:.0f}" '
                    'font-size="11" fill="#555">file</text>')
        body += [_marker(d, k + j, 52.0 + 56 * j, y + STRIP / 2) for j, d in enumerate(loose)]
        body.append("</g>")
        k += len(loose)
        y += STRIP
    if not panels:
        body.append(f'<text x="12" y="{y + 20:.0f}" font-size="12">no surfaces</text>')
        y += 30
    eps = 0.0
    for panel in panels:
        s0, s1, t0, t1 = panel.surface.range
        eps = tol.closure * (float(np.hypot(s1 - s0, t1 - t0)) or 1.0)
        elems, h = _panel_svg(panel, y, eps, k)
        body += elems
        k += len(panel.markers)
        y += h
    body.append(_legend(y))
    y += 24
    width = PANEL + 80
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{y:.0f}" '
           f'viewBox="0 0 {width} {y:.0f}" font-family="sans-serif">'
           f'<rect width="100%" height="100%" fill="#ffffff"/>' + "\n".join(body) + "</svg>\n")
    summary = DomainSummary(None, len(panels), sum(len(p.loops) for p in panels),
                            sum(len(p.sp) for p in panels), k - 1, report or Report())
    return svg, summary


def _legend(y: float) -> str:
    items = [("trim", "trim (outer loop)"), ("hole", "hole"), ("scrv", "special curve"),
             ("sp", "special point"), ("error", "diagnostic")]
    out = ['<g class="legend">']
    x = 12.0
    for key, label in items:
        out.append(f'<rect x="{x:.0f}" y="{y + 6:.0f}" width="12" height="12" '
                   f'fill="{COLOURS[key]}"/><text x="{x + 16:.0f}" y="{y + 16:.0f}" '
                   f'font-size="11">{escape(label)}</text>')
        x += 16 + 7 * len(label) + 14
    out.append("</g>")
    return "".join(out)


def domain_svg(doc, out_svg: str | os.PathLike, *, surface=None, report: Report | None = None,
               tol: Tolerance = DEFAULT, limits: Limits = DEFAULT_LIMITS) -> DomainSummary:
    """Write the trim diagram of a document (or an OBJ path, read leniently) as SVG.

    Args:
        doc: a :class:`wfbridge.Document` or a path.
        out_svg: the SVG file, written atomically.
        surface: None (every surface), a 1-based surface number or a list of them.
        report: receives every diagnostic drawn.

    Raises:
        ValueError: a surface number that does not exist.
    """
    svg, summary = domain_svg_text(doc, surface=surface, report=report, tol=tol, limits=limits)
    with atomic_open(out_svg, "w", encoding="utf-8") as fh:
        fh.write(svg)
    summary.output = os.fspath(out_svg)
    return summary
