"""A minimal ``.mtl`` reader: diffuse colours (``Kd``) and opacity (``d``, ``Tr``) of
named materials.

Standard library only; no engine is imported. Enough for colouring STEP parts,
build123d / cadquery shapes and glTF materials: every ``newmtl`` with its ``Kd r g b``
and ``d`` (other statements are ignored; ``Kd spectral`` and ``Kd xyz`` are not colours
and are skipped with the material left uncoloured).

    colours = material_colours(doc, report)     # {"red": (1.0, 0.0, 0.0), ...}
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

from wfbridge.diagnostics import Code, Location, ObjFileError, Report, make_error
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.model import Attribute

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = ["Material", "material_colours", "parse_mtl", "read_mtl", "resolve_libraries",
           "used_materials"]


@dataclass(frozen=True)
class Material:
    """A material of a ``.mtl`` library.

    Attributes:
        name: the ``newmtl`` name.
        kd: diffuse colour (r, g, b) in 0..1, or None when the library gives none.
        line: the ``newmtl`` line.
        opacity: ``d`` (dissolve; ``Tr`` is 1 - d), 1.0 when the library gives none.
    """

    name: str
    kd: tuple[float, float, float] | None
    line: int = 0
    opacity: float = 1.0


def parse_mtl(text: str) -> dict[str, Material]:
    """Materials of ``.mtl`` text (the first ``newmtl`` of a name wins, as in readers).

    ``Kd r [g b]``: one value means grey (the spec's rule). Values are kept as
    written (no clamping): a colour outside 0..1 is the caller's to judge.
    """
    out: dict[str, Material] = {}
    name: str | None = None
    line0 = 0
    kd: tuple[float, float, float] | None = None

    opacity = 1.0

    def flush() -> None:
        if name is not None and name not in out:
            out[name] = Material(name, kd, line0, opacity)

    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        key = parts[0]
        if key == "newmtl":
            flush()
            name = " ".join(parts[1:]) or ""
            line0 = n
            kd = None
            opacity = 1.0
        elif key in ("d", "Tr") and name is not None and len(parts) >= 2:
            try:
                value = float(parts[-1])  # "d -halo 0.5": the factor is the last word
            except ValueError:
                continue
            if 0.0 <= value <= 1.0:
                opacity = value if key == "d" else 1.0 - value
        elif key == "Kd" and name is not None and len(parts) >= 2:
            if parts[1] in ("spectral", "xyz"):
                continue
            try:
                vals = [float(x) for x in parts[1:4]]
            except ValueError:
                continue
            if len(vals) == 1:
                vals = vals * 3
            elif len(vals) == 2:
                continue
            kd = (vals[0], vals[1], vals[2])
    flush()
    return out


#: largest ``.mtl`` file read (bytes; ``Limits.max_mtl_bytes``); a larger one is refused,
#: never read whole.
MAX_MTL_BYTES = DEFAULT_LIMITS.max_mtl_bytes


def _refused(path: str | os.PathLike[str], why: str) -> ObjFileError:
    return cast(ObjFileError, make_error(Code.BREP_MATERIAL_LIBRARY,
                                         f"{os.fspath(path)!r} {why}",
                                         Location(os.fspath(path)), cls=ObjFileError))


def read_mtl(path: str | os.PathLike[str], max_bytes: int = MAX_MTL_BYTES
             ) -> dict[str, Material]:
    """Materials of a ``.mtl`` file (UTF-8, undecodable bytes replaced).

    Only a regular file of at most ``max_bytes`` is read: a device, FIFO or
    directory (``mtllib /dev/zero``) or an oversized file is refused before any
    read, and the read itself is bounded (a file growing meanwhile).

    Raises:
        OSError: the file cannot be read; ObjFileError (an OSError, code
            BREP_MATERIAL_LIBRARY) when it is not a regular file or is too large.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(path, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise _refused(path, "is not a regular file")
        if st.st_size > max_bytes:
            raise _refused(path, f"is larger than {max_bytes} bytes")
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            data = fh.read(max_bytes + 1)
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > max_bytes:
        raise _refused(path, f"is larger than {max_bytes} bytes")
    return parse_mtl(data.decode("utf-8", errors="replace"))


def resolve_libraries(names: tuple[str, ...], base: str | None) -> list[str]:
    """Candidate paths of ``mtllib`` names, next to the OBJ file.

    A name with spaces is split by the reader into several tokens, so when the
    single tokens do not exist the whole joined name is tried too.
    """
    root = os.path.dirname(os.path.abspath(base)) if base else os.getcwd()
    out: list[str] = []
    for n in names:
        p = n if os.path.isabs(n) else os.path.join(root, n)
        out.append(p)
    if len(names) > 1:
        joined = " ".join(names)
        out.append(joined if os.path.isabs(joined) else os.path.join(root, joined))
    return out


def _libraries_and_uses(doc: Document
                        ) -> tuple[list[tuple[tuple[str, ...], Location]], dict[str, Location]]:
    """The ``mtllib`` statements (names, where) and the materials used (first use)."""
    libs: list[tuple[tuple[str, ...], Location]] = []
    used: dict[str, Location] = {}
    for item in doc.iter_items():
        if isinstance(item, Attribute):
            if item.keyword == "mtllib" and item.values:
                libs.append((tuple(str(v) for v in item.values), item.location))
            elif item.keyword == "usemtl" and item.values:
                used.setdefault(str(item.values[0]), item.location)
    for st in doc.states:
        if st.material:
            used.setdefault(st.material, Location(doc.path or "<string>"))
    return libs, used


class _Libraries:
    """The materials of the libraries read so far; only regular files of bounded size
    inside ``top`` (unless ``allow_outside_root``) are read."""

    def __init__(self, top: str, allow_outside_root: bool, max_bytes: int):
        self.top = top
        self.allow_outside_root = allow_outside_root
        self.max_bytes = max_bytes
        self.materials: dict[str, Material] = {}
        self.read_any = False

    def load(self, path: str) -> bool:
        """Read one library (the first definition of a name wins); False when refused
        or unreadable."""
        real = os.path.realpath(path)
        if not self.allow_outside_root and os.path.commonpath([self.top, real]) != self.top:
            return False
        try:
            lib = read_mtl(real, self.max_bytes)
        except OSError:
            return False
        for key, m in lib.items():
            self.materials.setdefault(key, m)
        return True

    def load_statement(self, names: tuple[str, ...], base: str | None) -> list[bool]:
        """Read the libraries of one ``mtllib``: which of its names could be read."""
        candidates = resolve_libraries(names, base)
        ok = [self.load(p) for p in candidates[:len(names)]]
        if not any(ok) and len(candidates) > len(names) and self.load(candidates[-1]):
            ok = [True] * len(names)  # one file name with spaces
        self.read_any = self.read_any or any(ok)
        return ok


def used_materials(doc: Document, report: Report | None = None, *,
                   root: str | os.PathLike[str] | None = None,
                   allow_outside_root: bool = False, limits: Limits = DEFAULT_LIMITS
                   ) -> dict[str, Material]:
    """The materials a document uses, from its ``mtllib`` libraries.

    Libraries are searched in order (the first that defines a name wins), next
    to the OBJ file. As for ``call``, only files inside ``root`` (default: the
    OBJ file's folder) are read unless ``allow_outside_root``; only regular
    files of at most ``limits.max_mtl_bytes`` are read. A library that cannot be read
    gives a BREP_MATERIAL_LIBRARY warning, never a failure; so does a used material no
    library defines.

    Returns:
        {material name: Material} for the used materials some library defines.
    """
    report = report if report is not None else Report()
    libs, used = _libraries_and_uses(doc)
    base = os.path.dirname(os.path.abspath(doc.path)) if doc.path else os.getcwd()
    top = os.path.realpath(root if root is not None else base)
    libraries = _Libraries(top, allow_outside_root, limits.max_mtl_bytes)
    # messages name the root as the user gave it, never the resolved absolute folder
    inside = os.fspath(root) if root is not None else "the OBJ file's folder"
    for names, loc in libs:
        ok = libraries.load_statement(names, doc.path)
        for n, good in zip(names, ok, strict=True):
            if not good:
                report.warning(Code.BREP_MATERIAL_LIBRARY,
                               f"material library {n!r} cannot be read (looked next to the "
                               "OBJ file; only regular files of bounded size inside "
                               f"{inside} are read); its materials stay uncoloured", loc)
    out: dict[str, Material] = {}
    for name, loc in used.items():
        m = libraries.materials.get(name)
        if m is None:
            if libraries.read_any:
                report.warning(Code.BREP_MATERIAL_LIBRARY,
                               f"material {name!r} is in no material library", loc)
            continue
        out[name] = m
    return out


def material_colours(doc: Document, report: Report | None = None, *,
                     root: str | os.PathLike[str] | None = None,
                     allow_outside_root: bool = False, limits: Limits = DEFAULT_LIMITS
                     ) -> dict[str, tuple[float, float, float]]:
    """Diffuse colours of the materials a document uses (:func:`used_materials`).

    Returns:
        {material name: (r, g, b)} for the materials that have a ``Kd`` colour.
    """
    found = used_materials(doc, report, root=root, allow_outside_root=allow_outside_root,
                           limits=limits)
    return {name: m.kd for name, m in found.items() if m.kd is not None}
