"""Mutation fuzz of the command line's reader path (issue 10), outside CI time.

Each of N files is a corpus file (corpus/spec, under 4 KB) with one to six
mutations (inserted hostile tokens, deleted runs, random bytes); every file goes
through ``wfbridge.cli.main`` as ``check``, ``info``, ``upgrade -o`` and
``tessellate --stech 'cparma 1 1'``. A run that raises, returns an exit code
outside 0/1/2, or takes over 10 s is counted and its file kept.

    python bench/fuzz_cli.py            (10,000 files, seed 10)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import random
import resource
import tempfile
import time
from pathlib import Path

from wfbridge.cli import main

SPEC = Path(__file__).resolve().parents[1] / "corpus" / "spec"
TOKENS = [b"\x00", b"\xff", b"\\\n", b" 1e999", b" nan", b" -0", b" 9" * 4400, b"\n",
          b" $1", b"call ", b"mtllib \x00x.mtl", b"\x1b[31m", b" -2147483649", b"\t"]


def mutate(rng: random.Random, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 6)):
        at = rng.randint(0, len(buf))
        kind = rng.randint(0, 2)
        if kind == 0:
            buf[at:at] = rng.choice(TOKENS)
        elif kind == 1:
            del buf[at:at + rng.randint(1, 20)]
        else:
            buf[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    return bytes(buf)


def run(n: int, seed: int, keep: Path) -> dict:
    seeds = sorted(p for p in SPEC.glob("*.obj") if p.stat().st_size < 4000)
    rng = random.Random(seed)
    folder = tempfile.mkdtemp(prefix="wfbridge-fuzz-")
    src = os.path.join(folder, "f.obj")
    stats = {"files": n, "runs": 0, "crashes": 0, "over_10s": 0, "worst_s": 0.0}
    for i in range(n):
        data = mutate(rng, rng.choice(seeds).read_bytes())
        with open(src, "wb") as fh:
            fh.write(data)
        for args in (["check", src], ["info", src], ["upgrade", src, "-o", folder + "/u.obj"],
                     ["tessellate", "--stech", "cparma 1 1", "--ctech", "cparm 2", src,
                      folder + "/t.obj"]):
            t0 = time.perf_counter()
            bad = False
            try:
                with contextlib.redirect_stdout(io.StringIO()), \
                        contextlib.redirect_stderr(io.StringIO()):
                    bad = main(args) not in (0, 1, 2)
            except BaseException as exc:  # noqa: BLE001 - what the fuzz counts
                bad = True
                print(f"file {i}: {args[0]}: {type(exc).__name__}: {exc}")
            dt = time.perf_counter() - t0
            stats["runs"] += 1
            stats["worst_s"] = max(stats["worst_s"], round(dt, 3))
            stats["over_10s"] += dt > 10
            if bad:
                stats["crashes"] += 1
            if bad or dt > 10:
                (keep / f"fuzz-{seed}-{i}.obj").write_bytes(data)
    stats["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
    return stats


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=10)
    ap.add_argument("--keep", default=tempfile.gettempdir(), help="folder for failing files")
    a = ap.parse_args()
    print(run(a.files, a.seed, Path(a.keep)))
