"""Independent reference evaluation of OBJ free-form curves and surfaces.

Written from docs/reference.md section 5 directly, one parameter at a time, with plain
Python loops and explicit formulas (Bernstein sums, the Catmull-Rom basis functions,
power series, the bmat product, the Cox-de Boor recursion). It shares no code with
``wfbridge.freeform``: the tests compare the library against it.

Also holds hypothesis strategies for random free-form data.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from hypothesis import strategies as st

# ---------------------------------------------------------------------------
# 1D basis functions, as full vectors over all K+1 control points
# ---------------------------------------------------------------------------


def ref_bernstein(n: int, i: int, t: float) -> float:
    return math.comb(n, i) * t**i * (1.0 - t) ** (n - i)


def ref_cardinal_local(t) -> list:
    """Cardinal basis N_0..N_3 from the Bezier equivalence of docs/reference.md 5.5:
    b0 = c1, b1 = c1 + (c2 - c0)/6, b2 = c2 - (c3 - c1)/6, b3 = c2."""
    b = [ref_bernstein(3, k, t) for k in range(4)]
    return [
        -b[1] / 6,
        b[0] + b[1] + b[2] / 6,
        b[1] / 6 + b[2] + b[3],
        -b[2] / 6,
    ]


def ref_catmull_rom(c0, c1, c2, c3, t):
    """The textbook Catmull-Rom segment (tension 1/2), a second independent form."""
    c0, c1, c2, c3 = (np.asarray(x, dtype=float) for x in (c0, c1, c2, c3))
    return 0.5 * (
        2 * c1
        + (-c0 + c2) * t
        + (2 * c0 - 5 * c1 + 4 * c2 - c3) * t**2
        + (-c0 + 3 * c1 - 3 * c2 + c3) * t**3
    )


def ref_cox_de_boor_all(knots, p: int, t: float, hi: float) -> list[float]:
    """N_i,p(t) for all i by the Cox-de Boor recursion (bottom-up), 0/0 = 0.

    N_i,0(t) = 1 if x_i <= t < x_(i+1) else 0; at t == hi (the end of the valid range)
    the last non-empty span is closed on the right instead.
    N_i,p = (t - x_i)/(x_(i+p) - x_i) N_i,p-1 + (x_(i+p+1) - t)/(x_(i+p+1) - x_(i+1)) N_(i+1),p-1.
    """
    m = len(knots) - 1
    if t == hi:
        cur = [1.0 if knots[i] < knots[i + 1] == hi else 0.0 for i in range(m)]
    else:
        cur = [1.0 if knots[i] <= t < knots[i + 1] else 0.0 for i in range(m)]
    for q in range(1, p + 1):
        nxt = []
        for i in range(m - q):
            v = 0.0
            d1 = knots[i + q] - knots[i]
            if d1 != 0.0:
                v += (t - knots[i]) / d1 * cur[i]
            d2 = knots[i + q + 1] - knots[i + 1]
            if d2 != 0.0:
                v += (knots[i + q + 1] - t) / d2 * cur[i + 1]
            nxt.append(v)
        cur = nxt
    return cur


def ref_segment(parm, tau: float) -> tuple[int, float]:
    """Segment i with tau_i <= tau < tau_(i+1) (the last one closed) and local t."""
    p = len(parm)
    i = 0
    while i < p - 2 and tau >= parm[i + 1]:
        i += 1
    t = (tau - parm[i]) / (parm[i + 1] - parm[i])
    return i, t


def ref_basis(cstype, degree, parm, n_points, tau, bmat=None, step=None,
              exact: bool = False) -> np.ndarray:
    """Values of all K+1 basis functions at global tau (docs/reference.md 5.3-5.7).

    With ``exact`` every operation is done on ``fractions.Fraction`` (the exact values
    for the given float data) and an object array of Fractions is returned.
    """
    num = Fraction if exact else float
    parm = [num(float(x)) for x in parm]
    tau = num(float(tau))
    n = 3 if cstype == "cardinal" else degree
    out = np.array([num(0)] * n_points, dtype=object) if exact else np.zeros(n_points)
    if cstype == "bspline":
        hi = parm[n_points]  # x_(K+1)
        out[:] = ref_cox_de_boor_all(parm, n, tau, hi)[:n_points]
        return out
    seg, t = ref_segment(parm, tau)
    if cstype == "bezier":
        for k in range(n + 1):
            out[seg * n + k] += ref_bernstein(n, k, t)
    elif cstype == "cardinal":
        for k, val in enumerate(ref_cardinal_local(t)):
            out[seg + k] += val
    elif cstype == "taylor":
        for k in range(n + 1):
            out[seg * (n + 1) + k] += t**k
    elif cstype == "bmatrix":
        b = np.asarray(bmat, dtype=float).reshape(n + 1, n + 1)
        for k in range(n + 1):
            out[seg * step + k] += sum(num(b[k, j]) * t**j for j in range(n + 1))
    else:
        raise ValueError(cstype)
    return out


# ---------------------------------------------------------------------------
# reference curves and surfaces
# ---------------------------------------------------------------------------


def ref_curve(spec: dict, points, weights, taus, exact: bool = False) -> np.ndarray:
    """sum(w d N) / sum(w N) (weights None: sum(d N)) at each tau.

    With ``exact`` in rational arithmetic, rounded once at the end."""
    if exact:
        pts = np.array([[Fraction(float(c)) for c in p] for p in points], dtype=object)
        w = None if weights is None else np.array([Fraction(float(x)) for x in weights],
                                                  dtype=object)
        out = []
        for tau in np.asarray(taus, dtype=float).ravel():
            nb = ref_basis(spec["cstype"], spec["degree"], spec["parm"], len(pts), tau,
                           spec.get("bmat"), spec.get("step"), exact=True)
            if w is None:
                out.append([float(x) for x in nb @ pts])
            else:
                out.append([float(x / (nb @ w)) for x in (nb * w) @ pts])
        return np.array(out)
    points = np.asarray(points, dtype=float)
    out = []
    for tau in np.asarray(taus, dtype=float).ravel():
        nb = ref_basis(spec["cstype"], spec["degree"], spec["parm"], len(points), tau,
                       spec.get("bmat"), spec.get("step"))
        if weights is None:
            out.append(nb @ points)
        else:
            w = np.asarray(weights, dtype=float)
            out.append((nb * w) @ points / float(nb @ w))
    return np.array(out)


def ref_surface(spec_u: dict, spec_v: dict, points, weights, us, vs) -> np.ndarray:
    """sum_ij w_ij d_ij N_i(u) M_j(v) / sum_ij w_ij N_i(u) M_j(v)."""
    points = np.asarray(points, dtype=float)
    nu, nv = points.shape[:2]
    out = []
    for u, v in zip(np.ravel(us), np.ravel(vs), strict=True):
        a = ref_basis(spec_u["cstype"], spec_u["degree"], spec_u["parm"], nu, u,
                      spec_u.get("bmat"), spec_u.get("step"))
        b = ref_basis(spec_v["cstype"], spec_v["degree"], spec_v["parm"], nv, v,
                      spec_v.get("bmat"), spec_v.get("step"))
        tensor = np.outer(a, b)
        if weights is None:
            out.append(np.einsum("ij,ijc->c", tensor, points))
        else:
            tw = tensor * np.asarray(weights, dtype=float)
            out.append(np.einsum("ij,ijc->c", tw, points) / tw.sum())
    return np.array(out)


# ---------------------------------------------------------------------------
# building test data
# ---------------------------------------------------------------------------

#: Basis matrices of the spec (docs/reference.md 5.7), as (n+1, n+1) arrays b[i, j].
BMAT_BEZIER3 = np.array([1, -3, 3, -1, 0, 3, -6, 3, 0, 0, 3, -3, 0, 0, 0, 1.0]).reshape(4, 4)
BMAT_BSPLINE3_SPEC = np.array(
    [0.16666, -0.50000, 0.50000, -0.16666, 0.66666, 0.00000, -1.00000, 0.50000,
     0.16666, 0.50000, 0.50000, -0.50000, 0.00000, 0.00000, 0.00000, 0.16666]
).reshape(4, 4)
BMAT_BSPLINE3 = np.array([1, -3, 3, -1, 4, 0, -6, 3, 1, 3, 3, -3, 0, 0, 0, 1.0]).reshape(4, 4) / 6
BMAT_HERMITE = np.array([1, 0, -3, 2, 0, 0, 3, -2, 0, 1, -2, 1, 0, 0, -1, 1.0]).reshape(4, 4)


def bezier_bmat(n: int) -> np.ndarray:
    """b[i, j] of the Bernstein basis of degree n in power form."""
    b = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i, n + 1):
            b[i, j] = math.comb(n, i) * math.comb(n - i, j - i) * (-1) ** (j - i)
    return b


def n_points_for(cstype: str, degree: int, n_seg: int, step: int | None = None) -> int:
    n = 3 if cstype == "cardinal" else degree
    return {
        "bezier": n_seg * n + 1,
        "cardinal": n_seg + 3,
        "taylor": n_seg * (n + 1),
        "bmatrix": (n_seg - 1) * (step or 1) + n + 1,
        "bspline": n_seg + n,
    }[cstype]


def spec_points(spec: dict) -> int:
    """Number of control points a consistent spec needs."""
    n = spec["degree"]
    p = len(spec["parm"])
    return {
        "bezier": (p - 1) * n + 1,
        "cardinal": p + 2,
        "taylor": (p - 1) * (n + 1),
        "bmatrix": (p - 2) * (spec.get("step") or 1) + n + 1,
        "bspline": p - n - 1,
    }[spec["cstype"]]


def make_spec(rng: np.random.Generator, cstype: str, degree: int, n_seg: int,
              step: int | None = None, bmat=None, clamped: bool | None = None,
              repeat: bool = False) -> dict:
    """A random consistent direction description with n_seg segments (or spans).

    With ``repeat`` a bspline gets random interior knot multiplicities (1..degree).
    """
    n = 3 if cstype == "cardinal" else degree
    start = float(rng.uniform(-3, 3))
    widths = rng.uniform(0.3, 2.0, size=n_seg)
    breaks = start + np.concatenate([[0.0], np.cumsum(widths)])
    spec = {"cstype": cstype, "degree": n}
    if cstype == "bspline":
        if clamped is None:
            clamped = bool(rng.integers(0, 2))
        if clamped:
            lo = [breaks[0]] * n
            hi = [breaks[-1]] * n
        else:
            w0 = rng.uniform(0.3, 2.0, size=n)
            w1 = rng.uniform(0.3, 2.0, size=n)
            lo = list(breaks[0] - np.cumsum(w0)[::-1])
            hi = list(breaks[-1] + np.cumsum(w1))
        inner = []
        for x in breaks[1:-1]:
            inner += [x] * (int(rng.integers(1, n + 1)) if repeat else 1)
        spec["parm"] = np.array(lo + [breaks[0]] + inner + [breaks[-1]] + hi)
    else:
        spec["parm"] = breaks
    if cstype == "bmatrix":
        spec["step"] = step
        spec["bmat"] = bmat
    return spec


def spec_range(spec: dict) -> tuple[float, float]:
    parm = spec["parm"]
    if spec["cstype"] == "bspline":
        n = spec["degree"]
        return float(parm[n]), float(parm[len(parm) - n - 1])
    return float(parm[0]), float(parm[-1])


def sample_params(spec: dict, n_random: int, rng: np.random.Generator) -> np.ndarray:
    """Random parameters in the valid range plus every segment break and both ends."""
    lo, hi = spec_range(spec)
    parm = np.asarray(spec["parm"])
    breaks = parm[(parm >= lo) & (parm <= hi)]
    return np.concatenate([[lo, hi], breaks, rng.uniform(lo, hi, size=n_random)])


def direction_of(spec: dict):
    from wfbridge.freeform import Direction

    return Direction(spec["cstype"], spec["degree"], spec["parm"], spec.get("bmat"),
                     spec.get("step"))


# ---------------------------------------------------------------------------
# hypothesis strategies
# ---------------------------------------------------------------------------

CSTYPES = ("bezier", "bspline", "cardinal", "taylor", "bmatrix")


@st.composite
def specs(draw, max_degree: int = 5, max_segments: int = 3, cstypes=CSTYPES,
          generic_bmat: bool = True):
    """A random consistent direction (as a dict), its number of control points and a seed.

    bmatrix directions get the Bezier matrix, a perturbed Bezier matrix, or (with
    ``generic_bmat``) a random one, and a random step 1..n+1. A generic matrix is not for
    rational data: sum(w N) may then vanish inside the range.
    """
    cstype = draw(st.sampled_from(cstypes))
    degree = 3 if cstype == "cardinal" else draw(st.integers(1, max_degree))
    n_seg = draw(st.integers(1, max_segments))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    step = bmat = None
    if cstype == "bmatrix":
        step = draw(st.integers(1, degree + 1))
        kinds = ["random", "bezier", "perturbed"] if generic_bmat else ["bezier", "perturbed"]
        kind = draw(st.sampled_from(kinds))
        if kind == "random":
            bmat = rng.uniform(-1, 1, size=(degree + 1, degree + 1))
        elif kind == "bezier":
            bmat = bezier_bmat(degree)
        else:
            bmat = bezier_bmat(degree) + 1e-3 * rng.uniform(-1, 1, size=(degree + 1, degree + 1))
    spec = make_spec(rng, cstype, degree, n_seg, step, bmat, repeat=draw(st.booleans()))
    return spec, spec_points(spec), seed
