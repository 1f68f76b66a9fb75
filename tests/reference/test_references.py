"""The reference implementations checked against closed forms (they are what the
B-rep and STEP tests measure the converters with, so they must be right)."""

from __future__ import annotations

import math

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import doc_region_area, occ_face_area
from wfbridge.converters.cadexport import brep


def test_reference_area_of_a_flat_trimmed_square():
    doc = wfbridge.loads(
        "v 0 0 0\nv 2 0 0\nv 0 3 0\nv 2 3 0\ncstype bezier\ndeg 1 1\n"
        "surf 0 1 0 1 1 2 3 4\nparm u 0 1\nparm v 0 1\nend\n")
    assert doc_region_area(doc, 0, 0) == pytest.approx(6.0, rel=1e-13)


def test_reference_area_of_a_sphere_octant():
    """A rational quadratic patch on the unit sphere: area pi/2 (one octant)."""
    s = math.sqrt(0.5)
    # octant: circle arcs in u (longitude 0..90) times v (latitude 0..90)
    arc = [(1, 0, 1.0), (1, 1, s), (0, 1, 1.0)]      # unit quarter circle (x, y, w)
    lat = [(1, 0, 1.0), (1, 1, s), (0, 1, 1.0)]      # (r, z, w)
    lines = []
    for r, z, wl in lat:
        for x, y, wa in arc:
            lines.append(f"v {x * r} {y * r} {z} {wa * wl}")
    text = ("\n".join(lines) + "\ncstype rat bezier\ndeg 2 2\n"
            "surf 0 1 0 1 1 2 3 4 5 6 7 8 9\nparm u 0 1\nparm v 0 1\nend\n")
    doc = wfbridge.loads(text)
    assert doc_region_area(doc, 0, 0) == pytest.approx(math.pi / 2, rel=1e-12)


def test_occ_face_area_matches_the_document_on_the_spec_trimmed_nurb():
    doc = wfbridge.read(SPEC / "trimmed-nurbs.obj")
    model = brep.build(doc)
    ref = doc_region_area(doc, 0, 0)
    assert ref == pytest.approx(2.0610816, abs=1e-7)
    assert occ_face_area(model.faces[0].face) == pytest.approx(ref, rel=1e-10)
