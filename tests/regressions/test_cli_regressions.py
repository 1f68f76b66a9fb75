"""Issue 10, the command line and batch: safe outputs, a batch that can be trusted,
one exit-code rule, no tracebacks, check/info on many inputs, help texts.

Each case runs ``python -m wfbridge`` in a subprocess bounded by a timeout and an
address-space limit (``_run``), so a regression that hangs or runs away fails the
test instead of the machine.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import ROOT, SPEC

CUBE = SPEC / "cube.obj"
MEM = 3 << 30          # address space of a command (numpy, pymeshlab and OCP fit)
TIMEOUT = 120          # seconds of one command: a safety net (the slowest took 7 s here)


def _limits(fsize: int | None):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEM, MEM))
        if fsize is not None:   # a full disk: writes past fsize fail with EFBIG
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    return apply


def _env(**extra: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), **extra)
    env.pop("WFBRIDGE_THREADS", None) if "WFBRIDGE_THREADS" not in extra else None
    return env


def _run(*args, cwd: Path, fsize: int | None = None, stdin: bytes | None = None,
         env: dict | None = None, timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    p = subprocess.run([sys.executable, "-m", "wfbridge", *map(str, args)], cwd=cwd,
                       input=stdin, capture_output=True, timeout=timeout,
                       preexec_fn=_limits(fsize), env=env or _env())
    assert b"Traceback" not in p.stderr, p.stderr.decode(errors="replace")
    return p


def _err(p: subprocess.CompletedProcess) -> str:
    return p.stderr.decode(errors="replace")


def _big(path: Path, n: int = 200_000) -> Path:
    with open(path, "w") as fh:
        fh.write("".join(f"v {i % 97} {i % 89}.5 {i % 83}\n" for i in range(n)))
        fh.write("".join(f"f {i} {i + 1} {i + 2}\n" for i in range(1, n - 2)))
    return path


def _no_temporaries(folder: Path) -> None:
    assert not [p for p in folder.rglob(".*") if ".wfb-" in p.name], list(folder.rglob(".*"))


# --------------------------------------------------------------------------- 1. inputs are safe


@pytest.mark.parametrize("verb", ["upgrade", "tessellate", "clean"])
def test_output_that_is_the_input_is_refused(tmp_path, verb):
    src = tmp_path / "ff.obj"
    src.write_bytes((SPEC / "cardinal-surface.obj").read_bytes())
    before = src.read_bytes()
    args = [verb, src, "-o", src] if verb == "upgrade" else [verb, src, src]
    p = _run(*args, cwd=tmp_path)
    assert p.returncode == 2 and "OUTPUT_IS_INPUT" in _err(p)
    assert src.read_bytes() == before
    # through a link to it as well
    (tmp_path / "link.obj").symlink_to(src)
    args[-1] = tmp_path / "link.obj"
    assert _run(*args, cwd=tmp_path).returncode == 2 and src.read_bytes() == before


def test_batch_output_folder_inside_an_input_folder_is_refused(tmp_path):
    (tmp_path / "d").mkdir()
    for name in ("a.obj", "b.obj"):
        (tmp_path / "d" / name).write_bytes(CUBE.read_bytes())
    p = _run("batch", "upgrade", "d", "-o", "d", "--no-progress", cwd=tmp_path)
    assert p.returncode == 2 and "OUTPUT_IS_INPUT" in _err(p)
    p = _run("batch", "clean", "d", "-o", "d/out", "--no-progress", cwd=tmp_path)
    assert p.returncode == 2 and not (tmp_path / "d" / "out").exists()
    p = _run("batch", "tessellate", "d/a.obj", "-o", "d", "--no-progress", cwd=tmp_path)
    assert p.returncode == 2 and "OUTPUT_IS_INPUT" in _err(p)
    assert (tmp_path / "d" / "a.obj").read_bytes() == CUBE.read_bytes()


def test_upgrade_in_place_keeps_a_backup(tmp_path):
    legacy = (SPEC / "legacy-bezier-patch-211.obj").read_bytes()
    (tmp_path / "a.obj").write_bytes(legacy)
    p = _run("upgrade", "--in-place", "a.obj", cwd=tmp_path)
    assert p.returncode in (0, 1), _err(p)
    assert (tmp_path / "a.obj.bak").read_bytes() == legacy
    assert (tmp_path / "a.obj").read_bytes() != legacy
    import wfbridge

    wfbridge.read(tmp_path / "a.obj")  # the upgraded file reads strictly
    # --backup-dir, and batch upgrade --in-place with the folder structure kept
    (tmp_path / "src" / "sub").mkdir(parents=True)
    (tmp_path / "bk").mkdir()
    (tmp_path / "src" / "sub" / "b.obj").write_bytes(legacy)
    p = _run("batch", "upgrade", "src", "--in-place", "--backup-dir", "bk", "--no-progress",
             cwd=tmp_path)
    assert p.returncode in (0, 1), _err(p)
    assert (tmp_path / "bk" / "sub" / "b.obj").read_bytes() == legacy
    assert (tmp_path / "src" / "sub" / "b.obj").read_bytes() != legacy
    p = _run("batch", "tessellate", "src", "--in-place", "--no-progress", cwd=tmp_path)
    assert p.returncode == 2 and "upgrade only" in _err(p)


def test_in_place_on_a_full_disk_never_loses_the_original(tmp_path):
    src = _big(tmp_path / "a.obj", 20_000)
    # not in canonical form, so the upgrade rewrites it (a canonical file is left alone)
    src.write_bytes(src.read_bytes().replace(b"\nv ", b"\nv  "))
    before = src.read_bytes()
    p = _run("upgrade", "--in-place", "a.obj", cwd=tmp_path, fsize=len(before) // 2)
    assert p.returncode == 2
    assert src.read_bytes() == before
    _no_temporaries(tmp_path)


def test_upgrade_output_on_a_full_disk_keeps_the_old_file(tmp_path):
    src = _big(tmp_path / "a.obj", 20_000)
    old = b"v 0 0 0\n"
    (tmp_path / "out.obj").write_bytes(old)
    p = _run("upgrade", "a.obj", "-o", "out.obj", cwd=tmp_path, fsize=src.stat().st_size // 2)
    assert p.returncode == 2 and "cannot write" in _err(p) and "Errno" not in _err(p)
    assert (tmp_path / "out.obj").read_bytes() == old
    _no_temporaries(tmp_path)


def test_sigkill_during_upgrade_leaves_the_old_or_the_complete_new_output(tmp_path):
    _big(tmp_path / "a.obj")
    assert _run("upgrade", "a.obj", "-o", "ref.obj", cwd=tmp_path).returncode == 0
    new = (tmp_path / "ref.obj").read_bytes()
    old = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    t0 = time.perf_counter()
    _run("upgrade", "a.obj", "-o", "t.obj", cwd=tmp_path)
    took = time.perf_counter() - t0
    seen = set()
    for k in range(8):
        (tmp_path / "out.obj").write_bytes(old)
        proc = subprocess.Popen([sys.executable, "-m", "wfbridge", "upgrade", "a.obj", "-o",
                                 "out.obj"], cwd=tmp_path, env=_env(),
                                preexec_fn=_limits(None), stderr=subprocess.DEVNULL)
        time.sleep(took * (0.3 + 0.1 * k))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=TIMEOUT)
        got = (tmp_path / "out.obj").read_bytes()
        assert got in (old, new), f"a prefix of {len(got)} bytes after a kill at {k}"
        seen.add(got == new)
    assert seen  # the loop ran


# --------------------------------------------------------------------------- 2. batch


def test_batch_outputs_never_collide_and_keep_folders(tmp_path):
    for rel in ("x/a.obj", "y/a.obj", "a-1.obj"):
        (tmp_path / rel).parent.mkdir(exist_ok=True)
    (tmp_path / "x" / "a.obj").write_text("v 1 0 0\n")
    (tmp_path / "y" / "a.obj").write_text("v 2 0 0\n")
    (tmp_path / "a-1.obj").write_text("v 3 0 0\n")
    p = _run("batch", "upgrade", "x/a.obj", "y/a.obj", "a-1.obj", "-o", "out", "--jobs", "1",
             "--no-progress", "--report", "r.json", cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    files = json.loads((tmp_path / "r.json").read_text())["files"]
    outs = [f["output"] for f in files]
    assert len(set(outs)) == 3
    for f in files:
        first = (tmp_path / f["input"]).read_text().split()[1]
        assert (tmp_path / f["output"]).read_text().split()[1] == first
    # a glob keeps the folders below its literal part
    (tmp_path / "src" / "p" / "q").mkdir(parents=True)
    (tmp_path / "src" / "p" / "q" / "a.obj").write_text("v 4 0 0\n")
    (tmp_path / "src" / "a.obj").write_text("v 5 0 0\n")
    p = _run("batch", "upgrade", "src/**/*.obj", "-o", "g", "--jobs", "1", "--no-progress",
             cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    assert (tmp_path / "g" / "p" / "q" / "a.obj").exists() and (tmp_path / "g" / "a.obj").exists()


def test_batch_failed_files_leave_no_output_and_keep_failed(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    (tmp_path / "in" / "good.obj").write_bytes(CUBE.read_bytes())
    p = _run("batch", "upgrade", "in", "-o", "out", "--jobs", "1", "--no-progress",
             cwd=tmp_path)
    assert p.returncode == 1
    assert (tmp_path / "out" / "good.obj").exists() and not (tmp_path / "out" / "bad.obj").exists()
    p = _run("batch", "upgrade", "in", "-o", "out", "--jobs", "1", "--no-progress",
             "--keep-failed", cwd=tmp_path)
    assert p.returncode == 1 and (tmp_path / "out" / "bad.obj.failed").exists()
    assert not (tmp_path / "out" / "bad.obj").exists()
    _no_temporaries(tmp_path / "out")


def test_batch_killed_leaves_only_complete_outputs_and_skip_existing_redoes_the_rest(tmp_path):
    (tmp_path / "in").mkdir()
    for k in range(6):
        _big(tmp_path / "in" / f"f{k}.obj", 60_000)
    assert _run("upgrade", "in/f0.obj", "-o", "ref.obj", cwd=tmp_path).returncode == 0
    ref = (tmp_path / "ref.obj").read_bytes()
    proc = subprocess.Popen([sys.executable, "-m", "wfbridge", "batch", "upgrade", "in", "-o",
                             "out", "--jobs", "1", "--no-progress"], cwd=tmp_path, env=_env(),
                            preexec_fn=_limits(None), stderr=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL)
    deadline = time.time() + TIMEOUT
    while time.time() < deadline and not list((tmp_path / "out").glob("f1.obj")):
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=TIMEOUT)
    done = sorted((tmp_path / "out").glob("f*.obj"))
    assert 0 < len(done) < 6
    for out in done:   # every final name holds a complete output
        assert out.read_bytes() == ref
    p = _run("batch", "upgrade", "in", "-o", "out", "--jobs", "1", "--no-progress",
             "--skip-existing", "--report", "r.json", cwd=tmp_path)
    assert p.returncode == 0
    totals = json.loads((tmp_path / "r.json").read_text())["totals"]
    assert totals["skipped"] == len(done) and totals["ok"] == 6 - len(done)
    _no_temporaries(tmp_path / "out")


def test_batch_report_written_after_ctrl_c(tmp_path):
    (tmp_path / "in").mkdir()
    for k in range(30):
        _big(tmp_path / "in" / f"f{k:02d}.obj", 30_000)
    proc = subprocess.Popen([sys.executable, "-m", "wfbridge", "batch", "upgrade", "in", "-o",
                             "out", "--jobs", "1", "--no-progress", "--report", "r.json"],
                            cwd=tmp_path, env=_env(), preexec_fn=_limits(None),
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL)
    deadline = time.time() + TIMEOUT
    while time.time() < deadline and not list((tmp_path / "out").glob("f01.obj")):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert b"Traceback" not in err
    assert proc.returncode == 130
    report = json.loads((tmp_path / "r.json").read_text())
    statuses = [f["status"] for f in report["files"]]
    assert len(statuses) == 30 and "ok" in statuses and "not run" in statuses
    # Ctrl-C stops the run (not only the file at hand), and every output that was
    # written is in the report as written
    written = sorted(p.name for p in (tmp_path / "out").glob("*.obj")
                     if not p.name.startswith("."))
    assert len(written) < 30
    ok = sorted(Path(f["output"]).name for f in report["files"] if f["status"] == "ok")
    assert ok == written, [(f["input"], f["status"], f["details"]) for f in report["files"]
                           if f["status"] != "not run"]
    _no_temporaries(tmp_path / "out")


def test_batch_in_one_process_records_each_file_as_it_ends(tmp_path):
    from wfbridge.converters.batch import run_batch
    (tmp_path / "in").mkdir()
    for k in range(3):
        (tmp_path / "in" / f"f{k}.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    seen = []
    run_batch("upgrade", [str(tmp_path / "in")], tmp_path / "out", jobs=1, progress=False,
              on_result=lambda o: seen.append(len(list((tmp_path / "out").glob("*.obj")))))
    assert seen == [1, 2, 3]


def test_batch_copies_mtl_and_texture_maps(tmp_path):
    src = tmp_path / "src" / "parts"
    (src / "tex").mkdir(parents=True)
    (src / "t.obj").write_text("mtllib mats.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\n"
                               "f 1 2 3\n")
    (src / "mats.mtl").write_text("newmtl red\nKd 1 0 0\nmap_Kd -s 1 1 1 tex/red.png\n")
    (src / "tex" / "red.png").write_bytes(b"\x89PNG")
    p = _run("batch", "upgrade", "src", "-o", "out", "--jobs", "1", "--no-progress",
             "--report", "r.json", cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    out = tmp_path / "out" / "parts"
    assert (out / "mats.mtl").read_bytes() == (src / "mats.mtl").read_bytes()
    assert (out / "tex" / "red.png").read_bytes() == b"\x89PNG"
    files = json.loads((tmp_path / "r.json").read_text())["files"]
    assert files[0]["details"]["copied"] == ["mats.mtl", "tex/red.png"]
    # a .mtl that is not there is a located warning with its code, never silent
    (src / "t.obj").write_text("mtllib gone.mtl\nv 0 0 0\n")
    p = _run("batch", "upgrade", "src", "-o", "out2", "--jobs", "1", "--no-progress",
             "--report", "r2.json", cwd=tmp_path)
    (entry,) = json.loads((tmp_path / "r2.json").read_text())["files"]
    assert [d["code"] for d in entry["diagnostics"] if d["code"] == 817] == [817]


# --------------------------------------------------------------------------- 3. exit codes


@pytest.mark.parametrize("args", [
    ["upgrade", CUBE, "-o", "nodir/x.obj"],
    ["export", CUBE, "nodir/x.step"],
    ["tessellate", CUBE, "nodir/x.obj"],
    ["clean", CUBE, "nodir/x.ply"],
    ["export", CUBE, "adir.step"],
    ["tessellate", CUBE, "adir.obj"],
    ["clean", CUBE, "adir.ply"],
    ["upgrade", CUBE, "-o", "/dev/full"],
])
def test_unwritable_output_is_2_everywhere(tmp_path, args):
    for name in ("adir.step", "adir.obj", "adir.ply"):
        (tmp_path / name).mkdir()
    p = _run(*args, cwd=tmp_path)
    assert p.returncode == 2 and "FILE_UNWRITABLE" in _err(p)
    assert "Errno" not in _err(p) and "IFSelect" not in _err(p)


@pytest.mark.parametrize("args", [
    ["export", "--sew-tolerance", "-1", CUBE, "x.step"],
    ["export", "--sew-tolerance", "nan", CUBE, "x.step"],
    ["clean", "--merge-tolerance", "nan", CUBE, "x.ply"],
    ["clean", "--max-hole-size", "0", CUBE, "x.ply"],
    ["clean", "--skip-clean-step", "bogus", CUBE, "x.ply"],
    ["tessellate", "--stech", "bogus 1", CUBE, "x.obj"],
    ["batch", "upgrade", CUBE, "-o", "o", "--jobs", "-3"],
    ["batch", "tessellate", CUBE, "-o", "o", "--format", ""],
    ["batch", "clean", CUBE, "-o", "o", "--skip-step", "bogus"],
    ["batch", "tessellate", CUBE, "-o", "o", "--stech", "bogus"],
    ["batch", "upgrade", CUBE],
    ["check", "--root", "nowhere", CUBE],
    ["batch", "upgrade", CUBE, "-o", "o", "--root", "nowhere"],
])
def test_bad_option_values_are_refused_before_any_file(tmp_path, args):
    p = _run(*args, cwd=tmp_path)
    assert p.returncode == 2, _err(p)
    assert list(tmp_path.iterdir()) == []  # nothing written, no output folder made


# --------------------------------------------------------------------------- 4. no tracebacks


def test_nul_bytes_in_paths_are_usage_errors(capsys):
    from wfbridge.cli import main

    assert main(["check", "a\x00b.obj"]) == 2
    assert main(["upgrade", str(CUBE), "-o", "x\x00.obj"]) == 2
    assert main(["batch", "upgrade", str(CUBE), "-o", "o", "--report", "r\x00"]) == 2
    assert "NUL" in capsys.readouterr().err


def test_bad_wfbridge_threads_is_a_warning(tmp_path):
    p = _run("check", CUBE, cwd=tmp_path, env=_env(WFBRIDGE_THREADS="abc"))
    assert p.returncode == 0 and "WFBRIDGE_THREADS" in _err(p)


@pytest.mark.parametrize("report", [".", "/dev/full"])
def test_bad_report_path_is_refused_up_front(tmp_path, report):
    p = _run("batch", "upgrade", CUBE, "-o", "o", "--no-progress", "--report", report,
             cwd=tmp_path)
    assert p.returncode == 2 and "cannot write the report" in _err(p)
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_a_clear_error_soon(tmp_path):
    # "soon" is dask's own connect deadline set to Limits.scheduler_connect_seconds (5 s;
    # dask's default is 30 s): its message says after how long it gave up, so the bound
    # is read from the run, not timed. The run took 6-7 s here; TIMEOUT is the safety net.
    pytest.importorskip("dask.distributed", reason="the cluster extra (dask) is missing")
    from wfbridge.limits import DEFAULT_LIMITS

    p = _run("batch", "upgrade", CUBE, "-o", "o", "--no-progress", "--scheduler",
             "tcp://127.0.0.1:1", cwd=tmp_path)
    seconds = f"{DEFAULT_LIMITS.scheduler_connect_seconds:g} s"
    assert p.returncode == 2 and "cannot reach the dask scheduler" in _err(p)
    assert f"within {seconds} (Limits.scheduler_connect_seconds)" in _err(p), _err(p)
    assert f"after {seconds}" in _err(p), _err(p)      # dask's deadline was that one


def test_scheduler_connect_deadline_is_the_limits_field(monkeypatch):
    # the connect deadline handed to dask while the client is made, without a network
    pytest.importorskip("dask.distributed", reason="the cluster extra (dask) is missing")
    import dask

    from wfbridge.converters import batch
    from wfbridge.converters.jobs import OptionError
    from wfbridge.limits import DEFAULT_LIMITS

    seen = []

    def unreachable(jobs, scheduler):
        seen.append((scheduler, dask.config.get("distributed.comm.timeouts.connect")))
        raise OSError("Timed out trying to connect")

    monkeypatch.setattr(batch, "executor", unreachable)
    with pytest.raises(OptionError, match="Limits.scheduler_connect_seconds"):
        batch._connect(1, "tcp://127.0.0.1:1")
    assert seen == [("tcp://127.0.0.1:1", f"{DEFAULT_LIMITS.scheduler_connect_seconds}s")]


def test_batch_summary_never_cuts_a_word():
    from wfbridge.converters.batch import BatchResult

    msg = "word " * 40 + "end"
    res = BatchResult("upgrade", [{"input": "a.obj", "output": None, "status": "failed",
                                   "error": msg}])
    line = res.summary().splitlines()[-1]
    assert line.endswith("word...") and "wor..." not in line
    assert len(line.split("  ", 2)[-1]) <= 100


@pytest.mark.parametrize("make", ["fifo", "zero", "dir"])
def test_main_inputs_are_regular_files(tmp_path, make):
    target = tmp_path / "x.obj"
    if make == "fifo":
        os.mkfifo(target)
    elif make == "zero":
        target.symlink_to("/dev/zero")
    else:
        target.mkdir()
    for args in (["check", target], ["info", target], ["upgrade", target],
                 ["tessellate", target, "o.obj"], ["clean", target, "o.ply"],
                 ["export", target, "o.step"]):
        p = _run(*args, cwd=tmp_path)       # 1-3 s each here; TIMEOUT is the net
        assert p.returncode == 2 and "Errno" not in _err(p), (args, _err(p))
        assert not (tmp_path / args[-1]).is_file() or args[-1] == target


# --------------------------------------------------------------------------- 5. many inputs


def test_check_and_info_on_folders_globs_and_stdin(tmp_path):
    (tmp_path / "d" / "e").mkdir(parents=True)
    (tmp_path / "d" / "a.obj").write_bytes(CUBE.read_bytes())
    (tmp_path / "d" / "e" / "b.obj").write_text("v 0 0 0\nf 1 2 3\n")
    p = _run("check", "d", cwd=tmp_path)
    assert p.returncode == 1 and b"2 file(s): 1 error(s)" in p.stdout
    p = _run("check", "d/**/*.obj", cwd=tmp_path)
    assert p.returncode == 1 and b"2 file(s)" in p.stdout
    p = _run("check", "-", cwd=tmp_path, stdin=CUBE.read_bytes())
    assert p.returncode == 0 and b"1 file(s): 0 error(s)" in p.stdout
    p = _run("check", "-", cwd=tmp_path, stdin=b"v 0 0 0\nf 1 2 3\n")
    assert p.returncode == 1 and b"<stdin>:2:" in p.stdout
    p = _run("info", "d", "-", cwd=tmp_path, stdin=CUBE.read_bytes())
    assert p.returncode == 1 and p.stdout.count(b"diagnostics:") == 3


def test_check_json_quiet_and_missing(tmp_path):
    (tmp_path / "w.obj").write_text("v 0 0 0\nbevel on\n")
    p = _run("check", "--json", "w.obj", cwd=tmp_path)
    loud = json.loads(p.stdout)
    p = _run("check", "-q", "--json", "w.obj", cwd=tmp_path)
    quiet = json.loads(p.stdout)
    assert all(d["severity"] != "warning" for f in quiet["files"] for d in f["diagnostics"])
    assert len(quiet["files"][0]["diagnostics"]) <= len(loud["files"][0]["diagnostics"])
    p = _run("check", "--json", "nope.obj", cwd=tmp_path)
    got = json.loads(p.stdout)
    assert p.returncode == 2 and got["summary"]["errors"] == 1
    assert got["files"][0]["readable"] is False and got["files"][0]["diagnostics"]


def test_upgrade_many_files(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    for name in ("a.obj", "b.obj"):
        (tmp_path / "in" / name).write_bytes((SPEC / "legacy-bezier-patch-211.obj").read_bytes())
    p = _run("upgrade", "in", "-o", "out", cwd=tmp_path)
    assert p.returncode in (0, 1), _err(p)
    assert sorted(f.name for f in (tmp_path / "out").iterdir()) == ["a.obj", "b.obj"]
    p = _run("upgrade", "in/a.obj", "in/b.obj", cwd=tmp_path)
    assert p.returncode == 2 and "-o DIR" in _err(p)


# --------------------------------------------------------------------------- 6. help


def test_help_has_descriptions_defaults_extras_and_exit_codes():
    import argparse

    from wfbridge.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    for name, parser in sub.choices.items():
        text = parser.format_help()
        assert parser.description and "exit codes: 0" in text and "needs:" in text, name
        for action in parser._actions:
            if not action.option_strings or action.help in (None, argparse.SUPPRESS):
                continue
            if action.option_strings[0] in ("-h", "--version"):
                continue
            assert "default" in action.help, (name, action.option_strings)


def test_terminal_escapes_from_a_file_never_reach_the_terminal(tmp_path):
    (tmp_path / "e.obj").write_bytes(b"v 0 0 0\ncall \x1b[31mx.obj\n")
    p = _run("check", "e.obj", cwd=tmp_path)
    assert p.returncode == 1 and b"\x1b" not in p.stdout + p.stderr
    assert b"\\x1b[31mx.obj" in p.stdout + p.stderr


def test_a_name_the_writer_refuses_is_no_traceback(tmp_path):
    # found by the fuzz run: the lenient reader keeps a group name with \x1e (white
    # space to Python) that the OBJ writer refuses with a ValueError
    (tmp_path / "w.obj").write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\ng a\x1eb\nf 1 2 3\n")
    p = _run("tessellate", "w.obj", "out.obj", cwd=tmp_path)
    assert p.returncode in (0, 1), _err(p)
    if p.returncode == 1:
        assert not (tmp_path / "out.obj").exists()


def test_sweep_removes_nested_temporaries_of_a_killed_run(tmp_path):
    """A job writes its temporary output through an atomic write of its own, so a kill
    can leave ``.f.obj.wfb-X.obj`` and ``..f.obj.wfb-X.obj.wfb-Y.obj``: both go; the
    temporaries of other outputs and ordinary hidden files stay."""
    from wfbridge.converters.batch.files import sweep_temporaries
    gone = [".f.obj.wfb-ab12.obj", "..f.obj.wfb-ab12.obj.wfb-cd34.obj"]
    kept = [".g.obj.wfb-ab12.obj", ".f.obj", "f.obj", ".xf.obj.wfb-1.obj"]
    for name in gone + kept:
        (tmp_path / name).write_text("x")
    sweep_temporaries(str(tmp_path / "f.obj"))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept)


def test_output_renamed_as_ctrl_c_lands_is_reported_written(tmp_path):
    """Ctrl-C between a file's rename into place and its record: the report lists it
    ok (with a note), not as not run; an output older than the run stays not run."""
    from wfbridge.converters.batch import _written_when_interrupted
    old, new = tmp_path / "old.obj", tmp_path / "new.obj"
    old.write_text("x")
    os.utime(old, ns=(1_000_000_000, 1_000_000_000))
    started = time.time_ns() - 1
    new.write_text("x")
    outcomes = [None, None, None]
    todo = [(0, "a.obj", str(old)), (1, "b.obj", str(new)), (2, "c.obj", str(tmp_path / "no"))]
    _written_when_interrupted(outcomes, todo, started - 20_000_000)
    assert outcomes[0] is None and outcomes[2] is None
    assert outcomes[1]["status"] == "ok" and "interrupted" in outcomes[1]["details"]
