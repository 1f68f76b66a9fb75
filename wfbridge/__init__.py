"""wfbridge: the complete Wavefront OBJ 3.0 format for CAD and mesh pipelines.

Reading, checking, upgrading and writing need numpy only::

    import wfbridge
    doc = wfbridge.read("part.obj")            # strict: raises at the first error
    doc, report = wfbridge.read_lenient("part.obj")
    wfbridge.upgrade(doc)                      # 2.11 statements to their 3.0 form
    wfbridge.write(doc, "part-30.obj")
"""

from __future__ import annotations

__version__ = "0.1.0"

from .audit import check
from .diagnostics import (
    Code,
    ConversionError,
    Diagnostic,
    FreeformError,
    Location,
    MissingExtraError,
    ObjFileError,
    ObjReferenceError,
    ObjSecurityError,
    ObjSyntaxError,
    Report,
    Severity,
    WfbridgeError,
)
from .freeform.nurbs import NurbsCurve, NurbsSurface
from .model import (
    Attribute,
    Call,
    Comment,
    Connect,
    Connection,
    Csh,
    Curve,
    Curve2D,
    Document,
    FreeformAttrs,
    FreeformElement,
    Legacy,
    Loop,
    Parm,
    Piece,
    PolygonData,
    Raw,
    RawStatement,
    SpecialPoints,
    State,
    SupersededElement,
    Surface,
)
from .reader import loads, loads_lenient, read, read_lenient
from .upgrade import upgrade
from .writer import dumps, write

__all__ = [
    "__version__", "check", "dumps", "loads", "loads_lenient", "read", "read_lenient",
    "upgrade", "write",
    "Attribute", "Call", "Code", "Comment", "Connect", "Connection", "ConversionError", "Csh",
    "Curve", "Curve2D", "Diagnostic", "Document", "FreeformAttrs", "FreeformElement",
    "FreeformError", "Legacy", "Location", "Loop", "MissingExtraError", "NurbsCurve",
    "NurbsSurface", "ObjFileError",
    "ObjReferenceError", "ObjSecurityError", "ObjSyntaxError", "Parm", "Piece", "PolygonData",
    "Raw", "RawStatement", "Report", "Severity", "SpecialPoints", "State", "SupersededElement",
    "Surface", "WfbridgeError",
]
