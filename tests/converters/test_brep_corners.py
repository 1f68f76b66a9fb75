"""Issue 11, corners and weights: edges end at every corner of a trim piece and of a
``curv`` (C0 knots with a turn), rational p-curves and curves get end weights 1 by an
exact Moebius re-parametrisation, and the areas OCCT's DEFAULT integration gives
(``BRepGProp.SurfaceProperties_s(shape, props)``: FreeCAD, build123d, cadquery) agree
with the independent Green's-theorem quadrature of ``tests/reference/brep.py``."""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import (
    default_area,
    doc_region_area,
    faces_of,
    is_valid,
    read_brep,
    read_iges,
    read_step,
)
from wfbridge.converters.cadexport import step
from wfbridge.converters.cadexport.brep import build
from wfbridge.converters.cadexport.brep.reparam import corner_params, normalise_end_weights
from wfbridge.freeform.nurbs import NurbsCurve

pytest.importorskip("OCP")

AREA_FILES = ["trimmed-nurbs.obj", "connectivity.obj", "two-trim-regions.obj",
              "trim-special-curve.obj", "trim-special-points.obj"]
READERS = {"step": read_step, "iges": read_iges, "brep": read_brep}


def reference_area(doc) -> float:
    return sum(doc_region_area(doc, i, r) for i, s in enumerate(doc.surfaces)
               for r in range(len(s.regions())))


@pytest.mark.parametrize("name", AREA_FILES)
@pytest.mark.parametrize("fmt", list(READERS))
def test_default_integration_area_matches_the_reference(name, fmt, tmp_path):
    doc = wfbridge.read(SPEC / name)
    ref = reference_area(doc)
    out = tmp_path / f"a.{fmt}"
    step.export(doc, out)
    shape = READERS[fmt](out)
    assert all(is_valid(f) for f in faces_of(shape))
    assert default_area(shape) == pytest.approx(ref, rel=1e-3)


def test_default_area_of_trimmed_nurbs_is_close_not_just_within_1e3():
    doc = wfbridge.read(SPEC / "trimmed-nurbs.obj")
    got = default_area(build(doc).compound())
    assert abs(got / reference_area(doc) - 1) < 1e-5      # was -20% (one edge), -6.4%


def _random_rational(rng, p, n, lo=0.5, hi=2.5):
    inner = np.sort(rng.uniform(lo, hi, n - p - 1))
    knots = np.concatenate([[lo] * (p + 1), inner, [hi] * (p + 1)])
    return NurbsCurve(p, knots, rng.uniform(-1, 1, (n, 2)), rng.uniform(0.2, 9.0, n),
                      (lo, hi))


@pytest.mark.parametrize("seed", range(6))
def test_moebius_normalisation_is_exact_and_keeps_the_ends(seed):
    rng = np.random.default_rng(seed)
    p = int(rng.integers(1, 5))
    nc = _random_rational(rng, p, p + 1 + int(rng.integers(0, 5)))
    m = normalise_end_weights(nc)
    assert m.weights[0] == 1.0 and m.weights[-1] == pytest.approx(1.0, abs=1e-12)
    assert m.range == nc.range
    np.testing.assert_allclose(m.evaluate([0.5, 2.5]), nc.evaluate([0.5, 2.5]), atol=1e-13)
    # every point of the new curve is on the old one: project with a fine search + Newton
    s = np.linspace(0.5, 2.5, 41)
    q = m.evaluate(s)
    t = np.linspace(0.5, 2.5, 20001)
    dense = nc.evaluate(t)
    for x in q:
        i = int(np.argmin(np.linalg.norm(dense - x, axis=1)))
        u = t[i]
        for _ in range(20):
            c, d = nc.derivatives([u])
            u = float(np.clip(u - (c[0] - x) @ d[0] / (d[0] @ d[0]), 0.5, 2.5))
        assert np.linalg.norm(nc.evaluate([u])[0] - x) < 1e-12
    # non-rational curves and equal end weights are left as they are
    flat = NurbsCurve(p, nc.knots, nc.poles, None, nc.range)
    assert normalise_end_weights(flat) is flat


def test_every_rational_pcurve_of_a_face_has_end_weights_one():
    from OCP.BRep import BRep_Tool
    from OCP.Geom2d import Geom2d_BSplineCurve
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    (face,) = faces_of(build(wfbridge.read(SPEC / "trimmed-nurbs.obj")).compound())
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    seen = 0
    while ex.More():
        e = TopoDS.Edge_s(ex.Current())
        ex.Next()
        pc = BRep_Tool.CurveOnSurface_s(e, face, 0.0, 0.0)
        bs = pc          # OCP hands back the most derived type
        if not isinstance(bs, Geom2d_BSplineCurve) or not bs.IsRational():
            continue
        seen += 1
        assert bs.Weight(1) == pytest.approx(1.0) and bs.Weight(bs.NbPoles()) == \
            pytest.approx(1.0)
    assert seen == 2      # the two rational bezier segments of the trim, one edge each


def test_corners_of_curves_and_smooth_c0_knots():
    # the spec's bezier curve: C0 knots, collinear poles (G1): no corner, one edge
    nc = wfbridge.read(SPEC / "bezier-curve.obj").curves[0].to_nurbs()
    assert corner_params(nc) == []
    # a degree-1 polyline: every inner vertex with a turn is a corner, a straight one not
    poly = NurbsCurve(1, np.array([0, 0, 1, 2, 3, 4, 4.0]),
                      np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 1.0]]),
                      None, (0.0, 4.0))
    assert corner_params(poly) == [2.0, 3.0]
    text = ("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 2 2 1\ncstype bspline\ndeg 1\n"
            "curv 0 4 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n")
    m = build(wfbridge.loads(text))
    (wire,) = m.parts[0].shapes
    from OCP.TopAbs import TopAbs_WIRE

    assert wire.ShapeType() == TopAbs_WIRE and m.counts()["edges"] == 3


def test_corner_of_a_trim_curve_ends_an_edge():
    """A square trim written as ONE degree-1 curv2: four edges, area exact."""
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
            "vp 0.2 0.2\nvp 0.8 0.2\nvp 0.8 0.8\nvp 0.2 0.8\n"
            "cstype bspline\ndeg 1\ncurv2 1 2 3 4 1\nparm u 0 0 1 2 3 4 4\nend\n"
            "cstype bezier\ndeg 1 1\nsurf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n"
            "trim 0 4 1\nend\n")
    m = build(wfbridge.loads(text))
    (face,) = faces_of(m.compound())
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer

    ex, n = TopExp_Explorer(face, TopAbs_EDGE), 0
    while ex.More():
        n += 1
        ex.Next()
    assert n == 4
    assert default_area(face) == pytest.approx(0.36, rel=1e-12)


POLE = ("v 0 0 0\nv 1 0 0\nv 0.5 1 0\nv 0.5 1 0\n"
        "vp 0 0\nvp 1 0\nvp 1 1\nvp 0 1\nvp 0 0\n"
        "cstype bspline\ndeg 1\ncurv2 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n"
        "cstype bezier\ndeg 1 1\nsurf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\n")


@pytest.mark.parametrize("trim", ["", "trim 0 4 1\n"], ids=["range", "trimmed"])
def test_loop_through_a_pole_has_a_degenerate_edge(trim, tmp_path):
    """A collapsed row of control points (v = 1: a pole): the side of the range or of a
    trim loop running along it is a degenerate edge, the face is valid and its area
    (a triangle, 0.5) right in every format."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    doc = wfbridge.loads(POLE + trim + "end\n")
    m = build(doc)
    assert not m.report.errors
    (face,) = faces_of(m.compound())
    assert is_valid(face)
    ex, degenerate = TopExp_Explorer(face, TopAbs_EDGE), 0
    while ex.More():
        degenerate += BRep_Tool.Degenerated_s(TopoDS.Edge_s(ex.Current()))
        ex.Next()
    assert degenerate == 1
    assert reference_area(doc) == pytest.approx(0.5, rel=1e-12)
    for fmt, read in READERS.items():
        out = tmp_path / f"p.{fmt}"
        step.export(doc, out)
        shape = read(out)
        assert all(is_valid(f) for f in faces_of(shape)), fmt
        assert default_area(shape) == pytest.approx(0.5, rel=1e-9), fmt


@pytest.mark.parametrize("rational", [False, True])
def test_smooth_c0_knots_of_a_trim_end_edges(rational):
    """A curved trim of four quadratic bezier segments joined G1 (collinear poles at
    the joins) on a curved surface: each segment is its own edge, so OCCT's default
    area integration (one Gauss rule per edge) is exact; one edge over a G1 knot left
    it 2e-3 off."""
    from tests.reference.brep import default_area, doc_region_area

    grid = "\n".join(f"v {x} {y} {0.3 * (x - 1) * (x - 1) + 0.4 * y * (1 - y) + 0.1 * x * y}"
                     for y in (0.0, 0.5, 1.0) for x in (0.0, 1.0, 2.0))
    uv = [(0.6, 0.5), (0.6, 0.1), (1.0, 0.1), (1.4, 0.1), (1.4, 0.5), (1.4, 0.9),
          (1.0, 0.9), (0.6, 0.9), (0.6, 0.5)]
    weights = (1.0, 2.5, 3.0, 0.7, 2.0, 1.5, 0.8, 2.2, 1.0) if rational else (1.0,) * 9
    vps = "\n".join(f"vp {u} {v} {w}" for (u, v), w in zip(uv, weights, strict=True))
    kind = "rat bezier" if rational else "bezier"
    text = (f"{grid}\n{vps}\ncstype {kind}\ndeg 2\ncurv2 1 2 3 4 5 6 7 8 9\n"
            "parm u 0 1 2 3 4\nend\ncstype bezier\ndeg 2 2\nsurf 0 2 0 1 1 2 3 4 5 6 7 8 9\n"
            "parm u 0 2\nparm v 0 1\ntrim 0 4 1\nend\n")
    doc = wfbridge.loads(text)
    m = build(doc)
    assert not m.report.errors, m.report.errors
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer

    ex, edges = TopExp_Explorer(m.compound(), TopAbs_EDGE), 0
    while ex.More():
        edges += 1
        ex.Next()
    assert edges == 4
    assert default_area(m.compound()) == pytest.approx(doc_region_area(doc, 0, 0), rel=1e-9)
