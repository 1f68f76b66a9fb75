"""Exit codes and messages of the engine commands (issue 24): render writes JPEG for
.jpg or refuses the suffix, export names the user's output, a batch that matches no
file is an error."""

import pytest

from tests.helpers import SPEC
from wfbridge.cli import main


def test_render_writes_jpeg_for_jpg_and_refuses_other_suffixes(tmp_path, capsys):
    pytest.importorskip("vtk")
    for name in ("o.jpg", "o.JPEG"):
        out = tmp_path / name
        assert main(["render", "--size", "64x48", str(SPEC / "cube.obj"), str(out)]) == 0
        assert out.read_bytes()[:3] == b"\xff\xd8\xff"  # the JPEG start of image
    png = tmp_path / "o.png"
    assert main(["render", "--size", "64x48", str(SPEC / "cube.obj"), str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    for name in ("o.gif", "o"):
        assert main(["render", str(SPEC / "cube.obj"), str(tmp_path / name)]) == 2
        assert "a picture is written as .png, .jpg or .jpeg" in capsys.readouterr().err
        assert not (tmp_path / name).exists()


def test_export_names_the_users_output(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export", str(SPEC / "cube.obj"), "o.xyz"]) == 2
    err = capsys.readouterr().err
    assert "unknown output format 'o.xyz'" in err and "out.xyz" not in err


def test_batch_that_matches_no_file_is_an_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty").mkdir()
    assert main(["batch", "upgrade", "nothing*.obj", "empty", "-o", "out",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "FILE_UNREADABLE(809): no input file: nothing*.obj, empty match no file" in err
    assert not (tmp_path / "out").exists()
