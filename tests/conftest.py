"""Shared test helpers (trimesh-style ``wrap_as_stream`` for inline OBJ text)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "corpus"
SPEC = CORPUS / "spec"


def corpus_files() -> list[Path]:
    return sorted(CORPUS.rglob("*.obj"))


@pytest.fixture
def corpus() -> Path:
    return CORPUS


def write_read(doc):
    """meshio-style round trip: write, read back (lenient), return the new document."""
    import wfbridge

    text = doc.dumps()
    back, _ = wfbridge.loads_lenient(text)
    return back, text
