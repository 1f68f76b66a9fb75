"""Batch runner: one job over many files, in worker processes or on a dask cluster.

Public API::

    JOBS                                   # registry: name -> Job
    register_job(name, func, suffix)       # func(in_path, out_path, options) -> dict
    expand_inputs(inputs, job="upgrade") -> list[(path, relative output stem)]
    run_batch(job, inputs, outdir, *, jobs=None, skip_existing=False, report_path=None,
              scheduler=None, progress=False, options=None, on_result=None) -> BatchResult

Every file runs in its own try/except inside the worker: a file that fails (or
disappears, or cannot be read) becomes a ``failed`` outcome with its error and
diagnostics, and the others go on. ``scheduler`` (a ``tcp://`` address, a dask
``Client`` or ``"local"``) runs the same code path through
``Client.get_executor()``, a :class:`concurrent.futures.Executor`.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from wfbridge.atomic import atomic_open
from wfbridge.diagnostics import Code, Location, ObjFileError, make_error
from wfbridge.limits import DEFAULT_LIMITS

from .. import jobs as builtin_jobs
from ..engine import PRELOAD, can_isolate, preload, run_job, stop_servers
from .executors import cluster_workers, executor, pool_size
from .files import (
    check_input,
    check_inside_root,
    check_places,
    check_report_path,
    check_run,
    expand_inputs_for,
    input_roots,
    refuse_overlap,
    root_of,
    shorten,
    sweep_temporaries,
)
from .output import Progress, fail_outcome, produce_output, upgrade_in_place
from .results import BatchResult

__all__ = [
    "JOBS",
    "BatchResult",
    "Job",
    "expand_inputs",
    "register_job",
    "run_batch",
    "run_one",
]


# --------------------------------------------------------------------------- jobs


@dataclass(frozen=True)
class Job:
    """A batch job: ``func(in_path, out_path, options) -> dict`` (keys ``report`` and
    ``details``, both optional) and the default output suffix.

    ``check(options, suffix)``, when given, validates the options once before any
    file runs and raises ValueError for a bad one (a usage error of the batch, not a
    failure of every file). ``extensions`` are the input suffixes a folder expands to.
    The built-in jobs are the functions of :mod:`wfbridge.converters.jobs`, the same
    ones ``wfbridge VERB`` runs for a single file."""

    name: str
    func: Callable[..., dict]
    suffix: str
    check: Callable[[dict, str], None] | None = None
    extensions: tuple[str, ...] = (".obj",)

    @property
    def validate(self) -> Callable[[dict, str], None] | None:
        """The option check (``check`` under the name it is used by)."""
        return self.check


#: Input extensions a folder expands to, per job.
MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".3mf")
FOLDER_EXTENSIONS = {"clean": MESH_EXTENSIONS}

_J = builtin_jobs
JOBS: dict[str, Job] = {
    "export": Job("export", _J.export, ".step", _J.validate_export),
    "upgrade": Job("upgrade", _J.upgrade, ".obj"),
    "tessellate": Job("tessellate", _J.tessellate, ".obj", _J.validate_tessellate),
    "clean": Job("clean", _J.clean, ".obj", _J.validate_clean, MESH_EXTENSIONS),
}


def register_job(name: str, func: Callable[[str, str, dict], dict], suffix: str = ".obj"
                 ) -> None:
    """Add a job to the registry (it must be importable by the worker processes)."""
    JOBS[name] = Job(name, func, suffix)


def _job(job: str | Job) -> Job:
    """The Job for a name in this process's JOBS (or the Job itself).

    Raises:
        OptionError: an unknown job name (a ValueError).
    """
    if isinstance(job, Job):
        return job
    if job not in JOBS:
        raise builtin_jobs.option_error(
            f"unknown job {job!r}; jobs are {', '.join(sorted(JOBS))}")
    return JOBS[job]


def _outcome(in_path: str, out_path: str | None, status: str,
             error: str | None = None, error_type: str | None = None) -> dict[str, Any]:
    """A file's outcome record (the shape of the report's ``files`` entries)."""
    return {"input": in_path, "output": out_path, "status": status, "error": error,
            "error_type": error_type, "code": None, "diagnostics": [], "details": {},
            "seconds": 0.0}


#: The key of ``options`` that carries the runner's own settings to run_one (taken out
#: before the job sees the options): ``keep_failed``, ``in_place``, ``isolate``,
#: ``roots`` (:func:`~wfbridge.converters.batch.files.input_roots`) and ``reserved``
#: (the run's input and output suffixes, never copied beside an output).
POLICY_KEY = "batch_policy"


def run_one(job: str | Job, in_path: str, out_path: str, options: dict) -> dict:
    """Run one file; never raises (a failure is an outcome).

    ``job`` is a :class:`Job` or a name in this process's JOBS. run_batch passes the
    Job itself, so that a job registered in the parent also runs in spawned worker
    processes (its function must be importable there, i.e. defined in a module).
    The output is written to a temporary file beside ``out_path`` and renamed only
    when the file did not fail and the output is not empty; with
    ``options[POLICY_KEY]["in_place"]`` the input is replaced and ``out_path`` is
    its backup. Unless ``options[POLICY_KEY]["isolate"]`` is False, the job runs through
    the engine boundary (:func:`wfbridge.converters.engine.run_job`): a crash, a
    timeout or running out of memory is this file's ENGINE_* failure, nothing more.
    """
    t0 = time.perf_counter()
    options = dict(options or {})
    policy = options.pop(POLICY_KEY, None) or {}
    in_place = bool(policy.get("in_place"))
    out = _outcome(in_path, in_path if in_place else out_path, "ok")
    try:
        ref = _job(job)
        func = ref.func
        if policy.get("isolate", True) and can_isolate():
            preload(PRELOAD.get(ref.name, ()))
            func = partial(run_job, func, what=ref.name, reuse=True, result=False)
        check_input(in_path)
        root, tree = root_of(in_path, policy.get("roots"))
        if tree:  # found in an input folder: it must resolve inside it
            check_inside_root(in_path, root)
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        if in_place:
            upgrade_in_place(func, in_path, out_path, options, out)
        else:
            produce_output(func, in_path, out_path, options, out,
                           bool(policy.get("keep_failed")),
                           (root, tuple(policy.get("reserved", ()))))
    except Exception as exc:  # noqa: BLE001 - one file never stops the batch
        fail_outcome(out, exc)
    out["seconds"] = round(time.perf_counter() - t0, 4)
    if out["status"] == "failed" or not os.path.exists(out["output"]):
        out["output"] = None
    return out


# --------------------------------------------------------------------------- inputs


def expand_inputs(inputs: Iterable[str | os.PathLike], job: str | Job = "upgrade"
                  ) -> list[tuple[str, str]]:
    """Files for the inputs: folders (recursively, by extension), globs and files.

    Returns:
        [(path, output stem)] in a stable order, without duplicates; the stem keeps
        the folder structure below a folder input (or the literal folder of a glob),
        else it is the file name; stems never collide (see
        :func:`wfbridge.converters.batch.files.distinct_stems`).
    """
    exts = job.extensions if isinstance(job, Job) else FOLDER_EXTENSIONS.get(
        job, JOBS[job].extensions if job in JOBS else (".obj",))
    return expand_inputs_for(inputs, exts)


# --------------------------------------------------------------------------- progress


# --------------------------------------------------------------------------- results


# --------------------------------------------------------------------------- running


def _failed_marker(out_path: str) -> str:
    """The hidden file next to an output that says its last run failed."""
    d, name = os.path.split(out_path)
    return os.path.join(d, f".{name}.wfbridge-failed")


def _mark(out_path: str, o: dict) -> None:
    """Keep the failed marker of an output in step with its last outcome (so that
    ``skip_existing`` never skips a file whose previous run failed)."""
    marker = _failed_marker(out_path)
    try:
        if o["status"] == "failed":
            if os.path.exists(out_path):
                with atomic_open(marker, "w", encoding="utf-8") as fh:
                    json.dump({"input": o["input"], "error": o["error"]}, fh, default=str)
                    fh.write("\n")
            elif os.path.lexists(marker):
                os.remove(marker)
        elif o["status"] == "ok" and os.path.lexists(marker):
            os.remove(marker)
    except OSError:  # the marker is advisory (ObjFileError included); the outcome counts
        pass


def _worker_failed(path: str, exc: BaseException) -> dict:
    """The outcome of a file whose worker failed (code WORKER_FAILED)."""
    o = _outcome(path, None, "failed", f"worker failed: {exc}", type(exc).__name__)
    o["code"] = int(Code.WORKER_FAILED)
    return o


def _run_isolated(job_ref: Job, items, options):
    """Run files lost by a broken process pool one at a time in a single-worker pool,
    so that a worker death is the outcome of the file that caused it only.

    Yields:
        (index, outcome).
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("spawn")
    ex = None
    try:
        for k, path, out_path in items:
            if ex is None:
                ex = ProcessPoolExecutor(max_workers=1, mp_context=ctx)
            try:
                o = ex.submit(run_one, job_ref, path, out_path, options).result()
            except BrokenProcessPool as exc:
                o = _worker_failed(path, exc)
                o["error"] = ("worker process died while converting this file "
                              f"(out of memory or a crash in native code): {exc}")
                ex.shutdown(wait=True, cancel_futures=True)
                ex = None
                if not os.path.exists(out_path):
                    o["output"] = None
                else:
                    o["output"] = out_path
            except Exception as exc:  # noqa: BLE001 - still one file's outcome
                o = _worker_failed(path, exc)
            yield k, o
    finally:
        if ex is not None:
            ex.shutdown(wait=True, cancel_futures=True)


_Item = tuple[int, str, str]  # (index in the input order, input path, output path)


def _plan(files: list[tuple[str, str]], outdir: Path | None, suffix: str,
          skip_existing: bool, backup_dir: str | None = None
          ) -> tuple[list[dict | None], list[_Item]]:
    """(outcomes with the skipped files filled in, the files to run).

    Without ``outdir`` (in place) each item's output path is the backup of its input:
    ``IN.bak`` beside it, or the input's stem under ``backup_dir``."""
    outcomes: list[dict | None] = [None] * len(files)
    todo: list[_Item] = []
    for k, (path, stem) in enumerate(files):
        if outdir is None:
            todo.append((k, path, str(Path(backup_dir) / (stem + Path(path).suffix))
                         if backup_dir else path + ".bak"))
            continue
        out_path = str(outdir / (stem + suffix))
        sweep_temporaries(out_path)
        # a file whose previous run failed is never skipped, even if it left an output;
        # an output under the final name is complete (it is renamed only when done)
        if skip_existing and os.path.exists(out_path) and not os.path.exists(
                _failed_marker(out_path)):
            outcomes[k] = _outcome(path, out_path, "skipped")
        else:
            todo.append((k, path, out_path))
    return outcomes, todo


class _Recorder:
    """Collects outcomes as they arrive: marker files, callback, progress bar."""

    def __init__(self, outcomes: list[dict | None], todo: list[_Item], bar: Progress | None,
                 on_result: Callable[[dict], None] | None, in_place: bool = False):
        self.started = time.time_ns() - 20_000_000  # file times lag the clock by a tick
        self.outcomes = outcomes
        self.out_paths = {k: out_path for k, _, out_path in todo}
        self.bar = bar
        self.on_result = on_result
        self.done = len(outcomes) - len(todo)
        self.failed = 0
        self.in_place = in_place

    def __call__(self, k: int, o: dict) -> None:
        self.outcomes[k] = o
        self.done += 1
        self.failed += o["status"] == "failed"
        if not self.in_place:
            _mark(self.out_paths[k], o)
        if self.on_result is not None:
            self.on_result(o)
        if self.bar is not None:
            self.bar.update(self.done, self.failed, os.path.basename(o["input"]))


def _run_pool(ex: Executor, job: Job, todo: list[_Item], options: dict,
              record: _Recorder) -> list[_Item]:
    """Run the files on an executor, recording each outcome.

    Returns:
        The files a broken process pool lost (a worker died: which file did it is
        unknown, so each is run again in isolation by :func:`_rerun_lost`).
    """
    lost: list[_Item] = []
    futures = {}

    def collect(fut, item: _Item) -> None:
        k, path, _ = item
        try:
            o = fut.result()
        except BrokenProcessPool:
            lost.append(item)
            return
        except Exception as exc:  # a worker died: still one file's outcome
            o = _worker_failed(path, exc)
        record(k, o)

    for item in todo:
        k, path, out_path = item
        try:
            fut = ex.submit(run_one, job, path, out_path, options)
        except BrokenProcessPool:
            lost.append(item)
            continue
        if fut.done():  # run in this process: recorded at once (progress; Ctrl-C keeps it)
            collect(fut, item)
        else:
            futures[fut] = item
    for fut in as_completed(futures):
        collect(fut, futures[fut])
    return lost


def _rerun_lost(job: Job, lost: list[_Item], options: dict, record: _Recorder) -> None:
    """Run the files a broken pool lost one at a time (see :func:`_run_isolated`)."""
    for k, o in _run_isolated(job, sorted(lost), options):
        record(k, o)


def _written_when_interrupted(outcomes: list[dict | None], todo: list[_Item],
                              started: int) -> None:
    """Ctrl-C can land between a file's output being renamed into place and its outcome
    being recorded: such a file (its output there, written since ``started``) is listed
    ``ok``, with a note that its diagnostics were not recorded, not as ``not run``."""
    for k, path, out_path in todo:
        if outcomes[k] is not None:
            continue
        try:
            written = os.stat(out_path).st_mtime_ns >= started
        except OSError:
            continue
        if written:
            o = _outcome(path, out_path, "ok")
            o["details"]["interrupted"] = ("the output was written as the run was "
                                           "interrupted; its diagnostics were not recorded")
            outcomes[k] = o


def _write_report(result: BatchResult, outcomes: list[dict | None], t0: float,
                  report_path: str | os.PathLike | None,
                  files: list[tuple[str, str]] | None = None) -> BatchResult:
    """Fill in the outcomes and the time, and write the JSON report when asked.

    With ``files`` (an interrupted run), the files that did not run are listed as
    ``not run``."""
    if files is not None:
        outcomes = [o if o is not None else _outcome(files[k][0], None, "not run")
                    for k, o in enumerate(outcomes)]
    result.outcomes = [o for o in outcomes if o is not None]
    result.seconds = time.perf_counter() - t0
    if report_path is not None:
        result.write_report(report_path)
    return result


def _suffix(job: Job, options: dict, suffix: str | None) -> str:
    """The output suffix: ``suffix``, else ``options["format"]`` (taken out), else the
    job's."""
    if suffix is not None:
        return suffix
    fmt = options.pop("format", None)
    return ("." + fmt.lstrip(".")) if fmt else job.suffix


def _connect(jobs: int, scheduler):
    """``executor(jobs, scheduler)`` with a short connect timeout for a dask address.

    Raises:
        OptionError: the scheduler cannot be reached (a usage error).
    """
    if scheduler is None or not isinstance(scheduler, str) or scheduler == "local":
        return executor(jobs, scheduler)
    seconds = DEFAULT_LIMITS.scheduler_connect_seconds
    try:
        import dask
    except ImportError:
        return executor(jobs, scheduler)  # executor() says which extra is missing
    try:
        with dask.config.set({"distributed.comm.timeouts.connect": f"{seconds}s"}):
            return executor(jobs, scheduler)
    except Exception as exc:  # noqa: BLE001 - dask raises many kinds; each is "unreachable"
        raise builtin_jobs.option_error(
            f"cannot reach the dask scheduler {scheduler!r} within {seconds:g} s "
            f"(Limits.scheduler_connect_seconds): {shorten(str(exc), 200)}") from exc


def _nothing_matched(job: Job, inputs: list[str]) -> Exception:
    """FILE_UNREADABLE for inputs that match no file (exit 2; docs/cli.md, batch)."""
    names = ", ".join(str(i) for i in inputs) or "(none)"
    kinds = " ".join(job.extensions)
    return make_error(Code.FILE_UNREADABLE, f"no input file: {names} match no file (folders "
                      f"are searched for {kinds} files)",
                      Location(str(inputs[0]) if inputs else "<batch>"), cls=ObjFileError)


def _files(job: Job, inputs: list[str], outdir, suffix: str, skip_existing: bool,
           backup_dir) -> tuple[list[tuple[str, str]], list[dict | None], list[_Item]]:
    """(the input files with their output stems, the outcomes so far, the files to run);
    refuses outputs or backups that overlap the inputs (OUTPUT_IS_INPUT)."""
    files = expand_inputs(inputs, job)
    if not files:
        raise _nothing_matched(job, inputs)
    out_root = None if outdir is None else Path(outdir)
    outcomes, todo = _plan(files, out_root, suffix, skip_existing,
                           None if backup_dir is None else str(backup_dir))
    if out_root is not None:
        refuse_overlap(inputs, out_root, [(path, str(out_root / (stem + suffix)))
                                          for path, stem in files])
    elif backup_dir is not None:  # backups inside an input folder would be read next time
        refuse_overlap(inputs, backup_dir, [])
    return files, outcomes, todo


def _policy(job: Job, inputs: list[str], files: list[tuple[str, str]], suffix: str,
            **flags: bool) -> dict:
    """The runner's settings for run_one (see POLICY_KEY): ``flags``, the inputs' roots
    and the suffixes of the run's inputs and outputs (never copied beside an output)."""
    reserved = {suffix.lower(), *(e.lower() for e in job.extensions),
                *(Path(path).suffix.lower() for path, _ in files)}
    return {**flags, "roots": input_roots(inputs), "reserved": sorted(reserved - {""})}


def _close(close: Callable[[], None]) -> None:
    """Close the executor, then this process's server children, so that the next run
    forks from this process as it is then."""
    close()
    stop_servers()


def run_batch(
    job: str | Job,
    inputs: list[str],
    outdir: str | os.PathLike | None,
    *,
    jobs: int | None = None,
    skip_existing: bool = False,
    report_path: str | os.PathLike | None = None,
    scheduler=None,
    progress=False,
    options: dict | None = None,
    suffix: str | None = None,
    on_result: Callable[[dict], None] | None = None,
    keep_failed: bool = False,
    in_place: bool = False,
    backup_dir: str | os.PathLike | None = None,
    in_process: bool = False,
) -> BatchResult:
    """Run a job over files, folders and globs; one failing file never stops the others.

    Args:
        job: ``export``, ``upgrade``, ``tessellate``, ``clean``, a registered job's
            name, or a :class:`Job`.
        inputs: files, folders (searched recursively) and glob patterns.
        outdir: output folder (created); outputs keep the folder structure of folder
            inputs and globs, and never collide. None with ``in_place``.
        jobs: worker processes (1 runs in this process); None: the usable cores, at
            most one per file (:func:`~wfbridge.converters.batch.executors.pool_size`).
        skip_existing: leave out files whose output exists (outcome ``skipped``),
            unless their last run failed (a hidden ``.NAME.wfbridge-failed`` marker
            next to the output records that). Outputs appear under their final name
            only when complete, so an existing output is a complete one.
        report_path: write the JSON report (each file's outcome and diagnostics) here,
            atomically, also when the run is interrupted (Ctrl-C).
        scheduler: dask scheduler address ``tcp://host:port``, a ``Client``, or
            ``"local"`` for an in-process cluster; None uses worker processes.
        progress: True (stderr) or a text stream for the progress bar; False for none.
        options: passed to the job function (e.g. ``{"stech": "cparma 2 2"}``).
        suffix: output suffix (default: the job's, e.g. ``.step`` for export;
            ``options["format"]`` also sets it for tessellate and clean).
        on_result: called with each outcome as it arrives (in completion order).
        keep_failed: keep the output of a failed file as ``OUT.failed``.
        in_place: replace each input (``upgrade`` only), keeping a backup
            (``IN.bak``, or under ``backup_dir``).
        in_process: run each file's work in the worker (or this process) itself, not
            in a supervised child process of its own (:mod:`wfbridge.converters.engine`):
            a crash in native code then ends the worker (or the run, with ``jobs=1``).

    Returns:
        BatchResult (``exit_code`` is 1 when any file failed).

    Raises:
        ValueError: unknown job, a bad option value, an option the job's ``check``
            refuses, or an unreachable scheduler (an
            :class:`~wfbridge.converters.jobs.OptionError`, code OPTION_INVALID).
        ObjFileError: OUTPUT_IS_INPUT (an output folder inside an input folder, an
            output that is an input), FILE_UNWRITABLE (the report path) or
            FILE_UNREADABLE (the inputs match no file at all).
        MissingExtraError: a dask scheduler without dask installed.
    """
    job_ref = _job(job)
    options = dict(options or {})
    suffix = _suffix(job_ref, options, suffix)
    check_run(job_ref.name, 1 if jobs is None else jobs, suffix, in_place, outdir, skip_existing)
    if job_ref.check is not None:
        job_ref.check(options, suffix)
    if report_path is not None:
        check_report_path(report_path)
    check_places(None if in_place else outdir, report_path, backup_dir if in_place else None)
    files, outcomes, todo = _files(job_ref, inputs, None if in_place else outdir, suffix,
                                   skip_existing, backup_dir)
    options[POLICY_KEY] = _policy(job_ref, inputs, files, suffix, keep_failed=keep_failed,
                                  in_place=in_place, isolate=not in_process)
    jobs = pool_size(jobs, len(todo), scheduler is None and job_ref.name == "export", options)
    stream = sys.stderr if progress is True else (progress or None)
    t0 = time.perf_counter()
    bar = Progress(len(files), stream) if stream is not None else None
    result = BatchResult(job_ref.name, [], 0.0, max(1, jobs), None, in_place)
    record = _Recorder(outcomes, todo, bar, on_result, in_place)
    if not todo:
        if bar is not None:
            bar.update(record.done, record.failed, "", force=True)
        return _write_report(result, outcomes, t0, report_path)
    ex, close, desc = _connect(jobs, scheduler)
    result.scheduler = desc
    if scheduler is not None:
        result.workers = cluster_workers(ex) or result.workers
    try:
        try:
            lost = _run_pool(ex, job_ref, todo, options, record)
        finally:
            _close(close)
        if lost:
            _rerun_lost(job_ref, lost, options, record)
    except KeyboardInterrupt:
        _written_when_interrupted(outcomes, todo, record.started)
        if report_path is not None:
            _write_report(result, outcomes, t0, report_path, files)
        raise
    return _write_report(result, outcomes, t0, report_path)
