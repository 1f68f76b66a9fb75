"""Both cores for exports: ``parallel.build`` with 2 workers makes the model and the
report that the one-process build makes (faces, areas, parts, materials, diagnostics
at their lines, the .brep bytes), a dying worker costs only its surface (WORKER_FAILED
at the surf's line), and ``export -j``/``batch -j`` give the same files for 1 and 2
workers."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("OCP")

import wfbridge  # noqa: E402
from wfbridge.cli import main  # noqa: E402
from wfbridge.converters import batch as B  # noqa: E402
from wfbridge.converters.batch import executors  # noqa: E402
from wfbridge.converters.cadexport import parallel  # noqa: E402
from wfbridge.converters.cadexport.brep import build, count_shapes, explore, ocp  # noqa: E402
from wfbridge.diagnostics import Code  # noqa: E402
from wfbridge.limits import DEFAULT_LIMITS  # noqa: E402
from wfbridge.tolerance import DEFAULT  # noqa: E402

# every surface size counts: 2 surfaces are enough to share out, 3 per worker chunk
SMALL = replace(DEFAULT_LIMITS, parallel_min_surfaces=2, parallel_chunk_surfaces=3)


def patches(n: int, *, bad: tuple[int, ...] = (), con: tuple[int, int] | None = None,
            merge: tuple[int, int] | None = None) -> str:
    """``n`` trimmed bilinear Bezier patches side by side (a hole in every fifth), a
    ``g`` group every 4 and three materials; ``bad`` surfaces (0-based) trim with a
    loop that leaves the surface (an error of the reader and of the B-rep build at the
    trim line: no face), ``con`` joins two neighbours along their shared edge,
    ``merge`` puts surfaces a..b (inclusive) in one merging group."""
    out = ["vp 0 0", "vp 1 0", "vp 1 1", "vp 0 1",
           "vp 0.3 0.3", "vp 0.3 0.7", "vp 0.7 0.7", "vp 0.7 0.3",
           "vp 0.5 0.5", "vp 2 0.5", "vp 2 2",
           "cstype bezier", "deg 1", "curv2 1 2 3 4 1", "parm u 0 1 2 3 4", "end",
           "curv2 5 6 7 8 5", "parm u 0 1 2 3 4", "end",
           "curv2 9 10 11 9", "parm u 0 1 2 3", "end", "deg 1 1"]
    for k in range(n):
        if k % 4 == 0:
            out.append(f"g part{k // 4}")
        out.append(f"usemtl m{k % 3}")
        if merge is not None and k == merge[0]:
            out.append("mg 1 0.01")
        x = float(k)
        out += [f"v {x} 0 0", f"v {x + 1} 0 0", f"v {x} 1 0", f"v {x + 1} 1 0"]
        refs = " ".join(str(4 * k + q) for q in range(1, 5))
        out += [f"surf 0 1 0 1 {refs}", "parm u 0 1", "parm v 0 1",
                "trim 0 3 3" if k in bad else "trim 0 4 1"]
        if k % 5 == 4:
            out.append("hole 0 4 2")
        out.append("end")
        if merge is not None and k == merge[1]:
            out.append("mg off")
    if con is not None:
        a, b = con
        out.append(f"con {a + 1} 1 2 1 {b + 1} 4 3 1")
    return "\n".join(out) + "\n"


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def area(face) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    return props.Mass()


def brep_bytes(model, path: Path) -> bytes:
    from wfbridge.converters.cadexport.step import write_brep

    write_brep(model.compound(), str(path))
    return path.read_bytes()


def summary(model) -> dict:
    return {
        "faces": [(r.surface, r.region, r.location, r.part, r.material, r.special_curves,
                   r.special_points, round(area(r.face), 12)) for r in model.faces],
        "parts": [(p.label, p.object, p.groups, p.materials, len(p.shapes))
                  for p in model.parts],
        "report": ([str(d) for d in model.report.errors], [str(d) for d in model.report.fixes],
                   [str(d) for d in model.report.warnings]),
    }


def test_two_workers_make_the_one_process_model(tmp_path):
    path = write(tmp_path, "p.obj", patches(23, bad=(2, 14), con=(17, 18), merge=(8, 10)))
    doc = wfbridge.read_lenient(str(path))[0]
    one = build(doc, limits=SMALL)
    two = parallel.build(doc, workers=2, limits=SMALL)
    assert parallel.parallel_share(len(doc.surfaces), 2, SMALL) < len(doc.surfaces)
    s1, s2 = summary(one), summary(two)
    assert s1 == s2
    assert brep_bytes(one, tmp_path / "1.brep") == brep_bytes(two, tmp_path / "2.brep")
    # an independent look at what was built: a hole in every fifth, the bad ones missing
    built = {r.surface for r in two.faces}
    assert built == set(range(23)) - {2, 14}
    for r in two.faces:
        expected = 1.0 - (0.16 if r.surface % 5 == 4 else 0.0)
        assert abs(area(r.face) - expected) < 1e-9
    # a surface that failed in the worker is reported at its trim line, as in-process
    failed = [d for d in two.report.errors if d.code == Code.BREP_TRIM_FAILED]
    trims = [k + 3 for k, line in enumerate(path.read_text().splitlines(), 1)
             if line.startswith("surf ")]  # surf, parm, parm, trim
    assert sorted(d.location.line for d in failed) == [trims[2], trims[14]]
    assert all(d.location.path == str(path) for d in failed)
    assert len(two.parts) == 6
    # the con (surfaces 18, 19) and the merging group (9..11) were sewn into shells
    assert sum(count_shapes(s, ocp().TopAbs_SHELL) for p in two.parts for s in p.shapes) == 2


def test_con_surfaces_inside_a_worker_share_keep_their_place(tmp_path):
    # surfaces 14 and 15 are built here, in the middle of a chunk of the worker share
    path = write(tmp_path, "c.obj", patches(24, con=(14, 15), bad=(13, 16)))
    doc = wfbridge.read_lenient(str(path))[0]
    limits = replace(SMALL, parallel_chunk_surfaces=8)
    one, two = build(doc, limits=limits), parallel.build(doc, workers=2, limits=limits)
    assert summary(one) == summary(two)
    assert [r.surface for r in two.faces] == sorted(r.surface for r in two.faces)
    assert brep_bytes(one, tmp_path / "1.brep") == brep_bytes(two, tmp_path / "2.brep")


def test_three_workers_and_odd_chunks(tmp_path):
    path = write(tmp_path, "p.obj", patches(17, bad=(16,)))
    doc = wfbridge.read_lenient(str(path))[0]
    limits = replace(SMALL, parallel_chunk_surfaces=2, parallel_own_share=0.5)
    assert summary(build(doc, limits=limits)) == summary(
        parallel.build(doc, workers=3, limits=limits))


def test_below_the_threshold_is_the_one_process_build(tmp_path):
    doc = wfbridge.read_lenient(str(write(tmp_path, "p.obj", patches(5))))[0]
    assert parallel.parallel_share(5, 2) == 5  # default limits: too few surfaces
    assert summary(parallel.build(doc, workers=2)) == summary(build(doc))


@pytest.mark.skipif("fork" not in __import__("multiprocessing").get_all_start_methods(),
                    reason="the crash is injected into forked workers")
def test_a_dying_worker_costs_its_surface_only(tmp_path, monkeypatch):
    path = write(tmp_path, "p.obj", patches(12))
    doc = wfbridge.read_lenient(str(path))[0]
    parent = os.getpid()
    real = parallel.surface_faces

    def crashing(ctx, index, el):
        if index == 9 and os.getpid() != parent:
            os._exit(3)  # a crash in native code, as the parent sees it
        return real(ctx, index, el)

    monkeypatch.setattr(parallel, "surface_faces", crashing)
    model = parallel.build(doc, workers=2, limits=SMALL)
    assert {r.surface for r in model.faces} == set(range(12)) - {9}
    (err,) = model.report.errors
    assert err.code == Code.WORKER_FAILED
    assert err.location.path == str(path) and err.location.line == doc.surfaces[9].location.line
    assert "surf 10" in err.message


def step_faces(path: Path) -> tuple[int, float, list[str]]:
    from OCP.STEPControl import STEPControl_Reader

    r = STEPControl_Reader()
    assert r.ReadFile(str(path)) == 1
    r.TransferRoots()
    shape = r.OneShape()
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    n, total = 0, 0.0
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        n += 1
        total += area(ex.Current())
        ex.Next()
    text = path.read_text(errors="replace")
    names = sorted(line.split("'")[1] for line in text.splitlines() if "PRODUCT('" in line)
    return n, round(total, 9), names


def test_export_command_workers_give_the_same_file(tmp_path, capsys):
    n = DEFAULT_LIMITS.parallel_min_surfaces + 10
    src = write(tmp_path, "many.obj", patches(n, bad=(n - 3,)))
    codes = []
    for w in (1, 2):
        codes.append(main(["export", str(src), str(tmp_path / f"o{w}.brep"), "-j", str(w)]))
        codes.append(main(["export", str(src), str(tmp_path / f"o{w}.step"),
                           "--workers", str(w)]))
    err = capsys.readouterr().err
    assert codes == [1, 1, 1, 1]  # the bad surface is an error of the file, both ways
    assert (tmp_path / "o1.brep").read_bytes() == (tmp_path / "o2.brep").read_bytes()
    f1, f2 = step_faces(tmp_path / "o1.step"), step_faces(tmp_path / "o2.step")
    assert f1 == f2 and f1[0] == n - 1
    line = wfbridge.read_lenient(str(src))[0].surfaces[n - 3].location.line
    # each run names the file and the trim line (a worker built that surface with -j 2)
    assert err.count(f"many.obj:{line + 3}:1: error BREP_TRIM_FAILED(502)") == 4


def test_export_workers_option_is_checked(capsys):
    assert main(["export", "a.obj", "b.step", "-j", "0"]) == 2
    assert "-j/--workers: '0' must be at least 1" in capsys.readouterr().err


def test_batch_export_one_and_two_workers(tmp_path):
    srcs = tmp_path / "in"
    srcs.mkdir()
    for k in range(3):
        write(srcs, f"f{k}.obj", patches(6 + k, bad=(1,) if k == 1 else ()))
    results = {}
    for w in (1, 2):
        res = B.run_batch("export", [str(srcs)], tmp_path / f"out{w}", jobs=w)
        assert res.workers == w
        results[w] = res
        # the file with a bad trim fails (an error), wherever it ran
        assert [o["status"] for o in res.outcomes] == ["ok", "failed", "ok"]
    for k in (0, 2):
        assert (step_faces(tmp_path / "out1" / f"f{k}.step")
                == step_faces(tmp_path / "out2" / f"f{k}.step"))
    d1 = [o["diagnostics"] for o in results[1].outcomes]
    d2 = [o["diagnostics"] for o in results[2].outcomes]
    assert d1 == d2 and all(d["path"].endswith("f1.obj") for d in d1[1])
    trim = [k + 3 for k, line in enumerate((srcs / "f1.obj").read_text().splitlines(), 1)
            if line.startswith("surf ")][1]
    assert {(d["line"], d["name"]) for d in d1[1]} == {(trim, "LOOP_OUTSIDE_RANGE"),
                                                       (trim, "BREP_TRIM_FAILED")}


def test_batch_default_pool_size(monkeypatch):
    monkeypatch.setattr(executors, "usable_cores", lambda: 2)
    opts: dict = {}
    assert executors.pool_size(None, 5, True, opts) == 2 and "workers" not in opts
    assert executors.pool_size(None, 1, True, opts) == 1 and opts["workers"] == 2
    opts = {}
    assert executors.pool_size(None, 1, False, opts) == 1 and "workers" not in opts
    assert executors.pool_size(3, 1, True, opts) == 3 and "workers" not in opts
    opts = {"workers": 1}
    assert executors.pool_size(None, 1, True, opts) == 1 and opts["workers"] == 1


# --------------------------------------------------------------------------- polygons


def objects(n: int, side: int = 3) -> str:
    """``n`` objects: a wavy grid of quads (non-planar ones are triangulated, with a
    warning), a face of no area (a warning), a closed cube (a solid) in every third,
    two groups and materials within each object; a polyline and points at the end."""
    out, nv = [], 0
    for o in range(n):
        out.append(f"o obj{o}")
        g = [k / side for k in range(side + 1)]
        for j in range(side + 1):
            for i in range(side + 1):
                z = 0.05 * ((i * j + o) % 3) if o % 2 else 0.0
                out.append(f"v {g[i] + 2 * o} {g[j]} {z}")
        for j in range(side):
            if j == side // 2:
                out += [f"g top{o} shared", f"usemtl m{(o + 1) % 3}"]
            elif j == 0:
                out += [f"g bottom{o}", f"usemtl m{o % 3}"]
            for i in range(side):
                a = nv + j * (side + 1) + i + 1
                out.append(f"f {a} {a + 1} {a + side + 2} {a + side + 1}")
        out.append(f"f {nv + 1} {nv + 2} {nv + 1}")  # no area
        nv += (side + 1) ** 2
        if o % 3 == 0:
            out.append("g cube")
            for x, y, z in [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1),
                            (0, 0, 2), (1, 0, 2), (1, 1, 2), (0, 1, 2)]:
                out.append(f"v {x + 2 * o} {y} {z}")
            c = nv + 1
            for q in [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6),
                      (3, 0, 4, 7)]:
                out.append("f " + " ".join(str(c + k) for k in q))
            nv += 8
    out += ["o wires", "l 1 2 3", "p 4 5"]
    return "\n".join(out) + "\n"


def polygon_summary(model) -> dict:
    def faces_of(shape):
        return [round(area(f), 9) for f in explore(shape, ocp().TopAbs_FACE)]

    return {
        "parts": [(p.label, p.object, p.groups, p.materials,
                   [(s.ShapeType(), faces_of(s)) for s in p.shapes],
                   [(round(area(f), 9), m) for f, m in p.face_materials],
                   [(round(area(f), 9), g) for f, g in p.face_names]) for p in model.parts],
        "report": ([str(d) for d in model.report.errors], [str(d) for d in model.report.fixes],
                   [str(d) for d in model.report.warnings]),
    }


POLY = replace(DEFAULT_LIMITS, parallel_min_polygons=2)


def test_polygon_objects_in_workers_make_the_one_process_model(tmp_path):
    path = write(tmp_path, "objs.obj", objects(7))
    doc = wfbridge.read_lenient(str(path))[0]
    bins = parallel.polygon_objects(doc, 2, POLY)
    assert len(bins) == 2 and sorted(sum(bins, [])) == list(range(len(doc.faces)))
    one = build(doc, limits=POLY)
    two = parallel.build(doc, workers=2, limits=POLY)
    three = parallel.build(doc, workers=3, limits=POLY)
    s1 = polygon_summary(one)
    assert s1 == polygon_summary(two) == polygon_summary(three)
    assert s1["report"][2]  # the warnings (non-planar, no area) are there, in order
    solids = sum(count_shapes(s, ocp().TopAbs_SOLID) for p in two.parts for s in p.shapes)
    assert solids == 3  # the cubes of objects 0, 3, 6
    # every N > 1 moves all polygon faces through the same binary transfer: same bytes
    assert brep_bytes(two, tmp_path / "2.brep") == brep_bytes(three, tmp_path / "3.brep")


def test_polygon_workers_below_the_threshold_or_one_object(tmp_path):
    doc = wfbridge.read_lenient(str(write(tmp_path, "o.obj", objects(3))))[0]
    assert len(parallel.polygon_objects(doc, 2)) == 1  # default limits: too few faces
    single = wfbridge.loads_lenient(objects(1))[0]
    assert len(parallel.polygon_objects(single, 2, POLY)) == 1


@pytest.mark.skipif("fork" not in __import__("multiprocessing").get_all_start_methods(),
                    reason="the crash is injected into forked workers")
def test_a_dying_polygon_worker_is_worker_failed_at_its_first_face(tmp_path, monkeypatch):
    path = write(tmp_path, "objs.obj", objects(4))
    doc = wfbridge.read_lenient(str(path))[0]
    bins = parallel.polygon_objects(doc, 2, POLY)
    parent = os.getpid()
    real = parallel.polygon_faces

    def crashing(ctx, v, idx, loc):
        if os.getpid() != parent:
            os._exit(3)
        return real(ctx, v, idx, loc)

    monkeypatch.setattr(parallel, "polygon_faces", crashing)
    model = parallel.build(doc, workers=2, limits=POLY)
    lost = [d for d in model.report.errors if d.code == Code.WORKER_FAILED]
    assert [d.location.line for d in lost] == [int(doc.faces.line[bins[1][0]])]
    kept = {p.object for p in model.parts if p.shapes}
    objs = {doc.states[int(doc.faces.state[bins[0][0]])].object}
    assert objs <= kept and not kept & {doc.states[int(doc.faces.state[e])].object
                                        for e in bins[1]}


@pytest.mark.parametrize("where", ["tessellate", "worker chunk"])
def test_per_surface_work_does_not_copy_the_element_lists(where, monkeypatch):
    """``doc.surfaces`` / ``doc.curves2d`` copy a list as long as the document; taken
    per surface (or per trim loop) that is quadratic in the surfaces (it was 0.9 ms of
    the 5.4 ms per surface of a 100,000-surface tessellation). The tessellator and a
    worker's chunk take the lists a fixed number of times, whatever the surface count."""
    from wfbridge.converters.mesh.tessellate import tessellate
    from wfbridge.model import Document

    real = Document._elements
    calls = {"n": 0}

    def counting(self, cls):
        calls["n"] += 1
        return real(self, cls)

    monkeypatch.setattr(Document, "_elements", counting)
    counts = []
    for n in (4, 16):
        doc = wfbridge.loads(patches(n))
        calls["n"] = 0
        if where == "tessellate":
            mesh = tessellate(doc, stech=("cparma", 1.0, 1.0))
            assert len(mesh.faces.sizes) >= 2 * n
        else:
            parallel._init(doc, {"polygons": True, "sew_tolerance": None,
                                 "tolerance": DEFAULT, "limits": DEFAULT_LIMITS})
            _, results = parallel.build_chunk(list(range(n)))
            assert sum(len(r.records) for r in results) == n
        counts.append(calls["n"])
    assert counts[0] == counts[1], counts
