"""Regenerate every picture in docs/img from corpus files, so that they stay true.

    python docs/make_pictures.py              # all of them, into docs/img
    python docs/make_pictures.py --list       # what it makes, from what
    python docs/make_pictures.py --only mesh-clean.png --out /tmp/img

Shaded pictures are :func:`wfbridge.converters.pictures.render.render_array` (VTK, offscreen);
trim diagrams are :func:`wfbridge.converters.pictures.domain.domain_svg` (written as SVG, and
rasterised for the PNGs by headless Chromium, ``apt-get install -y chromium``);
the batch page is :func:`wfbridge.converters.pictures.htmlreport.html_report`, photographed by
the same Chromium. Every file is written atomically.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "corpus" / "spec"
DIAG = ROOT / "corpus" / "diagnostics"


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return name
    raise SystemExit("make_pictures: Chromium is needed for the SVG and HTML pictures "
                     "(Debian: apt-get install -y chromium)")


def screenshot(url: str, width: int, height: int) -> np.ndarray:
    """A page (SVG or HTML) as pixels, by headless Chromium."""
    from wfbridge.converters.pictures.render import read_png

    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "shot.png")
        subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                        "--hide-scrollbars", f"--user-data-dir={tmp}/profile",
                        f"--screenshot={out}", f"--window-size={width},{height}", url],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=120)
        return read_png(out)[:, :, :3]


def svg_pixels(svg_path: Path) -> np.ndarray:
    text = svg_path.read_text()
    import re

    w = int(float(re.search(r'width="([\d.]+)"', text)[1]))
    h = int(float(re.search(r'height="([\d.]+)"', text)[1]))
    return screenshot(svg_path.resolve().as_uri(), w, h)


def side_by_side(*images: np.ndarray, gap: int = 16) -> np.ndarray:
    """Pictures next to each other on white, tops aligned."""
    h = max(i.shape[0] for i in images)
    parts = []
    for k, img in enumerate(images):
        pad = np.full((h, img.shape[1] + (gap if k else 0), 3), 255, dtype=np.uint8)
        pad[:img.shape[0], (gap if k else 0):] = img[:, :, :3]
        parts.append(pad)
    return np.hstack(parts)


def messy_cube() -> str:
    """The broken cube of tests/converters/test_meshlab.py (one source for the test and
    the picture)."""
    sys.path.insert(0, str(ROOT))
    from tests.converters.test_meshlab import messy_cube_text

    return messy_cube_text()


# --------------------------------------------------------------------------- pictures


def mesh_trimmed(out: Path, tmp: Path) -> str:
    import wfbridge
    from wfbridge.converters.mesh.tessellate import tessellate
    from wfbridge.converters.pictures.domain import domain_svg
    from wfbridge.converters.pictures.render import render_array

    src = SPEC / "trim-special-curve.obj"
    doc = wfbridge.read(str(src))
    svg = tmp / "trim-special-curve.svg"
    domain_svg(doc, svg)
    mesh = tessellate(doc, stech="curv 0.01 15")
    shaded = render_array(mesh, size=(560, 480), view=(30, 50), wireframe=True)
    _write(side_by_side(svg_pixels(svg), shaded), out)
    return f"{src.name}: trim diagram | tessellated with stech curv 0.01 15 (wireframe)"


def mesh_clean(out: Path, tmp: Path) -> str:
    from wfbridge.converters.mesh.meshlab import clean
    from wfbridge.converters.pictures.render import render_array

    before = tmp / "messy.obj"
    before.write_text(messy_cube())
    after = tmp / "messy-clean.obj"
    clean(str(before), str(after))
    imgs = [render_array(p, size=(420, 360), view=(35, 30)) for p in (before, after)]
    _write(side_by_side(*imgs), out)
    return ("tests/converters/test_meshlab.py messy cube: before | after clean() "
            "(boundary edges red)")


def step_trimmed(out: Path, tmp: Path) -> str:
    from wfbridge.converters.cadexport import step
    from wfbridge.converters.pictures.domain import domain_svg
    from wfbridge.converters.pictures.render import render_array

    src = SPEC / "trim-special-curve.obj"
    path = tmp / "trim-special-curve.step"
    step.export(str(src), str(path))
    svg = tmp / "trim-special-curve.svg"
    domain_svg(str(src), svg)
    _write(side_by_side(render_array(path, size=(560, 480)), svg_pixels(svg)), out)
    return f"{src.name} exported to STEP, read back (XCAF) and meshed | its trim diagram"


def step_cube_materials(out: Path, tmp: Path) -> str:
    from wfbridge.converters.cadexport import step
    from wfbridge.converters.pictures.render import render_array

    path = tmp / "cube-materials.step"
    step.export(str(SPEC / "cube-materials.obj"), str(path))
    _write(render_array(path, size=(600, 520)), out)
    return "cube-materials.obj exported to STEP, colours read back through XCAF"


def render_cube_materials(out: Path, tmp: Path) -> str:
    from wfbridge.converters.pictures.render import render_array

    _write(render_array(SPEC / "cube-materials.obj", size=(480, 400)), out)
    return "wfbridge render corpus/spec/cube-materials.obj (Kd of master.mtl, iso view)"


def domain_loop_gap(out: Path, tmp: Path) -> str:
    from wfbridge.converters.pictures.domain import domain_svg

    svg = out.with_suffix(".svg")
    domain_svg(str(DIAG / "402-loop-gap.obj"), svg)
    _write(svg_pixels(svg), out)
    return "wfbridge render corpus/diagnostics/402-loop-gap.obj --domain (LOOP_GAP marker)"


def domain_two_regions(out: Path, tmp: Path) -> str:
    from wfbridge.converters.pictures.domain import domain_svg

    svg = out.with_suffix(".svg")
    domain_svg(str(SPEC / "trim-special-points.obj"), svg)
    _write(svg_pixels(svg), out)
    return "trim diagram of corpus/spec/trim-special-points.obj (special points)"


def batch_report(out: Path, tmp: Path) -> str:
    from wfbridge.converters.batch import run_batch
    from wfbridge.converters.pictures.htmlreport import html_report

    src = tmp / "batch-in"
    src.mkdir()
    (src / "messy-cube.obj").write_text(messy_cube())
    for f in ("cube-materials.obj", "master.mtl"):
        shutil.copy(SPEC / f, src / f)
    shutil.copy(DIAG / "402-loop-gap.obj", src / "402-loop-gap.obj")
    res = run_batch("clean", [str(src)], str(tmp / "batch-out"), jobs=1)
    page = tmp / "report.html"
    html_report(res, page, title="wfbridge batch clean (docs/make_pictures.py)")
    _write(screenshot(page.as_uri(), 1000, 900), out)
    return "wfbridge batch clean ... --html: the top of the page"


PICTURES = {
    "mesh-trimmed.png": mesh_trimmed,
    "mesh-clean.png": mesh_clean,
    "step-trimmed.png": step_trimmed,
    "step-cube-materials.png": step_cube_materials,
    "render-cube-materials.png": render_cube_materials,
    "domain-loop-gap.png": domain_loop_gap,
    "domain-trim-special-points.png": domain_two_regions,
    "batch-report.png": batch_report,
}


def _write(pixels: np.ndarray, out: Path) -> None:
    from wfbridge.converters.pictures.render import write_png

    write_png(pixels, out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "img"))
    ap.add_argument("--only", action="append", choices=sorted(PICTURES))
    ap.add_argument("--list", action="store_true")
    ns = ap.parse_args(argv)
    if ns.list:
        for name, func in PICTURES.items():
            sys.stdout.write(f"{name}: {func.__name__}\n")
        return 0
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in ns.only or PICTURES:
        with tempfile.TemporaryDirectory() as tmp:
            what = PICTURES[name](out / name, Path(tmp))
        sys.stdout.write(f"{out / name}: {what}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
