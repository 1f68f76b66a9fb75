"""``wfbridge check FILE...``: PATH:LINE:COL diagnostics and a summary line."""

from __future__ import annotations

import argparse
import json
import sys

from wfbridge.diagnostics import ObjFileError, Severity

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    Command,
    add_reader_options,
    print_report,
    read_file,
    register,
)


@register
class Check(Command):
    NAME = "check"
    HELP = "check files; PATH:LINE:COL diagnostics and a summary"
    DESCRIPTION = ("Read each file leniently (every problem listed; --strict stops at the "
                   "first error of a file) and print one line per diagnostic and a summary.")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("files", nargs="+", metavar="FILE")
        p.add_argument("--json", action="store_true", help="machine-readable output")
        p.add_argument("-q", "--quiet", action="store_true", help="errors only")
        add_reader_options(p)

    def run(self, ns: argparse.Namespace) -> int:
        out = sys.stdout
        results = []
        status = EXIT_OK
        totals = {"files": 0, "errors": 0, "warnings": 0, "unreadable": 0}
        for path in ns.files:
            totals["files"] += 1
            try:
                _, rep = read_file(path, ns)
            except ObjFileError as exc:
                totals["unreadable"] += 1
                status = EXIT_USAGE
                diag = exc.diagnostic
                if ns.json:
                    results.append({"path": path, "readable": False,
                                    "diagnostics": [diag.as_dict()] if diag else []})
                else:
                    sys.stderr.write(f"{diag or exc}\n")
                continue
            totals["errors"] += len(rep.errors)
            totals["warnings"] += len(rep.warnings)
            if rep.errors and status == EXIT_OK:
                status = EXIT_PROBLEMS
            if ns.json:
                results.append({"path": path, "readable": True, "ok": rep.ok,
                                "diagnostics": [d.as_dict() for d in rep]})
            else:
                print_report(rep, out, keep=lambda d: not (
                    ns.quiet and d.severity is Severity.WARNING))
        if ns.json:
            json.dump({"files": results, "summary": totals}, out, indent=2)
            out.write("\n")
        else:
            out.write(f"{totals['files']} file(s): {totals['errors']} error(s), "
                      f"{totals['warnings']} warning(s), {totals['unreadable']} unreadable\n")
        return status
