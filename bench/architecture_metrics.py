"""The structure figures of issue 9, from the source tree (not a benchmark of speed).

Prints the largest files and functions, the import cycles (every scope, as
tests/core/test_architecture.py sees them), the OCP import sites (issue 20: only
converters/ocp.py, the one table of OCP names, may have any), the modules that
only re-export names living elsewhere, and the ruff and mypy counts.

    python bench/architecture_metrics.py [--repo DIR] [--no-tools]
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
import re
import subprocess
import sys
from pathlib import Path


def _load_arch(repo: Path):
    here = Path(__file__).resolve().parents[1] / "tests" / "core" / "test_architecture.py"
    spec = importlib.util.spec_from_file_location("_arch", here)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.ROOT = repo
    return mod


def elementary_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Every elementary cycle (small graphs only), each from its smallest node."""
    out = []
    nodes = sorted(edges)
    for start in nodes:
        stack = [(start, [start])]
        while stack:
            v, path = stack.pop()
            for w in sorted(edges[v]):
                if w == start:
                    out.append(path)
                elif w > start and w not in path:
                    stack.append((w, [*path, w]))
    return out


def functions(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node.name, node.lineno, (node.end_lineno or node.lineno) - node.lineno + 1


def _n(count: int, what: str) -> str:
    return f"{count} {what}{'' if count == 1 else 's'}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--no-tools", action="store_true", help="skip ruff and mypy")
    ap.add_argument("--top", type=int, default=10)
    ns = ap.parse_args()
    repo = Path(ns.repo).resolve()
    arch = _load_arch(repo)
    files = {m: p for m, p in arch.source_files().items() if p.suffix == ".py"}
    sizes = sorted(((p.read_text().count("\n"), p.relative_to(repo)) for p in files.values()),
                   reverse=True)
    print(f"## files ({len(files)} Python modules)")
    for n, p in sizes[: ns.top]:
        print(f"{n:6d}  {p}")
    print(f"files over {arch.MAX_FILE_LINES} lines: "
          f"{sum(1 for n, _ in sizes if n > arch.MAX_FILE_LINES)}")
    funcs = sorted(((length, f"{p.relative_to(repo)}:{line} {name}")
                    for p in files.values() for name, line, length in functions(p)),
                   reverse=True)
    print(f"\n## largest functions ({len(funcs)} functions)")
    for n, where in funcs[: ns.top]:
        print(f"{n:6d}  {where}")
    print(f"functions over {arch.MAX_FUNCTION_LINES} lines: "
          f"{sum(1 for n, _ in funcs if n > arch.MAX_FUNCTION_LINES)}")
    edges, _ = arch.graph()
    sccs = arch.cycles(edges)
    elem = elementary_cycles(edges)
    print(f"\n## import cycles: {len(sccs)} strongly connected components, "
          f"{len(elem)} elementary cycles")
    for c in elem:
        print("  " + " -> ".join(c + [c[0]]))
    sites = {m: arch.ocp_imports(p) for m, p in files.items()}
    sites = {m: lines for m, lines in sites.items() if lines}
    table = len(sites.get(arch.OCP_TABLE, []))
    others = {m: lines for m, lines in sites.items() if m != arch.OCP_TABLE}
    print(f"\n## OCP import sites: {sum(map(len, sites.values()))} in {_n(len(sites), 'module')} "
          f"({table} in the table {arch.OCP_TABLE}, "
          f"{sum(map(len, others.values()))} in {_n(len(others), 'other module')})")
    for m, lines in sorted(others.items()):
        print(f"{len(lines):6d}  {files[m].relative_to(repo)}")
    reexports = arch.reexport_modules()
    print(f"\n## re-export modules: {len(reexports)}")
    for m in reexports:
        print(f"  {m}")
    if not ns.no_tools:
        r = subprocess.run([sys.executable, "-m", "ruff", "check", "--statistics", "."],
                           cwd=repo, capture_output=True, text=True)
        m = re.search(r"Found (\d+) error", r.stdout + r.stderr)
        print(f"\n## ruff check: {m.group(1) if m else 0} problems")
        r = subprocess.run(["bash", str(repo / ".ci" / "typecheck")], cwd=repo,
                           capture_output=True, text=True)
        m = re.search(r"Found (\d+) errors? in (\d+) file", r.stdout)
        print(f"## mypy (bash .ci/typecheck): "
              f"{f'{m.group(1)} errors in {m.group(2)} files' if m else 'no errors'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
