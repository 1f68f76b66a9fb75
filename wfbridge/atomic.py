"""Outputs that are either the old file or the complete new one, never a prefix.

Every file wfbridge writes goes through :func:`atomic_path` (for engines that
write to a path themselves: OCCT, pymeshlab) or :func:`atomic_open` (for text
and bytes it writes itself): the data goes to a temporary file in the target's
folder, is flushed and fsynced, and only then renamed over the target. On any
failure, including a full disk, the target is untouched and the temporary is
removed; a process killed mid-write leaves at most a hidden ``.NAME.wfb-*``
temporary beside an intact target.

:func:`same_file` and :func:`refuse_overwrite_of_input` keep a command from
replacing its own input by accident; :func:`replace_with_backup` is the explicit
in-place form (``upgrade --in-place``), which keeps the original as a backup.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from .diagnostics import Code, Location, ObjFileError, make_error

__all__ = [
    "atomic_open",
    "atomic_path",
    "final_name",
    "refuse_overwrite_of_input",
    "replace_with_backup",
    "same_file",
]

TEMP_MARK = ".wfb-"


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
    fd, name = tempfile.mkstemp(prefix=f".{target.name}{TEMP_MARK}", suffix=target.suffix,
                                dir=target.parent)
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


def replace_with_backup(target: str | os.PathLike[str], new_content: str | os.PathLike[str],
                        backup: str | os.PathLike[str]) -> None:
    """Put the file ``new_content`` in place of ``target``, keeping the original as
    ``backup`` first (a copy made atomically, so an interrupted run leaves the
    original either at ``target`` or at ``backup``, never lost)."""
    target, backup = Path(target), Path(backup)
    with atomic_path(backup) as tmp:
        shutil.copy2(target, tmp)
    with atomic_path(target) as tmp:
        shutil.copyfile(new_content, tmp)
