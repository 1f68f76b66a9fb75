"""A minimal ``.mtl`` reader: diffuse colours (``Kd``) of named materials.

Standard library only; no engine is imported. Enough for colouring STEP parts
and build123d / cadquery shapes: every ``newmtl`` with its ``Kd r g b`` (other
statements are ignored; ``Kd spectral`` and ``Kd xyz`` are not colours and are
skipped with the material left uncoloured).

    colours = material_colours(doc, report)     # {"red": (1.0, 0.0, 0.0), ...}
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from wfbridge.diagnostics import Code, Location, Report

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = ["Material", "material_colours", "parse_mtl", "read_mtl", "resolve_libraries"]


@dataclass(frozen=True)
class Material:
    """A material of a ``.mtl`` library.

    Attributes:
        name: the ``newmtl`` name.
        kd: diffuse colour (r, g, b) in 0..1, or None when the library gives none.
        line: the ``newmtl`` line.
    """

    name: str
    kd: tuple[float, float, float] | None
    line: int = 0


def parse_mtl(text: str) -> dict[str, Material]:
    """Materials of ``.mtl`` text (the first ``newmtl`` of a name wins, as in readers).

    ``Kd r [g b]``: one value means grey (the spec's rule). Values are kept as
    written (no clamping): a colour outside 0..1 is the caller's to judge.
    """
    out: dict[str, Material] = {}
    name: str | None = None
    line0 = 0
    kd: tuple[float, float, float] | None = None

    def flush() -> None:
        if name is not None and name not in out:
            out[name] = Material(name, kd, line0)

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


def read_mtl(path: str | os.PathLike) -> dict[str, Material]:
    """Materials of a ``.mtl`` file (UTF-8, undecodable bytes replaced).

    Raises:
        OSError: the file cannot be read.
    """
    with open(path, encoding="utf-8", errors="replace") as fh:
        return parse_mtl(fh.read())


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


def material_colours(doc: Document, report: Report | None = None
                     ) -> dict[str, tuple[float, float, float]]:
    """Diffuse colours of the materials a document uses, from its ``mtllib`` libraries.

    Libraries are searched in order (the first that defines a name wins), next
    to the OBJ file. A library that cannot be read gives a BREP_MATERIAL_LIBRARY
    warning, never a failure; so does a used material no library defines.

    Returns:
        {material name: (r, g, b)} for the materials that have a ``Kd`` colour.
    """
    from wfbridge.model import Attribute

    report = report if report is not None else Report()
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
    materials: dict[str, Material] = {}
    read_any = False

    def load(path: str) -> bool:
        try:
            lib = read_mtl(path)
        except OSError:
            return False
        for key, m in lib.items():
            materials.setdefault(key, m)
        return True

    for names, loc in libs:
        candidates = resolve_libraries(names, doc.path)
        ok = [load(p) for p in candidates[:len(names)]]
        if not any(ok) and len(candidates) > len(names) and load(candidates[-1]):
            ok = [True] * len(names)  # one file name with spaces
        read_any = read_any or any(ok)
        for n, good in zip(names, ok, strict=True):
            if not good:
                report.warning(Code.BREP_MATERIAL_LIBRARY,
                               f"material library {n!r} cannot be read (looked next to the "
                               "OBJ file); its materials stay uncoloured", loc)
    out: dict[str, tuple[float, float, float]] = {}
    for name, loc in used.items():
        m = materials.get(name)
        if m is None:
            if read_any:
                report.warning(Code.BREP_MATERIAL_LIBRARY,
                               f"material {name!r} is in no material library", loc)
            continue
        if m.kd is not None:
            out[name] = m.kd
    return out
