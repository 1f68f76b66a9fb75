"""Atomic outputs: a killed or failing writer leaves the old target or the new one."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from wfbridge.atomic import (
    atomic_open,
    atomic_path,
    refuse_overwrite_of_input,
    replace_with_backup,
    same_file,
)
from wfbridge.diagnostics import Code, ObjFileError


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".wfb-" in p.name)


def test_success_replaces_and_keeps_mode(tmp_path):
    t = tmp_path / "a.obj"
    t.write_text("old\n")
    os.chmod(t, 0o640)
    with atomic_open(t) as fh:
        fh.write("new\n")
        assert t.read_text() == "old\n"  # not before the block ends
    assert t.read_text() == "new\n"
    assert oct(os.stat(t).st_mode & 0o777) == oct(0o640)
    assert _leftovers(tmp_path) == []


def test_new_file_gets_umask_permissions(tmp_path):
    t = tmp_path / "n.obj"
    with atomic_open(t) as fh:
        fh.write("x")
    mask = os.umask(0)
    os.umask(mask)
    assert os.stat(t).st_mode & 0o777 == 0o666 & ~mask


def test_exception_leaves_target_and_no_temporary(tmp_path):
    t = tmp_path / "a.obj"
    t.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_open(t) as fh:
        fh.write("partial")
        raise RuntimeError("boom")
    assert t.read_text() == "old\n"
    assert _leftovers(tmp_path) == []


def test_path_form_keeps_suffix_and_needs_a_file(tmp_path):
    t = tmp_path / "part.step"
    with atomic_path(t) as tmp:
        assert tmp.endswith(".step") and os.path.dirname(tmp) == str(tmp_path)
        with open(tmp, "w") as fh:
            fh.write("ISO-10303-21;")
    assert t.read_text() == "ISO-10303-21;"
    with pytest.raises(ObjFileError) as e, atomic_path(tmp_path / "gone.step") as tmp:
        os.unlink(tmp)  # an engine that wrote nothing
    assert e.value.code == Code.FILE_UNWRITABLE
    assert not (tmp_path / "gone.step").exists()


def test_missing_folder_and_folder_target(tmp_path):
    with pytest.raises(ObjFileError) as e, atomic_open(tmp_path / "no" / "a.obj"):
        pass
    assert e.value.code == Code.FILE_UNWRITABLE and "does not exist" in str(e.value)
    with pytest.raises(ObjFileError) as e, atomic_open(tmp_path):
        pass
    assert e.value.code == Code.FILE_UNWRITABLE


def test_exclusive_mode_refuses_existing(tmp_path):
    t = tmp_path / "a"
    t.write_text("x")
    with pytest.raises(ObjFileError), atomic_open(t, "x"):
        pass
    assert t.read_text() == "x"


_CHILD = textwrap.dedent("""
    import sys, time
    from wfbridge.atomic import atomic_open
    with atomic_open(sys.argv[1]) as fh:
        for i in range(10**6):
            fh.write("v 1 2 3\\n" * 100)
            if i == 20:
                fh.flush(); print("writing", flush=True)
            if i > 20:
                time.sleep(0.01)
""")


def test_sigkill_mid_write_keeps_the_old_content(tmp_path):
    t = tmp_path / "out.obj"
    t.write_text("complete old content\n")
    p = subprocess.Popen([sys.executable, "-c", _CHILD, str(t)], stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().strip() == "writing"
    time.sleep(0.1)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert t.read_text() == "complete old content\n"


def _fsize_limit():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))


def test_full_disk_keeps_the_old_content_and_removes_the_temporary(tmp_path):
    t = tmp_path / "out.obj"
    t.write_text("complete old content\n")
    code = textwrap.dedent("""
        import sys
        from wfbridge.atomic import atomic_open
        try:
            with atomic_open(sys.argv[1]) as fh:
                fh.write("v 1 2 3\\n" * 100000)
        except OSError as exc:
            print("failed", exc.errno)
    """)
    r = subprocess.run([sys.executable, "-c", code, str(t)], capture_output=True, text=True,
                       preexec_fn=_fsize_limit, timeout=60)
    assert r.stdout.startswith("failed"), r.stdout + r.stderr
    assert t.read_text() == "complete old content\n"
    assert _leftovers(tmp_path) == []


def test_refuse_overwrite_of_input(tmp_path):
    a = tmp_path / "a.obj"
    a.write_text("v 0 0 0\n")
    link = tmp_path / "l.obj"
    link.symlink_to(a)
    for out in (a, link, tmp_path / "." / "a.obj"):
        with pytest.raises(ObjFileError) as e:
            refuse_overwrite_of_input(out, [a])
        assert e.value.code == Code.OUTPUT_IS_INPUT
    with pytest.raises(ObjFileError):
        refuse_overwrite_of_input(tmp_path / "sub" / "x.obj", [tmp_path])
    refuse_overwrite_of_input(tmp_path / "b.obj", [a])  # another file is fine
    assert same_file(a, link) and not same_file(a, tmp_path / "b.obj")


def test_replace_with_backup(tmp_path):
    a = tmp_path / "a.obj"
    a.write_text("original\n")
    new = tmp_path / "new.obj"
    new.write_text("upgraded\n")
    replace_with_backup(a, new, tmp_path / "a.obj.bak")
    assert a.read_text() == "upgraded\n"
    assert (tmp_path / "a.obj.bak").read_text() == "original\n"


def test_final_name_of_a_temporary(tmp_path):
    from wfbridge.atomic import final_name

    t = tmp_path / "part.obj"
    with atomic_path(t) as tmp:
        assert final_name(tmp) == str(t)
        open(tmp, "w").close()
    assert final_name(t) == str(t)
    assert final_name(tmp_path / ".hidden") == str(tmp_path / ".hidden")
