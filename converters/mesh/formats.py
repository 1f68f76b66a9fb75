"""Mesh output formats by suffix: one registry instead of an if/elif in each caller.

A writer is ``write(doc, path, *, report=None) -> None`` for a polygon
:class:`wfbridge.Document`. ``.obj`` is :func:`wfbridge.write` (groups, objects,
materials, vt and vn kept). ``.glb`` and ``.gltf`` are glTF 2.0 through pygltflib
(:mod:`wfbridge.converters.mesh.gltf`: one mesh per object, MTL colours and opacity,
normals and UVs). Every other suffix (``.ply``, ``.stl``, ``.off``, ``.3mf`` ...) goes
to pymeshlab through :func:`wfbridge.converters.mesh.meshlab.save`.

The mesh writers live above the tessellator (meshlab imports tessellate), so this
module, which the tessellator uses, names them as ``"module:function"`` and imports
them when first used: no module imports one above it. ``register_writer`` adds or
replaces a writer (a callable or such a name).
"""

from __future__ import annotations

import functools
import importlib
import os
from collections.abc import Callable

import wfbridge
from wfbridge.atomic import atomic_path
from wfbridge.diagnostics import Code, ConversionError, Location, Report, make_error
from wfbridge.geometry import printable

Writer = Callable[..., None]

#: Writers by lower-case suffix (without the dot); ``"*"`` writes every other suffix.
WRITERS: dict[str, Writer | str] = {
    "*": "wfbridge.converters.mesh.meshlab:save",
    "glb": "wfbridge.converters.mesh.gltf:write_gltf",
    "gltf": "wfbridge.converters.mesh.gltf:write_gltf",
}


def write_failed(path: str, exc: BaseException, report: Report | None) -> ConversionError:
    """The MESH_WRITE_FAILED error for ``path`` (also added to ``report``), to raise."""
    err = make_error(Code.MESH_WRITE_FAILED, f"cannot write {printable(path)}: "
                     f"{printable(exc)}", Location(path), cls=ConversionError)
    assert isinstance(err, ConversionError) and err.diagnostic is not None
    if report is not None:
        report.add(err.diagnostic)
    return err


def write_obj(doc, path: str | os.PathLike, *, report: Report | None = None) -> None:
    """Write OBJ with :func:`wfbridge.write`, all or nothing (a temporary file beside
    ``path``, fsynced, renamed over it).

    Raises:
        ConversionError: the file cannot be written (MESH_WRITE_FAILED).
        ObjFileError: the target is a folder or its folder is missing (FILE_UNWRITABLE).
    """
    try:
        with atomic_path(path) as tmp:
            wfbridge.write(doc, tmp)
    except OSError as exc:
        if getattr(exc, "diagnostic", None) is not None:
            raise               # FILE_UNWRITABLE from atomic_path: already located
        raise write_failed(str(path), exc, report) from exc


def atomic_writer(writer: Writer) -> Writer:
    """``writer`` made all or nothing: it writes to a temporary path with the target's
    suffix, renamed over the target when it returns."""

    @functools.wraps(writer)
    def write(doc, path: str | os.PathLike, *, report: Report | None = None) -> None:
        try:
            with atomic_path(path) as tmp:
                writer(doc, tmp, report=report)
        except OSError as exc:
            if getattr(exc, "diagnostic", None) is not None:
                raise
            raise write_failed(str(path), exc, report) from exc

    return write


WRITERS["obj"] = write_obj


def register_writer(suffix: str, writer: Writer | str) -> None:
    """Write files ending in ``suffix`` (``"ply"`` or ``".ply"``; ``"*"`` for every
    other) with ``writer``: a callable (wrapped by :func:`atomic_writer`) or
    ``"module:function"`` (a writer that is atomic itself, as the built-in ones)."""
    WRITERS[suffix.lower().lstrip(".")] = writer if isinstance(writer, str) else \
        atomic_writer(writer)


def suffix_of(path: str | os.PathLike) -> str:
    """The lower-case suffix of a path, without the dot."""
    return os.path.splitext(str(path))[1].lower().lstrip(".")


def writer_for(path: str | os.PathLike) -> Writer:
    """The writer of a path's suffix (the ``"*"`` writer when none is registered)."""
    entry = WRITERS.get(suffix_of(path), WRITERS["*"])
    if isinstance(entry, str):
        module, _, name = entry.partition(":")
        entry = getattr(importlib.import_module(module), name)
    assert callable(entry)
    return entry


def write_mesh(doc, path: str | os.PathLike, *, report: Report | None = None) -> None:
    """Write a polygon document in the format its suffix names.

    Raises:
        ConversionError: the format is unknown or writing failed (MESH_WRITE_FAILED).
    """
    writer_for(path)(doc, path, report=report)
