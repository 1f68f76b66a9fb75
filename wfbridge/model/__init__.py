"""The typed document model of an OBJ 3.0 file.

A :class:`Document` keeps bulk data (vertices, polygon elements) as numpy arrays and
every statement in file order as ``items`` (see :mod:`wfbridge.model.document`).
All references are resolved to 0-based indices when read (negative ones against the
count at their line); the writer turns them back into canonical positive 1-based
numbers. Documents are built by the reader, or in code with the ``add_*`` and ``set``
methods (:mod:`wfbridge.model.builder`).

Modules: :mod:`~wfbridge.model.state` (State, FreeformAttrs, apply_attribute),
:mod:`~wfbridge.model.items` (statements), :mod:`~wfbridge.model.elements`
(curv/curv2/surf and their bodies), :mod:`~wfbridge.model.polygons` (PolygonData),
:mod:`~wfbridge.model.builder` and :mod:`~wfbridge.model.document`.
"""

from __future__ import annotations

from ..freeform.basis import CSTYPES
from ..keywords import (
    ATTRIBUTE_KEYWORDS,
    FREEFORM_ATTRIBUTES,
    POLYGON_KEYWORDS,
    STATE_ATTRIBUTES,
    VERTEX_KEYWORDS,
)
from .builder import DocumentBuilder
from .document import Document, register_text_writer
from .elements import (
    BodyItem,
    Curve,
    Curve2D,
    Element,
    FreeformElement,
    Loop,
    Parm,
    Piece,
    SpecialPoints,
    Surface,
    expected_points,
)
from .items import (
    Attribute,
    Call,
    Comment,
    Connect,
    Connection,
    Csh,
    Legacy,
    PolygonBlock,
    Raw,
    RawStatement,
    SupersededElement,
    VertexBlock,
)
from .polygons import PolygonData
from .state import (
    DEFAULT_STATE,
    FreeformAttrs,
    State,
    apply_attribute,
    attribute_tokens,
    copy_state,
)

VERTEX_KINDS = VERTEX_KEYWORDS
POLYGON_KINDS = POLYGON_KEYWORDS  # f, fo, l, p (the scanner reads f, l, p only)
ATTRIBUTES = ATTRIBUTE_KEYWORDS

Item = (Comment | RawStatement | Attribute | VertexBlock | PolygonBlock | Call | Csh
        | SupersededElement | Connection | FreeformElement)

__all__ = [
    "ATTRIBUTES", "ATTRIBUTE_KEYWORDS", "CSTYPES", "DEFAULT_STATE", "FREEFORM_ATTRIBUTES",
    "POLYGON_KINDS", "STATE_ATTRIBUTES", "VERTEX_KINDS",
    "Attribute", "BodyItem", "Call", "Comment", "Connect", "Connection", "Csh", "Curve",
    "Curve2D", "Document", "DocumentBuilder", "Element", "FreeformAttrs", "FreeformElement",
    "Item", "Legacy", "Loop", "Parm", "Piece", "PolygonBlock", "PolygonData", "Raw",
    "RawStatement", "SpecialPoints", "State", "SupersededElement", "Surface", "VertexBlock",
    "apply_attribute", "attribute_tokens", "copy_state", "expected_points",
    "register_text_writer",
]
