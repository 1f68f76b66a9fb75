"""Free-form reading speed: ``wfbridge.read`` (read + audit) of trimmed surfaces.

Generates the file of ``bench/bench_brep.py`` (trimmed rational B-spline surfaces,
2.2 KB each) at each ``-n`` size and times, in fresh processes, interleaved, best of
``--repeat`` (wall time of the call, and its CPU time, steadier on a shared machine):

* ``wfbridge.read`` of the free-form file (strict; the lenient read gives the same
  document and no diagnostic here);
* the same call with the code of a baseline revision (``--baseline``, default
  9c09483, the main before this work: exported with ``git archive`` into a temporary
  folder and its C extension built there), so the speed-up is measured in the run;
* ``wfbridge.read`` of a polygon file of the same size (v + f lines of a grid):
  how far the free-form rate is from wfbridge's own polygon rate;
* tinyobjloader's ``ParseFromFile`` on the same free-form file, when installed
  (``pip install tinyobjloader==2.0.0rc13``); it skips ``curv2``/``surf``/``parm``/
  ``trim`` (free-form is not supported) and reads only the vertices, so it is a bound
  on text parsing, not a peer that does the same work. trimesh and pymeshlab skip
  free-form too.

    python bench/bench_read.py -n 300 3000 30000 --repeat 3

Prints one table: MB/s and surfaces/s per reader and size, and the ratios.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import bench_brep  # noqa: E402

CHILD = r"""
import sys, time
root, path, repeat, what = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
if what == "tinyobjloader":
    import tinyobjloader
    def run():
        r = tinyobjloader.ObjReader()
        assert r.ParseFromFile(path)
else:
    sys.path.insert(0, root)
    import wfbridge
    assert wfbridge.__file__.startswith(root), (wfbridge.__file__, root)
    def run():
        wfbridge.read(path)
wall = cpu = float("inf")
for _ in range(repeat):
    t, c = time.perf_counter(), time.process_time()
    run()
    wall = min(wall, time.perf_counter() - t)
    cpu = min(cpu, time.process_time() - c)
print(wall, cpu)
"""


def polygon_text(nbytes: int) -> str:
    """A grid of v lines and triangle faces of about ``nbytes`` characters."""
    side, text = 50, _grid(50)
    for _ in range(4):  # the numbers grow longer with the grid: a few corrections
        side = max(2, round(side * (nbytes / len(text)) ** 0.5))
        text = _grid(side)
    return text


def _grid(side: int) -> str:
    rows = [f"v {i * 0.01!r} {j * 0.01!r} {((i * 7 + j * 3) % 11) * 0.001!r}"
            for j in range(side) for i in range(side)]
    for j in range(side - 1):
        for i in range(side - 1):
            a = j * side + i + 1
            rows.append(f"f {a} {a + 1} {a + side}")
            rows.append(f"f {a + 1} {a + side + 1} {a + side}")
    return "\n".join(rows) + "\n"


def export_baseline(rev: str, folder: Path) -> Path | None:
    """The tree of ``rev`` in ``folder``, with its C extension built; None on failure."""
    tree = folder / "baseline"
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True)
    if archive.returncode:
        print(f"baseline {rev}: git archive failed: {archive.stderr.decode().strip()}")
        return None
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    build = subprocess.run([sys.executable, "setup.py", "build_ext", "--inplace"], cwd=tree,
                           capture_output=True)
    if build.returncode:
        print(f"baseline {rev}: the C extension did not build; its Python fallback is used")
    return tree


def time_child(root: Path, path: Path, repeat: int, what: str = "wfbridge"):
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    out = subprocess.run([sys.executable, "-c", CHILD, str(root), str(path), str(repeat), what],
                         capture_output=True, text=True, cwd=tempfile.gettempdir(), env=env)
    if out.returncode:
        raise RuntimeError(f"{what} in {root}: {out.stderr.strip()[-2000:]}")
    wall, cpu = (float(x) for x in out.stdout.split())
    return wall, cpu


def has_tinyobjloader() -> bool:
    return subprocess.run([sys.executable, "-c", "import tinyobjloader"],
                          capture_output=True).returncode == 0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, nargs="+", default=[300], help="surfaces per file")
    ap.add_argument("--repeat", type=int, default=3, help="reads per process (best)")
    ap.add_argument("--rounds", type=int, default=2, help="processes per reader (best)")
    ap.add_argument("--baseline", default="9c09483", help="revision to compare ('' = none)")
    ap.add_argument("--baseline-max", type=int, default=3000,
                    help="largest -n the baseline is timed at (it is slow)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base = export_baseline(args.baseline, folder) if args.baseline else None
        tiny = has_tinyobjloader()
        rows = []
        for n in args.n:
            ff = folder / f"freeform_{n}.obj"
            ff.write_text(bench_brep.generate(n)[0])
            poly = folder / f"polygon_{n}.obj"
            poly.write_text(polygon_text(ff.stat().st_size))
            runs = [("wfbridge read (free-form)", ROOT, ff, "wfbridge")]
            if base is not None and n <= args.baseline_max:
                runs.append((f"baseline {args.baseline} read (free-form)", base, ff,
                             "wfbridge"))
            runs.append(("wfbridge read (polygons, same size)", ROOT, poly, "wfbridge"))
            if tiny:
                runs.append(("tinyobjloader (free-form file; skips free-form)", ROOT, ff,
                             "tinyobjloader"))
            best = {name: (float("inf"), float("inf")) for name, *_ in runs}
            for _ in range(args.rounds):  # interleaved rounds
                for name, root, path, what in runs:
                    wall, cpu = time_child(root, path, args.repeat, what)
                    best[name] = (min(best[name][0], wall), min(best[name][1], cpu))
            for name, _root, path, _ in runs:
                rows.append((n, name, path.stat().st_size, *best[name]))
        report(rows, args)


def report(rows, args) -> None:
    print(f"\nbest of {args.rounds} processes x {args.repeat} reads; wall time of the call "
          "(CPU time in brackets)\n")
    print("| surfaces | reader | MB | time (s) | MB/s | surfaces/s | x this read |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    ours: dict[int, tuple[float, float]] = {}
    for n, name, _size, wall, cpu in rows:
        if name.startswith("wfbridge read (free-form)"):
            ours[n] = (wall, cpu)
    for n, name, size, wall, cpu in rows:
        mb = size / 1e6
        ref = ours[n]
        surfaces = f"{n / wall:,.0f}" if "free-form" in name and "tiny" not in name else ""
        ratio = f"{wall / ref[0]:.2f} ({cpu / ref[1]:.2f})"
        print(f"| {n:,} | {name} | {mb:.2f} | {wall:.4f} ({cpu:.4f}) | {mb / wall:.1f} "
              f"| {surfaces} | {ratio} |")
    sizes = sorted(ours)
    if len(sizes) > 1:
        first = sizes[0]
        print("\nscale: time per surface relative to the smallest size (1.00 = linear), "
              "wall (CPU):", ", ".join(
                  f"{n:,}: {ours[n][0] / n / (ours[first][0] / first):.2f} "
                  f"({ours[n][1] / n / (ours[first][1] / first):.2f})" for n in sizes))


if __name__ == "__main__":
    main()
