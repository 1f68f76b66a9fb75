"""Command line: ``wfbridge check|info|upgrade|export|tessellate|clean|batch``.

Exit codes: 0 clean, 1 problems found (errors in a file, a failed conversion),
2 unreadable input or usage error. No Python traceback reaches the user for a
bad file: every :class:`WfbridgeError` becomes a diagnostic line.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from . import __version__
from .diagnostics import (
    Code,
    ConversionError,
    Diagnostic,
    ObjFileError,
    Report,
    Severity,
    WfbridgeError,
)


def _reader_options(ns: argparse.Namespace) -> dict:
    opts: dict = {}
    if getattr(ns, "root", None):
        opts["root"] = ns.root
    if getattr(ns, "allow_outside_root", False):
        opts["allow_outside_root"] = True
    if getattr(ns, "allow_csh", False):
        opts["allow_csh"] = True
    return opts


def _add_reader_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--root", help="folder that `call` may read from (default: the file's folder)")
    p.add_argument("--allow-outside-root", action="store_true",
                   help="let `call` read files outside the root")
    p.add_argument("--allow-csh", action="store_true",
                   help="run `csh` shell commands found in the file (off by default: unsafe)")


def _print(diag: Diagnostic, stream) -> None:
    stream.write(f"{diag}\n")


def _read(path: str, ns: argparse.Namespace, strict: bool = False):
    """(doc, report) or raises ObjFileError; strict errors become a one-entry report."""
    from .reader import read, read_lenient

    if strict:
        try:
            doc = read(path, **_reader_options(ns))
            return doc, doc.report
        except ObjFileError as exc:
            d = exc.diagnostic
            if d is None or d.location.line == 0:
                raise  # the file itself cannot be read
            rep = Report()  # a failed call inside a readable file is an error of that file
            rep.add(d)
            return None, rep
        except WfbridgeError as exc:
            rep = Report()
            if exc.diagnostic is not None:
                rep.add(exc.diagnostic)
            return None, rep
    return read_lenient(path, **_reader_options(ns))


def cmd_check(ns: argparse.Namespace) -> int:
    out = sys.stdout
    results = []
    status = 0
    totals = {"files": 0, "errors": 0, "warnings": 0, "unreadable": 0}
    for path in ns.files:
        totals["files"] += 1
        try:
            doc, rep = _read(path, ns, ns.strict)
        except ObjFileError as exc:
            totals["unreadable"] += 1
            status = 2
            diag = exc.diagnostic
            if ns.json:
                results.append({"path": path, "readable": False,
                                "diagnostics": [diag.as_dict()] if diag else []})
            else:
                sys.stderr.write(f"{diag or exc}\n")
            continue
        totals["errors"] += len(rep.errors)
        totals["warnings"] += len(rep.warnings)
        if rep.errors and status == 0:
            status = 1
        if ns.json:
            results.append({"path": path, "readable": True, "ok": rep.ok,
                            "diagnostics": [d.as_dict() for d in rep]})
        else:
            for d in rep:
                if d.severity is Severity.WARNING and ns.quiet:
                    continue
                _print(d, out)
    if ns.json:
        json.dump({"files": results, "summary": totals}, out, indent=2)
        out.write("\n")
    else:
        out.write(f"{totals['files']} file(s): {totals['errors']} error(s), "
                  f"{totals['warnings']} warning(s), {totals['unreadable']} unreadable\n")
    return status


def cmd_info(ns: argparse.Namespace) -> int:
    status = 0
    for path in ns.files:
        try:
            doc, rep = _read(path, ns)
        except ObjFileError as exc:
            sys.stderr.write(f"{exc.diagnostic or exc}\n")
            status = 2
            continue
        sys.stdout.write(f"{path}\n")
        for kind, n in sorted(doc.counts().items()):
            sys.stdout.write(f"  {kind:10s} {n}\n")
        kinds: dict[str, int] = {}
        for el in doc.curves + doc.curves2d + doc.surfaces:
            a = el.attrs
            deg = "x".join(str(d) for d in a.degree) if a.degree else "?"
            key = f"{el.keyword} {'rat ' if a.rational else ''}{a.cstype or '?'} deg {deg}"
            kinds[key] = kinds.get(key, 0) + 1
        if kinds:
            sys.stdout.write("  free-form:\n")
            for key, n in sorted(kinds.items()):
                sys.stdout.write(f"    {key}: {n}\n")
        groups = sorted({g for s in doc.states for g in s.groups})
        materials = sorted({s.material for s in doc.states if s.material})
        sys.stdout.write(f"  groups: {', '.join(groups)}\n")
        if materials:
            sys.stdout.write(f"  materials: {', '.join(materials)}\n")
        sys.stdout.write(f"  diagnostics: {len(rep.errors)} error(s), "
                         f"{len(rep.warnings)} warning(s)\n")
        if rep.errors:
            status = max(status, 1)
    return status


def cmd_upgrade(ns: argparse.Namespace) -> int:
    from .upgrade import upgrade
    from .writer import dumps, write

    try:
        doc, rep = _read(ns.input, ns)
    except ObjFileError as exc:
        sys.stderr.write(f"{exc.diagnostic or exc}\n")
        return 2
    upgrade(doc, rep)
    for d in rep:
        if d.severity is not Severity.WARNING or d.code is not Code.SUPERSEDED:
            _print(d, sys.stderr)
    if ns.output:
        try:
            write(doc, ns.output, inline_calls=ns.inline_calls)
        except OSError as exc:
            sys.stderr.write(f"wfbridge upgrade: cannot write {ns.output}: "
                             f"{exc.strerror or exc}\n")
            return 2
    else:
        sys.stdout.write(dumps(doc, inline_calls=ns.inline_calls))
    return 1 if rep.errors else 0


def _converter(module: str):
    import importlib

    return importlib.import_module(f"wfbridge.converters.{module}")


def cmd_export(ns: argparse.Namespace) -> int:
    import os

    step = _converter("step")
    suffix = os.path.splitext(ns.output)[1].lower()
    problems = []
    if suffix not in step.FORMATS:
        problems.append(f"{ns.output}: unknown output format (use "
                        f"{', '.join(sorted(step.FORMATS))})")
    if ns.units not in step.UNITS:
        problems.append(f"--units {ns.units}: use one of {', '.join(step.UNITS)}")
    if problems:
        for p in problems:
            sys.stderr.write(f"wfbridge export: {p}\n")
        return 2
    try:
        doc, rep = _read(ns.input, ns)
    except ObjFileError as exc:
        sys.stderr.write(f"{exc.diagnostic or exc}\n")
        return 2
    try:
        summary = step.export(doc, ns.output, schema=ns.schema, units=ns.units,
                              sew_tolerance=ns.sew_tolerance, polygons=not ns.no_polygons,
                              report=rep)
    except ConversionError as exc:  # the writer failed: say what else was found, too
        for d in rep:
            _print(d, sys.stderr)
        if exc.diagnostic is None or exc.diagnostic not in rep.errors:
            sys.stderr.write(f"wfbridge: {exc}\n")
        return 1
    for d in rep:
        _print(d, sys.stderr)
    sys.stdout.write(f"{summary}\n")
    return 1 if rep.errors else 0


def cmd_tessellate(ns: argparse.Namespace) -> int:
    tess = _converter("tessellate")
    options: dict = {}
    for kind in ("ctech", "stech"):
        value = getattr(ns, kind)
        if value is not None:
            try:
                options[kind] = tess.parse_technique(value, kind)
            except ValueError as exc:
                sys.stderr.write(f"wfbridge tessellate: --{kind}: {exc}\n")
                return 2
    if ns.triangulate:
        options["triangulate"] = True
    try:
        doc, rep = _read(ns.input, ns)
    except ObjFileError as exc:
        sys.stderr.write(f"{exc.diagnostic or exc}\n")
        return 2
    result = tess.tessellate_file(doc, ns.output, report=rep, **options)
    for d in rep:
        _print(d, sys.stderr)
    if result is not None:
        sys.stdout.write(f"{result}\n")
    return 1 if rep.errors else 0


def cmd_clean(ns: argparse.Namespace) -> int:
    meshlab = _converter("meshlab")
    return int(meshlab.main_clean(ns) or 0)


def cmd_batch(ns: argparse.Namespace) -> int:
    batch = _converter("batch")
    return int(batch.main_batch(ns) or 0)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wfbridge", description=(
        "Read, check, upgrade and convert Wavefront OBJ 3.0 files, free-form included."))
    p.add_argument("--version", action="version", version=f"wfbridge {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    c = sub.add_parser("check", help="check files; PATH:LINE:COL diagnostics and a summary")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("--strict", action="store_true", help="stop at the first error of a file")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.add_argument("-q", "--quiet", action="store_true", help="errors only")
    _add_reader_options(c)
    c.set_defaults(func=cmd_check)

    i = sub.add_parser("info", help="counts per statement kind, free-form types and degrees")
    i.add_argument("files", nargs="+", metavar="FILE")
    _add_reader_options(i)
    i.set_defaults(func=cmd_info)

    u = sub.add_parser("upgrade", help="write canonical 3.0 with 2.11 statements upgraded")
    u.add_argument("input", metavar="IN")
    u.add_argument("-o", "--output", metavar="OUT", help="output file (default: stdout)")
    u.add_argument("--inline-calls", action="store_true",
                   help="write what `call` reads in place of the call")
    _add_reader_options(u)
    u.set_defaults(func=cmd_upgrade)

    e = sub.add_parser("export", help="exact B-rep: STEP (.step/.stp), .brep, IGES (.iges/.igs)")
    e.add_argument("input", metavar="IN")
    e.add_argument("output", metavar="OUT")
    e.add_argument("--schema", default="AP214", choices=["AP203", "AP214", "AP242"])
    e.add_argument("--units", default="mm", help="mm, m, cm, in, ft (default mm)")
    e.add_argument("--sew-tolerance", type=float, default=None)
    e.add_argument("--no-polygons", action="store_true", help="leave polygon data out")
    _add_reader_options(e)
    e.set_defaults(func=cmd_export)

    t = sub.add_parser("tessellate", help="free-form to polylines and triangles, as ctech/stech ask")
    t.add_argument("input", metavar="IN")
    t.add_argument("output", metavar="OUT", help=".obj, or any format pymeshlab writes")
    t.add_argument("--stech", default=None,
                   help="override the file's surface technique, e.g. 'cparma 2 2'")
    t.add_argument("--ctech", default=None,
                   help="override the file's curve technique, e.g. 'cparm 4'")
    t.add_argument("--triangulate", action="store_true", default=None,
                   help="triangulate polygons too")
    _add_reader_options(t)
    t.set_defaults(func=cmd_tessellate)

    for name, func in (("clean", cmd_clean), ("batch", cmd_batch)):
        s = sub.add_parser(name, help={"clean": "mesh clean-up through pymeshlab",
                                       "batch": "run a job over many files"}[name],
                           add_help=False)
        s.add_argument("rest", nargs=argparse.REMAINDER)
        s.set_defaults(func=func)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wfbridge`` command. Returns the exit code."""
    parser = build_parser()
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("clean", "batch"):
        # these parse their own options (wfbridge.converters.meshlab / .batch), --help included
        ns = argparse.Namespace(command=args[0], rest=args[1:],
                                func=cmd_clean if args[0] == "clean" else cmd_batch)
    else:
        try:
            ns = parser.parse_args(args)
        except SystemExit as exc:  # argparse: usage errors exit 2, --help/--version exit 0
            return int(exc.code or 0)
    if not getattr(ns, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return ns.func(ns)
    except SystemExit as exc:  # the sub-parsers of clean and batch
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except WfbridgeError as exc:
        sys.stderr.write(f"wfbridge: {exc}\n")
        return 2 if isinstance(exc, (ObjFileError, ImportError)) else 1
    except KeyboardInterrupt:  # pragma: no cover
        return 130
    except BrokenPipeError:  # pragma: no cover
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
