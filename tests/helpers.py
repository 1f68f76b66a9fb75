"""Shared test helpers: the repository's paths, the corpus, and the corpus runner.

Import them as ``from tests.helpers import SPEC``; the tests folder is a package, so
no path tricks are needed.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "corpus"
SPEC = CORPUS / "spec"
DOCS = ROOT / "docs"


def corpus_files() -> list[Path]:
    return sorted(CORPUS.rglob("*.obj"))


def write_read(doc):
    """meshio-style round trip: write, read back (lenient); the input is unchanged.

    Returns the document read back and the text written.
    """
    import wfbridge

    before = wfbridge.dumps(doc)
    text = wfbridge.dumps(doc)
    back, _ = wfbridge.loads_lenient(text)
    assert wfbridge.dumps(doc) == before, "writing changed the document"
    return back, text


def corpus_runner():
    """corpus/runner.py as a module (it is a script, not a package)."""
    spec = importlib.util.spec_from_file_location("wfbridge_corpus_runner",
                                                  CORPUS / "runner.py")
    assert spec is not None and spec.loader is not None
    runner = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(runner)
    return runner


def corpus_mismatches() -> list[str]:
    """Corpus files whose result differs from the manifest, and manifest entries
    without a file."""
    runner = corpus_runner()
    entries = runner.load()["files"]
    bad = []
    for path in runner.files():
        rel = path.relative_to(runner.HERE).as_posix()
        if rel not in entries or entries[rel].get("result") != runner.result_of(path):
            bad.append(rel)
    missing = set(entries) - {p.relative_to(runner.HERE).as_posix() for p in runner.files()}
    return bad + sorted(missing)
