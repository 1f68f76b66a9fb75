"""Benchmark: OBJ trimmed rational surfaces -> OCCT faces, wfbridge vs a minimal OCP script.

    python bench/bench_brep.py            # 1000 surfaces
    python bench/bench_brep.py -n 2000 --repeat 3

Generates an OBJ file of N trimmed rational B-spline surfaces (bicubic, 5 x 5
poles, one interior knot each way, random weights; each trimmed by its own
exact rational circle, a curv2 of four rational quadratic Bezier arcs), then in
the same run:

* wfbridge: ``wfbridge.converters.cadexport.brep.build(doc)`` (exact NURBS conversion
  with ``to_nurbs()``, loop checks and orientation, edges, exact 3D curves
  S(C(t)) (``converters/cadexport/brep/compose.py``, all edges in one pass before the faces:
  ``converters/cadexport/brep/batch.py``), ``BRepCheck_Analyzer`` on every face, a few hundred
  faces at a time: ``converters/cadexport/brep/pending.py``); reading the file is timed apart;
* direct: a minimal OCP script building the same faces from the same numbers
  (Geom_BSplineSurface, Geom2d_BSplineCurve, one edge, wire, face,
  BRepLib.BuildCurves3d_s with the same tolerance), the orientation known in
  advance, no checks;
* direct + check: the same plus ``BRepCheck_Analyzer`` per face;
* direct, 4 edges, + check: the same with the circle as four edges, one per arc, as
  wfbridge makes it (its trims end an edge at every C0 knot, for the clients' area
  integration, docs/performance.md, "B-rep build"); for information: the issue's ratio is against
  the one-edge script.

Prints faces/second for each and the ratios; best of ``--repeat`` interleaved runs. Then a
breakdown of one more wfbridge build (its steps timed inside it: the pass ahead over all
surfaces (trim pieces, p-curves, exact 3D curves, and both made as OCCT curves in one
stream each: ``converters/cadexport/brep/streams.py``), moving the curves onto the edges, the
face checks, the rest; and ``to_nurbs()`` of every surf and curv2 alone), and the 3D
curves of the same edges made both ways, the exact composition against
``BRepLib.BuildCurve3d_s`` (time, and the worst distance between the 3D curve and the
surface at the p-curve, 101 samples per edge). Not a test: nothing is asserted beyond
every face being built.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time

import numpy as np

DEG = 3
NP = 5  # poles per direction
KNOTS = [0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0]  # full knot vector, 5 poles, degree 3
S = math.sqrt(0.5)


def generate(n: int, seed: int = 7):
    """(OBJ text, list of per-surface data dicts) for n trimmed rational surfaces."""
    rng = np.random.default_rng(seed)
    lines = ["# wfbridge benchmark: trimmed rational B-spline surfaces"]
    data = []
    nv = nvp = 0
    side = int(math.ceil(math.sqrt(n)))
    for k in range(n):
        ox, oy = 1.2 * (k % side), 1.2 * (k // side)
        gx, gy = np.meshgrid(np.linspace(0, 1, NP), np.linspace(0, 1, NP), indexing="ij")
        z = 0.15 * rng.normal(size=(NP, NP))
        poles = np.stack([gx + ox, gy + oy, z], axis=-1)          # poles[i, j], i along u
        w = rng.uniform(0.5, 2.0, size=(NP, NP))
        cx = 0.5 + 0.05 * float(rng.uniform(-1, 1))
        cy = 0.5 + 0.05 * float(rng.uniform(-1, 1))
        r = 0.3 + 0.1 * float(rng.uniform())
        circ = [(cx + r, cy, 1.0), (cx + r, cy + r, S), (cx, cy + r, 1.0), (cx - r, cy + r, S),
                (cx - r, cy, 1.0), (cx - r, cy - r, S), (cx, cy - r, 1.0), (cx + r, cy - r, S)]
        for x, y, ww in circ:
            lines.append(f"vp {x!r} {y!r} {ww!r}")
        cv2 = [nvp + i + 1 for i in range(8)] + [nvp + 1]
        nvp += 8
        lines += ["cstype rat bezier", "deg 2", "curv2 " + " ".join(map(str, cv2)),
                  "parm u 0 1 2 3 4", "end"]
        for j in range(NP):
            for i in range(NP):
                x, y, zz = (float(c) for c in poles[i, j])
                lines.append(f"v {x!r} {y!r} {zz!r} {float(w[i, j])!r}")
        refs = " ".join(str(nv + q + 1) for q in range(NP * NP))
        nv += NP * NP
        kn = " ".join(repr(x) for x in KNOTS)
        lines += ["cstype rat bspline", f"deg {DEG} {DEG}", f"surf 0 1 0 1 {refs}",
                  f"parm u {kn}", f"parm v {kn}", f"trim 0 4 {k + 1}", "end"]
        data.append({"poles": poles, "weights": w, "circle": circ})
    return "\n".join(lines) + "\n", data


def direct(data, tol3d: float, check: bool, edges: int = 1) -> int:
    """The minimal OCP script: build every face from the numbers, no wfbridge. ``edges``
    4: the circle as four edges, one per arc, as wfbridge makes it (its C0 knots)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepLib import BRepLib
    from OCP.Geom import Geom_BSplineSurface
    from OCP.Geom2d import Geom2d_BSplineCurve
    from OCP.GeomAbs import GeomAbs_C1
    from OCP.gp import gp_Pnt, gp_Pnt2d
    from OCP.TColgp import TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
    from OCP.TopoDS import TopoDS_Face

    def reals(vals):
        a = TColStd_Array1OfReal(1, len(vals))
        for i, x in enumerate(vals, 1):
            a.SetValue(i, x)
        return a

    def ints(vals):
        a = TColStd_Array1OfInteger(1, len(vals))
        for i, x in enumerate(vals, 1):
            a.SetValue(i, x)
        return a

    knots, mults = reals([0.0, 0.5, 1.0]), ints([4, 1, 4])
    cknots, cmults = reals([0.0, 1.0, 2.0, 3.0, 4.0]), ints([3, 2, 2, 2, 3])
    b = BRep_Builder()
    made = 0
    for d in data:
        P = TColgp_Array2OfPnt(1, NP, 1, NP)
        W = TColStd_Array2OfReal(1, NP, 1, NP)
        for i in range(NP):
            for j in range(NP):
                x, y, z = d["poles"][i, j]
                P.SetValue(i + 1, j + 1, gp_Pnt(float(x), float(y), float(z)))
                W.SetValue(i + 1, j + 1, float(d["weights"][i, j]))
        surf = Geom_BSplineSurface(P, W, knots, knots, mults, mults, DEG, DEG)
        cp = TColgp_Array1OfPnt2d(1, 9)
        cw = TColStd_Array1OfReal(1, 9)
        for i, (x, y, ww) in enumerate(d["circle"] + d["circle"][:1], 1):
            cp.SetValue(i, gp_Pnt2d(x, y))
            cw.SetValue(i, ww)
        c2d = Geom2d_BSplineCurve(cp, cw, cknots, cmults, 2)
        face = TopoDS_Face()
        b.MakeFace(face, surf, 1e-7)
        if edges == 1:
            wire = BRepBuilderAPI_MakeWire(BRepBuilderAPI_MakeEdge(c2d, surf, 0.0, 4.0).Edge())
        else:                          # the arcs' edges, joined at their shared ends
            mw = BRepBuilderAPI_MakeWire()
            for k in range(4):
                mw.Add(BRepBuilderAPI_MakeEdge(c2d, surf, float(k), float(k + 1)).Edge())
            wire = mw
        b.Add(face, wire.Wire())       # the circle is CCW already
        BRepLib.BuildCurves3d_s(face, tol3d, GeomAbs_C1, 14, 200)
        if check and not BRepCheck_Analyzer(face).IsValid():
            raise RuntimeError("direct face invalid")
        made += 1
    return made


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000, help="surfaces (default 1000)")
    ap.add_argument("--repeat", type=int, default=3, help="runs; the best is reported")
    ns = ap.parse_args(argv)

    import OCP  # noqa: F401  (fail early without the extra)

    import wfbridge
    from wfbridge.converters.cadexport import brep

    text, data = generate(ns.n)
    path = os.path.join(tempfile.mkdtemp(prefix="wfbridge-bench-"), "bench.obj")
    with open(path, "w") as fh:
        fh.write(text)

    def once(fn):
        t = time.perf_counter()
        out = fn()
        return time.perf_counter() - t, out

    t_read, doc = once(lambda: wfbridge.read(path))
    # the same 3D-curve tolerance wfbridge uses: max(confusion, 1e-9 * patch size)
    tol3d = max(1e-7, 1e-9 * math.sqrt(3.0))
    runs = {"wfbridge": [], "nurbs": [], "direct": [], "direct+check": [], "read": [t_read],
            "direct4+check": []}
    for _ in range(ns.repeat):  # interleaved, so that machine load hits all alike
        runs["read"].append(once(lambda: wfbridge.read(path))[0])
        t, model = once(lambda: brep.build(doc))
        assert len(model.faces) == ns.n and model.report.ok, list(model.report)[:3]
        runs["wfbridge"].append(t)
        runs["nurbs"].append(once(lambda: ([s.to_nurbs() for s in doc.surfaces],
                                           [c.to_nurbs() for c in doc.curves2d]))[0])
        t, made = once(lambda: direct(data, tol3d, False))
        runs["direct"].append(t)
        t, made2 = once(lambda: direct(data, tol3d, True))
        runs["direct+check"].append(t)
        t, made4 = once(lambda: direct(data, tol3d, True, edges=4))
        runs["direct4+check"].append(t)
        assert made == made2 == made4 == ns.n
    t_ours, t_nurbs, t_direct, t_check = (min(runs[k]) for k in
                                          ("wfbridge", "nurbs", "direct", "direct+check"))

    rate = {"wfbridge": ns.n / t_ours, "direct": ns.n / t_direct,
            "direct+check": ns.n / t_check}
    w = sys.stdout.write
    w(f"{ns.n} trimmed rational bicubic surfaces (5x5 poles, rational circle trims), "
      f"best of {ns.repeat}\n")
    t_read = min(runs["read"])
    mb = len(text.encode()) / 1e6
    w(f"  read + audit ({mb:.1f} MB)       {t_read:8.3f} s  {mb / t_read:8.1f} MB/s "
      f"{ns.n / t_read:8.0f} surfaces/s (bench/bench_read.py compares readers)\n")
    w(f"  wfbridge brep.build          {t_ours:8.3f} s  {rate['wfbridge']:8.0f} faces/s\n")
    w(f"    of which to_nurbs()        {t_nurbs:8.3f} s  (wfbridge.freeform, exact conversion)\n")
    w(f"  direct OCP                   {t_direct:8.3f} s  {rate['direct']:8.0f} faces/s\n")
    w(f"  direct OCP + BRepCheck       {t_check:8.3f} s  {rate['direct+check']:8.0f} faces/s\n")
    w(f"  ratio wfbridge / direct            {rate['wfbridge'] / rate['direct']:.2f}\n")
    w(f"  ratio wfbridge / direct+check      {rate['wfbridge'] / rate['direct+check']:.2f}\n")
    t4 = min(runs["direct4+check"])
    w(f"  direct OCP, 4 edges, + BRepCheck {t4:8.3f} s  {ns.n / t4:8.0f} faces/s "
      "(wfbridge's topology; not refined, 3D curves approximated)\n")
    w(f"  ratio wfbridge / that              {t4 / t_ours:.2f}\n")
    steps = breakdown(doc)
    w("  breakdown of one wfbridge build (steps timed inside it):\n")
    for name, t in steps.items():
        w(f"    {name:<26} {t:8.3f} s\n")
    curves = curves_both_ways(doc, model, tol3d)
    w("  3D curves of the same edges:\n")
    for name, (t, dev) in curves.items():
        w(f"    {name:<26} {t:8.3f} s  worst deviation {dev:.2e}\n")
    return 0


def breakdown(doc) -> dict[str, float]:
    """One brep.build with its steps timed from inside (wrappers around the functions
    that do them)."""
    from wfbridge.converters.cadexport import brep
    from wfbridge.converters.cadexport.brep import faces, loops, pending

    spent = {"to_nurbs (surf and curv2)": 0.0, "pieces + S(C(t)), batched": 0.0,
             "3D curves onto the edges": 0.0, "face checks": 0.0}
    originals = (faces.check_shape, pending.check_shape, loops.exact_curve3d,
                 brep.prepare_curves3d)

    def timed(key, fn):
        def run(*args, **kwargs):
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - t
        return run

    faces.check_shape = timed("face checks", faces.check_shape)       # repairs, specials
    pending.check_shape = timed("face checks", pending.check_shape)   # the batched checks
    loops.exact_curve3d = timed("3D curves onto the edges", loops.exact_curve3d)
    brep.prepare_curves3d = timed("pieces + S(C(t)), batched", brep.prepare_curves3d)
    try:
        t = time.perf_counter()
        brep.build(doc)
        total = time.perf_counter() - t
    finally:
        (faces.check_shape, pending.check_shape, loops.exact_curve3d,
         brep.prepare_curves3d) = originals
    t = time.perf_counter()
    for s in doc.surfaces:
        s.to_nurbs()
    for c in doc.curves2d:
        c.to_nurbs()
    spent["to_nurbs (surf and curv2)"] = time.perf_counter() - t
    spent["the rest"] = (total - spent["pieces + S(C(t)), batched"] - spent["face checks"]
                         - spent["3D curves onto the edges"])
    return {"brep.build": total, **spent}


def curves_both_ways(doc, model, tol3d: float) -> dict[str, tuple[float, float]]:
    """For every face's edge: its 3D curve made again on a bare copy of the edge (the
    same p-curve and surface, no 3D curve), exactly (:mod:`.compose`) and by
    ``BRepLib.BuildCurve3d_s``; (total time, worst deviation) of each."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.BRepLib import BRepLib
    from OCP.GeomAbs import GeomAbs_C1
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    from wfbridge.converters.cadexport.brep.compose import compose_many, surface_patches
    from wfbridge.converters.cadexport.brep.kernel import bspline_curve

    surfaces = doc.surfaces
    curves2d = doc.curves2d
    jobs = []
    for rec in model.faces:
        face = rec.face
        edge = TopoDS.Edge_s(TopExp_Explorer(face, TopAbs_EDGE).Current())
        surf = BRep_Tool.Surface_s(face)
        pc = BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)
        lo, hi = BRep_Tool.Range_s(edge)
        jobs.append((surf, pc, lo, hi, surfaces[rec.surface].to_nurbs(),
                     curves2d[rec.surface].to_nurbs()))
    out = {}
    for name in ("exact S(C(t)), batched", "BRepLib.BuildCurve3d_s"):
        bare = [BRepBuilderAPI_MakeEdge(pc, surf, lo, hi).Edge()
                for surf, pc, lo, hi, _, _ in jobs]
        b = BRep_Builder()
        t = time.perf_counter()
        if name.startswith("exact"):          # all at once, as brep.build does
            made = compose_many([(surface_patches(ns), nc, lo, hi)
                                 for _, _, lo, hi, ns, nc in jobs], 25)
            for e, c in zip(bare, made, strict=True):
                b.UpdateEdge(e, bspline_curve(c.degree, c.knots, c.mults, c.poles, c.weights),
                             TopLoc_Location(), max(1e-7, c.deviation))
        else:
            for e in bare:
                BRepLib.BuildCurve3d_s(e, tol3d, GeomAbs_C1, 14, 200)
        spent = time.perf_counter() - t
        worst = 0.0
        for e, (surf, pc, lo, hi, _, _) in zip(bare, jobs, strict=True):
            c3 = BRep_Tool.Curve_s(e, 0.0, 0.0)
            for x in np.linspace(lo, hi, 101):
                uv = pc.Value(float(x))
                worst = max(worst, c3.Value(float(x)).Distance(surf.Value(uv.X(), uv.Y())))
        out[name] = (spent, worst)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
