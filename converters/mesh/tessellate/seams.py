"""Seams between surfaces: ``con`` seam points forced into both boundaries, and welding
of the meshes of surfaces joined by ``con`` or in one merging group."""

from __future__ import annotations

import math

import numpy as np

from wfbridge.diagnostics import Code, MissingExtraError, Report, WfbridgeError
from wfbridge.geometry import UnionFind
from wfbridge.model import Curve2D
from wfbridge.tolerance import DEFAULT, Tolerance

from .boundary import curve_sp_params, surface_curve_funcs
from .cdt import cdt
from .options import TessellateOptions
from .results import SurfaceMesh
from .sampling import element_location, sample
from .techniques import bbox_diagonal, cap_surface_techniques, surface_techniques


def _con_params(doc, con, side: int, surf, geom, kc, options: TessellateOptions
                ) -> np.ndarray | None:
    """The seam parameters of one side (1 or 2) of a ``con``, as that surface samples its
    curve (in the parameters of side 1); None when its technique is not valid."""
    try:
        stech, ct, _ = surface_techniques(surf, geom, options.stech, options.ctech,
                                          options.default_stech, options.default_ctech,
                                          options.tol)
    except ValueError:
        return None                 # the surface itself reports its invalid technique
    stech, ct = cap_surface_techniques(stech, ct, geom, None, None, True, options.limits)
    funcs = surface_curve_funcs(geom, kc)
    q0, q1 = (con.q0_1, con.q1_1) if side == 1 else (con.q0_2, con.q1_2)
    own = doc.shared(Curve2D)[con.curve1 if side == 1 else con.curve2]
    t, _ = sample(kc.direction.segment_breaks((q0, q1)), kc.degree, ct,
                  funcs,
                  extra=curve_sp_params(doc, own),
                  length=stech[1] if stech[0] == "cspace" else None,
                  tol=options.tol, limits=options.limits)
    if side == 1:
        return t
    return con.q0_1 + (t - con.q0_2) * (con.q1_1 - con.q0_1) / (con.q1_2 - con.q0_2)


def con_forced(doc, surfaces, options: TessellateOptions, report: Report | None
               ) -> dict[int, list]:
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
        p1 = _con_params(doc, con, 1, s1, g1, k1, options)
        p2 = None if p1 is None else _con_params(doc, con, 2, s2, g2, k2, options)
        if p1 is None or p2 is None:
            if report is not None:
                report.warning(Code.MESH_TESSELLATION_FAILED,
                               "con ignored: invalid technique", con.location)
            continue
        t = np.unique(np.concatenate([p1, p2]))
        span = abs(con.q1_1 - con.q0_1)
        t = t[np.concatenate([[True], np.diff(t) > options.tol.con_merge * span])]
        uv1 = k1.evaluate(t)[:, :2]
        to2 = con.q0_2 + (t - con.q0_1) * (con.q1_2 - con.q0_2) / (con.q1_1 - con.q0_1)
        uv2 = k2.evaluate(to2)[:, :2]
        # each side has its own tag (a con of a surface with itself puts both sides in one
        # mesh, whose tags are one vertex each); merge_seams welds the two sides' vertices
        for k in range(len(t)):
            forced.setdefault(con.surf1, []).append((uv1[k], ("con", ci, k, 1)))
            forced.setdefault(con.surf2, []).append((uv2[k], ("con", ci, k, 2)))
    return forced


def boundary_edges(tris: np.ndarray) -> np.ndarray:
    """Directed boundary edges (edges used by one triangle), in triangle orientation."""
    if len(tris) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    s = np.sort(e, axis=1)
    _, inv, cnt = np.unique(s, axis=0, return_inverse=True, return_counts=True)
    return e[cnt[inv.ravel()] == 1]


def _split_triangle(all_uv: np.ndarray, poly: list[int], tol: Tolerance) -> list:
    """Triangles (vertex indices) of a triangle whose edges got new vertices ``poly``."""
    pts = all_uv[poly]
    k = len(poly)
    try:
        vv, tt, _ = cdt(pts, np.stack([np.arange(k), np.roll(np.arange(k), -1)], 1), tol=tol)
    except MissingExtraError:
        raise
    except Exception:
        tt = np.zeros((0, 3), dtype=np.int64)
        vv = pts
    if len(vv) != k or len(tt) != k - 2:
        # fall back: a fan from the first corner (may be degenerate)
        tt = np.stack([np.zeros(k - 2, dtype=np.int64), np.arange(1, k - 1),
                       np.arange(2, k)], 1)
    return np.asarray(poly)[tt].tolist()


def split_edges(mesh: SurfaceMesh, splits: dict, tol: Tolerance = DEFAULT) -> dict:
    """Split boundary edges of a mesh: splits {(a, b): [(s, key), ...]} (a->b directed as in
    its triangle, s in (0, 1)). Returns {key: new vertex index}."""
    if not splits:
        return {}
    geom = mesh.geometry
    n0 = len(mesh.uv)
    new_uv: list[np.ndarray] = []
    made: dict = {}
    chains: dict = {}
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
    out: list = []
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
        poly: list[int] = []
        for p, q in ((x, y), (y, z), (z, x)):
            poly += [p, *chains.get((p, q), [])]
        out += _split_triangle(all_uv, poly, tol)
    u, v = new_uv_a[:, 0], new_uv_a[:, 1]
    mesh.uv = all_uv
    mesh.points = np.concatenate([mesh.points, geom.evaluate(u, v)])
    mesh.texcoords = np.concatenate([mesh.texcoords, geom.texture(u, v)])
    mesh.normals = np.concatenate([mesh.normals, geom.vertex_normals(u, v)])
    mesh.triangles = np.concatenate([tri[keep], np.asarray(out, dtype=np.int64).reshape(-1, 3)])
    return made


def stitch(ma: SurfaceMesh, mb: SurfaceMesh, dist: float, pairs: list, paired_a: set,
           paired_b: set, tol: Tolerance = DEFAULT) -> None:
    """Make every boundary vertex of ``ma`` within ``dist`` of ``mb``'s boundary a vertex of
    ``mb`` (splitting its edges) and record the pairs (index in ma, index in mb)."""
    ea = boundary_edges(ma.triangles)
    eb = boundary_edges(mb.triangles)
    if len(ea) == 0 or len(eb) == 0:
        return
    va = np.unique(ea)
    va = np.array([i for i in va if i not in paired_a], dtype=np.int64)
    if len(va) == 0:
        return
    lo_b = mb.points.min(axis=0) - dist
    hi_b = mb.points.max(axis=0) + dist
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
        if d[j] > dist:
            continue
        L = math.sqrt(L2[j])
        snap = max(tol.stitch_snap * L, tol.snap_floor)
        if s[j] * L <= snap or (1 - s[j]) * L <= snap:
            vb = int(eb[j, 0] if s[j] * L <= snap else eb[j, 1])
            if vb in paired_b:
                continue
            pairs.append((int(i), vb))
            paired_a.add(int(i))
            paired_b.add(vb)
        else:
            splits.setdefault((int(eb[j, 0]), int(eb[j, 1])), []).append((float(s[j]), int(i)))
    made = split_edges(mb, splits, tol)
    for i, vb in made.items():
        pairs.append((i, vb))
        paired_a.add(i)
        paired_b.add(vb)


def _stitch_jobs(doc, surfaces, meshes: list, tol: Tolerance) -> list[tuple[int, int, float]]:
    """(surface a, surface b, distance) for every pair in one merging group (its
    resolution) and every pair joined by ``con`` (``tol.seam`` x their size)."""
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
        # only pairs whose bounding boxes come within the resolution can share a seam
        box = np.array([np.concatenate([meshes[m].points.min(axis=0) - res,
                                        meshes[m].points.max(axis=0) + res])
                        for m in members]).reshape(-1, 6)
        for x in range(len(members)):
            near = np.all((box[x + 1:, :3] <= box[x, 3:]) & (box[x + 1:, 3:] >= box[x, :3]),
                          axis=1)
            jobs += [(members[x], members[x + 1 + int(y)], res) for y in np.nonzero(near)[0]]
    for a, b in sorted(con_pairs):
        diag = max(bbox_diagonal(meshes[a].points), bbox_diagonal(meshes[b].points))
        jobs.append((a, b, tol.seam * diag))
    return jobs


def merge_seams(doc, surfaces, meshes: list[SurfaceMesh | None], tol: Tolerance = DEFAULT,
                budget=None, report=None) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Stitch the meshes along their seams (splitting boundary edges where needed). With a
    :class:`~.budget.Budget`, its deadline is checked between pairs: when it is spent the
    remaining seams are left open, with a MESH_BUDGET_EXCEEDED warning in ``report``.

    Returns:
        (vertex offsets of the meshes in one global numbering (len + 1), the pairs of
        global vertex indices to weld: stitched vertices and shared ``con`` tags).
    """
    local_pairs = []
    jobs = _stitch_jobs(doc, surfaces, meshes, tol)
    # the seams get half the time left: welding, emitting and writing come after them
    until = budget.part(0.5) if budget is not None else None
    for k, (a, b, dist) in enumerate(jobs):
        if budget is not None and budget.out_of_time(until):
            if report is not None:
                report.warning(Code.MESH_BUDGET_EXCEEDED,
                               f"{len(jobs) - k} of {len(jobs)} seam(s) left open: the "
                               f"seams used their half of the time left of "
                               f"Limits.max_document_seconds = "
                               f"{budget.limits.max_document_seconds:g} s",
                               element_location(surfaces[a], a + 1))
            break
        ma, mb = meshes[a], meshes[b]
        if a == b or dist <= 0 or ma is None or mb is None:
            continue
        pa: set = set()
        pb: set = set()
        pr: list = []
        stitch(ma, mb, dist, pr, pa, pb, tol)
        local_pairs += [(a, i, b, j) for i, j in pr]
        pr2: list = []
        stitch(mb, ma, dist, pr2, pb, pa, tol)
        local_pairs += [(b, i, a, j) for i, j in pr2]
    offsets = vertex_offsets(meshes)
    pair_list = [(int(offsets[a] + i), int(offsets[b] + j)) for a, i, b, j in local_pairs]
    tagged: dict = {}
    for si, m in enumerate(meshes):
        if m is None:
            continue
        for tag, vi in m.tags.items():
            # ("con", ci, k, side): both sides of one seam point are welded
            key = tag[:3] if isinstance(tag, tuple) and tag[:1] == ("con",) else tag
            tagged.setdefault(key, []).append(int(offsets[si] + vi))
    for ids in tagged.values():
        pair_list += [(ids[0], x) for x in ids[1:]]
    return offsets, pair_list


def vertex_offsets(meshes: list[SurfaceMesh | None]) -> np.ndarray:
    """Where each mesh's vertices start in one global numbering (len(meshes) + 1)."""
    return np.cumsum([0] + [0 if m is None else m.n_vertices for m in meshes])


def weld(meshes: list[SurfaceMesh | None], pairs: list[tuple[int, int]]
         ) -> tuple[np.ndarray, np.ndarray]:
    """(representative of each global vertex, welded positions: the mean of each set)."""
    total = int(vertex_offsets(meshes)[-1])
    uf = UnionFind(total)
    for a, b in pairs:
        uf.union(a, b)
    rep = uf.roots() if total else np.zeros(0, dtype=np.int64)
    if not total:
        return rep, np.zeros((0, 3))
    allpts = np.concatenate([m.points for m in meshes if m is not None])
    acc = np.zeros((total, 3))
    cnt = np.zeros(total)
    np.add.at(acc, rep, allpts)
    np.add.at(cnt, rep, 1)
    return rep, acc[rep] / cnt[rep, None]
