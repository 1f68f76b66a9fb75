"""The command registry of ``wfbridge``: :class:`Command`, :func:`register` and the
helpers every command shares (reader options, reading a file, printing diagnostics).

A command is a class with ``NAME``, ``HELP``, ``DESCRIPTION``, ``add_arguments`` and
``run`` (the shape of ezdxf's ``Command``); :func:`register` adds it to
:data:`REGISTRY`. A :class:`JobCommand` converts one file through a job of
:mod:`wfbridge.converters.jobs`: ``job(in_path, out_path, options)`` is what the
single-file command runs and what ``wfbridge batch`` hands to the batch runner, so
both have one set of options and one set of defaults.

Converters are imported inside ``run``/``job`` only, so that importing this package
and ``wfbridge --version`` need no engine.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar, TextIO

from wfbridge.diagnostics import Diagnostic, ObjFileError, Report, Severity

from .paths import renamed, renamed_error

if TYPE_CHECKING:  # pragma: no cover - types only
    from wfbridge.converters.batch import Job

#: Exit codes: done and clean; problems found (errors in a file, a failed
#: conversion); usage error, unreadable input or unwritable output.
EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE = 0, 1, 2

#: The exit-code rule, at the end of every command's --help.
EXIT_RULE = ("exit codes: 0 clean; 1 the file has errors or a conversion failed; "
             "2 usage error, unreadable input or unwritable output")

#: name -> command class, in the order the commands were registered.
REGISTRY: dict[str, type[Command]] = {}


class Command:
    """One ``wfbridge`` verb.

    Attributes:
        NAME: the verb.
        ALIASES: other verbs that run it (``brep`` for ``export``).
        HELP: the line in ``wfbridge --help``.
        DESCRIPTION: the text of ``wfbridge NAME --help``.
        EXTRAS: what the command needs beyond the core, in its --help.
    """

    NAME: ClassVar[str] = ""
    ALIASES: ClassVar[tuple[str, ...]] = ()
    HELP: ClassVar[str] = ""
    DESCRIPTION: ClassVar[str] = ""
    EXTRAS: ClassVar[str] = "needs: nothing beyond the core (numpy)"
    #: the command hands a file's data to an engine (OCCT, VTK, pymeshlab, manifold3d):
    #: the work runs in a supervised child process, unless ``--in-process``
    ENGINE: ClassVar[bool] = False

    @classmethod
    def add_parser(cls, subparsers) -> argparse.ArgumentParser:
        """Add this command's sub-parser to ``subparsers`` (of ``wfbridge``)."""
        p = subparsers.add_parser(cls.NAME, aliases=list(cls.ALIASES), help=cls.HELP,
                                  description=cls.DESCRIPTION or cls.HELP,
                                  epilog=f"{cls.EXTRAS}. {EXIT_RULE}.")
        cls.add_arguments(p)
        if cls.ENGINE:
            add_engine_option(p)
        p.set_defaults(command=cls.NAME)
        return p

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        """Add the positional arguments and options."""

    def run(self, ns: argparse.Namespace) -> int:
        """Run with the parsed arguments; returns the exit code."""
        raise NotImplementedError


def register(cls: type[Command]) -> type[Command]:
    """Class decorator: add a command to :data:`REGISTRY`."""
    REGISTRY[cls.NAME] = cls
    return cls


def command_for(name: str) -> type[Command] | None:
    """The command class of a verb or alias."""
    for cls in REGISTRY.values():
        if name == cls.NAME or name in cls.ALIASES:
            return cls
    return None


# --------------------------------------------------------------------------- option types


def _number(kind: Callable[[str], float], text: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number above 0 (a tolerance, a distance)."""
    value = _number(float, text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be above 0")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1 (a count)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return value


def format_name(text: str) -> str:
    """An argparse type: an output format or suffix (``ply``, ``.step``), not empty."""
    name = text.strip().lstrip(".")
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise argparse.ArgumentTypeError(f"{text!r} is not a format name such as obj, "
                                         f"ply or step")
    return name


def existing_folder(text: str) -> str:
    """An argparse type: a folder that exists (``--root``, checked before any file)."""
    if "\x00" in text or not os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not an existing folder")
    return text


def thread_warning(environ: dict | None = None) -> str | None:
    """Check ``WFBRIDGE_THREADS``: a bad value is dropped (the default applies) and the
    warning returned."""
    env = os.environ if environ is None else environ
    value = env.get("WFBRIDGE_THREADS")
    if value is None or not value.strip():
        return None
    try:
        if int(value) >= 1:
            return None
    except ValueError:
        pass
    del env["WFBRIDGE_THREADS"]
    return (f"wfbridge: warning: WFBRIDGE_THREADS={value!r} is not a whole number of at "
            f"least 1; using the default thread count")


# --------------------------------------------------------------------------- engines


def add_engine_option(p) -> None:
    """``--in-process``: run the engine work in this process (every command that hands
    a file's data to an engine; docs/cli.md, "Engines")."""
    p.add_argument("--in-process", action="store_true",
                   help="run the engine work in this process: faster to start, but a "
                        "crash in native code ends the command without a diagnostic "
                        "(default: off, a supervised child process per file)")


def in_process(ns: argparse.Namespace) -> bool:
    """Whether ``--in-process`` was given."""
    return bool(getattr(ns, "in_process", False))


# --------------------------------------------------------------------------- reading


def add_reader_options(p, strict: bool = True) -> None:
    """``--root``, ``--allow-outside-root``, ``--allow-csh`` (every command that reads
    OBJ) and, with ``strict``, ``--strict``."""
    p.add_argument("--root", metavar="DIR", type=existing_folder,
                   help="folder that `call` may read from (default: the file's folder)")
    p.add_argument("--allow-outside-root", action="store_true",
                   help="let `call` read files outside the root (default: off)")
    p.add_argument("--allow-csh", action="store_true",
                   help="run `csh` shell commands found in the file (default: off; unsafe)")
    if strict:
        p.add_argument("--strict", action="store_true",
                       help="refuse a file at its first error (default: off, read "
                            "leniently and report every problem)")


def reader_options(ns: argparse.Namespace) -> dict:
    """The reading options of the parsed arguments, as job options (set ones only)."""
    opts: dict = {}
    for key in ("root", "allow_outside_root", "allow_csh", "strict"):
        value = getattr(ns, key, None)
        if value:
            opts[key] = value
    return opts


_CONTROL = {c: f"\\x{c:02x}" for c in (*range(0x20), 0x7f) if c != 0x09}


def printable(text: object) -> str:
    """``text`` with control characters (terminal escapes from names in a file, line
    breaks inside a message) written as ``\\xNN``, so one diagnostic is one line and
    never drives the terminal."""
    return str(text).translate(_CONTROL)


def print_report(report: Report, stream: TextIO | None = None,
                 keep: Callable[[Diagnostic], bool] | None = None) -> None:
    """One ``PATH:LINE:COL: severity NAME(CODE): message`` line per diagnostic."""
    stream = stream if stream is not None else sys.stderr
    for d in report:
        if keep is None or keep(d):
            stream.write(printable(d) + "\n")


def print_unreadable(exc: BaseException) -> int:
    """Say why a file cannot be read (its diagnostic); returns EXIT_USAGE."""
    sys.stderr.write(printable(getattr(exc, "diagnostic", None) or exc) + "\n")
    return EXIT_USAGE


def usage_error(name: str, message: object) -> int:
    """``wfbridge NAME: message`` on stderr (an error's own message, without the
    ``<string>:0:0`` of a diagnostic that has no place in a file); returns EXIT_USAGE."""
    diag = getattr(message, "diagnostic", None)
    if diag is not None and diag.location.line == 0 and diag.location.path == "<string>":
        message = diag.message
    sys.stderr.write(f"wfbridge {name}: {printable(message)}\n")
    return EXIT_USAGE


def read_file(path: str, ns: argparse.Namespace, strict: bool | None = None):
    """Read ``path`` by the one read policy (:func:`wfbridge.converters.jobs.read_input`):
    (document or None, report).

    Raises:
        ObjFileError: the file itself cannot be read (the caller reports it and
            exits 2).
    """
    from wfbridge.converters.jobs import read_input

    options = reader_options(ns)
    if strict is not None:
        options["strict"] = strict
    return read_input(path, options)


def not_superseded(d: Diagnostic) -> bool:
    """Leave out the SUPERSEDED warnings an upgrade answers itself."""
    from wfbridge.diagnostics import Code

    return d.severity is not Severity.WARNING or d.code is not Code.SUPERSEDED


# --------------------------------------------------------------------------- jobs


class _NothingWritten(Exception):
    """The job wrote an empty output: it is not put in place."""


class JobCommand(Command):
    """A command that converts one file with a job of :mod:`wfbridge.converters.jobs`.

    Subclasses give ``SUFFIX`` (the batch output suffix), ``EXTENSIONS`` (the inputs
    a batch folder expands to), ``job_function``/``validator`` (the job and its
    option check), ``add_job_options``/``own_options`` (the options shared with
    ``wfbridge batch``) and ``report`` (what to print for a finished job).
    """

    SUFFIX: ClassVar[str] = ".obj"
    EXTENSIONS: ClassVar[tuple[str, ...]] = (".obj",)
    #: (temporary output, final output) of the last run_file, for what is printed
    temporary: tuple[str, str] = ("", "")

    def final_names(self, text: object) -> str:
        """``text`` with the temporary output's name written as the final one."""
        tmp, final = self.temporary
        return str(text).replace(tmp, final) if tmp else str(text)

    @classmethod
    def add_job_options(cls, p) -> None:
        """Options that go into the job's options (shared with ``wfbridge batch``)."""

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        """The job options of this command among the parsed arguments (set ones only)."""
        return {}

    @classmethod
    def job_options(cls, ns: argparse.Namespace) -> dict:
        """Reader options and this command's own options."""
        return {**reader_options(ns), **cls.own_options(ns)}

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        raise NotImplementedError

    @classmethod
    def validator(cls) -> Callable[..., None] | None:
        """``check(options, suffix, output=None)``: the job's option check."""
        return None

    @classmethod
    def batch_job(cls) -> Job:
        """The batch runner's Job for this command (the same job function)."""
        from wfbridge.converters.batch import Job

        return Job(cls.NAME, cls.job_function(), cls.SUFFIX, cls.validator(), cls.EXTENSIONS)

    #: ``--in-process`` of the last run_file
    isolated: bool = True

    def job(self, in_path: str, out_path: str | None, options: dict,
            report: Report | None = None) -> dict:
        """Convert one file: ``{"report", "details", "result"}``; an engine command runs
        it through the engine boundary (:mod:`wfbridge.converters.engine`)."""
        if not self.ENGINE:
            return self.job_function()(in_path, out_path, options, report=report)
        from wfbridge.converters.engine import run_job

        return run_job(self.job_function(), in_path, out_path, options, report,
                       what=self.NAME, in_process=not self.isolated)

    def validate(self, options: dict, suffix: str, output: str | None = None) -> None:
        """Check the options before any work (OptionError, a ValueError); messages name
        ``output`` as the user gave it."""
        check = self.validator()
        if check is not None:
            check(options, suffix, output=output)

    def run_file(self, ns: argparse.Namespace, in_path: str, out_path: str | None) -> int:
        """Validate, run the job, print: the single-file run of every job command.

        The output is refused before any work when it is the input (or cannot be
        written: a folder, a missing folder, a device), and is written through a
        temporary in its folder renamed over it only when the job succeeded."""
        from wfbridge.atomic import atomic_path

        from .paths import check_input, check_output

        options = self.job_options(ns)
        self.isolated = not in_process(ns)
        suffix = os.path.splitext(out_path or "")[1].lower()
        if out_path is not None and suffix in ("", "."):
            return usage_error(self.NAME, f"{out_path} has no suffix to name its format "
                                          f"(for example .obj, .ply, .step)")
        try:
            self.validate(options, suffix, out_path)
        except ValueError as exc:
            return usage_error(self.NAME, exc)
        try:
            check_input(in_path)
            if out_path is not None:
                check_output(out_path, [in_path], in_place_hint=False)
        except ObjFileError as exc:
            return print_unreadable(exc)
        report = Report()
        tmp = out_path
        empty = False
        try:
            if out_path is None:
                res = self.job(in_path, None, options, report)
            else:
                try:
                    with atomic_path(out_path) as tmp:
                        res = self.job(in_path, tmp, options, report)
                        if os.path.getsize(tmp) == 0:  # nothing to put in place
                            raise _NothingWritten
                except _NothingWritten:
                    empty = True
        except Exception as exc:  # noqa: BLE001 - failed() re-raises what it does not know
            return self.failed(ns, renamed_error(exc, str(tmp), str(out_path)),
                               renamed(report, str(tmp), str(out_path)))
        self.temporary = (str(tmp), str(out_path))
        status = self.report(ns, res, renamed(report, str(tmp), str(out_path)))
        if empty:
            sys.stderr.write(f"wfbridge {self.NAME}: nothing was written to {out_path}: "
                             f"the input has nothing to convert\n")
            status = max(status, EXIT_PROBLEMS)
        return status

    def failed(self, ns: argparse.Namespace, exc: Exception, report: Report) -> int:
        """The exit code for a job that raised: an unreadable input exits 2; wfbridge's
        own errors and OSError go up to :func:`wfbridge.cli.main`; anything else an
        engine or a pass raised on what a file holds is a failed conversion (exit 1),
        printed after the diagnostics found so far, without a traceback."""
        from wfbridge.diagnostics import WfbridgeError

        if isinstance(exc, ObjFileError):
            return print_unreadable(exc)
        if isinstance(exc, (WfbridgeError, OSError)):
            raise exc
        print_report(report)
        sys.stderr.write(printable(f"wfbridge {self.NAME}: the conversion failed: "
                                   f"{type(exc).__name__}: {exc}") + "\n")
        return EXIT_PROBLEMS

    def report(self, ns: argparse.Namespace, res: dict, report: Report) -> int:
        """Print the diagnostics and the result; 1 when there are errors."""
        print_report(report)
        if res.get("result") is not None:
            sys.stdout.write(printable(self.final_names(res["result"])) + "\n")
        return EXIT_PROBLEMS if report.errors else EXIT_OK
