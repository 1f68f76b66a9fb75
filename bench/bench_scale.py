"""Scale table: read, B-rep build, STEP write and tessellate at 100 to 10,000 surfaces.

    python bench/bench_scale.py                       # 100, 1,000, 10,000 surfaces
    python bench/bench_scale.py --sizes 100,1000      # a quicker table
    python bench/bench_scale.py --huge                # also 100,000 (about 20 minutes, 20 GB)
    python bench/bench_scale.py --profile build --sizes 3000   # where the time goes

The file is ``bench_brep.generate(n)`` (trimmed rational bicubic surfaces, each
with its own rational circle trim). Each size runs in fresh processes, so that the
peak memory of one step is not another's:

* ``read, build, write``: one process reads the file (``wfbridge.read``), builds
  the B-rep (``converters.cadexport.brep.build``) and writes STEP (``converters.cadexport.step``
  through the XCAF document, as ``wfbridge export`` does); the time of each step
  and the peak resident memory after it (``ru_maxrss``, which only grows, so the
  build's figure includes what the read holds);
* ``tessellate``: another process reads the file and tessellates it
  (``converters.mesh.tessellate.tessellate``, ``--stech``, default ``cparma 4 4``: a
  fixed number of triangles per surface, so the work per surface is the same at
  every size; the document budgets are lifted).

Prints, per step, seconds, milliseconds per surface (the growth column: constant
when the growth is linear) and the ratio of that per-surface time to the one of
the smallest size, and the peak memory (MB) with its per-surface figure. Not a
test; the machine's other load moves the absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

STEPS = ("read", "build", "write", "tessellate")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def child_chain(path: str, out: str) -> dict:
    """read -> build -> STEP write in this process: {step: (seconds, peak MB)}."""
    import wfbridge
    from wfbridge.converters.cadexport import brep, step
    from wfbridge.diagnostics import Report

    brep.ocp()
    res = {"start": (0.0, _peak_mb())}
    t = time.perf_counter()
    doc = wfbridge.read(path)
    res["read"] = (time.perf_counter() - t, _peak_mb())
    t = time.perf_counter()
    model = brep.build(doc)
    res["build"] = (time.perf_counter() - t, _peak_mb())
    assert len(model.faces) == len(doc.surfaces), list(model.report)[:3]
    t = time.perf_counter()
    step.EXPORTERS["step"](model, doc, out, "AP214", "mm", Report())
    res["write"] = (time.perf_counter() - t, _peak_mb())
    return res


def child_tessellate(path: str, stech: str) -> dict:
    """read -> tessellate in this process."""
    from dataclasses import replace

    import wfbridge
    from wfbridge.converters.mesh.tessellate import tessellate
    from wfbridge.limits import DEFAULT_LIMITS

    big = replace(DEFAULT_LIMITS, max_document_points=1 << 40,
                  max_document_triangles=1 << 40, max_document_seconds=1e9)
    res = {"start": (0.0, _peak_mb())}
    doc = wfbridge.read(path)
    res["read"] = (0.0, _peak_mb())
    t = time.perf_counter()
    mesh = tessellate(doc, default_stech=stech, limits=big)
    res["tessellate"] = (time.perf_counter() - t, _peak_mb())
    res["triangles"] = (float(len(mesh.faces)), 0.0)
    return res


def _child(argv: list[str]) -> int:
    kind, path, arg = argv
    res = child_chain(path, arg) if kind == "chain" else child_tessellate(path, arg)
    sys.stdout.write(json.dumps(res) + "\n")
    return 0


def run_child(kind: str, path: Path, arg: str, profile: str | None) -> dict:
    cmd = [sys.executable]
    if profile:
        cmd += ["-m", "cProfile", "-s", "cumtime"]
    cmd += [str(Path(__file__).resolve()), "--child", kind, str(path), arg]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{kind} on {path} failed:\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}")
    lines = proc.stdout.splitlines()
    if profile:
        sys.stdout.write("\n".join(lines[1:60]) + "\n")
    return json.loads(lines[0])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        return _child(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,1000,10000", help="surface counts (comma list)")
    ap.add_argument("--huge", action="store_true", help="also 100,000 surfaces (long)")
    ap.add_argument("--stech", default="cparma 4 4", help="tessellation technique")
    ap.add_argument("--steps", default="chain,tessellate",
                    help="which processes to run: chain (read, build, write), tessellate")
    ap.add_argument("--profile", choices=("chain", "tessellate"), default=None,
                    help="print the cProfile of that process (cumulative time)")
    ns = ap.parse_args(argv)
    from bench_brep import generate

    sizes = [int(s) for s in ns.sizes.split(",") if s]
    if ns.huge:
        sizes.append(100_000)
    kinds = [k for k in ns.steps.split(",") if k]
    tmp = Path(tempfile.mkdtemp(prefix="wfbridge-scale-"))
    table: dict[int, dict] = {}
    w = sys.stdout.write
    for n in sizes:
        path = tmp / f"s{n}.obj"
        text, _ = generate(n)
        path.write_text(text)
        del text
        row: dict = {"MB": path.stat().st_size / 1e6}
        if "chain" in kinds:
            row.update(run_child("chain", path, str(tmp / f"s{n}.step"),
                                 ns.profile if ns.profile == "chain" else None))
        if "tessellate" in kinds:
            res = run_child("tessellate", path, ns.stech,
                            ns.profile if ns.profile == "tessellate" else None)
            row["tessellate"] = res["tessellate"]
            row["triangles"] = res["triangles"]
            row["start tessellate"] = res["start"]
        table[n] = row
        for f in tmp.glob(f"s{n}.*"):
            f.unlink()
        w(f"{n} surfaces done ({row['MB']:.1f} MB of OBJ): " + ", ".join(
            f"{st} {row[st][0]:.2f} s / {row[st][1]:.0f} MB" for st in STEPS if st in row)
          + "\n")
        sys.stdout.flush()
    base = sizes[0]
    w(f"\n{'surfaces':>9} {'step':<11}{'s':>9}{'ms/surf':>9}{'growth':>8}{'peak MB':>9}"
      f"{'+MB':>8}{'kB/surf':>9}\n")
    for n in sizes:
        for st in STEPS:
            if st not in table[n]:
                continue
            secs, peak = table[n][st]
            start = table[n]["start tessellate" if st == "tessellate" else "start"][1]
            per = 1e3 * secs / n
            growth = per / (1e3 * table[base][st][0] / base) if table[base][st][0] else 0.0
            w(f"{n:>9,} {st:<11}{secs:>9.2f}{per:>9.3f}{growth:>7.2f}x{peak:>9.0f}"
              f"{peak - start:>8.0f}{1e3 * (peak - start) / n:>9.1f}\n")
    w(f"growth: ms per surface at that size / ms per surface at {base:,} (1.00x: linear); "
      "+MB: peak over the process after its imports (OCP alone is about 300 MB)\n")
    w(f"cores: {len(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.1f}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
