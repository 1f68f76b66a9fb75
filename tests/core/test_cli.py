import json
import subprocess
import sys

import wfbridge
from tests.helpers import CORPUS, SPEC
from wfbridge.cli import main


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
    got = [(d["code"], d["line"], d["col"]) for d in f["diagnostics"]]
    assert got == [(202, 5, 7), (202, 6, 9)]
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
        # a NUL byte: not a text file, one clear error (FILE_NOT_TEXT), never exit 0
        assert r.returncode in (1, 2) and "FILE_NOT_TEXT" in r.stderr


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


# --------------------------------------------------------------------------- the registry


def _subparsers():
    import argparse

    from wfbridge.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def _options(parser, visible_only):
    import argparse

    return {o for a in parser._actions for o in a.option_strings
            if not (visible_only and a.help == argparse.SUPPRESS)} - {"-h", "--help"}


def _doc_sections():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "cli.md").read_text()
    parts = re.split(r"^## (\w+)\n", text, flags=re.M)
    sections = dict(zip(parts[1::2], parts[2::2], strict=True))
    sections[""] = parts[0]

    def opts(body):
        return {o for o in re.findall(r"(?<![\w-])(--?[a-zA-Z][\w-]*)", body)
                if not o.endswith("-")}

    return {name: opts(body) for name, body in sections.items()}


def test_docs_cli_md_lists_every_option_of_every_command():
    """docs/cli.md is true to the parser: each command's section documents every
    option the parser shows, and every option the docs name exists."""
    subs = _subparsers()
    docs = _doc_sections()
    from wfbridge.cli import REGISTRY

    assert set(REGISTRY) <= set(docs)
    every = set().union(*(_options(p, False) for p in subs.values())) | {"--version"}
    for name in REGISTRY:
        parser = subs[name]
        assert _options(parser, True) <= docs[name], (name, _options(parser, True) - docs[name])
        assert docs[name] <= _options(parser, False), (name, docs[name] - _options(parser, False))
    assert docs[""] <= every, docs[""] - every


def test_help_lists_every_command_and_alias(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ("check", "info", "upgrade", "export (brep)", "tessellate", "clean", "batch"):
        assert name in out
    assert main(["batch", "--help"]) == 0
    assert "--skip-clean-step" in capsys.readouterr().out


def test_cli_imports_no_converter():
    code = ("import sys\nfrom wfbridge.cli import main\n"
            "try:\n    main(['--version'])\nexcept SystemExit:\n    pass\n"
            "main(['--help'])\n"
            "print(sorted(m for m in sys.modules if m.startswith('wfbridge.converters')))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True)
    assert r.stdout.strip().splitlines()[-1] == "[]"


def test_clean_step_names_match_the_pipeline():
    from wfbridge.cli import clean
    from wfbridge.converters.mesh import meshlab

    assert clean.STEP_NAMES == meshlab.STEP_NAMES


def test_brep_alias_and_bad_options_exit_2(tmp_path, capsys):
    assert main(["brep", str(SPEC / "cube.obj"), str(tmp_path / "a.nope")]) == 2
    assert main(["export", "--units", "furlong", str(SPEC / "cube.obj"),
                 str(tmp_path / "a.step")]) == 2
    assert "wfbridge export:" in capsys.readouterr().err


def test_one_read_policy_upgrade_and_batch_upgrade(tmp_path):
    bad = tmp_path / "in" / "bad.obj"
    bad.parent.mkdir()
    bad.write_text("v 0 0 0\nf 1 2 3\nv 1 0 0\n")
    # lenient by default: the errors are reported (exit 1), the file is still written
    assert main(["upgrade", str(bad), "-o", str(tmp_path / "u.obj")]) == 1
    assert (tmp_path / "u.obj").exists()
    args = ["batch", "upgrade", str(bad.parent), "--jobs", "1", "--no-progress"]
    # in a batch a file with errors has failed: nothing under the final name (issue 10),
    # its output kept as OUT.failed on request
    assert main(args + ["-o", str(tmp_path / "b")]) == 1
    assert not (tmp_path / "b" / "bad.obj").exists()
    assert main(args + ["-o", str(tmp_path / "k"), "--keep-failed"]) == 1
    assert not (tmp_path / "k" / "bad.obj").exists()
    assert (tmp_path / "k" / "bad.obj.failed").read_text().startswith("v 0 0 0")
    assert main(args + ["-o", str(tmp_path / "old"), "--lenient"]) == 1  # old spelling
    # --strict refuses: nothing written
    assert main(["upgrade", "--strict", str(bad), "-o", str(tmp_path / "s.obj")]) == 1
    assert not (tmp_path / "s.obj").exists()
    assert main(args + ["-o", str(tmp_path / "bs"), "--strict"]) == 1
    assert not (tmp_path / "bs" / "bad.obj").exists()


def test_reader_options_reach_every_command(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    main_file = tmp_path / "main" / "a.obj"
    main_file.parent.mkdir()
    main_file.write_text("call ../lib/part.obj\nf 1 2 3\n")
    out = tmp_path / "o"
    out.mkdir()
    # the call leaves the file's folder: an error unless it is allowed
    assert main(["upgrade", str(main_file), "-o", str(out / "a.obj")]) == 1
    assert main(["upgrade", "--allow-outside-root", str(main_file), "-o",
                 str(out / "a.obj")]) == 0
    assert main(["upgrade", "--root", str(tmp_path), str(main_file), "-o",
                 str(out / "b.obj")]) == 0
    batch = ["batch", "upgrade", str(main_file), "--jobs", "1", "--no-progress"]
    assert main(batch + ["-o", str(out / "c")]) == 1
    assert main(batch + ["-o", str(out / "d"), "--allow-outside-root"]) == 0


def test_clean_takes_reader_options_and_both_step_spellings(tmp_path, capsys):
    import re

    import pytest

    pytest.importorskip("pymeshlab")
    src = str(SPEC / "cube-negative-refs.obj")
    for spelling in (["--skip-clean-step", "close_holes"], ["--no-close-holes"],
                     ["--skip-step", "close_holes"]):
        assert main(["clean", src, str(tmp_path / "c.ply"), "--root", str(SPEC),
                     *spelling]) == 0
        assert re.search(r"^close_holes +skipped$", capsys.readouterr().out, re.M)
    assert main(["clean", src, "--only-clean-steps", "close_holes", "--json"]) == 0
    assert main(["clean", src, "--only", "close_holes"]) == 0
    outdir = tmp_path / "b"
    assert main(["batch", "clean", src, "-o", str(outdir), "--jobs", "1", "--no-progress",
                 "--skip-clean-step", "close_holes", "--allow-csh", "--format", "ply"]) == 0
    assert (outdir / "cube-negative-refs.ply").exists()
    assert main(["batch", "clean", src, "-o", str(outdir), "--jobs", "1", "--no-progress",
                 "--skip-step", "bogus"]) == 2
