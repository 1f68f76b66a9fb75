"""Batch runner: folders and globs, worker processes, failures, report, dask executor."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge.converters import batch as B
from wfbridge.diagnostics import ObjFileError


def make_tree(root: Path, n: int) -> list[Path]:
    """n corpus-derived OBJ files in nested folders (the spec examples that read
    cleanly, copied round-robin, some with an extra comment line)."""
    sources = []
    for f in sorted(SPEC.glob("*.obj")):
        try:
            wfbridge.read(f)
        except wfbridge.WfbridgeError:
            continue
        sources.append(f)
    out = []
    for k in range(n):
        src = sources[k % len(sources)]
        d = root / f"set{k % 4}" / ("deep" if k % 3 == 0 else "")
        d.mkdir(parents=True, exist_ok=True)
        dst = d / f"{k:03d}-{src.name}"
        text = src.read_text()
        if k % 5 == 0:
            text = f"# batch copy {k}\n" + text
        dst.write_text(text)
        if src.name.startswith("cube-materials") or "master" in text:
            shutil.copy(SPEC / "master.mtl", d / "master.mtl")
        out.append(dst)
    return out


def test_expand_inputs(tmp_path):
    files = make_tree(tmp_path / "in", 12)
    (tmp_path / "in" / "notes.txt").write_text("not an obj")
    got = B.expand_inputs([tmp_path / "in", str(files[0]), str(tmp_path / "in" / "set1" / "*.obj")])
    paths = [p for p, _ in got]
    assert len(paths) == 12 and len(set(paths)) == 12          # no duplicates, no .txt
    stems = [s for _, s in got]
    assert any("/" in s for s in stems)                        # folder structure kept
    assert len(set(stems)) == len(stems)


def test_batch_200_files_two_workers_with_failure_midway(tmp_path):
    files = make_tree(tmp_path / "in", 204)
    victim_gone, victim_bad = files[150], files[170]
    seen = []

    def on_result(outcome):
        seen.append(outcome)
        if len(seen) == 1:                          # the batch is running: break two files
            victim_gone.unlink()
            victim_bad.write_text("v 0 0 0\nf 1 2 3\n")

    stream = io.StringIO()
    report = tmp_path / "report.json"
    res = B.run_batch("upgrade", [str(tmp_path / "in")], tmp_path / "out", jobs=2,
                      report_path=report, progress=stream, on_result=on_result)
    assert res.workers == 2
    t = res.totals
    assert t["total"] == 204 and t["failed"] == 2 and t["ok"] == 202
    assert res.exit_code == 1
    data = json.loads(report.read_text())
    assert data["totals"] == t and len(data["files"]) == 204
    by_input = {o["input"]: o for o in data["files"]}
    gone = by_input[str(victim_gone)]
    bad = by_input[str(victim_bad)]
    assert gone["status"] == "failed" and gone["code"] == int(wfbridge.Code.FILE_UNREADABLE)
    assert bad["status"] == "failed" and bad["code"] == int(wfbridge.Code.REF_OUT_OF_RANGE)
    assert bad["diagnostics"] and bad["diagnostics"][0]["code"] == 202
    ok = [o for o in data["files"] if o["status"] == "ok"]
    assert all(Path(o["output"]).is_file() for o in ok)
    # outputs are readable OBJ 3.0
    wfbridge.read(ok[0]["output"])
    assert "204/204" in stream.getvalue() and "ETA" in stream.getvalue()
    text = res.summary()
    assert "failed" in text and victim_bad.name in text
    # a second run skips what exists (the deleted file is no longer found)
    again = B.run_batch("upgrade", [str(tmp_path / "in")], tmp_path / "out", jobs=2,
                        skip_existing=True)
    assert again.totals == {"ok": 0, "failed": 1, "skipped": 202, "total": 203}


def test_batch_tessellate_and_clean_inline(tmp_path):
    pytest.importorskip("pythoncdt")
    pytest.importorskip("pymeshlab")
    srcs = [SPEC / n for n in ("trimmed-nurbs.obj", "cube-negative-refs.obj",
                               "merge-group.obj")]
    res = B.run_batch("tessellate", [str(p) for p in srcs], tmp_path / "t", jobs=1,
                      options={"stech": "cparma 2 2"})
    assert res.totals["ok"] == 3 and res.exit_code == 0
    res = B.run_batch("clean", [str(tmp_path / "t")], tmp_path / "c", jobs=1,
                      options={"format": "ply"})
    assert res.totals["ok"] == 3
    details = {Path(o["input"]).stem: o["details"] for o in res.outcomes}
    assert details["cube-negative-refs"]["manifold"] is True
    assert all(Path(o["output"]).suffix == ".ply" for o in res.outcomes)


def test_batch_missing_input_and_unknown_job(tmp_path):
    res = B.run_batch("upgrade", [str(tmp_path / "nope.obj")], tmp_path / "o", jobs=1)
    assert res.totals["failed"] == 1 and res.exit_code == 1
    with pytest.raises(ValueError) as info:
        B.run_batch("polish", [], tmp_path)
    assert info.value.code == wfbridge.Code.OPTION_INVALID
    with pytest.raises(ValueError) as info:
        B.run_batch("clean", [], tmp_path, options={"skip": ["bogus"]})
    assert info.value.code == wfbridge.Code.OPTION_INVALID


def test_batch_scheduler_without_dask_is_extra_missing(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import raises ImportError
    with pytest.raises(wfbridge.MissingExtraError) as info:
        B.run_batch("upgrade", [str(SPEC / "cube.obj")], tmp_path, scheduler="local")
    assert info.value.code == wfbridge.Code.EXTRA_MISSING


def test_batch_export_job(tmp_path):
    pytest.importorskip("OCP")
    step = pytest.importorskip("wfbridge.converters.cadexport.step")
    assert hasattr(step, "export")
    res = B.run_batch("export", [str(SPEC / "cube.obj"), str(SPEC / "two-trim-regions.obj")],
                      tmp_path / "s", jobs=1)
    assert res.totals["ok"] == 2, res.summary()
    assert all(Path(o["output"]).read_text().startswith("ISO-10303-21") for o in res.outcomes)


def test_batch_on_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    files = make_tree(tmp_path / "in", 20)
    files[3].write_text("f 1 2 3\n")
    with distributed.LocalCluster(processes=False, n_workers=2, threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = B.run_batch("upgrade", [str(tmp_path / "in")], tmp_path / "out",
                          scheduler=client, report_path=tmp_path / "r.json")
    assert res.totals["ok"] == 19 and res.totals["failed"] == 1
    assert res.scheduler and res.workers == 2
    assert json.loads((tmp_path / "r.json").read_text())["totals"]["failed"] == 1


def test_main_batch_cli(tmp_path, capsys):
    from wfbridge.cli import main

    files = make_tree(tmp_path / "in", 6)
    files[2].write_text("f 1 2 3\n")
    rc = main(["batch", "upgrade", str(tmp_path / "in"), "-o", str(tmp_path / "out"),
               "--jobs", "1", "--report", str(tmp_path / "r.json"), "--no-progress"])
    assert rc == 1
    out = capsys.readouterr().out
    assert "failed" in out and files[2].name in out
    assert json.loads((tmp_path / "r.json").read_text())["totals"]["ok"] == 5
    assert main(["batch", "polish", "x", "-o", "y"]) == 2


def test_distinct_stems_never_collide(tmp_path):
    from wfbridge.converters.batch.files import distinct_stems

    files = [("x/a.obj", "a"), ("y/a.obj", "a"), ("a-1.obj", "a-1"), ("z/A.obj", "A"),
             ("m/b.obj", "b"), ("m/b.ply", "b")]
    stems = [s for _, s in distinct_stems(files)]
    assert len({s.casefold() for s in stems}) == len(stems)
    assert stems[:3] == ["x/a", "y/a", "a-1"] and stems[3].casefold() == "z/a"
    assert stems[4:] == ["b", "b.ply"]
    # the last resort is the first free number, checked against every stem in use
    same = [("p/q.obj", "q"), ("p/q.obj2", "q"), ("q-1.obj", "q-1")]
    assert [s for _, s in distinct_stems(same)] == ["q", "q.obj2", "q-1"]


def test_shorten_cuts_at_a_word():
    from wfbridge.converters.batch.files import shorten

    assert shorten("short", 10) == "short"
    text = "alpha beta gamma delta"
    assert shorten(text, 15) == "alpha beta..."
    assert all(len(shorten(text, w)) <= max(w, 4) for w in range(4, 30))


def test_run_batch_refuses_bad_settings_before_any_file(tmp_path):
    src = tmp_path / "a.obj"
    src.write_bytes((SPEC / "cube.obj").read_bytes())
    for kwargs in ({"jobs": 0}, {"jobs": -3}, {"suffix": "."}, {"in_place": True}):
        with pytest.raises(ValueError):
            B.run_batch("tessellate" if kwargs.get("in_place") else "upgrade", [str(src)],
                        tmp_path / "o", **kwargs)
    with pytest.raises(ObjFileError):
        B.run_batch("upgrade", [str(tmp_path)], tmp_path / "o")  # inside the input
    with pytest.raises(ObjFileError):
        B.run_batch("upgrade", [str(src)], tmp_path / "o", report_path=tmp_path)
    assert not (tmp_path / "o").exists()
