"""The approximation techniques: parsing, defaults, and bounds on what a file may ask for.

``ctech`` (curves) and ``stech`` (surfaces) as docs/reference.md section 6 defines them;
the ``[wfbridge]`` defaults and caps are in docs/mesh.md.
"""

from __future__ import annotations

import math

import numpy as np

from wfbridge.diagnostics import Code, Location, Report
from wfbridge.limits import DEFAULT_LIMITS, Limits
from wfbridge.tolerance import DEFAULT, Tolerance

#: Relative chord tolerance of the default technique (times the bounding-box diagonal
#: of the element's control points) and its angle in degrees (Tolerance defaults).
DEFAULT_RELATIVE_DISTANCE = DEFAULT.default_chord
DEFAULT_ANGLE = DEFAULT.default_angle

#: Safety limits for data from strangers (aliases of the wfbridge.limits defaults).
MAX_CURVE_POINTS = DEFAULT_LIMITS.max_curve_points
MAX_SURFACE_POINTS = DEFAULT_LIMITS.max_surface_points
MAX_REFINE_PASSES = DEFAULT_LIMITS.max_refine_passes
MAX_QUADTREE_DEPTH = DEFAULT_LIMITS.max_quadtree_depth
MAX_QUADTREE_LEAVES = DEFAULT_LIMITS.max_quadtree_leaves
#: Bounds on what a technique may ask for (values from the file are capped to these,
#: with a MESH_TESSELLATION_FAILED warning): samples per curve and grid lines per
#: surface direction of the parametric techniques, and the finest distance of
#: ``cspace`` / ``curv`` relative to the element's bounding-box diagonal.
MAX_TECH_CURVE_POINTS = DEFAULT_LIMITS.max_tech_curve_points
MAX_TECH_GRID_LINES = DEFAULT_LIMITS.max_tech_grid_lines
MIN_RELATIVE_SPACE = DEFAULT_LIMITS.min_relative_space
MIN_RELATIVE_CHORD = DEFAULT_LIMITS.min_relative_chord
MIN_ANGLE = DEFAULT_LIMITS.min_angle

STECH_ARGS = {"cparma": 2, "cparmb": 1, "cspace": 1, "curv": 2}
CTECH_ARGS = {"cparm": 1, "cspace": 1, "curv": 2}

#: A technique as the document model holds it: ``("cparma", 2.0, 2.0)``.
Technique = tuple


def parse_technique(value, kind: str = "stech") -> Technique | None:
    """A technique as the tuple the document model uses.

    Args:
        value: ``"cparma 2 2"``, ``["cparma", 2, 2]``, ``("curv", 0.1, 10)`` or None.
        kind: ``"stech"`` or ``"ctech"``.

    Returns:
        ``("cparma", 2.0, 2.0)`` style tuple, or None for None.

    Raises:
        ValueError: unknown technique name or wrong number of values.
    """
    if value is None:
        return None
    if isinstance(value, str):
        parts: list = value.replace(",", " ").split()
    else:
        parts = list(value)
    if not parts:
        raise ValueError(f"empty {kind}")
    name = str(parts[0])
    table = STECH_ARGS if kind == "stech" else CTECH_ARGS
    if name not in table:
        raise ValueError(f"unknown {kind} {name!r}; one of {', '.join(table)}")
    if len(parts) - 1 != table[name]:
        raise ValueError(f"{kind} {name} takes {table[name]} value(s), got {len(parts) - 1}")
    try:
        nums = tuple(float(x) for x in parts[1:])
    except (TypeError, ValueError):
        raise ValueError(f"{kind} {name}: values must be numbers: {parts[1:]}") from None
    if any(not math.isfinite(x) or x < 0 for x in nums):
        raise ValueError(f"{kind} {name}: values must be finite and >= 0: {nums}")
    if name in ("cspace", "curv") and nums[0] <= 0:
        raise ValueError(f"{kind} {name}: the distance must be > 0")
    return (name, *nums)


def bbox_diagonal(points: np.ndarray) -> float:
    """The diagonal of the bounding box of the finite rows of ``points`` (1 when empty),
    computed scaled so that huge coordinates do not overflow."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return 1.0
    ext = pts.max(axis=0) - pts.min(axis=0)
    m = float(np.max(np.abs(ext)))
    if not m > 0 or not math.isfinite(m):
        return 1.0 if not m > 0 else float(np.finfo(np.float64).max)
    d = m * float(np.linalg.norm(ext / m))  # scaled: no overflow for huge coordinates
    return d if math.isfinite(d) and d > 0 else m


def cap_technique(tech: Technique, kind: str, diag: float, nseg: int, degree: int,
                  report: Report | None, location: Location | None,
                  limits: Limits = DEFAULT_LIMITS) -> Technique:
    """``tech`` with its values bounded so that one element never asks for more than
    ``limits.max_tech_curve_points`` samples per curve (``max_tech_grid_lines`` per
    surface direction) or distances finer than ``min_relative_* x diag``; a warning says
    when it was capped."""
    name = tech[0]
    vals = list(tech[1:])
    nseg = max(1, int(nseg))
    degree = max(1, int(degree))
    limit = limits.max_tech_curve_points if kind == "ctech" else limits.max_tech_grid_lines
    if name == "cparmb":
        limit //= 4   # edge-length refinement: several points per grid cell
    if name in ("cparm", "cparma", "cparmb"):
        top = max(1.0, limit / (nseg * degree))
        vals = [min(x, top) for x in vals]
    elif name == "cspace":
        vals[0] = max(vals[0], limits.min_relative_space * diag)
    elif name == "curv":
        vals[0] = max(vals[0], limits.min_relative_chord * diag)
        vals[1] = max(vals[1], limits.min_angle)
    capped = (name, *vals)
    if capped != tuple(tech) and report is not None:
        report.warning(Code.MESH_TESSELLATION_FAILED,
                       f"{kind} {name} {' '.join(f'{x:g}' for x in tech[1:])} asks for too fine a "
                       f"tessellation; capped to {kind} {name} "
                       f"{' '.join(f'{x:g}' for x in vals)}", location or Location())
    return capped


def default_stech(points: np.ndarray, tol: Tolerance = DEFAULT) -> Technique:
    """The ``[wfbridge]`` default stech: ``curv`` relative to the control points' size."""
    return ("curv", tol.default_chord * bbox_diagonal(points), tol.default_angle)


def ctech_from_stech(stech: Technique) -> Technique:
    """The ctech used for a surface's curves when no ctech is in force: it follows the stech."""
    name = stech[0]
    if name == "cparma":
        return ("cparm", max(1.0, stech[1], stech[2]))
    if name == "cparmb":
        return ("cparm", max(1.0, stech[1]))
    if name == "cspace":
        return ("cspace", stech[1])
    return ("curv", stech[1], stech[2])


def surface_techniques(surface, geom, stech, ctech, default_stech_, default_ctech,
                       tol: Tolerance = DEFAULT) -> tuple[Technique, Technique, bool]:
    """(stech, ctech, explicit ctech?) of a surface: the override, else the technique in
    force at the surface, else the default; the ctech follows the stech unless one is
    given or in force.

    Raises:
        ValueError: a technique is not valid.
    """
    stech_t = parse_technique(parse_technique(stech, "stech") or surface.state.stech
                              or parse_technique(default_stech_, "stech")
                              or default_stech(geom.points, tol), "stech")
    assert stech_t is not None
    explicit = parse_technique(ctech, "ctech") or surface.state.ctech
    ctech_t = parse_technique(explicit, "ctech") if explicit else (
        parse_technique(default_ctech, "ctech") or ctech_from_stech(stech_t))
    assert ctech_t is not None
    return stech_t, ctech_t, bool(explicit)


def patch_counts(geom) -> tuple[int, int]:
    """(segments in the direction with more of them, highest degree) of a surface."""
    ub, vb = geom.patches
    return max(len(ub), len(vb)) - 1, max(geom.degrees)


def cap_surface_techniques(stech: Technique, ctech: Technique, geom, report: Report | None,
                           location: Location | None, explicit_ctech: bool,
                           limits: Limits = DEFAULT_LIMITS) -> tuple[Technique, Technique]:
    """Both techniques of a surface bounded; a ctech that follows the stech is capped with
    it (one warning, the stech's)."""
    diag = bbox_diagonal(geom.points)
    nseg, deg = patch_counts(geom)
    stech = cap_technique(stech, "stech", diag, nseg, deg, report, location, limits)
    ctech = cap_technique(ctech, "ctech", diag, nseg, deg,
                          report if explicit_ctech else None, location, limits)
    return stech, ctech


__all__ = [
    "DEFAULT_ANGLE", "DEFAULT_RELATIVE_DISTANCE", "MAX_CURVE_POINTS", "MAX_QUADTREE_DEPTH",
    "MAX_QUADTREE_LEAVES", "MAX_REFINE_PASSES", "MAX_SURFACE_POINTS", "MAX_TECH_CURVE_POINTS",
    "MAX_TECH_GRID_LINES", "MIN_ANGLE", "MIN_RELATIVE_CHORD", "MIN_RELATIVE_SPACE",
    "Technique", "parse_technique",
]
