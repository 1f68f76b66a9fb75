"""``wfbridge export IN OUT`` (also ``wfbridge brep``): exact B-rep as STEP, IGES or .brep."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from wfbridge.diagnostics import ConversionError, ObjFileError, Report

from .command import (
    EXIT_PROBLEMS,
    JobCommand,
    add_reader_options,
    positive_float,
    positive_int,
    print_report,
    print_unreadable,
    register,
)

SCHEMAS = ("AP203", "AP214", "AP242")


def _cores() -> int:
    from wfbridge.converters.batch.executors import usable_cores

    return usable_cores()


@register
class Export(JobCommand):
    NAME = "export"
    ALIASES = ("brep",)
    HELP = "exact B-rep: STEP (.step/.stp), .brep, IGES (.iges/.igs)"
    DESCRIPTION = ("Convert to an exact B-rep and write STEP, IGES or .brep (by the "
                   "extension of OUT). OUT is written atomically and never replaces IN.")
    EXTRAS = "needs: the cad extra (pip install 'wfbridge[cad]': OCP)"
    SUFFIX = ".step"
    ENGINE = True

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN", help="the OBJ file")
        p.add_argument("output", metavar="OUT", help=".step/.stp, .iges/.igs or .brep")
        p.add_argument("-j", "--workers", type=positive_int, default=None, metavar="N",
                       help="processes building the faces, at least 1; the output is "
                            "the same for every N (default: the usable cores; files "
                            "with few surfaces use one)")
        cls.add_job_options(p)
        add_reader_options(p)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--schema", default=None, type=str.upper, choices=SCHEMAS,
                       help="STEP schema (default AP214)")
        p.add_argument("--units", default=None,
                       help="the length unit of the file's numbers: mm, m, cm, in, ft "
                            "(default mm)")
        p.add_argument("--sew-tolerance", type=positive_float, default=None, metavar="X",
                       help="sewing tolerance, a distance above 0 in the file's units "
                            "(default: from the model size)")
        p.add_argument("--no-polygons", action="store_true",
                       help="leave polygon data out (default: off, polygons exported)")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        opts: dict = {}
        for key in ("schema", "units", "sew_tolerance"):
            if getattr(ns, key, None) is not None:
                opts[key] = getattr(ns, key)
        if getattr(ns, "no_polygons", False):
            opts["polygons"] = False
        if hasattr(ns, "workers"):  # the single-file command (batch has -j/--jobs)
            opts["workers"] = ns.workers if ns.workers is not None else _cores()
        return opts

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import export

        return export

    @classmethod
    def validator(cls) -> Callable[..., None] | None:
        from wfbridge.converters.jobs import validate_export

        return validate_export

    def run(self, ns: argparse.Namespace) -> int:
        return self.run_file(ns, ns.input, ns.output)

    def failed(self, ns: argparse.Namespace, exc: Exception, report: Report) -> int:
        if isinstance(exc, ObjFileError):
            return print_unreadable(exc)
        if isinstance(exc, ConversionError):  # the writer failed: say what else was found
            print_report(report)
            if exc.diagnostic is None or exc.diagnostic not in report.errors:
                sys.stderr.write(f"wfbridge: {exc}\n")
            return EXIT_PROBLEMS
        return super().failed(ns, exc, report)
