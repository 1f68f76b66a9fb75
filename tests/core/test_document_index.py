"""The element index behind ``Document.curves2d``/``surfaces``/``curves``/...: the same
lists as a linear scan of ``iter_items`` after every kind of change to the items."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

import wfbridge
from tests.helpers import corpus_files
from wfbridge.model import Document
from wfbridge.model.document import ItemList
from wfbridge.model.elements import Curve, Curve2D, Surface
from wfbridge.model.items import Call, Comment, Connection, SupersededElement

KINDS = {"curves": Curve, "curves2d": Curve2D, "surfaces": Surface,
         "connections": Connection, "legacy": SupersededElement}


def scan(doc: Document, cls: type) -> list:
    """The independent answer: every item of exactly ``cls`` in file order."""
    return [i for i in doc.iter_items() if type(i) is cls]


def assert_same(doc: Document) -> None:
    for name, cls in KINDS.items():
        want = scan(doc, cls)
        for got in (getattr(doc, name), doc.shared(cls)):
            assert len(got) == len(want), name
            assert all(a is b for a, b in zip(got, want, strict=True)), name


def curve2d(doc: Document, x: float = 0.0) -> Curve2D:
    start = len(doc.vp)
    doc.add_vertices("vp", [[x, 0.0], [x + 1.0, 1.0]])
    return doc.add_curve2d("bspline", 1, [start, start + 1], [0.0, 0.0, 1.0, 1.0])


def surface(doc: Document) -> Surface:
    start = len(doc.v)
    doc.add_vertices("v", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    return doc.add_surface("bspline", (1, 1), [start + i for i in range(4)],
                           [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0], (0, 1, 0, 1))


def test_lookups_follow_the_builder():
    doc = Document()
    assert_same(doc)
    made = []
    for k in range(5):
        made.append(curve2d(doc, float(k)))
        assert doc.curves2d == made          # the index is rebuilt after each add
        assert_same(doc)
    s = surface(doc)
    assert doc.surfaces == [s]
    c = doc.add_connect(0, 0.0, 1.0, 0, 0, 0.0, 1.0, 1)
    assert doc.connections == [c]
    assert_same(doc)


def test_lookups_follow_direct_list_changes():
    doc = Document()
    a, b, c = curve2d(doc), curve2d(doc, 2.0), curve2d(doc, 4.0)
    assert doc.curves2d == [a, b, c]
    items = doc.items
    assert isinstance(items, ItemList)
    i = items.index(b)
    items[i] = Comment(" replaced")
    assert doc.curves2d == [a, c]
    items.insert(0, b)
    assert doc.curves2d == [b, a, c]
    del items[0]
    assert doc.curves2d == [a, c]
    items.remove(c)
    assert doc.curves2d == [a]
    items.extend([c, b])
    assert doc.curves2d == [a, c, b]
    items += [Comment(" x")]
    items.pop(items.index(a))
    assert doc.curves2d == [c, b]
    items.reverse()
    assert doc.curves2d == [b, c]
    items.sort(key=lambda it: 0 if it is c else 1)
    assert doc.curves2d[0] is c
    items[1:3] = []
    assert_same(doc)
    items.clear()
    assert doc.curves2d == []
    assert_same(doc)


def test_assigning_items_resets_the_index():
    doc = Document()
    a = curve2d(doc)
    assert doc.curves2d == [a]
    doc.items = [Comment(" only a comment")]
    assert isinstance(doc.items, ItemList)
    assert doc.curves2d == []
    doc.items = [a, a]
    assert doc.curves2d == [a, a]
    assert_same(doc)


def test_call_contents_are_indexed_and_followed():
    doc = Document()
    a = curve2d(doc)
    call = Call("part.obj")
    doc.items.append(call)
    inner = Curve2D(a.attrs, np.array([0, 1]), list(a.body), a.state)
    call.items.append(inner)                 # a plain list inside the call
    assert doc.curves2d == [a, inner]
    nested = Call("deeper.obj")
    call.items.append(nested)
    deep = Curve2D(a.attrs, np.array([0, 1]), list(a.body), a.state)
    nested.items.append(deep)
    assert doc.curves2d == [a, inner, deep]
    call.items = []                          # a new list
    assert doc.curves2d == [a]
    assert_same(doc)


def test_returned_lists_are_copies():
    doc = Document()
    a = curve2d(doc)
    got = doc.curves2d
    got.append("not an element")
    got.clear()
    assert doc.curves2d == [a]


def test_copies_and_pickles_keep_consistent_lookups():
    doc = Document()
    curve2d(doc)
    surface(doc)
    assert len(doc.curves2d) == 1            # index built before copying
    for other in (copy.deepcopy(doc), pickle.loads(pickle.dumps(doc))):
        assert isinstance(other.items, ItemList)
        assert_same(other)
        assert all(x is not y for x, y in zip(other.curves2d, doc.curves2d, strict=True))
        curve2d(other, 3.0)
        assert len(other.curves2d) == 2 and len(doc.curves2d) == 1
        assert_same(other)


@pytest.mark.parametrize("path", corpus_files(), ids=lambda p: p.name)
def test_corpus_lookups_equal_a_linear_scan(path):
    doc, _ = wfbridge.read_lenient(str(path))
    assert_same(doc)


def test_shared_is_one_tuple_until_the_document_changes():
    """``doc.shared(cls)`` does not copy (lookups inside loops over elements stay O(1));
    ``doc.curves2d`` stays a new list each time (callers may change it)."""
    doc = Document()
    a, b = curve2d(doc), curve2d(doc, 2.0)
    first = doc.shared(Curve2D)
    assert first == (a, b) and doc.shared(Curve2D) is first
    got = doc.curves2d
    got.append("not in the document")
    assert doc.curves2d == [a, b] and doc.curves2d is not doc.curves2d
    c = curve2d(doc, 4.0)
    assert doc.shared(Curve2D) == (a, b, c) and first == (a, b)
    assert doc.shared(Surface) == ()
