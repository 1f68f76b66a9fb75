"""Where a batch runs: in this process, in worker processes, or on a dask cluster.

Each is a :class:`concurrent.futures.Executor` (dask's through
``Client.get_executor()``), so the batch runner has one code path for all three.
"""

from __future__ import annotations

import os
from concurrent.futures import Executor, Future

from wfbridge.diagnostics import Code, MissingExtraError, make_error

__all__ = ["cluster_workers", "executor", "pool_size", "usable_cores"]


def usable_cores() -> int:
    """The cores this process may run on (at least 1): the default number of workers."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def pool_size(jobs: int | None, files: int, export: bool, options: dict) -> int:
    """The batch pool's size: ``jobs``, else the usable cores, at most one per file.

    When the default leaves one worker for an ``export`` (one file, ``export`` True,
    no scheduler), the cores go to that file's faces instead: ``options["workers"]``
    (unless set) for :func:`wfbridge.converters.cadexport.parallel.build`."""
    if jobs is not None:
        return jobs
    cores = usable_cores()
    jobs = max(1, min(cores, files))
    if jobs == 1 and cores > 1 and export:
        options.setdefault("workers", cores)
    return jobs


class _Inline(Executor):
    """An executor that runs each call at once in this process (jobs=1)."""

    def submit(self, fn, /, *args, **kwargs):
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except Exception as exc:  # pragma: no cover - run_one never raises
            f.set_exception(exc)
        # KeyboardInterrupt and SystemExit go up: Ctrl-C stops the run, not one file
        return f


def executor(jobs: int, scheduler):
    """(executor, closer, description) for ``jobs`` workers or a dask ``scheduler``.

    Raises:
        MissingExtraError: a scheduler without dask installed (EXTRA_MISSING).
    """
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError as exc:
            raise make_error(
                Code.EXTRA_MISSING,
                "a dask scheduler needs the cluster extra: pip install 'wfbridge[cluster]'",
                cls=MissingExtraError) from exc
        own = False
        if isinstance(scheduler, Client):
            client = scheduler
        elif scheduler == "local":
            client = Client(processes=False, n_workers=1, threads_per_worker=max(1, jobs),
                            dashboard_address=None)
            own = True
        else:
            client = Client(str(scheduler))
            own = True
        ex = client.get_executor()
        desc = getattr(client, "scheduler", None)
        desc = getattr(desc, "address", None) or str(scheduler)

        def close():
            if own:
                client.close()

        return ex, close, str(desc)
    if jobs <= 1:
        return _Inline(), lambda: None, None
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ex = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"))
    return ex, lambda: ex.shutdown(wait=True, cancel_futures=True), None


def cluster_workers(ex: Executor) -> int | None:
    """How many workers a dask executor's cluster has (None when unknown)."""
    client = getattr(ex, "_client", None)
    try:
        return len(client.scheduler_info()["workers"])  # type: ignore[union-attr]
    except Exception:  # noqa: BLE001 - informative only
        return None
