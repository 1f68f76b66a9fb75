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

from wfbridge.converters.ocp import explore, ocp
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
        k = ocp()
        shape = k.TopoDS_Shape()
        ok = k.BRepTools.Read_s(shape, path, k.BRep_Builder())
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
    k = ocp()
    doc = k.TDocStd_Document(k.TCollection_ExtendedString("XmlOcaf"))
    k.XCAFApp_Application.GetApplication_s().InitDocument(doc)
    k.XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 0.001)
    reader = k.STEPCAFControl_Reader() if fmt == "step" else k.IGESCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    from ..cadexport.step import quiet_messenger

    with quiet_messenger():  # OCCT's readers print their statistics otherwise
        if reader.ReadFile(path) != k.IFSelect_ReturnStatus.IFSelect_RetDone:
            raise _failed(path, f"the {fmt.upper()} reader could not read the file")
        if not reader.Transfer(doc):
            raise _failed(path, f"the {fmt.upper()} reader transferred nothing")
    return doc


def _name(label) -> str | None:
    k = ocp()
    if label.IsNull() or not label.IsAttribute(k.TDataStd_Name.GetID_s()):
        return None
    attr = k.TDataStd_Name()
    if label.FindAttribute(k.TDataStd_Name.GetID_s(), attr):
        text = attr.Get().ToExtString()
        return text or None
    return None


def _colour(ctool, what) -> tuple[float, float, float] | None:
    """The surface (else generic) colour of a label or shape, sRGB."""
    k = ocp()
    c = k.Quantity_Color()
    get = k.XCAFDoc_ColorTool.GetColor_s if isinstance(what, k.TDF_Label) else ctool.GetColor
    for kind in (k.XCAFDoc_ColorType.XCAFDoc_ColorSurf, k.XCAFDoc_ColorType.XCAFDoc_ColorGen):
        if get(what, kind, c):
            return tuple(c.Values(k.Quantity_TypeOfColor.Quantity_TOC_sRGB))
    return None


def xcaf_parts(doc) -> list[PartSpec]:
    """Walk an XCAF document's free shapes into parts (see module doc)."""
    k = ocp()
    stool = k.XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ctool = k.XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    roots = k.TDF_LabelSequence()
    stool.GetFreeShapes(roots)
    parts: list[PartSpec] = []
    for i in range(1, roots.Length() + 1):
        _walk(stool, ctool, roots.Value(i), k.TopLoc_Location(), None, None, 0, parts)
    return parts


def _walk(stool, ctool, label, loc, obj: str | None, colour, depth: int,
          parts: list[PartSpec]) -> None:
    k = ocp()
    colour = _colour(ctool, label) or colour
    if stool.IsAssembly_s(label):
        if depth >= 1:
            name = _name(label)
            obj = name if obj is None else f"{obj}/{name}"
        comps = k.TDF_LabelSequence()
        stool.GetComponents_s(label, comps, False)
        for i in range(1, comps.Length() + 1):
            comp = comps.Value(i)
            ref = k.TDF_Label()
            if not stool.GetReferredShape_s(comp, ref):
                continue
            inst = _colour(ctool, comp) or colour
            _walk(stool, ctool, ref, loc.Multiplied(stool.GetLocation_s(comp)), obj, inst,
                  depth + 1, parts)
        return
    shape = stool.GetShape_s(label)
    if shape.IsNull():
        # a product without geometry (an external reference, an empty part): kept
        # as a part without a shape so that the import can name it
        parts.append(PartSpec(None, _name(label), obj, colour))
        return
    faces: list = []
    subs = k.TDF_LabelSequence()
    stool.GetSubShapes_s(label, subs)
    for i in range(1, subs.Length() + 1):
        sub = subs.Value(i)
        rgb = _colour(ctool, sub)
        if rgb is not None:
            faces.extend((f.Moved(loc), rgb) for f in _faces(stool.GetShape_s(sub)))
    parts.append(PartSpec(shape.Moved(loc), _name(label), obj, colour, faces))


def _faces(shape) -> list:
    return explore(shape, ocp().TopAbs_FACE)


# -- Python objects ----------------------------------------------------------------
def shape_parts(obj) -> list[PartSpec]:
    """Parts of an OCP ``TopoDS_Shape``, a build123d shape (a compound with
    ``children`` is an assembly: labels and colours are kept) or a cadquery
    Workplane, Shape or Assembly (names and colours through cadquery's XCAF)."""
    k = ocp()
    if isinstance(obj, k.TopoDS_Shape):
        return [PartSpec(obj, None)]
    mod = type(obj).__module__.split(".")[0]
    if mod == "cadquery":
        return _cadquery_parts(obj)
    if mod == "build123d":
        return _build123d_parts(obj, k.TopLoc_Location(), None, None, 0)
    wrapped = getattr(obj, "wrapped", None)
    if isinstance(wrapped, k.TopoDS_Shape):
        return [PartSpec(wrapped, None)]
    raise TypeError(f"from_shape: cannot import a {type(obj).__name__} (a TopoDS_Shape, "
                    "build123d shape or cadquery Workplane/Shape/Assembly is needed)")


def _rgb(color) -> tuple[float, float, float] | None:
    if color is None:
        return None
    wrapped = getattr(color, "wrapped", color)
    rgb = wrapped.GetRGB() if hasattr(wrapped, "GetRGB") else wrapped
    return tuple(rgb.Values(ocp().Quantity_TypeOfColor.Quantity_TOC_sRGB))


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
