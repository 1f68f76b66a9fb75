"""``wfbridge batch JOB INPUT... -o OUTDIR``: one job over many files.

The jobs are the job commands themselves (``upgrade``, ``export``, ``tessellate``,
``clean``): the batch parser takes each one's options and hands the batch runner
(:func:`wfbridge.converters.batch.run_batch`) the command's :class:`Job`, so a
batch run and a single-file run have the same options and defaults. A job added
with :func:`wfbridge.converters.batch.register_job` runs by its name as well.
"""

from __future__ import annotations

import argparse
import os
import sys

from wfbridge.diagnostics import MissingExtraError, ObjFileError, WfbridgeError

from .command import (
    EXIT_USAGE,
    REGISTRY,
    Command,
    JobCommand,
    add_reader_options,
    format_name,
    in_process,
    positive_int,
    print_unreadable,
    printable,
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
    DESCRIPTION = (
        "Run one job over many files, folders and globs, in worker processes or on a "
        "dask cluster; one failing file never stops the others. Outputs keep the folder "
        "structure of folder and glob inputs under OUTDIR (created), never collide, and "
        "appear under their final name only when complete; a failed file leaves no "
        "output there. An OUTDIR inside an input folder, or an output that is an input, "
        "is refused. The .mtl files an OBJ output names (and their texture maps) are "
        "copied beside it, never from outside the input's root (after links) nor over "
        "an input or output of the run. --in-place keeps the first backup of a file "
        "whatever runs after it and leaves a file the upgrade does not change as it "
        "is. Every output place is checked for writing before the first file runs. "
        "Exit 1 when any file failed.")
    EXTRAS = ("needs: what the job needs (export: the cad extra; clean: the mesh extra); "
              "--scheduler needs the cluster extra (dask)")
    ENGINE = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        names = sorted(job_commands())
        p.add_argument("job", metavar="JOB", help="one of " + ", ".join(names)
                       + " (or a job added with register_job)")
        p.add_argument("inputs", nargs="+", metavar="INPUT",
                       help="files, folders (searched recursively), globs")
        p.add_argument("-o", "--outdir", default=None, metavar="OUTDIR",
                       help="output folder, created if missing (default: none; required "
                            "unless --in-place)")
        p.add_argument("-j", "--jobs", "--workers", dest="jobs", type=positive_int,
                       default=None, metavar="N",
                       help="worker processes, at least 1; 1 runs in this process "
                            "(default: the usable cores, at most one per file; one "
                            "file to export gets the cores for its faces)")
        p.add_argument("--skip-existing", action="store_true",
                       help="leave out files whose (complete) output exists, unless their "
                            "last run failed (default: off)")
        p.add_argument("--keep-failed", action="store_true",
                       help="keep the output of a failed file as OUT.failed (default: "
                            "off, nothing kept)")
        p.add_argument("--in-place", action="store_true",
                       help="upgrade only: replace each input, keeping a backup first "
                            "(default: off)")
        p.add_argument("--backup-dir", default=None, metavar="DIR",
                       help="with --in-place: keep the originals under DIR (default: "
                            "NAME.obj.bak beside each input)")
        p.add_argument("--report", default=None, metavar="FILE",
                       help="write the JSON report here, also after Ctrl-C (default: "
                            "none)")
        p.add_argument("--html", default=None, metavar="FILE",
                       help="also write a self-contained HTML page of the run: status, "
                            "time, diagnostics, before/after thumbnails, a table that "
                            "sorts and filters (default: none)")
        p.add_argument("--no-thumbnails", action="store_true",
                       help="with --html: no pictures, which is faster (default: "
                            "thumbnails where the cad extra renders them)")
        p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="dask scheduler tcp://host:port or 'local' (default: worker "
                            "processes); an address that does not answer within 5 s is "
                            "an error")
        p.add_argument("--no-progress", action="store_true",
                       help="no progress bar (default: a bar on standard error)")
        p.add_argument("--format", default=None, type=format_name, metavar="SUFFIX",
                       help="output format/suffix, e.g. ply, step (default: the job's: "
                            ".obj, export .step)")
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
            if ns.html:  # found before the first file runs, not after the last
                from wfbridge.atomic import check_writable

                check_writable(os.path.dirname(ns.html) or ".", f"the HTML report {ns.html}")
            res = run_batch(job, ns.inputs, ns.outdir, jobs=ns.jobs,
                            skip_existing=ns.skip_existing, report_path=ns.report,
                            scheduler=ns.scheduler, progress=not ns.no_progress,
                            options=options, keep_failed=ns.keep_failed,
                            in_place=ns.in_place, backup_dir=ns.backup_dir,
                            in_process=in_process(ns))
        except ObjFileError as exc:
            return print_unreadable(exc)
        except (ValueError, MissingExtraError) as exc:
            return usage_error(self.NAME, exc)
        sys.stdout.write(res.summary() + "\n")
        if ns.html:
            return max(res.exit_code, self._html(res, ns))
        return res.exit_code

    @staticmethod
    def _html(res, ns: argparse.Namespace) -> int:
        from wfbridge.converters.pictures.htmlreport import html_report

        try:
            page = html_report(res, ns.html, thumbnails=not ns.no_thumbnails,
                               in_process=in_process(ns))
        except (OSError, WfbridgeError) as exc:
            why = exc if isinstance(exc, WfbridgeError) else exc.strerror or exc
            sys.stderr.write(printable(f"wfbridge batch: the HTML report {ns.html} was not "
                                       f"written: {why}") + "\n")
            return EXIT_USAGE
        sys.stdout.write(f"{page}\n")
        return 0
