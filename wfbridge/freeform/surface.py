"""Free-form surfaces (``surf``): tensor products of two directions (docs/reference.md 5.8)."""

from __future__ import annotations

import numpy as np

from ..diagnostics import Code
from ..nurbs import NurbsSurface
from .basis import Direction
from .checks import Problem, check_direction, check_range
from .convert import direction_poles
from .curve import _validate_range, raise_first
from .ops import (
    as_surface_params,
    cartesian,
    fail,
    homogeneous,
    restrict_axis,
    surface_combine,
)


def _grid(name: str, arr, shape2: tuple[int, int], last: tuple[int, ...] | None) -> np.ndarray:
    try:
        a = np.array(arr, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise fail(Code.BAD_NUMBER, f"{name} are not numeric: {exc}") from None
    ok = a.shape[:2] == shape2 and (a.ndim == 2 if last is None else a.ndim == 3)
    if ok and last is not None:
        ok = a.shape[2] in last
    if not ok:
        raise fail(Code.COUNT_MISMATCH, f"{name} have shape {a.shape}, expected {shape2} grid")
    if not np.all(np.isfinite(a)):
        raise fail(Code.BAD_NUMBER, f"{name} must be finite")
    return a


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
        texcoords: optional (nu, nv, k) texture vertices (k = 1..3) interpolated with the
            same non-rational basis.
        normals: optional (nu, nv, 3) vertex normals, likewise.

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
    ):
        try:
            pts = np.array(points, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise fail(Code.BAD_NUMBER, f"control points are not numeric: {exc}") from None
        if pts.ndim != 3 or pts.shape[2] != 3:
            raise fail(
                Code.COUNT_MISMATCH,
                f"surface control points must be (nu, nv, 3), got shape {pts.shape}",
            )
        if not np.all(np.isfinite(pts)):
            raise fail(Code.BAD_NUMBER, "control points must be finite")
        nu, nv = pts.shape[:2]
        raise_first(check_direction(direction_u, nu), "surface, u direction")
        raise_first(check_direction(direction_v, nv), "surface, v direction")
        self.direction_u = direction_u
        self.direction_v = direction_v
        self.points = pts
        self.weights = None if weights is None else _grid("weights", weights, (nu, nv), None)
        self.range = _validate_range(range, 4)
        self.texcoords = (
            None if texcoords is None else _grid("texture vertices", texcoords, (nu, nv), (1, 2, 3))
        )
        self.normals_data = (
            None if normals is None else _grid("normals", normals, (nu, nv), (3,))
        )
        self._h = homogeneous(pts, self.weights)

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
        return self.direction_u.segment_breaks((s0, s1)), self.direction_v.segment_breaks((t0, t1))

    def check(self) -> list[Problem]:
        """Everything section 4 says about this surface: both directions, range, weights."""
        nu, nv = self.points.shape[:2]
        s0, s1, t0, t1 = self.range
        out = check_direction(self.direction_u, nu) + check_direction(self.direction_v, nv)
        out += check_range(self.direction_u, s0, s1) + check_range(self.direction_v, t0, t1)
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
        (a,) = surface_combine(self._h, fu, [bu], fv, [bv])
        if not self.rational:
            return a
        return a[:, :3] / a[:, 3:]

    def derivatives(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, Su, Sv), each (m, 3), derivatives with respect to the global parameters."""
        u, v = self._params(u, v)
        fu, bu, dbu = self.direction_u.basis(u, deriv=True)
        fv, bv, dbv = self.direction_v.basis(v, deriv=True)
        a, au, av = surface_combine(self._h, fu, [bu, dbu, bu], fv, [bv, bv, dbv])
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
        (a,) = surface_combine(data, fu, [bu], fv, [bv])
        return a

    def texture(self, u, v) -> np.ndarray:
        """Texture coordinates (m, 3): T(u, v) = sum t_ij N_i(u) N_j(v) with the same,
        never rational, basis when texture vertices were given, else (u, v, 0)."""
        u, v = self._params(u, v)
        if self.texcoords is None:
            return np.stack([u, v, np.zeros_like(u)], axis=1)
        return _pad3(self._interpolate(self.texcoords, u, v))

    def vertex_normals(self, u, v) -> np.ndarray:
        """Unit shading normals (m, 3): Q(u, v) = sum q_ij N_i(u) N_j(v) normalised when
        normals were given, else the true normals."""
        u, v = self._params(u, v)
        if self.normals_data is None:
            return self.normals(u, v)
        return _unit(self._interpolate(self.normals_data, u, v))

    # -- conversion ------------------------------------------------------------------

    def to_nurbs(self, restrict: bool = False) -> NurbsSurface:
        """The exact B-spline form in the original global parameters.

        Args:
            restrict: cut the result exactly to (s0, s1, t0, t1) by knot insertion.

        Returns:
            NurbsSurface with ``range`` = this surface's range.
        """
        ku, h = direction_poles(self.direction_u, self._h, axis=0)
        kv, h = direction_poles(self.direction_v, h, axis=1)
        du, dv = self.degrees
        if restrict:
            s0, s1, t0, t1 = self.range
            ku, h = restrict_axis(ku, h, du, s0, s1)
            kv, ht = restrict_axis(kv, np.swapaxes(h, 0, 1), dv, t0, t1)
            h = np.swapaxes(ht, 0, 1)
        poles, w = cartesian(np.ascontiguousarray(h), self.rational)
        return NurbsSurface(du, dv, ku, kv, poles, w, tuple(float(x) for x in self.range))
