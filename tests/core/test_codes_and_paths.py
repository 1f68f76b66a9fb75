"""Exit codes by docs/cli.md's rule, and messages that name the user's paths as given,
never an absolute folder the user did not type (issue 24)."""

import os

import wfbridge
from tests.helpers import SPEC
from wfbridge import Code
from wfbridge.cli import main

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def test_import_with_a_wrong_suffix_is_a_usage_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cube.obj").write_text(TRI)
    (tmp_path / "part.txt").write_text("ISO-10303-21;\nHEADER;\nENDSEC;\n")
    assert main(["import", "cube.obj", "o.obj"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wfbridge import: cube.obj: import reads STEP") and \
        "`wfbridge check cube.obj`" in err
    assert main(["import", "part.txt", "o.obj"]) == 2
    assert "part.txt is a STEP file: rename it to part.step" in capsys.readouterr().err
    assert main(["import", "missing.stl", "o.obj"]) == 2
    assert not (tmp_path / "o.obj").exists()


def test_upgrade_of_an_empty_file_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, data in (("empty.obj", b""), ("blank.obj", b"\n  \n")):
        (tmp_path / name).write_bytes(data)
        assert main(["upgrade", name, "-o", "out.obj"]) == 1
        err = capsys.readouterr().err
        assert f"{name}:0:0: warning FILE_EMPTY(822)" in err
        assert f"nothing was written to out.obj: {name} has no statement" in err
        assert not (tmp_path / "out.obj").exists()
        assert main(["upgrade", name]) == 1
        assert capsys.readouterr().out == ""
        # check reads it: one warning, no error (exit 0)
        assert main(["check", name]) == 0
        assert "FILE_EMPTY(822)" in capsys.readouterr().out
    # the text reader says the same (a file and its text read alike)
    _, rep = wfbridge.loads_lenient("")
    assert [d.code for d in rep] == [Code.FILE_EMPTY]


def test_messages_carry_no_absolute_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.obj").write_text(TRI + "call missing.obj\ncall ../../x.obj\n"
                                            "call a.obj\n")
    assert main(["check", os.path.join("sub", "a.obj")]) == 1
    out = capsys.readouterr().out
    assert str(tmp_path) not in out
    assert "call missing.obj: sub/missing.obj does not exist" in out
    assert "call ../../x.obj: ../x.obj is outside the allowed root, the folder of " \
           "sub/a.obj" in out
    assert "call a.obj: sub/a.obj is already being read (a cycle)" in out
    # an output in a missing folder: the folder as typed
    assert main(["upgrade", str(SPEC / "cube.obj"), "-o", "nodir/x.obj"]) == 2
    err = capsys.readouterr().err
    assert "the folder nodir does not exist" in err and str(tmp_path) not in err


def test_root_is_named_as_given(tmp_path):
    (tmp_path / "a.obj").write_text(TRI + "call ../b.obj\n")
    _, rep = wfbridge.read_lenient(tmp_path / "a.obj", root=str(tmp_path))
    (d,) = [d for d in rep if d.code is Code.CALL_OUTSIDE_ROOT]
    assert d.message.endswith(f"the allowed root, {tmp_path} (--root DIR, root=, or "
                              "--allow-outside-root widen it)")
