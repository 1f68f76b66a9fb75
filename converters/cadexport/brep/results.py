"""What :func:`wfbridge.converters.cadexport.brep.build` returns: faces, named parts, the model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from wfbridge.converters.ocp import explore, ocp
from wfbridge.diagnostics import Location, Report

from .kernel import compound_of, count_shapes, is_kernel_error

__all__ = ["BrepModel", "FaceRecord", "Part", "lost_message", "sewing_lost"]


@dataclass
class FaceRecord:
    """One free-form face built from a ``surf`` trimming region.

    Attributes:
        face: the final TopoDS_Face (after sewing, the sewn one).
        surface: 0-based index into ``doc.surfaces``.
        region: 0-based index into ``surface.regions()``.
        location: the ``surf`` statement.
        tolerance: largest edge or vertex tolerance of the face.
        part: index into :attr:`BrepModel.parts`.
        material: the ``usemtl`` name in force, or None.
        special_curves, special_points: how many ``scrv`` edges and ``sp``
            vertices were embedded.
    """

    face: Any
    surface: int
    region: int
    location: Location
    tolerance: float
    part: int
    material: str | None
    special_curves: int = 0
    special_points: int = 0


@dataclass
class Part:
    """A named part: every free-form element, line and point of one ``o`` object and
    ``g`` group set; the polygon faces of one object (``o``, else the whole file) sewn
    together, named by the object (else the file), their groups as face names.

    Attributes:
        name: the group names joined by a space (``default`` when none).
        object: the ``o`` name or None.
        groups: the ``g`` names.
        shapes: top-level shapes (solids, shells, faces, wires, edges, vertices).
        materials: the material of each top-level shape (None when mixed or none).
        face_materials: (face, material) for faces inside shells and solids whose
            material differs within the shape (colours go on those sub-shapes).
        face_names: (face, group names) of the polygon faces of a part sewn per
            object (names of those sub-shapes).
    """

    name: str
    object: str | None
    groups: tuple[str, ...]
    shapes: list[Any] = field(default_factory=list)
    materials: list[str | None] = field(default_factory=list)
    face_materials: list[tuple[Any, str | None]] = field(default_factory=list)
    face_names: list[tuple[Any, str]] = field(default_factory=list)

    @property
    def label(self) -> str:
        return self.name if self.object is None else f"{self.object}/{self.name}"

    def add(self, shape: Any, material: str | None) -> None:
        self.shapes.append(shape)
        self.materials.append(material)

    @property
    def material(self) -> str | None:
        """The one material of every shape in the part, else None."""
        mats = set(self.materials) | {m for _, m in self.face_materials}
        return mats.pop() if len(mats) == 1 else None

    def compound(self) -> Any:
        """The part's shapes in one TopoDS_Compound."""
        return compound_of(self.shapes)


@dataclass
class BrepModel:
    """The B-rep of a document.

    Attributes:
        parts: named parts in file order of their first element.
        faces: every free-form face, in file order.
        report: the diagnostics of the conversion.
        name: the document's name (file stem, or ``"wfbridge"``).
    """

    parts: list[Part]
    faces: list[FaceRecord]
    report: Report
    name: str = "wfbridge"

    def compound(self) -> Any:
        """Every shape of every part in one TopoDS_Compound."""
        return compound_of(s for part in self.parts for s in part.shapes)

    def counts(self) -> dict[str, int]:
        """faces, shells, solids; edges and vertices of free curves, lines and points."""
        k = ocp()
        out = {"faces": 0, "shells": 0, "solids": 0, "edges": 0, "vertices": 0}
        for part in self.parts:
            for s in part.shapes:
                t = s.ShapeType()
                out["faces"] += count_shapes(s, k.TopAbs_FACE)
                out["shells"] += count_shapes(s, k.TopAbs_SHELL)
                out["solids"] += count_shapes(s, k.TopAbs_SOLID)
                if t in (k.TopAbs_EDGE, k.TopAbs_WIRE):
                    out["edges"] += count_shapes(s, k.TopAbs_EDGE)
                elif t == k.TopAbs_VERTEX:
                    out["vertices"] += 1
        return out


def sewing_lost(sew: Any, result: Any, faces: list[Any]) -> int:
    """How many of ``faces`` sewing dropped: degenerated (a tolerance as large as the
    face collapses it) or missing from the sewn shape. Never silent data loss: the
    caller keeps the faces unsewn with a BREP_SEW error instead."""
    degenerated = 0
    for f in faces:
        try:
            if sew.IsDegenerated(f):
                degenerated += 1
        except Exception as exc:  # noqa: BLE001 - a query only
            if not is_kernel_error(exc):
                raise
    if result is None or result.IsNull():
        return len(faces)
    missing = len(faces) - len(explore(result, ocp().TopAbs_FACE))
    return max(degenerated, missing, 0)


def lost_message(tol: float, lost: int, total: int) -> str:
    return (f"sewing with tolerance {tol:g} collapsed {lost} of {total} faces (a merging "
            "resolution or sewing tolerance as large as the faces?); faces kept unsewn")
