"""The options of a document's tessellation, in one object."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .techniques import Technique, parse_technique


@dataclass(frozen=True)
class TessellateOptions:
    """How :func:`tessellate_document` (and :func:`tessellate`, :func:`tessellate_file`)
    tessellate a document. The techniques are given as a string (``"cparma 2 2"``) or a
    tuple and kept as tuples (see :func:`parse_technique`).

    Attributes:
        stech, ctech: override the techniques of the file (for every element).
        default_stech, default_ctech: used where the file sets none.
        triangulate: split polygon faces with more than three corners into triangles.
        merge: weld seams of surfaces joined by ``con`` or in one merging group.
        curves: tessellate ``curv`` elements into ``l`` polylines.
        tol, limits: the tolerances and budgets (mesh sections).

    Raises:
        ValueError: a technique is not valid.
    """

    stech: Technique | None = None
    ctech: Technique | None = None
    default_stech: Technique | None = None
    default_ctech: Technique | None = None
    triangulate: bool = False
    merge: bool = True
    curves: bool = True
    tol: Tolerance = DEFAULT
    limits: Limits = DEFAULT_LIMITS

    def __post_init__(self) -> None:
        for name in ("stech", "ctech", "default_stech", "default_ctech"):
            kind = "stech" if name.endswith("stech") else "ctech"
            object.__setattr__(self, name, parse_technique(getattr(self, name), kind))

    @classmethod
    def of(cls, options: TessellateOptions | None = None, **keywords) -> TessellateOptions:
        """``options`` (default: the defaults) with the given fields replaced; a keyword
        that is no field is a TypeError, as for a function's keywords."""
        base = options if options is not None else cls()
        return dataclasses.replace(base, **keywords) if keywords else base
