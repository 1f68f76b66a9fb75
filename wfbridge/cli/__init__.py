"""Command line: ``wfbridge check|info|upgrade|export|tessellate|clean|render|batch``.

One module per verb, each a :class:`~wfbridge.cli.command.Command` added to the
registry with :func:`~wfbridge.cli.command.register` (ezdxf's pattern).
Converters are imported inside the commands, so ``wfbridge --version`` and
``import wfbridge.cli`` need no engine.

Exit codes: 0 clean, 1 problems found (errors in a file, a failed conversion),
2 unreadable input, unwritable output or usage error. No Python traceback reaches
the user for a bad file: every :class:`WfbridgeError` becomes a diagnostic line.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from wfbridge import __version__
from wfbridge.diagnostics import ObjFileError, WfbridgeError

from . import batch, check, clean, export, info, render, tessellate, upgrade
from .command import EXIT_USAGE, REGISTRY, Command, JobCommand, command_for, register

__all__ = ["REGISTRY", "Command", "JobCommand", "build_parser", "main", "register"]

# the verb modules register themselves on import; this is their order in --help
_VERBS = (check, info, upgrade, export, tessellate, clean, render, batch)
ORDER = ("check", "info", "upgrade", "export", "tessellate", "clean", "render", "batch")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``wfbridge``: one sub-parser per registered command."""
    p = argparse.ArgumentParser(prog="wfbridge", description=(
        "Read, check, upgrade and convert Wavefront OBJ 3.0 files, free-form included."))
    p.add_argument("--version", action="version", version=f"wfbridge {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    names = sorted(REGISTRY, key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    for name in names:
        REGISTRY[name].add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wfbridge`` command. Returns the exit code."""
    parser = build_parser()
    try:
        ns = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    except SystemExit as exc:  # argparse: usage errors exit 2, --help/--version exit 0
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    cls = command_for(ns.command) if ns.command else None
    if cls is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return cls().run(ns)
    except WfbridgeError as exc:
        sys.stderr.write(f"wfbridge: {exc}\n")
        return EXIT_USAGE if isinstance(exc, (ObjFileError, ImportError)) else 1
    except KeyboardInterrupt:  # pragma: no cover
        return 130
    except BrokenPipeError:  # pragma: no cover
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
