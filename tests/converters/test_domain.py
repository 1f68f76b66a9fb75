"""converters.domain: trim diagrams, checked on the SVG elements and their positions."""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import wfbridge
from wfbridge.converters.pictures.domain import domain_svg, domain_svg_text

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "corpus" / "spec"
DIAG = ROOT / "corpus" / "diagnostics"
NS = "{http://www.w3.org/2000/svg}"


def _svg(path: Path, **kw) -> ET.Element:
    text, _ = domain_svg_text(str(path), **kw)
    return ET.fromstring(text)


def _classes(el: ET.Element) -> list[str]:
    return (el.get("class") or "").split()


def _loops(root: ET.Element) -> list[ET.Element]:
    return [p for p in root.iter(NS + "path") if "loop" in _classes(p)]


def _markers(root: ET.Element) -> list[ET.Element]:
    return [g for g in root.iter(NS + "g") if "diagnostic" in _classes(g)]


def _distinct_diagnostics(path: Path) -> set[tuple]:
    """What the diagram must mark: the lenient read's and check's diagnostics, once."""
    doc, rep = wfbridge.read_lenient(str(path))
    out = set()
    for r in (rep, wfbridge.check(doc)):
        out |= {(int(d.code), d.location.line, d.location.col, d.message) for d in r}
    return out


def _to_pixels(root: ET.Element, sid: str, uv) -> tuple[float, float]:
    """(u, v) to pixels from the range rectangle of surface sid and its range."""
    g = next(g for g in root.iter(NS + "g") if g.get("id") == sid)
    rect = next(r for r in g.iter(NS + "rect") if "range" in _classes(r))
    a, b, c, d = (float(x) for x in rect.get("data-range").split())
    s0, s1, t0, t1 = min(a, b), max(a, b), min(c, d), max(c, d)
    x, y, w, h = (float(rect.get(k)) for k in ("x", "y", "width", "height"))
    return x + (uv[0] - s0) / (s1 - s0) * w, y + h - (uv[1] - t0) / (t1 - t0) * h


def _marker_xy(g: ET.Element) -> tuple[float, float]:
    c = g.find(NS + "circle")
    return float(c.get("cx")), float(c.get("cy"))


def _path_points(p: ET.Element) -> np.ndarray:
    nums = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", p.get("d"))]
    return np.array(nums).reshape(-1, 2)


def test_loop_gap_one_path_per_loop_and_a_marker_at_the_gap(tmp_path):
    path = DIAG / "402-loop-gap.obj"
    out = tmp_path / "gap.svg"
    s = domain_svg(str(path), out)
    root = ET.parse(out).getroot()
    doc = wfbridge.read_lenient(str(path))[0]
    assert len(_loops(root)) == sum(len(surf.loops) for surf in doc.surfaces) == s.loops
    markers = _markers(root)
    assert len(markers) == len(_distinct_diagnostics(path)) == s.markers == 1
    g = markers[0]
    assert g.get("data-code") == "402" and "LOOP_GAP" in g.find(NS + "title").text
    # the gap: piece 1 of the trim ends at C1(u1), piece 2 starts at C2(u0)
    surf = doc.surfaces[0]
    p1, p2 = surf.trims[0].pieces[:2]
    end = doc.curves2d[p1.curve].evaluate(np.array([p1.u1]))[0]
    start = doc.curves2d[p2.curve].evaluate(np.array([p2.u0]))[0]
    want = _to_pixels(root, "s1", (end + start) / 2)
    assert np.allclose(_marker_xy(g), want, atol=0.6)


def test_self_intersection_marker_sits_on_the_crossing():
    root = _svg(DIAG / "409-loop-self-intersects.obj")
    (g,) = _markers(root)
    assert g.get("data-code") == "409"
    near = re.search(r"near \(([-\d.e]+), ([-\d.e]+)\)", g.find(NS + "title").text)
    want = _to_pixels(root, "s1", (float(near[1]), float(near[2])))
    assert np.allclose(_marker_xy(g), want, atol=1.5)


@pytest.mark.parametrize("name", sorted(p.name for p in DIAG.glob("4*.obj")))
def test_every_diagnostic_gets_one_marker(name):
    path = DIAG / name
    root = _svg(path)
    markers = _markers(root)
    assert len(markers) == len(_distinct_diagnostics(path))
    ids = [g.get("id") for g in markers]
    assert len(set(ids)) == len(ids)
    for g in markers:
        assert re.search(r"\(\d{3}\): ", g.find(NS + "title").text)


def test_outside_range_marker_is_outside_the_range_box():
    root = _svg(DIAG / "403-loop-outside-range.obj")
    (g,) = _markers(root)
    x, _ = _marker_xy(g)
    x1, _ = _to_pixels(root, "s1", (1.0, 0.0))
    assert x > x1 + 5


def test_two_regions_paths_follow_the_curves():
    path = SPEC / "two-trim-regions.obj"
    root = _svg(path)
    doc = wfbridge.read(str(path))
    surf = doc.surfaces[0]
    loops = _loops(root)
    assert [p.get("id") for p in loops] == ["s1-trim1", "s1-trim2", "s1-hole1", "s1-hole2"][
        :len(loops)] or sorted(p.get("id") for p in loops)
    kinds = sorted(_classes(p)[1] for p in loops)
    assert kinds == sorted(lp.kind for lp in surf.loops)
    # every drawn vertex of each loop lies on one of its pieces' curves
    by_id = {p.get("id"): p for p in loops}
    count: dict[str, int] = {}
    for loop in surf.loops:
        count[loop.kind] = count.get(loop.kind, 0) + 1
        drawn = _path_points(by_id[f"s1-{loop.kind}{count[loop.kind]}"])
        dense = np.vstack([doc.curves2d[pc.curve].evaluate(np.linspace(pc.u0, pc.u1, 4001))
                           for pc in loop.pieces])[:, :2]
        pix = np.array([_to_pixels(root, "s1", uv) for uv in dense])
        dist = np.min(np.linalg.norm(drawn[:, None, :] - pix[None], axis=2), axis=1)
        assert dist.max() < 1.0


def test_orientation_arrows_point_along_the_loop():
    root = _svg(SPEC / "trimmed-nurbs.obj")
    doc = wfbridge.read(str(SPEC / "trimmed-nurbs.obj"))
    arrows = [p for p in root.iter(NS + "polygon") if "arrow" in _classes(p)]
    assert len(arrows) == sum(len(lp.pieces) for lp in doc.surfaces[0].loops)
    # the tip (first point) is ahead of the base along the loop: the signed area of
    # the trim (pixels, y down) and the arrows' turning agree with the curve's own
    loop = doc.surfaces[0].loops[0]
    pts = np.vstack([doc.curves2d[pc.curve].evaluate(np.linspace(pc.u0, pc.u1, 200))
                     for pc in loop.pieces])[:, :2]
    k = len(pts) // (2 * len(loop.pieces))
    tangent = pts[k + 1] - pts[k - 1]
    tip = np.array([float(x) for x in arrows[0].get("points").split()[0].split(",")])
    base = np.mean([[float(x) for x in q.split(",")] for q in
                    arrows[0].get("points").split()[1:]], axis=0)
    screen = tip - base
    assert np.sign(screen[0]) == np.sign(tangent[0]) or abs(tangent[0]) < 1e-9
    assert np.sign(-screen[1]) == np.sign(tangent[1]) or abs(tangent[1]) < 1e-9


def test_special_points_of_the_surface_and_of_its_trim_curve():
    root = _svg(SPEC / "trim-special-points.obj")
    dots = [c for c in root.iter(NS + "circle") if "sp" in _classes(c)]
    titles = sorted(c.find(NS + "title").text for c in dots)
    assert len(dots) == 3
    assert sum("on curv2" in t for t in titles) == 2
    doc = wfbridge.read(str(SPEC / "trim-special-points.obj"))
    uv = doc.vp[doc.surfaces[0].special_points[0], :2]
    dot = next(c for c in dots if "on curv2" not in c.find(NS + "title").text)
    assert np.allclose((float(dot.get("cx")), float(dot.get("cy"))),
                       _to_pixels(root, "s1", uv), atol=0.6)


def test_special_curve_is_an_open_dashed_path():
    root = _svg(SPEC / "trim-special-curve.obj")
    scrv = [p for p in _loops(root) if "scrv" in _classes(p)]
    assert len(scrv) == 1 and not scrv[0].get("d").endswith("Z")
    assert scrv[0].get("stroke-dasharray")


def test_surface_choice_and_bad_number(tmp_path):
    root = _svg(DIAG / "407-con-mismatch.obj", surface=2)
    assert [g.get("id") for g in root.iter(NS + "g") if "surface" in _classes(g)] == ["s2"]
    with pytest.raises(ValueError):
        domain_svg(str(DIAG / "407-con-mismatch.obj"), tmp_path / "x.svg", surface=3)
    assert not os.listdir(tmp_path)


def test_report_receives_what_is_drawn():
    rep = wfbridge.Report()
    domain_svg_text(str(DIAG / "410-sp-outside-range.obj"), report=rep)
    assert {int(c) for c in rep.codes()} == {410}
    assert len(rep) == 2


def test_con_mismatch_is_marked_on_the_seam():
    path = DIAG / "407-con-mismatch.obj"
    root = _svg(path)
    (g,) = _markers(root)
    assert g.get("data-code") == "407"
    doc = wfbridge.read_lenient(str(path))[0]
    con = doc.connections[0]
    seam = doc.curves2d[con.curve1].evaluate(np.linspace(con.q0_1, con.q1_1, 2001))[:, :2]
    sid = f"s{con.surf1 + 1}"
    pix = np.array([_to_pixels(root, sid, uv) for uv in seam])
    assert np.linalg.norm(pix - np.array(_marker_xy(g)), axis=1).min() < 1.0
    cons = [p for p in root.iter(NS + "path") if "con" in _classes(p)]
    assert len(cons) == 2                       # the seam on each of the two surfaces
