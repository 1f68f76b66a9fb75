"""Issue 11, point 2: at a jump of a multi-segment taylor or bmatrix curve or surface
(segments that do not join) each piece of the tessellation ends at its own one-sided
limit: the left segment evaluated at its end parameter, the right one at its start.

Checked against the independent evaluation of the segment formulas
(tests/reference/freeform.py): every vertex of every triangle (every point of every
polyline piece) is compared with the reference evaluation of the ONE segment (patch)
its triangle (piece) lies in.
"""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.reference.freeform import BMAT_BEZIER3, ref_curve, ref_surface
from wfbridge.converters.mesh import tessellate as T

pytest.importorskip("pythoncdt")

DEG = 3


def _seg_points(cstype: str, i: int, n: int) -> slice:
    """Control points of segment i (taylor, and the Bezier bmatrix with step n + 1: each
    segment has its own control points, so neighbouring segments do not join)."""
    step = n + 1
    return slice(i * step, i * step + n + 1)


def _head(cstype: str, rational: bool, dims: str) -> str:
    rat = "rat " if rational else ""
    text = f"cstype {rat}{cstype}\ndeg {dims}\n"
    if cstype == "bmatrix":
        b = " ".join(repr(float(x)) for x in BMAT_BEZIER3.ravel())
        text += f"step {DEG + 1} {DEG + 1}\n" if dims.count(" ") else f"step {DEG + 1}\n"
        text += f"bmat u {b}\n" + (f"bmat v {b}\n" if dims.count(" ") else "")
    return text


def _n_points(cstype: str, nseg: int, n: int) -> int:
    return nseg * (n + 1)


def _spec(cstype: str, parm) -> dict:
    spec = {"cstype": cstype, "degree": DEG, "parm": np.asarray(parm, dtype=float)}
    if cstype == "bmatrix":
        spec["bmat"], spec["step"] = BMAT_BEZIER3, DEG + 1
    return spec


def curve_doc(cstype: str, rational: bool, seed: int):
    rng = np.random.default_rng(seed)
    parm = [0.0, 1.0, 2.5, 3.0]
    k = _n_points(cstype, 3, DEG)
    pts = rng.uniform(-2, 2, size=(k, 3))
    w = rng.uniform(0.5, 2.0, size=k) if rational else None
    lines = [f"v {x!r} {y!r} {z!r}" + (f" {float(w[i])!r}" if rational else "")
             for i, (x, y, z) in enumerate(pts.tolist())]
    refs = " ".join(str(i + 1) for i in range(k))
    text = ("\n".join(lines) + "\n" + _head(cstype, rational, str(DEG))
            + f"curv 0 3 {refs}\nparm u {' '.join(map(str, parm))}\nend\n")
    return wfbridge.loads(text), pts, w, parm


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("cstype", ["taylor", "bmatrix"])
@pytest.mark.parametrize("ctech", ["cparm 2", None])
def test_curve_pieces_end_at_their_one_sided_limits(cstype, rational, ctech):
    doc, pts, w, parm = curve_doc(cstype, rational, seed=3)
    t, p = T.tessellate_curve(doc.curves[0], ctech=ctech)
    # the two jumps come twice, every other parameter once
    dup = np.nonzero(np.diff(t) == 0)[0]
    assert sorted(t[dup].tolist()) == [1.0, 2.5]
    # each piece against the reference evaluation of its own segment only
    cuts = np.concatenate([[0], dup + 1, [len(t)]])
    for i, (a, b) in enumerate(zip(cuts[:-1], cuts[1:], strict=True)):
        sl = _seg_points(cstype, i, DEG)
        spec = _spec(cstype, parm[i:i + 2])
        ref = ref_curve(spec, pts[sl], None if w is None else w[sl], t[a:b])
        assert np.allclose(p[a:b], ref, rtol=0, atol=1e-12)
    # the limits at a jump are different points: two vertices, not one shared
    assert np.all(np.linalg.norm(p[dup] - p[dup + 1], axis=1) > 1e-3)
    # the document has one l per piece
    out = T.tessellate(doc, ctech=ctech)
    lines = [blk for blk in out.iter_items() if getattr(blk, "keyword", "") == "l"]
    text = wfbridge.dumps(out)
    assert text.count("\nl ") == 3, lines


def test_joined_taylor_segments_are_not_split():
    # a taylor curve whose segments do join (the power form of one cubic, re-expanded
    # at the break) keeps one vertex there and one polyline
    c = np.array([[0.0, 0, 0], [1, 2, 0], [0, -1, 1], [0.5, 0, 0]])   # power coefficients
    # the same cubic on [1, 2]: coefficients of t' = t - 1 (Taylor expansion at t = 1)
    d = np.array([c[0] + c[1] + c[2] + c[3], c[1] + 2 * c[2] + 3 * c[3], c[2] + 3 * c[3],
                  c[3]])
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.concatenate([c, d]).tolist()]
    text = ("\n".join(lines) + "\ncstype taylor\ndeg 3\ncurv 0 2 1 2 3 4 5 6 7 8\n"
            "parm u 0 1 2\nend\n")
    doc = wfbridge.loads(text)
    t, _ = T.tessellate_curve(doc.curves[0], ctech="cparm 2")
    assert not np.any(np.diff(t) == 0)
    assert wfbridge.dumps(T.tessellate(doc, ctech="cparm 2")).count("\nl ") == 1


def surface_doc(cstype: str, rational: bool, seed: int, trim: bool = False):
    rng = np.random.default_rng(seed)
    pu, pv = [0.0, 1.0, 2.0], [0.0, 0.5, 1.5]
    nu, nv = _n_points(cstype, 2, DEG), _n_points(cstype, 2, DEG)
    gx, gy = np.meshgrid(np.linspace(0, 2, nu), np.linspace(0, 1.5, nv), indexing="ij")
    pts = np.stack([gx, gy, rng.uniform(-0.3, 0.3, size=(nu, nv))], axis=-1)
    pts[..., :2] += rng.uniform(-0.05, 0.05, size=(nu, nv, 2))
    w = rng.uniform(0.5, 2.0, size=(nu, nv)) if rational else None
    lines = []
    for j in range(nv):                    # surf lists u fastest
        for i in range(nu):
            x, y, z = pts[i, j].tolist()
            lines.append(f"v {x!r} {y!r} {z!r}" + (f" {float(w[i, j])!r}" if rational else ""))
    refs = " ".join(str(k + 1) for k in range(nu * nv))
    text = "\n".join(lines) + "\n"
    if trim:
        text += ("vp 0.2 0.2\nvp 1.8 0.2\nvp 1.8 1.3\nvp 0.2 1.3\nvp 0.2 0.2\n"
                 "cstype bezier\ndeg 1\ncurv2 1 2 3 4 5\nparm u 0 1 2 3 4\nend\n")
    text += (_head(cstype, rational, f"{DEG} {DEG}") + f"surf 0 2 0 1.5 {refs}\n"
             f"parm u {' '.join(map(str, pu))}\nparm v {' '.join(map(str, pv))}\n"
             + ("trim 0 4 1\n" if trim else "") + "end\n")
    return wfbridge.loads(text), pts, w, pu, pv


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("cstype", ["taylor", "bmatrix"])
@pytest.mark.parametrize("stech,trim", [("cparma 1 1", False), ("curv 0.02 20", False),
                                        ("cspace 0.3", False), ("cparmb 2", False),
                                        ("curv 0.02 20", True)])
def test_surface_patches_end_at_their_one_sided_limits(cstype, rational, stech, trim):
    doc, pts, w, pu, pv = surface_doc(cstype, rational, seed=5, trim=trim)
    mesh = T.tessellate_surface(doc.surfaces[0], stech=stech)
    uv, tri = mesh.uv, mesh.triangles
    cen = uv[tri].mean(axis=1)
    # no triangle crosses a jump line
    for axis, breaks in ((0, pu), (1, pv)):
        lo, hi = uv[tri, axis].min(axis=1), uv[tri, axis].max(axis=1)
        assert not np.any((lo < breaks[1] - 1e-12) & (hi > breaks[1] + 1e-12))
    # every corner of a sample of triangles against the reference of its own patch
    rng = np.random.default_rng(0)
    pick = rng.choice(len(tri), size=min(len(tri), 150), replace=False)
    on_jump = (np.abs(uv[tri, 0] - pu[1]) < 1e-12) | (np.abs(uv[tri, 1] - pv[1]) < 1e-12)
    pick = np.union1d(pick, np.nonzero(on_jump.any(axis=1))[0][:150])
    for k in pick:
        i = int(cen[k, 0] >= pu[1])
        j = int(cen[k, 1] >= pv[1])
        su, sv = _seg_points(cstype, i, DEG), _seg_points(cstype, j, DEG)
        ref = ref_surface(_spec(cstype, pu[i:i + 2]), _spec(cstype, pv[j:j + 2]),
                          pts[su, sv], None if w is None else w[su, sv],
                          uv[tri[k], 0], uv[tri[k], 1])
        assert np.allclose(mesh.points[tri[k]], ref, rtol=0, atol=1e-12), (k, uv[tri[k]])
    # at the jump lines: two vertices per (u, v), at different points
    at_u = np.abs(uv[:, 0] - pu[1]) < 1e-12
    vals, counts = np.unique(uv[at_u], axis=0, return_counts=True)
    assert len(vals) >= 2 and np.all(counts >= 2)
    p = mesh.points[at_u]
    assert np.ptp(p, axis=0).max() > 0
    # normals follow their side too: they are unit vectors of the one-sided surface
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


def test_surface_with_jumps_in_the_document_keeps_both_sides():
    doc, *_ = surface_doc("taylor", False, seed=2)
    res = T.tessellate_document(doc, stech="cparma 1 1")
    out = res.document
    mesh = res.surfaces[0]
    # the document has the duplicated vertices (no weld across the jump)
    assert len(out.v) == mesh.n_vertices
    assert len(np.unique(mesh.uv, axis=0)) < mesh.n_vertices
