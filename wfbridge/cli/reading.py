"""Reading the inputs of ``check`` and ``info``: files, folders, globs and ``-``."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from typing import TYPE_CHECKING

from wfbridge.diagnostics import ObjFileError, Report

if TYPE_CHECKING:  # pragma: no cover - types only
    from wfbridge.model import Document

from .command import read_file
from .paths import STDIN, STDIN_NAME, check_input, expand_files, renamed, stdin_file

__all__ = ["read_each"]


def read_each(ns: argparse.Namespace, strict: bool | None = None
              ) -> Iterator[tuple[str, Document | None, Report | None, ObjFileError | None]]:
    """(name, document, report, None) for each file the arguments name, or
    (name, None, None, error) for one that cannot be read. Standard input (``-``) is
    read once, as ``<stdin>``, with ``call`` relative to the current folder."""
    for path in expand_files(ns.files):
        try:
            if path == STDIN:
                here = argparse.Namespace(**vars(ns))
                here.root = getattr(ns, "root", None) or "."
                with stdin_file() as tmp:
                    doc, rep = read_file(tmp, here, strict=strict)
                yield STDIN_NAME, doc, renamed(rep, tmp, STDIN_NAME), None
            else:
                check_input(path)
                doc, rep = read_file(path, ns, strict=strict)
                yield path, doc, rep, None
        except ObjFileError as exc:
            yield (STDIN_NAME if path == STDIN else path), None, None, exc
