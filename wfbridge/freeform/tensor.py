"""Fast evaluation of a free-form surface at many points that share parameter values,
and one-sided limits at the segment breaks.

The tessellator asks for points whose u (and v) values repeat: the corners and
midpoints of quadtree cells, the vertices of a triangulation built on them. The basis
functions of each direction are therefore computed once per distinct parameter, and
the tensor product is contracted along the direction with fewer distinct values first
(a table of curves, one per distinct u, evaluated at the v of each point), which is
(p+1) times less work than the full (p+1) x (q+1) gather per point. When the table
would be larger than that gather, the per-point gather of
:func:`~wfbridge.freeform.homogeneous.surface_combine` is used. The values are those of
:meth:`FreeformSurface.evaluate` / :meth:`~FreeformSurface.derivatives` (the same basis,
summed in another order: equal within rounding).

``left_u`` / ``left_v`` (boolean per point) ask for the limit from below at a segment
break (:func:`~wfbridge.freeform.basis.basis_from_below`): the left segment's own end
value where segments do not join (taylor, bmatrix).

Only numpy and the modules below ``surface`` are imported.
"""

from __future__ import annotations

import numpy as np

from ..limits import DEFAULT_LIMITS, Limits
from .basis import Direction, basis_from_below
from .homogeneous import curve_combine, homogeneous, project, project_deriv, surface_combine

__all__ = ["SurfaceEvaluator", "curve_from_below", "direction_table"]


def _distinct(tau: np.ndarray, left: np.ndarray | None):
    """(index per parameter into the distinct values, distinct from above, distinct from
    below): the right-sided values come first in the index."""
    if left is None or not np.any(left):
        uniq, inv = np.unique(tau, return_inverse=True)
        return inv.ravel(), uniq, np.zeros(0)
    left = np.asarray(left, dtype=bool).ravel()
    idx = np.empty(len(tau), dtype=np.int64)
    ur, ir = np.unique(tau[~left], return_inverse=True)
    ul, il = np.unique(tau[left], return_inverse=True)
    idx[~left] = ir.ravel()
    idx[left] = il.ravel() + len(ur)
    return idx, ur, ul


def _table_basis(direction: Direction, distinct, deriv: bool):
    """(first, N[, dN]) of the distinct values (from above, then from below)."""
    _, ur, ul = distinct
    right_b = direction.basis(ur, deriv)
    if len(ul) == 0:
        return right_b
    left_b = basis_from_below(direction, ul, deriv)
    return tuple(np.concatenate([a, b]) for a, b in zip(right_b, left_b, strict=True))


def direction_table(direction: Direction, tau: np.ndarray, left: np.ndarray | None,
                    deriv: bool):
    """(index per parameter into the table, first, N[, dN]) of the distinct (tau, side)
    pairs: the basis is computed once per distinct parameter and side."""
    tau = np.asarray(tau, dtype=np.float64).ravel()
    d = _distinct(tau, left)
    return (d[0], *_table_basis(direction, d, deriv))


def _per_point(direction: Direction, tau: np.ndarray, left, distinct, deriv: bool):
    """(first, N[, dN]) per parameter: computed directly when no point asks for a limit
    from below, else gathered from the table of distinct values."""
    if left is None or not np.any(left):
        return direction.basis(tau, deriv)
    table = _table_basis(direction, distinct, deriv)
    return tuple(x[distinct[0]] for x in table)


class SurfaceEvaluator:
    """Evaluation of one :class:`~wfbridge.freeform.FreeformSurface` at many points.

    Args:
        surface: the surface (its directions, points and weights are read once).
        limits: ``gather_budget`` bounds the float64 values of one table or gather.
    """

    def __init__(self, surface, limits: Limits = DEFAULT_LIMITS):
        self.du: Direction = surface.direction_u
        self.dv: Direction = surface.direction_v
        self.rational = surface.weights is not None
        self.h = homogeneous(surface.points, surface.weights)
        self.limits = limits

    def combine(self, data: np.ndarray, u, v, left_u=None, left_v=None,
                deriv: bool = False) -> list[np.ndarray]:
        """[sum N_i(u) M_j(v) data_ij] and, with ``deriv``, the sums with dN and dM:
        the tensor-product sums of control data (nu, nv, c) at the points, each (m, c)."""
        u = np.asarray(u, dtype=np.float64).ravel()
        v = np.asarray(v, dtype=np.float64).ravel()
        m = len(u)
        c = data.shape[-1]
        if m == 0:
            return [np.zeros((0, c)) for _ in range(3 if deriv else 1)]
        du_, dv_ = _distinct(u, left_u), _distinct(v, left_v)
        nu_t, nv_t = len(du_[1]) + len(du_[2]), len(dv_[1]) + len(dv_[2])
        p1, q1 = self.du.degree + 1, self.dv.degree + 1
        nuc, nvc = data.shape[:2]
        # contract along u first (a table of nu_t curves in v), or along v first
        cost_u = nu_t * p1 * nvc + m * q1
        cost_v = nv_t * q1 * nuc + m * p1
        direct = m * p1 * q1
        if min(cost_u, cost_v) >= direct:
            bu = _per_point(self.du, u, left_u, du_, deriv)
            bv = _per_point(self.dv, v, left_v, dv_, deriv)
            nul = [bu[1]] + ([bu[2], bu[1]] if deriv else [])
            nvl = [bv[1]] + ([bv[1], bv[2]] if deriv else [])
            return surface_combine(data, bu[0], nul, bv[0], nvl, self.limits)
        tu = (du_[0], *_table_basis(self.du, du_, deriv))
        tv = (dv_[0], *_table_basis(self.dv, dv_, deriv))
        if cost_u <= cost_v:
            return self._contracted(data, tu, tv, deriv, False)
        out = self._contracted(np.swapaxes(data, 0, 1), tv, tu, deriv, True)
        return out

    def _contracted(self, data: np.ndarray, ta, tb, deriv: bool, swapped: bool
                    ) -> list[np.ndarray]:
        """Contract ``data`` along its first axis with table ``ta`` (one curve per distinct
        value), then along the second at each point with ``tb``."""
        ia, fa, na = ta[0], ta[1], ta[2]
        ib, fb, nb = tb[0], tb[1], tb[2]
        m = len(ia)
        c = data.shape[-1]
        na_list = [na] + ([ta[3]] if deriv else [])
        # the curves: (n_table, nb_ctrl, c) per basis of the first direction
        ka = np.arange(na.shape[1])
        rows = max(1, self.limits.gather_budget // max(1, na.shape[1] * data.shape[1] * c))
        curves = [np.empty((len(fa), data.shape[1], c)) for _ in na_list]
        for s in range(0, len(fa), rows):
            e = min(len(fa), s + rows)
            g = data[fa[s:e, None] + ka]                     # (r, pa, nb_ctrl, c)
            for out, basis in zip(curves, na_list, strict=True):
                out[s:e] = np.einsum("rk,rkjc->rjc", basis[s:e], g, optimize=True)
        kb = np.arange(nb.shape[1])
        # per point: (curve, basis of the second direction) pairs
        pairs = [(0, nb)]
        if deriv:
            da_pair = (1, nb)
            db_pair = (0, tb[3])
            pairs = [(0, nb), db_pair, da_pair] if swapped else [(0, nb), da_pair, db_pair]
        res = [np.empty((m, c)) for _ in pairs]
        nbc = data.shape[1]
        flat = [x.reshape(-1, c) for x in curves]
        chunk = max(1, self.limits.gather_budget // max(1, nb.shape[1] * c))
        for s in range(0, m, chunk):
            e = min(m, s + chunk)
            rows = (ia[s:e] * nbc + fb[ib[s:e]])[:, None] + kb   # (r, pb) rows of flat
            for dst, (ci, basis) in zip(res, pairs, strict=True):
                g = np.take(flat[ci], rows, axis=0)             # (r, pb, c)
                bsel = np.take(basis, ib[s:e], axis=0)
                dst[s:e] = np.einsum("rk,rkc->rc", bsel, g)
        return res

    def evaluate(self, u, v, left_u=None, left_v=None) -> np.ndarray:
        """Points (m, 3), as :meth:`FreeformSurface.evaluate`."""
        (a,) = self.combine(self.h, u, v, left_u, left_v)
        return project(a, self.rational) if self.rational else a

    def derivatives(self, u, v, left_u=None, left_v=None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P, Su, Sv), as :meth:`FreeformSurface.derivatives`."""
        a, au, av = self.combine(self.h, u, v, left_u, left_v, deriv=True)
        if not self.rational:
            return a, au, av
        p, su = project_deriv(a, au, True)
        _, sv = project_deriv(a, av, True)
        return p, su, sv

    def interpolate(self, data: np.ndarray, u, v, left_u=None, left_v=None) -> np.ndarray:
        """sum data_ij N_i(u) M_j(v) with the non-rational basis (texture vertices,
        vertex normals): (m, k)."""
        (a,) = self.combine(np.asarray(data, dtype=np.float64), u, v, left_u, left_v)
        return a


def curve_from_below(curve, t) -> np.ndarray:
    """Points of a :class:`~wfbridge.freeform.FreeformCurve` with the limit from below at
    its segment breaks (the left segment's end value): (m, d)."""
    t = np.asarray(t, dtype=np.float64).ravel()
    first, vals = basis_from_below(curve.direction, t)
    h = homogeneous(curve.points, curve.weights)
    return project(curve_combine(h, first, vals), curve.weights is not None)
