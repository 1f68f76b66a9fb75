"""A STEP file given to the engine verbs (export, tessellate, clean, batch) is refused
by content with FILE_NOT_OBJ (docs/format.md, "Files that are not OBJ"; issue 24)."""

import json

import pytest

from tests.helpers import SPEC
from wfbridge.cli import main

pytest.importorskip("OCP")


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("step")
    out = folder / "part.step"
    assert main(["export", str(SPEC / "trimmed-nurbs.obj"), str(out)]) == 0
    return out


MESSAGE = ("error FILE_NOT_OBJ(820): part.step is a STEP file, not OBJ: read it with "
           "`wfbridge import part.step part.obj`")


def test_engine_verbs_exit_2_and_write_nothing(step_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(step_file.parent)
    capsys.readouterr()
    for argv in (["export", "part.step", str(tmp_path / "y.step")],
                 ["upgrade", "part.step", "-o", str(tmp_path / "u.obj")]):
        assert main(argv) == 2, argv
        assert capsys.readouterr().err.splitlines() == [f"part.step:0:0: {MESSAGE}"], argv
    # tessellate reads a .step as CAD (by its suffix); STEP text named .obj is refused
    named_obj = tmp_path.parent / "step-as-obj.obj"
    named_obj.write_bytes(step_file.read_bytes())
    for extra in ([], ["--in-process"]):
        assert main(["tessellate", *extra, str(named_obj), str(tmp_path / "t.obj")]) == 2
        err = capsys.readouterr().err
        assert "FILE_NOT_OBJ(820)" in err and "is a STEP file, not OBJ: rename it to " \
            f"{tmp_path.parent / 'step-as-obj.step'} and read it with `wfbridge import" in err
    assert main(["clean", "part.step", str(tmp_path / "c.obj")]) == 2
    err = capsys.readouterr().err
    assert "FILE_NOT_OBJ(820): part.step is a STEP file, not a mesh: read it with " \
           "`wfbridge import part.step part.obj`" in err
    assert list(tmp_path.iterdir()) == []


def test_clean_of_an_unreadable_mesh_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.ply"
    bad.write_text("not a ply\n")
    assert main(["clean", str(bad), str(tmp_path / "c.obj")]) == 2
    assert "FILE_UNREADABLE(809)" in capsys.readouterr().err


def test_batch_names_the_step_file(step_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(step_file.parent)
    report = tmp_path / "r.json"
    rc = main(["batch", "upgrade", "part.step", str(SPEC / "cube.obj"), "-o",
               str(tmp_path / "out"), "--no-progress", "--report", str(report)])
    assert rc == 1  # a batch: one file failed (docs/cli.md, batch)
    (failed,) = [o for o in json.loads(report.read_text())["files"] if o["status"] == "failed"]
    assert failed["diagnostics"][0]["code"] == 820
    assert "wfbridge import part.step part.obj" in failed["diagnostics"][0]["message"]
    assert not (tmp_path / "out" / "part.obj").exists()
    assert (tmp_path / "out" / "cube.obj").exists()
