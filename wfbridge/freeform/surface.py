"""Free-form surfaces (``surf``): tensor products of two directions (docs/reference.md 5.8)."""

from __future__ import annotations

import numpy as np

from ..diagnostics import NOWHERE, Code, Location
from ..limits import DEFAULT_LIMITS, Limits
from ..tolerance import DEFAULT, Tolerance
from .basis import Direction
from .checks import Problem, check_direction, check_range
from .convert import direction_poles
from .homogeneous import as_surface_params, cartesian, homogeneous, surface_combine
from .knots import restrict_axis
from .nurbs import NurbsSurface
from .validate import grid, raise_first, range_values, surface_points

#: Old private name of :func:`wfbridge.freeform.validate.grid`, kept for imports.
_grid = grid


def _pad3(a: np.ndarray) -> np.ndarray:
    if a.shape[-1] == 3:
        return a
    pad = np.zeros(a.shape[:-1] + (3 - a.shape[-1],))
    return np.concatenate([a, pad], axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows normalised; rows of zero length stay zero."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(n > 0, v / n, 0.0)
    return out


class FreeformSurface:
    """A free-form surface of any OBJ type, rational when ``weights`` is not None.

    Args:
        direction_u, direction_v: the two parameter directions (each its own type rule;
            a bmatrix surface may have different degree, matrix and step in u and v).
        points: (nu, nv, 3) control points, ``points[i, j]`` with i along u, j along v.
            (``surf`` lists u fastest: ``flat.reshape(nv, nu, 3).transpose(1, 0, 2)``.)
        weights: (nu, nv) or None.
        range: (s0, s1, t0, t1) in global parameters.
        control_texcoords: optional (nu, nv, k) texture vertices (k = 1..3), one per
            control point, interpolated with the same non-rational basis (``texture()``).
        control_normals: optional (nu, nv, 3) vertex normals, one per control point,
            likewise (``vertex_normals()``; ``normals()`` are the true normals).
        texcoords, normals: deprecated names of ``control_texcoords`` and
            ``control_normals`` (the attributes ``texcoords`` and ``normals_data`` stay
            as read-only aliases).
        tol: the tolerances of the checks, segment breaks and conversion.
        limits: the bounds of the checks (``max_degree``) and of evaluation
            (``gather_budget``).
        location: where the element is, carried by every error it raises.

    Raises:
        FreeformError: inconsistent directions and points (the error's ``code``).
    """

    def __init__(
        self,
        direction_u: Direction,
        direction_v: Direction,
        points: np.ndarray,
        weights: np.ndarray | None,
        range: tuple[float, float, float, float],  # noqa: A002
        texcoords: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        *,
        control_texcoords: np.ndarray | None = None,
        control_normals: np.ndarray | None = None,
        tol: Tolerance = DEFAULT,
        limits: Limits = DEFAULT_LIMITS,
        location: Location = NOWHERE,
    ):
        if control_texcoords is None:
            control_texcoords = texcoords
        if control_normals is None:
            control_normals = normals
        pts = surface_points(points, location)
        nu, nv = pts.shape[:2]
        raise_first(check_direction(direction_u, nu, tol, limits), "surface, u direction",
                    location)
        raise_first(check_direction(direction_v, nv, tol, limits), "surface, v direction",
                    location)
        self.direction_u = direction_u
        self.direction_v = direction_v
        self.points = pts
        self.weights = None if weights is None else grid("weights", weights, (nu, nv), None,
                                                         location)
        self.range = range_values(range, 4, location)
        self.tol = tol
        self.limits = limits
        self.location = location
        self.control_texcoords = (
            None if control_texcoords is None
            else grid("texture vertices", control_texcoords, (nu, nv), (1, 2, 3), location)
        )
        self.control_normals = (
            None if control_normals is None
            else grid("normals", control_normals, (nu, nv), (3,), location)
        )
        self._h = homogeneous(pts, self.weights)

    @property
    def texcoords(self) -> np.ndarray | None:
        """Deprecated name of :attr:`control_texcoords`."""
        return self.control_texcoords

    @property
    def normals_data(self) -> np.ndarray | None:
        """Deprecated name of :attr:`control_normals`."""
        return self.control_normals

    def __repr__(self) -> str:
        return (
            f"FreeformSurface(u={self.direction_u!r}, v={self.direction_v!r}, "
            f"points={self.points.shape[:2]}, rational={self.rational}, range={self.range})"
        )

    @property
    def rational(self) -> bool:
        return self.weights is not None

    @property
    def degrees(self) -> tuple[int, int]:
        return int(self.direction_u.degree), int(self.direction_v.degree)

    @property
    def patches(self) -> tuple[np.ndarray, np.ndarray]:
        """(u breaks, v breaks): segment breaks of both directions within the range."""
        s0, s1, t0, t1 = self.range
        return (self.direction_u.segment_breaks((s0, s1), self.tol),
                self.direction_v.segment_breaks((t0, t1), self.tol))

    def check(self) -> list[Problem]:
        """Everything section 4 says about this surface: both directions, range, weights."""
        nu, nv = self.points.shape[:2]
        s0, s1, t0, t1 = self.range
        out = (check_direction(self.direction_u, nu, self.tol, self.limits)
               + check_direction(self.direction_v, nv, self.tol, self.limits))
        out += (check_range(self.direction_u, s0, s1, self.tol)
                + check_range(self.direction_v, t0, t1, self.tol))
        if self.weights is not None and np.any(self.weights <= 0):
            out.append((Code.WEIGHT_NONPOSITIVE, "zero or negative weights"))
        return out

    # -- evaluation ------------------------------------------------------------------

    def _params(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        return as_surface_params(u, v)

    def evaluate(self, u, v) -> np.ndarray:
        """Points at global parameters (u, v) (same shape, flattened): (m, 3)."""
        u, v = self._params(u, v)
        fu, bu = self.direction_u.basis(u)
        fv, bv = self.direction_v.basis(v)
        (a,) = surface_combine(self._h, fu, [bu], fv, [bv], self.limits)
        if not self.rational:
            return a
        return a[:, :3] / a[:, 3:]

    def derivatives(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, Su, Sv), each (m, 3), derivatives with respect to the global parameters."""
        u, v = self._params(u, v)
        fu, bu, dbu = self.direction_u.basis(u, deriv=True)
        fv, bv, dbv = self.direction_v.basis(v, deriv=True)
        a, au, av = surface_combine(self._h, fu, [bu, dbu, bu], fv, [bv, bv, dbv],
                                     self.limits)
        if not self.rational:
            return a, au, av
        w = a[:, 3:]
        p = a[:, :3] / w
        su = (au[:, :3] - p * au[:, 3:]) / w
        sv = (av[:, :3] - p * av[:, 3:]) / w
        return p, su, sv

    def normals(self, u, v) -> np.ndarray:
        """Unit normals Su x Sv / |Su x Sv| (zero where the surface is degenerate)."""
        _, su, sv = self.derivatives(u, v)
        return _unit(np.cross(su, sv))

    def _interpolate(self, data: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        fu, bu = self.direction_u.basis(u)
        fv, bv = self.direction_v.basis(v)
        (a,) = surface_combine(data, fu, [bu], fv, [bv], self.limits)
        return a

    def texture(self, u, v) -> np.ndarray:
        """Texture coordinates (m, 3): T(u, v) = sum t_ij N_i(u) N_j(v) with the same,
        never rational, basis when texture vertices were given, else (u, v, 0)."""
        u, v = self._params(u, v)
        if self.control_texcoords is None:
            return np.stack([u, v, np.zeros_like(u)], axis=1)
        return _pad3(self._interpolate(self.control_texcoords, u, v))

    def vertex_normals(self, u, v) -> np.ndarray:
        """Unit shading normals (m, 3): Q(u, v) = sum q_ij N_i(u) N_j(v) normalised when
        normals were given, else the true normals."""
        u, v = self._params(u, v)
        if self.control_normals is None:
            return self.normals(u, v)
        return _unit(self._interpolate(self.control_normals, u, v))

    # -- conversion ------------------------------------------------------------------

    def to_nurbs(self, restrict: bool = False) -> NurbsSurface:
        """The exact B-spline form in the original global parameters.

        Args:
            restrict: cut the result exactly to (s0, s1, t0, t1) by knot insertion.

        Returns:
            NurbsSurface with ``range`` = this surface's range.
        """
        ku, h = direction_poles(self.direction_u, self._h, axis=0, tol=self.tol)
        kv, h = direction_poles(self.direction_v, h, axis=1, tol=self.tol)
        du, dv = self.degrees
        if restrict:
            s0, s1, t0, t1 = self.range
            ku, h = restrict_axis(ku, h, du, s0, s1, self.tol)
            kv, ht = restrict_axis(kv, np.swapaxes(h, 0, 1), dv, t0, t1, self.tol)
            h = np.swapaxes(ht, 0, 1)
        poles, w = cartesian(np.ascontiguousarray(h), self.rational)
        s0, s1, t0, t1 = (float(x) for x in self.range)
        return NurbsSurface(du, dv, ku, kv, poles, w, (s0, s1, t0, t1))
