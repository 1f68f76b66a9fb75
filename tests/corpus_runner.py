"""Import shim: the corpus runner lives in corpus/runner.py."""

import importlib.util
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "wfbridge_corpus_runner", Path(__file__).resolve().parent.parent / "corpus" / "runner.py")
runner = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(runner)


def mismatches() -> list[str]:
    entries = runner.load()["files"]
    bad = []
    for path in runner.files():
        rel = path.relative_to(runner.HERE).as_posix()
        if rel not in entries or entries[rel].get("result") != runner.result_of(path):
            bad.append(rel)
    missing = set(entries) - {p.relative_to(runner.HERE).as_posix() for p in runner.files()}
    return bad + sorted(missing)
