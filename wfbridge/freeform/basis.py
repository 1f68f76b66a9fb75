"""Basis functions of the five OBJ free-form types, one parameter direction at a time.

A :class:`Direction` holds what the OBJ attribute and body statements say about
one parameter direction (``cstype``, ``deg``, ``bmat``, ``step``, ``parm``) and
evaluates the basis functions *with respect to the control points*:
``Direction.basis(tau)`` returns, for every global parameter, the index of the
first control point that influences it and the n+1 basis values (and first
derivatives with respect to the global parameter). Curves and surfaces
(``curve.py``, ``surface.py``) only gather control points with these.

Every non-bspline type is a chain of polynomial segments (docs/reference.md 5.1).
Segment i of degree n uses control points ``d[start_i] .. d[start_i + n]`` with
``start_i = i * s`` where the step s is n (bezier), 1 (cardinal), n+1 (taylor)
or the ``step`` (bmatrix). Inside a segment the curve is
``sum_j c_j phi_j(t)`` with the local coefficients ``c = M @ d[start_i:start_i+n+1]``
and ``phi`` either the Bernstein basis (bezier, cardinal) or the power basis
(taylor, bmatrix):

* bezier:   phi = Bernstein, M = identity;
* cardinal: phi = Bernstein, M = the Catmull-Rom to Bezier matrix of 5.5;
* taylor:   phi = power,     M = identity;
* bmatrix:  phi = power,     M = bmat.T   (N_k(t) = sum_j b[k, j] t^j).

Evaluation always goes through the Bernstein form: ``E = T @ M`` with T the
power-to-Bernstein matrix for the power types, computed once per direction in exact
rational arithmetic (``Direction.bezier_matrix``). The values are those of the formulas
above; the power form's cancellation (the degree-20 Bezier matrix has entries near 5e7)
is avoided. The same E gives the poles of the exact B-spline conversion.

bspline uses the Cox-de Boor recursion directly (``bspline_basis``).

The control-point count rule of every type (docs/reference.md 5.3-5.7) is here once
(:func:`points_for_parm`, :func:`parm_for_points`, :func:`min_points`); the Direction,
the checks and the model use it.

Only numpy, the standard library and ``knots.py`` are imported here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np

from ..diagnostics import Code, FreeformError, make_error
from ..tolerance import DEFAULT, Tolerance
from .knots import bspline_spans, merge_knots

#: The five OBJ free-form types (the one list; the model imports it).
CSTYPES = ("bezier", "bspline", "cardinal", "taylor", "bmatrix")

#: Catmull-Rom (cardinal) to cubic Bezier control points, docs/reference.md 5.5:
#: b = CARDINAL_TO_BEZIER @ c for one segment c_i .. c_(i+3).
CARDINAL_TO_BEZIER = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-1.0 / 6.0, 1.0, 1.0 / 6.0, 0.0],
        [0.0, 1.0 / 6.0, 1.0, -1.0 / 6.0],
        [0.0, 0.0, 1.0, 0.0],
    ]
)


# ---------------------------------------------------------------------------
# local bases
# ---------------------------------------------------------------------------


def binomials(n: int) -> np.ndarray:
    """C(n, 0) .. C(n, n) as float64."""
    return np.array([math.comb(n, k) for k in range(n + 1)], dtype=np.float64)


def power_to_bernstein(n: int) -> np.ndarray:
    """Matrix T with b = T @ a: power coefficients a_j of t^j to Bernstein coefficients.

    ``b_k = sum_{j <= k} C(k, j) / C(n, j) a_j``; every entry is in [0, 1], which keeps
    the basis change well conditioned (the reverse direction is not).
    """
    t = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            t[k, j] = math.comb(k, j) / math.comb(n, j)
    return t


def bernstein(n: int, t: np.ndarray, deriv: bool = False):
    """Bernstein basis values B_k,n(t), shape (m, n+1); with deriv also dB/dt."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    k = np.arange(n + 1, dtype=np.float64)
    s = 1.0 - t
    vals = binomials(n) * t**k * s ** (n - k)
    if not deriv:
        return vals
    if n == 0:
        return vals, np.zeros_like(vals)
    km = np.arange(n, dtype=np.float64)
    low = binomials(n - 1) * t**km * s ** (n - 1 - km)  # (m, n)
    d = np.zeros_like(vals)
    d[:, 1:] += n * low
    d[:, :-1] -= n * low
    return vals, d


# ---------------------------------------------------------------------------
# B-spline basis (Cox-de Boor, vectorised over parameters)
# ---------------------------------------------------------------------------


def _basis_funs(knots: np.ndarray, spans: np.ndarray, tau: np.ndarray, p: int) -> np.ndarray:
    """Non-zero basis functions N_(k-p..k),p at tau (NURBS Book A2.2), shape (m, p+1)."""
    m = tau.size
    n_ = np.zeros((m, p + 1))
    n_[:, 0] = 1.0
    if p == 0:
        return n_
    offs = np.arange(1, p + 1)
    left = tau[:, None] - knots[spans[:, None] + 1 - offs]  # left[j-1] = tau - x_(k+1-j)
    right = knots[spans[:, None] + offs] - tau[:, None]  # right[j-1] = x_(k+j) - tau
    for j in range(1, p + 1):
        saved = np.zeros(m)
        for r in range(j):
            denom = right[:, r] + left[:, j - r - 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                temp = np.where(denom != 0.0, n_[:, r] / denom, 0.0)  # 0/0 = 0
            n_[:, r] = saved + right[:, r] * temp
            saved = left[:, j - r - 1] * temp
        n_[:, j] = saved
    return n_


def bspline_basis(knots: np.ndarray, degree: int, tau: np.ndarray, deriv: bool = False):
    """Cox-de Boor basis over a full knot vector.

    Returns:
        (first, N) or (first, N, dN): ``first`` (m,) is the index of the first pole that
        influences each parameter, ``N`` (m, degree+1) the basis values of poles
        ``first .. first+degree``, ``dN`` their derivatives d/dtau.
    """
    knots = np.asarray(knots, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64).ravel()
    p = degree
    spans = bspline_spans(knots, p, tau)
    vals = _basis_funs(knots, spans, tau, p)
    first = spans - p
    if not deriv:
        return first, vals
    low = _basis_funs(knots, spans, tau, p - 1)  # N_(k-p+1..k), p-1
    d = np.zeros_like(vals)
    # dN_i,p = p N_i,p-1 / (x_(i+p) - x_i) - p N_(i+1),p-1 / (x_(i+p+1) - x_(i+1)),
    # with i = k - p + r, r = 0..p; low[:, r-1] is N_(k-p+r),p-1.
    for r in range(p + 1):
        i = spans - p + r
        if r >= 1:
            den = knots[i + p] - knots[i]
            with np.errstate(divide="ignore", invalid="ignore"):
                d[:, r] += np.where(den != 0.0, p * low[:, r - 1] / den, 0.0)
        if r <= p - 1:
            den = knots[i + p + 1] - knots[i + 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                d[:, r] -= np.where(den != 0.0, p * low[:, r] / den, 0.0)
    return first, vals, d


# ---------------------------------------------------------------------------
# the count rule
# ---------------------------------------------------------------------------


def segment_step_of(cstype: str, degree: int, step: int | float | None = None) -> int | None:
    """How many control points one segment moves on from the previous one: n (bezier),
    1 (cardinal), n+1 (taylor), the ``step`` (bmatrix); None for bspline, an unknown
    type or a bmatrix without a step."""
    n = int(degree)
    if cstype == "bezier":
        return n
    if cstype == "cardinal":
        return 1
    if cstype == "taylor":
        return n + 1
    if cstype == "bmatrix" and step:
        return int(step)
    return None


def points_for_parm(cstype: str, degree: int, n_parm: int,
                    step: int | float | None = None) -> int | None:
    """Control points that ``n_parm`` parm values imply (None when it cannot be known).

    bspline: ``p - n - 1``; every other type has p - 1 segments of n+1 control points,
    each segment moving on by the segment step s: ``(p - 2) * s + n + 1``. (The same as
    (p-1) n + 1 for bezier, p + 2 for cardinal, (p-1)(n+1) for taylor.) ``degree`` is the
    effective degree (3 for cardinal).
    """
    n = int(degree)
    if cstype == "bspline":
        return n_parm - n - 1
    s = segment_step_of(cstype, n, step)
    if s is None:
        return None
    return (n_parm - 2) * s + n + 1


def parm_for_points(cstype: str, degree: int, n_points: int,
                    step: int | float | None = None) -> int | None:
    """parm values that ``n_points`` control points need: ``n_points + n + 1`` for
    bspline, else ``(K - n) / s + 2`` with K = n_points - 1; None when K - n is not a
    multiple of the segment step (or there is none)."""
    n = int(degree)
    if cstype == "bspline":
        return n_points + n + 1
    s = segment_step_of(cstype, n, step)
    if s is None:
        return None
    k = n_points - 1
    if (k - n) % s:
        return None
    return (k - n) // s + 2


def min_points(cstype: str, degree: int) -> int:
    """Fewest control points that make one segment (4 for cardinal, else n + 1)."""
    return 4 if cstype == "cardinal" else int(degree) + 1


# ---------------------------------------------------------------------------
# Direction
# ---------------------------------------------------------------------------


def _as_float_array(x) -> np.ndarray | None:
    if x is None:
        return None
    try:
        return np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        # Kept as an object array so that check_direction can report it.
        return np.array(x, dtype=object)


class Direction:
    """One parameter direction of a free-form curve or surface.

    Args:
        cstype: ``"bezier"``, ``"bspline"``, ``"cardinal"``, ``"taylor"`` or ``"bmatrix"``
            (without ``rat``: rationality belongs to the element's weights).
        degree: the polynomial degree n. For cardinal it is always 3; the value given is
            kept as ``declared_degree`` (the spec ignores other values).
        parm: the ``parm`` list: global parameter values, or the knot vector for bspline.
        bmat: for bmatrix, the (n+1, n+1) array ``b[i, j]`` (i = basis function, j = power
            of t); a flat OBJ ``bmat`` list of (n+1)^2 values is reshaped row-major.
        step: for bmatrix, the step s.

    The constructor never raises on inconsistent data (so that an audit can build a
    Direction and ask :func:`~wfbridge.freeform.check_direction` what is wrong); the
    element classes validate.
    """

    __slots__ = ("cstype", "degree", "declared_degree", "parm", "bmat", "step", "_cache")

    def __init__(
        self,
        cstype: str,
        degree: int,
        parm: np.ndarray | Sequence[float] | None,
        bmat: np.ndarray | None = None,
        step: int | None = None,
    ):
        self.cstype = cstype
        self.declared_degree = degree
        if cstype == "cardinal":
            degree = 3
        self.degree = degree
        parm_arr = _as_float_array(parm)
        if parm_arr is not None:
            parm_arr = parm_arr.ravel()
        self.parm = parm_arr
        bm = _as_float_array(bmat)
        if (
            bm is not None
            and bm.ndim == 1
            and isinstance(degree, int | np.integer)
            and degree >= 0
            and bm.size == (int(degree) + 1) ** 2
        ):
            bm = bm.reshape(int(degree) + 1, int(degree) + 1)
        self.bmat = bm
        self.step = step
        self._cache: tuple[tuple, np.ndarray] | None = None

    def __repr__(self) -> str:
        extra = ""
        if self.cstype == "bmatrix":
            extra = f", step={self.step!r}, bmat={None if self.bmat is None else self.bmat.shape}"
        return (
            f"Direction({self.cstype!r}, degree={self.degree!r}, "
            f"parm={None if self.parm is None else self.parm.tolist()!r}{extra})"
        )

    # -- structure ---------------------------------------------------------------

    @property
    def is_bspline(self) -> bool:
        return self.cstype == "bspline"

    @property
    def parm_values(self) -> np.ndarray:
        """The parm list (knot vector for bspline).

        Raises:
            FreeformError: (MISSING_PARM) the direction has no parm list.
        """
        if self.parm is None:
            raise make_error(Code.MISSING_PARM, f"{self.cstype} has no parm values",
                             cls=FreeformError)
        return self.parm

    @property
    def segment_step(self) -> int:
        """How many control points one segment moves on from the previous one
        (1 for bspline, 0 for a bmatrix without step)."""
        s = segment_step_of(self.cstype, self.degree, self.step)
        if s is None:
            return 0 if self.cstype == "bmatrix" else 1
        return s

    @property
    def n_segments(self) -> int:
        """Number of polynomial segments (non-bspline) or knot spans in the valid range."""
        parm = self.parm_values
        if self.is_bspline:
            inner = parm[self.degree : parm.size - self.degree]
            return int(np.count_nonzero(np.diff(inner) > 0))
        return int(parm.size - 1)

    def expected_points(self) -> int | None:
        """Number of control points the parm list implies (None when it cannot), by
        :func:`points_for_parm`."""
        p = 0 if self.parm is None else int(self.parm.size)
        return points_for_parm(self.cstype, self.degree, p, self.step)

    @property
    def local_kind(self) -> str:
        """``"bernstein"`` or ``"power"``: the local basis phi of a segment."""
        return "bernstein" if self.cstype in ("bezier", "cardinal") else "power"

    @property
    def local_matrix(self) -> np.ndarray:
        """M with local coefficients c = M @ d[start : start+n+1] (see module docstring)."""
        n = int(self.degree)
        if self.cstype in ("bezier", "taylor"):
            return np.eye(n + 1)
        if self.cstype == "cardinal":
            return CARDINAL_TO_BEZIER.copy()
        if self.cstype == "bmatrix":
            return np.asarray(self.bmat, dtype=np.float64).T.copy()
        raise ValueError("bspline has no local segment matrix")

    def bezier_matrix(self) -> np.ndarray:
        """Matrix E with Bernstein coefficients of one segment = E @ d[start : start+n+1].

        E = M for the Bernstein types and power_to_bernstein(n) @ M for the power types,
        computed in exact rational arithmetic from the float ``bmat`` and rounded once, so
        that an ill-conditioned power form (the degree-20 Bezier matrix has entries near
        5e7) loses nothing in the basis change. Cached per (type, degree, bmat).
        """
        key = (self.cstype, int(self.degree),
               None if self.bmat is None else np.asarray(self.bmat, dtype=np.float64).tobytes())
        cached = getattr(self, "_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        n = int(self.degree)
        if self.local_kind == "bernstein":
            e = self.local_matrix
        else:
            m = [[Fraction(float(x)) for x in row] for row in self.local_matrix]
            p2b = [[Fraction(math.comb(k, j), math.comb(n, j)) if j <= k else Fraction(0)
                    for j in range(n + 1)] for k in range(n + 1)]
            e = np.array([[float(sum(p2b[k][j] * m[j][c] for j in range(k + 1)))
                           for c in range(n + 1)] for k in range(n + 1)])
        e.setflags(write=False)
        self._cache = (key, e)
        return e

    def valid_range(self) -> tuple[float, float]:
        """(lo, hi): parm[0]..parm[-1], or x_n..x_(K+1) for bspline.

        Raises:
            FreeformError: (MISSING_PARM) too few parameter values to have a range.
        """
        parm = self.parm_values
        need = 2 * int(self.degree) + 2 if self.is_bspline else 2
        if parm.size < need:
            raise make_error(Code.MISSING_PARM,
                             f"{self.cstype} needs at least {need} parm values for a range, "
                             f"has {parm.size}", cls=FreeformError)
        if self.is_bspline:
            n = int(self.degree)
            return float(parm[n]), float(parm[parm.size - n - 1])
        return float(parm[0]), float(parm[-1])

    def segment_breaks(self, range: Sequence[float] | None = None,  # noqa: A002
                       tol: Tolerance = DEFAULT) -> np.ndarray:
        """Global parameters where polynomial pieces join, from range start to end inclusive.

        The parm values for non-bspline types; the distinct knots (merged within
        ``tol.knot * max(1, max |knot|)``) inside the valid range for bspline. With
        ``range`` (lo, hi) the ends are the range's and only the breaks strictly inside
        it (farther than ``tol.knot * max(1, |lo|, |hi|)`` from its ends) are kept.
        """
        self.valid_range()
        parm = self.parm_values
        if self.is_bspline:
            n = int(self.degree)
            inner = parm[n : parm.size - n]
        else:
            inner = parm
        distinct, _ = merge_knots(inner, tol.knot)
        if range is None:
            return distinct
        r0, r1 = float(range[0]), float(range[1])
        a, b = min(r0, r1), max(r0, r1)
        eps = tol.knot * max(1.0, abs(a), abs(b))
        mid = distinct[(distinct > a + eps) & (distinct < b - eps)]
        out = np.concatenate([[a], mid, [b]])
        return out if r0 <= r1 else out[::-1]

    # -- evaluation ----------------------------------------------------------------

    def segment_index(self, tau: np.ndarray) -> np.ndarray:
        """Segment i with tau_i <= tau < tau_(i+1); the last segment includes its end;
        parameters outside the parm range use the first or last segment (extrapolation)."""
        parm = self.parm_values
        nseg = parm.size - 1
        i = np.searchsorted(parm, tau, side="right") - 1
        return np.clip(i, 0, nseg - 1)

    def basis(self, tau, deriv: bool = False):
        """Basis values with respect to the control points at global parameters tau.

        Returns:
            ``(first, N)`` or ``(first, N, dN)`` where ``first`` (m,) is the index of the
            first control point used at each parameter, ``N`` (m, n+1) the values of the
            basis functions of control points ``first .. first+n`` and ``dN`` their
            derivatives with respect to the GLOBAL parameter.
        """
        tau = np.asarray(tau, dtype=np.float64).ravel()
        n = int(self.degree)
        parm = self.parm_values
        if self.is_bspline:
            return bspline_basis(parm, n, tau, deriv)
        return self.segment_basis(self.segment_index(tau), tau, deriv)

    def segment_basis(self, seg: np.ndarray, tau: np.ndarray, deriv: bool = False):
        """:meth:`basis` of a polynomial type with each parameter's segment given."""
        n = int(self.degree)
        parm = self.parm_values
        t0 = parm[seg]
        h = parm[seg + 1] - t0
        t = (tau - t0) / h
        first = seg * self.segment_step
        # Every polynomial type is evaluated in Bernstein form through the exact basis
        # change E (bezier_matrix): the same numbers as the spec's power form, without
        # its cancellation at high degree.
        e = self.bezier_matrix()
        if not deriv:
            return first, bernstein(n, t) @ e
        phi, dphi = bernstein(n, t, deriv=True)
        return first, phi @ e, (dphi @ e) / h[:, None]

    def bezier_operator(self, n_points: int) -> np.ndarray:
        """Matrix A (n_segments*(n+1), n_points): stacked Bernstein coefficients = A @ d."""
        n = int(self.degree)
        e = self.bezier_matrix()
        nseg = self.parm_values.size - 1
        a = np.zeros((nseg * (n + 1), n_points))
        s = self.segment_step
        for i in range(nseg):
            a[i * (n + 1) : (i + 1) * (n + 1), i * s : i * s + n + 1] = e
        return a

    def structural_joins(self, tol: Tolerance = DEFAULT) -> bool:
        """True when neighbouring segments meet for ANY control data (bezier, cardinal,
        and bmatrix bases such as the Bezier or B-spline matrices): the last Bernstein
        coefficient of segment i is the same combination of control points as the first
        of segment i+1 (within ``tol.structural_join`` of the matrix's size)."""
        n = int(self.degree)
        e = self.bezier_matrix()
        s = self.segment_step
        width = s + n + 1
        last = np.zeros(width)
        first = np.zeros(width)
        last[: n + 1] = e[n]
        first[s : s + n + 1] = e[0]
        scale = max(1.0, float(np.max(np.abs(e))))
        return bool(np.max(np.abs(last - first)) <= tol.structural_join * scale)


def basis_from_below(direction: Direction, tau, deriv: bool = False):
    """:meth:`Direction.basis` with the one-sided limit from below at the segment breaks:
    a parameter equal to a break tau_i uses segment i - 1 at its end (t = 1) instead of
    segment i at its start, so that a direction whose segments do not join (taylor,
    bmatrix) gives the left segment's own end value there. Everywhere else the values
    are those of ``direction.basis``; a bspline direction (whose valid knot vectors make
    it continuous) is evaluated by ``direction.basis`` itself."""
    if direction.is_bspline:
        return direction.basis(tau, deriv)
    tau = np.asarray(tau, dtype=np.float64).ravel()
    parm = direction.parm_values
    seg = np.clip(np.searchsorted(parm, tau, side="left") - 1, 0, parm.size - 2)
    return direction.segment_basis(seg, tau, deriv)
