"""What a file is, by its content: the formats that are not OBJ but end up where OBJ is
read (a STEP file named in ``wfbridge check``, an STL file given to ``upgrade``).

:func:`recognise` looks at the leading bytes (and the size, for binary STL) and names
the format with the command that reads it, so that the reader refuses such a file with
one error, FILE_NOT_OBJ, instead of a hundred warnings about unknown statements
(docs/format.md, "Files that are not OBJ"). Only signatures that no OBJ file can start
with are used: an OBJ statement begins with a keyword such as ``v``, ``f`` or ``#``.
Standard library only.
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass

__all__ = ["Recognised", "recognise", "trailing_nuls"]

#: the leading bytes looked at (every signature below lies within them)
HEAD_BYTES = 4096

_CAD = "read it with `wfbridge import {name} {stem}.obj`"
#: the suffix ``wfbridge import`` needs, per CAD kind, and the suffixes it takes
_CAD_SUFFIX = {"a STEP file": ".step", "an IGES file": ".iges", "an OCCT BRep file": ".brep"}
_CAD_TAKES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
_MESH = ("wfbridge reads no {kind} files; convert it to OBJ with a mesh tool "
         "(pymeshlab, trimesh, Blender) first")
#: the meshes ``wfbridge clean`` reads (through pymeshlab, by the suffix): its suffix
_CLEANABLE = {"STL": ".stl", "PLY": ".ply", "3MF": ".3mf"}
_CLEAN = ("`wfbridge clean {name} {stem}.obj` reads it (through pymeshlab) and writes "
          "OBJ, cleaned up")
# an IGES record: 72 columns of data, the section letter in column 73, a sequence number
_IGES = re.compile(rb"[^\r\n]{72}[SGDPTC][ 0-9]{7}\r?\n")
_DXF = re.compile(rb"\s*0\r?\n(SECTION|EOF)\r?\n")


@dataclass(frozen=True)
class Recognised:
    """A file that is not OBJ: its ``kind`` ("a STEP file") and what to do instead."""

    kind: str
    hint: str
    #: a CAD file (STEP, IGES, BRep) that ``wfbridge import`` reads
    cad: bool = False

    def message(self, display: str) -> str:
        """``part.step is a STEP file, not OBJ: read it with `wfbridge import ...```."""
        return f"{display} is {self.kind}, not OBJ: {self.hint}"


def _binary_stl(head: bytes, size: int) -> bool:
    """An 80-byte header, a triangle count, and 50 bytes per triangle: exactly."""
    if size < 84 or len(head) < 84:
        return False
    (count,) = struct.unpack_from("<I", head, 80)
    return size == 84 + 50 * count


def _kind(head: bytes, size: int) -> tuple[str, str] | None:
    """(kind, hint template) of the leading bytes, or None."""
    text = head.lstrip(b"\xef\xbb\xbf").lstrip()
    if text.startswith(b"ISO-10303-21;"):
        return "a STEP file", _CAD
    if text.startswith(b"DBRep_DrawableShape") or b"CASCADE Topology V" in head[:256]:
        return "an OCCT BRep file", _CAD
    if _IGES.match(head):
        return "an IGES file", _CAD
    if _binary_stl(head, size):
        return "a binary STL file", _MESH.format(kind="STL")
    if text.startswith(b"solid") and b"facet normal" in text:
        return "an ASCII STL file", _MESH.format(kind="STL")
    if head.startswith((b"ply\n", b"ply\r\n")):
        return "a PLY file", _MESH.format(kind="PLY")
    if head.startswith(b"glTF"):
        return "a binary glTF (GLB) file", _MESH.format(kind="glTF")
    if text.startswith(b"{") and b'"asset"' in text:
        return "a glTF file (JSON)", _MESH.format(kind="glTF")
    if head.startswith(b"PK\x03\x04"):
        if b"3D/3dmodel.model" in head or b"3D/" in head[:64]:
            return "a 3MF file (a ZIP archive)", _MESH.format(kind="3MF")
        return "a ZIP archive", "unpack it and read the OBJ file inside"
    if head.startswith(b"\x1f\x8b"):
        return "a gzip-compressed file", "unpack it (gunzip) and read the file inside"
    if head.startswith(b"Kaydara FBX Binary"):
        return "an FBX file", _MESH.format(kind="FBX")
    if _DXF.match(head):
        return "a DXF file", "wfbridge reads no DXF files; convert it with a CAD tool first"
    return None


def recognise(data, display: str = "") -> Recognised | None:
    """The format of a file that is not OBJ, by its content; None for anything else
    (OBJ, or a file whose format is not known: the text check then decides)."""
    head = bytes(memoryview(data)[:HEAD_BYTES])
    found = _kind(head, len(data))
    if found is None:
        return None
    kind, hint = found
    name = display or "IN"
    stem, suffix = os.path.splitext(name)
    if hint is not _CAD:
        mesh = next((k for k in _CLEANABLE if f" {k} " in hint), None)
        if mesh is None:
            return Recognised(kind, hint)
        if suffix.lower() != _CLEANABLE[mesh]:  # clean tells the format by the suffix
            renamed = stem + _CLEANABLE[mesh]
            return Recognised(kind, f"rename it to {renamed}; then "
                              + _CLEAN.format(name=renamed, stem=stem))
        return Recognised(kind, _CLEAN.format(name=name, stem=stem))
    if suffix.lower() not in _CAD_TAKES:  # import tells the format by the suffix
        renamed = stem + _CAD_SUFFIX[kind]
        return Recognised(kind, f"rename it to {renamed} and "
                          + hint.format(name=renamed, stem=stem), True)
    return Recognised(kind, hint.format(name=name, stem=stem), True)


def trailing_nuls(data) -> int:
    """The length of the padding at the end of ``data``: a run of NUL bytes, with the
    line ends and blanks among and after them (0 when that run holds no NUL byte). Some
    exporters (ZBrush) end their text with a NUL byte that other readers skip."""
    view = memoryview(data)
    end = len(view)
    seen_nul = 0
    step = 4096
    while end > 0:
        start = max(0, end - step)
        chunk = bytes(view[start:end])
        kept = chunk.rstrip(b"\x00\r\n\t ")
        seen_nul += chunk.count(0, len(kept))
        if kept:
            end = start + len(kept)
            break
        end = start
    return len(view) - end if seen_nul else 0
