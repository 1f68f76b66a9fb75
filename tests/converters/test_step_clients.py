"""Issue 11: every output read back in every client: OCP's readers (STEP, IGES, .brep),
build123d's and cadquery's importers (STEP, .brep; neither has an IGES importer).
Asserted: every face valid, the face count of the export, the area with OCCT's DEFAULT
integration within 1e-3 of the independent reference (Green's theorem over the trims,
Newell areas of the polygons), and the names and colours cadquery and build123d find."""

from __future__ import annotations

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import (
    CLIENTS,
    build123d_names_and_colours,
    cadquery_names_and_colours,
    default_area,
    faces_of,
    is_valid,
    reference_area,
)
from wfbridge.converters.cadexport import step

pytest.importorskip("OCP")
pytest.importorskip("build123d")
pytest.importorskip("cadquery")

FILES = ["square.obj", "bspline-surface.obj", "cardinal-surface.obj",
         "rational-bspline-surface.obj", "trimmed-nurbs.obj", "two-trim-regions.obj",
         "trim-special-curve.obj", "trim-special-points.obj", "connectivity.obj",
         "merge-group.obj", "cube-materials.obj", "cube-groups.obj",
         "legacy-bezier-patch-30.obj", "surface-approximation.obj", "squares-normals.obj"]

CUBE = {"front": (1.0, 0.0, 0.0), "back": (0.0, 0.0, 1.0), "right": (0.0, 1.0, 0.0),
        "top": (1.0, 0.84, 0.0), "left": (1.0, 0.5, 0.0), "bottom": (0.5, 0.0, 0.5)}


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    out = {}
    folder = tmp_path_factory.mktemp("exports")
    for name in FILES:
        doc = wfbridge.read(SPEC / name)
        ref = reference_area(doc)
        for fmt in ("step", "iges", "brep"):
            path = folder / f"{name[:-4]}.{fmt}"
            s = step.export(doc, path)
            out[name, fmt] = (path, s.faces, ref)
    return out


@pytest.mark.parametrize("client", sorted(CLIENTS), ids=lambda c: f"{c[0]}-{c[1]}")
def test_every_client_reads_valid_faces_with_the_right_default_area(client, exports):
    fmt, _ = client
    read = CLIENTS[client]
    worst = 0.0
    for name in FILES:
        path, n_faces, ref = exports[name, fmt]
        shape = read(path)
        faces = faces_of(shape)
        assert len(faces) == n_faces, (name, len(faces), n_faces)
        assert all(is_valid(f) for f in faces), name
        err = abs(default_area(shape) / ref - 1)
        assert err < 1e-3, (name, err)
        worst = max(worst, err)
    # the issue asks 1e-3; exact knot insertion (p-curves and rational surfaces) and
    # end weights 1 give ~1e-8 (was -20% on trimmed-nurbs, -5.5e-4 on the rational patch)
    assert worst < 1e-6


def test_cadquery_finds_face_names_and_colours_of_the_cube(exports):
    parts, faces = cadquery_names_and_colours(exports["cube-materials.obj", "step"][0])
    assert set(faces) == set(CUBE)
    for name, rgb in CUBE.items():
        assert faces[name] == pytest.approx(rgb, abs=1e-6), name


def test_part_colours_reach_cadquery_and_build123d(tmp_path):
    """One material per object: the colour is on the part (and its instance), where
    cadquery's importStep and build123d's import_step look."""
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                   "v 3 0 0\nv 4 0 0\nv 4 1 0\nv 3 1 0\n"
                   "o left\nusemtl red\nf 1 2 3 4\no right\nusemtl blue\nf 5 6 7 8\n")
    out = tmp_path / "m.step"
    step.export(obj, out)
    parts, _ = cadquery_names_and_colours(out)
    assert parts == {"left": (1.0, 0.0, 0.0), "right": (0.0, 0.0, 1.0)}
    b3d = build123d_names_and_colours(out)
    assert b3d["left"] == pytest.approx((1, 0, 0)) and b3d["right"] == pytest.approx((0, 0, 1))


def test_cube_with_a_group_per_face_is_one_solid_in_every_client(exports):
    for client, read in CLIENTS.items():
        path = exports["cube-groups.obj", client[0]][0]
        shape = read(path)
        from OCP.TopAbs import TopAbs_SOLID
        from OCP.TopExp import TopExp_Explorer

        ex, n = TopExp_Explorer(shape, TopAbs_SOLID), 0
        while ex.More():
            n += 1
            ex.Next()
        assert n == 1, client
