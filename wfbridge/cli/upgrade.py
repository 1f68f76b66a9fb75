"""``wfbridge upgrade IN... [-o OUT | -o DIR | --in-place]``: canonical 3.0 with the 2.11
statements upgraded."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable

from wfbridge.diagnostics import ObjFileError, Report

from .command import (
    EXIT_OK,
    EXIT_PROBLEMS,
    EXIT_USAGE,
    JobCommand,
    add_reader_options,
    not_superseded,
    print_report,
    print_unreadable,
    register,
    usage_error,
)
from .paths import check_input, check_output, expand_files


@register
class Upgrade(JobCommand):
    NAME = "upgrade"
    HELP = "write canonical 3.0 with 2.11 statements upgraded"
    DESCRIPTION = (
        "Write canonical 3.0 with the 2.11 statements upgraded. One IN without -o goes "
        "to standard output; -o OUT names the output file; several inputs (files, "
        "folders, globs) need -o DIR (an existing folder: DIR/NAME.obj each) or "
        "--in-place (each input replaced, its original kept as NAME.obj.bak or under "
        "--backup-dir, an existing backup never overwritten: the next is .bak.1, ...; "
        "a file with errors, or one the upgrade does not change, is left as it is). "
        "An output that is an "
        "input is refused. Outputs are written atomically: the old file or the "
        "complete new one. The file is read leniently; --strict refuses a file with "
        "errors.")

    @classmethod
    def add_arguments(cls, p: argparse.ArgumentParser) -> None:
        p.add_argument("inputs", nargs="+", metavar="IN",
                       help="OBJ files, folders (their .obj files, recursively) or globs")
        p.add_argument("-o", "--output", metavar="OUT",
                       help="output file, or an existing folder for several inputs "
                            "(default: standard output)")
        p.add_argument("--in-place", action="store_true",
                       help="replace each input, keeping a backup first (default: off)")
        p.add_argument("--backup-dir", metavar="DIR", default=None,
                       help="with --in-place: keep the originals in this folder "
                            "(default: NAME.obj.bak beside each input)")
        cls.add_job_options(p)
        add_reader_options(p)

    @classmethod
    def add_job_options(cls, p) -> None:
        p.add_argument("--inline-calls", action="store_true",
                       help="write what `call` reads in place of the call (default: off, "
                            "the call is kept)")

    @classmethod
    def own_options(cls, ns: argparse.Namespace) -> dict:
        return {"inline_calls": True} if getattr(ns, "inline_calls", False) else {}

    @classmethod
    def job_function(cls) -> Callable[..., dict]:
        from wfbridge.converters.jobs import upgrade

        return upgrade

    def run(self, ns: argparse.Namespace) -> int:
        files = expand_files(ns.inputs)
        to_dir = ns.output is not None and os.path.isdir(ns.output)
        if ns.in_place and ns.output is not None:
            return usage_error(self.NAME, "--in-place replaces the inputs: give no -o")
        if ns.backup_dir is not None and not ns.in_place:
            return usage_error(self.NAME, "--backup-dir is for --in-place")
        if ns.backup_dir is not None and not os.path.isdir(ns.backup_dir):
            return usage_error(self.NAME, f"the backup folder {ns.backup_dir} does not exist")
        if ns.backup_dir is not None:
            from wfbridge.atomic import check_writable, refuse_overwrite_of_input

            try:  # backups inside an input folder would be upgraded by the next run
                refuse_overwrite_of_input(ns.backup_dir, [i for i in ns.inputs
                                                          if os.path.isdir(i)])
                check_writable(ns.backup_dir, f"the backup folder {ns.backup_dir}")
            except ObjFileError as exc:
                return print_unreadable(exc)
        if len(files) > 1 and not (ns.in_place or to_dir):
            return usage_error(self.NAME, f"{len(files)} inputs need -o DIR (an existing "
                                          f"folder) or --in-place")
        targets = self._targets(ns, files, to_dir)
        if isinstance(targets, int):
            return targets
        status = EXIT_OK
        self.tally = {"changed": 0, "unchanged": 0, "failed": 0}
        for path, out in targets:
            one = self._one(ns, path, out)
            status = max(status, one)
            if ns.in_place and one != EXIT_OK:
                self.tally["failed"] += 1
        if ns.in_place:
            t = self.tally
            sys.stderr.write(f"upgrade: {len(targets)} file(s): {t['changed']} changed, "
                             f"{t['unchanged']} left as they were, {t['failed']} failed\n")
        return status

    def _targets(self, ns: argparse.Namespace, files: list[str], to_dir: bool
                 ) -> list[tuple[str, str | None]] | int:
        """(input, output) pairs, every output checked before any file is read."""
        if ns.in_place:
            if ns.backup_dir is not None:
                names = [os.path.normcase(os.path.basename(f)) for f in files]
                if len(set(names)) < len(names):
                    return usage_error(self.NAME, "two inputs have the same name and would "
                                                  "share one backup in --backup-dir")
            return [(f, f) for f in files]
        if not to_dir:
            outs: list[str | None] = [ns.output]
        else:
            outs = [os.path.join(ns.output, os.path.basename(f)) for f in files]
            names = [os.path.normcase(str(o)) for o in outs]
            if len(set(names)) < len(names):
                return usage_error(self.NAME, "two inputs have the same name and would be "
                                              "written to one file of -o; upgrade them "
                                              "one folder at a time (or use batch, which "
                                              "keeps the folder structure)")
        for out in outs:
            if out is not None:
                try:
                    check_output(out, files)
                except ObjFileError as exc:
                    return print_unreadable(exc)
        return list(zip(files, outs, strict=True))

    def _one(self, ns: argparse.Namespace, path: str, out: str | None) -> int:
        """Upgrade one file to ``out`` (None: standard output)."""
        from wfbridge.writer import dump_bytes

        report = Report()
        try:
            check_input(path)
            res = self.job(path, None, self.job_options(ns), report)
        except ObjFileError as exc:
            return print_unreadable(exc)
        print_report(report, keep=not_superseded)
        doc = res.get("result")
        status = EXIT_PROBLEMS if report.errors else EXIT_OK
        if doc is None:
            return status
        # the bytes the writer writes: lines read as Latin-1 go back as their bytes
        data = dump_bytes(doc, inline_calls=ns.inline_calls)
        if not data.strip():  # an empty input: no empty output (docs/cli.md, upgrade)
            where = "standard output" if out is None else out
            sys.stderr.write(f"wfbridge upgrade: nothing was written to {where}: {path} "
                             f"has no statement to upgrade\n")
            return max(status, EXIT_PROBLEMS)
        if out is None:
            sys.stdout.flush()
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
            return status
        if ns.in_place and report.errors:
            sys.stderr.write(f"wfbridge upgrade: {path} has errors; left as it is\n")
            return status
        try:
            if ns.in_place:
                changed = self._replace(path, data, ns.backup_dir)
                self.tally["changed" if changed else "unchanged"] += 1
            else:
                _write_bytes(out, data)
        except OSError as exc:  # ObjFileError included: the output cannot be written
            msg = getattr(exc, "diagnostic", None) or f"cannot write {out}: " \
                                                       f"{exc.strerror or exc}"
            sys.stderr.write(f"wfbridge upgrade: {msg}\n")
            return EXIT_USAGE
        return status

    @staticmethod
    def _replace(path: str, data: bytes, backup_dir: str | None) -> bool:
        """Put ``data`` in place of ``path``, the original kept as a backup first (an
        existing backup is kept: the new one is ``BACKUP.1``, ...). A file whose bytes
        are ``data`` already is left untouched, without a backup. Returns whether the
        file changed."""
        from wfbridge.atomic import replace_with_backup, temp_for

        with open(path, "rb") as fh:
            if fh.read() == data:
                sys.stderr.write(f"{path}: nothing to upgrade; left as it was\n")
                return False
        backup = (os.path.join(backup_dir, os.path.basename(path)) if backup_dir
                  else path + ".bak")
        fd, tmp = temp_for(path, "new-")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            kept = replace_with_backup(path, tmp, backup)
        finally:
            if os.path.lexists(tmp):
                os.remove(tmp)
        sys.stderr.write(f"{path}: upgraded in place; the original is {kept}\n")
        return True


def _write_bytes(out: str, data: bytes) -> None:
    """Write ``data`` to ``out`` atomically."""
    from wfbridge.atomic import atomic_open

    with atomic_open(out, "wb") as fh:
        fh.write(data)
