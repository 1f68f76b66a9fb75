"""What a batch writes for one file, and its progress bar.

:func:`produce_output` runs a job into a temporary beside the output and renames it
only when the file did not fail and the output is complete; :func:`upgrade_in_place`
replaces an input keeping a backup first. Used by :mod:`wfbridge.converters.batch`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from wfbridge.atomic import atomic_path, replace_with_backup, temp_for
from wfbridge.diagnostics import Code, Diagnostic, Location, Report, Severity, WfbridgeError

from .files import copy_materials

__all__ = ["Abandon", "Progress", "fail_outcome", "fill_outcome", "produce_output", "untemp",
           "upgrade_in_place"]


def _diagnostics(report: Report) -> list[dict]:
    return [d.as_dict() for d in report]


class Abandon(Exception):
    """Leave the temporary output uncommitted (the file failed)."""


def untemp(value: Any, tmp: str, final: str) -> Any:
    """``value`` with the temporary output's name written as the final one."""
    if isinstance(value, str):
        return value.replace(tmp, final)
    if isinstance(value, dict):
        return {k: untemp(v, tmp, final) for k, v in value.items()}
    if isinstance(value, list):
        return [untemp(v, tmp, final) for v in value]
    return value


def fill_outcome(out: dict, res: dict) -> None:
    """Copy a job's report and details into the outcome."""
    report = res.get("report")
    if report is not None:
        out["diagnostics"] = _diagnostics(report)
        if report.errors:
            out["status"] = "failed"
            out["error"] = str(report.errors[0])
            out["code"] = int(report.errors[0].code)
    out["details"] = res.get("details", {})


def fail_outcome(out: dict, exc: BaseException) -> None:
    """Record an exception as the file's failure (its code and diagnostic)."""
    out["status"] = "failed"
    out["error"] = str(exc) or type(exc).__name__
    out["error_type"] = type(exc).__name__
    if isinstance(exc, WfbridgeError) and exc.code is not None:
        out["code"] = int(exc.code)
        if exc.diagnostic is not None:
            out["diagnostics"].append(exc.diagnostic.as_dict())


def produce_output(func: Callable[..., dict], in_path: str, out_path: str, options: dict,
                   out: dict, keep_failed: bool,
                   copying: tuple[str | None, tuple[str, ...]] = (None, ())) -> None:
    """Run the job into a temporary beside ``out_path``; only a complete output of a
    file that did not fail is renamed to the final name (``keep_failed``: a failed
    one is kept as ``OUT.failed``). ``copying`` is (the input's root, the reserved
    suffixes) for :func:`~wfbridge.converters.batch.files.copy_materials`."""
    try:
        with atomic_path(out_path) as tmp:
            try:
                fill_outcome(out, func(in_path, tmp, options) or {})
            except Exception as exc:  # noqa: BLE001 - the file's outcome, named below
                fail_outcome(out, exc)
            out.update(untemp({k: out[k] for k in ("error", "diagnostics", "details")},
                              tmp, out_path))
            if out["status"] == "ok" and os.path.getsize(tmp) == 0:
                out.update(status="failed", code=int(Code.FILE_UNWRITABLE),
                           error=f"the job wrote nothing to {out_path}")
            if out["status"] == "failed":
                if keep_failed and os.path.getsize(tmp) > 0:
                    with atomic_path(out_path + ".failed") as kept:
                        shutil.copyfile(tmp, kept)
                    out["details"]["kept_failed"] = out_path + ".failed"
                raise Abandon
    except Abandon:
        return
    with contextlib.suppress(OSError):  # a kept failure of an earlier run is out of date
        os.remove(out_path + ".failed")
    if out_path.lower().endswith(".obj"):
        copied, warnings = copy_materials(in_path, out_path, *copying)
        if copied:
            out["details"]["copied"] = copied
        for w in warnings:
            out["diagnostics"].append(Diagnostic(Code.FILE_NOT_COPIED, Severity.WARNING, w,
                                                 Location(in_path)).as_dict())


def upgrade_in_place(func: Callable[..., dict], in_path: str, backup: str, options: dict,
                     out: dict) -> None:
    """Upgrade ``in_path`` in place, keeping the original as ``backup`` first (an
    existing backup is kept; the new one is then ``backup.1``, ...); a file that fails
    (or has errors) is left as it is, and so is a file the upgrade does not change
    (byte for byte: no rewrite, no backup). ``details.changed`` says which."""
    fd, tmp = temp_for(in_path, "new-")
    os.close(fd)
    try:
        try:
            fill_outcome(out, func(in_path, tmp, options) or {})
        except Exception as exc:  # noqa: BLE001 - the file's outcome, named below
            fail_outcome(out, exc)
        out.update(untemp({k: out[k] for k in ("error", "diagnostics")}, tmp, in_path))
        if out["status"] == "ok" and os.path.getsize(tmp) == 0:
            out.update(status="failed", error=f"nothing was written for {in_path}")
        if out["status"] == "ok" and _same_bytes(in_path, tmp):
            out["details"]["changed"] = False
        elif out["status"] == "ok":
            Path(backup).parent.mkdir(parents=True, exist_ok=True)
            out["details"]["backup"] = str(replace_with_backup(in_path, tmp, backup))
            out["details"]["changed"] = True
    finally:
        with contextlib.suppress(OSError):
            os.remove(tmp)


def _same_bytes(a: str, b: str) -> bool:
    """True when the files ``a`` and ``b`` hold the same bytes."""
    if os.path.getsize(a) != os.path.getsize(b):
        return False
    with open(a, "rb") as fa, open(b, "rb") as fb:
        while True:
            ca, cb = fa.read(1 << 20), fb.read(1 << 20)
            if ca != cb:
                return False
            if not ca:
                return True


class Progress:
    """A small progress bar for a stream: bar, counts, failures, ETA, current file."""

    def __init__(self, total: int, stream, width: int = 28):
        self.total = total
        self.stream = stream
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last = 0.0

    def update(self, done: int, failed: int, current: str, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and not self.tty and now - self._last < 1.0 and done < self.total:
            return
        self._last = now
        frac = done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        elapsed = now - self.t0
        eta = elapsed / done * (self.total - done) if done else 0.0
        name = current if len(current) <= 40 else "..." + current[-37:]
        line = (f"[{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} "
                f"{frac * 100:3.0f}% failed {failed} ETA {_hms(eta)} {name}")
        end = "\r" if self.tty and done < self.total else "\n"
        self.stream.write(line.ljust(100)[:120] + end)
        self.stream.flush()


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
