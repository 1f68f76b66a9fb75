"""The state of one surface's tessellation, handed from step to step."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wfbridge.diagnostics import Code, Location, Report
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

from .techniques import Technique


@dataclass
class SurfaceJob:
    """One ``surf`` being tessellated.

    Attributes:
        surface: the element; ``doc`` its document; ``geom`` its evaluable surface.
        location: where diagnostics point (the surface's line, ``element="surf 3"``).
        stech, ctech: the techniques in use (capped); ``explicit_ctech`` says the ctech
            was given or in force (else it follows the stech).
        uv_scale: the ``cparmb`` parameter lengths (u, v); ``extra_len`` the ``cspace``
            length that the boundary curves must also meet.
        capped: a curve sampling hit its point budget.
        budget: the document's :class:`~.budget.Budget` (its deadline is checked between
            refinement steps), or None.
        evaluator: the surface's fast evaluator
            (:class:`wfbridge.freeform.tensor.SurfaceEvaluator`).
        jumps: (u values, v values) of the jump lines (taylor / bmatrix segments that do
            not join), from :func:`~.jumps.surface_jumps`.
        stops: the limits (``Limits`` field names) that stopped a refinement early.
    """

    surface: Any
    doc: Any
    geom: Any
    location: Location
    stech: Technique
    ctech: Technique
    explicit_ctech: bool
    report: Report | None
    tol: Tolerance = DEFAULT
    limits: Limits = DEFAULT_LIMITS
    uv_scale: tuple[float, float] | None = None
    extra_len: float | None = None
    capped: bool = False
    budget: Any = None
    evaluator: Any = None
    jumps: tuple = (np.zeros(0), np.zeros(0))
    stops: list = field(default_factory=list)

    def check_time(self) -> None:
        """Raise MESH_BUDGET_EXCEEDED when the document's seconds are spent (a
        :class:`~.budget.Budget` deadline; nothing without a budget)."""
        if self.budget is not None:
            self.budget.check_time(self.location)

    def warn(self, code, message: str, location: Location | None = None) -> None:
        """A warning at the surface (or ``location``), when there is a report."""
        if self.report is not None:
            self.report.warning(code, message, location or self.location)

    def stopped(self, message: str, limit: str) -> None:
        """A refinement stopped at ``Limits.<limit>``: warn (naming the limit and its
        value) and remember it, so that the finished mesh reports what it reached."""
        self.stops.append(limit)
        self.warn(Code.MESH_TESSELLATION_FAILED,
                  f"{message} (Limits.{limit} = {getattr(self.limits, limit):,})")

    def at(self, item) -> Location:
        """The location of a body statement (a ``trim``, ``hole``, ``scrv``) of the surface,
        named by the surface's element."""
        loc = getattr(item, "location", None)
        if not isinstance(loc, Location):
            return self.location
        return Location(loc.path, loc.line, loc.col, self.location.element)
