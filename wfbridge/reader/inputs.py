"""Input files: what may be read, how it is opened, and how its bytes become text.

* Main inputs are regular files only (after links): a FIFO, a device (``/dev/zero``),
  a socket or a folder is refused with FILE_UNREADABLE before any byte is read, and
  the file is opened non-blocking, so that nothing can make the reader wait. A file
  larger than ``Limits.max_file_bytes`` is refused before it is mapped (LIMIT_EXCEEDED);
  a path with a NUL byte is refused with a clear message.
* Binary data is refused early with one error, FILE_NOT_TEXT: a NUL byte, or more
  than ``Limits.max_control_share`` control bytes, in the first
  ``Limits.text_sniff_bytes`` bytes (``/bin/ls`` renamed ``x.obj``; a UTF-16 file).
* Text is decoded per line: UTF-8 where it is UTF-8 (a byte order mark is dropped);
  each line that is not gets a located BAD_ENCODING warning and is read as Latin-1
  (names stay ordinary text for every engine), and the document records the line
  (``Document.latin1_lines``), so that the writer writes its original bytes back.
* An ASCII main file (every byte below 0x80: the common case) is not decoded at all
  when the native scanner reads it: :class:`AsciiText` hands the scanner the memory map
  itself and decodes only the regions the general code reads, as they are sliced (the
  same text: an ASCII byte is its character, so byte offsets are character offsets).
"""

from __future__ import annotations

import mmap
import os
import re
import stat
from pathlib import Path

from ..diagnostics import Code, Location, ObjFileError, make_error
from ..limits import Limits

# bytes that do not occur in text: C0 controls but tab, LF, VT, FF, CR and ESC, and DEL
_CONTROL = bytes(b for b in range(32) if b not in (9, 10, 11, 12, 13, 27)) + b"\x7f"
_ESCAPED = re.compile("[\udc80-\udcff]")  # the bytes surrogateescape kept

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _refuse(code: Code, message: str, path: str, line: int = 0, col: int = 0,
            cls: type = ObjFileError):
    return make_error(code, message, Location(path, line, col), cls=cls)


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def _read_bounded(fd: int, bound: int) -> bytes:
    """Up to ``bound + 1`` bytes, read in pieces (an empty file, or a regular file whose
    size is not known in advance, as in /proc)."""
    parts, total = [], 0
    while total <= bound:
        piece = os.read(fd, min(1 << 20, bound + 1 - total))
        if not piece:
            break
        parts.append(piece)
        total += len(piece)
    return b"".join(parts)


def open_input(path: Path, limits: Limits):
    """The bytes of a main input: a read-only memory map (or bytes for an empty file).

    Raises:
        ObjFileError: FILE_UNREADABLE (missing, unreadable, not a regular file, a NUL
            byte in the path), LIMIT_EXCEEDED (over ``Limits.max_file_bytes``).
    """
    shown = str(path)
    if "\x00" in shown:
        raise _refuse(Code.FILE_UNREADABLE, f"cannot read {shown!r}: the path contains a "
                      "NUL byte", shown.replace("\x00", "\\0"))
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; refused just below
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except (OSError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise _refuse(Code.FILE_UNREADABLE, f"cannot read {shown}: {why}", shown) from exc
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _refuse(Code.FILE_UNREADABLE, f"cannot read {shown}: it is "
                          f"{_kind(info.st_mode)}; only regular files are read", shown)
        if info.st_size > limits.max_file_bytes:
            raise _refuse(Code.LIMIT_EXCEEDED, f"{shown} has {info.st_size} bytes, more than "
                          f"{limits.max_file_bytes} (Limits.max_file_bytes; raise it with "
                          "limits=dataclasses.replace(DEFAULT_LIMITS, max_file_bytes=...))",
                          shown)
        if info.st_size > 0:
            try:
                return mmap.mmap(fd, 0, access=mmap.ACCESS_READ)
            except (OSError, ValueError):
                pass  # not mappable: read it, bounded
        data = _read_bounded(fd, limits.max_file_bytes)
        if len(data) > limits.max_file_bytes:
            raise _refuse(Code.LIMIT_EXCEEDED, f"{shown} has more than "
                          f"{limits.max_file_bytes} bytes (Limits.max_file_bytes)", shown)
        return data
    except ObjFileError:
        raise
    except OSError as exc:
        raise _refuse(Code.FILE_UNREADABLE, f"cannot read {shown}: "
                      f"{exc.strerror or exc}", shown) from exc
    finally:
        os.close(fd)


def not_text(data, limits: Limits) -> tuple[int, str] | None:
    """(offset, why) when the leading bytes are not text, else None."""
    head = bytes(memoryview(data)[:limits.text_sniff_bytes])
    nul = head.find(b"\x00")
    if nul >= 0:
        return nul, "a NUL byte"
    if head:
        controls = len(head) - len(head.translate(None, _CONTROL))
        if controls > limits.max_control_share * len(head):
            first = min(i for i in (head.find(bytes([b])) for b in _CONTROL) if i >= 0)
            return first, (f"{controls} control bytes in its first {len(head)} "
                           f"(more than {limits.max_control_share:.0%}, "
                           "Limits.max_control_share)")
    return None


def refuse_binary(data, display: str, limits: Limits, cls: type = ObjFileError) -> None:
    """Raise FILE_NOT_TEXT at the first offending byte when ``data`` is not text."""
    found = not_text(data, limits)
    if found is None:
        return
    pos, why = found
    head = bytes(memoryview(data)[:pos])
    line = head.count(b"\n") + 1
    col = pos - (head.rfind(b"\n") + 1) + 1
    raise _refuse(Code.FILE_NOT_TEXT, f"{display} is not an OBJ text file ({why}; binary "
                  "data, or a UTF-16/UTF-32 file)", display, line, col, cls)


class AsciiText:
    """The text of an ASCII file, read from its bytes without decoding them whole.

    What the reader's body loop uses of its text, with the same results as on the
    decoded ``str``: ``len``, ``find`` and slices (decoded as they are taken); ``data``
    is what the native scanner reads (bytes, or a memory map that stays open while the
    reader reads). Only for data that :func:`is_ascii` accepts."""

    __slots__ = ("data",)

    def __init__(self, data) -> None:
        self.data = data

    def __len__(self) -> int:
        return len(self.data)

    def find(self, sub: str, start: int = 0, end: int | None = None) -> int:
        return self.data.find(sub.encode("ascii"), start,
                              len(self.data) if end is None else end)

    def __getitem__(self, key: slice) -> str:
        return bytes(self.data[key]).decode("ascii")

    def __str__(self) -> str:
        return self[:]


def original_bytes_text(line: str) -> str:
    """A line read as Latin-1 in the form whose UTF-8 encoding (``surrogateescape``)
    is its original bytes; the line itself when it holds a character beyond U+00FF
    (changed since it was read: written as UTF-8)."""
    try:
        return line.encode("latin-1").decode("utf-8", "surrogateescape")
    except UnicodeEncodeError:
        return line


def decode(data) -> tuple[str, list[tuple[int, int, int]]]:
    """Text of bytes (bytes or a memory map; no copy when it is all UTF-8).

    Returns:
        (text, bad): ``bad`` lists (line, byte column, byte) for each line that is not
        UTF-8; such a line is read as Latin-1 (every byte one character, so the
        columns are byte columns and the writer can put the same bytes back).
    """
    view = memoryview(data)
    if view[:3].tobytes() == b"\xef\xbb\xbf":  # a UTF-8 byte order mark is not content
        view = view[3:]
    try:
        return str(view, "utf-8"), []
    except UnicodeDecodeError:
        pass
    text = str(view, "utf-8", "surrogateescape")
    bad = []
    parts = []
    line, pos, done = 1, 0, 0
    for m in _ESCAPED.finditer(text):
        at = m.start()
        if at < done:
            continue  # a later bad byte of a line already read as Latin-1
        line += text.count("\n", pos, at)
        start = text.rfind("\n", 0, at) + 1
        end = text.find("\n", at)
        end = len(text) if end < 0 else end
        raw = text[start:end].encode("utf-8", "surrogateescape")
        col = len(text[start:at].encode("utf-8", "surrogateescape")) + 1
        bad.append((line, col, ord(m.group()) - 0xDC00))
        parts += [text[done:start], raw.decode("latin-1")]
        pos = done = end
    parts.append(text[done:])
    return "".join(parts), bad
