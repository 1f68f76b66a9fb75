"""Benchmark of the polygon fast path against other OBJ loaders (not a test).

Generates a scan-like OBJ (a height-field grid with v, vt, vn and triangle
faces in v/vt/vn form: 1M vertices and 2M triangles by default, about 209 MB),
then times each reader in a fresh Python process and reports the whole-process
wall time, the time of the load call itself, the ratio to wfbridge and the
peak memory (ru_maxrss of the child, from os.wait4). wfbridge's modules are first
compiled to bytecode, as ``pip install`` leaves an installed package and the peers
in site-packages (an editable install under ``PYTHONDONTWRITEBYTECODE=1``, as on the
benchmark machine, would compile them again in every process)::

    python bench/bench_polygon.py                 # the 209 MB file
    python bench/bench_polygon.py --size 10M      # 10M triangles (about 1.1 GB)
    python bench/bench_polygon.py --only wfbridge-read,trimesh --repeat 3

With ``--repeat`` the contenders run interleaved (one round of each, then the next
round), so the machine's load hits all alike; the best run of each is kept.

Files go to bench/out/ (ignored by git) and are reused. Peers that are not
installed are skipped: pip install trimesh pymeshlab "tinyobjloader==2.0.0rc13"
(trimesh and tinyobjloader are in the dev extra).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "out"
SIZES = {"2M": (1000, 1000), "10M": (2237, 2237), "200k": (317, 317)}  # grid vertices per side

# ------------------------------------------------------------------ the test file


def generate(path: Path, nx: int, ny: int) -> None:
    """A height field: nx*ny vertices with vt and vn, 2 (nx-1)(ny-1) triangles."""
    import numpy as np

    rng = np.random.default_rng(1)
    u, v = np.meshgrid(np.linspace(0.0, 1.0, nx), np.linspace(0.0, 1.0, ny))
    u, v = u.ravel(), v.ravel()
    z = 0.05 * np.sin(9 * u) * np.cos(7 * v) + 0.002 * rng.standard_normal(u.size)
    xyz = np.column_stack([u * 2 - 1, v * 2 - 1, z])
    n = np.column_stack([-0.45 * np.cos(9 * u) * np.cos(7 * v),
                         0.35 * np.sin(9 * u) * np.sin(7 * v), np.ones_like(u)])
    n /= np.linalg.norm(n, axis=1)[:, None]
    i = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    tri = np.column_stack([a, b, c, a, c, d]).reshape(-1, 3) + 1
    tmp = path.with_suffix(".tmp")
    step = 100_000
    with open(tmp, "w", encoding="ascii", newline="\n") as fh:
        fh.write(f"# wfbridge benchmark: {nx * ny} vertices, {len(tri)} triangles\n")
        fh.write("mtllib scan.mtl\no scan\n")
        for rows, fmt in ((xyz, "v %.6f %.6f %.6f\n"), (np.column_stack([u, v]), "vt %.6f %.6f\n"),
                          (n, "vn %.4f %.4f %.4f\n")):
            for s in range(0, len(rows), step):
                part = rows[s:s + step]
                fh.write((fmt * len(part)) % tuple(part.ravel().tolist()))
        fh.write("g scan\nusemtl skin\ns 1\n")
        corner = "%d/%d/%d"
        line = "f " + " ".join([corner] * 3) + "\n"
        for s in range(0, len(tri), step):
            part = np.repeat(tri[s:s + step], 3, axis=1)  # v/vt/vn share the index
            fh.write((line * len(part)) % tuple(part.ravel().tolist()))
    tmp.replace(path)


# ------------------------------------------------------------------ the contenders

# Each child prints one JSON line with the time of the load call itself ("call")
# and what it read; the parent measures the whole process.
CHILDREN = {
    "import": """
t = time.perf_counter(); import wfbridge; call = time.perf_counter() - t
out = {'call': call, 'what': 'python, import wfbridge (numpy)'}
""",
    "bytes": """
t = time.perf_counter(); data = open(PATH, 'rb').read(); call = time.perf_counter() - t
out = {'call': call, 'what': f'{len(data)} bytes'}
""",
    "wfbridge-read": """
import wfbridge
t = time.perf_counter(); doc = wfbridge.read(PATH); call = time.perf_counter() - t
from wfbridge.reader import scan as fastpath
out = {'call': call, 'what': f'{len(doc.v)} v, {len(doc.faces)} f',
       'mode': 'native' if fastpath.native() else 'python', 'threads': fastpath.threads()}
""",
    "wfbridge-write": """
import wfbridge
doc = wfbridge.read(PATH)
dst = PATH + '.out.obj'
t = time.perf_counter(); wfbridge.write(doc, dst); call = time.perf_counter() - t
size = os.path.getsize(dst); os.remove(dst)
out = {'call': call, 'what': f'{size} bytes written', 'mode': 'write only'}
""",
    "trimesh": """
import trimesh
t = time.perf_counter(); m = trimesh.load(PATH); call = time.perf_counter() - t
out = {'call': call, 'what': f'{len(m.vertices)} v, {len(m.faces)} f'}
""",
    "pymeshlab": """
import pymeshlab
t = time.perf_counter(); ms = pymeshlab.MeshSet(); ms.load_new_mesh(PATH)
call = time.perf_counter() - t
m = ms.current_mesh()
out = {'call': call, 'what': f'{m.vertex_number()} v, {m.face_number()} f'}
""",
    "tinyobjloader": """
import tinyobjloader
t = time.perf_counter(); r = tinyobjloader.ObjReader(); ok = r.ParseFromFile(PATH)
call = time.perf_counter() - t
a = r.GetAttrib()
out = {'call': call, 'what': f'{len(a.vertices) // 3} v, ok={ok}'}
""",
}
MODULES = {"trimesh": "trimesh", "pymeshlab": "pymeshlab", "tinyobjloader": "tinyobjloader"}


def say(text: str = "") -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def run_child(name: str, path: Path, env: dict) -> dict:
    code = "import json, os, sys, time\nPATH = sys.argv[1]\n" + CHILDREN[name] + \
        "\nprint(json.dumps(out))\n"
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    out, err = proc.stdout.read(), proc.stderr.read()
    proc.stdout.close()
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        return {"error": err.decode(errors="replace").strip().splitlines()[-1:]}
    res = json.loads(out.decode().strip().splitlines()[-1])
    res["wall"] = wall
    res["rss_mb"] = usage.ru_maxrss / 1024  # Linux: KiB
    return res


def compile_wfbridge() -> str:
    """Compile wfbridge's modules to bytecode (``__pycache__``), as ``pip install`` does
    for an installed package and for the peers in site-packages; an editable install
    under ``PYTHONDONTWRITEBYTECODE=1`` would otherwise compile every module again in
    every child (about 50 ms of each wfbridge process). Returns what was done."""
    import importlib.util

    spec = importlib.util.find_spec("wfbridge")
    if spec is None or not spec.submodule_search_locations:
        return "not found"
    folder = list(spec.submodule_search_locations)[0]
    done = subprocess.run([sys.executable, "-m", "compileall", "-q", folder],
                          capture_output=True, check=False)
    return "compiled (as installed)" if done.returncode == 0 else "not compiled"


def available(name: str) -> bool:
    mod = MODULES.get(name)
    if mod is None:
        return True
    code = f"import importlib.util, sys; sys.exit(importlib.util.find_spec({mod!r}) is None)"
    return subprocess.run([sys.executable, "-c", code]).returncode == 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--generate"]:
        generate(Path(argv[1]), int(argv[2]), int(argv[3]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", choices=sorted(SIZES), default="2M",
                    help="triangles: 2M (209 MB, default), 10M, or 200k (a quick check)")
    ap.add_argument("--only", default="", help="comma-separated contenders")
    ap.add_argument("--repeat", type=int, default=1, help="runs per contender (best kept)")
    ap.add_argument("--fallback", action="store_true",
                    help="also time the pure-Python fast path (WFBRIDGE_NO_NATIVE=1)")
    ap.add_argument("--threads", default="", help="WFBRIDGE_THREADS for the wfbridge runs")
    args = ap.parse_args(argv)

    OUT.mkdir(exist_ok=True)
    nx, ny = SIZES[args.size]
    path = OUT / f"grid-{args.size}.obj"
    if not path.exists():
        # in a child: the parent stays small, since ru_maxrss survives fork and exec
        t = time.perf_counter()
        subprocess.run([sys.executable, __file__, "--generate", str(path), str(nx), str(ny)],
                       check=True)
        say(f"generated {path} in {time.perf_counter() - t:.1f} s")
    size = path.stat().st_size
    subprocess.run([sys.executable, "-c", f"open({str(path)!r}, 'rb').read()"], check=True)

    names = [n for n in CHILDREN if not args.only or n in args.only.split(",")]
    env = dict(os.environ)
    compiled = compile_wfbridge()
    if args.threads:
        env["WFBRIDGE_THREADS"] = args.threads
    contenders: list[tuple[str, dict]] = []
    for name in names:
        if not available(name):
            say(f"{name}: not installed, skipped")
            continue
        contenders.append((name, env))
        if args.fallback and name == "wfbridge-read":
            contenders.append((name + " (pure Python)", {**env, "WFBRIDGE_NO_NATIVE": "1"}))
    best: dict[str, dict] = {}
    for _ in range(args.repeat):  # interleaved: the machine's load hits every one alike
        for label, e in contenders:
            if "error" in best.get(label, {}):
                continue
            r = run_child(label.split(" ")[0], path, e)
            if "error" in r or label not in best or r["wall"] < best[label]["wall"]:
                best[label] = r
    runs = [(label, best[label], e) for label, e in contenders]

    ref = next((r for n, r, _ in runs if n == "wfbridge-read" and "error" not in r), None)
    say(f"\nfile: {path.name}, {size / 1e6:.0f} MB; python {sys.version.split()[0]}; "
          f"{os.cpu_count()} cores; wfbridge's bytecode: {compiled}")
    say("| run | whole process (s) | load call (s) | x wfbridge read (whole) | "
          "peak RSS (MB) | read |")
    say("|---|---:|---:|---:|---:|---|")
    for name, r, _ in runs:
        if "error" in r:
            say(f"| {name} | failed: {r['error']} | | | | |")
            continue
        ratio = f"{r['wall'] / ref['wall']:.1f}" if ref and not name.startswith(
            ("bytes", "import", "wfbridge-write")) else ""
        extra = f" ({r['mode']})" if "mode" in r else ""
        say(f"| {name}{extra} | {r['wall']:.2f} | {r['call']:.2f} | {ratio} | "
              f"{r['rss_mb']:.0f} | {r['what']} |")
    for peer, target in (("tinyobjloader", 3.0), ("trimesh", 10.0)):
        r = next((r for n, r, _ in runs if n == peer and "error" not in r), None)
        if ref and r:
            whole, call = r["wall"] / ref["wall"], r["call"] / ref["call"]
            say(f"{peer}: {whole:.1f}x the wfbridge read (whole process), {call:.1f}x (load "
                f"call); target {target:g}x: {'met' if whole >= target else 'NOT met'}")
    if ref:
        gbs = size / ref["call"] / 1e9
        say(f"\nwfbridge read: {gbs:.2f} GB/s in the read call, "
              f"{size / ref['wall'] / 1e9:.2f} GB/s whole process (1 GB/s would be "
              f"{size / 1e9:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
