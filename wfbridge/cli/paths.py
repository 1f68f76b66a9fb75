"""Paths from the command line: folders, globs and ``-`` expanded to files, NUL bytes
refused, diagnostics of temporary files renamed to what the user named.

Nothing here imports a converter.
"""

from __future__ import annotations

import contextlib
import dataclasses
import glob
import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from wfbridge.diagnostics import Code, Location, ObjFileError, Report, make_error
from wfbridge.limits import DEFAULT_LIMITS

__all__ = ["STDIN", "check_input", "check_output", "expand_files", "nul_in_paths", "renamed",
           "renamed_error", "stdin_file"]

#: The name ``check``/``info`` accept for standard input, and its name in diagnostics.
STDIN, STDIN_NAME = "-", "<stdin>"

_MAGIC = "*?["


def nul_in_paths(values: Iterable[object]) -> str | None:
    """The first argument with a NUL byte (which no file name can hold), or None."""
    for value in values:
        items = value if isinstance(value, (list, tuple)) else [value]
        for item in items:
            if isinstance(item, str) and "\x00" in item:
                return item
    return None


def expand_files(items: Iterable[str], extensions: tuple[str, ...] = (".obj",)
                 ) -> list[str]:
    """Files for folders (recursively, by extension), globs, files and ``-``, in order
    and without duplicates. A glob that matches nothing is kept as it is, so that it
    is reported as a missing file instead of being dropped, and so is a folder with no
    file of the extensions."""
    out: list[str] = []
    seen: set[str] = set()

    def add(path: str) -> None:
        key = path if path == STDIN else os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            out.append(path)

    for item in items:
        if item != STDIN and os.path.isdir(item):
            found = [str(f) for f in sorted(Path(item).rglob("*"))
                     if f.suffix.lower() in extensions and not f.is_dir()]
            for name in found or [item]:  # an empty folder is reported, not dropped
                add(name)
        elif item != STDIN and any(ch in item for ch in _MAGIC):
            names = [n for n in sorted(glob.glob(item, recursive=True))
                     if not os.path.isdir(n)]
            for name in names or [item]:
                add(name)
        else:
            add(item)
    return out


@contextlib.contextmanager
def stdin_file(max_bytes: int = DEFAULT_LIMITS.max_stdin_bytes) -> Iterator[str]:
    """Standard input copied to a temporary file (read by the same reader as any file),
    at most ``max_bytes``; the file is removed afterwards.

    Raises:
        ObjFileError: LIMIT_EXCEEDED when standard input holds more than ``max_bytes``.
    """
    data = sys.stdin.buffer.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise make_error(Code.LIMIT_EXCEEDED,
                         f"standard input holds more than {max_bytes} bytes (the limit "
                         f"max_stdin_bytes); pass a file instead",
                         Location(STDIN_NAME), cls=ObjFileError)
    with tempfile.TemporaryDirectory(prefix="wfbridge-stdin-") as folder:
        path = os.path.join(folder, "stdin.obj")
        with open(path, "wb") as fh:
            fh.write(data)
        yield path


def check_input(path: str) -> None:
    """Refuse a main input that is not a regular file (a FIFO, whose open blocks for
    ever; a device such as ``/dev/zero``, which never ends; a folder; a dangling
    link), before it is opened. Links to regular files are fine.

    Raises:
        ObjFileError: FILE_UNREADABLE (exit 2).
    """
    why: str | None = None
    try:
        st = os.stat(path)
    except OSError as exc:
        why = exc.strerror or str(exc)
    else:
        if stat.S_ISDIR(st.st_mode):
            why = "it is a folder, not a file (with no OBJ file in it to read)"
        elif not stat.S_ISREG(st.st_mode):
            why = "it is not a regular file (a FIFO, socket or device)"
    if why is not None:
        raise make_error(Code.FILE_UNREADABLE, f"cannot read {path}: {why}",
                         Location(str(path)), cls=ObjFileError)


def check_output(output: str, inputs: Iterable[str], in_place_hint: bool = True) -> None:
    """Refuse, before any work, an output that is one of the inputs, a folder, in a
    missing folder, or an existing file that is not a regular file (a device such as
    ``/dev/full`` or a FIFO, which a rename would replace).

    ``in_place_hint``: the refusal mentions ``--in-place`` (upgrade only).

    Raises:
        ObjFileError: OUTPUT_IS_INPUT or FILE_UNWRITABLE (exit 2).
    """
    from wfbridge.atomic import refuse_overwrite_of_input

    try:
        refuse_overwrite_of_input(output, [i for i in inputs if i != STDIN])
    except ObjFileError as exc:
        if in_place_hint or exc.diagnostic is None:
            raise
        raise make_error(Code.OUTPUT_IS_INPUT, exc.diagnostic.message.split(";")[0]
                         + "; name another output (this command never replaces its "
                           "input)", exc.diagnostic.location, cls=ObjFileError) from None
    folder = os.path.dirname(os.path.abspath(output))
    why = None
    if os.path.isdir(output):
        why = "it is a folder; name a file"
    elif os.path.lexists(output) and not os.path.isfile(output):
        why = "it exists and is not a regular file"
    elif not os.path.isdir(folder):
        why = f"the folder {_given_folder(output)} does not exist"
    elif not os.access(folder, os.W_OK):
        why = f"the folder {_given_folder(output)} is not writable"
    if why is not None:
        raise make_error(Code.FILE_UNWRITABLE, f"cannot write {output}: {why}",
                         Location(str(output)), cls=ObjFileError)


def _given_folder(path: str) -> str:
    """The folder of ``path`` as the user wrote it (``.`` for a bare name): messages
    never show an absolute path the user did not type."""
    return os.path.dirname(path) or "."


def renamed(report: Report, old: str, new: str) -> Report:
    """The report with the path ``old`` (a temporary file) written as ``new`` in the
    locations and messages."""
    if old == new:
        return report
    out = Report()
    for d in report:
        loc = d.location
        if loc.path == old:
            loc = dataclasses.replace(loc, path=new)
        out.add(dataclasses.replace(d, location=loc, message=d.message.replace(old, new)))
    return out


def renamed_error(exc: Exception, old: str, new: str) -> Exception:
    """The same error with the path ``old`` (a temporary output) written as ``new``."""
    from wfbridge.diagnostics import WfbridgeError

    diag = getattr(exc, "diagnostic", None)
    if old == new or not isinstance(exc, WfbridgeError) or diag is None:
        return exc
    loc = diag.location
    if loc.path == old:
        loc = dataclasses.replace(loc, path=new)
    try:
        return make_error(diag.code, diag.message.replace(old, new), loc, cls=type(exc))
    except TypeError:  # a class that cannot be built from a diagnostic: keep the error
        return exc
