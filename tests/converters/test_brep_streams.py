"""OCCT curves and surfaces made in one stream (``converters/cadexport/brep/streams.py``) are
the ones one call each makes: OCCT writes both back to the same bytes, for 3D and 2D,
rational or not, every degree OCCT takes; what the layout cannot hold is made apart,
a stream OCCT refuses gives None for its items, and a B-rep build with the streams
gives the same .brep bytes as one without them."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

pytest.importorskip("OCP")

import wfbridge  # noqa: E402
from tests.converters.test_parallel import brep_bytes, patches, write  # noqa: E402
from wfbridge.converters.cadexport.brep import build, streams  # noqa: E402
from wfbridge.converters.cadexport.brep.kernel import (  # noqa: E402
    bspline_curve,
    curve_to_occ,
    surface_to_occ,
)
from wfbridge.freeform.nurbs import NurbsCurve, NurbsSurface  # noqa: E402
from wfbridge.tolerance import DEFAULT  # noqa: E402


def rng_for(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def random_item(rng, degree: int, dim: int, rational: bool):
    """(degree, distinct knots, multiplicities, poles, weights) of a valid B-spline."""
    inner = int(rng.integers(0, 4))
    knots = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, inner)), [1.0]])
    knots = knots * float(rng.uniform(0.5, 20.0)) - float(rng.uniform(-5.0, 5.0))
    mults = np.concatenate([[degree + 1], rng.integers(1, degree + 1, inner), [degree + 1]])
    n = int(mults.sum()) - degree - 1
    poles = rng.normal(size=(n, dim)) * 10.0 ** float(rng.uniform(-6, 6))
    weights = rng.uniform(0.2, 5.0, n) if rational else None
    return degree, knots, mults, poles, weights


def one_by_one(dim: int, item):
    if dim == 3:
        return bspline_curve(*item)
    degree, knots, mults, poles, weights = item
    nc = NurbsCurve(degree, np.repeat(knots, mults), poles, weights,
                    (float(knots[0]), float(knots[-1])))
    return curve_to_occ(nc, DEFAULT, dim=2)


def test_the_layout_is_occts():
    # the pinned OCP writes this layout: a change would silently make every curve one
    # call each again, so it fails here
    assert streams.available()


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("rational", [False, True])
def test_streamed_curves_are_the_curves_made_one_by_one(dim, rational):
    rng = rng_for("curves", dim, rational)
    items = [random_item(rng, d, dim, rational) for d in [1, 2, 3, 5, 8, 12, 25]
             for _ in range(3)]
    made = streams.bspline_curves(items, dim=dim)
    assert made is not None and all(c is not None for c in made)
    for item, curve in zip(items, made, strict=True):
        ref = one_by_one(dim, item)
        assert streams._written(dim, [curve]) == streams._written(dim, [ref])
    # the whole set written as one, too (indices kept in order)
    assert streams._written(dim, made) == streams._written(
        dim, [one_by_one(dim, it) for it in items])


def test_nurbs_curves2d_merges_knots_as_curve_to_occ():
    rng = rng_for("merge")
    # knots a hair apart (within tol.knot): curve_to_occ merges them into one
    eps = DEFAULT.knot * 0.25
    knots = np.array([0, 0, 0, 0.5, 0.5 + eps, 1, 1, 1], dtype=np.float64)
    ncs = [NurbsCurve(2, knots, rng.normal(size=(5, 2)), w, (0.0, 1.0))
           for w in (None, rng.uniform(0.5, 2.0, 5))]
    made = streams.nurbs_curves2d(ncs, DEFAULT)
    assert made is not None
    for nc, curve in zip(ncs, made, strict=True):
        assert curve.NbKnots() == 3 and curve.Multiplicity(2) == 2
        ref = curve_to_occ(nc, DEFAULT, dim=2)
        assert streams._written(2, [curve]) == streams._written(2, [ref])


def random_surface(rng, du: int, dv: int, rational: bool) -> NurbsSurface:
    (_, ku, mu, _, _), (_, kv, mv, _, _) = (random_item(rng, du, 3, False),
                                            random_item(rng, dv, 3, False))
    nu, nv = int(mu.sum()) - du - 1, int(mv.sum()) - dv - 1
    poles = rng.normal(size=(nu, nv, 3)) * 10.0 ** float(rng.uniform(-4, 4))
    weights = rng.uniform(0.2, 5.0, (nu, nv)) if rational else None
    if rational and rng.uniform() < 0.5:       # rational along u only
        weights = np.repeat(weights[:, :1], nv, axis=1)
    return NurbsSurface(du, dv, np.repeat(ku, mu), np.repeat(kv, mv), poles, weights,
                        (float(ku[0]), float(ku[-1]), float(kv[0]), float(kv[-1])))


@pytest.mark.parametrize("rational", [False, True])
def test_streamed_surfaces_are_the_surfaces_made_one_by_one(rational):
    rng = rng_for("surfaces", rational)
    surfaces = [random_surface(rng, du, dv, rational)
                for du, dv in [(1, 1), (1, 3), (3, 3), (2, 5), (9, 4), (25, 1)] for _ in range(2)]
    made = streams.nurbs_surfaces(surfaces, DEFAULT)
    assert made is not None and all(g is not None for g in made)
    for ns, geom in zip(surfaces, made, strict=True):
        assert streams._written(0, [geom]) == streams._written(0, [surface_to_occ(ns)])
    bad = random_surface(rng, 2, 2, True)
    bad.weights[1, 1] = -1.0                    # the constructor refuses it
    assert streams.nurbs_surfaces([surfaces[0], bad], DEFAULT) == [None, None]


def test_what_the_layout_cannot_hold_is_left_out_and_refusals_give_none():
    rng = rng_for("odd")
    good = random_item(rng, 3, 3, True)
    degree, knots, mults, poles, weights = good
    short = (degree, knots, mults, poles, weights[:-1])    # weights do not match poles
    made = streams.bspline_curves([good, short, good])
    assert made is not None and made[1] is None
    assert made[0] is not None and made[2] is not None
    assert streams._written(3, [made[2]]) == streams._written(3, [bspline_curve(*good)])
    negative = (degree, knots, mults, poles, -weights)      # the constructor refuses it
    assert streams.bspline_curves([good, negative]) == [None, None]
    assert streams.bspline_curves([]) is None


def test_a_refused_stream_costs_only_its_own_items(monkeypatch):
    # streams of CHUNK items: the refused one's items are None, the others made
    monkeypatch.setattr(streams, "CHUNK", 3)
    rng = rng_for("chunks")
    items = [random_item(rng, 2, 3, True) for _ in range(8)]
    degree, knots, mults, poles, weights = items[4]
    items[4] = (degree, knots, mults, poles, -weights)
    made = streams.bspline_curves(items)
    assert [c is None for c in made] == [False] * 3 + [True] * 3 + [False] * 2
    for item, curve in zip(items, made, strict=True):
        if curve is not None:
            assert streams._written(3, [curve]) == streams._written(3, [bspline_curve(*item)])


def test_a_build_with_streams_is_the_build_without(tmp_path, monkeypatch):
    path = write(tmp_path, "p.obj", patches(12))
    doc = wfbridge.read_lenient(str(path))[0]
    calls = []
    real = streams.bspline_curves

    def spy(items, dim=3):
        got = real(items, dim)
        calls.append((dim, len(items), got is not None))
        return got

    def surfaces_spy(nss, tol):
        got = real_surfaces(nss, tol)
        calls.append((0, len(nss), got is not None))
        return got

    real_surfaces = streams.nurbs_surfaces
    monkeypatch.setattr(streams, "bspline_curves", spy)
    monkeypatch.setattr(streams, "nurbs_surfaces", surfaces_spy)
    with_streams = build(doc)
    # the 12 surfaces in one stream, both kinds of curve in one stream each, one curve
    # for every trim edge: 12 outer loops and 2 holes (every fifth patch), four pieces
    # each (split at the corners)
    assert sorted(calls) == [(0, 12, True), (2, 56, True), (3, 56, True)]
    monkeypatch.setattr(streams, "available", lambda: False)
    without = build(doc)
    assert len(with_streams.faces) == len(without.faces) == 12
    assert brep_bytes(with_streams, tmp_path / "a.brep") == brep_bytes(without,
                                                                       tmp_path / "b.brep")


def test_streams_are_bounded_by_bytes_too(monkeypatch):
    # large records (a 40 x 40 rational surface is about 51 kB) go in streams of about
    # CHUNK_BYTES, not CHUNK records: the same objects, more streams
    rng = rng_for("bytes")
    surfaces = [random_surface(rng, 3, 3, True) for _ in range(6)]
    reads = []
    real = streams._read_all

    def counted(dim, records):
        reads.append(len(records))
        return real(dim, records)

    monkeypatch.setattr(streams, "_read_all", counted)
    one = streams.nurbs_surfaces(surfaces, DEFAULT)
    assert reads == [6]
    size = len(streams._surface_record(surfaces[0], DEFAULT))
    monkeypatch.setattr(streams, "CHUNK_BYTES", 2 * size)
    reads.clear()
    several = streams.nurbs_surfaces(surfaces, DEFAULT)
    assert sum(reads) == 6 and len(reads) >= 3 and max(reads) <= 3
    assert [streams._written(0, [g]) for g in one] == [streams._written(0, [g])
                                                         for g in several]
