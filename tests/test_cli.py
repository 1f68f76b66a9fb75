import json
import subprocess
import sys

import wfbridge
from wfbridge.cli import main
from conftest import CORPUS, SPEC


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"wfbridge {wfbridge.__version__}"


def test_check_clean_file_exits_0(capsys):
    assert main(["check", str(SPEC / "trimmed-nurbs.obj")]) == 0
    assert capsys.readouterr().out.strip() == "1 file(s): 0 error(s), 0 warning(s), 0 unreadable"


def test_check_errors_exit_1_with_location_lines(capsys):
    path = SPEC / "connectivity-as-printed.obj"
    assert main(["check", str(path)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{path}:31:1: error CON_EMPTY_RANGE(406):")
    assert lines[-1] == "1 file(s): 2 error(s), 0 warning(s), 0 unreadable"


def test_check_unreadable_exits_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "none.obj"), str(SPEC / "cube.obj")]) == 2
    assert "FILE_UNREADABLE(809)" in capsys.readouterr().err


def test_check_json(capsys):
    assert main(["check", "--json", str(CORPUS / "diagnostics/202-ref-out-of-range.obj")]) == 1
    data = json.loads(capsys.readouterr().out)
    (f,) = data["files"]
    assert [(d["code"], d["line"], d["col"]) for d in f["diagnostics"]] == [(202, 5, 7), (202, 6, 9)]
    assert data["summary"]["errors"] == 2


def test_check_strict_stops_at_first_error(capsys):
    assert main(["check", "--strict", str(CORPUS / "diagnostics/202-ref-out-of-range.obj")]) == 1
    assert capsys.readouterr().out.count("REF_OUT_OF_RANGE") == 1


def test_info(capsys):
    assert main(["info", str(SPEC / "trim-special-points.obj")]) == 0
    out = capsys.readouterr().out
    assert "surf rat bspline deg 2x2: 1" in out and "curv2 rat bezier deg 3: 1" in out
    assert "  sp         3" in out


def test_upgrade_to_file_and_stdout(tmp_path, capsys):
    out = tmp_path / "o.obj"
    assert main(["upgrade", str(SPEC / "legacy-bezier-patch-211.obj"), "-o", str(out)]) == 0
    assert wfbridge.read(out).equals(wfbridge.read(SPEC / "legacy-bezier-patch-30.obj"),
                                     comments=False)
    assert main(["upgrade", str(SPEC / "legacy-cardinal-curve-211.obj")]) == 0
    assert "curv 0 3 1 2 3 4 5 6\n" in capsys.readouterr().out


def test_usage_error_exits_2():
    assert main(["check"]) == 2
    assert main([]) == 2


def test_no_traceback_on_garbage(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_bytes(b"\xff\xfe\x00garbage\nf 1 2 3\ncurv 1\nend\nsurf\x00 1\n")
    for cmd in (["check"], ["info"], ["upgrade"]):
        r = subprocess.run([sys.executable, "-m", "wfbridge", *cmd, str(bad)],
                           capture_output=True, text=True)
        assert "Traceback" not in r.stderr + r.stdout
        assert r.returncode in (0, 1)


def test_export_tessellate_clean_batch_commands(tmp_path, capsys):
    step = tmp_path / "part.step"
    assert main(["export", str(SPEC / "cube.obj"), str(step)]) == 0
    assert "6 faces, 1 shells, 1 solids" in capsys.readouterr().out
    assert step.read_text().startswith("ISO-10303-21;")
    mesh = tmp_path / "mesh.obj"
    assert main(["tessellate", "--stech", "cparma 1 1", str(SPEC / "cardinal-surface.obj"),
                 str(mesh)]) == 0
    tess = wfbridge.read(mesh)
    assert len(tess.faces) == 2 * 1 * 3 * 3 and (tess.faces.sizes == 3).all()
    assert main(["tessellate", "--stech", "bogus 1", str(SPEC / "cube.obj"), str(mesh)]) == 2
    out = tmp_path / "clean.ply"
    assert main(["clean", str(SPEC / "cube.obj"), str(out)]) == 0 and out.stat().st_size > 0
    assert main(["clean", "--help"]) == 0
    outdir = tmp_path / "up"
    rc = main(["batch", "upgrade", str(SPEC / "legacy-bezier-patch-211.obj"),
               str(SPEC / "connectivity-as-printed.obj"), "-o", str(outdir), "--no-progress"])
    assert rc == 1  # one file has errors
    assert (outdir / "legacy-bezier-patch-211.obj").exists()
