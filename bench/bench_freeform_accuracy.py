"""Measure how exactly ``to_nurbs()`` reproduces ``evaluate()``, degree 1 to 20 (not a test).

Run from the repository root::

    python bench/bench_freeform_accuracy.py            # full table (degrees 1..20)
    python bench/bench_freeform_accuracy.py --quick    # degrees 1..7 and 20 only

For every type, degree and rational or not it builds random elements (control points
uniform in [-1, 1]^3, weights in [0.5, 2], 3 segments with random widths, random
interior knot multiplicities for bspline), evaluates both forms at 2000 random
parameters plus every segment break and both ends, and reports

* ``conv``: max |NURBS(u) - evaluate(u)| / size, over all trials, where size is the
  larger of the control polygon's bounding-box diagonal and max |C(u)|;
* ``eval``, ``nurbs``: the error of each form against the EXACT value of the same float
  input (rational arithmetic with ``fractions.Fraction``) at 20 parameters, same scale.
  These say which side a deviation comes from.

Only the standard library and numpy are used; nothing is printed on import.
"""

from __future__ import annotations

import argparse
import math
import sys
from fractions import Fraction

import numpy as np

from wfbridge.freeform import Direction, FreeformCurve, FreeformSurface

# -- exact reference (fractions) ------------------------------------------------------

_F6 = Fraction(1, 6)
_F0, _F1 = Fraction(0), Fraction(1)
_CR = [
    [_F0, _F1, _F0, _F0],
    [-_F6, _F1, _F6, _F0],
    [_F0, _F6, _F1, -_F6],
    [_F0, _F0, _F1, _F0],
]


def _exact_basis(d: Direction, n_points: int, tau: float) -> tuple[int, list[Fraction]]:
    """(first, exact basis values of control points first..first+n) at tau."""
    n = int(d.degree)
    x = Fraction(tau)
    parm = [Fraction(float(p)) for p in d.parm_values]
    if d.is_bspline:
        first, _ = d.basis(np.array([tau]))  # span choice only (no arithmetic)
        k = int(first[0]) + n
        vals = [Fraction(0)] * (n + 1)
        vals[0] = Fraction(1)
        left = [Fraction(0)] * (n + 1)
        right = [Fraction(0)] * (n + 1)
        for j in range(1, n + 1):
            left[j] = x - parm[k + 1 - j]
            right[j] = parm[k + j] - x
            saved = Fraction(0)
            for r in range(j):
                den = right[r + 1] + left[j - r]
                temp = vals[r] / den if den != 0 else Fraction(0)
                vals[r] = saved + right[r + 1] * temp
                saved = left[j - r] * temp
            vals[j] = saved
        return k - n, vals
    seg = int(d.segment_index(np.array([tau]))[0])
    t = (x - parm[seg]) / (parm[seg + 1] - parm[seg])
    identity = [[Fraction(int(i == j)) for j in range(n + 1)] for i in range(n + 1)]
    mat: list[list[Fraction]]
    if d.cstype in ("bezier", "cardinal"):
        phi = [math.comb(n, i) * t**i * (1 - t) ** (n - i) for i in range(n + 1)]
        mat = _CR if d.cstype == "cardinal" else identity
    else:
        phi = [t**j for j in range(n + 1)]
        if d.cstype == "taylor":
            mat = identity
        else:
            b = np.asarray(d.bmat, dtype=np.float64)
            mat = [[Fraction(float(b[k, j])) for k in range(n + 1)] for j in range(n + 1)]
    vals = [sum((phi[j] * mat[j][k] for j in range(n + 1)), Fraction(0)) for k in range(n + 1)]
    return seg * d.segment_step, vals


def exact_curve(curve: FreeformCurve, taus: np.ndarray) -> np.ndarray:
    """The exact value of the curve defined by the float data, rounded once to float64."""
    pts = [[Fraction(float(c)) for c in p] for p in curve.points]
    w = None if curve.weights is None else [Fraction(float(x)) for x in curve.weights]
    out = []
    for tau in taus:
        first, vals = _exact_basis(curve.direction, len(pts), float(tau))
        num = [Fraction(0)] * curve.dimension
        den = Fraction(0)
        for k, v in enumerate(vals):
            wk = Fraction(1) if w is None else w[first + k]
            den += v * wk
            for c in range(curve.dimension):
                num[c] += v * wk * pts[first + k][c]
        out.append([float(a / den) if w is not None else float(a) for a in num])
    return np.array(out)


# -- random elements ---------------------------------------------------------------


def bezier_bmat(n: int) -> np.ndarray:
    b = np.zeros((n + 1, n + 1))
    for i in range(n + 1):
        for j in range(i, n + 1):
            b[i, j] = math.comb(n, i) * math.comb(n - i, j - i) * (-1) ** (j - i)
    return b


KINDS = ("bezier", "bspline", "cardinal", "taylor", "bmatrix-bezier", "bmatrix-random")


def random_direction(rng: np.random.Generator, kind: str, n: int, n_seg: int,
                     rational: bool) -> tuple[Direction, int]:
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, n_seg))])
    breaks += rng.uniform(-3, 3)
    if kind == "bspline":
        inner = []
        for x in breaks[1:-1]:
            inner += [x] * int(rng.integers(1, n + 1))
        parm = np.array([breaks[0]] * (n + 1) + inner + [breaks[-1]] * (n + 1))
        return Direction("bspline", n, parm), parm.size - n - 1
    if kind == "bezier":
        return Direction("bezier", n, breaks), n_seg * n + 1
    if kind == "cardinal":
        return Direction("cardinal", 3, breaks), n_seg + 3
    if kind == "taylor":
        return Direction("taylor", n, breaks), n_seg * (n + 1)
    if kind == "bmatrix-bezier":
        return Direction("bmatrix", n, breaks, bezier_bmat(n), n), n_seg * n + 1
    # generic matrix: random entries; for rational data a perturbed Bezier matrix (so
    # that sum(w N) stays away from zero)
    if rational:
        b = bezier_bmat(n) + 1e-3 * rng.uniform(-1, 1, (n + 1, n + 1))
    else:
        b = rng.uniform(-1, 1, (n + 1, n + 1))
    s = int(rng.integers(1, n + 2))
    return Direction("bmatrix", n, breaks, b, s), (n_seg - 1) * s + n + 1


def _size(points: np.ndarray, values: np.ndarray) -> float:
    pts = points.reshape(-1, points.shape[-1])
    return max(float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))),
               float(np.abs(values).max()))


def measure_curve(kind: str, n: int, rational: bool, trials: int = 3, samples: int = 2000,
                  exact_samples: int = 20, seed: int = 0) -> dict:
    rng = np.random.default_rng([seed, KINDS.index(kind), n, int(rational)])
    conv = ev = nb = 0.0
    for _ in range(trials):
        d, k = random_direction(rng, kind, n, 3, rational)
        pts = rng.uniform(-1, 1, (k, 3))
        w = rng.uniform(0.5, 2.0, k) if rational else None
        lo, hi = d.valid_range()
        c = FreeformCurve(d, pts, w, (lo, hi))
        nc = c.to_nurbs()
        u = np.concatenate([d.segment_breaks(), rng.uniform(lo, hi, samples)])
        val = c.evaluate(u)
        size = _size(pts, val)
        conv = max(conv, float(np.abs(nc.evaluate(u) - val).max()) / size)
        if exact_samples:
            ue = u[: exact_samples]
            ex = exact_curve(c, ue)
            ev = max(ev, float(np.abs(c.evaluate(ue) - ex).max()) / size)
            nb = max(nb, float(np.abs(nc.evaluate(ue) - ex).max()) / size)
    return {"kind": kind, "degree": n, "rational": rational, "conv": conv, "eval": ev,
            "nurbs": nb}


def measure_surface(kind: str, n: int, rational: bool, samples: int = 2000,
                    seed: int = 0) -> float:
    rng = np.random.default_rng([seed, 100 + KINDS.index(kind), n, int(rational)])
    du, ku = random_direction(rng, kind, n, 2, rational)
    dv, kv = random_direction(rng, kind, n, 2, rational)
    pts = rng.uniform(-1, 1, (ku, kv, 3))
    w = rng.uniform(0.5, 2.0, (ku, kv)) if rational else None
    (a, b), (c, e) = du.valid_range(), dv.valid_range()
    s = FreeformSurface(du, dv, pts, w, (a, b, c, e))
    ns = s.to_nurbs()
    u = rng.uniform(a, b, samples)
    v = rng.uniform(c, e, samples)
    val = s.evaluate(u, v)
    return float(np.abs(ns.evaluate(u, v) - val).max()) / _size(pts, val)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python bench/bench_freeform_accuracy.py",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="degrees 1..7 and 20 only")
    ap.add_argument("--no-exact", action="store_true", help="skip the Fraction reference")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    degrees = [*range(1, 8), 20] if args.quick else list(range(1, 21))
    out = sys.stdout
    out.write("curves: max deviation / size (conv: NURBS vs evaluate; eval, nurbs: vs exact)\n")
    out.write(f"{'kind':<16}{'deg':>4}  {'rat':<4}{'conv':>10}{'eval':>10}{'nurbs':>10}\n")
    worst: dict[tuple[str, bool], tuple[float, float]] = {}
    for kind in KINDS:
        for n in degrees:
            if kind == "cardinal" and n != 3:
                continue
            for rational in (False, True):
                r = measure_curve(kind, n, rational, exact_samples=0 if args.no_exact else 20,
                                  seed=args.seed)
                lo7, hi = worst.get((kind, rational), (0.0, 0.0))
                worst[(kind, rational)] = (max(lo7, r["conv"]) if n <= 7 else lo7,
                                           max(hi, r["conv"]))
                out.write(f"{kind:<16}{n:>4}  {'yes' if rational else 'no':<4}"
                          f"{r['conv']:>10.1e}{r['eval']:>10.1e}{r['nurbs']:>10.1e}\n")
    out.write("\nsurfaces (2 x 2 segments): max deviation / size, NURBS vs evaluate\n")
    for kind in KINDS:
        for n in ([3] if kind == "cardinal" else [1, 3, 7, 12, 20]):
            for rational in (False, True):
                dev = measure_surface(kind, n, rational, seed=args.seed)
                out.write(f"{kind:<16}{n:>4}  {'yes' if rational else 'no':<4}{dev:>10.1e}\n")
    out.write("\nworst conv per kind: degree <= 7 / all degrees\n")
    for (kind, rational), (a, b) in worst.items():
        out.write(f"{kind:<16}{'rat' if rational else '':<4}{a:>10.1e}{b:>10.1e}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
