"""Many OCCT B-spline curves (and surfaces) made in one call.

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
Surfaces (``Surfaces N``, :func:`nurbs_surfaces`, as :func:`.kernel.surface_to_occ`
makes them): the type byte 9, u and v rational and periodic flags, both degrees, the
numbers of poles and of distinct knots both ways, the poles row by row along u, then
the knots of u and of v. Before its first use, :func:`available` writes a small curve
of each kind and a surface both ways and compares the bytes; if OCCT's format
differs, every curve and surface is made one call each, as before. A set OCCT refuses
(one its constructor rejects) gives None for its items, and the caller makes each on
its own, which reports the one at fault as before.
"""

from __future__ import annotations

import functools
import io
import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from wfbridge.converters.ocp import ocp
from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface
from wfbridge.tolerance import DEFAULT, Tolerance

from .kernel import bspline_curve, curve_to_occ, is_kernel_error, merged_knots, surface_to_occ

__all__ = ["CHUNK", "CHUNK_BYTES", "available", "bspline_curves", "nurbs_curves2d",
           "nurbs_surfaces"]

_HEAD = struct.Struct("<BBBHii")   # type, rational, periodic, degree, poles, knots
_BSPLINE = 7
_KNOT = np.dtype([("k", "<f8"), ("m", "<i4")])
_HEADERS = {2: b"Curve2ds", 3: b"Curves", 0: b"Surfaces"}
_SURFACE = struct.Struct("<BBBBBHHiiii")   # type, rational u v, periodic u v, degrees,
_BSPLINE_SURFACE = 9                       # poles u v, knots u v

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
    head = _HEAD.pack(_BSPLINE, weights is not None, 0, int(degree), n, len(kn))
    return head + np.ascontiguousarray(block, dtype="<f8").tobytes() + _knot_block(kn, mu)


def _knot_block(knots: np.ndarray, mults: np.ndarray) -> bytes:
    """The knots of a record: a double and a 32-bit multiplicity each."""
    rec = np.empty(len(knots), dtype=_KNOT)
    rec["k"] = knots
    rec["m"] = mults
    return rec.tobytes()


def _stream(dim: int, records: Sequence[bytes]) -> bytes:
    return b"".join([b"%s %d\n" % (_HEADERS[dim], len(records)), *records])


def _set(dim: int) -> Any:
    """An empty set of curves (``dim`` 2 or 3) or surfaces (``dim`` 0)."""
    k = ocp()
    return {0: k.BinTools_SurfaceSet, 2: k.BinTools_Curve2dSet, 3: k.BinTools_CurveSet}[dim]()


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
    weights = np.array([1.0, 0.625, 1.5])
    item = (2, np.array([0.0, 1.0]), np.array([3, 3]), poles, weights)
    try:
        for dim in (2, 3):
            curve = bspline_curve(*item) if dim == 3 else curve_to_occ(
                NurbsCurve(2, np.repeat([0.0, 1.0], 3), poles[:, :2], weights, (0.0, 1.0)),
                DEFAULT, dim=2)
            record = _record(dim, item)
            if record is None or _written(dim, [curve]) != _stream(dim, [record]):
                return False
        ns = _sample_surface()
        record = _surface_record(ns, DEFAULT)
        if record is None or _written(0, [surface_to_occ(ns, DEFAULT)]) != _stream(
                0, [record]):
            return False
    except Exception as exc:
        if not is_kernel_error(exc) and not isinstance(exc, (ImportError, AttributeError)):
            raise
        return False
    return True


def bspline_curves(items: Sequence[Item], dim: int = 3) -> list[Any] | None:
    """``Geom_BSplineCurve`` (``dim`` 3) or ``Geom2d_BSplineCurve`` (2) of every item, as
    :func:`.kernel.bspline_curve` makes them (the poles' first ``dim`` coordinates, the
    knots and multiplicities as given), in streams of at most :data:`CHUNK`; None for an
    item this layout cannot hold or whose stream OCCT refuses (each is then made on its
    own). None for all when the stream is not available."""
    if not items or not available():
        return None
    return _in_chunks(dim, items, lambda it: _record(dim, it))


#: a stream holds at most this many records and about this many bytes (one record
#: may pass it), so that the bytes held at once stay a few MB whatever the file and
#: its curves' sizes; a refused stream leaves only its own items to be made one by one
CHUNK = 4096
CHUNK_BYTES = 4 << 20


def _in_chunks(dim: int, items: Sequence[Any], record: Callable[[Any], bytes | None]
               ) -> list[Any]:
    """The objects of ``items`` read from streams of at most :data:`CHUNK` records and
    about :data:`CHUNK_BYTES`, each stream's records made when it is read (one
    stream's bytes held at a time)."""
    out: list[Any] = []
    part: list[bytes | None] = []
    size = 0

    def read() -> None:
        got = _read_all(dim, part)
        out.extend(got if got is not None else [None] * len(part))
        part.clear()

    for it in items:
        r = record(it)
        part.append(r)
        size += len(r) if r is not None else 0
        if len(part) >= CHUNK or size >= CHUNK_BYTES:
            read()
            size = 0
    if part:
        read()
    return out


def _read_all(dim: int, records: list[bytes | None]) -> list[Any] | None:
    """The objects of ``records`` (``dim``: 0 surfaces, 2 or 3 curves) read in one set,
    None where a record is None; None for all when OCCT refuses the set."""
    kept = [r for r in records if r is not None]
    if not kept:
        return [None] * len(records)
    s = _set(dim)
    try:
        s.Read(io.BytesIO(_stream(dim, kept)))
    except Exception as exc:
        if not is_kernel_error(exc):
            raise
        return None
    get = getattr(s, {0: "Surface", 2: "Curve2d", 3: "Curve"}[dim])
    made = iter(range(1, len(kept) + 1))
    return [None if r is None else get(next(made)) for r in records]


def nurbs_curves2d(curves: Sequence[Any], tol: Tolerance) -> list[Any] | None:
    """``Geom2d_BSplineCurve`` of every NURBS form, as :func:`.kernel.curve_to_occ` with
    ``dim=2`` makes them (knots merged within ``tol.knot``); None as
    :func:`bspline_curves`."""
    items: list[Item] = []
    for nc in curves:
        kn, m = merged_knots(np.asarray(nc.knots, dtype=np.float64).tobytes(), tol.knot)
        items.append((int(nc.degree), kn, m, nc.poles, nc.weights))
    return bspline_curves(items, dim=2)


def _knots(knots: Any, tol: Tolerance) -> bytes:
    return _knot_block(*merged_knots(np.asarray(knots, dtype=np.float64).tobytes(),
                                     tol.knot))


def _surface_record(ns: Any, tol: Tolerance) -> bytes | None:
    poles = np.asarray(ns.poles, dtype=np.float64)
    if poles.ndim != 3 or poles.shape[2] < 3:
        return None
    nu, nv = poles.shape[:2]
    block = poles[:, :, :3]
    rational = ns.weights is not None
    if rational:
        w = np.asarray(ns.weights, dtype=np.float64)
        if w.shape != (nu, nv):
            return None                # the constructor's problem: made on its own
        block = np.concatenate([block, w[:, :, None]], axis=2)
    du, dv = int(ns.degree_u), int(ns.degree_v)
    if not (1 <= du <= 0xFFFF and 1 <= dv <= 0xFFFF):
        return None
    ku, kv = _knots(ns.knots_u, tol), _knots(ns.knots_v, tol)
    head = _SURFACE.pack(_BSPLINE_SURFACE, rational, rational, 0, 0, du, dv, nu, nv,
                         len(ku) // _KNOT.itemsize, len(kv) // _KNOT.itemsize)
    return head + np.ascontiguousarray(block, dtype="<f8").tobytes() + ku + kv


def nurbs_surfaces(surfaces: Sequence[Any], tol: Tolerance) -> list[Any] | None:
    """``Geom_BSplineSurface`` of every NURBS form, as :func:`.kernel.surface_to_occ`
    makes them (knots merged within ``tol.knot``); None as :func:`bspline_curves`."""
    if not surfaces or not available():
        return None
    return _in_chunks(0, surfaces, lambda ns: _surface_record(ns, tol))


def _sample_surface() -> NurbsSurface:
    """A small surface rational both ways, unequal degrees and knots: the layout check."""
    u = np.array([0.0, 0.0, 0.4, 1.0, 1.0])
    v = np.array([-1.0, -1.0, -1.0, 2.0, 2.0, 2.0])
    poles = np.arange(3 * 3 * 3, dtype=np.float64).reshape(3, 3, 3) * 0.375 - 1.5
    weights = np.array([[1.0, 0.5, 2.0], [1.25, 1.0, 0.75], [1.5, 0.625, 1.0]])
    return NurbsSurface(1, 2, u, v, poles, weights, (0.0, 1.0, -1.0, 2.0))
