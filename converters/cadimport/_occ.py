"""The OCP classes the CAD import uses, imported on first use (heavy imports stay
inside converter functions)."""

from __future__ import annotations

from functools import lru_cache
from types import SimpleNamespace

from wfbridge.diagnostics import require


@lru_cache(maxsize=1)
def occ() -> SimpleNamespace:
    """The OCP names of the import, as one namespace.

    Raises:
        MissingExtraError: OCP is not installed (names ``pip install 'wfbridge[cad]'``).
    """
    require("OCP", "cad")
    import importlib

    out = {}
    for module, names in _NAMES.items():
        mod = importlib.import_module(f"OCP.{module}")
        for name in names.split():
            out[name] = getattr(mod, name)
    return SimpleNamespace(**out)


_NAMES = {
    "BRep": "BRep_Tool",
    "BRepBuilderAPI": "BRepBuilderAPI_NurbsConvert",
    "BRepTools": "BRepTools BRepTools_WireExplorer",
    "Geom": "Geom_RectangularTrimmedSurface Geom_TrimmedCurve",
    "Geom2d": "Geom2d_TrimmedCurve",
    "Geom2dConvert": "Geom2dConvert",
    "GeomAbs": "GeomAbs_C2",
    "GeomConvert": "GeomConvert GeomConvert_ApproxSurface",
    "ShapeAnalysis": "ShapeAnalysis_ShapeTolerance",
    "TopAbs": "TopAbs_EDGE TopAbs_EXTERNAL TopAbs_FACE TopAbs_FORWARD TopAbs_INTERNAL "
              "TopAbs_REVERSED TopAbs_SHELL TopAbs_VERTEX TopAbs_WIRE",
    "TopExp": "TopExp TopExp_Explorer",
    "TopoDS": "TopoDS",
    "TopTools": "TopTools_IndexedMapOfShape",
}


def explore(shape, kind, avoid=None) -> list:
    """Sub-shapes of one kind in explorer order (orientations composed)."""
    k = occ()
    ex = k.TopExp_Explorer(shape, kind) if avoid is None else k.TopExp_Explorer(shape, kind, avoid)
    out = []
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def unique(shapes: list) -> list:
    """The shapes without repeats (``IsSame``: same TShape and location)."""
    out: list = []
    seen: dict[int, list] = {}
    for s in shapes:
        bucket = seen.setdefault(hash(s), [])
        if any(s.IsSame(o) for o in bucket):
            continue
        bucket.append(s)
        out.append(s)
    return out
