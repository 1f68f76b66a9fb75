"""Fuzz run over mutated corpus files (not a test: run by hand, figures in docs/).

Each mutated file goes through every command's reader path in a worker process
(lenient and strict read, audit, upgrade, write and re-read; with ``--engines``
also the B-rep build and the tessellation) with a wall-clock alarm and an
address-space limit. It counts:

* crashes: any exception that is not a ``WfbridgeError`` (a traceback a user
  would see), and any worker that dies;
* slow runs: a file whose work takes longer than ``--timeout`` seconds;
* memory: a file that needs more than ``--memory`` MB (MemoryError under the limit).

    python bench/fuzz.py -n 10000 [--jobs 2] [--engines] [--seed 1] [--keep DIR]

The mutations: byte flips, inserted and deleted bytes, duplicated and dropped
lines, numbers replaced by huge, tiny, negative, non-finite or 5,000-digit
values, statements from other files spliced in, continuation backslashes, NUL
and non-UTF-8 bytes, truncation.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import resource
import signal
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:e-?\d+)?")
WEIRD = [b"1e309", b"-1e309", b"nan", b"inf", b"1e-320", b"0", b"-0", b"99999999999",
         b"-99999999999", b"9" * 5000, b"1" * 80, b"4294967297", b"-2147483649", b"1e9"]


def corpus_files() -> list[Path]:
    return sorted(p for p in (ROOT / "corpus").rglob("*.obj"))


def mutate(data: bytes, others: list[bytes], rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        kind = rng.randrange(9)
        if kind == 0 and b:
            b[rng.randrange(len(b))] = rng.randrange(256)
        elif kind == 1:
            pos = rng.randrange(len(b) + 1)
            b[pos:pos] = bytes(rng.choice([b"\\\n", b"\x00", b"\xff\xfe", b"#", b"/", b" -",
                                           b"\r", b"$1", b"\n"]))
        elif kind == 2 and b:
            pos = rng.randrange(len(b))
            del b[pos:pos + rng.randint(1, 20)]
        elif kind in (3, 4):
            lines = bytes(b).split(b"\n")
            if lines:
                i = rng.randrange(len(lines))
                if kind == 3:
                    lines[i:i] = [lines[i]] * rng.choice([1, 2, 50])
                else:
                    del lines[i]
            b = bytearray(b"\n".join(lines))
        elif kind == 5:
            nums = list(NUMBER.finditer(bytes(b)))
            if nums:
                m = rng.choice(nums)
                b[m.start():m.end()] = rng.choice(WEIRD)
        elif kind == 6 and others:
            donor = rng.choice(others).split(b"\n")
            lines = bytes(b).split(b"\n")
            i = rng.randrange(len(lines) + 1)
            j = rng.randrange(len(donor))
            lines[i:i] = donor[j:j + rng.randint(1, 8)]
            b = bytearray(b"\n".join(lines))
        elif kind == 7 and b:
            del b[rng.randrange(len(b)):]
        elif kind == 8:
            nums = list(NUMBER.finditer(bytes(b)))
            if nums:
                m = rng.choice(nums)
                b[m.start():m.end()] = str(rng.choice([-1, -2, -1000, 2**31, 3, 1000])
                                           ).encode()
    return bytes(b)


def _limit(memory_mb: int) -> None:
    limit = memory_mb << 20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


class _Slow(Exception):
    pass


def _alarm(signum, frame):  # noqa: ARG001
    raise _Slow()


def _work(path: str, engines: bool) -> None:
    import wfbridge
    from wfbridge.diagnostics import WfbridgeError

    folder = os.path.dirname(path)
    try:
        doc, report = wfbridge.read_lenient(path, root=folder)
    except WfbridgeError:
        return
    try:
        wfbridge.read(path, root=folder)
    except WfbridgeError:
        pass
    wfbridge.check(doc)
    text = wfbridge.dumps(doc)
    wfbridge.loads_lenient(text)
    try:
        wfbridge.upgrade(doc)
        wfbridge.dumps(doc)
    except WfbridgeError:
        pass
    if engines:
        from wfbridge.converters.cadexport import brep
        from wfbridge.converters.mesh import tessellate

        for fn in (brep.build, tessellate.tessellate):
            try:
                fn(doc)
            except WfbridgeError:
                pass


def run_one(args: tuple[str, int, int, bool]) -> dict:
    path, timeout, memory_mb, engines = args
    signal.signal(signal.SIGALRM, _alarm)
    start = time.perf_counter()
    out = {"path": path, "outcome": "ok"}
    signal.alarm(timeout)
    try:
        _work(path, engines)
    except _Slow:
        out["outcome"] = "slow"
    except MemoryError:
        out["outcome"] = "memory"
    except RecursionError:
        out["outcome"] = "crash"
        out["error"] = "RecursionError"
    except Exception:
        out["outcome"] = "crash"
        out["error"] = traceback.format_exc(limit=6)
    finally:
        signal.alarm(0)
    out["seconds"] = time.perf_counter() - start
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=10_000, help="mutated files (default 10000)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=int, default=10, help="seconds per file (default 10)")
    ap.add_argument("--memory", type=int, default=1024, help="MB per worker (default 1024)")
    ap.add_argument("--engines", action="store_true", help="also B-rep and tessellation")
    ap.add_argument("--keep", default=str(ROOT / "bench" / "out" / "fuzz"),
                    help="folder for the mutated files and the findings")
    ns = ap.parse_args()
    rng = random.Random(ns.seed)
    sources = corpus_files()
    datas = [p.read_bytes() for p in sources]
    keep = Path(ns.keep)
    keep.mkdir(parents=True, exist_ok=True)
    for old in keep.glob("f*.obj"):
        old.unlink()
    paths = []
    for i in range(ns.n):
        k = rng.randrange(len(datas))
        p = keep / f"f{i:05d}-{sources[k].stem}.obj"
        p.write_bytes(mutate(datas[k], datas, rng))
        paths.append(str(p))
    start = time.perf_counter()
    counts = {"ok": 0, "crash": 0, "slow": 0, "memory": 0, "worker-died": 0}
    findings = []
    slowest, peak = (0.0, ""), 0.0
    with ProcessPoolExecutor(ns.jobs, initializer=_limit, initargs=(ns.memory,)) as ex:
        futures = [ex.submit(run_one, (p, ns.timeout, ns.memory, ns.engines)) for p in paths]
        for fut in futures:
            try:
                r = fut.result()
            except Exception as exc:  # the worker died
                r = {"outcome": "worker-died", "error": repr(exc)}
            counts[r["outcome"]] += 1
            slowest = max(slowest, (r.get("seconds", 0.0), r.get("path", "")))
            peak = max(peak, r.get("peak_mb", 0.0))
            if r["outcome"] != "ok":
                findings.append(r)
    wall = time.perf_counter() - start
    (keep / "findings.json").write_text(json.dumps(findings, indent=1))
    print(f"{ns.n} mutated files of {len(sources)} corpus files, seed {ns.seed}, "
          f"{'with' if ns.engines else 'without'} engines, {wall:.0f} s on {ns.jobs} workers")
    print(" ".join(f"{k}: {v}" for k, v in counts.items()))
    print(f"slowest file {slowest[0]:.2f} s ({Path(slowest[1]).name}); "
          f"peak worker memory {peak:.0f} MB (resident)")
    for f in findings[:10]:
        print(f.get("path"), f["outcome"], (f.get("error") or "").strip().splitlines()[-1:])
    return 0 if counts["ok"] == ns.n else 1


if __name__ == "__main__":
    sys.exit(main())
