"""Issue 11, discontinuous segments: multi-segment taylor and bmatrix curves and
surfaces whose segments do not join (rational and not) convert to separate exact edges
and faces, split at the jumps, sewn where they meet, with a located warning naming the
parameters of each jump. Geometry is checked against the independent evaluation of
``tests/reference/freeform.py`` (the spec's formulas), including the one-sided limits."""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.reference.brep import faces_of, is_valid, read_brep, read_step, shared_edges
from tests.reference.freeform import BMAT_BEZIER3, ref_curve, ref_surface
from wfbridge.converters.cadexport import step
from wfbridge.converters.cadexport.brep import build
from wfbridge.diagnostics import Code

pytest.importorskip("OCP")


def _num(x) -> str:
    return repr(float(x))


def curve_text(cstype, deg, parm, pts, w=None, bmat=None, step_=None) -> str:
    lines = [f"v {' '.join(_num(c) for c in p)}" + (f" {_num(w[i])}" if w is not None else "")
             for i, p in enumerate(pts)]
    lines += [f"cstype {'rat ' if w is not None else ''}{cstype}", f"deg {deg}"]
    if bmat is not None:
        lines += ["bmat u " + " ".join(_num(x) for x in bmat.ravel()), f"step {step_}"]
    lines += [f"curv {_num(parm[0])} {_num(parm[-1])} "
              + " ".join(str(i + 1) for i in range(len(pts))),
              "parm u " + " ".join(_num(x) for x in parm), "end"]
    return "\n".join(lines) + "\n"


def surface_text(cstype, deg, parm_u, parm_v, pts, w=None, bmat=None, step_=None) -> str:
    nu, nv = pts.shape[:2]
    lines = []
    for j in range(nv):
        for i in range(nu):
            lines.append("v " + " ".join(_num(c) for c in pts[i, j])
                         + (f" {_num(w[i, j])}" if w is not None else ""))
    lines += [f"cstype {'rat ' if w is not None else ''}{cstype}", f"deg {deg[0]} {deg[1]}"]
    if bmat is not None:
        lines += ["bmat u " + " ".join(_num(x) for x in bmat[0].ravel()),
                  "bmat v " + " ".join(_num(x) for x in bmat[1].ravel()),
                  f"step {step_[0]} {step_[1]}"]
    lines += [f"surf {_num(parm_u[0])} {_num(parm_u[-1])} {_num(parm_v[0])} "
              f"{_num(parm_v[-1])} " + " ".join(str(k + 1) for k in range(nu * nv)),
              "parm u " + " ".join(_num(x) for x in parm_u),
              "parm v " + " ".join(_num(x) for x in parm_v), "end"]
    return "\n".join(lines) + "\n"


def _edge_points(edge, ts):
    from OCP.BRep import BRep_Tool

    c = BRep_Tool.Curve_s(edge, 0.0, 0.0)
    return np.array([[p.X(), p.Y(), p.Z()] for p in (c.Value(float(t)) for t in ts)])


def _edges(shape):
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    ex, out = TopExp_Explorer(shape, TopAbs_EDGE), []
    while ex.More():
        out.append(TopoDS.Edge_s(ex.Current()))
        ex.Next()
    return out


CURVES = [
    # (cstype, degree, parm, rational, bmat, step)
    ("taylor", 3, [0.0, 1.0, 2.5], False, None, None),
    ("taylor", 2, [-1.0, 0.5, 1.0, 3.0], True, None, None),
    ("bmatrix", 3, [0.0, 1.0, 2.0], False, BMAT_BEZIER3, 4),
    ("bmatrix", 3, [0.0, 2.0, 3.0, 3.5], True, BMAT_BEZIER3, 4),
]


@pytest.mark.parametrize("case", CURVES, ids=lambda c: f"{c[0]}-{len(c[2]) - 1}seg-"
                         f"{'rat' if c[3] else 'poly'}")
def test_discontinuous_curve_is_split_into_exact_edges(case, tmp_path):
    cstype, deg, parm, rational, bmat, step_ = case
    rng = np.random.default_rng(len(parm) * 10 + deg)
    nseg = len(parm) - 1
    n = nseg * (deg + 1)
    pts = rng.uniform(-2, 2, (n, 3))
    w = rng.uniform(0.5, 2.0, n) if rational else None
    text = curve_text(cstype, deg, parm, pts, w, bmat, step_)
    report = wfbridge.Report()
    out = tmp_path / "c.brep"
    s = step.export(wfbridge.loads(text), out, report=report)
    assert s.edges == nseg and not report.errors
    warn = [d for d in report.warnings if d.code == Code.BREP_DISCONTINUOUS]
    assert len(warn) == 1 and warn[0].location.line == text.splitlines().index(
        next(x for x in text.splitlines() if x.startswith("curv"))) + 1
    for b in parm[1:-1]:
        assert f"u={b:.17g}" in warn[0].message
    from OCP.BRep import BRep_Tool

    edges = sorted(_edges(read_brep(out)), key=lambda e: BRep_Tool.Range_s(e)[0])
    spec = {"cstype": cstype, "degree": deg, "parm": np.array(parm), "bmat": bmat,
            "step": step_}
    size = float(np.ptp(pts, axis=0).max())
    for i, e in enumerate(edges):
        a, b = parm[i], parm[i + 1]
        assert BRep_Tool.Range_s(e) == pytest.approx((a, b))
        ts = np.linspace(a, b, 9)[:-1]
        got = _edge_points(e, ts)
        if rational:    # end weights made 1: same points, parameter remapped inside
            assert _distance_to_curve(got, spec, pts, w, a, b) < 1e-9 * size
        else:
            assert np.abs(got - ref_curve(spec, pts, w, ts)).max() < 1e-9 * size
        assert np.abs(got[0] - ref_curve(spec, pts, w, [a])[0]).max() < 1e-9 * size
        # the piece ends at its one-sided (left) limit, not at the next segment's start
        left = ref_curve(spec, pts, w, [b - 1e-9 * (b - a)])
        assert np.abs(_edge_points(e, [b]) - left).max() < 1e-6 * size


def _distance_to_curve(points, spec, pts, w, a, b) -> float:
    """Largest distance of ``points`` to the reference curve on [a, b]: each projected by
    a root of (C(t) - q) . C'(t) (C' by central differences) near its closest sample."""
    from scipy.optimize import brentq

    def c(t):
        return ref_curve(spec, pts, w, [t])[0]

    h = 1e-6 * (b - a)

    def g(t, q):
        return float((c(t) - q) @ (c(t + h) - c(t - h)))

    worst = 0.0
    grid = np.linspace(a, b, 401)
    dense = ref_curve(spec, pts, w, grid)
    for q in points:
        i = int(np.argmin(np.linalg.norm(dense - q, axis=1)))
        if np.linalg.norm(dense[i] - q) == 0.0:
            continue
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        if g(lo, q) * g(hi, q) > 0:      # the foot is an end of [a, b]
            d = float(np.linalg.norm(dense[i] - q))
        else:
            t = brentq(g, lo, hi, args=(q,), xtol=1e-15)
            d = float(np.linalg.norm(c(t) - q))
        worst = max(worst, d)
    return worst


def test_rational_segments_meeting_in_space_only_become_one_wire():
    """Homogeneous coefficients that differ by a factor: a knot of multiplicity deg + 1,
    but the pieces meet; they share a vertex (one wire)."""
    rng = np.random.default_rng(7)
    deg = 2
    pts = rng.uniform(-1, 1, (6, 3))
    w = rng.uniform(0.5, 2.0, 6)
    end = (w[:3, None] * pts[:3]).sum(0) / w[:3].sum()     # segment 1 at t = 1
    pts[3] = end
    w[3] = 3.0 * w[:3].sum()                                # same point, other weight
    doc = wfbridge.loads(curve_text("taylor", deg, [0.0, 1.0, 2.0], pts, w))
    m = build(doc)
    assert not m.report.errors
    (shape,) = m.parts[0].shapes
    from OCP.TopAbs import TopAbs_WIRE

    assert shape.ShapeType() == TopAbs_WIRE and len(_edges(shape)) == 2
    assert "joined" in next(d.message for d in m.report.warnings
                            if d.code == Code.BREP_DISCONTINUOUS)


def _surface_case(cstype, rational, meet, seed=3):
    rng = np.random.default_rng(seed)
    if cstype == "taylor":
        deg, parm_u, parm_v, bmat, step_ = (2, 1), [0.0, 1.0, 2.5], [0.0, 1.0], None, None
        nu, nv = 6, 2
    else:
        deg, parm_u, parm_v = (3, 3), [0.0, 1.0, 2.0], [0.0, 1.0, 1.5]
        bmat, step_ = (BMAT_BEZIER3, BMAT_BEZIER3), (4, 4)
        nu, nv = 8, 8
    pts = rng.uniform(-1, 1, (nu, nv, 3))
    w = rng.uniform(0.5, 2.0, (nu, nv)) if rational else None
    if meet:        # taylor, rational: segment 2 starts where segment 1 ends, scaled
        wa = w[:3]
        w[3] = 2.5 * wa.sum(0)
        pts[3] = (wa[:, :, None] * pts[:3]).sum(0) / wa.sum(0)[:, None]
    specs = [{"cstype": cstype, "degree": d, "parm": np.array(p), "bmat": b, "step": s}
             for d, p, b, s in zip(deg, (parm_u, parm_v), bmat or (None, None),
                                   step_ or (None, None), strict=True)]
    text = surface_text(cstype, deg, parm_u, parm_v, pts, w, bmat, step_)
    return text, specs, pts, w, parm_u, parm_v


@pytest.mark.parametrize("cstype,rational", [("taylor", False), ("taylor", True),
                                             ("bmatrix", False), ("bmatrix", True)])
def test_discontinuous_surface_is_split_into_exact_faces(cstype, rational, tmp_path):
    text, specs, pts, w, parm_u, parm_v = _surface_case(cstype, rational, meet=False)
    report = wfbridge.Report()
    out = tmp_path / "s.step"
    s = step.export(wfbridge.loads(text), out, report=report)
    cells = (len(parm_u) - 1) * (len(parm_v) - 1)
    assert s.faces == cells and not report.errors
    warn = [d for d in report.warnings if d.code == Code.BREP_DISCONTINUOUS]
    assert len(warn) == 1 and warn[0].location.line > 0
    for b in parm_u[1:-1]:
        assert f"u={b:.17g}" in warn[0].message
    for b in parm_v[1:-1]:
        assert f"v={b:.17g}" in warn[0].message
    faces = faces_of(read_step(out))
    assert len(faces) == cells and all(is_valid(f) for f in faces)
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools

    size = float(np.ptp(pts.reshape(-1, 3), axis=0).max())
    boxes = set()
    for f in faces:
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        boxes.add((round(u0, 9), round(u1, 9), round(v0, 9), round(v1, 9)))
        ad = BRepAdaptor_Surface(f, False)
        # inside the cell and at its upper corner: the one-sided limit from inside
        for fu, fv in ((0.3, 0.6), (0.8, 0.1), (1.0, 1.0)):
            u, v = u0 + fu * (u1 - u0), v0 + fv * (v1 - v0)
            p = ad.Value(u, v)
            e = 1e-9
            ref = ref_surface(specs[0], specs[1], pts, w, [u - e * (u1 - u0) * (fu == 1.0)],
                              [v - e * (v1 - v0) * (fv == 1.0)])[0]
            assert np.linalg.norm(np.array([p.X(), p.Y(), p.Z()]) - ref) < 1e-6 * size
    expect = {(round(a, 9), round(b, 9), round(c, 9), round(d, 9))
              for a, b in zip(parm_u[:-1], parm_u[1:], strict=True)
              for c, d in zip(parm_v[:-1], parm_v[1:], strict=True)}
    assert boxes == expect


def test_split_surface_pieces_that_meet_are_sewn():
    text, *_ = _surface_case("taylor", True, meet=True)
    m = build(wfbridge.loads(text))
    assert not m.report.errors
    c = m.counts()
    assert (c["faces"], c["shells"]) == (2, 1)
    assert shared_edges(m.compound()) == 1


def test_trimmed_discontinuous_surface(tmp_path):
    """A trim inside one cell trims that cell's face; a trim across the jump is split
    along it: one face per side, valid, their areas summing to the independent
    reference (Green's theorem over the document's own trim, split at the knots)."""
    from tests.reference.brep import default_area, doc_region_area, occ_face_area

    text, *_ = _surface_case("taylor", False, meet=False)
    body = text.replace("end\n", "")
    inside = ("vp 0.2 0.2\nvp 0.8 0.2\nvp 0.8 0.8\nvp 0.2 0.8\nvp 0.2 0.2\n"
              "cstype bspline\ndeg 1\ncurv2 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n")
    doc = wfbridge.loads(inside + body + "trim 0 4 1\nend\n")
    m = build(doc)
    assert not m.report.errors and m.counts()["faces"] == 1
    across = inside.replace("vp 0.8 0.2\nvp 0.8 0.8", "vp 1.8 0.2\nvp 1.8 0.8")
    curved = ("vp 0.6 0.5\nvp 0.6 0.1\nvp 1.0 0.1\nvp 1.4 0.1\nvp 1.4 0.5\nvp 1.4 0.9\n"
              "vp 1.0 0.9\nvp 0.6 0.9\nvp 0.6 0.5\n"
              "cstype bezier\ndeg 2\ncurv2 1 2 3 4 5 6 7 8 9\nparm u 0 1 2 3 4\nend\n")
    weights = (1.0, 2.5, 3.0, 0.7, 2.0, 1.5, 0.8, 2.2, 1.6)
    lines = curved.splitlines()
    rational = "\n".join([f"{ln} {w:g}" for ln, w in zip(lines[:9], weights, strict=True)]
                         + [lines[9].replace("bezier", "rat bezier"), *lines[10:]]) + "\n"
    for trim in (across, curved, rational):
        doc = wfbridge.loads(trim + body + "trim 0 4 1\nend\n")
        m = build(doc)
        assert not m.report.errors, m.report.errors
        faces = faces_of(m.compound())
        assert len(faces) == 2 and all(is_valid(f) for f in faces)
        ref = doc_region_area(doc, 0, 0)
        assert sum(occ_face_area(f) for f in faces) == pytest.approx(ref, rel=1e-10)
        # default integration (one Gauss rule per edge): exact to 1e-6 with the edges
        # ended at every C0 knot (also G1 ones) and end weights 1; 8.4e-5 off without
        assert default_area(m.compound()) == pytest.approx(ref, rel=1e-6)
        out = tmp_path / "t.step"
        step.export(doc, out)
        assert len(faces_of(read_step(out))) == 2
