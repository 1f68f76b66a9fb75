"""converters.render: offscreen pictures, checked on their pixels."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import wfbridge
from tests.helpers import ROOT, SPEC
from wfbridge.converters.pictures.render import (
    read_png,
    render,
    render_array,
)
from wfbridge.converters.pictures.render.offscreen import BACKENDS
from wfbridge.diagnostics import Code, ConversionError

pytest.importorskip("vtk", reason="rendering needs VTK (the cad extra)")
WHITE = np.array([255, 255, 255])


def _offscreen_ok() -> str | None:
    from wfbridge.converters.pictures.render.offscreen import render_window

    try:
        render_window(8, 8).Finalize()
    except ConversionError as exc:
        return str(exc)
    return None


_NO_GL = _offscreen_ok()
pytestmark = pytest.mark.skipif(_NO_GL is not None, reason=f"no offscreen OpenGL: {_NO_GL}")


def _kd_of_mtl(path: Path) -> dict[str, np.ndarray]:
    """Kd of every material, read here from the text (not with converters.mtl)."""
    out, name = {}, None
    for line in path.read_text().splitlines():
        words = line.split()
        if words[:1] == ["newmtl"]:
            name = words[1]
        elif words[:1] == ["Kd"] and name:
            out[name] = np.array([float(x) for x in words[1:4]])
    return out


KD = _kd_of_mtl(SPEC / "master.mtl")


def _covered(img: np.ndarray, bg=WHITE) -> np.ndarray:
    return (np.abs(img[:, :, :3].astype(int) - bg).sum(axis=2) > 12)


def _share_of_colour(img: np.ndarray, kd: np.ndarray, tol: float = 0.04) -> float:
    """Share of the pixels whose colour is kd at some brightness (shading scales all
    channels alike with the white lights the renderer uses)."""
    px = img[:, :, :3].reshape(-1, 3).astype(float)
    peak = px.max(axis=1)
    lit = peak > 40
    norm = px[lit] / peak[lit, None]
    want = kd / kd.max()
    return float((np.abs(norm - want).max(axis=1) < tol).sum() / len(px))


@pytest.fixture(scope="module")
def cube_iso() -> np.ndarray:
    return render_array(SPEC / "cube-materials.obj", size=(400, 300))


def test_png_is_written_and_not_blank(tmp_path):
    out = tmp_path / "cube.png"
    s = render(SPEC / "cube-materials.obj", out, size=(320, 240))
    img = read_png(out)
    assert img.shape[:2] == (240, 320)
    assert s.width == 320 and s.height == 240 and s.triangles == 12
    assert s.backend in BACKENDS
    assert img[:, :, :3].std() > 10
    assert not [p for p in os.listdir(tmp_path) if p != "cube.png"]  # no temporary left


def test_object_covers_a_sensible_part_of_the_frame(cube_iso):
    cov = _covered(cube_iso)
    assert 0.2 < cov.mean() < 0.9
    rows, cols = np.nonzero(cov)
    # fitted to the bounding box: the cube spans most of the frame's height, centred
    assert rows.max() - rows.min() > 0.8 * cube_iso.shape[0]
    assert abs((cols.max() + cols.min()) / 2 - cube_iso.shape[1] / 2) < 8


def test_iso_view_shows_the_kd_colours_of_the_three_faces_it_faces(cube_iso):
    # OBJ is y up: the iso view looks from (+x, +y, +z), so front (z = 2, red),
    # right (x = 2, green) and top (y = 2, gold) show; back, left and bottom do not
    for name in ("red", "green", "gold"):
        assert _share_of_colour(cube_iso, KD[name]) > 0.05, name
    for name in ("blue", "orange", "purple"):
        assert _share_of_colour(cube_iso, KD[name]) < 0.002, name


@pytest.mark.parametrize("view, colour", [("front", "red"), ("top", "gold"),
                                          ("right", "green"), ("back", "blue"),
                                          ((-90, 0), "orange"), ("bottom", "purple")])
def test_named_views_face_one_side(view, colour):
    img = render_array(SPEC / "cube-materials.obj", view=view, size=(200, 200))
    assert _share_of_colour(img, KD[colour]) > 0.4
    others = [n for n in ("red", "green", "gold", "blue", "orange", "purple") if n != colour]
    assert all(_share_of_colour(img, KD[n]) < 0.01 for n in others)


def test_background_option(tmp_path):
    img = render_array(SPEC / "cube.obj", size=(160, 120), background=(0, 0, 0.5))
    assert tuple(img[0, 0, :3]) == (0, 0, 128)
    assert 0.2 < _covered(img, np.array([0, 0, 128])).mean() < 0.9


def test_free_form_surface_is_tessellated_and_drawn():
    img = render_array(SPEC / "trim-special-curve.obj", size=(300, 300))
    assert 0.05 < _covered(img).mean() < 0.9


def test_curve_only_file_draws_its_polyline():
    img = render_array(SPEC / "bezier-curve.obj", size=(300, 300))
    assert 0.001 < _covered(img).mean() < 0.2


def test_document_input_equals_path_input():
    doc = wfbridge.read(str(SPEC / "cube-materials.obj"))
    a = render_array(doc, size=(120, 90))
    b = render_array(SPEC / "cube-materials.obj", size=(120, 90))
    assert np.array_equal(a, b)


@pytest.mark.parametrize("suffix", [".step", ".brep"])
def test_cad_file_keeps_its_colours(tmp_path, suffix):
    pytest.importorskip("OCP", reason="CAD files need OCP (the cad extra)")
    from wfbridge.converters.cadexport import step

    path = tmp_path / f"cube{suffix}"
    step.export(str(SPEC / "cube-materials.obj"), str(path))
    img = render_array(path, size=(300, 300))
    assert 0.2 < _covered(img).mean() < 0.9
    if suffix == ".brep":
        return  # a .brep file carries no colours
    # CAD is z up: iso looks from (+x, -y, +z): right (x = 2, green), bottom
    # (y = 0, purple) and front (z = 2, red)
    for name in ("red", "green", "purple"):
        assert _share_of_colour(img, KD[name]) > 0.05, name
    assert _share_of_colour(img, KD["gold"]) < 0.002


def test_mesh_format_through_pymeshlab(tmp_path):
    pytest.importorskip("pymeshlab", reason="mesh formats need pymeshlab (the mesh extra)")
    from wfbridge.converters.mesh.meshlab import save

    path = tmp_path / "cube.ply"
    save(wfbridge.read(str(SPEC / "cube.obj")), str(path))
    img = render_array(path, size=(200, 150))
    assert 0.2 < _covered(img).mean() < 0.9


def test_nothing_to_draw_is_a_diagnostic_and_writes_nothing(tmp_path):
    src = tmp_path / "empty.obj"
    src.write_text("# only a comment\nv 0 0 0\n")
    out = tmp_path / "empty.png"
    with pytest.raises(ConversionError) as exc:
        render(src, out)
    assert exc.value.code == Code.RENDER_EMPTY
    assert not out.exists() and os.listdir(tmp_path) == ["empty.obj"]


def test_unknown_extension_and_bad_options(tmp_path):
    src = tmp_path / "model.xyz"
    src.write_text("1 2 3\n")
    with pytest.raises(ConversionError) as exc:
        render(src, tmp_path / "x.png")
    assert exc.value.code == Code.RENDER_FAILED
    for kw in ({"size": (0, 10)}, {"size": (10, 10**6)}, {"background": (2, 0, 0)},
               {"view": "sideways"}, {"up": "x"}):
        with pytest.raises(ValueError):
            render(SPEC / "cube.obj", tmp_path / "x.png", **kw)
    assert not (tmp_path / "x.png").exists()


def test_command_line(tmp_path, capsys):
    from types import SimpleNamespace as NS

    from wfbridge.cli import main
    from wfbridge.cli.render import VIEWS as CLI_VIEWS
    from wfbridge.converters.pictures.render.offscreen import VIEWS

    assert set(CLI_VIEWS) == set(VIEWS)

    def main_render(ns):
        return main(["render", *ns.rest])

    png = tmp_path / "cube.png"
    assert main_render(NS(rest=[str(SPEC / "cube-materials.obj"), str(png),
                                       "--view", "front", "--size", "200x100",
                                       "--background", "#000000"])) == 0
    img = read_png(png)
    assert img.shape[:2] == (100, 200) and tuple(img[0, 0, :3]) == (0, 0, 0)
    assert _share_of_colour(img, KD["red"]) > 0.2
    assert "cube.png: 200x100" in capsys.readouterr().out
    svg = tmp_path / "gap.svg"
    assert main_render(NS(rest=[str(ROOT / "corpus" / "diagnostics" /
                                           "402-loop-gap.obj"), str(svg)])) == 0
    assert svg.read_text().startswith("<svg") and "LOOP_GAP(402)" in capsys.readouterr().err
    assert main_render(NS(rest=[str(SPEC / "cube.obj"), str(png), "--size", "big"])) == 2
    assert main_render(NS(rest=[str(tmp_path / "missing.obj"), str(png)])) == 2
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\n")
    assert main_render(NS(rest=[str(empty), str(tmp_path / "e.png")])) == 1
    assert not (tmp_path / "e.png").exists()


def test_vertex_colours_colour_their_triangles(tmp_path):
    path = tmp_path / "colours.obj"
    path.write_text("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 0\n"
                    "f 1 2 3 4\n")
    doc = wfbridge.read(str(path))
    img = render_array(path, view="front", size=(200, 200))
    # the quad is fanned into (1 2 3) and (1 3 4), each the mean of its corners
    for tri in ([0, 1, 2], [0, 2, 3]):
        assert _share_of_colour(img, doc.v_color[tri].mean(axis=0)) > 0.15


def test_docs_pictures_script_makes_a_picture(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, str(ROOT / "docs" / "make_pictures.py"), "--only",
                          "render-cube-materials.png", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    img = read_png(tmp_path / "render-cube-materials.png")
    assert _share_of_colour(img, KD["red"]) > 0.05


def test_cad_readers_print_nothing_of_their_own(tmp_path):
    """OCCT's IGES reader prints its statistics (with terminal colours) unless it is
    quietened: the command's standard output is its summary line only."""
    import subprocess
    import sys

    from wfbridge.converters.cadexport import step

    iges = tmp_path / "c.iges"
    step.export(wfbridge.read(SPEC / "cube-materials.obj"), iges)
    for args in (["render", str(iges), str(tmp_path / "c.png"), "--size", "120x90"],
                 ["import", str(iges), str(tmp_path / "c.obj")]):
        p = subprocess.run([sys.executable, "-m", "wfbridge", *args], capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert "loaded entities" not in p.stdout + p.stderr and "\x1b" not in p.stdout
        assert len(p.stdout.strip().splitlines()) == 1, p.stdout
