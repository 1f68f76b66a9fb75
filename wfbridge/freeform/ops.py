"""Old home of the shared numerics, kept so existing imports work.

Homogeneous coordinates and gathering are in :mod:`wfbridge.freeform.homogeneous`,
knot insertion and restriction in :mod:`wfbridge.freeform.knots`. Errors are built
with :func:`wfbridge.diagnostics.make_error`.
"""

from __future__ import annotations

from functools import partial

from ..diagnostics import FreeformError, make_error
from ..limits import DEFAULT_LIMITS
from .homogeneous import (
    as_params,
    as_surface_params,
    cartesian,
    curve_combine,
    homogeneous,
    project,
    project_deriv,
    surface_combine,
)
from .knots import insert_knot, restrict_axis
from .knots import snap as _snap

#: Deprecated alias of ``Limits.gather_budget`` (``wfbridge.limits``).
GATHER_BUDGET = DEFAULT_LIMITS.gather_budget

#: Deprecated: ``make_error(code, message, cls=FreeformError)``.
fail = partial(make_error, cls=FreeformError)

__all__ = [
    "GATHER_BUDGET",
    "_snap",
    "as_params",
    "as_surface_params",
    "cartesian",
    "curve_combine",
    "fail",
    "homogeneous",
    "insert_knot",
    "project",
    "project_deriv",
    "restrict_axis",
    "surface_combine",
]
