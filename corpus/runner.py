"""Corpus runner: read every corpus file, compare with manifest.json, print a table.

    python corpus/runner.py            # pass/fail table, exit 1 on any failure
    python corpus/runner.py --update   # rewrite the 'result' part of manifest.json

The manifest records, per file: where it came from (source, licence), what it
exercises, and what it must produce: statement counts and the diagnostic codes
(with severity) of a lenient read. ``--update`` only rewrites ``result``; the
descriptions are written by hand.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def result_of(path: Path) -> dict:
    import wfbridge

    doc, report = wfbridge.read_lenient(path)
    return {
        "counts": dict(sorted(doc.counts().items())),
        "codes": sorted({f"{d.severity.value} {int(d.code)} {d.code.name}" for d in report}),
    }


def load() -> dict:
    return json.loads((HERE / "manifest.json").read_text())


def files() -> list[Path]:
    return sorted(p for p in HERE.rglob("*.obj"))


def main(argv: list[str]) -> int:
    manifest = load()
    entries = manifest["files"]
    failures = 0
    rows = []
    for path in files():
        rel = path.relative_to(HERE).as_posix()
        got = result_of(path)
        entry = entries.get(rel)
        if "--update" in argv:
            entries.setdefault(rel, {"source": "?", "licence": "?", "about": "?"})["result"] = got
            continue
        ok = entry is not None and entry.get("result") == got
        failures += not ok
        rows.append((rel, "pass" if ok else "FAIL"))
    if "--update" in argv:
        (HERE / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        return 0
    width = max(len(r[0]) for r in rows)
    for rel, status in rows:
        sys.stdout.write(f"{rel:{width}s}  {status}\n")
    sys.stdout.write(f"{len(rows) - failures} passed, {failures} failed\n")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
