"""The samples of trim pieces for the loop checks, made together.

The loop checks sample each piece (``curv2`` k from u0 to u1) at
``Limits.loop_check_samples`` parameters: ``curves2d[k].geometry().evaluate(us)``.
:class:`PieceSampler` gives the same numbers with less work per piece: the curves
that share their attributes (the same object), parameter vector (its bytes) and
number of control points share one :class:`~wfbridge.freeform.Direction`, one
validation and one basis per parameter pair; their control data are gathered in one
step; each piece's point sums are those of ``FreeformCurve.evaluate`` (the same
``curve_combine`` of the same values). A curve whose data cannot be checked with its
group (not finite, or a direction the checks reject) is made by its own
``geometry()``, which raises the error the loop checks report.
"""

from __future__ import annotations

import math

import numpy as np

from ..freeform import Direction, FreeformCurve, check_direction
from ..freeform.homogeneous import curve_combine, homogeneous, project
from ..freeform.validate import range_values
from ..geometry import stack_alike
from ..model import Curve2D, Surface
from ..tolerance import DEFAULT, Tolerance


class _Group:
    """Curves alike: their direction, valid range and homogeneous control data."""

    __slots__ = ("direction", "range", "rational", "h", "bases")

    def __init__(self, direction: Direction, rng: tuple[float, ...], rational: bool,
                 h: np.ndarray):
        self.direction = direction
        self.range = rng
        self.rational = rational
        self.h = h  # (curves, points, coordinates (+ weight))
        self.bases: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def basis(self, key: tuple, u0: float, u1: float, samples: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(parameters, first, basis values) of a parameter pair, made once (the
        parameters are shared by the pieces: they are read, never changed)."""
        got = self.bases.get(key)
        if got is None:
            us = np.linspace(u0, u1, samples)
            got = self.bases[key] = (us, *self.direction.basis(us))
        return got


def _params_key(u0: float, u1: float) -> tuple:
    """A dict key of a parameter pair that tells 0.0 from -0.0 (linspace keeps the sign)."""
    return (u0, u1, math.copysign(1.0, u0), math.copysign(1.0, u1))


class PieceSampler:
    """Samples of the pieces of ``curves2d`` (see the module docstring).

    Args:
        curves2d: the document's curv2 elements (0-based as the pieces refer to them).
        samples: parameters per piece (``Limits.loop_check_samples``).
    """

    def __init__(self, curves2d: list[Curve2D], samples: int):
        self._curves2d = curves2d
        self._samples = samples
        self._one: dict[int, FreeformCurve] = {}  # curves made by their own geometry()
        self._rows: dict[int, tuple[_Group, int]] = {}  # curves of a group: group, row
        self._points: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    # -- what the loop checks ask -----------------------------------------------------
    def range(self, k: int) -> tuple[float, ...]:
        """curv2 k's valid range (``geometry().range``); raises what ``geometry()``
        raises when the curve cannot be made."""
        got = self._rows.get(k)
        if got is not None:
            return got[0].range
        geom = self._one.get(k)
        if geom is None:
            geom = self._one[k] = self._curves2d[k].geometry()
        return geom.range

    def sample(self, k: int, u0: float, u1: float) -> tuple[np.ndarray, np.ndarray]:
        """(parameters, points): curv2 k at ``samples`` parameters from u0 to u1 (after
        :meth:`range` of k)."""
        key = (k, *_params_key(u0, u1))
        got = self._points.get(key)
        if got is None:
            got = self._points[key] = self._evaluate(k, u0, u1)
        return got

    def _evaluate(self, k: int, u0: float, u1: float) -> tuple[np.ndarray, np.ndarray]:
        row = self._rows.get(k)
        if row is None:
            us = np.linspace(u0, u1, self._samples)
            return us, self._one[k].evaluate(us)
        group, r = row
        us, first, vals = group.basis(_params_key(u0, u1), u0, u1, self._samples)
        return us, project(curve_combine(group.h[r], first, vals), group.rational)

    # -- made together ----------------------------------------------------------------
    def prepare(self, surfaces: list[Surface], good2d: set[int],
                tol: Tolerance = DEFAULT) -> None:
        """Group the consistent curves the loops of ``surfaces`` use (their order of
        first use), check and gather each group's data at once, and sample the pieces
        of each group that share a parameter pair together (those whose parameters
        the loop checks evaluate: within the curve's range, ``tol.parameter``)."""
        groups: dict[tuple, list[int]] = {}
        params: dict[int, list[tuple[float, float]]] = {}
        n = len(self._curves2d)
        for surf in surfaces:
            for loop in surf.loops:
                for piece in loop.pieces:
                    k = piece.curve
                    if not 0 <= k < n or k not in good2d:
                        continue
                    if k not in params:
                        params[k] = []
                        key = self._group_key(self._curves2d[k])
                        if key is not None:
                            groups.setdefault(key, []).append(k)
                    params[k].append((piece.u0, piece.u1))
        for members in groups.values():
            self._make_group(members)
        self._sample_groups(params, tol)

    def _sample_groups(self, params: dict[int, list[tuple[float, float]]],
                       tol: Tolerance) -> None:
        """The pieces of the grouped curves, one basis and one sum for all the pieces
        of a group with the same parameters (the sums of ``curve_combine``, per piece)."""
        jobs: dict[tuple, tuple[_Group, float, float, list[int], list[int]]] = {}
        planned: set[tuple] = set()
        for k, pairs in params.items():
            row = self._rows.get(k)
            if row is None:
                continue
            group, r = row
            lo, hi = group.range
            span = max(abs(hi - lo), 1.0)
            near = tol.parameter * span
            for u0, u1 in pairs:
                if not (lo - near <= u0 <= hi + near and lo - near <= u1 <= hi + near):
                    continue  # reported, not sampled
                key = _params_key(u0, u1)
                if (k, *key) in planned:
                    continue
                planned.add((k, *key))
                job = jobs.setdefault((id(group), *key), (group, u0, u1, [], []))
                job[3].append(r)
                job[4].append(k)
        for job_key, (group, u0, u1, rows, ks) in jobs.items():
            key = job_key[1:]
            us, first, vals = group.basis(key, u0, u1, self._samples)
            idx = first[:, None] + np.arange(vals.shape[1])
            a = np.einsum("mk,pmkc->pmc", vals, group.h[rows][:, idx])
            pts = a[..., :-1] / a[..., -1:] if group.rational else a
            for k, p in zip(ks, pts, strict=True):
                self._points[(k, *key)] = (us, p)

    @staticmethod
    def _group_key(c: Curve2D) -> tuple | None:
        parm = c.parm("u")
        if c.raw is not None or c.doc is None or not isinstance(parm, np.ndarray) or \
                parm.dtype != np.float64 or not isinstance(c.cv, np.ndarray):
            return None
        return (id(c.doc), id(c.attrs), len(c.cv), parm.shape, parm.tobytes())

    def _make_group(self, members: list[int]) -> None:
        first = self._curves2d[members[0]]
        try:
            d = first.direction("u")
            n = len(first.cv)
            if check_direction(d, n):
                return  # geometry() raises it, curve by curve
            rng = range_values(d.valid_range(), 2)
            cv = stack_alike([self._curves2d[k].cv for k in members])
            data = first.doc.vp[cv]  # (curves, points, 3)
        except Exception:  # noqa: BLE001 - geometry() of each curve says what is wrong
            return
        pts = data[:, :, :2]
        w = data[:, :, 2] if first.rational else None
        ok = np.isfinite(pts).all(axis=(1, 2))
        if w is not None:
            ok &= np.isfinite(w).all(axis=1)
        group = _Group(d, rng, first.rational, homogeneous(pts, w))
        for r, (k, good) in enumerate(zip(members, ok.tolist(), strict=True)):
            if good:
                self._rows[k] = (group, r)
