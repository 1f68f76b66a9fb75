"""Reader: statements to a :class:`~wfbridge.model.Document`.

Two entry points, as ezdxf has:

* strict: :func:`read` / :func:`loads` raise a :class:`WfbridgeError` subclass
  at the first error, with ``path:line:column``;
* lenient: :func:`read_lenient` / :func:`loads_lenient` return the document
  and a :class:`Report` of errors, fixes and warnings. Whatever cannot be
  understood is kept as a :class:`~wfbridge.model.RawStatement` and written back out.

Both attach the report to ``doc.report``. After reading, the audit
(:mod:`wfbridge.audit`) checks every free-form element and ``con``.

Modules: :mod:`~wfbridge.reader.core` (the :class:`Reader` driver),
:mod:`~wfbridge.reader.statements` (handlers), :mod:`~wfbridge.reader.attributes`
(attribute validators), :mod:`~wfbridge.reader.calls` (``call``/``csh``: the
security surface), :mod:`~wfbridge.reader.numbers`, :mod:`~wfbridge.reader.base`
and :mod:`~wfbridge.reader.scan` (the fast path).
"""

from __future__ import annotations

import mmap
import os
from pathlib import Path

from ..diagnostics import Code, Location, ObjFileError, Report, Severity, make_error
from ..keywords import BODY_KEYWORDS, LEGACY_KEYWORDS
from ..limits import MAX_CALL_DEPTH
from ..model import Document, apply_attribute
from . import scan as scan
from .base import ReaderBase, _Source
from .base import _Fail as _Fail
from .calls import MAX_CALL_BYTES, MAX_CALLS
from .core import Reader
from .formats import recognise, trailing_nuls
from .inputs import AsciiText, open_input, refuse_binary
from .numbers import _INT as _INT
from .numbers import _NUMBER as _NUMBER
from .scan import is_ascii
from .statements import HANDLERS

__all__ = [
    "BODY_KEYWORDS", "HANDLERS", "LEGACY_KEYWORDS", "MAX_CALLS", "MAX_CALL_BYTES",
    "MAX_CALL_DEPTH", "Reader",
    "ReaderBase", "apply_attribute", "loads", "loads_lenient", "read", "read_lenient", "scan",
]


def _read_file(path: str | os.PathLike, strict: bool, **options) -> Document:
    try:
        p = Path(path)
    except TypeError as exc:
        raise make_error(Code.FILE_UNREADABLE, f"cannot read {path!r}: not a path",
                         Location(str(path), 0, 0), cls=ObjFileError) from exc
    if p.suffix.lower() == ".mod":
        raise make_error(Code.CALL_MOD_UNSUPPORTED, ".mod files are binary and undocumented; "
                         "not supported", Location(str(p), 0, 0), cls=ObjFileError)
    reader = Reader(strict=strict, **options)
    data = open_input(p, reader.limits)
    try:
        data = _text_bytes(reader, data, str(p))
        real = p.resolve()
        if reader.root is None:
            reader.root = real.parent
        if isinstance(data, mmap.mmap) and reader.reads_bytes() and is_ascii(data):
            # its bytes are its text: the scanner reads the map, nothing is decoded whole
            return reader.read_text(AsciiText(data), str(p), str(real), real.parent)
        text = _decode_file(reader, data, str(p))
    finally:
        if isinstance(data, mmap.mmap):
            data.close()
    return reader.read_text(text, str(p), str(real), real.parent)


def _text_bytes(reader: Reader, data, display: str):
    """The bytes of a main input that are its text: a file in another format is
    refused (FILE_NOT_OBJ), a trailing run of NUL bytes is left out with a warning
    (FILE_TRAILING_NUL), binary data is refused (FILE_NOT_TEXT)."""
    found = recognise(data, display)
    if found is not None:
        raise make_error(Code.FILE_NOT_OBJ, found.message(display), Location(display, 0, 0),
                         cls=ObjFileError)
    pad = trailing_nuls(data)
    if pad and pad < len(data):
        start = len(data) - pad
        at = start + bytes(memoryview(data)[start:]).find(b"\x00")
        before = bytes(memoryview(data)[:at])
        text = before + bytes(memoryview(data)[at:]).replace(b"\x00", b"")
        line = before.count(b"\n") + 1
        col = at - (before.rfind(b"\n") + 1) + 1
        nuls = len(data) - len(text)
        if isinstance(data, mmap.mmap):
            data.close()
        data = text
        refuse_binary(data, display, reader.limits)
        reader.emit(Code.FILE_TRAILING_NUL, Severity.WARNING, f"{display} ends with "
                    f"{nuls} NUL byte(s) after its text; skipped (an exporter's padding)",
                    Location(display, line, col))
        return data
    refuse_binary(data, display, reader.limits)
    return data


def _decode_file(reader: Reader, data, display: str) -> str:
    reader._sources.append(_Source(display, None, None))
    try:
        return reader._decode(data, None)
    finally:
        reader._sources.pop()


def read(path: str | os.PathLike, **options) -> Document:
    """Read an OBJ file strictly: raise at the first error.

    Args:
        path: the file.
        **options: ``root`` (folder ``call`` may read from; default the file's
            folder), ``allow_outside_root``, ``allow_csh`` (run ``csh`` commands;
            default False), ``max_call_depth``, ``audit`` (default True),
            ``limits`` (:class:`wfbridge.limits.Limits`), ``tol``
            (:class:`wfbridge.tolerance.Tolerance`).

    Returns:
        The document; ``doc.report`` holds the warnings.

    Raises:
        WfbridgeError: a subclass (ObjSyntaxError, ObjReferenceError, FreeformError,
            ObjFileError, ObjSecurityError) naming path:line:column and a code.
    """
    return _read_file(path, True, **options)


def read_lenient(path: str | os.PathLike, **options) -> tuple[Document, Report]:
    """Read an OBJ file leniently: keep what cannot be read and report it.

    Returns:
        (document, report). Raises only ObjFileError when the file itself cannot be read.
    """
    doc = _read_file(path, False, **options)
    return doc, doc.report


def loads(text: str, *, path: str = "<string>", **options) -> Document:
    """Read OBJ text strictly (see :func:`read`); ``call`` needs ``root=``."""
    return Reader(strict=True, **options).read_text(text, path)


def loads_lenient(text: str, *, path: str = "<string>", **options) -> tuple[Document, Report]:
    """Read OBJ text leniently (see :func:`read_lenient`)."""
    doc = Reader(strict=False, **options).read_text(text, path)
    return doc, doc.report
