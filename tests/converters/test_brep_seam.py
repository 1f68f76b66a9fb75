"""Trims across the seam of a closed surface (docs/reference.md, "Trimming loops",
project decision): the audit joins the pieces across the seam with a located
LOOP_ACROSS_SEAM warning, the B-rep splits the region along the seam into exact faces
sewn together, STEP/BREP read back valid with the area of an independent quadrature in
OCP, build123d and cadquery; the tessellator cuts the region along the seam (no
triangle across the range, the same vertices on both sides of the seam).

The surface is an exact circular cylinder (rational quadratic B-spline in u, radius R,
height H), closed in u: |S_u x S_v| = R theta'(u) H, so the area of a (u, v) region is
R H times the loop integral of theta dv (Green), theta unwrapped along the loop in 3D:
a reference that knows nothing of seams or of the converter."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wfbridge
from tests.reference.brep import CLIENTS, default_area, faces_of, is_valid, shared_edges
from tests.reference.freeform import ref_curve
from wfbridge.converters.cadexport import step
from wfbridge.converters.cadexport.brep import build
from wfbridge.diagnostics import Code

R, H = 1.5, 2.0
_S = math.sqrt(0.5)
_RING = [(1, 0, 1), (1, 1, _S), (0, 1, 1), (-1, 1, _S), (-1, 0, 1), (-1, -1, _S), (0, -1, 1),
         (1, -1, _S), (1, 0, 1)]
_RING_SPEC = {"cstype": "bspline", "degree": 2,
              "parm": np.array([0, 0, 0, .25, .25, .5, .5, .75, .75, 1, 1, 1], dtype=float)}


def cylinder_text() -> str:
    lines = [f"v {R * x!r} {R * y!r} {z!r} {w!r}" for z in (0.0, H) for x, y, w in _RING]
    lines += ["cstype rat bspline", "deg 2 1",
              "surf 0 1 0 1 " + " ".join(str(i + 1) for i in range(18)),
              "parm u " + " ".join(repr(float(x)) for x in _RING_SPEC["parm"]),
              "parm v 0 0 1 1", ""]
    return "\n".join(lines)


# two polylines: the sheet next to u = 1 and the sheet next to u = 0 of one band
BAND = [("bspline", 1, [0, 0, 1, 2, 3, 3], [(1, .3), (.8, .3), (.8, .7), (1, .7)], None),
        ("bspline", 1, [0, 0, 1, 2, 3, 3], [(0, .7), (.2, .7), (.2, .3), (0, .3)], None)]
# a circle of radius 0.15 about (1, 0.5) = (0, 0.5) across the seam: two exact half
# circles (rational quadratic quarter arcs)
CIRCLE = [("bezier", 2, [0, 1, 2], [(1, .65), (.85, .65), (.85, .5), (.85, .35), (1, .35)],
           [1, _S, 1, _S, 1]),
          ("bezier", 2, [0, 1, 2], [(0, .35), (.15, .35), (.15, .5), (.15, .65), (0, .65)],
           [1, _S, 1, _S, 1])]


def doc_text(curves, statement: str) -> str:
    lines, first = [], 1
    for cstype, deg, parm, pts, w in curves:
        for i, (u, v) in enumerate(pts):
            lines.append(f"vp {u!r} {v!r}" + (f" {w[i]!r}" if w is not None else ""))
        lines += [f"cstype {'rat ' if w is not None else ''}{cstype}", f"deg {deg}",
                  "curv2 " + " ".join(str(first + i) for i in range(len(pts))),
                  "parm u " + " ".join(repr(float(x)) for x in parm), "end"]
        first += len(pts)
    pieces = " ".join(f"{float(c[2][0])!r} {float(c[2][-1])!r} {k + 1}"
                      for k, c in enumerate(curves))
    return "\n".join(lines) + "\n" + cylinder_text() + f"{statement} {pieces}\nend\n"


def _theta(u) -> np.ndarray:
    """The angle of the ring's point at each u (atan2, in -pi..pi)."""
    p = ref_curve(_RING_SPEC, [(x, y) for x, y, _ in _RING], [w for *_, w in _RING],
                  np.clip(np.asarray(u, dtype=float), 0.0, 1.0))
    return np.arctan2(p[:, 1], p[:, 0])


def reference_loop_area(curves) -> float:
    """|R H * loop integral of theta dv|, theta continuous along the loop in 3D."""
    xs, ws = np.polynomial.legendre.leggauss(40)
    total, prev = 0.0, None
    for cstype, deg, parm, pts, w in curves:
        spec = {"cstype": cstype, "degree": deg, "parm": np.asarray(parm, dtype=float)}
        lo, hi = (parm[deg], parm[-1 - deg]) if cstype == "bspline" else (parm[0], parm[-1])
        brk = np.unique([x for x in parm if lo <= x <= hi])
        for a, b in zip(brk[:-1], brk[1:], strict=True):
            t = 0.5 * (b - a) * xs + 0.5 * (a + b)
            uv = ref_curve(spec, pts, w, np.concatenate([[a], t, [b]]))
            th = np.unwrap(_theta(uv[:, 0]))
            if prev is not None:      # continue theta from the previous piece (in 3D)
                th += 2 * math.pi * round((prev - th[0]) / (2 * math.pi))
            prev = th[-1]
            h = 1e-4 * (b - a)        # five-point derivative: error O(h^4)
            f = [ref_curve(spec, pts, w, t + k * h)[:, 1] for k in (-2, -1, 1, 2)]
            dv = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h)
            total += 0.5 * (b - a) * float(np.sum(ws * th[1:-1] * dv))
    return abs(R * H * total)


CASES = {
    "band": (BAND, "trim", lambda: reference_loop_area(BAND)),
    "circle": (CIRCLE, "trim", lambda: reference_loop_area(CIRCLE)),
    "hole": (CIRCLE, "hole", lambda: 2 * math.pi * R * H - reference_loop_area(CIRCLE)),
}


def test_reference_band_is_the_analytic_arc():
    """The quadrature against the closed form: the band is 0.4 H high and spans the
    angles theta(0.8)..2 pi and 0..theta(0.2)."""
    th = _theta([0.2, 0.8]) % (2 * math.pi)
    ang = th[0] + 2 * math.pi - th[1]
    assert reference_loop_area(BAND) == pytest.approx(R * H * 0.4 * ang, rel=1e-10)


@pytest.mark.parametrize("name", sorted(CASES))
def test_audit_joins_a_loop_across_the_seam(name):
    curves, statement, _ = CASES[name]
    doc = wfbridge.loads(doc_text(curves, statement))
    report = wfbridge.check(doc)
    assert not report.errors
    (warn,) = [d for d in report.warnings if d.code == Code.LOOP_ACROSS_SEAM]
    assert warn.location.line == doc_text(curves, statement).count("\n") - 1
    assert "after piece 1" in warn.message and "last and first" in warn.message


def test_audit_still_rejects_gaps_that_are_not_seam_crossings():
    # on the same surface, not closed in v: a jump from v = 1 to v = 0 is a gap
    curves = [("bspline", 1, [0, 0, 1, 2, 2], [(.3, 1), (.3, .8), (.5, .8)], None),
              ("bspline", 1, [0, 0, 1, 2, 2], [(.5, 0), (.5, .2), (.3, .2)], None)]
    _, report = wfbridge.loads_lenient(doc_text(curves, "trim"))
    codes = {d.code for d in report.errors}
    assert Code.LOOP_GAP in codes and Code.LOOP_NOT_CLOSED in codes
    assert not [d for d in report.warnings if d.code == Code.LOOP_ACROSS_SEAM]
    # a loop that crosses the seam once only (it winds around) is not closed either
    once = [("bspline", 1, [0, 0, 1, 2, 2], [(0, .3), (.5, .4), (1, .3)], None)]
    _, report = wfbridge.loads_lenient(doc_text(once, "trim"))
    assert {d.code for d in report.errors} == {Code.LOOP_NOT_CLOSED}


def _seam_edges(faces) -> int:
    """Edges with two p-curves on their face's surface (u = s0 and u = s1: a seam)."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    seams: list = []
    for f in faces:
        ex = TopExp_Explorer(f, TopAbs_EDGE)
        while ex.More():
            e = TopoDS.Edge_s(ex.Current())
            if BRep_Tool.IsClosed_s(e, f) and not any(e.IsSame(x) for x in seams):
                seams.append(e)
            ex.Next()
    return len(seams)


@pytest.mark.parametrize("name", sorted(CASES))
def test_seam_region_is_split_into_valid_faces_with_the_reference_area(name, tmp_path):
    curves, statement, reference = CASES[name]
    doc = wfbridge.loads(doc_text(curves, statement))
    ref = reference()
    m = build(doc)
    assert not m.report.errors, m.report.errors
    shape = m.compound()
    faces = faces_of(shape)
    assert faces and all(is_valid(f) for f in faces) and is_valid(shape)
    # the split halves are sewn along the seam into one shell: one edge on the seam,
    # with a p-curve on u = 1 for one face and on u = 0 for the other; the range less
    # a hole across the seam is one face that meets itself there: two seam edges
    assert m.counts()["faces"] == len(faces) == (1 if name == "hole" else 2)
    if name != "hole":
        assert m.counts()["shells"] == 1
    assert _seam_edges(faces) == (2 if name == "hole" else 1)
    assert default_area(shape) == pytest.approx(ref, rel=1e-3)
    for fmt in ("step", "brep"):
        out = tmp_path / f"s.{fmt}"
        report = wfbridge.Report()
        step.export(doc, out, report=report)
        assert not report.errors
        for client in ("OCP", "build123d", "cadquery"):
            back = CLIENTS[(fmt, client)](out)
            assert is_valid(back), (fmt, client)
            assert len(faces_of(back)) == len(faces), (fmt, client)
            if name == "hole":       # the face still meets itself along the seam
                assert _seam_edges(faces_of(back)) == 2, (fmt, client)
            else:                    # the two faces still share the edge on the seam
                assert shared_edges(back) == shared_edges(shape) >= 1, (fmt, client)
            assert default_area(back) == pytest.approx(ref, rel=1e-3), (fmt, client)


def _inside_reference(name: str, uv: np.ndarray) -> np.ndarray:
    """Whether (u, v) points lie in the case's region, from the loops' own shapes: the
    band is u in 0.8..1 or 0..0.2, v in 0.3..0.7; the circle is the uv circle of radius
    0.15 about (1, 0.5) = (0, 0.5) (its arcs are exact circles in uv); the hole is the
    range less that circle."""
    u, v = uv[:, 0], uv[:, 1]
    if name == "band":
        return ((u >= 0.8) | (u <= 0.2)) & (v >= 0.3) & (v <= 0.7)
    r = np.minimum(np.hypot(u - 1.0, v - 0.5), np.hypot(u, v - 0.5))
    return r <= 0.15 if name == "circle" else r >= 0.15


@pytest.mark.parametrize("stech", ["cparma 30 30", "curv 0.001 5", "cspace 0.05"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_tessellator_cuts_a_loop_across_the_seam(name, stech):
    """The region is cut along the seam: no triangle spans it, every triangle lies in
    the region (an independent test of the loops' shapes, at the centroid, with the
    chord error of the boundary allowed), the mesh area is the reference quadrature's
    within the technique's error, and both sides of the seam get the same vertices
    (the mesh closes there once welded by position)."""
    from wfbridge.converters.mesh import tessellate

    curves, statement, reference = CASES[name]
    doc = wfbridge.loads(doc_text(curves, statement))
    report = wfbridge.Report()
    (m,) = tessellate.tessellate_document(doc, report=report, stech=stech).surfaces
    assert not report.errors, report.errors
    assert m is not None and len(m.triangles) > 0
    uv, tri, p = m.uv, m.triangles, m.points
    du = np.ptp(uv[tri][:, :, 0], axis=1)
    assert du.max() < 0.5                          # nothing drawn across the range
    cen = uv[tri].mean(axis=1)
    inside = _inside_reference(name, cen)
    if not inside.all():      # the circle's chords: only triangles along the boundary
        out = cen[~inside]
        d = np.minimum(np.hypot(out[:, 0] - 1.0, out[:, 1] - 0.5),
                       np.hypot(out[:, 0], out[:, 1] - 0.5))
        assert name != "band" and np.abs(d - 0.15).max() < 2e-3
    area = 0.5 * np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]],
                                         p[tri[:, 2]] - p[tri[:, 0]]), axis=1).sum()
    assert area == pytest.approx(reference(), rel=1e-3)
    left = np.sort(uv[uv[:, 0] == 0.0][:, 1])
    right = np.sort(uv[uv[:, 0] == 1.0][:, 1])
    assert len(left) >= 2 and np.array_equal(left, right)
    # the vertices on the two seam lines meet in 3D
    pl = p[uv[:, 0] == 0.0][np.argsort(uv[uv[:, 0] == 0.0][:, 1])]
    pr = p[uv[:, 0] == 1.0][np.argsort(uv[uv[:, 0] == 1.0][:, 1])]
    assert np.abs(pl - pr).max() < 1e-12


def test_tessellated_seam_loop_through_the_file_api(tmp_path):
    """wfbridge tessellate writes the trimmed cylinder band as one OBJ with no error."""
    import subprocess
    import sys

    src = tmp_path / "band.obj"
    src.write_text(doc_text(BAND, "trim"))
    out = tmp_path / "band-mesh.obj"
    p = subprocess.run([sys.executable, "-m", "wfbridge", "tessellate", str(src), str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    back = wfbridge.read(out)
    assert back.counts()["f"] > 0 and not back.surfaces


def test_a_surface_closed_in_v_is_split_the_same_way():
    """The cylinder with u and v exchanged (closed in v) and the band with them: the
    same warning (seam in v), two valid faces, the same area."""
    lines = [f"v {R * x!r} {R * y!r} {z!r} {w!r}" for x, y, w in _RING for z in (0.0, H)]
    surf = "\n".join(lines + [
        "cstype rat bspline", "deg 1 2", "surf 0 1 0 1 " + " ".join(str(i + 1)
                                                                  for i in range(18)),
        "parm u 0 0 1 1", "parm v " + " ".join(repr(float(x)) for x in _RING_SPEC["parm"]),
        ""])
    swapped = [(c, d, p, [(v, u) for u, v in pts], w) for c, d, p, pts, w in BAND]
    text = doc_text(swapped, "trim").replace(cylinder_text(), surf)
    doc = wfbridge.loads(text)
    (warn,) = wfbridge.check(doc).warnings
    assert warn.code == Code.LOOP_ACROSS_SEAM and "seam in v" in warn.message
    m = build(doc)
    assert not m.report.errors
    faces = faces_of(m.compound())
    assert len(faces) == 2 and all(is_valid(f) for f in faces)
    assert default_area(m.compound()) == pytest.approx(reference_loop_area(BAND), rel=1e-9)
    # and the tessellator cuts it along v = 0 / v = 1 the same way
    from wfbridge.converters.mesh import tessellate

    report = wfbridge.Report()
    (mesh,) = tessellate.tessellate_document(doc, report=report, stech="curv 0.001 5").surfaces
    assert not report.errors and mesh is not None
    uv, tri, p = mesh.uv, mesh.triangles, mesh.points
    assert np.ptp(uv[tri][:, :, 1], axis=1).max() < 0.5
    area = 0.5 * np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]],
                                         p[tri[:, 2]] - p[tri[:, 0]]), axis=1).sum()
    assert area == pytest.approx(reference_loop_area(BAND), rel=1e-3)
    assert np.array_equal(np.sort(uv[uv[:, 1] == 0.0][:, 0]), np.sort(uv[uv[:, 1] == 1.0][:, 0]))
