"""``wfbridge upgrade IN [-o OUT]``: canonical 3.0 with the 2.11 statements upgraded."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from wfbridge.diagnostics import ObjFileError, Report

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    JobCommand,
    add_reader_options,
    not_superseded,
    print_report,
    print_unreadable,
    register,
    usage_error,
)


@register
class Upgrade(JobCommand):
    NAME = "upgrade"
    HELP = "write canonical 3.0 with 2.11 statements upgraded"
    DESCRIPTION = ("Write canonical 3.0 with the 2.11 statements upgraded (to standard "
                   "output without -o). The file is read leniently; --strict refuses a "
                   "file with errors.")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("input", metavar="IN")
        p.add_argument("-o", "--output", metavar="OUT", help="output file (default: stdout)")
        cls.add_job_options(p)
        add_reader_options(p)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--inline-calls", action="store_true",
                       help="write what `call` reads in place of the call")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        return {"inline_calls": True} if getattr(ns, "inline_calls", False) else {}

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import upgrade

        return upgrade

    def run(self, ns: argparse.Namespace) -> int:
        return self.run_file(ns, ns.input, ns.output)

    def failed(self, ns: argparse.Namespace, exc: Exception, report: Report) -> int:
        if isinstance(exc, ObjFileError):
            return print_unreadable(exc)
        if isinstance(exc, OSError):  # the output cannot be written
            print_report(report, keep=not_superseded)
            return usage_error(self.NAME, f"cannot write {ns.output}: "
                                          f"{exc.strerror or exc}")
        raise exc

    def report(self, ns: argparse.Namespace, res: dict, report: Report) -> int:
        from wfbridge.writer import dumps

        print_report(report, keep=not_superseded)
        doc = res.get("result")
        if ns.output is None and doc is not None:
            sys.stdout.write(dumps(doc, inline_calls=ns.inline_calls))
        return EXIT_PROBLEMS if report.errors else EXIT_OK
