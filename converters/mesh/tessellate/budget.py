"""The whole document's budget: points, triangles and seconds over every element.

Per-element caps (``Limits.max_surface_points`` ...) bound one ``surf``; a file of many
small elements could still ask for hours of work. :class:`Budget` is made once per
:func:`tessellate_document` from ``Limits.max_document_points``,
``max_document_triangles`` and ``max_document_seconds``:

* before the work, each surface gets its share of the points and triangles left
  (:meth:`Budget.limits_for`): its per-surface caps are lowered to the share, so that
  no surface can take what the others need (a warning names the limit when a
  surface's technique is cut by it);
* a monotonic deadline is checked between surfaces and curves and between the
  refinement steps of one surface (:meth:`Budget.check_time`);
* what each element made is charged (:meth:`Budget.charge`); an element that would
  go over is left out before it is built, with a located MESH_BUDGET_EXCEEDED error
  that names the field and how to raise it.
"""

from __future__ import annotations

import dataclasses
import math
import time

from wfbridge.diagnostics import Code, ConversionError, Location, make_error
from wfbridge.limits import Limits

_RAISE = "raise it with dataclasses.replace(wfbridge.limits.DEFAULT_LIMITS, {field}=...)"


class Budget:
    """What is left of a document's points, triangles and seconds."""

    def __init__(self, limits: Limits, elements: int = 1):
        self.limits = limits
        self.points = 0
        self.triangles = 0
        self.elements_left = max(1, int(elements))
        self.deadline = time.monotonic() + float(limits.max_document_seconds)
        self.spent: str | None = None     # the field that ran out

    def exceeded(self, field: str, message: str, location: Location) -> ConversionError:
        """The MESH_BUDGET_EXCEEDED error naming ``field`` (and remember it ran out)."""
        self.spent = field
        value = getattr(self.limits, field)
        err = make_error(Code.MESH_BUDGET_EXCEEDED,
                         f"{message}: over the document's budget Limits.{field} = {value:,}; "
                         + _RAISE.format(field=field), location, cls=ConversionError)
        assert isinstance(err, ConversionError)
        return err

    def out_of_time(self, until: float | None = None) -> bool:
        """The document's seconds are spent (or the moment ``until``, when given)."""
        return time.monotonic() > (self.deadline if until is None else until)

    def part(self, fraction: float) -> float:
        """A moment ``fraction`` of the way from now to the deadline: a stage that others
        follow (the seams, before welding and writing) stops there."""
        now = time.monotonic()
        return now + max(0.0, self.deadline - now) * fraction

    def check_time(self, location: Location) -> None:
        """Raise MESH_BUDGET_EXCEEDED when the document's seconds are spent."""
        if self.spent == "max_document_seconds" or time.monotonic() > self.deadline:
            raise self.exceeded("max_document_seconds", "the tessellation took "
                                f"more than {self.limits.max_document_seconds:g} s",
                                location)

    def check_left(self, location: Location) -> None:
        """Raise when the points or triangles are spent, or the time is up."""
        self.check_time(location)
        if self.points >= self.limits.max_document_points:
            raise self.exceeded("max_document_points", "the document's "
                                "points are spent", location)
        if self.triangles >= self.limits.max_document_triangles:
            raise self.exceeded("max_document_triangles", "the document's "
                                "triangles are spent", location)

    def share(self) -> tuple[int, int]:
        """(points, triangles) the next element may use: an equal share of what is left
        among the elements still to come."""
        lim = self.limits
        pts = max(0, lim.max_document_points - self.points) // self.elements_left
        tri = max(0, lim.max_document_triangles - self.triangles) // self.elements_left
        return max(4, pts), max(2, tri)

    def limits_for(self, limits: Limits) -> tuple[Limits, str | None]:
        """The per-surface limits lowered to this surface's share, and the name of the
        document field that lowered them (None when the share is not the bound)."""
        pts, tri = self.share()
        cap = min(pts, tri // 2)
        if cap >= limits.max_surface_points:
            return limits, None
        field = "max_document_points" if pts <= tri // 2 else "max_document_triangles"
        lines = max(2, math.isqrt(cap))
        return dataclasses.replace(
            limits, max_surface_points=cap,
            max_quadtree_leaves=max(1, min(limits.max_quadtree_leaves, cap)),
            max_tech_grid_lines=max(1, min(limits.max_tech_grid_lines, lines - 1)),
            max_tech_curve_points=max(2, min(limits.max_tech_curve_points, cap // 4)),
        ), field

    def charge(self, points: int, triangles: int, location: Location) -> None:
        """Count what an element made; raise (the element is left out) when it goes over."""
        self.elements_left = max(1, self.elements_left - 1)
        lim = self.limits
        if self.points + points > lim.max_document_points:
            raise self.exceeded("max_document_points",
                                f"its {points:,} points would make "
                                f"{self.points + points:,}", location)
        if self.triangles + triangles > lim.max_document_triangles:
            raise self.exceeded("max_document_triangles",
                                f"its {triangles:,} triangles would make "
                                f"{self.triangles + triangles:,}", location)
        self.points += points
        self.triangles += triangles
