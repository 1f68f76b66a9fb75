"""Exact 3D trim edge curves S(C(t)) (converters/cadexport/brep/compose.py): against an independent
Cox-de Boor evaluation of the surface at the p-curve, on the faces the bridge builds
(valid, small edge tolerances), and the BuildCurve3d fallback giving the same
diagnostics."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

import wfbridge
from tests.helpers import CORPUS, ROOT
from tests.reference.freeform import ref_cox_de_boor_all
from wfbridge.converters.cadexport.brep.compose import (
    compose,
    compose_many,
    surface_patches,
    surface_patches_many,
)
from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface
from wfbridge.limits import DEFAULT_LIMITS

# --------------------------------------------------------------------------- reference


def ref_curve(knots, p, poles, weights, t: float) -> np.ndarray:
    """Rational B-spline curve point by the reference Cox-de Boor recursion."""
    hi = float(knots[len(knots) - p - 1])
    n = ref_cox_de_boor_all(list(map(float, knots)), p, t, hi)
    w = np.ones(len(poles)) if weights is None else np.asarray(weights, float)
    den = sum(n[i] * w[i] for i in range(len(poles)))
    return sum(n[i] * w[i] * np.asarray(poles[i], float) for i in range(len(poles))) / den


def ref_surface(ns: NurbsSurface, u: float, v: float) -> np.ndarray:
    """Rational B-spline surface point by the reference recursion (clamped to the valid
    range, where the trims stay)."""
    p, q = ns.degree_u, ns.degree_v
    ku, kv = list(map(float, ns.knots_u)), list(map(float, ns.knots_v))
    nu, nv = ns.poles.shape[:2]
    u = min(max(u, ku[p]), ku[nu])
    v = min(max(v, kv[q]), kv[nv])
    bu = ref_cox_de_boor_all(ku, p, u, ku[nu])
    bv = ref_cox_de_boor_all(kv, q, v, kv[nv])
    w = np.ones((nu, nv)) if ns.weights is None else ns.weights
    num = np.zeros(3)
    den = 0.0
    for i in range(nu):
        for j in range(nv):
            c = bu[i] * bv[j] * w[i, j]
            num += c * ns.poles[i, j]
            den += c
    return num / den


def composed_curve(c) -> tuple[np.ndarray, int, np.ndarray, np.ndarray | None]:
    return np.repeat(c.knots, c.mults), c.degree, c.poles, c.weights


def worst_error(ns: NurbsSurface, nc: NurbsCurve, lo: float, hi: float, n: int = 157):
    c = compose(surface_patches(ns), nc, lo, hi, 25)
    assert c is not None
    knots, deg, poles, weights = composed_curve(c)
    size = float(np.linalg.norm(np.ptp(ns.poles.reshape(-1, 3), axis=0)))
    worst = 0.0
    for t in np.linspace(lo, hi, n):
        uv = ref_curve(nc.knots, nc.degree, nc.poles, nc.weights, float(t))
        want = ref_surface(ns, float(uv[0]), float(uv[1]))
        got = ref_curve(knots, deg, poles, weights, float(t))
        worst = max(worst, float(np.linalg.norm(got - want)))
    return worst / size, c


# --------------------------------------------------------------------------- data


def random_surface(rng, p: int, q: int, inner_u, inner_v, rational=True) -> NurbsSurface:
    ku = np.array([0.0] * (p + 1) + list(inner_u) + [1.0] * (p + 1))
    kv = np.array([0.0] * (q + 1) + list(inner_v) + [1.0] * (q + 1))
    nu, nv = len(ku) - p - 1, len(kv) - q - 1
    gx, gy = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    poles = np.stack([gx, gy, 0.3 * rng.normal(size=(nu, nv))], axis=-1)
    w = rng.uniform(0.4, 2.5, size=(nu, nv)) if rational else None
    return NurbsSurface(p, q, ku, kv, poles, w, (0.0, 1.0, 0.0, 1.0))


def random_pcurve(rng, d: int, spans: int, rational=True) -> NurbsCurve:
    """A closed-ish wobbly loop inside (0.05, 0.95)^2 crossing the middle lines."""
    n = d + spans
    inner = np.sort(rng.uniform(0.1, 0.9, spans - 1)) * 3.0
    knots = np.array([0.0] * (d + 1) + list(inner) + [3.0] * (d + 1))
    ang = np.linspace(0, 2 * np.pi, n)
    r = 0.3 + 0.1 * rng.uniform(size=n)
    poles = np.column_stack([0.5 + r * np.cos(ang), 0.5 + r * np.sin(ang)])
    w = rng.uniform(0.5, 2.0, size=n) if rational else None
    return NurbsCurve(d, knots, poles, w, (0.0, 3.0))


CASES = [
    # (p, q, inner u knots, inner v knots, p-curve degree, spans)
    (3, 3, [0.5], [0.5], 2, 4),
    (3, 3, [0.3, 0.5, 0.7], [0.4, 0.6], 2, 5),
    (2, 3, [0.25, 0.5, 0.5, 0.75], [0.5], 3, 3),         # a C0 line in u (mult 2 = p)
    (3, 3, [0.5, 0.5, 0.5], [0.5, 0.5, 0.5], 1, 6),      # bezier patches joined C0
    (1, 1, [0.2, 0.4, 0.6, 0.8], [0.5], 3, 2),
    (4, 2, [0.45], [0.3, 0.55], 2, 3),
]


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}{c[1]}-d{c[4]}" for c in CASES])
@pytest.mark.parametrize("rational", [True, False])
def test_composition_equals_the_surface_at_the_pcurve(case, rational):
    p, q, iu, iv, d, spans = case
    rng = np.random.default_rng(CASES.index(case) + 17 * rational)
    ns = random_surface(rng, p, q, iu, iv, rational)
    nc = random_pcurve(rng, d, spans, rational)
    err, c = worst_error(ns, nc, 0.0, 3.0)
    assert err <= 1e-12
    assert c.degree == d * (p + q)
    assert (c.weights is None) == (not rational)
    assert c.deviation <= 1e-12 * 10
    # the pieces really were split at the surface's knot lines: more pieces than spans
    assert len(c.knots) - 1 > spans


def test_a_sub_range_of_the_pcurve():
    rng = np.random.default_rng(5)
    ns = random_surface(rng, 3, 3, [0.5], [0.5])
    nc = random_pcurve(rng, 2, 4)
    err, c = worst_error(ns, nc, 0.4, 2.2)
    assert err <= 1e-12 and c.knots[0] == 0.4 and c.knots[-1] == 2.2


@pytest.mark.parametrize("kind", ["along a knot line", "through a patch corner",
                                  "touching a knot line", "ending on a knot line"])
def test_lines_that_meet_the_knot_lines_in_special_ways(kind):
    rng = np.random.default_rng(9)
    ns = random_surface(rng, 3, 3, [0.5], [0.5])
    ends = {"along a knot line": ([0.5, 0.1], [0.5, 0.9]),
            "through a patch corner": ([0.2, 0.2], [0.8, 0.8]),
            "ending on a knot line": ([0.2, 0.3], [0.5, 0.7])}
    if kind == "touching a knot line":       # a parabola with its apex on u = 0.5
        poles = np.array([[0.2, 0.1], [0.8, 0.5], [0.2, 0.9]])
        nc = NurbsCurve(2, np.array([0, 0, 0, 1, 1, 1.0]), poles, None, (0.0, 1.0))
    else:
        a, b = ends[kind]
        nc = NurbsCurve(1, np.array([0, 0, 1, 1.0]), np.array([a, b]), None, (0.0, 1.0))
    err, _ = worst_error(ns, nc, 0.0, 1.0, n=301)
    assert err <= 1e-12


def test_above_the_degree_limit_there_is_no_exact_curve():
    rng = np.random.default_rng(3)
    ns = random_surface(rng, 3, 3, [0.5], [0.5])
    nc = random_pcurve(rng, 3, 3)
    pat = surface_patches(ns)
    assert compose(pat, nc, 0.0, 3.0, 17) is None          # 3 * 6 = 18
    assert compose(pat, nc, 0.0, 3.0, 18) is not None


def test_batched_patches_and_compositions_equal_the_one_at_a_time_ones():
    rng = np.random.default_rng(11)
    surfaces, curves = [], []
    for k, (p, q, iu, iv, d, spans) in enumerate(CASES * 2):
        surfaces.append(random_surface(rng, p, q, iu, iv, rational=k % 3 != 0))
        curves.append(random_pcurve(rng, d, spans, rational=k % 2 == 0))
    many = surface_patches_many(surfaces)
    for ns, pat in zip(surfaces, many, strict=True):
        one = surface_patches(ns)
        assert np.array_equal(one.ku, pat.ku) and np.array_equal(one.kv, pat.kv)
        np.testing.assert_allclose(pat.h, one.h, rtol=0, atol=1e-14)
    jobs = [(pat, nc, 0.2, 2.9) for pat, nc in zip(many, curves, strict=True)]
    jobs.append((many[0], curves[0], 1.0, 1.0))            # an empty range: None
    made = compose_many(jobs, 25)
    assert made[-1] is None
    for (pat, nc, lo, hi), c in zip(jobs[:-1], made[:-1], strict=True):
        alone = compose(pat, nc, lo, hi, 25)
        assert c is not None and alone is not None
        assert np.array_equal(c.knots, alone.knots) and np.array_equal(c.mults, alone.mults)
        np.testing.assert_allclose(c.poles, alone.poles, rtol=0, atol=1e-13)


# --------------------------------------------------------------------------- the bridge

pytest.importorskip("OCP")
sys.path.insert(0, str(ROOT / "bench"))
import bench_brep  # noqa: E402

from wfbridge.converters.cadexport import brep  # noqa: E402


def _edges(model):
    k = brep.occ()
    for rec in model.faces:
        for e in brep.explore(rec.face, k.TopAbs_EDGE):
            yield rec, k.TopoDS.Edge_s(e)


def test_bridge_faces_get_exact_curves_valid_with_small_tolerances():
    k = brep.occ()
    text, _ = bench_brep.generate(6)
    doc, _ = wfbridge.loads_lenient(text)
    model = brep.build(doc)
    assert model.report.ok and len(model.faces) == 6
    surfaces, curves2d = doc.surfaces, doc.curves2d
    for rec, edge in _edges(model):
        assert not brep.check_shape(rec.face)
        c3 = k.BRep_Tool.Curve_s(edge, 0.0, 0.0)
        assert c3.Degree() == 12                      # composed, not approximated
        assert k.BRep_Tool.Tolerance_s(edge) <= 1e-7
        assert k.BRep_Tool.SameParameter_s(edge) and k.BRep_Tool.SameRange_s(edge)
        lo, hi = k.BRep_Tool.Range_s(edge)
        ns = surfaces[rec.surface].to_nurbs()
        nc = curves2d[rec.surface].to_nurbs()
        for t in np.linspace(lo, hi, 23):
            uv = ref_curve(nc.knots, nc.degree, nc.poles, nc.weights, float(t))
            want = ref_surface(ns, float(uv[0]), float(uv[1]))
            p = c3.Value(float(t))
            assert math.dist((p.X(), p.Y(), p.Z()), want) <= 1e-12 * 2.0


def _summary(model):
    return (sorted((d.code, d.location.line, d.location.col) for d in model.report),
            len(model.faces), [round(f.tolerance, 9) for f in model.faces])


BREP_FILES = [p for p in sorted(CORPUS.rglob("*.obj"))
              if any(line.startswith("surf ") for line in p.read_text(errors="replace")
                     .splitlines())]


@pytest.mark.parametrize("path", BREP_FILES, ids=lambda p: p.name)
def test_exact_and_approximated_curves_give_the_same_diagnostics(path):
    doc, _ = wfbridge.read_lenient(str(path))
    off = dataclasses.replace(DEFAULT_LIMITS, brep_curve3d_exact_degree=0)
    exact = brep.build(doc)
    approx = brep.build(doc, limits=off)
    a, b = _summary(exact), _summary(approx)
    assert a[:2] == b[:2]
    for rec in exact.faces:
        assert not brep.check_shape(rec.face)


@pytest.mark.parametrize("path", BREP_FILES, ids=lambda p: p.name)
def test_the_pass_ahead_changes_no_diagnostic(path, monkeypatch):
    """The build with the work done ahead for all surfaces (batch.py) and without it
    (every piece and curve made when its face is built): the same diagnostics, in the
    same order, the same faces and 3D curves."""
    doc, _ = wfbridge.read_lenient(str(path))
    ahead = brep.build(doc)
    monkeypatch.setattr(brep, "prepare_curves3d", lambda ctx: None)
    alone = brep.build(doc)
    for kind in ("errors", "warnings", "fixes"):
        assert [(d.code, d.message, d.location) for d in getattr(ahead.report, kind)] == \
            [(d.code, d.message, d.location) for d in getattr(alone.report, kind)]
    assert _summary(ahead) == _summary(alone)
    k = brep.occ()
    for a, b in zip(_edges(ahead), _edges(alone), strict=True):
        ca, cb = (k.BRep_Tool.Curve_s(e, 0.0, 0.0) for _, e in (a, b))
        assert (ca is None) == (cb is None)
        if ca is not None:
            assert ca.Degree() == cb.Degree() and ca.NbPoles() == cb.NbPoles()


def test_the_pass_ahead_keeps_the_empty_piece_warning():
    text = ("vp 0 0\nvp 1 0\nvp 1 1\nvp 0 1\nvp 0 0\n"
            "cstype bspline\ndeg 1\ncurv2 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n"
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ncstype bezier\ndeg 1 1\n"
            "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\ntrim 2 2 1 0 4 1\nend\n")
    doc, _ = wfbridge.loads_lenient(text)
    model = brep.build(doc)
    assert [d.message for d in model.report.warnings if "empty piece" in d.message] == \
        ["empty piece 2 2 of curv2 1 skipped"]
    assert len(model.faces) == 1
