"""The one table of the OCP (OCCT) names every job of ``wfbridge.converters`` uses.

No other module of ``converters/`` imports OCP (tests/core/test_architecture.py checks
it): each takes its names from :func:`ocp`, a namespace made on the first call, so that
importing this module, or any of ``wfbridge.converters``, does not load OCP::

    k = ocp()                       # once per function, outside its loops
    face = k.TopoDS_Face()

The names are imported explicitly, by OCCT package, in three groups: geometry,
topology (shapes, their builders and checks) and exchange (XCAF documents, STEP and
IGES). A name a module needs is added here, to its group.
"""

from __future__ import annotations

import functools
from types import ModuleType
from typing import Any

from wfbridge.diagnostics import require

__all__ = ["explore", "ocp"]


@functools.cache
def ocp() -> ModuleType:
    """The OCP names of the converters, as one namespace, imported on the first call.

    The namespace is a module object: its attributes are read at the speed of a
    module's globals (CPython specialises that lookup; a ``SimpleNamespace`` is about
    three times slower), which the B-rep build's loops feel. A name in two groups is
    an error (``dict`` refuses a repeated keyword).

    Raises:
        MissingExtraError: OCP is not installed (names ``pip install 'wfbridge[cad]'``).
    """
    require("OCP", "cad")
    names = ModuleType(f"{__name__}.names", "The OCP names of wfbridge.converters.")
    names.__dict__.update(dict(**_geometry(), **_topology(), **_exchange()))
    return names


def explore(shape: Any, kind: Any, avoid: Any = None) -> list[Any]:
    """The sub-shapes of ``shape`` of type ``kind`` (a ``TopAbs_*``), not inside shapes of
    type ``avoid``, in TopExp_Explorer order (orientations composed)."""
    k = ocp()
    ex = k.TopExp_Explorer(shape, kind) if avoid is None else k.TopExp_Explorer(shape, kind,
                                                                                  avoid)
    out = []
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


# The groups: each imports its names and returns them (``locals()``: the import lines
# are the table, nothing else is defined in these functions).


def _geometry() -> dict[str, Any]:
    """Points, curves, surfaces, their arrays and conversions."""
    from OCP.Bnd import Bnd_Box
    from OCP.Geom import (
        Geom_BSplineCurve,
        Geom_BSplineSurface,
        Geom_RectangularTrimmedSurface,
        Geom_TrimmedCurve,
    )
    from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_TrimmedCurve
    from OCP.Geom2dAPI import Geom2dAPI_ProjectPointOnCurve
    from OCP.Geom2dConvert import Geom2dConvert
    from OCP.GeomAbs import GeomAbs_C1, GeomAbs_C2
    from OCP.GeomAPI import GeomAPI
    from OCP.GeomConvert import GeomConvert, GeomConvert_ApproxSurface
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Pnt2d, gp_Vec2d
    from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal

    return locals()


def _topology() -> dict[str, Any]:
    """Shapes: their types, builders, walks, checks, fixes, booleans, meshes, streams."""
    from OCP.BinTools import BinTools, BinTools_Curve2dSet, BinTools_CurveSet, BinTools_SurfaceSet
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Cut
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepBuilderAPI import (
        BRepBuilderAPI_MakeEdge,
        BRepBuilderAPI_MakeFace,
        BRepBuilderAPI_MakePolygon,
        BRepBuilderAPI_MakeSolid,
        BRepBuilderAPI_MakeWire,
        BRepBuilderAPI_NurbsConvert,
        BRepBuilderAPI_Sewing,
    )
    from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_Status
    from OCP.BRepLib import BRepLib
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
    from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
    from OCP.ShapeAnalysis import ShapeAnalysis_ShapeTolerance
    from OCP.ShapeFix import ShapeFix_Edge, ShapeFix_Shape
    from OCP.TopAbs import (
        TopAbs_EDGE,
        TopAbs_EXTERNAL,
        TopAbs_FACE,
        TopAbs_FORWARD,
        TopAbs_IN,
        TopAbs_INTERNAL,
        TopAbs_ON,
        TopAbs_REVERSED,
        TopAbs_SHELL,
        TopAbs_SOLID,
        TopAbs_VERTEX,
        TopAbs_WIRE,
    )
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import (
        TopoDS,
        TopoDS_Compound,
        TopoDS_Edge,
        TopoDS_Face,
        TopoDS_Iterator,
        TopoDS_Shape,
        TopoDS_Vertex,
        TopoDS_Wire,
    )
    from OCP.TopTools import TopTools_IndexedMapOfShape

    return locals()


def _exchange() -> dict[str, Any]:
    """XCAF documents (labels, names, colours), the STEP and IGES readers and writers,
    their settings and messages, the meshes of a document's faces."""
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.IGESCAFControl import IGESCAFControl_Reader, IGESCAFControl_Writer
    from OCP.IGESControl import IGESControl_Controller
    from OCP.Interface import Interface_ParamType, Interface_Static
    from OCP.Message import Message, Message_Gravity
    from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
    from OCP.RWMesh import RWMesh_FaceIterator
    from OCP.STEPCAFControl import (
        STEPCAFControl_Controller,
        STEPCAFControl_Reader,
        STEPCAFControl_Writer,
    )
    from OCP.STEPControl import STEPControl_Controller, STEPControl_StepModelType
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_Label, TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import (
        XCAFDoc_ColorTool,
        XCAFDoc_ColorType,
        XCAFDoc_DocumentTool,
        XCAFDoc_ShapeTool,
    )
    from OCP.XCAFPrs import XCAFPrs_DocumentExplorer, XCAFPrs_DocumentExplorerFlags_OnlyLeafNodes
    from OCP.XSControl import XSControl_WorkSession

    return locals()
