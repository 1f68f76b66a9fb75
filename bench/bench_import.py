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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=60, help="number of blocks (11 faces each)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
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
