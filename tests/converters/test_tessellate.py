"""Tessellation with the approximation techniques (docs/reference.md section 6)."""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge.converters.mesh import tessellate as T
from wfbridge.converters.mesh.tessellate.seams import boundary_edges
from wfbridge.geometry import min_scaled_distance, point_segment_distance

pytest.importorskip("pythoncdt")


def spec(name: str) -> wfbridge.Document:
    return wfbridge.read(SPEC / name)


# --------------------------------------------------------------------------- helpers


def grid_text(nu: int, nv: int, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    lines = []
    for j in range(nv):
        for i in range(nu):
            lines.append(f"v {i} {j} {rng.uniform(-0.5, 0.5):.6f}")
    return "\n".join(lines) + "\n"


def surface_text(head: str, nu: int, nv: int, parm_u, parm_v, rng=(0, 1, 0, 1)) -> str:
    refs = " ".join(str(k + 1) for k in range(nu * nv))
    return (grid_text(nu, nv) + head + f"\nsurf {rng[0]} {rng[1]} {rng[2]} {rng[3]} {refs}\n"
            f"parm u {' '.join(map(str, parm_u))}\nparm v {' '.join(map(str, parm_v))}\nend\n")


BEZ = "1 -3 3 -1 0 3 -6 3 0 0 3 -3 0 0 0 1"
BSPL = ("0.16666 -0.50000 0.50000 -0.16666 0.66666 0.00000 -1.00000 0.50000 "
        "0.16666 0.50000 0.50000 -0.50000 0.00000 0.00000 0.00000 0.16666")

# (name, obj text) with several patches in both directions, one per type
TYPED_SURFACES = {
    "bezier": surface_text("cstype bezier\ndeg 3 2", 7, 5, [0, 1, 2], [0, 1, 2], (0, 2, 0, 2)),
    "bspline": surface_text("cstype bspline\ndeg 2 3", 5, 5,
                            [0, 0, 0, 1, 2.5, 3, 3, 3], [0, 0, 0, 0, 1, 2, 2, 2, 2],
                            (0, 3, 0, 2)),
    "rat-bspline": surface_text("cstype rat bspline\ndeg 2 2", 4, 4,
                                [0, 0, 0, 1, 2, 2, 2], [0, 0, 0, 0.5, 1, 1, 1], (0, 2, 0, 1)),
    "cardinal": surface_text("cstype cardinal\ndeg 3 3", 5, 6, [0, 1, 2], [0, 1, 2, 3],
                             (0, 2, 0, 3)),
    "taylor": surface_text("cstype taylor\ndeg 2 1", 6, 4, [0, 1, 2], [0, 1, 2], (0, 2, 0, 2)),
    "bmatrix": surface_text(f"cstype bmatrix\ndeg 3 3\nstep 3 1\nbmat u {BEZ}\nbmat v {BSPL}",
                            7, 7, [0, 1, 2], [0, 1, 2, 3, 4], (0, 2, 0, 3)),
}


def patch_counts(mesh: T.SurfaceMesh):
    """Per patch: (distinct (u, v) vertices in the closed patch, triangles whose centroid
    is in it). (At a jump of a taylor / bmatrix surface a (u, v) has one vertex per side.)"""
    ub, vb = mesh.geometry.patches
    cen = mesh.uv[mesh.triangles].mean(axis=1)
    uv = np.unique(mesh.uv, axis=0)
    eps = 1e-9
    out = []
    for i in range(len(ub) - 1):
        for j in range(len(vb) - 1):
            inu = (uv[:, 0] >= ub[i] - eps) & (uv[:, 0] <= ub[i + 1] + eps)
            inv = (uv[:, 1] >= vb[j] - eps) & (uv[:, 1] <= vb[j + 1] + eps)
            tc = ((cen[:, 0] > ub[i]) & (cen[:, 0] < ub[i + 1]) & (cen[:, 1] > vb[j])
                  & (cen[:, 1] < vb[j + 1]))
            out.append((int((inu & inv).sum()), int(tc.sum())))
    return out


def edge_set(tris: np.ndarray) -> set:
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    e.sort(axis=1)
    return {tuple(x) for x in e.tolist()}


def vertex_index(mesh: T.SurfaceMesh, uv: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    d = np.linalg.norm(mesh.uv[None, :, :] - uv[:, None, :], axis=2)
    idx = d.argmin(axis=1)
    idx[d.min(axis=1) > tol] = -1
    return idx


def in_polygon(points: np.ndarray, loop: np.ndarray) -> np.ndarray:
    from matplotlib.path import Path  # an independent point-in-polygon

    return Path(loop).contains_points(points)


def param_deviation(mesh: T.SurfaceMesh, n: int = 4000, seed: int = 1) -> float:
    """Largest distance between S(u, v) and the mesh at the same parameters (an upper
    bound of the closest-point distance), over random points inside the mesh's domain."""
    rng = np.random.default_rng(seed)
    tri = mesh.triangles
    k = rng.integers(0, len(tri), n)
    w = rng.dirichlet([1, 1, 1], n)
    uv = np.einsum("nk,nkd->nd", w, mesh.uv[tri[k]])
    lin = np.einsum("nk,nkd->nd", w, mesh.points[tri[k]])
    exact = mesh.geometry.evaluate(uv[:, 0], uv[:, 1])
    return float(np.linalg.norm(exact - lin, axis=1).max())


def closest_distance(points: np.ndarray, mesh_pts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Distance of each point from the triangle mesh (brute force, Ericson's method)."""
    a, b, c = (mesh_pts[tris[:, k]] for k in range(3))
    out = np.empty(len(points))
    for i, p in enumerate(points):
        ab, ac, ap = b - a, c - a, p - a
        n = np.cross(ab, ac)
        nn = np.einsum("ij,ij->i", n, n)
        # barycentric of the projection
        d00 = np.einsum("ij,ij->i", ab, ab)
        d01 = np.einsum("ij,ij->i", ab, ac)
        d11 = np.einsum("ij,ij->i", ac, ac)
        d20 = np.einsum("ij,ij->i", ap, ab)
        d21 = np.einsum("ij,ij->i", ap, ac)
        with np.errstate(invalid="ignore", divide="ignore"):
            v = (d11 * d20 - d01 * d21) / (d00 * d11 - d01 * d01)
            w = (d00 * d21 - d01 * d20) / (d00 * d11 - d01 * d01)
        u = 1 - v - w
        inside = (u >= 0) & (v >= 0) & (w >= 0) & (nn > 0)
        dplane = np.abs(np.einsum("ij,ij->i", ap, n)) / np.sqrt(np.where(nn > 0, nn, 1))
        best = np.min(np.where(inside, dplane, np.inf))
        for x, y in ((a, b), (b, c), (c, a)):
            best = min(best, float(point_segment_distance(p[None, :], x, y).min()))
        out[i] = best
    return out


# --------------------------------------------------------------------------- techniques


def test_parse_technique():
    assert T.parse_technique("cparma 2 3") == ("cparma", 2.0, 3.0)
    assert T.parse_technique(["curv", "0.1", 5], "ctech") == ("curv", 0.1, 5.0)
    assert T.parse_technique(None) is None
    for bad in ("cparm 1", "cparma 1", "cspace 0", "curv 1", "bogus 1", "cparma a b"):
        with pytest.raises(ValueError):
            T.parse_technique(bad, "stech")


@pytest.mark.parametrize("name", sorted(TYPED_SURFACES))
@pytest.mark.parametrize("res", [(1, 1), (2, 1), (0, 0)])
def test_cparma_counts_every_type(name, res):
    doc = wfbridge.loads(f"stech cparma {res[0]} {res[1]}\n" + TYPED_SURFACES[name])
    (surf,) = doc.surfaces
    mesh = T.tessellate_surface(surf)
    assert mesh.structured
    du, dv = mesh.geometry.degrees
    nu = max(1, round(res[0] * du))
    nv = max(1, round(res[1] * dv))
    ub, vb = mesh.geometry.patches
    assert len(ub) > 2 and len(vb) > 2          # several patches in both directions
    for verts, tris in patch_counts(mesh):
        assert tris == 2 * nu * nv
        assert verts == (nu + 1) * (nv + 1)
    total_u = (len(ub) - 1) * nu
    total_v = (len(vb) - 1) * nv
    assert len(np.unique(mesh.uv, axis=0)) == (total_u + 1) * (total_v + 1)
    assert mesh.n_triangles == 2 * total_u * total_v


@pytest.mark.parametrize("name", ["cardinal-surface.obj", "bspline-surface.obj",
                                  "rational-bspline-surface.obj", "legacy-bezier-patch-30.obj"])
def test_cparma_counts_corpus(name):
    doc = spec(name)
    (surf,) = doc.surfaces
    mesh = T.tessellate_surface(surf, stech=None if name.startswith("cardinal") else "cparma 2 1")
    res = surf.state.stech[1:] if name.startswith("cardinal") else (2, 1)
    du, dv = mesh.geometry.degrees
    nu, nv = max(1, round(res[0] * du)), max(1, round(res[1] * dv))
    for verts, tris in patch_counts(mesh):
        assert (verts, tris) == ((nu + 1) * (nv + 1), 2 * nu * nv)


def test_cparma_triangles_counter_clockwise_and_normals_front():
    mesh = T.tessellate_surface(spec("cardinal-surface.obj").surfaces[0])
    t = mesh.uv[mesh.triangles]
    area = ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
            - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))
    assert np.all(area > 0)
    p = mesh.points[mesh.triangles]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    vn = mesh.normals[mesh.triangles].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", fn, vn) > 0)


@pytest.mark.parametrize("name,maxlength", [("bspline-surface.obj", 1.5),
                                            ("trimmed-nurbs.obj", 0.15),
                                            ("two-trim-regions.obj", 0.05)])
def test_cspace_no_edge_longer_than_maxlength(name, maxlength):
    mesh = T.tessellate_surface(spec(name).surfaces[0], stech=f"cspace {maxlength}")
    e = np.array(sorted(edge_set(mesh.triangles)))
    lengths = np.linalg.norm(mesh.points[e[:, 0]] - mesh.points[e[:, 1]], axis=1)
    assert lengths.max() <= maxlength * (1 + 1e-9)
    assert lengths.max() > 0.4 * maxlength       # not absurdly fine


@pytest.mark.parametrize("name,stech", [("surface-approximation.obj", None),
                                        ("bspline-surface.obj", "curv 0.05 15"),
                                        ("rational-bspline-surface.obj", "curv 0.002 20"),
                                        ("trimmed-nurbs.obj", "curv 0.005 30")])
def test_curv_within_maxdist(name, stech):
    surf = spec(name).surfaces[0]
    mesh = T.tessellate_surface(surf, stech=stech)
    maxdist = mesh.technique[1]
    assert mesh.technique[0] == "curv"
    # exact surface points at random parameters inside the domain: closest point on the mesh
    rng = np.random.default_rng(3)
    tri = mesh.triangles
    k = rng.integers(0, len(tri), 300)
    w = rng.dirichlet([1, 1, 1], 300)
    uv = np.einsum("nk,nkd->nd", w, mesh.uv[tri[k]])
    exact = mesh.geometry.evaluate(uv[:, 0], uv[:, 1])
    d = closest_distance(exact, mesh.points, tri)
    assert d.max() <= maxdist
    # the stronger, same-parameter bound holds with a small margin
    assert param_deviation(mesh) <= 1.5 * maxdist


def test_curv_normals_angle():
    mesh = T.tessellate_surface(spec("bspline-surface.obj").surfaces[0], stech="curv 10 8")
    n = mesh.geometry.normals(mesh.uv[:, 0], mesh.uv[:, 1])
    e = np.array(sorted(edge_set(mesh.triangles)))
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[e[:, 0]], n[e[:, 1]]), -1, 1)))
    assert ang.max() <= 8 + 1e-6


def test_cparmb_edges_short_in_parameter_space():
    surf = spec("trimmed-nurbs.obj").surfaces[0]
    mesh = T.tessellate_surface(surf, stech="cparmb 4")
    ub, vb = mesh.geometry.patches
    du, dv = mesh.geometry.degrees
    h = np.array([np.diff(ub).min(), np.diff(vb).min()]) / (4 * max(du, dv))
    e = np.array(sorted(edge_set(mesh.triangles)))
    d = np.linalg.norm((mesh.uv[e[:, 0]] - mesh.uv[e[:, 1]]) / h, axis=1)
    assert d.max() <= 1 + 1e-9
    assert not mesh.structured


# --------------------------------------------------------------------------- trimming


def test_trimmed_area_and_region():
    surf = spec("trimmed-nurbs.obj").surfaces[0]
    mesh = T.tessellate_surface(surf)
    assert mesh.area() == pytest.approx(2.0608, rel=0.01)
    # independent loop: the trim curve sampled finely
    doc = surf.doc
    c2 = doc.curves2d[0].geometry()
    loop = c2.evaluate(np.linspace(0, 2, 4001))[:, :2]
    cen = mesh.uv[mesh.triangles].mean(axis=1)
    inside = in_polygon(cen, loop)
    assert inside.mean() > 0.999
    # a centroid "outside" the fine loop can only be within the chord sagitta of it
    bad = cen[~inside]
    if len(bad):
        d = min_scaled_distance(bad, np.ones_like(bad), loop[:-1], loop[1:])
        assert d.max() < 5e-3


def test_two_trim_regions_with_holes():
    surf = spec("two-trim-regions.obj").surfaces[0]
    for stech in (None, "cparma 3 3", "cspace 0.1", "cparmb 2"):
        mesh = T.tessellate_surface(surf, stech=stech)
        assert mesh.area() == pytest.approx(0.24, rel=0.01)
        cen = mesh.uv[mesh.triangles].mean(axis=1)
        sq = lambda a, b: np.array([[a, a], [b, a], [b, b], [a, b]])  # noqa: E731
        outer = in_polygon(cen, sq(0.1, 0.9)) | in_polygon(cen, sq(1.1, 1.9))
        hole = in_polygon(cen, sq(0.3, 0.7)) | in_polygon(cen, sq(1.3, 1.7))
        assert outer.all() and not hole.any()


def test_special_points_are_vertices():
    doc = spec("trim-special-points.obj")
    surf = doc.surfaces[0]
    mesh = T.tessellate_surface(surf)
    sp_uv = doc.vp[surf.special_points, :2]
    assert np.all(vertex_index(mesh, sp_uv) >= 0)
    # special points of the trim curve (1D parameters on curv2 1)
    c2 = doc.curves2d[0]
    t = doc.vp[c2.special_points, 0]
    uv = c2.geometry().evaluate(t)[:, :2]
    assert np.all(vertex_index(mesh, uv) >= 0)
    # the space curve's special point is a vertex of its polyline
    (curve,) = doc.curves
    params, _ = T.tessellate_curve(curve)
    assert np.min(np.abs(params - doc.vp[curve.special_points[0], 0])) < 1e-12


def test_special_curve_segments_are_edges():
    doc = spec("trim-special-curve.obj")
    mesh = T.tessellate_surface(doc.surfaces[0])
    (scrv,) = [b for b, k in zip(mesh.boundary, mesh.boundary_kinds, strict=True) if k == "scrv"]
    assert len(scrv) > 3
    idx = vertex_index(mesh, scrv)
    assert np.all(idx >= 0)
    edges = edge_set(mesh.triangles)
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        assert tuple(sorted((int(a), int(b)))) in edges
    # scrv points lie on the exact special curve
    c = doc.curves2d[1].geometry()
    fine = c.evaluate(np.linspace(4.2, 9.7, 2001))[:, :2]
    d = np.min(np.linalg.norm(scrv[:, None, :] - fine[None, :, :], axis=2), axis=1)
    assert d.max() < 1e-2


def test_trim_uses_surface_ctech_not_curv2_ctech():
    text = (SPEC / "trimmed-nurbs.obj").read_text()
    # a ctech before the curv2 does not apply to the trim; one before the surf does
    a = wfbridge.loads("ctech cparm 8\n" + text.replace("# surface", "ctech cparm 1\n# surface"))
    b = wfbridge.loads(text.replace("# surface", "ctech cparm 1\n# surface"))
    ma = T.tessellate_surface(a.surfaces[0], stech="cparma 1 1")
    mb = T.tessellate_surface(b.surfaces[0], stech="cparma 1 1")
    assert ma.n_vertices == mb.n_vertices
    (loop,) = [p for p, k in zip(ma.boundary, ma.boundary_kinds, strict=True) if k == "trim"]
    assert len(loop) == 2 * 3 * 1        # 2 segments x res 1 x degree 3


# --------------------------------------------------------------------------- attributes


def test_texture_and_normals_from_refs():
    mesh = T.tessellate_surface(spec("rational-bspline-surface.obj").surfaces[0])
    # the vt grid (i/2, j/2) reproduces (u, v) with the non-rational basis
    assert np.allclose(mesh.texcoords[:, :2], mesh.uv, atol=1e-12)
    plain = T.tessellate_surface(spec("bspline-surface.obj").surfaces[0], stech="cparma 1 1")
    assert np.allclose(plain.texcoords[:, :2], plain.uv)
    assert np.allclose(plain.normals, plain.geometry.normals(plain.uv[:, 0], plain.uv[:, 1]))
    text = (SPEC / "legacy-bezier-patch-30.obj").read_text()
    refs = " ".join(f"{k}//1" for k in (13, 14, 15, 16, 9, 10, 11, 12, 5, 6, 7, 8, 1, 2, 3, 4))
    text = text.replace("cstype bezier", "vn 0 0.6 0.8\ncstype bezier")
    text = text.replace("surf 0.000000 1.000000 0.000000 1.000000 13 14 \\\n"
                        "15 16 9 10 11 12 5 6 7 8 1 2 3 4", f"surf 0 1 0 1 {refs}")
    withn = T.tessellate_surface(wfbridge.loads(text).surfaces[0], stech="cparma 1 1")
    assert np.allclose(withn.normals, [0, 0.6, 0.8])


def test_document_output_keeps_state_and_polygons():
    doc = spec("cube-materials.obj")
    out = T.tessellate(doc)
    assert len(out.faces) == 6 and set(out.faces.sizes) == {4}
    text = wfbridge.dumps(out)
    assert text.count("usemtl") == 6 and "mtllib master.mtl" in text
    tri = T.tessellate(doc, triangulate=True)
    assert len(tri.faces) == 12 and set(tri.faces.sizes) == {3}
    area = 0.0
    for f in tri.faces:
        p = tri.v[f[:, 0], :3]
        area += 0.5 * np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
    assert area == pytest.approx(24.0)


def test_nonconvex_polygon_triangulated():
    doc = wfbridge.loads("v 0 0 0\nv 4 0 0\nv 4 4 0\nv 2 1 0\nv 0 4 0\nf 1 2 3 4 5\n")
    out = T.tessellate(doc, triangulate=True)
    assert len(out.faces) == 3
    area = 0.0
    for f in out.faces:
        p = out.v[f[:, 0], :3]
        cr = np.cross(p[1] - p[0], p[2] - p[0])
        assert cr[2] > 0                      # orientation kept
        area += 0.5 * cr[2]
    assert area == pytest.approx(16 - 0.5 * 4 * 3)


def test_surface_document_round_trip(tmp_path):
    src = SPEC / "trim-special-points.obj"
    out = tmp_path / "out.obj"
    res = T.tessellate_file(src, out)
    assert res.ok and res.surfaces == 1 and res.curves == 1
    assert "1 surface(s)" in str(res)
    back = wfbridge.read(out)
    assert len(back.faces) == res.faces
    again = T.tessellate_file(wfbridge.read(src), tmp_path / "out.ply")   # a Document works too
    assert again.triangles == res.triangles
    assert len(back.faces) > 100 and len(back.lines) == 1
    assert len(back.vt) and len(back.vn)
    assert not back.surfaces


def test_curve_techniques():
    (curve,) = spec("curve-approximation.obj").curves
    t, p = T.tessellate_curve(curve)                    # ctech cparm 1, 4 bezier segments
    assert len(t) == 4 * 3 + 1
    t, p = T.tessellate_curve(curve, ctech="cparm 0")
    assert len(t) == 5
    t, p = T.tessellate_curve(curve, ctech="cspace 0.2")
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).max() <= 0.2
    t, p = T.tessellate_curve(curve, ctech="curv 0.01 180")
    g = curve.geometry()
    fine = np.linspace(t[0], t[-1], 5001)
    seg = np.clip(np.searchsorted(t, fine) - 1, 0, len(t) - 2)
    q = g.evaluate(fine)
    assert point_segment_distance(q, p[seg], p[seg + 1]).max() <= 0.01


def test_failing_surface_is_reported_not_fatal():
    text = (SPEC / "trimmed-nurbs.obj").read_text() + (SPEC / "cube.obj").read_text()
    doc = wfbridge.loads(text)
    rep = wfbridge.Report()
    out = T.tessellate(doc, ctech="cparm 0", report=rep)  # the trim collapses to 2 points
    assert rep.has(wfbridge.Code.MESH_TRIM_FAILED)
    assert len(out.faces) == 6                            # the cube still comes through


# --------------------------------------------------------------------------- seams


def outer_boundary_only(out: wfbridge.Document, ytol: float) -> tuple[int, int]:
    tri = out.faces.corners[:, 0].reshape(-1, 3)
    be = boundary_edges(tri)
    v = out.v[:, :3]
    mid = 0.5 * (v[be[:, 0]] + v[be[:, 1]])
    lo, hi = v.min(axis=0), v.max(axis=0)
    on = ((np.abs(mid[:, 0] - lo[0]) < 1e-9) | (np.abs(mid[:, 0] - hi[0]) < 1e-9)
          | (np.abs(mid[:, 1] - lo[1]) < ytol) | (np.abs(mid[:, 1] - hi[1]) < ytol))
    return len(be), int((~on).sum())


@pytest.mark.parametrize("second", [None, "stech cparma 3 3", "stech cspace 1.1"])
def test_merge_group_without_cracks(second):
    text = (SPEC / "merge-group.obj").read_text()
    if second:
        parts = text.split("surf ")
        text = parts[0] + "surf " + parts[1] + f"{second}\nsurf " + parts[2]
    doc = wfbridge.loads(text)
    tess = T.tessellate_document(doc, default_stech="cparma 2 2")
    n_be, stray = outer_boundary_only(tess.document, 0.03)
    assert n_be > 0 and stray == 0
    # the two surfaces share their seam vertices
    vm = tess.vertex_map
    assert len(set(vm[0].tolist()) & set(vm[1].tolist())) >= 5
    # without merging the seam is open
    raw = T.tessellate_document(doc, default_stech="cparma 2 2", merge=False)
    assert outer_boundary_only(raw.document, 0.03)[1] > 0


@pytest.mark.parametrize("stech", [None, "cparma 3 5", "curv 0.0001 1", "cspace 0.13"])
def test_connectivity_without_cracks(stech):
    doc = spec("connectivity.obj")
    tess = T.tessellate_document(doc, stech=stech)
    out = tess.document
    n_be, stray = outer_boundary_only(out, 1e-9)
    assert stray == 0
    seam = np.abs(out.v[:, 0] - 1.0) < 1e-12
    shared = set(tess.vertex_map[0].tolist()) & set(tess.vertex_map[1].tolist())
    assert shared == set(np.nonzero(seam)[0].tolist())


def test_connectivity_different_techniques_per_surface():
    text = (SPEC / "connectivity.obj").read_text()
    text = text.replace("v 1 0 0\nv 2 0 0", "stech cparma 2 2\nv 1 0 0\nv 2 0 0")
    doc = wfbridge.loads("stech cparma 5 5\n" + text)
    out = T.tessellate(doc)
    assert outer_boundary_only(out, 1e-9)[1] == 0


def test_options_object_and_keywords():
    doc = spec("bspline-surface.obj")
    opts = T.TessellateOptions(stech="cparma 1 1")
    assert opts.stech == ("cparma", 1.0, 1.0)
    a = T.tessellate_document(doc, opts)
    b = T.tessellate_document(doc, stech="cparma 1 1")
    assert wfbridge.dumps(a.document) == wfbridge.dumps(b.document)
    c = T.tessellate_document(doc, opts, merge=False)       # keywords override the object
    assert wfbridge.dumps(c.document) == wfbridge.dumps(a.document)
    with pytest.raises(TypeError):
        T.tessellate(doc, stech_override="cparma 1 1")
    with pytest.raises(ValueError):
        T.TessellateOptions(stech="bogus 1")


def test_left_out_surface_is_located_at_its_element():
    text = (SPEC / "trimmed-nurbs.obj").read_text() + (SPEC / "cube.obj").read_text()
    rep = wfbridge.Report()
    T.tessellate(wfbridge.loads(text), ctech="cparm 0", report=rep)
    (err,) = rep.errors
    assert err.code == wfbridge.Code.MESH_TRIM_FAILED
    assert err.location.element == "surf 1" and err.location.line > 0
    assert "<string>:" not in err.message                 # the location is not in the text


def test_tolerances_and_limits_reach_the_tessellator():
    import dataclasses

    from wfbridge.limits import DEFAULT_LIMITS
    from wfbridge.tolerance import DEFAULT

    assert T.MAX_SURFACE_POINTS == DEFAULT_LIMITS.max_surface_points
    assert T.DEFAULT_RELATIVE_DISTANCE == DEFAULT.default_chord
    surf = spec("rational-bspline-surface.obj").surfaces[0]    # no stech: the default
    coarse = T.tessellate_surface(surf, tol=dataclasses.replace(DEFAULT, default_chord=1e-1))
    fine = T.tessellate_surface(surf)
    assert coarse.n_triangles < fine.n_triangles
    rep = wfbridge.Report()
    small = dataclasses.replace(DEFAULT_LIMITS, max_tech_grid_lines=8)
    T.tessellate_surface(surf, stech="cparma 50 50", limits=small, report=rep)
    assert rep.has(wfbridge.Code.MESH_TESSELLATION_FAILED)   # capped, with a warning


def test_command_line_raises_and_lowers_the_document_budgets(tmp_path, capsys):
    from wfbridge.cli import main

    src, out = SPEC / "trimmed-nurbs.obj", tmp_path / "t.obj"
    assert main(["tessellate", str(src), str(out), "--max-points", "10"]) == 1
    assert "MESH_BUDGET_EXCEEDED(610)" in capsys.readouterr().err and not out.exists()
    assert main(["tessellate", str(src), str(out), "--max-points", "1000000",
                 "--max-seconds", "600"]) == 0
    assert out.read_text().count("\nf ") > 100
    assert main(["tessellate", str(src), str(out), "--max-seconds", "-1"]) == 2


def test_a_closed_curve_is_a_closed_polyline(tmp_path):
    """issue 22: the l of a closed curve ends at its start vertex (no repeated vertex);
    an open curve keeps its two ends."""
    import wfbridge

    src = tmp_path / "closed.obj"
    src.write_text("v 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nv 1 0 0\n"
                   "cstype bspline\ndeg 1\ncurv 0 4 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n"
                   "v 0 0 0\nv 1 0 0\nv 1 1 0\n"
                   "cstype bspline\ndeg 1\ncurv 0 2 6 7 8\nparm u 0 0 1 2 2\nend\n")
    T.tessellate_file(str(src), tmp_path / "out.obj")
    out = wfbridge.read(tmp_path / "out.obj")
    closed, open_ = (out.lines.element(k)[:, 0] for k in range(len(out.lines)))
    assert closed[0] == closed[-1] and len(set(closed.tolist())) == len(closed) - 1
    assert len(set(closed.tolist())) == 4
    assert open_[0] != open_[-1]
    assert len(out.v) == 7  # 4 for the closed curve, 3 for the open one
