"""Face checks in batches (``converters/cadexport/brep/pending.py``): the faces of many surfaces
are checked in one loop after they are built. Whatever the batch, every face is
checked, a face that fails is repaired or dropped as before, a check that raises
skips its surface only, and the faces and the report come in surface order: the
same model for a batch of 1 (each surface checked as soon as it is built), of a few,
of the whole file and in the worker processes."""

from __future__ import annotations

import multiprocessing
from dataclasses import replace

import pytest

pytest.importorskip("OCP")

import wfbridge  # noqa: E402
from tests.converters.test_parallel import SMALL, brep_bytes, patches, summary, write  # noqa: E402
from wfbridge.converters.cadexport import parallel  # noqa: E402
from wfbridge.converters.cadexport.brep import build, pending  # noqa: E402
from wfbridge.diagnostics import Code  # noqa: E402
from wfbridge.limits import DEFAULT_LIMITS  # noqa: E402

FIXED, RAISES = 5, 11   # 0-based surfaces whose check is made to fail / to raise
DROPPED = 7             # two regions: the first fails its check, the second its building
BAD = (2, 14)           # trims that leave the surface: errors while building


def two_region_patches() -> str:
    """``patches(23, ...)`` with a second region on surfaces DROPPED and RAISES whose
    trim leaves the surface."""
    lines, surfs = [], 0
    for line in patches(23, bad=BAD, con=(17, 18), merge=(8, 10)).splitlines():
        lines.append(line)
        surfs += line.startswith("surf ")
        if line.startswith("trim ") and surfs in (DROPPED + 1, RAISES + 1):
            lines.append("trim 0 3 3")
    return "\n".join(lines) + "\n"


def surface_of(face) -> int:
    """Which patch a face is: patch k spans x in [k, k + 1]."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(face, box)
    return int(round(box.CornerMin().X()))


@pytest.fixture
def checks(monkeypatch):
    """The batched check, with the faces of surfaces FIXED and DROPPED failing it
    (ShapeFix then repairs FIXED's, which are valid, and is made to give up on
    DROPPED's) and surface RAISES's check raising; the surfaces checked are recorded."""
    from OCP.Standard import Standard_Failure

    from wfbridge.converters.cadexport.brep import faces

    real, real_fix = pending.check_shape, faces._try_fix
    seen: list[int] = []

    def check(face):
        k = surface_of(face)
        seen.append(k)
        if k in (FIXED, DROPPED):
            return ["BRepCheck_Injected"]
        if k == RAISES:
            raise Standard_Failure("injected check failure")
        return real(face)

    monkeypatch.setattr(pending, "check_shape", check)
    monkeypatch.setattr(faces, "_try_fix",
                        lambda f: None if surface_of(f) == DROPPED else real_fix(f))
    return seen


def test_every_batch_gives_the_same_model_in_surface_order(tmp_path, checks):
    path = write(tmp_path, "p.obj", two_region_patches())
    doc = wfbridge.read_lenient(str(path))[0]
    models = {b: build(doc, limits=replace(DEFAULT_LIMITS, brep_check_batch=b))
              for b in (1, 2, 7, 10_000)}
    if "fork" in multiprocessing.get_all_start_methods():   # the patch reaches the workers
        models["workers"] = parallel.build(doc, workers=2,
                                           limits=replace(SMALL, brep_check_batch=2))
    first = summary(models[1])
    for b, model in models.items():
        assert summary(model) == first, b
        assert brep_bytes(model, tmp_path / f"{b}.brep") == brep_bytes(models[1],
                                                                      tmp_path / "1.brep")
    model = models[10_000]
    # every face built was checked (the seamless bilinear patches: one face each)
    assert sorted(set(checks)) == sorted(set(range(23)) - set(BAD))
    assert {r.surface for r in model.faces} == set(range(23)) - set(BAD) - {RAISES, DROPPED}
    # the repaired face is there and says why; the raising check skipped its surface
    (fix,) = model.report.fixes
    assert fix.code == Code.BREP_FIXED and "BRepCheck_Injected" in fix.message
    assert f"surf {FIXED + 1} region 1" in fix.message
    assert fix.location.line == doc.surfaces[FIXED].location.line
    # the errors in surface order, though the checks ran after the building of all:
    # [trim of 3, check of 8 region 1, trim of 8 region 2 (built after region 1 was
    # checked, when each face was checked as it was made), check of 12 (its region 2,
    # never built then, reports nothing), trim of 15]
    errors = model.report.errors
    assert [d.code for d in errors] == [
        Code.BREP_TRIM_FAILED, Code.BREP_FACE_INVALID, Code.BREP_TRIM_FAILED,
        Code.BREP_SURFACE_FAILED, Code.BREP_TRIM_FAILED]
    assert f"surf {DROPPED + 1} region 1: face fails" in errors[1].message
    assert f"surf {DROPPED + 1} region 2:" in errors[2].message
    assert f"surf {RAISES + 1}:" in errors[3].message
    assert "injected check failure" in errors[3].message
    assert errors[3].location.line == doc.surfaces[RAISES].location.line
    lines = [d.location.line for d in errors]
    assert lines == sorted(lines)


def test_a_failing_face_is_dropped_with_its_error(tmp_path, monkeypatch):
    # ShapeFix cannot repair what the check keeps refusing: the region is skipped
    from wfbridge.converters.cadexport.brep import faces

    path = write(tmp_path, "p.obj", patches(4))
    doc = wfbridge.read_lenient(str(path))[0]
    monkeypatch.setattr(pending, "check_shape", lambda f: ["BRepCheck_Injected"])
    monkeypatch.setattr(faces, "_try_fix", lambda f: None)
    model = build(doc)
    assert model.faces == []
    assert [d.code for d in model.report.errors] == [Code.BREP_FACE_INVALID] * 4
    assert all("fails BRepCheck_Analyzer (BRepCheck_Injected)" in d.message
               for d in model.report.errors)
    assert [d.location.line for d in model.report.errors] == \
        [s.location.line for s in doc.surfaces]


def test_a_split_surface_keeps_the_faces_made_before_a_region_raises(monkeypatch):
    # a surface cut at a discontinuity (one region per cell) whose second region's
    # check raises: the first region's face stays, the surface's error says the rest
    # was skipped
    from OCP.Standard import Standard_Failure

    from tests.converters.test_brep_jumps import _surface_case
    from wfbridge.converters.cadexport.brep import faces

    text, *_ = _surface_case("taylor", False, meet=False)
    loops = ("vp 0.2 0.2\nvp 0.8 0.2\nvp 0.8 0.8\nvp 0.2 0.8\nvp 0.2 0.2\n"
             "vp 1.2 0.2\nvp 1.8 0.2\nvp 1.8 0.8\nvp 1.2 0.8\nvp 1.2 0.2\n"
             "cstype bspline\ndeg 1\ncurv2 1 2 3 4 5\nparm u 0 0 1 2 3 4 4\nend\n"
             "curv2 6 7 8 9 10\nparm u 0 0 1 2 3 4 4\nend\n")
    doc = wfbridge.loads(loops + text.replace("end\n", "") + "trim 0 4 1\ntrim 0 4 2\nend\n")
    whole = build(doc)
    assert [(r.surface, r.region) for r in whole.faces] == [(0, 0), (0, 1)]
    real, calls = faces.check_shape, []

    def check(face):
        calls.append(1)
        if len(calls) == 2:
            raise Standard_Failure("injected")
        return real(face)

    monkeypatch.setattr(faces, "check_shape", check)
    model = build(doc)
    assert [(r.surface, r.region) for r in model.faces] == [(0, 0)]
    (err,) = model.report.errors
    assert err.code == Code.BREP_SURFACE_FAILED and "injected; skipped" in err.message
    # the cut is reported; the cells are not sewn (the surface did not finish)
    assert [d.code for d in model.report.warnings] == [Code.BREP_DISCONTINUOUS]
