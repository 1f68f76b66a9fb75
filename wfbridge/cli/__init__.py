"""Command line: ``wfbridge check|info|upgrade|export|import|tessellate|clean|render|batch``.

One module per verb, each a :class:`~wfbridge.cli.command.Command` added to the
registry with :func:`~wfbridge.cli.command.register` (ezdxf's pattern).
Converters are imported inside the commands, so ``wfbridge --version`` and
``import wfbridge.cli`` need no engine.

Exit codes (one rule for every command, :data:`~wfbridge.cli.command.EXIT_RULE`):
0 clean, 1 the file has errors or a conversion failed, 2 usage error, unreadable
input or unwritable output. No Python traceback reaches the user for anything typed
or held by a file: every :class:`WfbridgeError` becomes a diagnostic line, an
``OSError`` a message naming the file.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from wfbridge import __version__
from wfbridge.diagnostics import Code, ObjFileError, WfbridgeError

from . import batch, cadimport, check, clean, export, info, render, tessellate, upgrade
from .command import (
    EXIT_RULE,
    EXIT_USAGE,
    REGISTRY,
    Command,
    JobCommand,
    command_for,
    printable,
    register,
    thread_warning,
)
from .paths import nul_in_paths

__all__ = ["REGISTRY", "Command", "JobCommand", "build_parser", "main", "register"]

# the verb modules register themselves on import; this is their order in --help
_VERBS = (check, info, upgrade, export, cadimport, tessellate, clean, render, batch)
ORDER = ("check", "info", "upgrade", "export", "import", "tessellate", "clean", "render",
         "batch")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``wfbridge``: one sub-parser per registered command."""
    p = argparse.ArgumentParser(prog="wfbridge", description=(
        "Read, check, upgrade and convert Wavefront OBJ 3.0 files, free-form included."),
        epilog=EXIT_RULE + "; `wfbridge COMMAND --help` for each command")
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
    bad = nul_in_paths(vars(ns).values())
    if bad is not None:
        sys.stderr.write(f"wfbridge {ns.command}: {bad!r} holds a NUL byte, which no "
                         f"file name can hold\n")
        return EXIT_USAGE
    warning = thread_warning()
    if warning:
        sys.stderr.write(warning + "\n")
    try:
        with warnings.catch_warnings():
            # numpy's overflow/invalid-value notes on garbage numbers: what they mean
            # reaches the user as diagnostics, not as RuntimeWarning lines
            warnings.simplefilter("ignore", RuntimeWarning)
            return cls().run(ns)
    except WfbridgeError as exc:
        sys.stderr.write(f"wfbridge: {printable(getattr(exc, 'diagnostic', None) or exc)}\n")
        usage = isinstance(exc, (ObjFileError, ImportError)) or exc.code is Code.OPTION_INVALID
        return EXIT_USAGE if usage else 1
    except BrokenPipeError:  # pragma: no cover - e.g. `wfbridge info x | head`
        return 0
    except OSError as exc:  # a file the command could not open or write
        name = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(printable(f"wfbridge {ns.command}: {name}{exc.strerror or exc}")
                         + "\n")
        return EXIT_USAGE
    except KeyboardInterrupt:  # pragma: no cover
        sys.stderr.write("wfbridge: interrupted\n")
        return 130
    except Exception as exc:  # a bug: one line, not a traceback (WFBRIDGE_DEBUG=1 shows it)
        if os.environ.get("WFBRIDGE_DEBUG"):
            raise
        sys.stderr.write(printable(f"wfbridge {ns.command}: internal error "
                                   f"({type(exc).__name__}: {exc}); please report it "
                                   f"(WFBRIDGE_DEBUG=1 shows the traceback)") + "\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
