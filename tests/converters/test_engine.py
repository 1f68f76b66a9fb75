"""The engine boundary (converters/engine.py, docs/cli.md "Engines"): engine work in a
supervised child process; a crash, a timeout or running out of memory is one coded
diagnostic at the input's path, never the caller's death."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from tests.helpers import ROOT
from wfbridge.converters import engine
from wfbridge.diagnostics import Code, ConversionError, Report, make_error
from wfbridge.limits import DEFAULT_LIMITS

pytestmark = pytest.mark.skipif(not engine.can_isolate(), reason="no fork on this platform")

HOSTILE = ROOT / "corpus" / "hostile"
CRASH_STEP = HOSTILE / "duplicated-entity-line.step"
MANIFEST = json.loads((HOSTILE / "manifest.json").read_text())


def _double(x, *, k=2):
    return [x * k, os.getpid()]


def _segfault():
    os.kill(os.getpid(), signal.SIGSEGV)


def _abort():
    os.abort()


def _sleep_with_a_grandchild(pidfile):
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    Path(pidfile).write_text(str(proc.pid))
    time.sleep(600)


def _allocate(gib):
    import numpy as np

    return np.ones(int(gib * 2**30) // 8).sum()


def _spin():
    while True:
        pass


def _raise_coded(report=None):
    if report is not None:
        report.warning(Code.BREP_SEW, "found before the failure")
    raise make_error(Code.BREP_WRITE_FAILED, "the writer said no", cls=ConversionError)


def _unpicklable():
    return lambda: None


def test_result_comes_back_from_another_process():
    value, pid = engine.run(_double, 21, k=2, path="x.obj")
    assert value == 42 and pid != os.getpid()


def test_in_process_runs_here():
    _, pid = engine.run(_double, 1, in_process=True)
    assert pid == os.getpid()


def test_environment_switch_runs_here(monkeypatch):
    monkeypatch.setenv(engine.IN_PROCESS_ENV, "1")
    _, pid = engine.run(_double, 1)
    assert pid == os.getpid()


@pytest.mark.parametrize("func, name", [(_segfault, "SIGSEGV"), (_abort, "SIGABRT")])
def test_a_crash_is_a_coded_error_naming_the_signal(func, name):
    with pytest.raises(engine.EngineError) as info:
        engine.run(func, path="parts/a.step", what="import")
    d = info.value.diagnostic
    assert d.code is Code.ENGINE_CRASHED and d.location.path == "parts/a.step"
    assert name in d.message and "import" in d.message


def test_a_timeout_stops_the_child_and_what_it_started(tmp_path):
    # the child sleeps 600 s, so the 1 s budget always runs out; the pid file it writes
    # first took 15-50 ms here (fork, then Popen) on the 2 cores under a load of 5
    pidfile = tmp_path / "pid"
    limits = replace(DEFAULT_LIMITS, engine_seconds=1.0)
    with pytest.raises(engine.EngineError) as info:
        engine.run(_sleep_with_a_grandchild, str(pidfile), path="a.obj", limits=limits)
    assert info.value.diagnostic.code is Code.ENGINE_TIMEOUT
    assert "engine_seconds" in info.value.diagnostic.message
    grandchild = int(pidfile.read_text())
    for _ in range(200):  # the group was sent SIGKILL; give the kernel a moment
        try:
            os.kill(grandchild, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{grandchild}/stat") as fh:
            if fh.read().split()[2] == "Z":  # a zombie of init's is gone for good
                break
        time.sleep(0.05)
    else:
        pytest.fail("the grandchild outlived the timeout")


def test_cpu_time_is_bounded():
    limits = replace(DEFAULT_LIMITS, engine_cpu_seconds=1.0)
    with pytest.raises(engine.EngineError) as info:
        engine.run(_spin, path="a.obj", limits=limits)
    assert info.value.diagnostic.code is Code.ENGINE_TIMEOUT
    assert "engine_cpu_seconds" in info.value.diagnostic.message


def test_address_space_is_bounded():
    limits = replace(DEFAULT_LIMITS, engine_memory_bytes=1 << 30)
    with pytest.raises(engine.EngineError) as info:
        engine.run(_allocate, 4, path="a.obj", limits=limits)
    assert info.value.diagnostic.code is Code.ENGINE_OUT_OF_MEMORY
    assert "engine_memory_bytes" in info.value.diagnostic.message
    assert engine.run(_allocate, 0.01, limits=limits) > 0  # the same work, smaller, runs


def test_the_work_s_own_error_comes_back_with_its_diagnostics():
    report = Report()
    with pytest.raises(ConversionError) as info:
        engine.run_reported(_raise_coded, report=report, path="a.obj")
    assert info.value.diagnostic.code is Code.BREP_WRITE_FAILED
    assert [d.code for d in report] == [Code.BREP_SEW]


def test_a_result_that_cannot_be_passed_back_is_coded():
    with pytest.raises(engine.EngineError) as info:
        engine.run(_unpicklable, path="a.obj")
    assert info.value.diagnostic.code is Code.ENGINE_FAILED


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "wfbridge", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("verb", ["import", "render"])
def test_a_step_file_that_crashes_occt_is_one_diagnostic(verb, tmp_path):
    pytest.importorskip("OCP")
    if verb == "render":
        pytest.importorskip("vtk")
    out = tmp_path / ("out.obj" if verb == "import" else "out.png")
    res = _cli(verb, CRASH_STEP, out, cwd=tmp_path)
    expected = MANIFEST["files"]["duplicated-entity-line.step"]["result"][verb]
    assert res.returncode == expected["exit"], res.stderr
    assert "ENGINE_CRASHED(701)" in res.stderr and "SIGSEGV" in res.stderr
    assert str(CRASH_STEP) in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_a_batch_goes_on_past_a_crash_and_writes_its_report_and_page(tmp_path):
    pytest.importorskip("OCP")
    pytest.importorskip("vtk")
    inputs = tmp_path / "in"
    inputs.mkdir()
    good = ROOT / "corpus" / "spec" / "trimmed-nurbs.obj"
    step = tmp_path / "good.step"
    assert _cli("export", good, step, cwd=tmp_path).returncode == 0
    (inputs / "a.step").write_bytes(step.read_bytes())
    (inputs / "b.step").write_bytes(CRASH_STEP.read_bytes())
    (inputs / "c.step").write_bytes(step.read_bytes())
    res = _cli("batch", "import", inputs, "-o", tmp_path / "out", "--jobs", "1",
               "--html", tmp_path / "page.html", "--report", tmp_path / "rep.json",
               "--no-progress", cwd=tmp_path)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    rep = json.loads((tmp_path / "rep.json").read_text())
    status = {Path(o["input"]).name: (o["status"], o["code"]) for o in rep["files"]}
    assert status == {"a.step": ("ok", None), "b.step": ("failed", 701),
                      "c.step": ("ok", None)}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.obj", "c.obj"]
    page = (tmp_path / "page.html").read_text()
    assert "ENGINE_CRASHED" in page and page.count("data:image/png;base64,") >= 4


def test_the_job_s_report_reaches_the_caller(tmp_path):
    from wfbridge.converters import jobs

    src = ROOT / "corpus" / "diagnostics" / "402-loop-gap.obj"
    report = Report()
    res = engine.run_job(jobs.upgrade, str(src), str(tmp_path / "o.obj"), {}, report)
    assert res["report"] is report and Code.LOOP_GAP in report.codes()
    assert (tmp_path / "o.obj").stat().st_size > 0


def _burn(seconds):
    import resource

    def used():
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime

    start = used()
    while used() - start < seconds:
        pass
    return os.getpid()


def test_a_server_child_runs_many_calls_and_is_replaced_after_a_crash():
    limits = replace(DEFAULT_LIMITS, engine_seconds=300.0)  # its own server
    try:
        first = engine.run(_double, 1, limits=limits, reuse=True)[1]
        assert engine.run(_double, 2, limits=limits, reuse=True) == [4, first]
        assert first != os.getpid()
        with pytest.raises(engine.EngineError) as info:
            engine.run(_segfault, path="b.step", limits=limits, reuse=True)
        assert info.value.diagnostic.code is Code.ENGINE_CRASHED
        assert "SIGSEGV" in info.value.diagnostic.message
        again = engine.run(_double, 3, limits=limits, reuse=True)
        assert again[0] == 6 and again[1] != first
    finally:
        engine.stop_servers()


def test_a_server_child_gives_each_call_its_own_cpu_time():
    limits = replace(DEFAULT_LIMITS, engine_cpu_seconds=2.0, engine_seconds=301.0)
    try:
        pid = engine.run(_burn, 1.2, limits=limits, reuse=True)
        assert engine.run(_burn, 1.2, limits=limits, reuse=True) == pid  # 2.4 s in all
        with pytest.raises(engine.EngineError) as info:
            engine.run(_spin, path="a.obj", limits=limits, reuse=True)
        assert info.value.diagnostic.code is Code.ENGINE_TIMEOUT
        assert engine.run(_double, 1, limits=limits, reuse=True)[1] != pid
    finally:
        engine.stop_servers()


def test_a_server_child_that_hangs_is_stopped():
    limits = replace(DEFAULT_LIMITS, engine_seconds=1.0)
    try:
        with pytest.raises(engine.EngineError) as info:
            engine.run(time.sleep, 600, path="a.obj", limits=limits, reuse=True)
        assert info.value.diagnostic.code is Code.ENGINE_TIMEOUT
        assert engine.run(_double, 5, limits=limits, reuse=True)[0] == 10
    finally:
        engine.stop_servers()


def test_unpicklable_work_still_runs_apart_with_reuse():
    assert engine.run(lambda: os.getpid(), reuse=True) != os.getpid()


def test_every_preload_entry_names_a_module_of_wfbridge_or_an_engine():
    """preload() leaves out what it cannot import (the work reports a missing extra),
    so a stale name (a module renamed or removed) would go unnoticed: each wfbridge
    entry must import, and its ``:function`` exist."""
    import importlib

    for job, entries in engine.PRELOAD.items():
        for entry in entries:
            name, _, call = entry.partition(":")
            if name.startswith("wfbridge."):
                mod = importlib.import_module(name)
                assert not call or callable(getattr(mod, call, None)), (job, entry)
            else:
                assert not call and name.isidentifier(), (job, entry)  # an engine package


def test_preload_loads_the_ocp_names_of_a_cad_job():
    pytest.importorskip("OCP")
    code = ("import sys\nfrom wfbridge.converters import engine, ocp\n"
            "print(ocp.ocp.cache_info().currsize, 'OCP.XCAFDoc' in sys.modules)\n"
            "engine.preload(engine.PRELOAD['import'])\n"
            "print(ocp.ocp.cache_info().currsize, 'OCP.XCAFDoc' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split("\n")
    assert out[:2] == ["0 False", "1 True"]


def _write_then_die(path):
    from wfbridge.atomic import atomic_open

    with atomic_open(path, "w") as fh:  # the child's own temporary of the caller's
        fh.write("half")
        fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.parametrize("reuse", [False, True])
def test_a_child_killed_while_writing_leaves_no_temporary(tmp_path, reuse):
    from wfbridge.atomic import atomic_path

    target = tmp_path / "out.obj"
    with pytest.raises(engine.EngineError):
        with atomic_path(target) as tmp:
            engine.run(_write_then_die, tmp, path="in.obj", reuse=reuse)
    engine.stop_servers()
    assert sorted(p.name for p in tmp_path.iterdir()) == []
