"""Outputs that are either the old file or the complete new one, never a prefix.

Every file wfbridge writes goes through :func:`atomic_path` (for engines that
write to a path themselves: OCCT, pymeshlab) or :func:`atomic_open` (for text
and bytes it writes itself): the data goes to a temporary file in the target's
folder, is flushed and fsynced, and only then renamed over the target. On any
failure, including a full disk, the target is untouched and the temporary is
removed; a process killed mid-write leaves at most a hidden ``.NAME.wfb-*``
temporary beside an intact target. A temporary's name carries its owner
(``.NAME.wfb-pPID_START_HOST-XXXX.sfx``: process id, process start time, host), so
:func:`sweep_stale` removes only the temporaries of processes that are gone, never
the live one of a command running beside this one; :func:`atomic_path` sweeps the
stale temporaries of its target before it writes.

:func:`same_file` and :func:`refuse_overwrite_of_input` keep a command from
replacing its own input by accident; :func:`replace_with_backup` is the explicit
in-place form (``upgrade --in-place``), which keeps the original as a backup that
is never overwritten (:func:`keep_backup`: an existing backup stays, the next copy
goes to ``BACKUP.1``, ``BACKUP.2``, ...).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from .diagnostics import Code, Location, ObjFileError, make_error

__all__ = [
    "atomic_open",
    "atomic_path",
    "check_writable",
    "final_name",
    "keep_backup",
    "refuse_overwrite_of_input",
    "replace_with_backup",
    "same_file",
    "sweep_stale",
    "temp_for",
    "temp_prefix",
]

TEMP_MARK = ".wfb-"
#: The owner part of a temporary's name, just after its last TEMP_MARK.
_OWNER = re.compile(r"p(\d+)_(\d+)_([A-Za-z0-9_]*)-")


def _start_time(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux ``/proc``),
    or None where it cannot be read."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            data = fh.read()
        return int(data[data.rindex(b")") + 2:].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname())[:40]


def _owner() -> str:
    """This process as a temporary's owner: ``pPID_START_HOST`` (START 0 where the
    start time cannot be read)."""
    pid = os.getpid()
    return f"p{pid}_{_start_time(pid) or 0}_{_host()}"


def temp_prefix(name: str, tag: str = "") -> str:
    """The prefix of a temporary standing for the file ``name`` (the part before
    :func:`tempfile.mkstemp`'s random letters): ``.NAME.wfb-pPID_START_HOST-TAG``."""
    return f".{name}{TEMP_MARK}{_owner()}-{tag}"


def _owner_gone(temp_name: str) -> bool:
    """True when the process that made the temporary ``temp_name`` has ended (or the
    name carries no owner: a temporary of an older wfbridge, stale by then). A
    temporary of another host, or of a live process, is never taken for stale."""
    m = _OWNER.match(temp_name[temp_name.rfind(TEMP_MARK) + len(TEMP_MARK):])
    if m is None:
        return True
    pid, start, host = int(m.group(1)), int(m.group(2)), m.group(3)
    if host != _host():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # PermissionError: the process exists (another user's)
        pass
    now = _start_time(pid)
    return bool(start and now is not None and now != start)  # the pid was reused


def sweep_stale(target: str | os.PathLike[str]) -> list[str]:
    """Remove what killed runs left of ``target``: its hidden temporaries
    (``.NAME.wfb-*``) and the temporaries of those (``..NAME.wfb-*.wfb-*``, a job that
    writes its temporary output through an atomic write of its own), whose owning
    process is gone. Returns the names removed."""
    folder, name = os.path.split(os.fspath(target))
    gone: list[str] = []
    try:
        entries = [e.name for e in os.scandir(folder or ".")]
    except OSError:
        return gone
    for entry in entries:
        if not entry.startswith(".") or name + TEMP_MARK not in entry:
            continue
        stands_for = entry
        for _ in range(4):  # nested temporaries, one level per atomic write
            stands_for = os.path.basename(final_name(stands_for))
            if stands_for == name:
                break
        if stands_for == name and _owner_gone(entry):
            with contextlib.suppress(OSError):
                os.remove(os.path.join(folder, entry))
                gone.append(entry)
    return gone


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_target(target: Path) -> None:
    if target.is_dir():
        raise make_error(Code.FILE_UNWRITABLE, f"{target} is a folder, not a file",
                         Location(str(target)), cls=ObjFileError)
    folder = target.parent
    if not folder.is_dir():
        raise make_error(Code.FILE_UNWRITABLE, f"the folder {folder} does not exist",
                         Location(str(target)), cls=ObjFileError)


def _mkstemp(target: Path, name: str, suffix: str, what: str = "", tag: str = ""
             ) -> tuple[int, str]:
    """A temporary for ``target`` beside it; a failure names ``target``, not the
    temporary.

    Raises:
        ObjFileError: FILE_UNWRITABLE.
    """
    try:
        return tempfile.mkstemp(prefix=temp_prefix(name, tag), suffix=suffix,
                                dir=target.parent)
    except OSError as exc:
        raise make_error(Code.FILE_UNWRITABLE, f"cannot write {what}{target}: "
                         f"{exc.strerror or exc}", Location(str(target)),
                         cls=ObjFileError) from exc


def temp_for(target: str | os.PathLike[str], tag: str = "") -> tuple[int, str]:
    """``mkstemp`` for a temporary standing for ``target``, beside it, named with its
    owner (:func:`temp_prefix`), after the stale temporaries of ``target`` are swept;
    a failure names ``target``.

    Raises:
        ObjFileError: FILE_UNWRITABLE.
    """
    target = Path(os.path.abspath(target))
    sweep_stale(target)
    return _mkstemp(target, target.name, target.suffix, tag=tag)


def check_writable(folder: str | os.PathLike[str], shown: str) -> None:
    """Refuse, before any work, a place where nothing can be written: ``folder`` (or,
    when it is still to be made, the nearest folder above it that exists) gets a
    temporary file made and removed again, which is the real test (permissions, a
    read-only file system, a full quota of files). ``shown`` names the place as the
    user gave it (``the report out/r.json``), never the probe.

    Raises:
        ObjFileError: FILE_UNWRITABLE, naming ``shown``.
    """
    probe = Path(os.path.abspath(folder))
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    why = None
    if not probe.is_dir():
        why = f"{probe} is not a folder"
    else:
        try:
            fd, name = tempfile.mkstemp(prefix=temp_prefix("write-check"), dir=probe)
            os.close(fd)
            os.remove(name)
        except OSError as exc:
            why = f"{exc.strerror or type(exc).__name__} (in {probe})"
    if why is not None:
        raise make_error(Code.FILE_UNWRITABLE, f"cannot write {shown}: {why}",
                         Location(shown), cls=ObjFileError)


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system can fsync a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _commit(tmp: Path, target: Path) -> None:
    """fsync ``tmp``, give it the target's permissions (or the umask's), rename it over
    the target and fsync the folder."""
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)
    os.replace(tmp, target)
    _fsync_dir(target.parent)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[str]:
    """A temporary path in the target's folder, renamed over ``target`` when the block
    ends without an exception (and the temporary is not empty of a file); removed
    otherwise. The temporary keeps the target's suffix, for engines that choose the
    format by it.

    Raises:
        ObjFileError: FILE_UNWRITABLE (8xx) when the target is a folder, its folder
            is missing, or the rename fails.
    """
    target = Path(target)
    _check_target(target)
    sweep_stale(target)
    fd, name = _mkstemp(target, target.name, target.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield name
        if not tmp.exists():
            raise make_error(Code.FILE_UNWRITABLE, f"nothing was written to {target}",
                             Location(str(target)), cls=ObjFileError)
        _commit(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        # and what a process writing into the temporary left of it when it was killed
        # (an engine's child process ended on Ctrl-C: its own temporary of ours)
        sweep_stale(target)
        raise


@contextlib.contextmanager
def atomic_open(target: str | os.PathLike[str], mode: str = "w", **kwargs: Any
                ) -> Iterator[IO[Any]]:
    """``open(target, mode)`` that writes all or nothing (see :func:`atomic_path`).
    ``mode`` is ``"w"``, ``"wb"``, ``"x"`` or ``"xb"`` (``x``: refuse an existing
    target)."""
    if mode not in ("w", "wb", "x", "xb"):
        raise ValueError(f"atomic_open: mode {mode!r} is not a write mode")
    if mode.startswith("x") and os.path.lexists(target):
        raise make_error(Code.FILE_UNWRITABLE, f"{target} exists already",
                         Location(str(target)), cls=ObjFileError)
    with atomic_path(target) as tmp, open(tmp, mode.replace("x", "w"), **kwargs) as fh:
        yield fh
        fh.flush()


def final_name(path: str | os.PathLike[str]) -> str:
    """The target a temporary of :func:`atomic_path` stands for (``.NAME.wfb-XXXX.sfx``
    -> ``NAME``), or the path itself. A job that writes files beside its output (an
    ``.mtl``) names them after the final name, not after the temporary."""
    p = Path(path)
    name = p.name
    at = name.rfind(TEMP_MARK)
    if name.startswith(".") and at > 1:
        return str(p.with_name(name[1:at]))
    return str(p)


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """True when both paths name one existing file (after links), or one path."""
    pa, pb = Path(a), Path(b)
    try:
        return os.path.samefile(pa, pb)
    except OSError:
        return pa.resolve() == pb.resolve()


def refuse_overwrite_of_input(output: str | os.PathLike[str],
                              inputs: Iterable[str | os.PathLike[str]]) -> None:
    """Raise a usage error when ``output`` is one of ``inputs`` (or inside an input
    folder that would be read).

    Raises:
        ObjFileError: OUTPUT_IS_INPUT (8xx).
    """
    out = Path(output)
    for src in inputs:
        p = Path(src)
        if p.is_dir():
            try:
                out.resolve().relative_to(p.resolve())
            except ValueError:
                continue
            raise make_error(Code.OUTPUT_IS_INPUT,
                             f"the output {out} is inside the input folder {p}; write it "
                             f"elsewhere", Location(str(out)), cls=ObjFileError)
        if same_file(out, p):
            raise make_error(Code.OUTPUT_IS_INPUT,
                             f"the output {out} is the input {p}; name another output "
                             f"(or use --in-place, which keeps a backup)",
                             Location(str(out)), cls=ObjFileError)


def _link_first_free(tmp: Path, backup: Path) -> Path:
    """Give the complete file ``tmp`` the first name of ``backup``, ``backup.1``,
    ``backup.2``, ... that is free, never replacing a file (a hard link fails on an
    existing name, so two runs at once cannot take one name)."""
    for n in range(100_000):
        name = backup if n == 0 else backup.with_name(f"{backup.name}.{n}")
        if os.path.lexists(name):
            continue
        try:
            os.link(tmp, name)
        except FileExistsError:
            continue
        except OSError:  # a file system without hard links: check, then rename
            if os.path.lexists(name):
                continue
            os.replace(tmp, name)
        return name
    raise make_error(Code.FILE_UNWRITABLE, f"no free name for a backup of {backup}",
                     Location(str(backup)), cls=ObjFileError)


def keep_backup(target: str | os.PathLike[str], backup: str | os.PathLike[str]) -> Path:
    """Copy ``target`` to ``backup``, or, when a backup is there already (the original
    of an earlier run), to the first free ``backup.1``, ``backup.2``, ...: an existing
    backup is never overwritten. The copy is complete (fsynced) before it gets its
    name. Returns the backup's path.

    Raises:
        ObjFileError: FILE_UNWRITABLE, the backup's folder is missing or a folder
            stands at its name.
    """
    target, backup = Path(target), Path(backup)
    _check_target(backup)
    sweep_stale(backup)
    fd, name = _mkstemp(backup, backup.name, backup.suffix, "the backup ")
    os.close(fd)
    tmp = Path(name)
    try:
        shutil.copy2(target, tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        kept = _link_first_free(tmp, backup)
        _fsync_dir(backup.parent)
        return kept
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def replace_with_backup(target: str | os.PathLike[str], new_content: str | os.PathLike[str],
                        backup: str | os.PathLike[str]) -> Path:
    """Put the file ``new_content`` in place of ``target``, keeping the original as a
    backup first (:func:`keep_backup`: at ``backup``, or at ``backup.N`` when an
    earlier backup is there, which is never overwritten), so an interrupted run leaves
    the original either at ``target`` or at its backup, never lost. Returns the
    backup's path."""
    kept = keep_backup(target, backup)
    with atomic_path(target) as tmp:
        shutil.copyfile(new_content, tmp)
    return kept
