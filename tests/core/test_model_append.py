"""The model's appends: ``Document.add_faces`` (vectorised) builds what ``add_face`` one
at a time builds, and ``PolygonData.extend`` (amortised, buffers grown by doubling)
gives the arrays ``np.concatenate`` gives, whatever was held or replaced in between."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from wfbridge.model import Document
from wfbridge.model.polygons import PolygonData
from wfbridge.writer import dumps


def arrays(pd: PolygonData) -> list[tuple[str, list]]:
    return [(a.dtype.str, a.tolist()) for a in (pd.corners, pd.offsets, pd.state, pd.line)]


@pytest.mark.parametrize("parts", [("v",), ("v", "vt"), ("v", "vn"), ("v", "vt", "vn")])
def test_add_faces_is_add_face_repeated(parts):
    rng = np.random.default_rng(3)
    refs = {p: rng.integers(0, 50, size=(40, 4)) for p in parts}
    one, many = Document(), Document()
    points = rng.random((50, 3))
    for doc in (one, many):
        doc.add_vertices("v", points)
        doc.set("usemtl", "red")
    for k in range(40):
        one.add_face(*(refs[p][k] if p in refs else None for p in ("v", "vt", "vn")))
    assert many.add_faces(*(refs.get(p) for p in ("v", "vt", "vn"))) == (0, 40)
    assert arrays(one.faces) == arrays(many.faces)
    assert dumps(one) == dumps(many)


def test_extend_matches_concatenate_and_keeps_old_views():
    rng = np.random.default_rng(5)
    pd = PolygonData()
    ref = {"corners": np.zeros((0, 3), np.int64), "offsets": np.zeros(1, np.int64),
           "state": np.zeros(0, np.int32), "line": np.zeros(0, np.int64)}
    held = []
    for step in range(60):
        sizes = rng.integers(1, 6, size=int(rng.integers(0, 4)))
        corners = rng.integers(-1, 99, size=(int(sizes.sum()), 3))
        state = rng.integers(0, 3, size=len(sizes))
        line = rng.integers(1, 999, size=len(sizes))
        held.append((pd.corners, pd.corners.copy(), pd.offsets, pd.offsets.copy()))
        start, stop = pd.extend(corners, sizes, state, line)
        assert (start, stop) == (len(ref["offsets"]) - 1, len(ref["offsets"]) - 1 + len(sizes))
        ref["corners"] = np.concatenate([ref["corners"], corners])
        ref["offsets"] = np.concatenate([ref["offsets"],
                                         ref["offsets"][-1] + np.cumsum(sizes)])
        ref["state"] = np.concatenate([ref["state"], state.astype(np.int32)])
        ref["line"] = np.concatenate([ref["line"], line])
        for name, want in ref.items():
            got = getattr(pd, name)
            assert got.dtype == want.dtype and np.array_equal(got, want), (step, name)
        if step == 30:  # replaced from outside: the next extend starts from the new one
            pd.corners = pd.corners.copy()
            pd.line = pd.line.astype(np.int64)
    for view, values, offs, offvalues in held:  # views taken earlier are untouched
        assert np.array_equal(view, values) and np.array_equal(offs, offvalues)


def test_copies_and_pickles_do_not_share_buffers():
    pd = PolygonData()
    pd.extend(np.zeros((3, 3)), [3], [0], [1])
    twin = copy.deepcopy(pd)
    back = pickle.loads(pickle.dumps(pd))
    assert "_spare" not in back.__dict__
    pd.extend(np.ones((3, 3)), [3], [0], [2])
    twin.extend(np.full((4, 3), 7), [4], [1], [3])
    back.extend(np.full((2, 3), 5), [2], [1], [4])
    assert pd.corners[3:].tolist() == [[1, 1, 1]] * 3
    assert twin.corners[3:].tolist() == [[7, 7, 7]] * 4
    assert back.corners[3:].tolist() == [[5, 5, 5]] * 2
    assert len(pd) == len(twin) == len(back) == 2


def test_add_faces_of_nothing_and_one_corner_each():
    doc = Document()
    assert doc.add_faces(np.zeros((0, 3))) == (0, 0)
    assert doc.add_faces(np.array([[4, 5, 6]])) == (0, 1)
    assert doc.faces.corners.tolist() == [[4, -1, -1], [5, -1, -1], [6, -1, -1]]


def test_add_vertices_one_call_at_a_time_matches_concatenate():
    rng = np.random.default_rng(9)
    doc = Document()
    want = {"v": np.zeros((0, 4)), "vt": np.zeros((0, 3)), "color": np.zeros((0, 3))}
    for step in range(50):
        rows = rng.random((int(rng.integers(0, 4)), 3))
        if step % 2:
            doc.add_vertices("v", rows, color=rows[:, ::-1])
            full = np.column_stack([rows, np.ones(len(rows))])
            want["v"] = np.concatenate([want["v"], full])
            want["color"] = np.concatenate([want["color"], rows[:, ::-1]])
        else:
            doc.add_vertices("vt", rows[:, :2])
            full = np.column_stack([rows[:, :2], np.zeros(len(rows))])
            want["vt"] = np.concatenate([want["vt"], full])
        if step == 20:  # replaced from outside: the next append starts from it
            doc.v = doc.v.copy()
    assert np.array_equal(doc.v, want["v"]) and np.array_equal(doc.vt, want["vt"])
    assert np.array_equal(doc.v_color, want["color"])
    back = pickle.loads(pickle.dumps(doc))
    assert "_spare" not in back.__dict__ and np.array_equal(back.v, doc.v)
    assert dumps(back) == dumps(doc)
