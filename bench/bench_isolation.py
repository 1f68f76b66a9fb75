"""What the engine boundary costs (converters/engine.py): each file's work in-process
against the same work in a supervised child process, in the same run.

    python bench/bench_isolation.py [--cad DIR] [--repeat N] [--limit N]

Fixed costs, each the median of 50 calls that do nothing: ``engine.run`` as a single
command runs it (one child forked for the call) from a process that has imported only
the format core, as the command line has when it forks; the same from this process,
which has the engines loaded; and ``reuse=True``, as a batch runs its files (one
server child, forked once). Then per job and file: the in-process time and the time
through ``engine.run_job(..., reuse=True, result=False)``, as a batch runs it
(the best of ``--repeat``), after the
job's engines are imported (``engine.preload``, as a batch does once). The jobs:
``import`` of every STEP/IGES file of ``--cad`` (default ``../shared/corpus-cad``
next to the repository, skipped when absent), ``export`` and ``tessellate`` of
``corpus/spec/*.obj``. Prints one row per job: files, total in-process seconds,
total isolated seconds, the added share of the total and of the median file.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _nothing():
    return None


def fixed_cost(n: int = 50, reuse: bool = False) -> float:
    from wfbridge.converters import engine

    times = []
    for _ in range(n):
        t = time.perf_counter()
        engine.run(_nothing, reuse=reuse)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def fixed_cost_of_a_command() -> float:
    """The one-fork cost in a fresh process that has only the core imported."""
    import subprocess

    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); import wfbridge.cli, "
            "bench.bench_isolation as b; print(b.fixed_cost())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return float(out.stdout.split()[-1])


def _best(func, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        try:
            func()
        except Exception:  # noqa: BLE001 - a file that fails costs its time all the same
            pass
        best = min(best, time.perf_counter() - t)
    return best


def measure(job: str, files: list[Path], suffix: str, repeat: int
            ) -> list[tuple[str, float, float]]:
    from wfbridge.converters import engine, jobs

    func = {"import": jobs.import_cad, "export": jobs.export,
            "tessellate": jobs.tessellate}[job]
    engine.preload(engine.PRELOAD.get(job, ()))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / f"out{suffix}")
        for f in files:
            inproc = _best(lambda f=f: func(str(f), out, {}), repeat)
            iso = _best(lambda f=f: engine.run_job(func, str(f), out, {}, reuse=True,
                                                   result=False), repeat)
            rows.append((f.name, inproc, iso))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cad", default=str(ROOT.parent / "shared" / "corpus-cad"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--limit", type=int, default=0, help="at most N files a job (0: all)")
    ap.add_argument("--per-file", action="store_true", help="also print every file's row")
    ns = ap.parse_args(argv)
    command = fixed_cost_of_a_command()
    from wfbridge.converters import engine

    engine.preload(engine.PRELOAD["export"] + engine.PRELOAD["import"])
    loaded, served = fixed_cost(), fixed_cost(reuse=True)
    print(f"fixed cost of a call (median of 50): a command's one fork {command * 1000:.1f} ms; "
          f"one fork of a process with the engines loaded {loaded * 1000:.1f} ms; "
          f"a batch's server child {served * 1000:.2f} ms")
    spec = sorted((ROOT / "corpus" / "spec").glob("*.obj"))
    cad = Path(ns.cad)
    plans = [("export", spec, ".step"), ("tessellate", spec, ".obj")]
    if cad.is_dir():
        steps = sorted(p for p in cad.iterdir()
                       if p.suffix.lower() in (".step", ".stp", ".iges", ".igs"))
        plans.insert(0, ("import", steps, ".obj"))
    print(f"{'job':<11}{'files':>6}{'in-process s':>14}{'isolated s':>12}"
          f"{'added, total':>14}{'added, median file':>20}")
    for job, files, suffix in plans:
        if ns.limit:
            files = files[:ns.limit]
        rows = measure(job, files, suffix, ns.repeat)
        tin = sum(r[1] for r in rows)
        tiso = sum(r[2] for r in rows)
        med = statistics.median((r[2] - r[1]) / r[1] for r in rows if r[1] > 0)
        print(f"{job:<11}{len(rows):>6}{tin:>14.3f}{tiso:>12.3f}"
              f"{(tiso - tin) / tin * 100:>13.1f}%{med * 100:>19.1f}%")
        if ns.per_file:
            for name, a, b in rows:
                print(f"    {name:<40}{a * 1000:>10.1f} ms{b * 1000:>10.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
