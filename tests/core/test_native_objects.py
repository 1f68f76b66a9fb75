"""The model objects the native tokeniser makes, and the document's item list after a read.

``_fastobj.freeform_lines`` given a path makes each line's :class:`Location` and the
``Attribute`` of ``cstype``/``deg`` lines itself (``register_classes``): they must be
the objects the constructors make (equal, same hash, repr, fields, frozen). The reader
appends items to a plain list while it reads and moves them into ``doc.items`` at once:
the :class:`ItemList` must count them as appends.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import sys

import numpy as np
import pytest

import wfbridge
from wfbridge.diagnostics import Location
from wfbridge.model import Attribute, Parm
from wfbridge.model.document import ItemList
from wfbridge.reader import scan

tokenise = scan._registered_tokeniser()
needs_native = pytest.mark.skipif(tokenise is None, reason="no native tokeniser")

TEXT = b"cstype rat bspline\n  deg 3 3\nsurf 0 1 0 1 1 2\nparm u 0 1\n   end\n"


@needs_native
def test_native_locations_are_the_constructors_locations():
    items, pos, line = tokenise(TEXT, 0, 41, sys.maxsize, "dir/f.obj")
    assert pos == len(TEXT) - 0 and line == 46
    plain, _, _ = tokenise(TEXT, 0, 41)  # without a path: (code, start, line, col, payload)
    assert len(items) == len(plain) == 5
    cols = [1, 3, 1, 1, 4]
    for (code, start, ln, loc, payload), old, col in zip(items, plain, cols, strict=True):
        want = Location("dir/f.obj", ln, col)
        assert (code, start, ln, col) == old[:4]
        assert type(loc) is Location
        assert loc == want and hash(loc) == hash(want) and repr(loc) == repr(want)
        assert str(loc) == str(want) and loc.element == ""
        assert [getattr(loc, f.name) for f in dataclasses.fields(Location)] == \
            ["dir/f.obj", ln, col, ""]
        assert dataclasses.replace(loc, col=9) == Location("dir/f.obj", ln, 9)
        with pytest.raises(dataclasses.FrozenInstanceError):
            loc.line = 1  # type: ignore[misc]
        assert not gc.is_tracked(loc)  # a str and ints: no cycle can pass through it
        if code in (7, 8):  # cstype, deg: the statement's Attribute
            kw = "cstype" if code == 7 else "deg"
            assert type(payload) is Attribute
            assert payload.keyword == kw and payload.values == old[4]
            assert payload.location is loc
            assert repr(payload) == repr(Attribute(kw, old[4], want))
            assert payload.key() == Attribute(kw, old[4], want).key()
            assert not gc.is_tracked(payload.values)  # strs or ints, as CPython untracks
        elif code == 0:  # parm: its Parm, the values as np.array makes them
            d, vals = old[4]
            want_values = np.array(vals)
            assert type(payload) is Parm and payload.direction == d
            assert type(payload.values) is np.ndarray
            assert payload.values.dtype == want_values.dtype
            assert payload.values.shape == want_values.shape
            assert payload.values.tobytes() == want_values.tobytes()
            assert payload.values.flags.owndata and payload.values.flags.writeable
            assert payload.location is loc
            assert payload.key() == Parm(d, want_values, want).key()
            assert repr(payload) == repr(Parm(d, want_values, want))
        else:
            assert payload == old[4]
            if code == 6:  # surf: its range, floats
                assert not gc.is_tracked(payload[0])


@needs_native
def test_native_objects_hold_their_references_as_made_objects():
    path = "f" + ".obj" * 3  # a str of its own
    base = sys.getrefcount(path)
    items, _, _ = tokenise(TEXT, 0, 1, sys.maxsize, path)
    assert sys.getrefcount(path) == base + 5  # one per Location
    loc, attr = items[1][3], items[1][4]
    values = attr.values
    del items
    assert sys.getrefcount(loc) == 3  # loc, attr.location and the argument
    assert sys.getrefcount(values) == 3  # values, attr.values and the argument
    del attr
    assert sys.getrefcount(loc) == 2
    assert sys.getrefcount(path) == base + 1
    del loc
    assert sys.getrefcount(path) == base


@needs_native
@pytest.mark.parametrize("classes", [(object, Attribute), (Location, dict),
                                     (Location, Location), (int, Attribute),
                                     (Location, Attribute, Location, np.array),
                                     (Location, Attribute, Parm, 3),
                                     (Location, Attribute, Parm, np.array, Parm, Parm)])
def test_register_classes_refuses_what_is_not_a_plain_slots_class(classes):
    native = scan.native()
    with pytest.raises(TypeError):
        native.register_classes(*classes)
    # the registered classes are unchanged
    items, _, _ = tokenise(b"deg 2\nparm u 0 1\n", 0, 1, sys.maxsize, "f.obj")
    assert type(items[0][3]) is Location and type(items[0][4]) is Attribute
    assert type(items[1][4]) is Parm


@needs_native
def test_a_path_needs_a_str():
    with pytest.raises(TypeError):
        tokenise(TEXT, 0, 1, sys.maxsize, b"f.obj")


@pytest.mark.parametrize("fast", ["1", "0"])
def test_the_items_read_are_counted_as_appends(fast, monkeypatch, tmp_path):
    monkeypatch.setenv("WFBRIDGE_FASTPATH", fast)
    text = "v 0 0 0\nvp 0 0\nvp 1 1\ncstype bezier\ndeg 1\ncurv2 1 2\nparm u 0 1\nend\n" \
        "g a\n# note\nv 1 0 0\nf 1 1 1\n"
    for doc in (wfbridge.loads_lenient(text)[0], wfbridge.loads(text)):
        assert type(doc.items) is ItemList
        assert doc.items.version == len(doc.items) == 9
        assert len(doc.curves2d) == 1
        doc.items.append(doc.items[0])
        assert doc.items.version == 10
    path = tmp_path / "a.obj"
    path.write_text(text)
    doc = wfbridge.read(path)
    assert doc.items.version == len(doc.items) == 9


def test_a_failed_read_keeps_what_was_read_in_the_reader(monkeypatch):
    from wfbridge.reader import Reader

    reader = Reader(strict=True)
    with pytest.raises(wfbridge.WfbridgeError):
        reader.read_text("g a\nv 0 0 0\nf 1 2 3\n")
    assert type(reader.doc.items) is ItemList
    assert reader.doc.items.version == len(reader.doc.items) >= 1
    assert reader._target is reader.doc.items


def _hits_both_ways(monkeypatch, segs_a, segs_b, eps, n, shut):
    from wfbridge.geometry import crossings

    groups = list(range(len(segs_a)))
    native = [None] * len(groups)
    with np.errstate(all="ignore"):  # the numpy form of values that are not finite
        crossings._bucket_hits(segs_a, segs_b, eps, groups, n, shut, native)
    monkeypatch.setattr(crossings, "_NATIVE_FIRST", None)
    numpy_form = [None] * len(groups)
    with np.errstate(all="ignore"):
        crossings._bucket_hits(segs_a, segs_b, eps, groups, n, shut, numpy_form)
    monkeypatch.undo()
    return native, numpy_form


@needs_native
@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("shut", [True, False])
def test_native_crossings_are_the_numpy_forms(seed, shut, monkeypatch):
    from wfbridge.geometry import crossings

    rng = np.random.default_rng(seed)
    n = int(rng.choice([4, 5, 8, 32]))
    segs_a, segs_b, eps = [], [], []
    for k in range(60):
        kind = k % 6
        if kind == 0:  # a circle, maybe bent into itself
            ang = np.sort(rng.uniform(0, 2 * np.pi, n + 1))
            poly = np.c_[np.cos(ang), np.sin(ang) * rng.choice([1.0, -0.3])]
        elif kind == 1:
            poly = np.cumsum(rng.normal(size=(n + 1, 2)), axis=0)
        elif kind == 2:  # on a grid: touching and collinear segments
            poly = np.cumsum(rng.integers(-1, 2, size=(n + 1, 2)), axis=0).astype(float)
        elif kind == 3:  # tiny and huge scales, below and above the native bound
            poly = rng.normal(size=(n + 1, 2)) * 10.0 ** float(rng.choice([-160, -20, 74,
                                                                            76, 150]))
        elif kind == 4:  # a value that is not finite: the numpy form checks the group
            poly = rng.normal(size=(n + 1, 2))
            poly[int(rng.integers(0, n + 1)), int(rng.integers(0, 2))] = \
                float(rng.choice([np.nan, np.inf]))
        else:  # a zigzag that crosses itself near the tolerance
            poly = np.c_[np.arange(n + 1.0), (np.arange(n + 1) % 2) * 1e-9]
            poly[-1] = poly[1] + [0.0, float(rng.choice([0.0, 1e-12, -1e-12]))]
        segs_a.append(np.ascontiguousarray(poly[:n]))
        segs_b.append(np.ascontiguousarray(poly[1:n + 1]))
        eps.append(float(rng.choice([0.0, 1e-12, 1e-9, 1e-3, 0.5])))
    # whole buckets (one with a value the native code leaves to numpy, one without)
    hits = 0
    for pick in (range(60), [k for k in range(60) if k % 6 not in (3, 4)]):
        a = [segs_a[k] for k in pick]
        b = [segs_b[k] for k in pick]
        e = [eps[k] for k in pick]
        native, numpy_form = _hits_both_ways(monkeypatch, a, b, e, n, shut)
        assert len(native) == len(numpy_form)
        for got, want in zip(native, numpy_form, strict=True):
            assert (got is None) == (want is None)
            if got is not None:
                assert got.dtype == want.dtype and got.shape == want.shape == (2,)
                assert got.tobytes() == want.tobytes()
                hits += 1
    assert hits >= 10
    assert crossings._native_first() is not None
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "1")
    assert crossings._native_first() is None
    monkeypatch.setenv("WFBRIDGE_NO_NATIVE", "0")
    monkeypatch.setenv("WFBRIDGE_FASTPATH", "0")
    assert crossings._native_first() is None


@needs_native
def test_native_crossings_refuse_what_does_not_fit():
    native = scan.native()
    a = np.zeros((2, 4, 2))
    with pytest.raises(ValueError):
        native.first_crossings(a, a, np.zeros(3), 4, True)
    with pytest.raises(ValueError):
        native.first_crossings(a, a, np.zeros(2), 0, True)
    assert native.first_crossings(a, a, np.array([0.0, 1e76]), 4, True) is None
    assert native.first_crossings(a, a, np.zeros(2), 4, True) == [None, None]


@pytest.mark.parametrize("seed", range(4))
def test_gaps_clearly_within_eps_are_within_by_numpys_hypot(seed):
    # seam_shifts skips its np.hypot gaps when every one is clearly within eps: whenever
    # that says so, np.hypot says so too (near the bound, at every scale)
    from wfbridge.geometry import clearly_within as _clearly_within  # seam_shifts' test

    rng = np.random.default_rng(11 + 10 * seed)
    said = 0
    for _ in range(20000):
        scale = 10.0 ** rng.uniform(-300, 300)
        p = rng.normal(size=2) * scale
        q = p + rng.normal(size=2) * scale * 10.0 ** rng.uniform(-17, 0)
        h = float(np.hypot(*(p - q)))
        eps = h * float(rng.choice([1 - 1e-15, 1.0, 1 + 1e-15, 1 + 1e-13, 1.5, 2.0]))
        if _clearly_within(p, q, eps):
            said += 1
            assert h <= eps, (p, q, eps)
    assert said > 1000
    for p, q, eps in (([np.nan, 0.0], [0.0, 0.0], 1.0), ([0.0, 0.0], [0.0, 0.0], np.nan),
                      ([np.inf, 0.0], [0.0, 0.0], np.inf), ([0.0, 0.0], [0.0, 0.0], -1.0)):
        assert not _clearly_within(np.array(p), np.array(q), eps)
    assert not _clearly_within(np.zeros(3), np.zeros(3), 1.0)  # only (u, v) points
    assert not _clearly_within(np.zeros(2, dtype=np.float32), np.zeros(2), 1.0)
    assert _clearly_within(np.zeros(2), np.zeros(2), 1e-300)


@pytest.mark.parametrize("seed", range(4))
def test_loops_clearly_closed_are_closed_by_the_norm_and_hypot_is_numpys(seed):
    from wfbridge.audit.loops import _hypot, _norm
    from wfbridge.geometry import clearly_within

    def _clearly_closed(p, q, eps):  # the loop check's test (its norm squares)
        return clearly_within(p, q, eps, squares=True)

    rng = np.random.default_rng(12 + seed)
    said = 0
    for _ in range(20000):
        scale = 10.0 ** rng.uniform(-300, 300)
        p = rng.normal(size=2) * scale
        q = p + rng.normal(size=2) * scale * 10.0 ** rng.uniform(-17, 0)
        if rng.integers(0, 4) == 0:  # one difference of zero
            q[int(rng.integers(0, 2))] = p[0]
        with np.errstate(over="ignore", under="ignore"):
            gap = _norm(p - q)
        eps = max(gap, abs(float(np.hypot(*(p - q))))) * \
            float(rng.choice([1 - 1e-15, 1.0, 1 + 1e-15, 1 + 1e-13, 1.5, 2.0]))
        if _clearly_closed(p, q, eps):
            said += 1
            assert gap <= eps, (p, q, eps)
        du, dv = float(p[0]), float(q[1])
        assert _hypot(du, dv) == float(np.hypot(du, dv)) == _hypot(du, dv)
    assert said > 1000
    # squares that overflow: the norm is inf, never clearly closed
    assert not _clearly_closed(np.array([1e200, 0.0]), np.zeros(2), 1e201)
    assert not _clearly_closed(np.array([np.nan, 0.0]), np.zeros(2), 1.0)
    assert not _clearly_closed(np.zeros(3), np.zeros(3), 1.0)
    assert _hypot(3, 4) == 5.0 and type(_hypot(3, 4)) is float
    assert math.isnan(_hypot(float("nan"), 1.0))


def _halfway_strings():
    """Decimal strings of at most 19 digits exactly halfway between two doubles: from
    2^53 on doubles are ``step`` apart, j + step / 2 is halfway (written with its
    trailing zeros as an exponent); times 5^k over 10^k, a halfway point between
    doubles 2^k times smaller."""
    out = []
    for base in (2**53, 2**54, 2**55, 2**58, 2**60, 2**63):
        step = base // 2**52
        for j in range(base, base + 200 * step, step):
            mid = j + step // 2
            t, e = mid, 0
            while t % 10 == 0:
                t, e = t // 10, e + 1
            if e:
                out.append(f"{t}e{e}")
            for k in range(0, 5):
                m = mid * 5**k
                if len(str(m)) <= 19:
                    out.append(f"{m}e-{k}")
                    if k:
                        out.append(f"{str(m)[:-k]}.{str(m)[-k:]}")
    return out


def _near_halfway_strings():
    """19-digit decimals m / 10^18 in [1, 10) that are not halfway between two doubles but
    within 2^-64 of such a point h (the 64-bit rounding of m / 10^18 is h): the extended
    step must leave them to strtod (rounding h to double would round to even)."""
    from fractions import Fraction

    out = []
    for a in range(2**52, 2**52 + 4000, 7):
        for scale in (1, 2, 4, 8):  # h in [1, 2), [2, 4), [4, 8), [8, 16)
            h = Fraction(2 * a + 1, 2**53) * scale
            if h >= 10:
                continue
            exact = h * 10**18
            m = round(exact)
            if m != exact and abs(m - exact) < Fraction(10**18 * scale, 2**64) / 2:
                out.append(f"{m}e-18")
    return out


def test_the_halfway_strings_are_halfway():
    from decimal import Decimal

    assert len(_near_halfway_strings()) > 100
    strings = _halfway_strings()
    assert len(strings) > 500
    for tok in strings:
        d, f = Decimal(tok), float(tok)
        assert d in ((Decimal(f) + Decimal(math.nextafter(f, math.inf))) / 2,
                     (Decimal(f) + Decimal(math.nextafter(f, -math.inf))) / 2), tok


@needs_native
@pytest.mark.parametrize("seed", range(8))
def test_native_numbers_of_17_to_19_digits_are_pythons_floats(seed):
    native = scan.native()
    rng = np.random.default_rng(seed)
    toks = []
    for _ in range(20000):
        ndig = int(rng.integers(15, 20))
        digits = "".join(str(int(d)) for d in rng.integers(0, 10, ndig))
        digits = str(int(rng.integers(1, 10))) + digits[1:]
        dot = int(rng.integers(0, ndig + 1))
        body = digits[:dot] + "." + digits[dot:] if dot < ndig else digits
        exp = int(rng.integers(-40, 41))
        sign = str(rng.choice(["", "-", "+"]))
        toks.append(sign + body + (f"e{exp}" if rng.integers(0, 2) else ""))
    for x in rng.normal(size=3000) * 10.0 ** rng.uniform(-30, 40, 3000):
        toks.append(repr(float(x)))
        toks.append(repr(float(np.nextafter(x, np.inf))))
    toks += _halfway_strings() + _near_halfway_strings()
    toks += ["9007199254740993", "9007199254740995", "18014398509481987", "1e27",
             "9999999999999999999e27", "1000000000000000000e-27", "0.1", "1e-27"]
    for tok in toks:
        got, want = native.parse_float(tok.encode()), float(tok)
        assert got is not None and got.hex() == want.hex(), tok


def test_stack_alike_is_np_stack():
    from wfbridge.geometry import stack_alike

    rng = np.random.default_rng(4)
    base = rng.normal(size=(6, 33, 2))
    cases = [
        [base[k] for k in range(6)],  # views of one array
        [base[k, ::2] for k in range(6)],  # strided views
        [np.ascontiguousarray(base[k]) for k in range(6)],
        [rng.integers(0, 9, size=25) for _ in range(4)],
        [np.arange(3.0)],
        [np.zeros((0, 2)) for _ in range(3)],
        [np.zeros(3), np.zeros(3, dtype=np.float32)],  # dtypes differ: np.stack promotes
        [np.zeros(3), [1.0, 2.0, 3.0]],  # not all arrays
        [np.float64(1.0), np.float64(2.0)],  # 0-d
    ]
    for arrays in cases:
        got, want = stack_alike(arrays), np.stack(arrays)
        assert got.shape == want.shape and got.dtype == want.dtype
        assert got.tobytes() == want.tobytes() and got.flags.c_contiguous
    for bad in ([], [np.zeros((4, 2)), np.zeros((4, 3))], [np.zeros(3), np.zeros(4)]):
        with pytest.raises(ValueError):
            np.stack(bad)
        with pytest.raises(ValueError):
            stack_alike(bad)


@needs_native
def test_native_make_location_is_the_constructor():
    make = scan.native().make_location
    for path, line, col in (("f.obj", 1, 1), ("<string>", 10**12, 7), ("é/ü.obj", 0, 0)):
        loc, want = make(path, line, col), Location(path, line, col)
        assert type(loc) is Location and loc == want and hash(loc) == hash(want)
        assert repr(loc) == repr(want) and not gc.is_tracked(loc)
    for bad in ((b"f", 1, 1), ("f", 1.0, 1), ("f", 1, 2**40), ("f", 1), ("f", True, 1)):
        with pytest.raises((TypeError, OverflowError)):
            make(*bad)
    # the blocks of the scanner's runs get them
    doc = wfbridge.loads("v 0 0 0\nv 1 0 0\ng a\nvp 0 0\n")
    blocks = [item for item in doc.items if type(item).__name__ == "VertexBlock"]
    assert [b.location for b in blocks] == [Location("<string>", 1, 1),
                                            Location("<string>", 4, 1)]
    assert scan.location_maker(None) is Location


@needs_native
def test_native_loops_are_the_constructors_loops():
    from wfbridge.model import Loop, Piece

    text = (b"trim 0 1 1 0.5 2.5 3\nhole -0.0 1e2 2\nscrv 0 1 12345678901\n"
            b"trim 0 1 -1\nhole 0 1 2 0 1 -2\n")
    items, _, _ = tokenise(text, 0, 1, sys.maxsize, "f.obj")
    plain, _, _ = tokenise(text, 0, 1)
    codes = [item[0] for item in items]
    assert codes == [9, 11 - 1, 11, 1, 2]
    for (code, _, ln, loc, payload), old in zip(items, plain, strict=True):
        if code < 9:
            assert payload == old[4]  # a reference that is not positive: as before
            continue
        kind = ("trim", "hole", "scrv")[code - 9]
        vals = old[4]
        pieces = [Piece(vals[i], vals[i + 1], vals[i + 2] - 1) for i in range(0, len(vals), 3)]
        loop, top = payload
        want = Loop(kind, pieces, Location("f.obj", ln, 1))
        assert type(loop) is Loop and loop.kind == kind and loop.location is loc
        assert type(loop.pieces) is list and all(type(p) is Piece for p in loop.pieces)
        assert loop.pieces == pieces  # Piece compares by value
        assert [(p.u0, p.u1, p.curve) for p in loop.pieces] == \
            [(p.u0, p.u1, p.curve) for p in pieces]
        assert [math.copysign(1, p.u0) for p in loop.pieces] == \
            [math.copysign(1, p.u0) for p in pieces]
        assert loop.key() == want.key() and repr(loop) == repr(want)
        assert top == max(p.curve for p in pieces)
        assert hash(loop.pieces[0]) == hash(pieces[0])
        with pytest.raises(dataclasses.FrozenInstanceError):
            loop.pieces[0].u0 = 2.0  # type: ignore[misc]
