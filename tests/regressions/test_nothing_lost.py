"""Issue 23, nothing lost: migrations run twice, links out of the input folder, names
that are inputs or outputs, batches side by side.

Each case is the scenario, then the files' bytes compared. The commands run as
``python -m wfbridge`` in a bounded subprocess (``_run`` of the CLI regressions),
except the property test, which runs them in this process to try many sequences.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers import SPEC
from tests.regressions.test_cli_regressions import _env, _err, _no_temporaries, _run
from wfbridge.diagnostics import Code

LEGACY = (SPEC / "legacy-bezier-patch-211.obj").read_bytes()
CUBE = (SPEC / "cube.obj").read_bytes()      # 3.0, not in the writer's canonical form


def _canonical(data: bytes) -> bytes:
    """What ``upgrade`` writes for ``data`` (a file that needs no upgrade any more)."""
    from wfbridge.converters.jobs import upgrade

    with tempfile.TemporaryDirectory() as d:
        p, out = Path(d) / "x.obj", Path(d) / "y.obj"
        p.write_bytes(data)
        upgrade(str(p), str(out), {})
        return out.read_bytes()


UPGRADED = _canonical(LEGACY)
CANONICAL = _canonical(CUBE)
EDITED = LEGACY.replace(b"\n", b"\n# edited again\n", 1)  # 2.11 once more, other bytes


def _row(summary: str, name: str) -> int:
    """The count of a row of the batch summary table."""
    m = re.search(rf"(?m)^  {name} +(\d+)", summary)
    assert m is not None, summary
    return int(m.group(1))


# --------------------------------------------------------------------------- 1. backups


def test_second_upgrade_in_place_keeps_the_first_backup(tmp_path):
    a = tmp_path / "a.obj"
    a.write_bytes(LEGACY)
    assert _run("upgrade", "a.obj", "--in-place", cwd=tmp_path).returncode == 0
    assert a.read_bytes() == UPGRADED and (tmp_path / "a.obj.bak").read_bytes() == LEGACY
    # the second run: nothing to upgrade, so nothing is rewritten and the backup stays
    st0 = a.stat()
    p = _run("upgrade", "a.obj", "--in-place", cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    assert "the original is" not in _err(p) and "left as it was" in _err(p)
    assert "1 file(s): 0 changed, 1 left as they were, 0 failed" in _err(p)
    assert (tmp_path / "a.obj.bak").read_bytes() == LEGACY
    assert a.read_bytes() == UPGRADED and a.stat().st_mtime_ns == st0.st_mtime_ns
    assert a.stat().st_ino == st0.st_ino
    # the file is 2.11 again (edited): upgraded, its content kept as .bak.1, and the
    # first original still at .bak
    a.write_bytes(EDITED)
    p = _run("upgrade", "a.obj", "--in-place", cwd=tmp_path)
    assert p.returncode == 0 and "the original is a.obj.bak.1" in _err(p), _err(p)
    assert "1 file(s): 1 changed, 0 left as they were, 0 failed" in _err(p)
    assert (tmp_path / "a.obj.bak").read_bytes() == LEGACY
    assert (tmp_path / "a.obj.bak.1").read_bytes() == EDITED
    # --backup-dir: the same rule
    (tmp_path / "bk").mkdir()
    b = tmp_path / "b.obj"
    b.write_bytes(LEGACY)
    for _ in range(2):
        assert _run("upgrade", "b.obj", "--in-place", "--backup-dir", "bk",
                    cwd=tmp_path).returncode == 0
    b.write_bytes(EDITED)
    assert _run("upgrade", "b.obj", "--in-place", "--backup-dir", "bk",
                cwd=tmp_path).returncode == 0
    assert (tmp_path / "bk" / "b.obj").read_bytes() == LEGACY
    assert (tmp_path / "bk" / "b.obj.1").read_bytes() == EDITED
    assert sorted(q.name for q in (tmp_path / "bk").iterdir()) == ["b.obj", "b.obj.1"]
    _no_temporaries(tmp_path)


def test_batch_in_place_twice_keeps_the_originals_and_counts_each_file(tmp_path):
    src = tmp_path / "src"
    (src / "s").mkdir(parents=True)
    (src / "s" / "old.obj").write_bytes(LEGACY)
    (src / "new.obj").write_bytes(CANONICAL)       # already canonical 3.0
    (tmp_path / "bk").mkdir()
    st0 = (src / "new.obj").stat()
    for run in range(2):
        p = _run("batch", "upgrade", "src", "--in-place", "--backup-dir", "bk", "--report",
                 "r.json", "--no-progress", "-j", "1", cwd=tmp_path)
        assert p.returncode == 0, _err(p)
        out = p.stdout.decode()
        report = json.loads((tmp_path / "r.json").read_text())
        files = {Path(o["input"]).name: o for o in report["files"]}
        assert {o["status"] for o in files.values()} == {"ok"}   # the statuses as before
        assert files["new.obj"]["details"]["changed"] is False
        assert "backup" not in files["new.obj"]["details"]
        if run == 0:
            assert files["old.obj"]["details"] == {"changed": True,
                                                   "backup": os.path.join("bk", "s",
                                                                          "old.obj")}
            assert report["totals"]["changed"] == 1 and report["totals"]["unchanged"] == 1
            assert _row(out, "changed") == 1 and _row(out, "unchanged") == 1, out
        else:
            assert files["old.obj"]["details"] == {"changed": False}
            assert report["totals"]["changed"] == 0 and report["totals"]["unchanged"] == 2
            assert _row(out, "changed") == 0 and _row(out, "unchanged") == 2, out
        assert (tmp_path / "bk" / "s" / "old.obj").read_bytes() == LEGACY
        assert (src / "s" / "old.obj").read_bytes() == UPGRADED
        assert (src / "new.obj").read_bytes() == CANONICAL
        assert (src / "new.obj").stat().st_mtime_ns == st0.st_mtime_ns
    assert sorted(str(q.relative_to(tmp_path)) for q in (tmp_path / "bk").rglob("*")) == [
        "bk/s", "bk/s/old.obj"]
    # without --backup-dir, beside each input; a third run after an edit keeps .bak
    (src / "s" / "old.obj").write_bytes(LEGACY)
    for _ in range(2):
        assert _run("batch", "upgrade", "src", "--in-place", "--no-progress", "-j", "1",
                    cwd=tmp_path).returncode == 0
    (src / "s" / "old.obj").write_bytes(EDITED)
    assert _run("batch", "upgrade", "src", "--in-place", "--no-progress", "-j", "1",
                cwd=tmp_path).returncode == 0
    assert (src / "s" / "old.obj.bak").read_bytes() == LEGACY
    assert (src / "s" / "old.obj.bak.1").read_bytes() == EDITED
    assert not (src / "new.obj.bak").exists()
    _no_temporaries(tmp_path)


def test_keep_backup_never_replaces_a_file(tmp_path):
    from wfbridge.atomic import keep_backup

    t = tmp_path / "t.obj"
    names = []
    for k in range(3):
        t.write_bytes(b"v %d 0 0\n" % k)
        names.append(keep_backup(t, tmp_path / "t.obj.bak").name)
    assert names == ["t.obj.bak", "t.obj.bak.1", "t.obj.bak.2"]
    assert [(tmp_path / n).read_bytes() for n in names] == [b"v %d 0 0\n" % k
                                                             for k in range(3)]
    # a dangling link at the backup's name is a name in use, not one to write through
    (tmp_path / "u.obj.bak").symlink_to(tmp_path / "elsewhere")
    assert keep_backup(t, tmp_path / "u.obj.bak").name == "u.obj.bak.1"
    assert not (tmp_path / "elsewhere").exists()


# --------------------------------------------------------------------------- the property

_NAMES = ("src/a.obj", "src/s/b.obj", "src/c.obj", "src/d.obj")
_KINDS = {"legacy": LEGACY, "edited": EDITED, "canonical": CANONICAL, "cube": CUBE}


def _backups(root: Path, rel: str) -> list[Path]:
    """Every backup a run may have made of ``rel``: beside it, or under bak/ by the
    batch's folder structure or by the file's name."""
    f = root / rel
    places = [f.parent / (f.name + ".bak"), root / "bak" / Path(rel).relative_to("src"),
              root / "bak" / f.name]
    found = []
    for place in dict.fromkeys(places):
        found += [q for q in place.parent.glob(place.name + "*")
                  if q.name == place.name or q.name[len(place.name):].lstrip(".").isdigit()
                  and q.name[len(place.name)] == "."]
    return found


def _run_here(*args: str) -> int:
    from wfbridge.cli import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(list(args))


_ACTION = st.one_of(
    st.tuples(st.just("upgrade"), st.sets(st.sampled_from(_NAMES), min_size=1),
              st.booleans()),
    st.tuples(st.just("batch"), st.just(None), st.booleans()),
    st.tuples(st.just("edit"), st.sampled_from(_NAMES), st.sampled_from(sorted(_KINDS))),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kinds=st.tuples(*[st.sampled_from(sorted(_KINDS)) for _ in _NAMES]),
       actions=st.lists(_ACTION, min_size=1, max_size=6))
def test_any_sequence_of_in_place_runs_keeps_every_original(kinds, actions):
    """Any sequence of ``upgrade --in-place`` and ``batch upgrade --in-place`` runs
    (with and without --backup-dir, edits between them) keeps every original: the
    first backup of each file holds the bytes the file had before it was first
    rewritten, forever (without edits: its original); every content a run replaced
    is in one of its backups; a file never rewritten is its original."""
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        (root / "src" / "s").mkdir(parents=True)
        (root / "bak").mkdir()
        must: dict[str, set[bytes]] = {}      # contents that must stay recoverable
        for rel, kind in zip(_NAMES, kinds, strict=True):
            (root / rel).write_bytes(_KINDS[kind])
            must[rel] = {_KINDS[kind]}
        originals = {rel: (root / rel).read_bytes() for rel in _NAMES}
        first: dict[str, tuple[Path, bytes]] = {}
        for verb, what, backup_dir in actions:
            if verb == "edit":  # the user replaces what is there: it was theirs to lose
                kept = {q.read_bytes() for q in _backups(root, what)}
                must[what] = {c for c in must[what] if c in kept} | {_KINDS[backup_dir]}
                (root / what).write_bytes(_KINDS[backup_dir])
                continue
            before = {rel: (root / rel).read_bytes() for rel in _NAMES}
            bk = ["--backup-dir", str(root / "bak")] if backup_dir else []
            if verb == "upgrade":
                code = _run_here("upgrade", "--in-place", *bk,
                                 *[str(root / rel) for rel in sorted(what)])
            else:
                code = _run_here("batch", "upgrade", str(root / "src"), "--in-place", *bk,
                                 "-j", "1", "--in-process", "--no-progress")
            assert code == 0
            for rel in _NAMES:
                found = _backups(root, rel)
                if rel not in first and found:
                    assert len(found) == 1, found
                    first[rel] = (found[0], before[rel])
                if rel in first:   # the first backup is never overwritten
                    assert first[rel][0].read_bytes() == first[rel][1]
                now = {q.read_bytes() for q in found} | {(root / rel).read_bytes()}
                assert must[rel] <= now, rel
                if (root / rel).read_bytes() != before[rel]:   # rewritten: a backup
                    assert before[rel] in now
        if all(a[0] != "edit" for a in actions):
            for rel in _NAMES:
                assert (first[rel][0] if rel in first else root / rel).read_bytes() \
                    == originals[rel]


# --------------------------------------------------------------------------- 2. the root

SQUARE = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"


def _obj(*libs: str) -> bytes:
    return SQUARE + b"".join(b"mtllib %s\n" % lib.encode() for lib in libs) + \
        b"usemtl m\nf 1/1 2/2 3/3 4/4\n"


def _batch_report(tmp_path: Path, *args: str) -> dict[str, dict]:
    p = _run("batch", "upgrade", *args, "-o", "out", "--report", "r.json", "-j", "1",
             "--no-progress", cwd=tmp_path)
    assert p.returncode in (0, 1), _err(p)
    report = json.loads((tmp_path / "r.json").read_text())
    return {Path(o["input"]).name: o for o in report["files"]}


def _warnings(o: dict) -> list[str]:
    return [d["message"] for d in o["diagnostics"] if d["code"] == 817]


def test_links_out_of_the_input_folder_are_not_copied(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.mtl").write_bytes(b"newmtl m\nKd 1 0 0\n# secret\n")
    (outside / "secret.png").write_bytes(b"\x89PNG secret")
    src = tmp_path / "src"
    src.mkdir()
    # an .mtl that is a link out of the folder (relative, absolute, to a system file)
    (src / "rel.mtl").symlink_to("../outside/secret.mtl")
    (src / "abs.mtl").symlink_to(outside / "secret.mtl")
    (src / "sys.mtl").symlink_to("/etc/passwd")
    # a real .mtl whose texture is a link out, and one through a linked folder
    (src / "tex").symlink_to(outside)
    (src / "own.png").write_bytes(b"\x89PNG own")
    (src / "out.png").symlink_to(outside / "secret.png")
    (src / "good.mtl").write_bytes(b"newmtl m\nmap_Kd own.png\nmap_Ka out.png\n"
                                   b"map_Ks tex/secret.png\n")
    (src / "a.obj").write_bytes(_obj("rel.mtl", "abs.mtl", "sys.mtl", "good.mtl"))
    files = _batch_report(tmp_path, "src")
    a = files["a.obj"]
    assert a["status"] == "ok"
    assert a["details"]["copied"] == ["good.mtl", "own.png"]
    out = tmp_path / "out"
    assert sorted(q.name for q in out.iterdir()) == ["a.obj", "good.mtl", "own.png"]
    assert (out / "good.mtl").read_bytes() == (src / "good.mtl").read_bytes()
    assert (out / "own.png").read_bytes() == b"\x89PNG own"
    warned = _warnings(a)
    for name in ("rel.mtl", "abs.mtl", "sys.mtl", "out.png", "tex/secret.png"):
        assert any(w.startswith(name + " resolves to") and "outside the input's root" in w
                   for w in warned), (name, warned)
    assert not [q for q in out.rglob("*") if b"# secret" in q.read_bytes()
                or b"PNG secret" in q.read_bytes()
                or q.read_bytes() == Path("/etc/passwd").read_bytes()]


def test_a_file_found_through_a_link_out_of_the_folder_is_not_read(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "x.obj").write_bytes(LEGACY)
    src = tmp_path / "src"
    src.mkdir()
    (src / "a.obj").write_bytes(LEGACY)
    (src / "alias.obj").symlink_to("a.obj")               # inside: read as usual
    (src / "x.obj").symlink_to(outside / "x.obj")         # outside: refused, coded
    files = _batch_report(tmp_path, "src")
    assert files["a.obj"]["status"] == files["alias.obj"]["status"] == "ok"
    assert files["x.obj"]["status"] == "failed"
    assert files["x.obj"]["code"] == int(Code.INPUT_OUTSIDE_ROOT)
    assert "outside the input folder" in files["x.obj"]["error"]
    assert sorted(q.name for q in (tmp_path / "out").iterdir()) == ["a.obj", "alias.obj"]
    assert (tmp_path / "out" / "a.obj").read_bytes() == UPGRADED
    # named on the command line, the same link is read (links to inputs are fine)
    files = _batch_report(tmp_path, "src/x.obj")
    assert files["x.obj"]["status"] == "ok"
    assert (tmp_path / "out" / "x.obj").read_bytes() == UPGRADED


def test_a_library_that_is_an_input_or_an_output_is_never_copied(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "m.mtl").write_bytes(b"newmtl m\nKd 0 1 0\n")
    (src / "notes.txt").write_bytes(b"newmtl m\n")
    (src / "bin.mtl").write_bytes(b"newmtl m\n\x00\x01\x02")
    (src / "a.obj").write_bytes(_obj("m.mtl"))
    (src / "b.obj").write_bytes(_obj("m.mtl") + b"# b\n")
    (src / "c.obj").write_bytes(_obj("c.obj", "b.obj", "notes.txt", "bin.mtl", "m.mtl"))
    (src / "d.mtl").write_bytes(b"newmtl m\nmap_Kd a.obj\n")     # a texture named a.obj
    (src / "e.obj").write_bytes(_obj("d.mtl"))
    expected = {name: _canonical((src / name).read_bytes())
                for name in ("a.obj", "b.obj", "c.obj", "e.obj")}
    files = _batch_report(tmp_path, "src")
    assert {o["status"] for o in files.values()} == {"ok"}
    out = tmp_path / "out"
    for name, data in expected.items():    # every output is its own upgraded file
        assert (out / name).read_bytes() == data, name
    assert files["c.obj"]["details"]["copied"] == ["m.mtl"]
    warned = _warnings(files["c.obj"])
    assert sum("named like an input or an output" in w for w in warned) == 2, warned
    assert any("notes.txt is not an .mtl file" in w for w in warned), warned
    assert any("bin.mtl is not text" in w for w in warned), warned
    assert files["e.obj"]["details"]["copied"] == ["d.mtl"]
    assert any("a.obj is named like an input or an output" in w
               for w in _warnings(files["e.obj"]))
    assert sorted(q.name for q in out.iterdir()) == ["a.obj", "b.obj", "c.obj", "d.mtl",
                                                     "e.obj", "m.mtl"]


# --------------------------------------------------------------------------- 3. temporaries


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_a_sweep_removes_only_temporaries_whose_owner_is_gone(tmp_path):
    from wfbridge.atomic import _host, _start_time, sweep_stale, temp_prefix

    me = os.getpid()
    host = _host()
    live = temp_prefix("f.obj") + "ab12.obj"                      # this process
    names = {
        live: True,
        f".f.obj.wfb-p{me}_{_start_time(me)}_{host}-new-cd34.obj": True,
        f".f.obj.wfb-p{_dead_pid()}_0_{host}-ef56.obj": False,    # its process ended
        f".f.obj.wfb-p{me}_{(_start_time(me) or 0) + 1}_{host}-gh78.obj": False,  # reused
        f".f.obj.wfb-p{_dead_pid()}_0_{host}x-ij90.obj": True,    # another host: unknown
        ".f.obj.wfb-ab12.obj": False,                             # no owner: an old one
        f"..f.obj.wfb-p{_dead_pid()}_0_{host}-kl12.obj.wfb-p{me}_0_{host}-mn34.obj": True,
        f".g.obj.wfb-p{_dead_pid()}_0_{host}-op56.obj": True,     # another file's
    }
    for name in names:
        (tmp_path / name).write_bytes(b"partial")
    sweep_stale(tmp_path / "f.obj")
    assert sorted(q.name for q in tmp_path.iterdir()) == sorted(
        n for n, kept in names.items() if kept)


def test_a_single_file_command_sweeps_its_own_stale_temporaries(tmp_path):
    from wfbridge.atomic import _host

    (tmp_path / "a.obj").write_bytes(LEGACY)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        stale = f".out.obj.wfb-p{_dead_pid()}_0_{_host()}-ab12.obj"
        live = f".out.obj.wfb-p{sleeper.pid}_0_{_host()}-cd34.obj"
        for name in (stale, live):
            (tmp_path / name).write_bytes(b"partial")
        assert _run("upgrade", "a.obj", "-o", "out.obj", cwd=tmp_path).returncode == 0
        assert (tmp_path / "out.obj").read_bytes() == UPGRADED
        assert not (tmp_path / stale).exists()
        assert (tmp_path / live).read_bytes() == b"partial"
    finally:
        sleeper.kill()
        sleeper.wait()


def test_two_batches_into_one_folder_both_finish(tmp_path):
    """Batch A is stopped (SIGSTOP) with its temporary output in OUT; batch B into the
    same folder, the same output name, runs to the end meanwhile: A's live temporary
    is still there, byte for byte; A then finishes too, and OUT/a.obj is complete."""
    import signal

    from tests.regressions.test_cli_regressions import _big

    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    _big(tmp_path / "one" / "a.obj", 300_000)
    (tmp_path / "two" / "a.obj").write_bytes(LEGACY)
    cmd = [sys.executable, "-m", "wfbridge", "batch", "upgrade", "-o", "out", "-j", "1",
           "--no-progress"]
    # A runs the job in its own process (--in-process), so SIGSTOP stops all of it
    a = subprocess.Popen([*cmd, "--in-process", "one"], cwd=tmp_path, env=_env(),
                         start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        temps: list[Path] = []
        while not temps and a.poll() is None and time.monotonic() < deadline:
            temps = list((tmp_path / "out").glob(".a.obj.wfb-*")) \
                if (tmp_path / "out").is_dir() else []
            time.sleep(0.005)
        os.killpg(a.pid, signal.SIGSTOP)
        assert temps and temps[0].exists(), "batch A ended before it could be stopped"
        before = temps[0].read_bytes()
        b = _run(*cmd[3:], "two", cwd=tmp_path)
        assert b.returncode == 0, _err(b)
        assert (tmp_path / "out" / "a.obj").read_bytes() == UPGRADED   # B's output
        assert temps[0].read_bytes() == before                          # A's, kept
    finally:
        os.killpg(a.pid, signal.SIGCONT)
    out, err = a.communicate(timeout=120)
    assert a.returncode == 0, err.decode(errors="replace")
    assert (tmp_path / "out" / "a.obj").read_bytes() == _canonical(
        (tmp_path / "one" / "a.obj").read_bytes())
    _no_temporaries(tmp_path / "out")


# --------------------------------------------------------------------------- 4. names


def test_case_only_name_clashes_stay_in_their_folder(tmp_path):
    b = tmp_path / "parts" / "b"
    b.mkdir(parents=True)
    upper, lower = LEGACY, EDITED
    (b / "bspline.OBJ").write_bytes(upper)
    (b / "bspline.obj").write_bytes(lower)
    p = _run("batch", "upgrade", "parts", "-o", "out", "-j", "1", "--no-progress",
             cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    out = tmp_path / "out"
    assert sorted(str(q.relative_to(out)) for q in out.rglob("*")) == [
        "b", "b/bspline.obj", "b/bspline.obj.obj"]
    assert (out / "b" / "bspline.obj").read_bytes() == _canonical(upper)
    assert (out / "b" / "bspline.obj.obj").read_bytes() == _canonical(lower)
    # in place with --backup-dir: the backups keep the folder too
    (tmp_path / "bk").mkdir()
    p = _run("batch", "upgrade", "parts", "--in-place", "--backup-dir", "bk", "-j", "1",
             "--no-progress", cwd=tmp_path)
    assert p.returncode == 0, _err(p)
    bk = tmp_path / "bk"
    assert sorted(str(q.relative_to(bk)) for q in bk.rglob("*")) == [
        "b", "b/bspline.OBJ", "b/bspline.obj.obj"]
    assert (bk / "b" / "bspline.OBJ").read_bytes() == upper
    assert (bk / "b" / "bspline.obj.obj").read_bytes() == lower
    assert (b / "bspline.OBJ").read_bytes() == _canonical(upper)
    assert (b / "bspline.obj").read_bytes() == _canonical(lower)


def _unprivileged() -> list[str]:
    """A command prefix under which a read-only folder cannot be written: none for a
    user, ``setpriv`` without the override capabilities for root (which writes any
    folder otherwise)."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("root without setpriv writes any folder: no read-only place to test")
    caps = "-dac_override,-dac_read_search"
    return ["setpriv", f"--bounding-set={caps}", f"--inh-caps={caps}", "--"]


def test_every_output_place_is_checked_before_the_first_file(tmp_path):
    (tmp_path / "a.obj").write_bytes(LEGACY)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    cases = [
        (["batch", "upgrade", "a.obj", "-o", "ro/out"], "the output folder ro/out"),
        (["batch", "upgrade", "a.obj", "-o", "out", "--report", "ro/r.json"],
         "the report ro/r.json"),
        (["batch", "upgrade", "a.obj", "-o", "out", "--html", "ro/r.html",
          "--no-thumbnails"], "the HTML report ro/r.html"),
        (["batch", "upgrade", "a.obj", "--in-place", "--backup-dir", "ro"],
         "the backup folder ro"),
        (["upgrade", "a.obj", "--in-place", "--backup-dir", "ro"], "the backup folder ro"),
    ]
    try:
        for args, place in cases:
            extra = ["--no-progress"] if args[0] == "batch" else []
            p = subprocess.run([*_unprivileged(), sys.executable, "-m", "wfbridge", *args,
                                *extra], cwd=tmp_path, env=_env(), capture_output=True,
                               timeout=120)
            err = p.stderr.decode(errors="replace")
            assert p.returncode == 2, (args, err)
            assert f"cannot write {place}:" in err and "FILE_UNWRITABLE" in err, (args, err)
            assert "Errno" not in err and ".wfb-" not in err and "Traceback" not in err, err
            # nothing ran: the input as it was, no output, no backup, no summary
            assert (tmp_path / "a.obj").read_bytes() == LEGACY
            assert not (tmp_path / "out").exists() and list(ro.iterdir()) == []
            assert b"file(s)" not in p.stdout, p.stdout
    finally:
        ro.chmod(0o755)
