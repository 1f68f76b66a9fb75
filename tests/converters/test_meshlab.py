"""pymeshlab clean-up pipeline, saving formats, and the manifold3d check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge.converters.mesh import manifold as M
from wfbridge.converters.mesh import meshlab as ML
from wfbridge.converters.mesh import tessellate as T

pytest.importorskip("pymeshlab")
pytest.importorskip("pythoncdt")
pytest.importorskip("manifold3d")

CUBE_V = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2)]
CUBE_F = [("bottom", (1, 4, 3, 2)), ("top", (5, 6, 7, 8)), ("front", (1, 2, 6, 5)),
          ("right", (2, 3, 7, 6)), ("back", (3, 4, 8, 7)), ("left", (4, 1, 5, 8))]


def messy_cube_text() -> str:
    """A cube in groups with materials, every face with its own (near-)duplicate
    vertices, one face missing (a hole), a duplicated face, a zero-area face and an
    unreferenced vertex."""
    rng = np.random.default_rng(0)
    lines = ["mtllib master.mtl"]
    n = 0
    for k, (group, face) in enumerate(CUBE_F):
        if group == "back":
            continue                                 # the hole
        lines.append(f"g {group} cube")
        lines.append(f"usemtl {'red' if k % 2 else 'blue'}")
        refs = []
        for i in face:
            x, y, z = np.array(CUBE_V[i - 1]) + rng.normal(0, 1e-9, 3)
            lines.append(f"v {float(x)!r} {float(y)!r} {float(z)!r}")
            n += 1
            refs.append(str(n))
        lines.append("f " + " ".join(refs))
        if group == "top":
            lines.append("f " + " ".join(refs))      # duplicated face
    lines.append("v 9 9 9")                            # unreferenced
    lines.append("f 1 2 1")                            # zero area
    return "\n".join(lines) + "\n"


def fin_text() -> str:
    """A closed cube plus a fin triangle on one edge: a non-manifold edge."""
    lines = [f"v {x} {y} {z}" for x, y, z in CUBE_V] + ["v 1 -0.3 0.2"]
    lines += ["f " + " ".join(map(str, f)) for _, f in CUBE_F]
    lines.append("f 1 2 9")
    return "\n".join(lines) + "\n"


def test_manifold_check_cube_and_open():
    cube = M.check(wfbridge.read(SPEC / "cube.obj"))
    assert cube.manifold and cube.genus == 0
    assert cube.volume == pytest.approx(8.0) and cube.surface_area == pytest.approx(24.0)
    rep = wfbridge.Report()
    sq = M.check(wfbridge.read(SPEC / "square.obj"), report=rep)
    assert not sq.manifold and sq.boundary_edges == 4 and sq.volume is None
    assert rep.has(wfbridge.Code.MESH_NOT_MANIFOLD)


def test_manifold_genus_of_torus():
    # a 8 x 6 torus grid: genus 1
    n, m = 8, 6
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    b = np.linspace(0, 2 * np.pi, m, endpoint=False)
    A, B = np.meshgrid(a, b, indexing="ij")
    v = np.stack([(2 + np.cos(B)) * np.cos(A), (2 + np.cos(B)) * np.sin(A), np.sin(B)], -1)
    v = v.reshape(-1, 3)
    idx = lambda i, j: (i % n) * m + (j % m)  # noqa: E731
    tris = []
    for i in range(n):
        for j in range(m):
            tris += [(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)),
                     (idx(i, j), idx(i + 1, j + 1), idx(i, j + 1))]
    r = M.check((v, np.array(tris)))
    assert r.manifold and r.genus == 1 and r.volume > 0


def test_clean_duplicate_vertices_cube_becomes_solid():
    res = ML.clean(wfbridge.read(SPEC / "cube-negative-refs.obj"))
    assert not res.before.manifold and res.before.boundary_edges == 24
    assert res.after.manifold and res.after.genus == 0
    assert res.after.volume == pytest.approx(8.0)
    step = {s.name: s for s in res.steps}
    assert step["remove_duplicate_vertices"].changed
    assert step["remove_duplicate_vertices"].vertices_after == 8
    assert not step["close_holes"].changed
    assert res.report.has(wfbridge.Code.MESH_CLEAN_STEP)


def test_clean_messy_cube_reports_each_step(tmp_path):
    doc = wfbridge.loads(messy_cube_text())
    res = ML.clean(doc, tmp_path / "clean.obj")
    step = {s.name: s for s in res.steps}
    assert step["merge_close_vertices"].changed               # the 1e-9 jitter
    assert step["remove_duplicate_faces"].changed
    # the missing face is the only boundary of the box: by itself it is the outer
    # boundary of an open tray, which close_holes never closes (issue 10)
    assert step["close_holes"].details == {"closed_holes": 0, "new_faces": 0,
                                           "kept_open": 1}
    assert not res.before.manifold
    assert not res.after.manifold and res.after.boundary_edges == 4
    assert res.after.vertices == 8
    # OBJ output keeps groups and materials
    text = (tmp_path / "clean.obj").read_text()
    assert "mtllib master.mtl" in text
    back = wfbridge.read(tmp_path / "clean.obj")
    groups = {g for s in back.states for g in s.groups}
    assert {"front", "top", "cube"} <= groups
    mats = {back.states[i].material for i in back.faces.state}
    assert mats == {"red", "blue"}
    summary = res.summary()
    assert "close_holes" in summary and "manifold=False" in summary


def test_clean_non_manifold_edge():
    res = ML.clean(wfbridge.loads(fin_text()))
    assert res.before.nonmanifold_edges == 1 and not res.before.manifold
    assert res.after.nonmanifold_edges == 0
    assert res.after.manifold and res.after.volume == pytest.approx(8.0)


def test_clean_steps_switchable():
    doc = wfbridge.loads(messy_cube_text())
    res = ML.clean(doc, skip=["close_holes"])
    step = {s.name: s for s in res.steps}
    assert not step["close_holes"].enabled and step["close_holes"].describe() == "skipped"
    assert not res.after.manifold and res.after.boundary_edges == 4
    only = ML.clean(doc, steps=["remove_unreferenced_vertices"])
    assert [s.name for s in only.steps if s.enabled] == ["remove_unreferenced_vertices"]
    with pytest.raises(ValueError):
        ML.clean(doc, steps=["polish"])


def test_clean_tessellated_surfaces():
    # an open surface stays open (not a solid) but comes out clean
    doc = T.tessellate(wfbridge.read(SPEC / "merge-group.obj"), default_stech="cparma 2 2",
                       merge=False)
    res = ML.clean(doc, skip=["close_holes"], merge_tolerance=0.1)
    assert res.before.boundary_edges > res.after.boundary_edges > 0
    assert not res.after.manifold and res.after.components == 1


@pytest.mark.parametrize("ext", ["ply", "stl", "off", "3mf", "obj"])
def test_save_formats(tmp_path, ext):
    doc = T.tessellate(wfbridge.read(SPEC / "rational-bspline-surface.obj"),
                       stech="cparma 1 1")
    path = tmp_path / f"s.{ext}"
    ML.save(doc, path)
    back = ML.load(path)
    assert len(back.faces) == len(doc.faces)
    if ext == "ply":
        text = path.read_bytes()
        assert b"texcoord" in text and b"nx" in text      # normals and texture kept


def test_save_unknown_format(tmp_path):
    rep = wfbridge.Report()
    with pytest.raises(wfbridge.ConversionError):
        ML.save(wfbridge.read(SPEC / "cube.obj"), tmp_path / "x.nope", report=rep)
    assert rep.has(wfbridge.Code.MESH_WRITE_FAILED)


def test_colours_survive_ply(tmp_path):
    doc = wfbridge.loads("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n")
    ML.save(doc, tmp_path / "c.ply", binary=False)
    text = (tmp_path / "c.ply").read_text()
    assert "red" in text and "255 0 0" in text


def test_main_clean_cli(tmp_path, capsys):
    from wfbridge.cli import main

    rc = main(["clean", str(SPEC / "cube-negative-refs.obj"), str(tmp_path / "c.off"),
               "--no-close-holes"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "close_holes" in out and "skipped" in out and "manifold=True" in out
    assert (tmp_path / "c.off").read_text().startswith(("OFF", "COFF", "NOFF"))
    assert main(["clean", "--only", "bogus", "x.obj"]) == 2
    assert main(["clean", "--only-clean-steps", "bogus", "x.obj"]) == 2


def test_new_names_and_aliases():
    assert M.check is M.inspect and M.ManifoldReport is M.ManifoldInfo
    assert ML.STEP_NAMES is ML.CLEAN_STEP_NAMES and ML.StepResult is ML.CleanStepResult
    info = M.inspect(wfbridge.read(SPEC / "cube.obj"))
    assert isinstance(info, M.ManifoldInfo) and info.manifold


def test_manifold_refuses_freeform_documents():
    # manifold sits below the tessellator: free-form is tessellated by the caller
    doc = wfbridge.read(SPEC / "bspline-surface.obj")
    with pytest.raises(wfbridge.ConversionError) as exc:
        M.inspect(doc)
    assert exc.value.code == wfbridge.Code.MESH_TESSELLATION_FAILED
    assert M.inspect(T.tessellate(doc, stech="cparma 1 1")).triangles > 0


def test_writer_registry(tmp_path):
    from wfbridge.converters.mesh import formats

    assert formats.writer_for("a.OBJ") is formats.write_obj
    assert formats.writer_for("a.ply") is ML.save          # named lazily, not imported
    seen = []

    def xyz(doc, path, report=None):
        seen.append(Path(path))
        Path(path).write_text("xyz\n")

    formats.register_writer(".xyz", xyz)
    try:
        T.tessellate_file(SPEC / "cube.obj", tmp_path / "a.xyz")
    finally:
        del formats.WRITERS["xyz"]
    # a registered writer writes to a temporary beside the target (same suffix), renamed
    # over the target when it returns: all or nothing
    assert len(seen) == 1 and seen[0].parent == tmp_path and seen[0].suffix == ".xyz"
    assert seen[0] != tmp_path / "a.xyz" and not seen[0].exists()
    assert (tmp_path / "a.xyz").read_text() == "xyz\n"
