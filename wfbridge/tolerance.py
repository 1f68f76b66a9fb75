"""One tolerance object for the whole project (trimesh's ``ToleranceMesh``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerance:
    """Every tolerance wfbridge uses, in one place.

    Attributes:
        knot: two knots closer than ``knot * max(1, |span of the knot vector|)``
            are one knot of higher multiplicity.
        closure: trim loop pieces must join within ``closure * size`` where
            size is the diagonal of the surface's parameter range.
        confusion: OCCT confusion (model units), used for edges and vertices.
        merge: default merge resolution for sewing when no ``mg`` gives one.
        strict: tests turn this on to make near-misses errors.
    """

    knot: float = 1e-10
    closure: float = 1e-6
    confusion: float = 1e-7
    merge: float = 1e-6
    strict: bool = False


DEFAULT = Tolerance()

# Hard bounds for data from strangers (see docs/format.md, "Limits").
MAX_DEGREE = 20
MAX_CALL_DEPTH = 16
MAX_STATEMENT_ARGS = 10_000_000
