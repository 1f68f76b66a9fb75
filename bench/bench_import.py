"""Benchmark: STEP -> exact OBJ 3.0 (wfbridge.converters.cadimport) against OCCT's own
STEP read of the same file, in the same run.

    python bench/bench_import.py             # 60 filleted, drilled blocks (660 faces)
    python bench/bench_import.py -n 120 --repeat 3

Builds a STEP file with build123d (N copies of a filleted block with a hole: planes,
cylinders and fillets, 11 faces each), then times, best of ``--repeat`` interleaved
runs:

* OCCT read: ``STEPCAFControl_Reader`` ReadFile + Transfer into an XCAF document
  (what the import itself does first), and plain ``STEPControl_Reader`` for reference;
* wfbridge import: ``cadimport.read_cad`` (the read, names and colours, NurbsConvert,
  surfaces, p-curves, con, mg: the whole Document) and ``wfbridge.write`` of it,
  with where the time goes: the read, ``BRepBuilderAPI_NurbsConvert`` alone, the
  rest of the conversion (pole, knot and p-curve extraction, the Document) and the
  OBJ writer.

Prints faces per second of each and the ratio import / OCCT read. Not a test.

    python bench/bench_import.py --accuracy

prints instead the round-trip figures of docs/import.md: for each model of
tests/reference/cad_models.py, STEP -> OBJ -> STEP (faces, solids, the worst distance
of an OBJ surface point from its CAD face, area and volume deviations with
BRepGProp at eps 1e-9), and for each free-form corpus file OBJ -> STEP -> OBJ (the
worst surface deviation).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time


def make_step(n: int, path: str) -> int:
    from build123d import Axis, Box, Compound, Cylinder, Location, export_step, fillet

    block = fillet((Box(40, 30, 20) - Cylinder(5, 30)).edges().filter_by(Axis.Z), 3)
    side = max(1, int(n ** 0.5))
    parts = [block.moved(Location((50 * (k % side), 40 * (k // side), 0))) for k in range(n)]
    export_step(Compound(parts), path)
    return 11 * n


def occt_read(path: str):
    from wfbridge.converters.cadimport import sources

    return sources.read_xcaf(path, "step")


def occt_plain(path: str):
    from OCP.STEPControl import STEPControl_Reader

    r = STEPControl_Reader()
    r.ReadFile(path)
    r.TransferRoots()
    return r.OneShape()


def stages(path: str, out: str) -> dict[str, float]:
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

    import wfbridge
    from wfbridge.converters.cadimport import api, sources

    t = {}
    t0 = time.perf_counter()
    parts = sources.read_parts(path, "step")
    t["read (XCAF, names, colours)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for p in parts:
        BRepBuilderAPI_NurbsConvert(p.shape, True).Shape()
    t["NurbsConvert alone"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    doc, stats, _ = api.convert_parts(parts, path=path)
    t["conversion incl. NurbsConvert"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    wfbridge.write(doc, out)
    t["OBJ write"] = time.perf_counter() - t0
    t["faces"] = stats.faces
    return t


def whole(path: str, out: str) -> float:
    import wfbridge
    from wfbridge.converters import cadimport

    t0 = time.perf_counter()
    doc = cadimport.read_cad(path)
    wfbridge.write(doc, out)
    return time.perf_counter() - t0


def accuracy() -> None:
    """The round-trip table (see the module doc)."""
    import numpy as np
    from build123d import export_step
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID

    import wfbridge
    from wfbridge.converters import cadimport
    from wfbridge.converters.cadexport import step

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sys.path.insert(0, root)
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

    from tests.reference import cad_models as m

    print("model                    faces  solids  surface dev  area dev   volume dev"
          "  (vs NurbsConvert: area, volume)")
    with tempfile.TemporaryDirectory() as d:
        for name, shape in m.models().items():
            p1, obj, p2 = (os.path.join(d, name + x) for x in (".step", ".obj", "-2.step"))
            export_step(shape, p1)
            s1 = m.read_step(p1)
            cadimport.import_cad(p1, obj)
            doc = wfbridge.read(obj)
            faces = m.faces_in_import_order(s1)
            dev = 0.0
            for surf in doc.surfaces:
                pts = surf.evaluate(*m.grid(surf))
                size = max(1.0, float(np.ptp(pts, axis=0).max()))
                dev = max(dev, min(float(m.surface_distance(f, pts).max()) for f in faces)
                          / size)
            step.export(doc, p2)
            s2 = m.read_step(p2)
            (a1, v1), (a2, v2) = m.area_volume(s1), m.area_volume(s2)
            an, vn = m.area_volume(BRepBuilderAPI_NurbsConvert(s1, True).Shape())
            print(f"{name:24s} {m.count(s1, TopAbs_FACE):3d}->{m.count(s2, TopAbs_FACE):<3d}"
                  f" {m.count(s1, TopAbs_SOLID)}->{m.count(s2, TopAbs_SOLID)}   {dev:9.1e}"
                  f"  {abs(a2 - a1) / a1:9.1e}  {abs(v2 - v1) / abs(v1):9.1e}"
                  f"  {abs(a2 - an) / an:9.1e} {abs(v2 - vn) / abs(vn):9.1e}")
        print("corpus file (OBJ -> STEP -> OBJ)    surfaces  worst surface dev")
        spec = os.path.join(root, "corpus", "spec")
        for fname in sorted(os.listdir(spec)):
            path = os.path.join(spec, fname)
            if not fname.endswith(".obj") or "\nsurf " not in "\n" + open(path).read():
                continue
            doc, rep = wfbridge.read_lenient(path)
            out = os.path.join(d, fname + ".step")
            step.export(doc, out, report=rep)
            back = cadimport.read_cad(out)
            worst = 0.0
            for s in back.surfaces:
                u0, u1, v0, v1 = s.range
                u, v = (x.ravel() for x in np.meshgrid(np.linspace(u0, u1, 9),
                                                       np.linspace(v0, v1, 9)))
                pb = s.evaluate(u, v)
                devs = []
                for o in doc.surfaces:
                    pa = o.evaluate(u, v)
                    size = max(1.0, float(np.ptp(pa, axis=0).max()))
                    devs.append(float(np.abs(pa - pb).max()) / size)
                worst = max(worst, min(devs))
            print(f"  {fname:34s} {len(back.surfaces):3d}       {worst:9.1e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=60, help="number of blocks (11 faces each)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--accuracy", action="store_true", help="print the round-trip table")
    args = ap.parse_args(argv)
    if args.accuracy:
        accuracy()
        return 0
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "blocks.step")
        out = os.path.join(d, "blocks.obj")
        faces = make_step(args.n, path)
        best = {"occt": float("inf"), "plain": float("inf"), "import": float("inf")}
        parts: dict[str, float] = {}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            occt_read(path)
            best["occt"] = min(best["occt"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            occt_plain(path)
            best["plain"] = min(best["plain"], time.perf_counter() - t0)
            best["import"] = min(best["import"], whole(path, out))
            for k, v in stages(path, out).items():
                parts[k] = min(parts.get(k, float("inf")), v)
        size = os.path.getsize(out)
    print(f"{args.n} filleted blocks with a hole, {faces} faces; best of {args.repeat}")
    print(f"  OCCT STEPCAFControl_Reader    {best['occt']:8.3f} s  "
          f"{faces / best['occt']:8.0f} faces/s")
    print(f"  OCCT STEPControl_Reader       {best['plain']:8.3f} s  "
          f"{faces / best['plain']:8.0f} faces/s")
    print(f"  wfbridge read_cad + write     {best['import']:8.3f} s  "
          f"{faces / best['import']:8.0f} faces/s  ({size / 1e6:.1f} MB OBJ)")
    print(f"  ratio import / OCCT XCAF read     {best['occt'] / best['import']:6.2f}")
    print("  where the import's time goes:")
    rest = parts["conversion incl. NurbsConvert"] - parts["NurbsConvert alone"]
    rows = [("read (XCAF, names, colours)", parts["read (XCAF, names, colours)"]),
            ("BRepBuilderAPI_NurbsConvert", parts["NurbsConvert alone"]),
            ("poles, knots, p-curves, Document", rest),
            ("OBJ write", parts["OBJ write"])]
    total = sum(v for _, v in rows)
    for name, v in rows:
        print(f"    {name:34s} {v:8.3f} s  {100 * v / total:5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
