"""build123d and cadquery objects from an OBJ document (``pip install 'wfbridge[cad]'``).

    from wfbridge.converters.cadexport import shapes as cad
    part = cad.to_build123d(doc)          # build123d Compound: labels and colours kept
    assy = cad.to_cadquery(doc)           # cadquery Assembly: names and colours kept
    cad.export_step(doc, "part.step")     # STEP straight from the document

build123d 0.12 and cadquery 2.8 share one OCP (7.9.3), so the OCCT shapes made
here pass between them in the same process without copying:
:func:`to_cadquery_shape` / :func:`to_build123d_shape` rewrap a shape of one for
the other.

The tree is the one :func:`wfbridge.converters.cadexport.step.make_xcaf` writes: a root
named after the document, one node per ``o`` object, one leaf per group set
(``g``); a leaf whose elements share one material carries its ``Kd`` colour;
otherwise its shapes are children, each with its own colour.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from wfbridge.diagnostics import Report, require

from ..mtl import material_colours
from .brep import BrepModel, Part, build, compound_of
from .brep.kernel import shape_key
from .step import ExportSummary, export

if TYPE_CHECKING:  # pragma: no cover
    from wfbridge.model import Document

__all__ = [
    "export_step",
    "to_build123d",
    "to_build123d_shape",
    "to_cadquery",
    "to_cadquery_shape",
]


def _model_and_colours(doc: Document, report: Report | None, polygons: bool,
                       sew_tolerance: float | None
                       ) -> tuple[BrepModel, dict[str, tuple[float, float, float]]]:
    report = report if report is not None else Report()
    model = build(doc, report=report, polygons=polygons, sew_tolerance=sew_tolerance)
    return model, material_colours(doc, report)


def to_build123d(doc: Document, *, report: Report | None = None, polygons: bool = True,
                 sew_tolerance: float | None = None) -> Any:
    """A build123d ``Compound`` of the document's exact B-rep, labels and colours kept.

    Args:
        doc: the document.
        report: diagnostics of the conversion go here.
        polygons: convert ``f``/``l``/``p`` too.
        sew_tolerance: see :func:`wfbridge.converters.cadexport.brep.build`.

    Returns:
        build123d.Compound labelled with the document name, whose ``children`` are
        object compounds (labelled by ``o``) and part compounds (labelled by the
        group names, ``color`` from the material's ``Kd``).

    Raises:
        MissingExtraError: build123d is not installed.
    """
    b3d = require("build123d", "cad")
    model, colours = _model_and_colours(doc, report, polygons, sew_tolerance)

    def colour(material: str | None) -> Any:
        if material is None or material not in colours:
            return None
        return b3d.Color(*colours[material])

    def part_node(part: Part) -> Any:
        mat = part.material
        named = _named_faces(part)
        if named:   # build123d keeps no per-face label: one child per group, its faces
            groups: dict[str, list[Any]] = {}
            gmat: dict[str, set[str | None]] = {}
            for face, name, m in named:
                groups.setdefault(name, []).append(face)
                gmat.setdefault(name, set()).add(m)
            kids = [b3d.Compound(compound_of(faces), label=name,
                                 color=colour(next(iter(gmat[name])) if len(gmat[name]) == 1
                                              else None))
                     for name, faces in groups.items()]
            return b3d.Compound(label=part.name, children=kids)
        if mat is not None or len(part.shapes) == 1:
            return b3d.Compound(part.compound(), label=part.name,
                                color=colour(mat if mat is not None else part.materials[0]))
        kids = []
        for i, (shape, m) in enumerate(zip(part.shapes, part.materials, strict=True)):
            node = b3d.Compound(_single(shape), label=f"{part.name}:{i + 1}", color=colour(m))
            kids.append(node)
        return b3d.Compound(label=part.name, children=kids)

    top: list[Any] = []
    objects: dict[str, list[Any]] = {}
    order: list[tuple[str, Any]] = []
    for part in model.parts:
        if not part.shapes:
            continue
        node = part_node(part)
        if part.object is None:
            order.append(("part", node))
        else:
            if part.object not in objects:
                objects[part.object] = []
                order.append(("object", part.object))
            objects[part.object].append(node)
    for kind, item in order:
        if kind == "part":
            top.append(item)
        else:
            top.append(b3d.Compound(label=item, children=objects[item]))
    if not top:
        return b3d.Compound(label=model.name)
    return b3d.Compound(label=model.name, children=top)


def _named_faces(part: Part) -> list[tuple[Any, str, str | None]]:
    """(face, group names, material) of a polygon part whose faces carry group names
    other than the part's own (the polygons of an object sewn together); [] otherwise."""
    names = {n for _, n in part.face_names}
    if len(names) < 2 and not names - {part.name, "default"}:
        return []
    mats = {shape_key(f): m for f, m in part.face_materials}
    default = part.material
    out = []
    for face, name in part.face_names:
        out.append((face, name, mats.get(shape_key(face), default)))
    return out


def _single(shape: Any) -> Any:
    """A TopoDS_Compound holding one shape (build123d's Compound wants a compound)."""
    return compound_of([shape])


def to_cadquery(doc: Document, *, report: Report | None = None, polygons: bool = True,
                sew_tolerance: float | None = None) -> Any:
    """A cadquery ``Assembly`` of the document's exact B-rep, names and colours kept.

    Names are unique in a cadquery assembly: a repeated group name gets ``#2``,
    ``#3`` ... appended.

    Returns:
        cadquery.Assembly named after the document; one sub-assembly per ``o``
        object, one child per part (its shape a ``cadquery.Compound``).

    Raises:
        MissingExtraError: cadquery is not installed.
    """
    cq = require("cadquery", "cad")
    model, colours = _model_and_colours(doc, report, polygons, sew_tolerance)
    used: set[str] = {model.name}

    def unique(name: str) -> str:
        n, i = name, 1
        while n in used:
            i += 1
            n = f"{name}#{i}"
        used.add(n)
        return n

    def colour(material: str | None) -> Any:
        if material is None or material not in colours:
            return None
        return cq.Color(*colours[material])

    root = cq.Assembly(name=model.name)
    objects: dict[str, Any] = {}
    for part in model.parts:
        if not part.shapes:
            continue
        parent = root
        if part.object is not None:
            if part.object not in objects:
                objects[part.object] = cq.Assembly(name=unique(part.object))
            parent = objects[part.object]
        mat = part.material
        if mat is not None or len(part.shapes) == 1:
            pname = unique(part.name)
            parent.add(cq.Shape.cast(part.compound()), name=pname,
                       color=colour(mat if mat is not None else part.materials[0]))
            for face, fname, m in _named_faces(part):   # face names and colours
                parent[pname].addSubshape(cq.Shape.cast(face), name=fname, color=colour(m))
        else:
            sub = cq.Assembly(name=unique(part.name))
            for i, (shape, m) in enumerate(zip(part.shapes, part.materials, strict=True)):
                sub.add(cq.Shape.cast(shape), name=unique(f"{part.name}:{i + 1}"), color=colour(m))
            parent.add(sub)
    # sub-assemblies are added once complete (cadquery copies names on add)
    for ob in objects.values():
        root.add(ob)
    return root


def to_cadquery_shape(shape: Any) -> Any:
    """The cadquery wrapper of a build123d shape (or a TopoDS_Shape), sharing the OCCT shape."""
    cq = require("cadquery", "cad")
    wrapped = getattr(shape, "wrapped", shape)
    return cq.Shape.cast(wrapped)


def to_build123d_shape(shape: Any) -> Any:
    """The build123d wrapper of a cadquery shape (or a TopoDS_Shape), sharing the OCCT shape."""
    require("build123d", "cad")
    from build123d.topology import Shape

    wrapped = getattr(shape, "wrapped", shape)
    return Shape.cast(wrapped)


def export_step(doc: Document, path: str | os.PathLike[str], **options: Any
                ) -> ExportSummary:
    """Write STEP straight from a document: :func:`wfbridge.converters.cadexport.step.export`."""
    return export(doc, path, **options)
