"""Real CAD files (corpus/cad/, OCCT's test data) through the whole round trip:
``import`` -> ``check`` (0 errors) -> ``export`` to STEP -> read back with OCP, the
faces, shells, solids, area and volume compared with corpus/cad/manifest.json
(tests/reference/cad_roundtrip.py; area and volume within 1e-6 relative, or twice
what OCCT's own NurbsConvert of the same faces changes).

By default a representative subset runs (holes listed before the outer wire, an
assembly with names and colours, one-face closed solids, a face without a surface,
IGES loose faces, solids with voids); ``WFBRIDGE_CAD_CORPUS=all`` runs every file
(``.ci/run`` does, as its own step). A file that does not round-trip yet is a
strict xfail naming the cause, so a fix shows up as an XPASS failure.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from tests.reference import cad_roundtrip as cr

pytest.importorskip("OCP")

SUBSET = [
    "occt__occ23010.step",                   # holes listed before the outer wire
    "occt__bug22821_test.step",              # one solid, Open CASCADE
    "occt__bug28345_30338.stp",              # Pro/ENGINEER assembly, names and colours
    "occt__trj12_is1-oc-214.stp",            # assembly of 5 solids
    "occt__bug24283_spheres.stp",            # one-face closed solids (spheres)
    "occt__bug33410.step",                   # a face without a surface
    "occt__BUC50025.igs",                    # IGES, loose trimmed faces
    "occt__trj10_ap209-eb.stp",              # 2 solids of 38 shells (voids)
]

_LOOPS = ("loops that close within the CAD file's edge tolerance but not within "
          "Tolerance.closure: check reports LOOP_GAP / LOOP_NOT_CLOSED / "
          "LOOP_OUTSIDE_RANGE and the export leaves those faces out (issue 21)")
_LOOSE = ("faces outside any shell come back as one shell each: the export sews every "
          "region into a shell (issue 21)")
_CLOSED = ("one-face closed solids or surfaces (sphere, torus, a closed B-spline face): "
           "they come back with no solid, no face or another volume (the export builds "
           "no closed shell from the untrimmed periodic surface; not analysed further, "
           "issue 21)")
_MESH = ("faces without a surface (STEP TRIANGULATED_FACE): each is an IMPORT_NO_SURFACE "
         "error, nothing is written as polygons yet (issue 21)")
_SHELLS = ("solids or shells regrouped by the export: nested closed shells are not yet "
           "classified as voids, shells of a part are not kept apart (issue 21)")
_VOLUME = ("faces, shells and solids come back, the volume does not: the orientation of "
           "open shells' faces is not kept (cause not yet analysed, issue 21)")
_NURBS = ("area or volume beyond twice OCCT's own NurbsConvert change (cause not yet "
          "analysed, issue 21)")

#: what is known not to round-trip yet, per file (the table of the corpus run)
KNOWN = {
    "occt__BUC50025.igs": _LOOSE, "occt__UKI60998.igs": _LOOSE,
    "occt__bug24012_face.igs": _LOOSE, "occt__bug23591_VZ-387.igs": _LOOSE,
    "occt__bug25837_S.igs": _LOOSE, "occt__trj1_t4m-ac.stp": _LOOSE,
    "occt__bug24283_spheres.stp": _CLOSED, "occt__OCC26138_Torus.igs": _CLOSED,
    "occt__bug28414_bug_toroidal_surface.stp": _CLOSED, "occt__bug23171_tube_surf.igs": _CLOSED,
    "occt__bug24983_111FACE.stp": _CLOSED,
    "occt__bug33410.step": _MESH, "occt__nist_ftc_08_asme1_ap242-2.stp": _MESH,
    "occt__tr8_ha1_ug.stp": _SHELLS, "occt__bug33327.igs": _SHELLS,
    "occt__bm2_pe_t4-A.stp": _VOLUME,
    "occt__bug29241.stp": _NURBS, "occt__trj10_ap209-td.stp": _NURBS,
    "occt__ec_soapbox-A.stp": _NURBS,
}
for _name in ("occt__CTS17806-38038.igs", "occt__PRO10363.stp", "occt__bearing.iges",
              "occt__bug22566_test_Bad.igs", "occt__bug22869_Spring.igs",
              "occt__bug24595_281390.stp", "occt__bug27453_165-174_piattello.stp",
              "occt__bug27693_cornetta-step.stp", "occt__bug28366_fuselage.stp",
              "occt__bug29356.igs", "occt__bug31670_russian.stp",
              "occt__bug32314_corrupted.stp", "occt__bug32596_abc_0_13.step",
              "occt__bug33398.step", "occt__bug8363_f45.igs", "occt__ec_exhaust-A.stp",
              "occt__ec_turbine-A.stp", "occt__hammer.iges", "occt__occ22470.igs",
              "occt__trj10_b2-oc-214.stp", "occt__trj6_b1-ec-214.stp"):
    KNOWN[_name] = _LOOPS

ALL = sorted(cr.manifest())
FILES = ALL if os.environ.get("WFBRIDGE_CAD_CORPUS") == "all" else SUBSET


def _param(name: str):
    marks = [pytest.mark.xfail(strict=True, reason=KNOWN[name])] if name in KNOWN else []
    return pytest.param(name, id=name, marks=marks)


@pytest.mark.parametrize("name", [_param(n) for n in FILES])
def test_roundtrip(name, tmp_path):
    res = cr.roundtrip(name, tmp_path)
    # nothing silent: every face read is written or left out with its diagnostic
    assert res.faces_in == res.faces_written + res.faces_reported, res
    assert not res.problems, res.problems


def test_manifest_describes_every_file():
    files = {p.name for p in cr.CAD.iterdir() if p.suffix.lower() in
             (".step", ".stp", ".iges", ".igs")}
    entries = cr.manifest()
    assert files == set(entries)
    assert set(SUBSET) <= files and set(KNOWN) <= files
    for name, entry in entries.items():
        assert entry["source"]["repo"] == "Open-Cascade-SAS/OCCT", name
        assert len(entry["source"]["commit"]) == 40, name
        assert entry["licence"] == "LGPL-2.1 with OCCT exception", name
        assert entry["cad_system"], name
        assert {"faces", "shells", "solids", "area", "volume", "nurbs_change"} <= \
            set(entry["expect"]), name


def test_manifest_figures_are_what_occt_reads():
    """The manifest's figures are OCP's reading of the file (two small files)."""
    for name in ("occt__bug22821_test.step", "occt__BUC50025.igs"):
        want = cr.manifest()[name]["expect"]
        got = cr.figures(cr.read_shape(cr.CAD / name))
        for key in ("faces", "shells", "solids"):
            assert got[key] == want[key], (name, key)
        for key in ("area", "volume"):
            assert got[key] == pytest.approx(want[key], rel=1e-9), (name, key)


def test_outer_wire_is_the_trim_before_the_holes():
    """occ23010.step: OCCT lists a hole before the outer wire on 2 of its 4 faces
    with holes; each face is one region: its trim first, the holes after it."""
    from wfbridge.converters import cadimport

    doc = cadimport.read_cad(cr.CAD / "occt__occ23010.step")
    assert doc.report.ok, list(doc.report)
    with_holes = [s for s in doc.surfaces if s.holes]
    assert len(with_holes) == 4
    for s in with_holes:
        kinds = [lp.kind for lp in s.loops if lp.kind in ("trim", "hole")]
        assert kinds[0] == "trim" and kinds.count("trim") == 1, kinds
        assert len(s.regions()) == 1
    assert sum(max(1, len(s.regions())) for s in doc.surfaces) == 12


def test_face_without_surface_is_that_faces_diagnostic(tmp_path):
    """bug33410.step: one TRIANGULATED_FACE (no surface). The face is an
    IMPORT_NO_SURFACE error; the file still converts (no traceback) and counts it."""
    from wfbridge.converters import cadimport
    from wfbridge.diagnostics import Code

    summary = cadimport.import_cad(cr.CAD / "occt__bug33410.step", tmp_path / "a.obj")
    assert (summary.stats.faces_in, summary.stats.faces, summary.stats.skipped) == (1, 0, 1)
    doc = cadimport.read_cad(cr.CAD / "occt__bug33410.step")
    assert [d.code for d in doc.report] == [Code.IMPORT_NO_SURFACE]
    assert "TRIANGULATED_FACE" in doc.report.errors[0].message


def test_products_without_geometry_are_an_error(monkeypatch, tmp_path):
    """Parts without a shape (external references) and nothing else: IMPORT_NO_GEOMETRY
    naming them, no OBJ written."""
    from wfbridge.converters.cadimport import api
    from wfbridge.converters.cadimport.builder import PartSpec
    from wfbridge.diagnostics import Code, ConversionError

    monkeypatch.setattr(api, "read_parts",
                        lambda path, fmt: [PartSpec(None, "bolt-M6"), PartSpec(None, "nut")])
    with pytest.raises(ConversionError) as info:
        api.import_cad(cr.CAD / "occt__bug22821_test.step", tmp_path / "a.obj")
    assert info.value.diagnostic.code is Code.IMPORT_NO_GEOMETRY
    assert "'bolt-M6', 'nut'" in str(info.value)
    assert not (tmp_path / "a.obj").exists()


def test_nan_and_inf_are_never_written():
    """A free vertex at infinity beside a box: the vertex is an IMPORT_NOT_FINITE
    error, the box is written, and the OBJ holds no nan or inf."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    from OCP.TopoDS import TopoDS_Compound

    import wfbridge
    from wfbridge.converters import cadimport
    from wfbridge.diagnostics import Code

    b = BRep_Builder()
    comp = TopoDS_Compound()
    b.MakeCompound(comp)
    b.Add(comp, BRepPrimAPI_MakeBox(1.0, 2.0, 3.0).Shape())
    b.Add(comp, BRepBuilderAPI_MakeVertex(gp_Pnt(float("inf"), 0.0, 0.0)).Vertex())
    doc = cadimport.from_shape(comp)
    assert [d.code for d in doc.report.errors] == [Code.IMPORT_NOT_FINITE]
    assert len(doc.surfaces) == 6
    assert np.all(np.isfinite(doc.v))
    text = wfbridge.dumps(doc)
    assert "inf" not in text and "nan" not in text
