"""Where the parts come from: STEP and IGES through XCAF (names, colours,
assemblies), ``.brep`` files, and OCP / build123d / cadquery objects.

Each source gives a list of :class:`~.builder.PartSpec`: a located shape, its
part name (``g``), its object name (``o``: the assembly it belongs to) and its
colours. The XCAF walk mirrors ``wfbridge.converters.cadexport.step.make_xcaf``: the root
assembly (named after the file) is not an object; an assembly under it is one
``o``; a simple shape is a part, named by its label.
"""

from __future__ import annotations

import os

from wfbridge.diagnostics import Code, ConversionError, Location, make_error

from .builder import PartSpec

FORMATS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges",
           ".brep": "brep", ".brp": "brep"}


def read_parts(path: str, fmt: str) -> list[PartSpec]:
    """The parts of a CAD file (format ``step``, ``iges`` or ``brep``).

    Raises:
        ConversionError: IMPORT_READ_FAILED when OCCT cannot read the file.
    """
    if not os.path.isfile(path):
        raise make_error(Code.IMPORT_READ_FAILED, f"{path}: no such file", Location(path),
                         cls=ConversionError)
    if fmt == "brep":
        from OCP.BRep import BRep_Builder
        from OCP.BRepTools import BRepTools
        from OCP.TopoDS import TopoDS_Shape

        shape = TopoDS_Shape()
        ok = BRepTools.Read_s(shape, path, BRep_Builder())
        if not ok or shape.IsNull():
            raise _failed(path, "BRepTools.Read could not read the file")
        return [PartSpec(shape, None)]
    return xcaf_parts(read_xcaf(path, fmt))


def _failed(path: str, why: str) -> ConversionError:
    err = make_error(Code.IMPORT_READ_FAILED, f"{path}: {why}", Location(path),
                     cls=ConversionError)
    assert isinstance(err, ConversionError)
    return err


def read_xcaf(path: str, fmt: str):
    """An XCAF document read with STEPCAFControl_Reader / IGESCAFControl_Reader
    (default settings, names and colours on), lengths in millimetres."""
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 0.001)
    if fmt == "step":
        from OCP.STEPCAFControl import STEPCAFControl_Reader

        reader = STEPCAFControl_Reader()
    else:
        from OCP.IGESCAFControl import IGESCAFControl_Reader

        reader = IGESCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    from ..cadexport.step import quiet_messenger

    with quiet_messenger():  # OCCT's readers print their statistics otherwise
        if reader.ReadFile(path) != IFSelect_ReturnStatus.IFSelect_RetDone:
            raise _failed(path, f"the {fmt.upper()} reader could not read the file")
        if not reader.Transfer(doc):
            raise _failed(path, f"the {fmt.upper()} reader transferred nothing")
    return doc


def _name(label) -> str | None:
    from OCP.TDataStd import TDataStd_Name

    if label.IsNull() or not label.IsAttribute(TDataStd_Name.GetID_s()):
        return None
    attr = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
        text = attr.Get().ToExtString()
        return text or None
    return None


def _colour(ctool, what) -> tuple[float, float, float] | None:
    """The surface (else generic) colour of a label or shape, sRGB."""
    from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
    from OCP.TDF import TDF_Label
    from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType

    c = Quantity_Color()
    get = XCAFDoc_ColorTool.GetColor_s if isinstance(what, TDF_Label) else ctool.GetColor
    for kind in (XCAFDoc_ColorType.XCAFDoc_ColorSurf, XCAFDoc_ColorType.XCAFDoc_ColorGen):
        if get(what, kind, c):
            return tuple(c.Values(Quantity_TypeOfColor.Quantity_TOC_sRGB))
    return None


def xcaf_parts(doc) -> list[PartSpec]:
    """Walk an XCAF document's free shapes into parts (see module doc)."""
    from OCP.TDF import TDF_LabelSequence
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    stool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ctool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    roots = TDF_LabelSequence()
    stool.GetFreeShapes(roots)
    parts: list[PartSpec] = []
    for i in range(1, roots.Length() + 1):
        _walk(stool, ctool, roots.Value(i), TopLoc_Location(), None, None, 0, parts)
    return parts


def _walk(stool, ctool, label, loc, obj: str | None, colour, depth: int,
          parts: list[PartSpec]) -> None:
    from OCP.TDF import TDF_Label, TDF_LabelSequence

    colour = _colour(ctool, label) or colour
    if stool.IsAssembly_s(label):
        if depth >= 1:
            name = _name(label)
            obj = name if obj is None else f"{obj}/{name}"
        comps = TDF_LabelSequence()
        stool.GetComponents_s(label, comps, False)
        for i in range(1, comps.Length() + 1):
            comp = comps.Value(i)
            ref = TDF_Label()
            if not stool.GetReferredShape_s(comp, ref):
                continue
            inst = _colour(ctool, comp) or colour
            _walk(stool, ctool, ref, loc.Multiplied(stool.GetLocation_s(comp)), obj, inst,
                  depth + 1, parts)
        return
    shape = stool.GetShape_s(label)
    if shape.IsNull():
        return
    faces: list = []
    subs = TDF_LabelSequence()
    stool.GetSubShapes_s(label, subs)
    for i in range(1, subs.Length() + 1):
        sub = subs.Value(i)
        rgb = _colour(ctool, sub)
        if rgb is not None:
            faces.extend((f.Moved(loc), rgb) for f in _faces(stool.GetShape_s(sub)))
    parts.append(PartSpec(shape.Moved(loc), _name(label), obj, colour, faces))


def _faces(shape) -> list:
    from OCP.TopAbs import TopAbs_FACE

    from ._occ import explore

    return explore(shape, TopAbs_FACE)


# -- Python objects ----------------------------------------------------------------
def shape_parts(obj) -> list[PartSpec]:
    """Parts of an OCP ``TopoDS_Shape``, a build123d shape (a compound with
    ``children`` is an assembly: labels and colours are kept) or a cadquery
    Workplane, Shape or Assembly (names and colours through cadquery's XCAF)."""
    from OCP.TopoDS import TopoDS_Shape

    if isinstance(obj, TopoDS_Shape):
        return [PartSpec(obj, None)]
    mod = type(obj).__module__.split(".")[0]
    if mod == "cadquery":
        return _cadquery_parts(obj)
    if mod == "build123d":
        from OCP.TopLoc import TopLoc_Location

        return _build123d_parts(obj, TopLoc_Location(), None, None, 0)
    wrapped = getattr(obj, "wrapped", None)
    if isinstance(wrapped, TopoDS_Shape):
        return [PartSpec(wrapped, None)]
    raise TypeError(f"from_shape: cannot import a {type(obj).__name__} (a TopoDS_Shape, "
                    "build123d shape or cadquery Workplane/Shape/Assembly is needed)")


def _rgb(color) -> tuple[float, float, float] | None:
    if color is None:
        return None
    from OCP.Quantity import Quantity_TypeOfColor

    wrapped = getattr(color, "wrapped", color)
    rgb = wrapped.GetRGB() if hasattr(wrapped, "GetRGB") else wrapped
    return tuple(rgb.Values(Quantity_TypeOfColor.Quantity_TOC_sRGB))


def _build123d_parts(shape, loc, obj: str | None, colour, depth: int) -> list[PartSpec]:
    """A build123d shape tree: a shape with ``children`` is an assembly (its label an
    ``o`` below the root), the others are parts; locations compose down the tree."""
    label = getattr(shape, "label", "") or None
    colour = _rgb(getattr(shape, "color", None)) or colour
    children = list(getattr(shape, "children", ()) or ())
    if not children:
        return [PartSpec(shape.wrapped.Moved(loc), label, obj, colour)]
    if depth >= 1 and label:
        obj = label if obj is None else f"{obj}/{label}"
    loc = loc.Multiplied(shape.wrapped.Location())
    out: list[PartSpec] = []
    for child in children:
        out.extend(_build123d_parts(child, loc, obj, colour, depth + 1))
    return out


def _cadquery_parts(obj) -> list[PartSpec]:
    import cadquery as cq

    if isinstance(obj, cq.Assembly):
        from cadquery.occ_impl.assembly import toCAF

        _, doc = toCAF(obj)
        return xcaf_parts(doc)
    if isinstance(obj, cq.Workplane):
        return [PartSpec(obj.toOCC(), None)]
    return [PartSpec(obj.wrapped, None)]
