"""The XCAF document of a B-rep model: the part tree of the STEP and IGES writers and of
the build123d and cadquery bridges (names, colours, the length unit)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from wfbridge.converters.ocp import explore, ocp

from .kernel import shape_key
from .results import BrepModel, Part

__all__ = ["UNITS", "close_xcaf", "make_xcaf"]

#: units option -> (STEP/IGES unit name, metres per unit)
UNITS = {
    "mm": ("MM", 0.001),
    "cm": ("CM", 0.01),
    "m": ("M", 1.0),
    "in": ("INCH", 0.0254),
    "inch": ("INCH", 0.0254),
    "ft": ("FT", 0.3048),
    "foot": ("FT", 0.3048),
}


def _colour(rgb: tuple[float, float, float]) -> Any:
    k = ocp()
    r, g, b = (min(1.0, max(0.0, float(x))) for x in rgb)
    # Kd values are written to STEP as they are in the .mtl: sRGB, as build123d does
    return k.Quantity_Color(r, g, b, k.Quantity_TypeOfColor.Quantity_TOC_sRGB)


def _part_compound(part: Part, keep_internal: bool) -> Any:
    """The part's shapes; with ``keep_internal``, plus copies of the INTERNAL edges and
    vertices of its faces (``scrv``, ``sp``) as free edges and vertices."""
    comp = part.compound()
    if not keep_internal:
        return comp
    k = ocp()
    extra = []
    for face in explore(comp, k.TopAbs_FACE):
        for e in explore(face, k.TopAbs_EDGE):
            if e.Orientation() == k.TopAbs_INTERNAL:
                extra.append(e.Oriented(k.TopAbs_FORWARD))
        for v in explore(face, k.TopAbs_VERTEX, k.TopAbs_EDGE):
            if v.Orientation() == k.TopAbs_INTERNAL:
                extra.append(v.Oriented(k.TopAbs_FORWARD))
    if not extra:
        return comp
    b = k.BRep_Builder()
    for sh in extra:
        b.Add(comp, sh)
    return comp


def make_xcaf(model: BrepModel, colours: Mapping[str, tuple[float, float, float]],
              units: str = "mm", keep_internal: bool = True) -> Any:
    """An XCAF document of a B-rep model: named parts, colours, the length unit.

    Structure: a root assembly named after the document; under it one
    assembly per ``o`` object (named by it) holding that object's parts; parts
    of elements before any ``o`` hang from the root. Each part is a compound
    named by its group names; the polygon faces of an object (of the file without
    ``o``) are one part named by it, sewn (a solid when closed), an object holding
    only that part is that part (no assembly level). A part whose shapes share one
    material gets that colour on the part and on its instance; otherwise each shape
    (or face of a sewn shell) is coloured as a sub-shape. Faces of a polygon part
    carry their group names as sub-shape names.

    STEP and IGES have no internal edges or vertices inside a face, and OCCT's
    writers drop them; with ``keep_internal`` (default) the special curves
    (``scrv``) and points (``sp``) embedded in faces are also added to their part
    as free edges and vertices, so that they reach the file.

    Returns:
        TDocStd_Document.
    """
    k = ocp()
    _, metres = UNITS[units]
    doc = k.TDocStd_Document(k.TCollection_ExtendedString("XmlOcaf"))
    app = k.XCAFApp_Application.GetApplication_s()
    # not app.NewDocument(): through OCP its Handle& output is a *new* document that
    # stays registered (open) in the process-wide application and is never used;
    # InitDocument sets up the XCAF tools on our own, unregistered document.
    app.InitDocument(doc)
    k.XCAFDoc_DocumentTool.SetLengthUnit_s(doc, metres)
    shapes = k.XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ctool = k.XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    shapes.SetAutoNaming_s(False)

    def name(label: Any, text: str) -> None:
        k.TDataStd_Name.Set_s(label, k.TCollection_ExtendedString(text))

    root = shapes.NewShape()
    name(root, model.name)
    objects: dict[str, Any] = {}
    live = [p for p in model.parts if p.shapes]
    per_object: dict[str | None, int] = {}
    for part in live:
        per_object[part.object] = per_object.get(part.object, 0) + 1
    for part in live:
        label = shapes.AddShape(_part_compound(part, keep_internal), False, False)
        name(label, part.name)
        parent = root
        alone = per_object[part.object] == 1 and part.name == part.object
        if part.object is not None and not alone:
            if part.object not in objects:
                ob = shapes.NewShape()
                name(ob, part.object)
                objects[part.object] = ob
                comp = shapes.AddComponent(root, ob, k.TopLoc_Location())
                name(comp, part.object)
            parent = objects[part.object]
        comp = shapes.AddComponent(parent, label, k.TopLoc_Location())
        name(comp, part.name)
        _part_colours_and_names(shapes, ctool, label, comp, part, colours, name)
    shapes.UpdateAssemblies()
    return doc


def _part_colours_and_names(shapes: Any, ctool: Any, label: Any, comp: Any, part: Part,
                            colours: Mapping[str, tuple[float, float, float]],
                            name: Callable[[Any, str], None]) -> None:
    """Colours where CAD looks: a part whose shapes share one material gets its colour
    on the part and on its instance (``cadquery.Assembly.importStep`` reads those),
    otherwise each shape or face its own; face names (the groups of polygon faces sewn
    per object) on face sub-shapes."""
    colour_type = ocp().XCAFDoc_ColorType
    surf = colour_type.XCAFDoc_ColorSurf
    curv = colour_type.XCAFDoc_ColorCurv
    gen = colour_type.XCAFDoc_ColorGen
    subs: dict[int, Any] = {}

    def sub_of(shape: Any) -> Any:
        key = shape_key(shape)
        if key not in subs:
            found = shapes.AddSubShape(label, shape)
            subs[key] = None if found.IsNull() else found
        return subs[key]

    distinct = {n for _, n in part.face_names}
    if len(distinct) > 1 or (distinct and distinct - {part.name, "default"}):
        for face, text in part.face_names:
            sub = sub_of(face)
            if sub is not None:
                name(sub, text)
    mat = part.material
    if mat is not None:
        if mat in colours:
            c = _colour(colours[mat])
            for t in (gen, surf, curv):
                ctool.SetColor(label, c, t)
            ctool.SetColor(comp, c, surf)
        return
    for shape, m in list(zip(part.shapes, part.materials, strict=True)) + part.face_materials:
        if m is None or m not in colours:
            continue
        sub = sub_of(shape)
        if sub is None:
            continue
        c = _colour(colours[m])
        ctool.SetColor(sub, c, surf)
        ctool.SetColor(sub, c, curv)


def close_xcaf(doc: Any) -> None:
    """Close an XCAF document of :func:`make_xcaf` in the process-wide application
    (else every export leaves one open: a leak in long-lived workers)."""
    app = ocp().XCAFApp_Application.GetApplication_s()
    try:
        if doc.IsOpened():
            app.Close(doc)
    except Exception:  # noqa: BLE001 - closing never hides the export's own outcome
        pass

