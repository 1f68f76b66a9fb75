"""The closing table of issue 11: per output format (STEP, IGES, .brep) and client (OCP,
build123d, cadquery), over the spec examples with faces and generated trims across a
seam and across a jump (:func:`extra_cases`): files read back with every
face valid, the worst relative error of the area OCCT's DEFAULT integration gives
(``BRepGProp.SurfaceProperties_s(shape, props)``, what FreeCAD's ``Shape.Area``,
build123d's and cadquery's ``Area()`` return) against the independent reference of
``tests/reference/brep.py``, and the names and colours each client finds of the 8 the
two probe files carry (cube-materials: 6 face names and colours; two objects with one
material each: 2 part names and colours).

    python bench/exchange_clients.py
    python bench/exchange_clients.py --export DIR     # files for bench/freecad_read.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import wfbridge  # noqa: E402
from tests.converters.test_step_clients import CUBE, FILES  # noqa: E402
from tests.reference.brep import (  # noqa: E402
    CLIENTS,
    build123d_names_and_colours,
    cadquery_names_and_colours,
    default_area,
    faces_of,
    is_valid,
    read_step_tree,
    reference_area,
)
from wfbridge.converters.cadexport import step  # noqa: E402

TWO = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 4 1 0\n"
       "v 3 1 0\no north\nusemtl red\nf 1 2 3 4\no south\nusemtl blue\nf 5 6 7 8\n")
TWO_COLOURS = {"north": (1.0, 0.0, 0.0), "south": (0.0, 0.0, 1.0)}


def extra_cases() -> dict[str, tuple[str, float]]:
    """Generated cases beyond the spec examples (name -> (OBJ text, reference area)):
    trims across the seam of a closed cylinder (tests/converters/test_brep_seam.py, its
    independent reference) and a curved, a rational trim across a jump of a
    discontinuous surface (tests/converters/test_brep_jumps.py, Green's theorem)."""
    from tests.converters.test_brep_jumps import _surface_case
    from tests.converters.test_brep_seam import CASES, doc_text
    from tests.reference.brep import doc_region_area

    out = {f"seam-{name}": (doc_text(curves, kind), ref())
           for name, (curves, kind, ref) in sorted(CASES.items())}
    body = _surface_case("taylor", False, meet=False)[0].replace("end\n", "")
    curved = ("vp 0.6 0.5\nvp 0.6 0.1\nvp 1.0 0.1\nvp 1.4 0.1\nvp 1.4 0.5\nvp 1.4 0.9\n"
              "vp 1.0 0.9\nvp 0.6 0.9\nvp 0.6 0.5\ncstype bezier\ndeg 2\n"
              "curv2 1 2 3 4 5 6 7 8 9\nparm u 0 1 2 3 4\nend\n")
    weights = (1.0, 2.5, 3.0, 0.7, 2.0, 1.5, 0.8, 2.2, 1.6)
    lines = curved.splitlines()
    rational = "\n".join([f"{ln} {w:g}" for ln, w in zip(lines[:9], weights, strict=True)]
                         + [lines[9].replace("bezier", "rat bezier"), *lines[10:]]) + "\n"
    for name, trim in (("jump-curved", curved), ("jump-rational", rational)):
        text = trim + body + "trim 0 4 1\nend\n"
        out[name] = (text, doc_region_area(wfbridge.loads(text), 0, 0))
    return out


def all_cases() -> tuple[dict[str, object], dict[str, float]]:
    """{stem: document}, {stem: reference area} of the spec examples and the extras."""
    docs: dict[str, object] = {n[:-4]: wfbridge.read(ROOT / "corpus" / "spec" / n)
                               for n in FILES}
    refs = {stem: reference_area(d) for stem, d in docs.items()}
    for stem, (text, ref) in extra_cases().items():
        docs[stem] = wfbridge.loads(text)
        refs[stem] = ref
    return docs, refs


def _close(a, b) -> bool:
    return a is not None and all(abs(x - y) < 1e-6 for x, y in zip(a, b, strict=True))


def names_and_colours(fmt: str, client: str, cube: Path, two: Path) -> str:
    expect = {**CUBE, **TWO_COLOURS}
    if fmt == "brep":
        return "n/a (format)"
    if client == "OCP":
        found = {}
        for path in (cube, two):
            for _, name, col in read_step_tree(path, subshapes=True, subshape_names=True,
                                               iges=fmt == "iges"):
                if name in expect:
                    found[name] = col
    elif client == "cadquery":
        found = {}
        for path in (cube, two):
            parts, faces = cadquery_names_and_colours(path)
            found.update({k: v for k, v in faces.items() if k in expect})
            found.update({k: v for k, v in parts.items() if k in expect})
    else:
        found = {k: v for path in (cube, two)
                 for k, v in build123d_names_and_colours(path).items() if k in expect}
    colours = sum(_close(found.get(k), v) for k, v in expect.items())
    return f"{len(found)}/8 names, {colours}/8 colours"


def export_for_freecad(folder: Path) -> None:
    """Write every file in every format and ``references.json`` for bench/freecad_read.py."""
    import json

    folder.mkdir(parents=True, exist_ok=True)
    docs, refs = all_cases()
    for stem, d in docs.items():
        for fmt in ("step", "iges", "brep"):
            step.export(d, folder / f"{stem}.{fmt}")
    (folder / "references.json").write_text(json.dumps(refs, indent=1))


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--export":
        export_for_freecad(Path(sys.argv[2]))
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "m.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
        (folder / "two.obj").write_text(TWO)
        docs, refs = all_cases()
        for fmt in ("step", "iges", "brep"):
            for stem, d in docs.items():
                step.export(d, folder / f"{stem}.{fmt}")
            step.export(folder / "two.obj", folder / f"two.{fmt}")
            for client in ("OCP", "build123d", "cadquery"):
                if (fmt, client) not in CLIENTS:
                    rows.append((fmt.upper(), client, "no importer", "-", "-"))
                    continue
                read = CLIENTS[fmt, client]
                valid, worst, where = 0, 0.0, ""
                for stem in docs:
                    shape = read(folder / f"{stem}.{fmt}")
                    faces = faces_of(shape)
                    valid += bool(faces) and all(is_valid(f) for f in faces)
                    err = abs(default_area(shape) / refs[stem] - 1)
                    if err >= worst:
                        worst, where = err, stem
                nc = names_and_colours(fmt, client, folder / f"cube-materials.{fmt}",
                                       folder / f"two.{fmt}")
                rows.append((fmt.upper(), client, f"{valid}/{len(docs)}",
                             f"{worst:.1e} ({where})", nc))
    print("| format | client | files valid | worst area error (default) | names, colours |")
    print("|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
