"""STEP round trips of every free-form corpus file: read back with OCP and compare
with the document's exact mathematics (surface points, trimmed areas)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import (
    doc_region_area,
    faces_of,
    gprop_area,
    occ_face_area,
    part_size,
    read_step,
    shared_edges,
    surface_deviation,
)
from wfbridge.converters.cadexport import brep, step
from wfbridge.diagnostics import Code

pytest.importorskip("OCP")

S = math.sqrt(0.5)

# Free-form files the spec's examples lack: every type as a surface, rational and
# not, trims given either way round, holes before a trim, multi-piece loops, a
# closed merging group.
EXTRA = {
    "taylor-surface-hole.obj": """\
# taylor surface (power basis coefficients), a hole before any trim (given CCW)
v 0 0 0
v 1 0 0
v 0 0 0.2
v 0 1 0
v 0 0 0.5
v 0 0 0
v 0 0 -0.3
v 0 0 0
v 0 0 0
vp 0.3 0.3
vp 0.6 0.3
vp 0.6 0.6
vp 0.3 0.6
cstype bezier
deg 1
curv2 1 2 3 4 1
parm u 0 1 2 3 4
end
cstype taylor
deg 2 2
surf 0 1 0 1 1 2 3 4 5 6 7 8 9
parm u 0 1
parm v 0 1
hole 0 4 1
end
""",
    "bmatrix-surface-trim.obj": """\
# bmatrix surface: Bezier in u (step 3), uniform cubic B-spline in v (step 1);
# outer loop of two pieces, the second used backwards, the loop clockwise
cstype bmatrix
deg 3 3
step 3 1
bmat u 1 -3 3 -1 0 3 -6 3 0 0 3 -3 0 0 0 1
bmat v 0.16666666666666666 -0.5 0.5 -0.16666666666666666 \\
0.6666666666666666 0 -1 0.5 0.16666666666666666 0.5 0.5 -0.5 0 0 0 0.16666666666666666
""" + "".join(f"v {i / 3:.17g} {j / 2:.17g} {0.1 * ((i * 7 + j * 3) % 5) - 0.2:.17g}\n"
              for j in range(5) for i in range(4)) + """\
vp 0.1 0.2
vp 0.5 0.1
vp 0.9 0.3
vp 0.9 1.8
vp 0.1 1.8
cstype bspline
deg 2
curv2 1 2 3
parm u 0 0 0 1 1 1
end
cstype bezier
deg 1
curv2 1 5 4 3
parm u 0 1 2 3
end
cstype bmatrix
deg 3 3
surf 0 1 0 2 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20
parm u 0 1
parm v 0 1 2
trim 1 0 1 0 3 2
end
""",
    "rational-bezier-circle-hole.obj": f"""\
# rational Bezier surface, trimmed by an exact circle (used backwards: clockwise)
# with a square hole (clockwise already)
v 0 0 0 1
v 0.5 0 0.3 2
v 1 0 0 1
v 0 0.5 0.2 0.5
v 0.5 0.5 0.8 1.5
v 1 0.5 0.1 1
v 0 1 0 1
v 0.5 1 0.4 3
v 1 1 0 1
vp 0.9 0.5 1
vp 0.9 0.9 {S!r}
vp 0.5 0.9 1
vp 0.1 0.9 {S!r}
vp 0.1 0.5 1
vp 0.1 0.1 {S!r}
vp 0.5 0.1 1
vp 0.9 0.1 {S!r}
vp 0.4 0.4
vp 0.4 0.6
vp 0.6 0.6
vp 0.6 0.4
cstype rat bezier
deg 2
curv2 1 2 3 4 5 6 7 8 1
parm u 0 1 2 3 4
end
cstype bezier
deg 1
curv2 9 10 11 12 9
parm u 0 1 2 3 4
end
cstype rat bezier
deg 2 2
surf 0 1 0 1 1 2 3 4 5 6 7 8 9
parm u 0 1
parm v 0 1
trim 4 0 1
hole 0 4 2
end
""",
    "cardinal-two-regions.obj": """\
# cardinal surface with two trim regions, the second with a hole
""" + "".join(f"v {i:.17g} {j:.17g} {0.3 * math.sin(i + 2 * j):.17g}\n"
              for j in range(5) for i in range(5)) + """\
vp 1.1 1.1
vp 1.9 1.1
vp 1.9 1.9
vp 1.1 1.9
vp 2.2 2.2
vp 2.9 2.2
vp 2.9 2.9
vp 2.2 2.9
vp 2.4 2.4
vp 2.6 2.4
vp 2.6 2.6
vp 2.4 2.6
cstype bezier
deg 1
curv2 1 2 3 4 1
parm u 0 1 2 3 4
end
curv2 5 6 7 8 5
parm u 0 1 2 3 4
end
curv2 9 10 11 12 9
parm u 0 1 2 3 4
end
cstype cardinal
deg 3 3
surf 1 3 1 3 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25
parm u 1 2 3
parm v 1 2 3
trim 0 4 1
trim 0 4 2
hole 0 4 3
end
""",
    "bspline-special.obj": """\
# clamped bicubic B-spline, a trim of three curv2, a special curve and points
""" + "".join(f"v {i:.17g} {j:.17g} {0.1 * (i - 2) * (j - 1.5):.17g}\n"
              for j in range(4) for i in range(5)) + """\
vp 0.25 0.2
vp 1.75 0.2
vp 1.75 0.8
vp 0.25 0.8
vp 0.5 0.4
vp 1.0 0.6
vp 1.5 0.4
vp 0.75 0.5
vp 0.5
vp 1.0
cstype bezier
deg 1
curv2 1 2
parm u 0 1
sp 9
end
curv2 2 3 4
parm u 0 1 2
end
curv2 4 1
parm u 0 1
end
deg 2
curv2 5 6 7
parm u 0 1
end
cstype bspline
deg 3 3
surf 0 2 0 1 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20
parm u 0 0 0 0 1 2 2 2 2
parm v 0 0 0 0 1 1 1 1
trim 0 1 1 0 2 2 0 1 3
scrv 0.1 0.9 4
sp 8
end
""",
    "mg-cube.obj": """\
# six bilinear Bezier patches of a cube, in one merging group: one solid
v 0 0 0
v 2 0 0
v 0 2 0
v 2 2 0
v 0 0 2
v 2 0 2
v 0 2 2
v 2 2 2
mg 1 0.001
cstype bezier
deg 1 1
surf 0 1 0 1 1 3 2 4
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 5 6 7 8
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 1 2 5 6
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 3 7 4 8
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 1 5 3 7
parm u 0 1
parm v 0 1
end
surf 0 1 0 1 2 4 6 8
parm u 0 1
parm v 0 1
end
""",
}

def _has_surfaces(path) -> bool:
    doc = wfbridge.read_lenient(path)[0]
    if doc.legacy:
        wfbridge.upgrade(doc)
    return bool(doc.surfaces)


SPEC_FREEFORM = sorted(p.name for p in SPEC.glob("*.obj") if _has_surfaces(p))

# Diagnostics a file is expected to give in the B-rep pass (others are failures).
EXPECTED = {"connectivity-as-printed.obj": {Code.BREP_CON_MISMATCH}}


def _path(name: str, tmp_path):
    if name in EXTRA:
        p = tmp_path / name
        p.write_text(EXTRA[name])
        return p
    return SPEC / name


@pytest.mark.parametrize("name", SPEC_FREEFORM + sorted(EXTRA))
def test_step_round_trip_matches_the_exact_mathematics(name, tmp_path):
    src = _path(name, tmp_path)
    doc, report = wfbridge.read_lenient(src)
    if doc.legacy:
        wfbridge.upgrade(doc)
    report = wfbridge.Report()
    out = tmp_path / (src.stem + ".step")
    summary = step.export(doc, out, report=report)
    brep_codes = {d.code for d in report if 500 <= d.code.value < 600}
    assert brep_codes == EXPECTED.get(name, set()), [str(d) for d in report]

    shape = read_step(out)
    faces = faces_of(shape)
    regions = [(i, r) for i, s in enumerate(doc.surfaces) for r in range(len(s.regions()))]
    assert len(faces) == len(regions) == summary.faces
    size = part_size(doc)
    for face in faces:
        assert brep.check_shape(face) == []
        assert surface_deviation(face, doc.surfaces) <= 1e-9 * size

    ref = sorted(doc_region_area(doc, i, r) for i, r in regions)
    got = sorted(occ_face_area(f) for f in faces)
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-12 * size * size)
    # OCCT's own adaptive area is a loose sanity check only: on rational faces it
    # stops early (5.3646 instead of 5.3676 on rational-bspline-surface.obj even at
    # eps=1e-12, where a 135 000-triangle mesh gives 5.36756)
    kernel = sorted(gprop_area(f) for f in faces)
    np.testing.assert_allclose(kernel, ref, rtol=1e-3)
    text = out.read_text()
    if any(s.trims or s.holes for s in doc.surfaces):
        assert "PCURVE" in text


def test_spec_trimmed_nurb_area(tmp_path):
    """The spec's trimmed NURB: 2.0610816 (2.0611 to four digits).

    BRepGProp with eps=1e-9 says 2.0608: its adaptive integration stops early on
    this rational face (eps=1e-12 gives 2.06107; a fine mesh converges to 2.06108).
    """
    doc = wfbridge.read(SPEC / "trimmed-nurbs.obj")
    out = tmp_path / "t.step"
    step.export(doc, out)
    (face,) = faces_of(read_step(out))
    assert doc_region_area(doc, 0, 0) == pytest.approx(2.0610816, abs=5e-8)
    assert occ_face_area(face) == pytest.approx(2.0610816, abs=5e-8)
    assert round(occ_face_area(face), 4) == 2.0611


def test_two_trim_regions_area_is_exactly_024(tmp_path):
    doc = wfbridge.read(SPEC / "two-trim-regions.obj")
    out = tmp_path / "t.step"
    step.export(doc, out)
    faces = faces_of(read_step(out))
    assert len(faces) == 2
    areas = [occ_face_area(f) for f in faces]
    assert sum(areas) == pytest.approx(0.24, abs=1e-14)
    assert areas == pytest.approx([0.12, 0.12], abs=1e-14)


@pytest.mark.parametrize("name", ["merge-group.obj", "connectivity.obj"])
def test_joined_surfaces_read_back_as_one_shell_with_a_shared_edge(name, tmp_path):
    from OCP.TopAbs import TopAbs_SHELL

    doc = wfbridge.read(SPEC / name)
    out = tmp_path / "t.step"
    summary = step.export(doc, out)
    assert (summary.faces, summary.shells) == (2, 1)
    shape = read_step(out)
    shells = brep.explore(shape, TopAbs_SHELL)
    assert len(shells) == 1
    assert len(faces_of(shells[0])) == 2
    assert shared_edges(shells[0]) == 1
    assert brep.check_shape(shells[0]) == []


def test_connectivity_as_printed_converts_with_a_diagnostic(tmp_path):
    doc, report = wfbridge.read_lenient(SPEC / "connectivity-as-printed.obj")
    out = tmp_path / "t.step"
    summary = step.export(doc, out, report=report)
    assert report.has(Code.BREP_CON_MISMATCH)
    d = next(d for d in report if d.code == Code.BREP_CON_MISMATCH)
    assert d.location.line == 31
    assert (summary.faces, summary.shells) == (2, 0)
    assert len(faces_of(read_step(out))) == 2


def test_closed_merging_group_reads_back_as_a_solid(tmp_path):
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_SOLID

    src = _path("mg-cube.obj", tmp_path)
    out = tmp_path / "cube.step"
    summary = step.export(src, out)
    assert (summary.faces, summary.shells, summary.solids) == (6, 1, 1)
    solids = brep.explore(read_step(out), TopAbs_SOLID)
    assert len(solids) == 1
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(solids[0], props)
    assert props.Mass() == pytest.approx(8.0, rel=1e-12)
