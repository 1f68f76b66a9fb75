"""``wfbridge check FILE...``: PATH:LINE:COL diagnostics and a summary line."""

from __future__ import annotations

import argparse
import json
import sys

from wfbridge.diagnostics import Severity

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    Command,
    add_reader_options,
    print_report,
    printable,
    register,
)
from .reading import read_each


@register
class Check(Command):
    NAME = "check"
    HELP = "check files; PATH:LINE:COL diagnostics and a summary"
    DESCRIPTION = ("Read each file leniently (every problem listed; --strict stops at the "
                   "first error of a file) and print one line per diagnostic and a summary. "
                   "FILE may be a file, a folder (its .obj files, recursively), a glob or "
                   "- (standard input). A file that cannot be read counts as an error.")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("files", nargs="+", metavar="FILE",
                       help="OBJ files, folders, globs, or - for standard input")
        p.add_argument("--json", action="store_true",
                       help="machine-readable output on standard output (default: text)")
        p.add_argument("-q", "--quiet", action="store_true",
                       help="errors only, in the text and in --json (default: warnings "
                            "too)")
        add_reader_options(p)

    def run(self, ns: argparse.Namespace) -> int:
        out = sys.stdout
        results = []
        status = EXIT_OK
        totals = {"files": 0, "errors": 0, "warnings": 0, "unreadable": 0}

        def shown(d) -> bool:
            return not (ns.quiet and d.severity is Severity.WARNING)

        for path, _, rep, exc in read_each(ns):
            totals["files"] += 1
            if exc is not None or rep is None:
                totals["unreadable"] += 1
                totals["errors"] += 1
                status = EXIT_USAGE
                diag = getattr(exc, "diagnostic", None)
                if ns.json:
                    results.append({"path": path, "readable": False, "ok": False,
                                    "diagnostics": [diag.as_dict()] if diag else [],
                                    "error": str(diag or exc)})
                else:
                    sys.stderr.write(printable(diag or exc) + "\n")
                continue
            totals["errors"] += len(rep.errors)
            totals["warnings"] += len(rep.warnings)
            if rep.errors and status == EXIT_OK:
                status = EXIT_PROBLEMS
            if ns.json:
                results.append({"path": path, "readable": True, "ok": rep.ok,
                                "diagnostics": [d.as_dict() for d in rep if shown(d)]})
            else:
                print_report(rep, out, keep=shown)
        if ns.json:
            json.dump({"files": results, "summary": totals}, out, indent=2)
            out.write("\n")
        else:
            out.write(f"{totals['files']} file(s): {totals['errors']} error(s), "
                      f"{totals['warnings']} warning(s), {totals['unreadable']} unreadable\n")
        return status
