"""``wfbridge batch JOB INPUT... -o OUTDIR``: one job over many files.

The jobs are the job commands themselves (``upgrade``, ``export``, ``tessellate``,
``clean``): the batch parser takes each one's options and hands the batch runner
(:func:`wfbridge.converters.batch.run_batch`) the command's :class:`Job`, so a
batch run and a single-file run have the same options and defaults. A job added
with :func:`wfbridge.converters.batch.register_job` runs by its name as well.
"""

from __future__ import annotations

import argparse
import sys

from wfbridge.diagnostics import MissingExtraError

from .command import (
    REGISTRY,
    Command,
    JobCommand,
    add_reader_options,
    reader_options,
    register,
    usage_error,
)


def job_commands() -> dict[str, type[JobCommand]]:
    """The registered commands that convert one file (the built-in batch jobs)."""
    return {name: cls for name, cls in REGISTRY.items() if issubclass(cls, JobCommand)}


@register
class Batch(Command):
    NAME = "batch"
    HELP = "run a job over many files"
    DESCRIPTION = ("Run one job over many files, folders and globs, in worker processes "
                   "or on a dask cluster; one failing file never stops the others.")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        names = sorted(job_commands())
        p.add_argument("job", metavar="JOB", help="one of " + ", ".join(names)
                       + " (or a job added with register_job)")
        p.add_argument("inputs", nargs="+", metavar="INPUT", help="files, folders, globs")
        p.add_argument("-o", "--outdir", required=True, metavar="OUTDIR")
        p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
        p.add_argument("--skip-existing", action="store_true",
                       help="leave out files whose output exists (unless their last run "
                            "failed)")
        p.add_argument("--report", default=None, metavar="FILE", help="JSON report")
        p.add_argument("--scheduler", default=None,
                       help="dask scheduler tcp://host:port (or 'local')")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument("--format", default=None, help="output format/suffix, e.g. ply, step")
        add_reader_options(p)
        p.add_argument("--lenient", action="store_true", help=argparse.SUPPRESS)  # the default
        for name, job_cls in sorted(job_commands().items()):
            job_cls.add_job_options(p.add_argument_group(f"{name} options"))

    def run(self, ns: argparse.Namespace) -> int:
        from wfbridge.converters.batch import JOBS, run_batch

        commands = job_commands()
        if ns.job in commands:
            job = commands[ns.job].batch_job()
        elif ns.job in JOBS:
            job = JOBS[ns.job]
        else:
            return usage_error(self.NAME, f"unknown job {ns.job!r}; jobs are "
                                          f"{', '.join(sorted(set(commands) | set(JOBS)))}")
        options = reader_options(ns)
        for job_cls in commands.values():
            options.update(job_cls.own_options(ns))
        if ns.format:
            options["format"] = ns.format
        try:
            res = run_batch(job, ns.inputs, ns.outdir, jobs=ns.jobs,
                            skip_existing=ns.skip_existing, report_path=ns.report,
                            scheduler=ns.scheduler, progress=not ns.no_progress,
                            options=options)
        except (ValueError, MissingExtraError) as exc:
            return usage_error(self.NAME, exc)
        sys.stdout.write(res.summary() + "\n")
        return res.exit_code
