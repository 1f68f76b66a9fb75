"""Adaptive tessellation keeps its tolerance inside every triangle, at fine tolerances too,
and says so when a limit stops it (issue 13).

The error is measured independently: the surface is evaluated with the reference
formulas of tests/reference/freeform.py at 12 points of each triangle (barycentric
i/4, j/4, k/4), and compared with the triangle at the same point, i.e. the surface at
the interpolated (u, v).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import wfbridge
from tests.converters.test_tessellate import TYPED_SURFACES
from tests.reference.freeform import ref_surface
from wfbridge.converters.mesh import tessellate as T
from wfbridge.diagnostics import Code, Report
from wfbridge.freeform.tensor import SurfaceEvaluator
from wfbridge.limits import DEFAULT_LIMITS

pytest.importorskip("pythoncdt")

PATTERN = np.array([(i, j, 4 - i - j) for i in range(5) for j in range(5 - i)
                    if max(i, j, 4 - i - j) < 4], dtype=np.float64) / 4.0

N = 6
KNOTS = [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]


def wavy(rational: bool) -> tuple[wfbridge.Document, dict, np.ndarray, np.ndarray | None]:
    """A bicubic B-spline sheet of 6 x 6 control points (9 patches), waves across it."""
    x, y = np.meshgrid(np.linspace(0, 10, N), np.linspace(0, 10, N), indexing="ij")
    z = 1.5 * np.sin(x / 1.7) * np.cos(y / 2.3)
    pts = np.stack([x, y, z], axis=-1)                      # pts[i, j], i along u
    w = (1.0 + 0.4 * np.cos(x + 2 * y)) if rational else None
    lines = []
    for j in range(N):
        for i in range(N):
            a, b, c = pts[i, j].tolist()
            lines.append(f"v {a!r} {b!r} {c!r}" + (f" {float(w[i, j])!r}" if rational else ""))
    refs = " ".join(str(k + 1) for k in range(N * N))
    kn = " ".join(map(str, KNOTS))
    text = ("\n".join(lines) + f"\ncstype {'rat ' if rational else ''}bspline\ndeg 3 3\n"
            f"surf 0 3 0 3 {refs}\nparm u {kn}\nparm v {kn}\nend\n")
    spec = {"cstype": "bspline", "degree": 3, "parm": np.asarray(KNOTS, dtype=float)}
    return wfbridge.loads(text), spec, pts, w


def errors(mesh, tri: np.ndarray, evaluate) -> np.ndarray:
    """Per triangle in ``tri``: the worst distance between the triangle and the surface at
    the interpolated (u, v), over the 12 pattern points."""
    t = mesh.triangles[tri]
    q = np.einsum("pk,tkd->tpd", PATTERN, mesh.uv[t]).reshape(-1, 2)
    lin = np.einsum("pk,tkd->tpd", PATTERN, mesh.points[t]).reshape(-1, 3)
    d = np.linalg.norm(evaluate(q[:, 0], q[:, 1]) - lin, axis=1)
    return d.reshape(len(t), -1).max(axis=1)


@pytest.mark.parametrize("rational,relative", [(False, 1e-3), (False, 1e-4), (False, 1e-5),
                                               (True, 1e-3), (True, 1e-4)])
def test_curv_keeps_maxdist_inside_every_triangle(rational, relative):
    doc, spec, pts, w = wavy(rational)
    surf = doc.surfaces[0]
    diag = float(np.linalg.norm(np.ptp(pts.reshape(-1, 3), axis=0)))
    maxdist = relative * diag
    rep = Report()
    mesh = T.tessellate_surface(surf, stech=f"curv {maxdist!r} 10", report=rep)
    assert not [d for d in rep if d.code == Code.MESH_TESSELLATION_FAILED], list(rep)
    assert mesh.technique[1] == pytest.approx(maxdist)
    # every triangle with the library's evaluation (12 points each) ...
    ev = SurfaceEvaluator(mesh.geometry)
    every = np.arange(mesh.n_triangles)
    lib = errors(mesh, every, ev.evaluate)
    assert lib.max() <= maxdist
    # ... the worst ones and a random sample again with the reference formulas
    rng = np.random.default_rng(4)
    pick = np.union1d(np.argsort(lib)[-60:], rng.choice(mesh.n_triangles, 60, replace=False))

    def ref(u, v):
        return ref_surface(spec, spec, pts, w, u, v)

    exact = errors(mesh, pick, ref)
    assert np.allclose(exact, lib[pick], rtol=0, atol=1e-9 * diag)
    assert exact.max() <= maxdist * (1 + 1e-9)
    # and not absurdly fine: the worst triangle uses a good part of the tolerance
    assert lib.max() > 0.3 * maxdist


@pytest.mark.parametrize("rational,most", [(False, 12_000), (True, 17_000)])
def test_curv_triangles_use_their_tolerance(rational, most):
    """The quadtree cuts a cell into as many pieces as its quadratic model needs (not
    always halves, which leave most cells at a quarter of maxdist) and the diagonals lie
    on the side nearer the surface: most triangles come near maxdist, none over it
    (checked with the reference formulas), and there are fewer of them (halving gave
    20,153 and 32,219 triangles here, the median triangle at 0.3 of maxdist)."""
    doc, spec, pts, w = wavy(rational)
    diag = float(np.linalg.norm(np.ptp(pts.reshape(-1, 3), axis=0)))
    maxdist = 1e-4 * diag
    mesh = T.tessellate_surface(doc.surfaces[0], stech=f"curv {maxdist!r} 10")
    ev = SurfaceEvaluator(mesh.geometry)
    lib = errors(mesh, np.arange(mesh.n_triangles), ev.evaluate)
    worst = np.argsort(lib)[-200:]
    exact = errors(mesh, worst, lambda u, v: ref_surface(spec, spec, pts, w, u, v))
    assert exact.max() <= maxdist * (1 + 1e-9)
    assert np.median(lib) > 0.6 * maxdist
    assert mesh.n_triangles < most


def test_limit_that_stops_curv_is_reported_with_what_it_reached():
    doc, spec, pts, w = wavy(False)
    diag = float(np.linalg.norm(np.ptp(pts.reshape(-1, 3), axis=0)))
    limits = dataclasses.replace(DEFAULT_LIMITS, max_surface_points=800,
                                 max_quadtree_leaves=400)
    rep = Report()
    mesh = T.tessellate_surface(doc.surfaces[0], stech=f"curv {1e-5 * diag!r} 10",
                                report=rep, limits=limits)
    msgs = [d for d in rep if "not reached" in d.message]
    assert len(msgs) == 1
    d = msgs[0]
    assert d.code == Code.MESH_TESSELLATION_FAILED and d.location.element == "surf 1"
    assert "Limits.max_quadtree_leaves" in d.message
    # the figure it gives is a real deviation of the mesh, larger than asked
    reached = float(d.message.split("up to ")[1].split(" ")[0])
    assert reached > 1e-5 * diag
    ev = SurfaceEvaluator(mesh.geometry)
    worst = errors(mesh, np.arange(mesh.n_triangles), ev.evaluate).max()
    assert reached <= worst * (1 + 5e-3)          # the message has 3 digits
    assert worst <= 3 * reached


def test_cspace_keeps_maxlength_and_reports_a_stop():
    doc, *_ = wavy(False)
    rep = Report()
    limits = dataclasses.replace(DEFAULT_LIMITS, max_quadtree_leaves=50,
                                 max_surface_points=200)
    T.tessellate_surface(doc.surfaces[0], stech="cspace 0.2", report=rep, limits=limits)
    assert any("cspace maxlength 0.2 not reached" in d.message for d in rep)


@pytest.mark.parametrize("name", sorted(TYPED_SURFACES))
def test_fast_evaluator_equals_the_surface_methods(name):
    surf = wfbridge.loads(TYPED_SURFACES[name]).surfaces[0]
    g = surf.geometry()
    ev = SurfaceEvaluator(g)
    s0, s1, t0, t1 = g.range
    rng = np.random.default_rng(1)
    # repeated values (the contracted path) and distinct ones (the per-point path)
    uu, vv = rng.uniform(s0, s1, 7), rng.uniform(t0, t1, 5)
    for u, v in ((rng.choice(uu, 400), rng.choice(vv, 400)),
                 (rng.uniform(s0, s1, 300), rng.uniform(t0, t1, 300))):
        u = np.concatenate([u, g.patches[0]])
        v = np.concatenate([v, rng.uniform(t0, t1, len(g.patches[0]))])
        scale = max(1.0, float(np.abs(g.points).max()))
        assert np.allclose(ev.evaluate(u, v), g.evaluate(u, v), rtol=0, atol=1e-12 * scale)
        for a, b in zip(ev.derivatives(u, v), g.derivatives(u, v), strict=True):
            assert np.allclose(a, b, rtol=0, atol=1e-11 * scale)


@pytest.mark.parametrize("stech", ["cspace 0.05", "curv 0.001 5"])
@pytest.mark.parametrize("band", [(0.05, 0.25), (0.6, 0.95), (0.4, 0.6)])
def test_anisotropic_surface_meets_its_technique(stech, band):
    """A trimmed band on an exact cylinder (R 1.5, H 2: |S_u| about 4.7 |S_v|): the
    triangulation is Delaunay in the surface's mean metric, so the technique is met
    without a stop (in (u, v) it was not: cspace stopped at its 10 passes with edges
    23 % too long, a fan along the trim marching one sample per pass), checked against
    the cylinder's own formula (x, y) = R ring(u), z = H v."""
    from tests.converters.test_brep_seam import _RING, _RING_SPEC, H, R, doc_text
    from tests.reference.freeform import ref_curve

    lo, hi = band
    loop = [("bspline", 1, [0, 0, 1, 2, 3, 4, 4],
             [(hi, .3), (lo, .3), (lo, .7), (hi, .7), (hi, .3)], None)]
    doc = wfbridge.loads(doc_text(loop, "trim"))
    rep = Report()
    mesh = T.tessellate_surface(doc.surfaces[0], stech=stech, report=rep)
    assert not [d for d in rep if d.code == Code.MESH_TESSELLATION_FAILED], list(rep)

    def ref(u, v):
        ring = ref_curve(_RING_SPEC, [(x, y) for x, y, _ in _RING], [w for *_, w in _RING],
                         np.clip(u, 0.0, 1.0))
        return np.column_stack([R * ring[:, 0], R * ring[:, 1], H * v])

    every = np.arange(mesh.n_triangles)
    if stech.startswith("cspace"):
        p, t = mesh.points, mesh.triangles
        edge = np.linalg.norm(p[t] - p[np.roll(t, 1, axis=1)], axis=2)
        assert edge.max() <= 0.05 * (1 + 1e-9)
    else:
        assert errors(mesh, every, ref).max() <= 1e-3 * (1 + 1e-9)
