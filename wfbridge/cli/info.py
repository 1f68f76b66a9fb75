"""``wfbridge info FILE...``: counts, free-form types and degrees, groups, materials."""

from __future__ import annotations

import argparse
import sys

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    Command,
    add_reader_options,
    print_unreadable,
    printable,
    register,
)
from .reading import read_each


def _freeform_kinds(doc) -> dict[str, int]:
    kinds: dict[str, int] = {}
    for el in doc.curves + doc.curves2d + doc.surfaces:
        a = el.attrs
        deg = "x".join(str(d) for d in a.degree) if a.degree else "?"
        key = f"{el.keyword} {'rat ' if a.rational else ''}{a.cstype or '?'} deg {deg}"
        kinds[key] = kinds.get(key, 0) + 1
    return kinds


@register
class Info(Command):
    NAME = "info"
    HELP = "counts per statement kind, free-form types and degrees"
    DESCRIPTION = ("Counts per statement kind, the free-form types and degrees, the groups "
                   "and materials, and the number of diagnostics of each file. FILE may "
                   "be a file, a folder (its .obj files, recursively), a glob or - "
                   "(standard input).")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("files", nargs="+", metavar="FILE",
                       help="OBJ files, folders, globs, or - for standard input")
        add_reader_options(p, strict=False)

    def run(self, ns: argparse.Namespace) -> int:
        status = EXIT_OK
        out = sys.stdout
        for path, doc, rep, exc in read_each(ns, strict=False):
            if doc is None or rep is None:
                status = print_unreadable(exc or ValueError(f"{path}: nothing read"))
                continue
            out.write(printable(path) + "\n")
            for kind, n in sorted(doc.counts().items()):
                out.write(f"  {kind:10s} {n}\n")
            kinds = _freeform_kinds(doc)
            if kinds:
                out.write("  free-form:\n")
                for key, n in sorted(kinds.items()):
                    out.write(f"    {key}: {n}\n")
            groups = sorted({g for s in doc.states for g in s.groups})
            materials = sorted({s.material for s in doc.states if s.material})
            out.write(printable(f"  groups: {', '.join(groups)}") + "\n")
            if materials:
                out.write(printable(f"  materials: {', '.join(materials)}") + "\n")
            out.write(f"  diagnostics: {len(rep.errors)} error(s), "
                      f"{len(rep.warnings)} warning(s)\n")
            if rep.errors:
                status = max(status, EXIT_PROBLEMS)
        return status
