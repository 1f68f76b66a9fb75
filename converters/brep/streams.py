"""Many OCCT B-spline curves made in one call.

Filling OCCT arrays from Python costs a call per pole and weight (about 20 us for a
trim edge's exact 3D curve of 30 poles). :func:`bspline_curves` writes the curves
instead as one stream of OCCT's binary geometry format, the one
``BinTools_CurveSet`` and ``BinTools_Curve2dSet`` write and read (and ``.brep``
files of ``BinTools`` hold), with numpy, and has OCCT read them all in one call.
Reading a curve calls the same ``Geom_BSplineCurve`` / ``Geom2d_BSplineCurve``
constructor with the same numbers as :func:`.kernel.bspline_curve` and
:func:`.kernel.curve_to_occ`, so the curves are the same to the bit
(``tests/converters/test_brep_streams.py`` writes both back and compares the bytes).

The layout, per set: a header line (``Curves N`` / ``Curve2ds N``), then per curve
the type byte 7 (B-spline), rational and periodic flags (bytes), the degree (16-bit),
the numbers of poles and of distinct knots (32-bit), the poles (x, y[, z][, w] as
doubles) and the knots (a double and a 32-bit multiplicity each), little-endian.
Before its first use, :func:`available` writes a small curve of each kind both ways
and compares the bytes; if OCCT's format differs, every curve is made one call each,
as before. A set OCCT refuses (a curve its constructor rejects) gives None, and the
caller makes each curve on its own, which reports the one at fault as before.
"""

from __future__ import annotations

import functools
import io
import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from wfbridge.freeform.knots import merge_knots
from wfbridge.tolerance import Tolerance

from .kernel import bspline_curve, is_kernel_error, ocp

__all__ = ["available", "bspline_curves", "nurbs_curves2d"]

_HEAD = struct.Struct("<BBBHii")   # type, rational, periodic, degree, poles, knots
_BSPLINE = 7
_KNOT = np.dtype([("k", "<f8"), ("m", "<i4")])
_HEADERS = {2: b"Curve2ds", 3: b"Curves"}

#: (degree, distinct knots, multiplicities, poles (n, >= dim), weights (n,) or None)
Item = tuple[int, np.ndarray, np.ndarray, np.ndarray, "np.ndarray | None"]


def _record(dim: int, item: Item) -> bytes | None:
    degree, knots, mults, poles, weights = item
    pts = np.asarray(poles, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] < dim or not 1 <= int(degree) <= 0xFFFF:
        return None
    n = len(pts)
    block = pts[:, :dim]
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (n,):
            return None                # the constructor's problem: made on its own
        block = np.column_stack([block, w])
    kn = np.asarray(knots, dtype=np.float64)
    mu = np.asarray(mults)
    if kn.shape != mu.shape or kn.ndim != 1:
        return None
    rec = np.empty(len(kn), dtype=_KNOT)
    rec["k"] = kn
    rec["m"] = mu
    head = _HEAD.pack(_BSPLINE, weights is not None, 0, int(degree), n, len(kn))
    return head + np.ascontiguousarray(block, dtype="<f8").tobytes() + rec.tobytes()


def _stream(dim: int, records: Sequence[bytes]) -> bytes:
    return b"".join([b"%s %d\n" % (_HEADERS[dim], len(records)), *records])


def _set(dim: int) -> Any:
    from OCP.BinTools import BinTools_Curve2dSet, BinTools_CurveSet

    return BinTools_Curve2dSet() if dim == 2 else BinTools_CurveSet()


def _written(dim: int, curves: Sequence[Any]) -> bytes:
    """What OCCT writes for ``curves`` (one set of ``dim``-D curves)."""
    s = _set(dim)
    for c in curves:
        s.Add(c)
    out = io.BytesIO()
    s.Write(out)
    return out.getvalue()


@functools.lru_cache(maxsize=1)
def available() -> bool:
    """True when OCCT writes this module's layout (checked once, both kinds)."""
    ocp()
    poles = np.array([[0.5, -1.25, 2.0], [1.0, 3.5, -0.75], [2.25, 0.125, 1.5]])
    item = (2, np.array([0.0, 1.0]), np.array([3, 3]), poles, np.array([1.0, 0.625, 1.5]))
    try:
        for dim in (2, 3):
            k = ocp()
            if dim == 3:
                curve = bspline_curve(*item)
            else:
                arr = k.TColgp_Array1OfPnt2d(1, 3)
                for i, (x, y, _) in enumerate(poles.tolist(), 1):
                    arr.SetValue(i, k.gp_Pnt2d(x, y))
                w = k.TColStd_Array1OfReal(1, 3)
                for i, x in enumerate(item[4].tolist(), 1):
                    w.SetValue(i, x)
                kn = k.TColStd_Array1OfReal(1, 2)
                kn.SetValue(1, 0.0)
                kn.SetValue(2, 1.0)
                m = k.TColStd_Array1OfInteger(1, 2)
                m.SetValue(1, 3)
                m.SetValue(2, 3)
                curve = k.Geom2d_BSplineCurve(arr, w, kn, m, 2)
            record = _record(dim, item)
            if record is None or _written(dim, [curve]) != _stream(dim, [record]):
                return False
    except Exception as exc:
        if not is_kernel_error(exc) and not isinstance(exc, (ImportError, AttributeError)):
            raise
        return False
    return True


def bspline_curves(items: Sequence[Item], dim: int = 3) -> list[Any] | None:
    """``Geom_BSplineCurve`` (``dim`` 3) or ``Geom2d_BSplineCurve`` (2) of every item, as
    :func:`.kernel.bspline_curve` makes them (the poles' first ``dim`` coordinates, the
    knots and multiplicities as given); None for an item this layout cannot hold. None
    for all when the stream is not available or OCCT refuses the set."""
    if not items or not available():
        return None
    records = [_record(dim, it) for it in items]
    kept = [r for r in records if r is not None]
    if not kept:
        return [None] * len(items)
    s = _set(dim)
    try:
        s.Read(io.BytesIO(_stream(dim, kept)))
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return None
    made = iter(range(1, len(kept) + 1))
    return [None if r is None else s.Curve2d(next(made)) if dim == 2 else s.Curve(next(made))
            for r in records]


@functools.lru_cache(maxsize=256)
def _merged(knots: bytes, knot_tol: float) -> tuple[np.ndarray, np.ndarray]:
    return merge_knots(np.frombuffer(knots, dtype=np.float64), knot_tol)


def nurbs_curves2d(curves: Sequence[Any], tol: Tolerance) -> list[Any] | None:
    """``Geom2d_BSplineCurve`` of every NURBS form, as :func:`.kernel.curve_to_occ` with
    ``dim=2`` makes them (knots merged within ``tol.knot``); None as
    :func:`bspline_curves`."""
    items: list[Item] = []
    for nc in curves:
        kn, m = _merged(np.asarray(nc.knots, dtype=np.float64).tobytes(), tol.knot)
        items.append((int(nc.degree), kn, m, nc.poles, nc.weights))
    return bspline_curves(items, dim=2)
