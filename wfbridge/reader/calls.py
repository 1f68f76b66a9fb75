"""``call`` and ``csh``: the whole security surface of the reader, in one file.

What a file may make the reader do beyond reading its own text:

* ``call file args``: read another file in place. The file must lie under the
  root (``root=``, default the first file's folder) unless ``allow_outside_root``;
  ``.mod`` files are refused; a file already being read is a cycle (802); nesting
  is bounded by ``Limits.max_call_depth`` (803), the number of calls by
  ``Limits.max_calls`` and the bytes read through ``call`` (after ``$n``
  substitution, so ``$1`` cannot multiply past the bound) by
  ``Limits.max_call_bytes`` (808).
* ``csh command``: kept, and run only with ``allow_csh=True`` (806 otherwise);
  a command that fails is 807 unless it starts with ``-``.

Text is UTF-8 (a byte order mark is dropped); other bytes are read as Latin-1
with a warning (BAD_ENCODING).
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

from ..diagnostics import Code, Severity
from ..lexer import Statement
from ..limits import DEFAULT_LIMITS
from ..model import Call, Csh
from .base import ReaderBase, _Fail, _Source

# the defaults, kept as module names for existing imports (pass limits= to change them)
MAX_CALLS = DEFAULT_LIMITS.max_calls
MAX_CALL_BYTES = DEFAULT_LIMITS.max_call_bytes

_DOLLAR = re.compile(r"\$(\d+)")


def _size(n: int) -> str:
    """A byte count as the messages say it (``1 GiB`` for the default)."""
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift and n % (1 << shift) == 0:
            return f"{n >> shift} {unit}"
    return f"{n} bytes"


class CallsMixin(ReaderBase):
    """The ``call`` and ``csh`` handlers and text decoding of :class:`Reader`."""

    def _call(self, st: Statement) -> None:
        self._nargs(st, 1)
        name, args = st.args[0], tuple(st.args[1:])
        call = Call(name, args, [], None, self._loc(st))
        self._append(call)
        src = self._sources[-1]
        try:
            path = self._call_path(st, name, src)
        except _Fail:
            return
        self._calls += 1
        max_calls, max_bytes = self.limits.max_calls, self.limits.max_call_bytes
        if self._calls > max_calls:
            self.error(Code.LIMIT_EXCEEDED, f"more than {max_calls} call statements "
                       "(Limits.max_calls)", st)
            return
        try:
            if self._call_bytes + path.stat().st_size > max_bytes:
                self.error(Code.LIMIT_EXCEEDED, f"called files exceed {_size(max_bytes)} in "
                           "all (Limits.max_call_bytes)", st)
                return
            data = path.read_bytes()
        except OSError as exc:
            self.error(Code.CALL_NOT_FOUND, f"call {name}: cannot read {path}: "
                       f"{exc.strerror or exc}", st, 0)
            return
        text = self._decode(data, st)

        def sub(m: re.Match) -> str:
            k = int(m.group(1))
            if 1 <= k <= len(args):
                return args[k - 1]
            self.warning(Code.CALL_ARGUMENT_MISSING, f"call {name}: ${k} has no argument "
                         "(left as it is)", st)
            return m.group(0)

        if "$" in text:
            text = _DOLLAR.sub(sub, text)
        self._call_bytes += len(text)  # after substitution: $1 cannot multiply past the limit
        if self._call_bytes > max_bytes:
            self.error(Code.LIMIT_EXCEEDED, f"called files exceed {_size(max_bytes)} in all "
                       "(after $ substitution; Limits.max_call_bytes)", st)
            return
        call.resolved = str(path)
        display = os.path.normpath(os.path.join(os.path.dirname(src.display), name))
        saved_target, saved_open = self._target, self._open
        self._target, self._open = call.items, None
        self._sources.append(_Source(display, str(path), path.parent))
        try:
            self._process(text)
            self._finish_open(None)
        finally:
            self._sources.pop()
            self._target, self._open = saved_target, saved_open

    def _call_path(self, st: Statement, name: str, src: _Source) -> Path:
        if name.lower().endswith(".mod"):
            self.fail(Code.CALL_MOD_UNSUPPORTED, f"call {name}: .mod files are binary and "
                      "undocumented; not supported", st, 0)
        if src.folder is None and self.root is None:
            self.fail(Code.CALL_OUTSIDE_ROOT, f"call {name}: no folder is allowed for a text "
                      "read (pass root=...)", st, 0)
        base = src.folder if src.folder is not None else self.root
        assert base is not None
        try:
            path = (base / name).resolve()
            root = self.root if self.root is not None else base.resolve()
        except (OSError, ValueError, RuntimeError) as exc:
            self.fail(Code.CALL_NOT_FOUND, f"call {name!r}: not a usable file name ({exc})",
                      st, 0)
        if not self.allow_outside_root and not path.is_relative_to(root):
            self.fail(Code.CALL_OUTSIDE_ROOT, f"call {name}: {path} is outside the allowed "
                      f"root {root}", st, 0)
        chain = [s.real for s in self._sources if s.real]
        if str(path) in chain:
            self.fail(Code.CALL_CYCLE, f"call {name}: {path} is already being read "
                      "(a cycle)", st, 0)
        if len(self._sources) > self.max_call_depth:
            self.fail(Code.CALL_DEPTH, f"call {name}: nesting deeper than "
                      f"{self.max_call_depth}", st, 0)
        try:
            found = path.is_file()
        except (OSError, ValueError) as exc:
            found = False
            why = str(exc)
        else:
            why = "does not exist"
        if not found:
            self.fail(Code.CALL_NOT_FOUND, f"call {name}: {path} {why}", st, 0)
        return path

    def _decode(self, data, st: Statement | None) -> str:
        """Text of a file's bytes (bytes or a memory map; decoded without a copy)."""
        view = memoryview(data)
        if view[:3].tobytes() == b"\xef\xbb\xbf":  # a UTF-8 byte order mark is not content
            view = view[3:]
        try:
            return str(view, "utf-8")
        except UnicodeDecodeError as exc:
            self.emit(Code.BAD_ENCODING, Severity.WARNING, f"not UTF-8 (byte {exc.start}); "
                      "read as Latin-1", self._loc(st))
            return str(view, "latin-1")

    def _csh(self, st: Statement) -> None:
        command = st.rest()
        item = Csh(command, self._loc(st))
        self._append(item)
        if not self.allow_csh:
            self.warning(Code.CSH_NOT_RUN, f"csh {command!r} not run (pass allow_csh=True to "
                         "run shell commands from the file)", st)
            return
        cmd = command[1:] if item.ignore_errors else command
        src = self._sources[-1]
        self.warning(Code.CSH_RAN, f"running csh {cmd!r}", st)
        try:
            rc = subprocess.run(cmd, shell=True, cwd=src.folder, capture_output=True,
                                timeout=600, check=False).returncode
        except (OSError, subprocess.TimeoutExpired):
            rc = -1
        if rc != 0 and not item.ignore_errors:
            self.error(Code.CSH_FAILED, f"csh {cmd!r} failed with exit status {rc}", st)

