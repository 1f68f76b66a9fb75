"""The closing table of issue 11: per output format (STEP, IGES, .brep) and client (OCP,
build123d, cadquery), over the spec examples with faces: files read back with every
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
from wfbridge.converters import step  # noqa: E402

TWO = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 3 0 0\nv 4 0 0\nv 4 1 0\n"
       "v 3 1 0\no north\nusemtl red\nf 1 2 3 4\no south\nusemtl blue\nf 5 6 7 8\n")
TWO_COLOURS = {"north": (1.0, 0.0, 0.0), "south": (0.0, 0.0, 1.0)}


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
    refs = {}
    for name in FILES:
        d = wfbridge.read(ROOT / "corpus" / "spec" / name)
        refs[name[:-4]] = reference_area(d)
        for fmt in ("step", "iges", "brep"):
            step.export(d, folder / f"{name[:-4]}.{fmt}")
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
        docs = {name: wfbridge.read(ROOT / "corpus" / "spec" / name) for name in FILES}
        refs = {name: reference_area(d) for name, d in docs.items()}
        for fmt in ("step", "iges", "brep"):
            for name, d in docs.items():
                step.export(d, folder / f"{name[:-4]}.{fmt}")
            step.export(folder / "two.obj", folder / f"two.{fmt}")
            for client in ("OCP", "build123d", "cadquery"):
                if (fmt, client) not in CLIENTS:
                    rows.append((fmt.upper(), client, "no importer", "-", "-"))
                    continue
                read = CLIENTS[fmt, client]
                valid, worst = 0, 0.0
                for name in FILES:
                    shape = read(folder / f"{name[:-4]}.{fmt}")
                    valid += all(is_valid(f) for f in faces_of(shape))
                    worst = max(worst, abs(default_area(shape) / refs[name] - 1))
                nc = names_and_colours(fmt, client, folder / f"cube-materials.{fmt}",
                                       folder / f"two.{fmt}")
                rows.append((fmt.upper(), client, f"{valid}/{len(FILES)}", f"{worst:.1e}", nc))
    print("| format | client | files valid | worst area error (default) | names, colours |")
    print("|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
