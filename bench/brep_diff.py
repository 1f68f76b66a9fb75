"""Differential check of the B-rep build: the same files built by two installs of
wfbridge (say the commit before a speed change and after it) must give the same faces
(OCCT binary B-rep), face records, parts and reports, in one process and on two
workers. Not a test (it needs two installs); the speed changes of issue 13 were
checked with it (bench/README.md, "The differential check").

    python bench/brep_diff.py mutate DIR [-n 1000] [--seed 12]   # mutated corpus files
    python bench/brep_diff.py dump OUT.pkl FILE...                # with each install
    python bench/brep_diff.py dump --raise-checks 5 OUT.pkl FILE...
    python bench/brep_diff.py compare A.pkl B.pkl

``mutate`` writes N files, each a free-form corpus file (or a small bench_brep file)
with one to five mutations: a number scaled, negated, zeroed (also -0.0) or nudged,
a line deleted, doubled or swapped, a free-form statement inserted. ``dump`` reads
each file leniently and builds it with ``brep.build`` and with
``parallel.build(workers=2)`` (small chunks); ``--raise-checks N`` makes the face
check raise an OCCT exception for about one face in N, chosen by the face's bounding
box (so both installs pick the same faces, whenever they check them); ``compare``
prints the files whose results differ and exits 1 if any do.
"""

from __future__ import annotations

import argparse
import io
import pickle
import random
import re
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?(e-?\d+)?")
INSERTS = ["deg 2 2", "deg 3", "trim 0 1 1", "hole 0 4 1", "scrv 0 1 1", "sp 1",
           "parm u 0 0.5 1", "curv2 1 2 3", "end", "cstype rat bezier", "cstype bspline",
           "con 1 1 2 1 2 4 3 1", "mg 1 0.01"]


def sources() -> list[str]:
    sys.path.insert(0, str(ROOT / "bench"))
    import bench_brep

    out = [p.read_text(errors="replace") for p in sorted(ROOT.glob("corpus/**/*.obj"))]
    out = [t for t in out if "surf" in t]
    return out + [bench_brep.generate(4)[0], bench_brep.generate(2, seed=3)[0]]


def mutate(lines: list[str], rng: random.Random) -> list[str]:
    lines = list(lines)
    for _ in range(rng.randint(1, 5)):
        if not lines:
            break
        i = rng.randrange(len(lines))
        r = rng.random()
        if r < 0.5:
            found = list(NUMBER.finditer(lines[i]))
            if found:
                m = rng.choice(found)
                v = float(m.group(0))
                new = rng.choice([v * rng.uniform(0.5, 1.5), -v, v + 1e-9, 0.0, -0.0,
                                  v * 1e6, 2.0, v + 0.3, 1e-300, -1e-12])
                lines[i] = lines[i][:m.start()] + repr(new) + lines[i][m.end():]
        elif r < 0.62:
            del lines[i]
        elif r < 0.74:
            lines.insert(i, lines[i])
        elif r < 0.84:
            j = rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        else:
            lines.insert(i, rng.choice(INSERTS))
    return lines


def raise_checks(every: int) -> None:
    """Make ``check_shape`` raise Standard_Failure for the faces whose bounding box
    hashes to 0 modulo ``every`` (in every module that checks faces)."""
    import importlib
    import zlib

    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    from OCP.Standard import Standard_Failure

    def picked(shape) -> bool:
        box = Bnd_Box()
        BRepBndLib.Add_s(shape, box)
        if box.IsVoid():
            return False
        corners = box.CornerMin(), box.CornerMax()
        key = repr([round(c, 9) for p in corners for c in (p.X(), p.Y(), p.Z())])
        return zlib.crc32(key.encode()) % every == 0

    for name in ("faces", "pending"):
        try:
            mod = importlib.import_module(f"wfbridge.converters.cadexport.brep.{name}")
        except ImportError:
            continue                   # an install from before pending.py
        real = mod.check_shape

        def check(shape, real=real):
            if picked(shape):
                raise Standard_Failure("injected by brep_diff")
            return real(shape)

        mod.check_shape = check


def dump(out: str, files: list[str], raise_every: int = 0) -> int:
    from OCP.BinTools import BinTools

    import wfbridge
    from wfbridge.converters.cadexport import brep, parallel
    from wfbridge.limits import DEFAULT_LIMITS

    if raise_every:
        raise_checks(raise_every)

    def shape_bytes(shape) -> bytes:
        b = io.BytesIO()
        BinTools.Write_s(shape, b)
        return b.getvalue()

    def summary(model) -> tuple:
        faces = [(r.surface, r.region, r.tolerance, r.part, r.material, r.special_curves,
                  r.special_points, shape_bytes(r.face)) for r in model.faces]
        parts = [(p.name, p.object, p.groups, [shape_bytes(s) for s in p.shapes],
                  p.materials) for p in model.parts]
        rep = model.report
        return faces, parts, ([str(d) for d in rep.errors], [str(d) for d in rep.fixes],
                              [str(d) for d in rep.warnings])

    small = replace(DEFAULT_LIMITS, parallel_min_surfaces=2, parallel_chunk_surfaces=3)
    results: dict[str, tuple] = {}
    for f in files:
        try:
            doc = wfbridge.read_lenient(f)[0]
        except Exception as exc:          # what the reader raises is compared too
            results[f] = ("read", repr(exc))
            continue
        runs = [(f, brep.build, {})]
        if len(doc.surfaces) >= 2:
            runs.append((f + " (2 workers)", parallel.build, {"workers": 2, "limits": small}))
        for key, build, options in runs:
            try:
                results[key] = summary(build(doc, **options))
            except Exception as exc:
                results[key] = ("build", repr(exc))
    with open(out, "wb") as fh:
        pickle.dump(results, fh)
    faces = sum(len(v[0]) for v in results.values() if isinstance(v[0], list))
    print(f"{len(results)} builds of {len(files)} files, {faces} faces -> {out}")
    return 0


def compare(a_path: str, b_path: str) -> int:
    with open(a_path, "rb") as fh:
        a = pickle.load(fh)
    with open(b_path, "rb") as fh:
        b = pickle.load(fh)
    missing = sorted(a.keys() ^ b.keys())
    differ = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
    for k in differ:
        x, y = a[k], b[k]
        what = [name for name, i in (("faces", 0), ("parts", 1), ("report", 2))
                if len(x) == 3 and len(y) == 3 and x[i] != y[i]] or ["result"]
        print(f"differ: {k}: {', '.join(what)}")
    for k in missing:
        print(f"only in one: {k}")
    print(f"{len(a.keys() & b.keys())} builds compared, {len(differ)} differ, "
          f"{len(missing)} in one only")
    return 1 if differ or missing else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("mutate")
    m.add_argument("dir")
    m.add_argument("-n", type=int, default=1000)
    m.add_argument("--seed", type=int, default=12)
    d = sub.add_parser("dump")
    d.add_argument("--raise-checks", type=int, default=0, metavar="N")
    d.add_argument("out")
    d.add_argument("files", nargs="+")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args(argv)
    if args.cmd == "mutate":
        rng = random.Random(args.seed)
        texts = sources()
        out = Path(args.dir)
        out.mkdir(parents=True, exist_ok=True)
        for k in range(args.n):
            lines = mutate(rng.choice(texts).splitlines(), rng)
            (out / f"m{k:05d}.obj").write_text("\n".join(lines) + "\n")
        print(f"{args.n} files in {out}")
        return 0
    if args.cmd == "dump":
        return dump(args.out, args.files, args.raise_checks)
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
