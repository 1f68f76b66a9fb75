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

Called files are refused when they are not text (FILE_NOT_TEXT, as main inputs);
text is decoded per line (:mod:`wfbridge.reader.inputs`): UTF-8 where it is,
Latin-1 with a located BAD_ENCODING warning where it is not (the writer puts the
original bytes back).
"""

from __future__ import annotations

import mmap
import os
import re
import subprocess
from pathlib import Path

from ..diagnostics import Code, Location, Severity, WfbridgeError
from ..lexer import Statement
from ..limits import DEFAULT_LIMITS, Limits
from ..model import Call, Csh
from .base import ReaderBase, _Fail, _Source
from .inputs import decode, not_text, open_input, refuse_binary

# the defaults, kept as module names for existing imports (pass limits= to change them)
MAX_CALLS = DEFAULT_LIMITS.max_calls
MAX_CALL_BYTES = DEFAULT_LIMITS.max_call_bytes

_DOLLAR = re.compile(r"\$(\d+)")


def _display(src: _Source, name: str) -> str:
    return os.path.normpath(os.path.join(os.path.dirname(src.display), name))


def _read_called(path: Path, limits: Limits) -> bytes:
    data = open_input(path, limits)
    if isinstance(data, mmap.mmap):
        try:
            return data[:]
        finally:
            data.close()
    return data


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
            text = self._call_text(st, name, path, src)
        except _Fail:
            return
        call.resolved = str(path)
        saved_target, saved_open = self._target, self._open
        self._target, self._open = call.items, None
        self._sources.append(_Source(_display(src, name), str(path), path.parent))
        try:
            self._process(text)
            self._finish_open(None)
        finally:
            self._sources.pop()
            self._target, self._open = saved_target, saved_open

    def _call_text(self, st: Statement, name: str, path: Path, src: _Source) -> str:
        """The called file's text after ``$n`` substitution, within the budgets."""
        self._calls += 1
        limits = self.limits
        max_bytes = limits.max_call_bytes
        if self._calls > limits.max_calls:
            self.fail(Code.LIMIT_EXCEEDED, f"more than {limits.max_calls} call statements "
                      "(Limits.max_calls; raise it with limits=)", st)
        try:
            if self._call_bytes + path.stat().st_size > max_bytes:
                self.fail(Code.LIMIT_EXCEEDED, f"called files exceed {_size(max_bytes)} in "
                          "all (Limits.max_call_bytes; raise it with limits=)", st)
            data = _read_called(path, limits)  # regular files only, never blocking
        except WfbridgeError as exc:
            assert exc.diagnostic is not None
            self.fail(Code.CALL_NOT_FOUND, f"call {name}: {exc.diagnostic.message}", st, 0)
        except OSError as exc:
            self.fail(Code.CALL_NOT_FOUND, f"call {name}: cannot read {path}: "
                      f"{exc.strerror or exc}", st, 0)
        display = _display(src, name)
        if not_text(data, limits) is not None:
            try:
                refuse_binary(data, display, limits)
            except WfbridgeError as exc:
                assert exc.diagnostic is not None
                self.fail(Code.FILE_NOT_TEXT, f"call {name}: {exc.diagnostic.message}", st, 0)
        self._sources.append(_Source(display, str(path), path.parent))
        try:
            text = self._decode(data, st)
        finally:
            self._sources.pop()
        if "$" in text:
            text = self._substitute(st, name, text, args=tuple(st.args[1:]))
        self._call_bytes += len(text)  # after substitution: $1 cannot multiply past the limit
        if self._call_bytes > max_bytes:
            self.fail(Code.LIMIT_EXCEEDED, f"called files exceed {_size(max_bytes)} in all "
                      "(after $ substitution; Limits.max_call_bytes; raise it with limits=)",
                      st)
        return text

    def _substitute(self, st: Statement, name: str, text: str, args: tuple[str, ...]) -> str:
        """``$n`` replaced by the call's arguments, the size counted before the text is
        built: the growth is bounded by ``Limits.max_substitution_bytes`` and the
        result by what ``Limits.max_call_bytes`` leaves."""
        limits = self.limits
        room = limits.max_call_bytes - self._call_bytes
        growth_room = limits.max_substitution_bytes - self._substituted
        size = len(text)
        growth = 0
        spans: list[tuple[int, int, str]] = []
        missing: set[str] = set()
        for m in _DOLLAR.finditer(text):
            digits = m.group(1)
            k = int(digits) if len(digits) <= 6 else 0
            if not 1 <= k <= len(args):
                missing.add(m.group(0) if len(digits) <= 20 else "$" + digits[:20] + "...")
                continue
            value = args[k - 1]
            growth += len(value) - len(m.group(0))
            if size + growth > room or growth > growth_room:
                field = "max_call_bytes" if size + growth > room else "max_substitution_bytes"
                bound = room if field == "max_call_bytes" else growth_room
                self.fail(Code.LIMIT_EXCEEDED, f"call {name}: $n substitution grows the "
                          f"text past {_size(bound)} (stopped before building it; "
                          f"Limits.{field}; raise it with limits=)", st)
            spans.append((m.start(), m.end(), value))
        for ref in sorted(missing):
            self.warning(Code.CALL_ARGUMENT_MISSING, f"call {name}: {ref} has no argument "
                         "(left as it is)", st)
        self._substituted += max(growth, 0)
        parts, pos = [], 0
        for a, b, value in spans:
            parts.append(text[pos:a])
            parts.append(value)
            pos = b
        parts.append(text[pos:])
        return "".join(parts)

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
        shown = _display(src, name)  # the path as the user sees it, never resolved
        if not self.allow_outside_root and not path.is_relative_to(root):
            self.fail(Code.CALL_OUTSIDE_ROOT, f"call {name}: {shown} is outside the "
                      f"allowed root, {self._root_shown()} (--root DIR, root=, or "
                      "--allow-outside-root widen it)", st, 0)
        chain = [s.real for s in self._sources if s.real]
        if str(path) in chain:
            self.fail(Code.CALL_CYCLE, f"call {name}: {shown} is already being read "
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
            why = "is not a regular file" if not found and os.path.lexists(path) else \
                "does not exist"
        if not found:
            self.fail(Code.CALL_NOT_FOUND, f"call {name}: {shown} {why}", st, 0)
        return path

    def _root_shown(self) -> str:
        """The root as the user gave it, or the main file's folder by name."""
        if self.root_given is not None:
            return self.root_given
        main = self._sources[0].display if self._sources else "<string>"
        return f"the folder of {main}"

    def _decode(self, data, st: Statement | None) -> str:
        """Text of a file's bytes, decoded per line (see :mod:`wfbridge.reader.inputs`):
        a located BAD_ENCODING warning for each line that is not UTF-8."""
        text, bad = decode(data)
        if not bad:
            return text
        where = self._sources[-1].display if self._sources else "<string>"
        self.doc.latin1_lines.update((where, line) for line, _, _ in bad)
        bound = self.limits.max_encoding_warnings
        for line, col, byte in bad[:bound]:
            self.emit(Code.BAD_ENCODING, Severity.WARNING, f"line {line} is not UTF-8 "
                      f"(byte 0x{byte:02x} at column {col}); read as Latin-1, written back "
                      "as the same bytes", Location(where, line, col))
        if len(bad) > bound:
            line, col, _ = bad[bound]
            self.emit(Code.BAD_ENCODING, Severity.WARNING, f"{len(bad) - bound} more lines "
                      f"are not UTF-8 (first at line {line}; Limits.max_encoding_warnings "
                      f"is {bound})", Location(where, line, col))
        return text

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

