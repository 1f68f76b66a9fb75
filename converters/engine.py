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
imported (:func:`preload`). A single command forks one child for its file; a batch
(``reuse=True``) keeps one server child per worker that runs its files one after the
other and is forked again after a file that ended it, so that a file costs the
passing of its arguments and result, not a fork of a process with OCCT loaded
(docs/performance.md, "Isolation"). Where there is no ``fork`` (Windows) the work runs
in the calling process. The child leads
its own process group, so that Ctrl-C reaches the caller, which ends the child and
every process it started; ``in_process=True`` (the Python API's default, the command
line's ``--in-process``) runs the work in the caller, as before.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import os
import pickle
import select
import signal
import struct
import sys
import threading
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

__all__ = ["PRELOAD", "EngineError", "can_isolate", "preload", "run", "run_job", "run_reported",
           "stop_servers"]

#: the environment switch that runs engine work in the calling process everywhere
IN_PROCESS_ENV = "WFBRIDGE_IN_PROCESS"

#: the OCP names (every OCP package the converters use): the table loaded by its call
OCP_NAMES = "wfbridge.converters.ocp:ocp"

#: The engines each job's work imports (by job name), imported once by a batch before
#: its files run (:func:`preload`), so that the child process each file
#: runs in starts with them instead of importing them again.
PRELOAD: dict[str, tuple[str, ...]] = {
    "export": ("wfbridge.converters.cadexport.step", OCP_NAMES),
    "import": ("wfbridge.converters.cadimport", OCP_NAMES),
    "tessellate": ("wfbridge.converters.mesh.tessellate", "PythonCDT", "pymeshlab"),
    "clean": ("wfbridge.converters.mesh.meshlab", "pymeshlab", "manifold3d"),
    "render": ("wfbridge.converters.pictures.render", "vtk", OCP_NAMES),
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
    (a batch imports its job's engines once, not once per file); ``module:function``
    also calls the function (the OCP names are loaded by ``ocp()``, not by importing
    their module). A module that is missing is left for the work itself to report
    (EXTRA_MISSING)."""
    for entry in modules:
        name, _, call = entry.partition(":")
        with contextlib.suppress(ImportError):
            mod = importlib.import_module(name)
            if call:
                getattr(mod, call)()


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


def _limit_self(limits: Limits, cpu: bool = True) -> None:
    """In the child: its own process group and the resource limits (the CPU time per
    task, for a server, is set by :func:`_cpu_budget`)."""
    import faulthandler
    import resource

    faulthandler.disable()  # a crash is reported by the caller, not as a traceback
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)
    limits_to_set = [(resource.RLIMIT_AS, limits.engine_memory_bytes, 0)]
    if cpu:
        limits_to_set.append((resource.RLIMIT_CPU, int(limits.engine_cpu_seconds) + 1, 5))
    for which, soft, extra in limits_to_set:
        if soft <= 0:
            continue
        _, hard = resource.getrlimit(which)
        new_hard = soft + extra if hard == resource.RLIM_INFINITY else min(hard, soft + extra)
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(which, (min(soft, new_hard), new_hard))


def _cpu_budget(seconds: float) -> None:
    """In a server child: SIGXCPU once this task has used ``seconds`` of CPU time."""
    import resource

    use = resource.getrusage(resource.RUSAGE_SELF)
    soft = int(use.ru_utime + use.ru_stime + seconds) + 1
    _, hard = resource.getrlimit(resource.RLIMIT_CPU)
    if hard != resource.RLIM_INFINITY:
        soft = min(soft, hard)
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_CPU, (soft, hard))


def _outcome(func: Callable, args: tuple, kwargs: dict) -> tuple[str, Any]:
    """``(kind, value)``: the result, the exception, or out of memory."""
    try:
        return ("ok", func(*args, **kwargs))
    except MemoryError as exc:
        return ("oom", str(exc))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
        return ("raise", _portable(exc))


def _frame(msg: tuple[str, Any]) -> bytes:
    """The message as it crosses the pipe: its length, then its pickle."""
    try:
        data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
    except MemoryError:
        data = pickle.dumps(("oom", "while passing the result back"))
    except Exception as exc:  # noqa: BLE001 - a result that does not pickle
        data = pickle.dumps(("unpassable", f"{type(exc).__name__}: {exc}"))
    return struct.pack("<Q", len(data)) + data


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _leave(status: int) -> None:
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(status)


def _child_main(wfd: int, func: Callable, args: tuple, kwargs: dict, limits: Limits) -> None:
    """The forked child of one call: run, send the outcome, leave without clean-up."""
    status = 0
    try:
        _limit_self(limits)
        _write_all(wfd, _frame(_outcome(func, args, kwargs)))
    except BaseException:  # noqa: BLE001 - nothing may escape a forked child
        status = 70
    finally:
        _leave(status)


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes | None:
    """``n`` bytes from ``fd``; None at end of file first. Raises TimeoutError when the
    deadline (``time.monotonic()``) passes first."""
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            if not select.select([fd], [], [], min(left, 1.0))[0]:
                continue
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _read_message(fd: int, deadline: float | None) -> tuple[str, Any] | None:
    """One framed message, or None when the writer went away before it was whole."""
    head = _read_exact(fd, 8, deadline)
    if head is None:
        return None
    body = _read_exact(fd, struct.unpack("<Q", head)[0], deadline)
    return None if body is None else pickle.loads(body)


def _serve(rfd: int, wfd: int, limits: Limits) -> None:
    """A server child: run the calls it is sent, one at a time, until its pipe closes."""
    status = 0
    try:
        _limit_self(limits, cpu=False)
        while True:
            call = _read_message(rfd, None)
            if call is None:
                break
            func, args, kwargs, cpu_seconds = call[1]
            _cpu_budget(cpu_seconds)
            msg = _outcome(func, args, kwargs)
            _write_all(wfd, _frame(msg))
            if msg[0] == "oom":  # its heap is not to be trusted with the next file
                break
    except BaseException:  # noqa: BLE001 - nothing may escape a forked child
        status = 70
    finally:
        _leave(status)


def _kill(pid: int) -> None:
    """End the child and every process it started (its process group)."""
    for kill in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        with contextlib.suppress(OSError):
            kill()


def _reap(pid: int) -> int:
    try:
        return os.waitpid(pid, 0)[1]
    except ChildProcessError:
        return 0


def _death(status: int, what: str, path: str | None, limits: Limits) -> EngineError:
    """The error of a child that ended without its answer."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:  # pragma: no cover - a real-time signal
            name = f"signal {sig}"
        if name == "SIGXCPU":
            return _error(Code.ENGINE_TIMEOUT,
                          f"{what} ran past its CPU time of {limits.engine_cpu_seconds:g} s "
                          f"(Limits.engine_cpu_seconds) and was stopped; nothing of this "
                          f"file was written", path)
        if name == "SIGKILL":
            return _error(Code.ENGINE_OUT_OF_MEMORY,
                          f"{what} was killed (SIGKILL), most likely because the system ran "
                          f"out of memory; nothing of this file was written", path)
        words = _SIGNAL_WORDS.get(name, "killed")
        return _error(Code.ENGINE_CRASHED,
                      f"{what} crashed in native code ({name}, {words}); nothing of this "
                      f"file was written", path)
    code = os.WEXITSTATUS(status) if os.WIFEXITED(status) else status
    return _error(Code.ENGINE_CRASHED,
                  f"{what} ended (exit status {code}) without passing its result back; "
                  f"nothing of this file was written", path)


def _timeout(what: str, path: str | None, limits: Limits) -> EngineError:
    return _error(Code.ENGINE_TIMEOUT,
                  f"{what} ran past its time of {limits.engine_seconds:g} s "
                  f"(Limits.engine_seconds) and was stopped; nothing of this file was "
                  f"written", path)


def _answer(msg: tuple[str, Any], what: str, path: str | None, limits: Limits) -> Any:
    """The child's result, or its exception raised again, or the error it reported."""
    kind, value = msg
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


def _flush_streams() -> None:
    for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
        with contextlib.suppress(Exception):
            stream.flush()


def _fork() -> int:
    """``os.fork()`` with SIGINT held back across it, so that a Ctrl-C is raised in the
    caller after the fork, never inside it (an exception there could leave a child
    running the caller's code). The child ignores SIGINT: the caller ends it."""
    _flush_streams()
    parent = os.getpid()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pid = os.fork()
    except BaseException:
        if os.getpid() != parent:  # pragma: no cover - raised in the child's fork hooks
            os._exit(70)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        raise
    if pid == 0:  # pragma: no cover - the child
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        except BaseException:  # noqa: BLE001 - a Ctrl-C already on its way
            os._exit(70)
        return 0
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a Ctrl-C held back arrives here
    return pid


def _run_forked(func: Callable, args: tuple, kwargs: dict, what: str, path: str | None,
                limits: Limits) -> Any:
    """One call in a child forked for it."""
    rfd, wfd = os.pipe()
    pid = _fork()
    if pid == 0:  # pragma: no cover - the child (measured through its results)
        try:
            os.close(rfd)
        finally:
            _child_main(wfd, func, args, kwargs, limits)
    os.close(wfd)
    with contextlib.suppress(OSError):
        os.setpgid(pid, pid)
    try:
        msg = _read_message(rfd, time.monotonic() + limits.engine_seconds)
    except TimeoutError:
        _kill(pid)
        _reap(pid)
        raise _timeout(what, path, limits) from None
    except BaseException:  # Ctrl-C (or any error here): the child goes too
        _kill(pid)
        _reap(pid)
        raise
    finally:
        os.close(rfd)
    status = _reap(pid)
    if msg is None:
        raise _death(status, what, path, limits)
    return _answer(msg, what, path, limits)


class _Server:
    """A child forked once that runs many calls (a batch's files), so that each call
    costs the passing of its arguments and result, not a fork of a process that has
    the engines loaded. A call that kills it, hangs or runs out of memory costs that
    call; the next call forks a new one."""

    def __init__(self, limits: Limits):
        self.limits = limits
        self.pid = 0
        self.owner = 0
        self.to_child = self.from_child = -1

    def _start(self) -> None:
        req_r, req_w = os.pipe()
        resp_r, resp_w = os.pipe()
        pid = _fork()
        if pid == 0:  # pragma: no cover - the child
            try:
                os.close(req_w)
                os.close(resp_r)
            finally:
                _serve(req_r, resp_w, self.limits)
        os.close(req_r)
        os.close(resp_w)
        with contextlib.suppress(OSError):
            os.setpgid(pid, pid)
        self.pid, self.owner = pid, os.getpid()
        self.to_child, self.from_child = req_w, resp_r

    def stop(self) -> int:
        """End the child (killed if it does not leave at once); its wait status."""
        if not self.pid or self.owner != os.getpid():
            self.pid = 0
            return 0
        for fd in (self.to_child, self.from_child):
            with contextlib.suppress(OSError):
                os.close(fd)
        _kill(self.pid)
        status = _reap(self.pid)
        self.pid = 0
        return status

    def call(self, func: Callable, args: tuple, kwargs: dict, what: str,
             path: str | None) -> Any:
        if not self.pid or self.owner != os.getpid():  # none yet, or inherited by a fork
            self._start()
        limits = self.limits
        task = _frame(("call", (func, args, kwargs, limits.engine_cpu_seconds)))
        try:
            _write_all(self.to_child, task)
            msg = _read_message(self.from_child, time.monotonic() + limits.engine_seconds)
        except TimeoutError:
            self.stop()
            raise _timeout(what, path, limits) from None
        except BrokenPipeError:
            msg = None
        except BaseException:  # Ctrl-C: the child goes too
            self.stop()
            raise
        if msg is None:
            os.close(self.to_child)
            os.close(self.from_child)
            status = _reap(self.pid)
            self.pid = 0
            raise _death(status, what, path, limits)
        if msg[0] == "oom":
            self.stop()
        return _answer(msg, what, path, limits)


#: server children by (limits, thread): the threads of a dask worker each have their own
_SERVERS: dict[tuple[Limits, int], _Server] = {}
_SERVERS_LOCK = threading.Lock()


def _server(limits: Limits) -> _Server:
    key = (limits, threading.get_ident())
    with _SERVERS_LOCK:
        server = _SERVERS.get(key)
        if server is None:
            server = _SERVERS[key] = _Server(limits)
            if len(_SERVERS) == 1:
                atexit.register(stop_servers)
    return server


def stop_servers() -> None:
    """End the server children of this process (:func:`run` with ``reuse=True``)."""
    with _SERVERS_LOCK:
        servers = list(_SERVERS.values())
    for server in servers:
        server.stop()


def _picklable(*values: Any) -> bool:
    try:
        pickle.dumps(values)
        return True
    except Exception:  # noqa: BLE001 - anything that does not pickle runs one-shot
        return False


def run(func: Callable[..., Any], /, *args: Any, path: str | None = None,
        what: str = "the engine", limits: Limits = DEFAULT_LIMITS,
        in_process: bool = False, reuse: bool = False, **kwargs: Any) -> Any:
    """``func(*args, **kwargs)`` in a supervised child process; its result.

    Args:
        path: the input the work is about (the diagnostic's place).
        what: what is running, for the message (``"import"``, ``"the thumbnail"``).
        limits: ``engine_memory_bytes``, ``engine_cpu_seconds``, ``engine_seconds``.
        in_process: run in this process instead (no isolation, no limits).
        reuse: run in this process's server child (forked once, forked again after a
            call that ended it), not in a child forked for this call: a batch's way,
            many calls at the cost of one fork. ``func`` and the arguments must pickle
            (a module-level function); otherwise the call runs in a child of its own.

    Raises:
        EngineError: ENGINE_CRASHED, ENGINE_TIMEOUT, ENGINE_OUT_OF_MEMORY or
            ENGINE_FAILED, located at ``path``.
        Exception: whatever ``func`` raised, raised again here.
    """
    if in_process or not can_isolate():
        return func(*args, **kwargs)
    if reuse and _picklable(func, args, kwargs):
        return _server(limits).call(func, args, kwargs, what, path)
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
                 reuse: bool = False, **kwargs: Any) -> Any:
    """:func:`run` for work that fills a report (``func(..., report=report)``): the
    diagnostics it found in the child are added to ``report``, also when it raised."""
    if in_process or not can_isolate():
        return func(*args, report=report, **kwargs)
    value, exc, found = run(_reported_in_child, func, args, kwargs, path=path, what=what,
                            limits=limits, reuse=reuse)
    report.extend(found)
    if exc is not None:
        raise exc
    return value


def _without_result(func: Callable[..., dict], *args: Any, **kwargs: Any) -> dict:
    """The job's dict less its ``result`` (the converter's own object, which may hold a
    whole mesh: a batch keeps only the report and the details)."""
    res = dict(func(*args, **kwargs) or {})
    res.pop("result", None)
    return res


def run_job(func: Callable[..., dict], in_path: str, out_path: str | None, options: dict,
            report: Report | None = None, *, what: str | None = None,
            limits: Limits = DEFAULT_LIMITS, in_process: bool = False,
            reuse: bool = False, result: bool = True) -> dict:
    """A job of :mod:`wfbridge.converters.jobs` through :func:`run`: the same dict, with
    the diagnostics the job found in the child added to ``report``.

    ``result=False`` leaves the job's ``result`` in the child (a batch needs only the
    report and the details).

    Raises:
        EngineError: the child did not come back (crash, timeout, out of memory).
        Exception: what the job raised, after its diagnostics so far are in ``report``.
    """
    report = report if report is not None else Report()
    name = what or str(getattr(func, "__name__", "the job"))
    takes_report = _takes_report(func)
    call: tuple = (func,) if result else (_without_result, func)
    if not takes_report:  # a job of register_job's (in, out, options) form
        res = dict(run(*call, in_path, out_path, options, path=in_path, what=name,
                       limits=limits, in_process=in_process, reuse=reuse) or {})
        if res.get("report") is not None:
            report.extend(res["report"])
    else:
        res = dict(run_reported(*call, in_path, out_path, options, report=report,
                                path=in_path, what=name, limits=limits,
                                in_process=in_process, reuse=reuse) or {})
    res["report"] = report
    return res


def _takes_report(func: Callable[..., Any]) -> bool:
    import inspect

    try:
        params = inspect.signature(func).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins
        return False
    return "report" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())
