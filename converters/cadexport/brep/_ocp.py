"""The OCP (OCCT) names the B-rep bridge uses, imported explicitly.

Imported only through :func:`wfbridge.converters.cadexport.brep.kernel.ocp`, on first use,
so that ``import wfbridge.converters.cadexport.brep`` does not load OCP.
"""

from __future__ import annotations

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_MakePolygon,
    BRepBuilderAPI_MakeSolid,
    BRepBuilderAPI_Sewing,
)
from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_Status
from OCP.BRepLib import BRepLib
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.Geom import Geom_BSplineCurve, Geom_BSplineSurface
from OCP.Geom2d import Geom2d_BSplineCurve
from OCP.GeomAbs import GeomAbs_C1
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Pnt2d
from OCP.ShapeAnalysis import ShapeAnalysis_ShapeTolerance
from OCP.ShapeFix import ShapeFix_Shape
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
from OCP.TopAbs import (
    TopAbs_EDGE,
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
from OCP.TopExp import TopExp_Explorer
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

__all__ = [
    "BRepBuilderAPI_MakeEdge",
    "BRepBuilderAPI_MakeFace",
    "BRepBuilderAPI_MakePolygon",
    "BRepBuilderAPI_MakeSolid",
    "BRepBuilderAPI_Sewing",
    "BRepCheck_Analyzer",
    "BRepCheck_Status",
    "BRepLib",
    "BRepTools",
    "BRepTopAdaptor_FClass2d",
    "BRep_Builder",
    "BRep_Tool",
    "GeomAbs_C1",
    "Geom2d_BSplineCurve",
    "Geom_BSplineCurve",
    "Geom_BSplineSurface",
    "ShapeAnalysis_ShapeTolerance",
    "ShapeFix_Shape",
    "TColStd_Array1OfInteger",
    "TColStd_Array1OfReal",
    "TColStd_Array2OfReal",
    "TColgp_Array1OfPnt",
    "TColgp_Array1OfPnt2d",
    "TColgp_Array2OfPnt",
    "TopAbs_EDGE",
    "TopAbs_FACE",
    "TopAbs_FORWARD",
    "TopAbs_IN",
    "TopAbs_INTERNAL",
    "TopAbs_ON",
    "TopAbs_REVERSED",
    "TopAbs_SHELL",
    "TopAbs_SOLID",
    "TopAbs_VERTEX",
    "TopAbs_WIRE",
    "TopExp_Explorer",
    "TopLoc_Location",
    "TopoDS",
    "TopoDS_Compound",
    "TopoDS_Edge",
    "TopoDS_Face",
    "TopoDS_Iterator",
    "TopoDS_Shape",
    "TopoDS_Vertex",
    "TopoDS_Wire",
    "gp_Dir",
    "gp_Pln",
    "gp_Pnt",
    "gp_Pnt2d",
]
