"""OBJ -> STEP -> OBJ for every free-form corpus file: the existing export
(wfbridge.converters.cadexport.step) and the import (wfbridge.converters.cadimport) in turn.
Every re-imported surface equals the surface it came from to 1e-12 relative at
sampled (u, v), the trims and holes come back, and the trimmed areas (Green's
theorem on each document alone) agree to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from wfbridge.converters import cadimport
from wfbridge.converters.cadexport import step

pytest.importorskip("OCP")

FREEFORM = sorted(p for p in SPEC.glob("*.obj") if "\nsurf " in "\n" + p.read_text())

# What the round trip changes on purpose, per file (everything else must be equal):
# merge-group.obj's two surfaces are 0.066 apart; the export sews them (mg 0.5), so
# in the STEP one face is bounded by the sewn edge, no longer by its range: one
# trim more, and the shared edge is a con.
CHANGES = {"merge-group.obj": {"trims": 1, "con": 1}}
# connectivity-as-printed.obj: the spec's con has an empty range (406): not joined,
# so there is no shared edge to read back.
CHANGES["connectivity-as-printed.obj"] = {"con": -1, "trims": -2}
# connectivity*.obj: each trim is the whole range of its surface. The export writes
# one edge per straight side (edges end at corners, issue 11), so the face read back
# is bounded by its surface's own boundary and is imported as the untrimmed surface,
# the same face (docs/import.md): no trim comes back.
CHANGES["connectivity.obj"] = {"trims": -2}


def _grid(surface, n: int = 9):
    u0, u1, v0, v1 = surface.range
    u, v = np.meshgrid(np.linspace(u0, u1, n), np.linspace(v0, v1, n))
    return u.ravel(), v.ravel()


def _deviation(original, back) -> float:
    """Largest distance of the two surfaces over the re-imported surface's range,
    relative to its size."""
    u, v = _grid(back)
    pa, pb = original.evaluate(u, v), back.evaluate(u, v)
    size = max(1.0, float(np.ptp(pa, axis=0).max()))
    return float(np.abs(pa - pb).max()) / size


def _area(doc, index: int) -> list[float]:
    """The areas of a surface's faces (one per region; the range when it has none),
    from the document alone (Green's theorem, tests/reference/brep.py)."""
    from tests.reference.brep import _Line, _loop_integral, doc_region_area

    el = doc.surfaces[index]
    if el.regions():
        return [doc_region_area(doc, index, r) for r in range(len(el.regions()))]
    geom = el.geometry()
    s0, s1, t0, t1 = el.range
    uk = np.unique(np.clip(el.to_nurbs().knots_u, s0, s1))
    corners = [(s0, t0), (s1, t0), (s1, t1), (s0, t1)]
    rect = [(0.0, 1.0, _Line(corners[i], corners[(i + 1) % 4])) for i in range(4)]
    return [abs(_loop_integral(lambda u, v: geom.derivatives(u, v)[1:], uk, s0, rect))]


def _faces_of(doc) -> list[tuple[int, int, int]]:
    """(surface, trims, holes) of every face the export makes: one per region."""
    out = []
    for i, s in enumerate(doc.surfaces):
        regions = s.regions() or [(None, [])]
        for outer, holes in regions:
            out.append((i, 0 if outer is None else 1, len(holes)))
    return out


@pytest.mark.parametrize("path", FREEFORM, ids=lambda p: p.name)
def test_obj_step_obj(path, tmp_path):
    doc, report = wfbridge.read_lenient(path)
    out = tmp_path / (path.stem + ".step")
    exported = step.export(doc, out, report=report)
    back = cadimport.read_cad(out)
    assert back.report.ok, list(back.report)
    faces = _faces_of(doc)
    assert exported.faces == len(faces) == len(back.surfaces)
    # each re-imported surface: the original surface it equals, to 1e-12 relative
    matched: dict[int, int] = {}
    for s in back.surfaces:
        dev = [_deviation(o, s) for o in doc.surfaces]
        best = int(np.argmin(dev))
        assert dev[best] <= 1e-12, (path.name, dev[best])
        matched[best] = matched.get(best, 0) + 1
    assert matched == {i: sum(1 for f in faces if f[0] == i) for i in {f[0] for f in faces}}
    change = CHANGES.get(path.name, {})
    if change.get("areas", True):
        # the trimmed areas of each source surface's faces come back to 1e-9
        back_areas: dict[int, list[float]] = {}
        for k, s in enumerate(back.surfaces):
            best = int(np.argmin([_deviation(o, s) for o in doc.surfaces]))
            back_areas.setdefault(best, []).extend(_area(back, k))
        for i, areas in back_areas.items():
            want = sorted(_area(doc, i))
            assert np.allclose(sorted(areas), want, rtol=1e-9, atol=0), (path.name, i)
    trims = sum(len(s.trims) for s in back.surfaces)
    holes = sum(len(s.holes) for s in back.surfaces)
    assert trims == sum(f[1] for f in faces) + change.get("trims", 0)
    assert holes == sum(f[2] for f in faces) + change.get("holes", 0)
    assert len(back.connections) == len(doc.connections) + change.get("con", 0)


def test_every_freeform_file_is_covered():
    names = {p.name for p in FREEFORM}
    assert {"trimmed-nurbs.obj", "two-trim-regions.obj", "merge-group.obj",
            "connectivity.obj", "trim-special-curve.obj"} <= names
    assert set(CHANGES) <= names


def test_special_curves_and_points_come_back_from_brep(tmp_path):
    """``.brep`` keeps the export's INTERNAL edges and vertices of a face (scrv, sp):
    they come back as scrv and a 2D sp at the same (u, v)."""
    doc, report = wfbridge.read_lenient(SPEC / "trim-special-curve.obj")
    step.export(doc, tmp_path / "curve.brep", report=report)
    back = cadimport.read_cad(tmp_path / "curve.brep")
    (s,) = back.surfaces
    assert [lp.kind for lp in s.loops].count("scrv") == 1 and len(s.trims) == 1
    scrv = next(lp for lp in s.loops if lp.kind == "scrv").pieces[0]
    want = doc.surfaces[0].special_curves[0].pieces[0]
    ends = back.curves2d[scrv.curve].evaluate([scrv.u0, scrv.u1])
    orig = doc.curves2d[want.curve].evaluate([want.u0, want.u1])
    assert np.allclose(sorted(map(tuple, ends)), sorted(map(tuple, orig)), atol=1e-12)

    doc, report = wfbridge.read_lenient(SPEC / "trim-special-points.obj")
    step.export(doc, tmp_path / "points.brep", report=report)
    back = cadimport.read_cad(tmp_path / "points.brep")
    (s,) = back.surfaces
    want = doc.vp[doc.surfaces[0].special_points][:, :2]
    assert np.allclose(back.vp[s.special_points][:, :2], want, atol=1e-12)
    assert wfbridge.check(back).ok
