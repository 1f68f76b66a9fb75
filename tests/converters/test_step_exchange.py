"""Issue 11: every output format opens in every client. IGES written under the IGES
norm (no NAN, units and resolution set), read back with OCCT's default settings equal
to the STEP export; atomic outputs; one rule for a document with no geometry."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import wfbridge
from tests.helpers import SPEC
from tests.reference.brep import (
    default_area,
    faces_of,
    is_valid,
    read_brep,
    read_iges,
    read_step,
)
from wfbridge.converters.cadexport import step
from wfbridge.diagnostics import Code, ConversionError

pytest.importorskip("OCP")

#: spec examples with faces (every surface type, trims, polygons, merging groups)
FACE_FILES = [
    "square.obj", "bspline-surface.obj", "cardinal-surface.obj", "rational-bspline-surface.obj",
    "trimmed-nurbs.obj", "two-trim-regions.obj", "trim-special-curve.obj",
    "trim-special-points.obj", "connectivity.obj", "merge-group.obj", "cube-materials.obj",
    "legacy-bezier-patch-30.obj",
    "surface-approximation.obj", "squares-normals.obj",
]

READERS = {"step": read_step, "iges": read_iges, "brep": read_brep}


def _global_section(text: str) -> list[str]:
    """The parameters of an IGES global section (delimiters ',' and ';')."""
    g = "".join(line[:72] for line in text.splitlines() if line[72:73] == "G")
    out, i = [], 0
    while i < len(g):
        m = re.match(r"(\d+)H", g[i:])
        if m:                                  # Hollerith string: nH followed by n chars
            n = int(m.group(1))
            start = i + len(m.group(0))
            out.append(g[start:start + n])
            i = start + n + 1
            continue
        j = min((k for k in (g.find(",", i), g.find(";", i)) if k >= 0), default=len(g))
        out.append(g[i:j])
        i = j + 1
    return out


def test_iges_of_square_has_no_nan_and_declares_unit_and_resolution(tmp_path):
    out = tmp_path / "sq.iges"
    step.export(SPEC / "square.obj", out, units="mm")
    text = out.read_text()
    assert "NAN" not in text and "INF" not in text.upper().replace("INFO", "")
    g = _global_section(text)
    # 14 unit flag, 15 unit name, 19 resolution, 20 max coordinate (IGES 5.3, 2.2.4.3)
    assert g[13] == "2" and g[14] == "MM"
    resolution = float(g[18].replace("D", "E"))
    assert 0 < resolution < 1e-5
    assert float(g[19].replace("D", "E")) == pytest.approx(2.0)
    step.export(SPEC / "square.obj", out, units="in")
    g = _global_section(out.read_text())
    assert g[13] == "1" and g[14] == "INCH"


def test_iges_resolution_follows_the_part_size(tmp_path):
    res = []
    for s in (1, 1000):
        text = f"v 0 0 0\nv {s} 0 0\nv {s} {s} 0\nv 0 {s} 0\nf 1 2 3 4\n"
        out = tmp_path / "p.igs"
        step.export(wfbridge.loads(text), out)
        res.append(float(_global_section(out.read_text())[18].replace("D", "E")))
    assert res[1] == pytest.approx(res[0] * 1000, rel=1e-3)


@pytest.mark.parametrize("name", FACE_FILES)
def test_iges_reads_back_like_step(name, tmp_path):
    """Default readers: every face valid, the same faces and default-integration area as
    the STEP export (and the .brep one)."""
    got = {}
    for fmt, read in READERS.items():
        out = tmp_path / f"x.{fmt}"
        step.export(SPEC / name, out)
        shape = read(out)
        faces = faces_of(shape)
        assert faces and all(is_valid(f) for f in faces), (fmt, name)
        got[fmt] = (len(faces), default_area(shape))
    n, area = got["step"]
    for fmt in ("iges", "brep"):
        assert got[fmt][0] == n, (fmt, got)
        assert got[fmt][1] == pytest.approx(area, rel=1e-6), (fmt, got)


@pytest.mark.parametrize("suffix", [".step", ".igs", ".brep"])
def test_empty_document_is_an_error_with_no_file_left(suffix, tmp_path):
    report = wfbridge.Report()
    out = tmp_path / f"e{suffix}"
    with pytest.raises(ConversionError) as info:
        step.export(wfbridge.loads("v 0 0 0\nvt 0 0\n"), out, report=report)
    assert info.value.code == Code.BREP_EMPTY
    assert [d.code for d in report.errors] == [Code.BREP_EMPTY]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".step", ".igs", ".brep"])
def test_outputs_are_atomic(suffix, tmp_path, monkeypatch):
    """A writer that fails leaves the old file as it was and no temporary; the writer
    is handed a temporary in the target folder that keeps the suffix."""
    out = tmp_path / f"a{suffix}"
    out.write_text("old")
    seen = []
    fmt = step.FORMATS[suffix]
    real = step.EXPORTERS[fmt]

    def failing(model, doc, path, *args):
        seen.append(path)
        real(model, doc, path, *args)
        raise step._failure("injected", path)

    monkeypatch.setitem(step.EXPORTERS, fmt, failing)
    with pytest.raises(ConversionError):
        step.export(SPEC / "square.obj", out)
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == [out.name]
    assert seen[0].endswith(suffix) and seen[0] != str(out)
    monkeypatch.setitem(step.EXPORTERS, fmt, real)
    step.export(SPEC / "square.obj", out)
    assert out.read_text() != "old"


@pytest.mark.parametrize("jobs", [None, "1"])
def test_command_exports_through_one_temporary(jobs, tmp_path, monkeypatch):
    """``wfbridge export`` (and ``batch export``) write through one temporary beside the
    output, renamed into place: the job writes into the command's temporary itself, so
    a killed run leaves one hidden file, not a temporary inside a temporary."""
    from wfbridge.cli import main

    fmt = step.FORMATS[".step"]
    real = step.EXPORTERS[fmt]
    log = tmp_path / "seen.jsonl"  # a file: the export runs in the engine's child process

    def watching(model, doc, path, *args):
        with open(log, "a") as fh:
            fh.write(json.dumps(sorted(p.name for p in Path(path).parent.iterdir())) + "\n")
        real(model, doc, path, *args)

    monkeypatch.setitem(step.EXPORTERS, fmt, watching)
    out = tmp_path / "out"
    out.mkdir()
    if jobs is None:
        rc = main(["export", str(SPEC / "square.obj"), str(out / "square.step")])
    else:
        rc = main(["batch", "export", str(SPEC / "square.obj"), "--out", str(out),
                   "--jobs", jobs])
    assert rc == 0
    seen = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(seen) == 1
    (temporary,) = seen[0]  # one temporary, nothing else
    assert temporary.startswith(".square") and temporary.count(".wfb-") == 1, temporary
    assert (out / "square.step").stat().st_size > 0
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_cli_empty_output_exit_code(tmp_path):
    from wfbridge.cli import main

    src = tmp_path / "e.obj"
    src.write_text("v 0 0 0\n")
    for suffix in (".step", ".iges", ".brep"):
        assert main(["export", str(src), str(tmp_path / f"e{suffix}")]) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["e.obj"]
