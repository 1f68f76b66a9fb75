"""The engine boundary: engine work on a file's data runs in a supervised child process.

OCCT, VTK, pymeshlab and manifold3d are native code, and a stranger's file can make
them crash (a STEP file with one entity line written twice makes OCCT's reader
segfault), run away or eat the machine's memory. :func:`run` runs one piece of such
work in a child process under the limits of :class:`~wfbridge.limits.Limits`
(``engine_memory_bytes`` of address space, ``engine_cpu_seconds`` of CPU time,
``engine_seconds`` of wall time) and returns its result, or raises an
:class:`EngineError` whose diagnostic names the input's path and what happened:

* ``ENGINE_CRASHED`` (701): the child died by a signal (named: SIGSEGV, SIGABRT...);
* ``ENGINE_TIMEOUT`` (702): it ran past its wall or CPU time (and was killed);
* ``ENGINE_OUT_OF_MEMORY`` (703): it ran out of its address space, or the system's
  memory (killed by SIGKILL);
* ``ENGINE_FAILED`` (704): its result could not be passed back.

An exception the work raises is raised again in the caller (wfbridge's own errors
with their diagnostics), so the boundary changes nothing but what a crash costs: one
file, never the run. :func:`run_job` is the same for the one-file jobs of
:mod:`wfbridge.converters.jobs`, whose report is filled in the child and merged into
the caller's.

The child is a fork of the caller: it inherits the engines the caller has already
imported (:func:`preload`), so isolation costs a fork and the pickling of the result
(docs/performance.md, "Isolation"). Where there is no ``fork`` (Windows) the work runs
in the calling process. The child leads
its own process group, so that Ctrl-C reaches the caller, which ends the child and
every process it started; ``in_process=True`` (the Python API's default, the command
line's ``--in-process``) runs the work in the caller, as before.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import select
import signal
import struct
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

from wfbridge.diagnostics import (
    Code,
    ConversionError,
    Location,
    Report,
    make_error,
)
from wfbridge.limits import DEFAULT_LIMITS, Limits

__all__ = ["PRELOAD", "EngineError", "can_isolate", "preload", "run", "run_job", "run_reported"]

#: the environment switch that runs engine work in the calling process everywhere
IN_PROCESS_ENV = "WFBRIDGE_IN_PROCESS"

#: The engines each job's work imports (by job name), imported once by a batch before
#: its files run (:func:`preload`), so that the child process each file
#: runs in starts with them instead of importing them again.
PRELOAD: dict[str, tuple[str, ...]] = {
    "export": ("wfbridge.converters.cadexport.step", "wfbridge.converters.cadexport.brep._ocp",
               "OCP.STEPControl", "OCP.IGESControl", "OCP.XCAFDoc", "OCP.STEPCAFControl"),
    "import": ("wfbridge.converters.cadimport", "wfbridge.converters.cadimport._occ",
               "OCP.STEPCAFControl", "OCP.IGESCAFControl", "OCP.XCAFDoc"),
    "tessellate": ("wfbridge.converters.mesh.tessellate", "PythonCDT", "pymeshlab"),
    "clean": ("wfbridge.converters.mesh.meshlab", "pymeshlab", "manifold3d"),
    "render": ("wfbridge.converters.pictures.render", "vtk",
               "wfbridge.converters.cadimport._occ"),
}

_SIGNAL_WORDS = {
    "SIGSEGV": "segmentation fault", "SIGBUS": "bus error", "SIGABRT": "aborted",
    "SIGFPE": "arithmetic fault", "SIGILL": "illegal instruction",
    "SIGTRAP": "trap", "SIGSYS": "bad system call",
}


class EngineError(ConversionError):
    """Engine work that did not come back: a crash, a timeout, out of memory (7xx)."""


def can_isolate() -> bool:
    """Whether engine work runs in a child process here: False with
    ``WFBRIDGE_IN_PROCESS=1`` and where the platform has no ``fork`` (Windows), where
    it runs in the calling process."""
    if not hasattr(os, "fork"):  # pragma: no cover - Windows
        return False
    return os.environ.get(IN_PROCESS_ENV, "").strip().lower() not in ("1", "true", "yes")


def preload(modules: Iterable[str]) -> None:
    """Import ``modules`` in this process, so that every child forked after it has them
    (a batch imports its job's engines once, not once per file). A module that is
    missing is left for the work itself to report (EXTRA_MISSING)."""
    for name in modules:
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


def _error(code: Code, message: str, path: str | None) -> EngineError:
    exc = make_error(code, message, Location(path or "<string>"), cls=EngineError)
    assert isinstance(exc, EngineError)
    return exc


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a RuntimeError with its type and text."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 - engine exceptions often do not pickle
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _limit_self(limits: Limits) -> None:
    """In the child: its own process group and the resource limits."""
    import resource

    with contextlib.suppress(OSError):
        os.setpgid(0, 0)
    for which, soft, extra in ((resource.RLIMIT_AS, limits.engine_memory_bytes, 0),
                               (resource.RLIMIT_CPU, int(limits.engine_cpu_seconds) + 1, 5)):
        if soft <= 0:
            continue
        _, hard = resource.getrlimit(which)
        new_hard = soft + extra if hard == resource.RLIM_INFINITY else min(hard, soft + extra)
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(which, (min(soft, new_hard), new_hard))


def _child_main(wfd: int, func: Callable, args: tuple, kwargs: dict, limits: Limits) -> None:
    """The forked child: run, send ``(kind, value)`` back, leave without clean-up."""
    status = 0
    try:
        import faulthandler

        faulthandler.disable()  # a crash is reported by the caller, not as a traceback
        _limit_self(limits)
        try:
            msg: tuple[str, Any] = ("ok", func(*args, **kwargs))
        except MemoryError as exc:
            msg = ("oom", str(exc))
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
            msg = ("raise", _portable(exc))
        try:
            data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        except MemoryError:
            data = pickle.dumps(("oom", "while passing the result back"))
        except Exception as exc:  # noqa: BLE001 - a result that does not pickle
            data = pickle.dumps(("unpassable", f"{type(exc).__name__}: {exc}"))
        view = memoryview(struct.pack("<Q", len(data)) + data)
        while view:
            n = os.write(wfd, view)
            view = view[n:]
    except BaseException:  # noqa: BLE001 - nothing may escape a forked child
        status = 70
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(status)


def _kill(pid: int) -> None:
    """End the child and every process it started (its process group)."""
    for kill in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        with contextlib.suppress(OSError):
            kill()


def _reap(pid: int) -> int:
    while True:
        try:
            return os.waitpid(pid, 0)[1]
        except ChildProcessError:
            return 0
        except InterruptedError:  # pragma: no cover - PEP 475 retries for us
            continue


def _read_all(fd: int, pid: int, deadline: float) -> bytes | None:
    """Everything the child sends, or None when the deadline passes first."""
    chunks: list[bytes] = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        ready, _, _ = select.select([fd], [], [], min(left, 1.0))
        if ready:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)


def _verdict(status: int, data: bytes, what: str, path: str | None, limits: Limits) -> Any:
    """The child's result, its exception raised again, or the EngineError of its end."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:  # pragma: no cover - a real-time signal
            name = f"signal {sig}"
        if name == "SIGXCPU":
            raise _error(Code.ENGINE_TIMEOUT,
                         f"{what} ran past its CPU time of {limits.engine_cpu_seconds:g} s "
                         f"(Limits.engine_cpu_seconds) and was stopped; nothing of this "
                         f"file was written", path)
        if name == "SIGKILL":
            raise _error(Code.ENGINE_OUT_OF_MEMORY,
                         f"{what} was killed (SIGKILL), most likely because the system ran "
                         f"out of memory; nothing of this file was written", path)
        words = _SIGNAL_WORDS.get(name, "killed")
        raise _error(Code.ENGINE_CRASHED,
                     f"{what} crashed in native code ({name}, {words}); nothing of this "
                     f"file was written", path)
    if len(data) < 8 or len(data) - 8 != struct.unpack("<Q", data[:8])[0]:
        code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else status
        raise _error(Code.ENGINE_CRASHED,
                     f"{what} ended (exit status {code}) without passing its result back; "
                     f"nothing of this file was written", path)
    kind, value = pickle.loads(data[8:])
    if kind == "ok":
        return value
    if kind == "raise":
        raise value
    if kind == "oom":
        raise _error(Code.ENGINE_OUT_OF_MEMORY,
                     f"{what} ran out of memory (its address space is "
                     f"{limits.engine_memory_bytes / 2**30:g} GiB, "
                     f"Limits.engine_memory_bytes){': ' + value if value else ''}", path)
    raise _error(Code.ENGINE_FAILED, f"{what}: the result could not be passed back: "
                                     f"{value}", path)


def _run_forked(func: Callable, args: tuple, kwargs: dict, what: str, path: str | None,
                limits: Limits) -> Any:
    rfd, wfd = os.pipe()
    for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
        with contextlib.suppress(Exception):
            stream.flush()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child (measured through its results)
        os.close(rfd)
        _child_main(wfd, func, args, kwargs, limits)
    os.close(wfd)
    with contextlib.suppress(OSError):
        os.setpgid(pid, pid)
    deadline = time.monotonic() + limits.engine_seconds
    try:
        data = _read_all(rfd, pid, deadline)
        if data is None:
            _kill(pid)
            _reap(pid)
            raise _error(Code.ENGINE_TIMEOUT,
                         f"{what} ran past its time of {limits.engine_seconds:g} s "
                         f"(Limits.engine_seconds) and was stopped; nothing of this file "
                         f"was written", path)
        status = _reap(pid)
    except BaseException:  # Ctrl-C (or any error here): the child goes too
        _kill(pid)
        _reap(pid)
        raise
    finally:
        os.close(rfd)
    return _verdict(status, data, what, path, limits)


def run(func: Callable[..., Any], /, *args: Any, path: str | None = None,
        what: str = "the engine", limits: Limits = DEFAULT_LIMITS,
        in_process: bool = False, **kwargs: Any) -> Any:
    """``func(*args, **kwargs)`` in a supervised child process; its result.

    Args:
        path: the input the work is about (the diagnostic's place).
        what: what is running, for the message (``"import"``, ``"the thumbnail"``).
        limits: ``engine_memory_bytes``, ``engine_cpu_seconds``, ``engine_seconds``.
        in_process: run in this process instead (no isolation, no limits).

    Raises:
        EngineError: ENGINE_CRASHED, ENGINE_TIMEOUT, ENGINE_OUT_OF_MEMORY or
            ENGINE_FAILED, located at ``path``.
        Exception: whatever ``func`` raised, raised again here.
    """
    if in_process or not can_isolate():
        return func(*args, **kwargs)
    return _run_forked(func, args, kwargs, what, path, limits)


def _reported_in_child(func: Callable[..., Any], args: tuple, kwargs: dict
                       ) -> tuple[Any, BaseException | None, Report]:
    """In the child: ``func(*args, report=..., **kwargs)`` with a report of its own; its
    exception returned with the diagnostics found before it (out of memory excepted)."""
    report = Report()
    try:
        value = func(*args, report=report, **kwargs)
    except MemoryError:
        raise
    except BaseException as exc:  # noqa: BLE001 - raised again in the caller
        return None, _portable(exc), report
    return value, None, report


def run_reported(func: Callable[..., Any], /, *args: Any, report: Report,
                 path: str | None = None, what: str = "the engine",
                 limits: Limits = DEFAULT_LIMITS, in_process: bool = False,
                 **kwargs: Any) -> Any:
    """:func:`run` for work that fills a report (``func(..., report=report)``): the
    diagnostics it found in the child are added to ``report``, also when it raised."""
    if in_process or not can_isolate():
        return func(*args, report=report, **kwargs)
    value, exc, found = run(_reported_in_child, func, args, kwargs, path=path, what=what,
                            limits=limits)
    report.extend(found)
    if exc is not None:
        raise exc
    return value


def run_job(func: Callable[..., dict], in_path: str, out_path: str | None, options: dict,
            report: Report | None = None, *, what: str | None = None,
            limits: Limits = DEFAULT_LIMITS, in_process: bool = False) -> dict:
    """A job of :mod:`wfbridge.converters.jobs` through :func:`run`: the same dict, with
    the diagnostics the job found in the child added to ``report``.

    Raises:
        EngineError: the child did not come back (crash, timeout, out of memory).
        Exception: what the job raised, after its diagnostics so far are in ``report``.
    """
    report = report if report is not None else Report()
    name = what or str(getattr(func, "__name__", "the job"))
    if not _takes_report(func):  # a job of register_job's (in, out, options) form
        res = dict(run(func, in_path, out_path, options, path=in_path, what=name,
                       limits=limits, in_process=in_process) or {})
        if res.get("report") is not None:
            report.extend(res["report"])
    else:
        res = dict(run_reported(func, in_path, out_path, options, report=report,
                                path=in_path, what=name, limits=limits,
                                in_process=in_process) or {})
    res["report"] = report
    return res


def _takes_report(func: Callable[..., Any]) -> bool:
    import inspect

    try:
        params = inspect.signature(func).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False
    return "report" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())
