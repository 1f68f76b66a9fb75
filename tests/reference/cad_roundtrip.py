"""The round trip of the real CAD files of ``corpus/cad/``: import, check, export,
read back, compare with ``corpus/cad/manifest.json``.

    python -m tests.reference.cad_roundtrip             # every file, 2 processes, a table
    python -m tests.reference.cad_roundtrip -j 1 occt__bug24283_spheres.stp

Each file goes through ``wfbridge.converters.cadimport.import_cad`` (in-process),
``wfbridge.read_lenient`` (the diagnostics ``wfbridge check`` prints), and
``wfbridge.converters.cadexport.step.export`` to STEP; the STEP written is read back
with ``STEPControl_Reader`` and its faces, shells, solids, area and volume are
compared with what OCCT reads from the original (the manifest's figures). The
table's last column says why a file is not exact. The corpus test
(tests/converters/test_cad_roundtrip_corpus.py) runs :func:`roundtrip` per file.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

CAD = Path(__file__).resolve().parents[2] / "corpus" / "cad"

#: area and volume: the relative bound of an exact round trip (docs/import.md)
RTOL = 1e-6


def manifest() -> dict:
    return json.loads((CAD / "manifest.json").read_text())["files"]


def read_shape(path: Path):
    """The shape OCCT reads from a STEP or IGES file (default settings)."""
    from OCP.IFSelect import IFSelect_ReturnStatus

    if path.suffix.lower() in (".igs", ".iges"):
        from OCP.IGESControl import IGESControl_Reader as Reader
    else:
        from OCP.STEPControl import STEPControl_Reader as Reader
    from wfbridge.converters.cadexport.step import quiet_messenger

    r = Reader()
    with quiet_messenger():
        if r.ReadFile(str(path)) != IFSelect_ReturnStatus.IFSelect_RetDone:
            raise RuntimeError(f"{path}: OCCT cannot read it")
        r.TransferRoots()
    return r.OneShape()


#: BRepGProp's relative accuracy: its default integration (a fixed Gauss order) is
#: 1e-3 off on B-spline faces, so area and volume are integrated adaptively
GPROP_EPS = 1e-9


def count(shape, kind) -> int:
    """Sub-shapes of one kind as TopExp_Explorer lists them (an instance of an
    assembly counts once per placement)."""
    from OCP.TopExp import TopExp_Explorer

    ex, n = TopExp_Explorer(shape, kind), 0
    while ex.More():
        n += 1
        ex.Next()
    return n


def figures(shape) -> dict:
    """faces, shells, solids, area and volume (BRepGProp at GPROP_EPS)."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID

    out: dict = {name: count(shape, kind) for name, kind in (
        ("faces", TopAbs_FACE), ("shells", TopAbs_SHELL), ("solids", TopAbs_SOLID))}
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g, GPROP_EPS)
    out["area"] = g.Mass()
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, g, GPROP_EPS)
    out["volume"] = g.Mass()
    return out


def nurbs_change(shape) -> dict:
    """How much OCCT's own conversion of the same faces to NURBS
    (BRepBuilderAPI_NurbsConvert, face by face; a face it cannot convert is kept)
    changes area and volume, relative: the bound of a file whose original has
    analytic surfaces is twice that (docs/import.md)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS_Compound

    builder = BRep_Builder()
    before, after = TopoDS_Compound(), TopoDS_Compound()
    builder.MakeCompound(before)
    builder.MakeCompound(after)
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        face = ex.Current()
        ex.Next()
        builder.Add(before, face)
        try:
            builder.Add(after, BRepBuilderAPI_NurbsConvert(face, True).Shape())
        except Exception:  # OCCT refuses some faces (Standard_ConstructionError)
            builder.Add(after, face)
    a, b = figures(before), figures(after)
    return {k: _rel(a[k], b[k]) for k in ("area", "volume")}


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@dataclass
class Result:
    """One file's round trip; ``problems`` empty when it is exact."""

    name: str
    import_errors: list[str] = field(default_factory=list)
    faces_in: int = 0
    faces_written: int = 0
    faces_reported: int = 0
    check_errors: list[str] = field(default_factory=list)
    export_errors: list[str] = field(default_factory=list)
    back: dict = field(default_factory=dict)
    bound: dict = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def exact(self) -> bool:
        return not self.problems


def _codes(report) -> list[str]:
    return sorted({d.code.name for d in report.errors})


def roundtrip(name: str, work: Path, expected: dict | None = None) -> Result:
    """Import, check, export and read back one file of corpus/cad (see module doc)."""
    import wfbridge
    from wfbridge.converters import cadimport
    from wfbridge.converters.cadexport import step
    from wfbridge.diagnostics import Report, WfbridgeError

    t0 = time.perf_counter()
    want = expected if expected is not None else manifest()[name]["expect"]
    res = Result(name)
    src = CAD / name
    obj = work / (src.stem + ".obj")
    rep = Report()
    try:
        summary = cadimport.import_cad(src, obj, report=rep)
    except WfbridgeError as exc:
        res.problems.append(f"import failed: {exc.diagnostic.code.name if exc.diagnostic else exc}")
        return _done(res, t0)
    res.import_errors = _codes(rep)
    res.faces_in, res.faces_written = summary.stats.faces_in, summary.stats.faces
    res.faces_reported = summary.stats.skipped
    doc, checked = wfbridge.read_lenient(obj)
    res.check_errors = _codes(checked)
    if res.check_errors:
        res.problems.append("check: " + " ".join(res.check_errors))
    back = work / (src.stem + "-back.step")
    erep = Report()
    try:
        step.export(doc, back, report=erep)
    except WfbridgeError as exc:
        res.problems.append(f"export failed: {exc.diagnostic.code.name if exc.diagnostic else exc}")
        return _done(res, t0)
    res.export_errors = _codes(erep)
    res.back = figures(read_shape(back))
    res.bound = {k: max(RTOL, 2.0 * v) for k, v in want.get("nurbs_change", {}).items()}
    for key in ("faces", "shells", "solids"):
        if res.back[key] != want[key]:
            res.problems.append(f"{key} {res.back[key]} (want {want[key]})")
    for key in ("area", "volume"):
        rel = _rel(res.back[key], want[key])
        if rel > res.bound.get(key, RTOL):
            res.problems.append(f"{key} {rel:.2g} off")
    return _done(res, t0)


def _done(res: Result, t0: float) -> Result:
    res.seconds = time.perf_counter() - t0
    return res


def _one(name: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            return asdict(roundtrip(name, Path(tmp)))
        except Exception as exc:  # a traceback is a result too (the table shows it)
            return asdict(Result(name, problems=[f"traceback {type(exc).__name__}: {exc}"]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="*", help="names in corpus/cad (default: all)")
    ap.add_argument("-j", "--jobs", type=int, default=2)
    ap.add_argument("--json", help="write the results here too")
    ns = ap.parse_args(argv)
    names = ns.files or sorted(manifest())
    if ns.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        # one task per process: a crash of OCCT costs that file only
        with ProcessPoolExecutor(ns.jobs, max_tasks_per_child=1) as pool:
            results = list(pool.map(_one, names))
    else:
        results = [_one(n) for n in names]
    width = max(len(n) for n in names)
    exact = 0
    for r in results:
        ok = not r["problems"]
        exact += ok
        sys.stdout.write(f"{r['name']:{width}s} {r['seconds']:6.1f}s "
                         f"{'exact' if ok else '; '.join(r['problems'])}\n")
    sys.stdout.write(f"{exact} of {len(results)} files round-trip exactly\n")
    if ns.json:
        Path(ns.json).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
