"""glTF 2.0 output (converters/mesh/gltf.py, docs/mesh.md "glTF"): read back by both
trimesh and pygltflib with the same counts, one mesh per object, MTL colours and
opacity, per-corner normals and UVs kept."""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge.converters.mesh.tessellate import tessellate_file

pygltflib = pytest.importorskip("pygltflib")
trimesh = pytest.importorskip("trimesh")


def _read_both(path):
    g = pygltflib.GLTF2().load(str(path))
    scene = trimesh.load(str(path), force="scene")
    return g, scene


def _pg_triangles(g):
    return sum(g.accessors[p.indices].count // 3 for m in g.meshes for p in m.primitives)


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_cube_materials_one_primitive_per_material_with_its_colour(tmp_path, suffix):
    out = tmp_path / f"cube{suffix}"
    tessellate_file(str(SPEC / "cube-materials.obj"), out)
    g, scene = _read_both(out)
    assert [m.name for m in g.meshes] == ["default"]
    assert len(g.meshes[0].primitives) == 6
    colours = {m.name: m.pbrMetallicRoughness.baseColorFactor for m in g.materials}
    assert colours["red"] == [1.0, 0.0, 0.0, 1.0] and colours["gold"] == [1.0, 0.84, 0.0, 1.0]
    assert _pg_triangles(g) == 12
    assert sum(len(m.faces) for m in scene.geometry.values()) == 12
    assert sum(len(m.vertices) for m in scene.geometry.values()) == 24  # 4 per face


def test_objects_become_named_meshes_and_normals_and_uvs_are_kept(tmp_path):
    src = tmp_path / "two.obj"
    src.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nvn 0 0.6 0.8\n"
        "o left\nf 1/1/1 2/2/1 3/3/2 4/4/2\n"
        "o right\nf 5//1 6//1 7//1\n")
    out = tmp_path / "two.glb"
    doc = wfbridge.read(src)
    tessellate_file(doc, out)
    g, scene = _read_both(out)
    assert [m.name for m in g.meshes] == ["left", "right"]
    assert [n.name for n in g.nodes] == ["left", "right"]
    left, right = (m.primitives[0].attributes for m in g.meshes)
    assert left.TEXCOORD_0 is not None and right.TEXCOORD_0 is None
    assert left.NORMAL is not None and right.NORMAL is not None
    mesh = scene.geometry["left"]
    assert len(mesh.faces) == 2 and len(mesh.vertices) == 4
    normals = np.asarray(mesh.vertex_normals)
    # each corner keeps the normal the file gives it (not recomputed by the reader)
    assert np.allclose(sorted(map(tuple, np.round(normals, 6))),
                       sorted([(0, 0, 1), (0, 0, 1), (0, 0.6, 0.8), (0, 0.6, 0.8)]))
    assert _pg_triangles(g) == 3


def test_opacity_from_the_mtl(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl glass\nKd 0.2 0.4 0.6\nd 0.25\n"
                                    "newmtl fog\nKd 1 1 1\nTr 0.5\n")
    (tmp_path / "t.obj").write_text(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
        "usemtl glass\nf 1 2 3\nusemtl fog\nf 2 4 3\n")
    out = tmp_path / "t.glb"
    tessellate_file(str(tmp_path / "t.obj"), out)
    g, _ = _read_both(out)
    mats = {m.name: m for m in g.materials}
    assert mats["glass"].pbrMetallicRoughness.baseColorFactor == [0.2, 0.4, 0.6, 0.25]
    assert mats["glass"].alphaMode == "BLEND"
    assert mats["fog"].pbrMetallicRoughness.baseColorFactor == [1.0, 1.0, 1.0, 0.5]


def test_free_form_tessellated_to_glb_matches_the_obj_output(tmp_path):
    tessellate_file(str(SPEC / "bspline-surface.obj"), tmp_path / "s.obj")
    tessellate_file(str(SPEC / "bspline-surface.obj"), tmp_path / "s.glb")
    obj = wfbridge.read(tmp_path / "s.obj")
    g, scene = _read_both(tmp_path / "s.glb")
    assert _pg_triangles(g) == len(obj.faces) == sum(len(m.faces)
                                                      for m in scene.geometry.values())
    pos = np.concatenate([m.vertices for m in scene.geometry.values()])
    assert np.allclose(pos.min(axis=0), obj.v[:, :3].min(axis=0), atol=1e-6)
    assert np.allclose(pos.max(axis=0), obj.v[:, :3].max(axis=0), atol=1e-6)


def test_cli_tessellate_and_batch_write_glb(tmp_path):
    from wfbridge.cli import main

    assert main(["tessellate", str(SPEC / "cube-materials.obj"),
                 str(tmp_path / "c.glb")]) == 0
    assert (tmp_path / "c.glb").read_bytes()[:4] == b"glTF"
    assert main(["batch", "tessellate", str(SPEC / "cube-materials.obj"),
                 str(SPEC / "bspline-surface.obj"), "-o", str(tmp_path / "out"),
                 "--format", "glb", "--no-progress"]) == 0
    for name in ("cube-materials.glb", "bspline-surface.glb"):
        assert (tmp_path / "out" / name).read_bytes()[:4] == b"glTF"


def test_clean_writes_glb_with_the_materials(tmp_path):
    pytest.importorskip("pymeshlab")
    from wfbridge.cli import main

    assert main(["clean", str(SPEC / "cube-materials.obj"), str(tmp_path / "c.glb"),
                 "--no-progress"]) == 0
    g, scene = _read_both(tmp_path / "c.glb")
    assert sorted(m.name for m in g.materials) == sorted(
        ["red", "blue", "green", "gold", "orange", "purple"])
    assert _pg_triangles(g) == 12 == sum(len(m.faces) for m in scene.geometry.values())


def test_step_straight_to_obj_and_glb_with_its_colours(tmp_path):
    pytest.importorskip("OCP")
    from wfbridge.cli import main

    step = tmp_path / "cube.step"
    assert main(["export", str(SPEC / "cube-materials.obj"), str(step)]) == 0
    assert main(["tessellate", str(step), str(tmp_path / "m.obj")]) == 0
    obj = wfbridge.read(tmp_path / "m.obj")
    assert len(obj.faces) == 12 and len(obj.v) == 8  # the shared edges share vertices
    mtl = (tmp_path / "m.mtl").read_text()
    coloured = {m.split()[0] for m in mtl.split("newmtl ")[1:] if "\nKd " in m}
    assert len(coloured) == 6 and "Kd 0.0 0.0 0.9999999999999999" in mtl
    assert {obj.states[s].material for s in obj.faces.state} == coloured
    assert main(["tessellate", str(step), str(tmp_path / "m.glb")]) == 0
    g, scene = _read_both(tmp_path / "m.glb")
    assert len(g.materials) == 6 and _pg_triangles(g) == 12
    reds = [m for m in g.materials if m.pbrMetallicRoughness.baseColorFactor[:3] ==
            pytest.approx([1.0, 0.0, 0.0])]
    assert len(reds) == 1
    assert not (tmp_path / "m.glb.mtl").exists() and not list(tmp_path.glob(".wfbridge-cad-*"))
