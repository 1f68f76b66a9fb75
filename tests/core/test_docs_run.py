"""Every ```python block and every ``$ wfbridge ...`` console line of README.md and
docs/*.md runs, in a temporary folder with the repository's corpus/ linked into it, and
exits as documented; nothing is left in the repository (issue 24, "Docs that run").

A block that cannot run here is listed in NOT_RUN with the reason; a console line's
documented exit is the ``$ echo $?`` line after it, else 0 (1 for a batch whose
summary shows failed files).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import CORPUS, ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```([a-z]*)\n(.*?)^```", re.S | re.M)

#: (file, a line the block holds) -> why it is not run here
NOT_RUN: dict[tuple[str, str], str] = {
    # none: every python block runs here (a block that needs a dask scheduler, a GPU or
    # the network would be listed here with the reason)
}


def _blocks():
    out = []
    for doc in DOCS:
        for m in FENCE.finditer(doc.read_text()):
            out.append((doc.name, m.group(1), m.group(2)))
    return out


def _skip_reason(name: str, body: str) -> str | None:
    for (page, line), why in NOT_RUN.items():
        if page == name and line in body:
            return why
    return None


PYTHON = [(n, b) for n, kind, b in _blocks() if kind == "python"]
CONSOLE = [(n, b) for n, kind, b in _blocks()
           if kind == "console" and re.search(r"^\$ wfbridge ", b, re.M)]


def _scratch(tmp_path: Path) -> Path:
    os.symlink(CORPUS, tmp_path / "corpus")
    return tmp_path


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _untracked() -> set[str]:
    r = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                       capture_output=True, text=True)
    return {line[3:] for line in r.stdout.splitlines() if line.startswith("??")}


@pytest.fixture(scope="module")
def untracked_before():
    return _untracked()


def test_every_block_is_run_or_listed():
    assert PYTHON and CONSOLE
    used = {key for key in NOT_RUN if any(n == key[0] and key[1] in b for n, b in PYTHON)}
    assert used == set(NOT_RUN), "a NOT_RUN entry matches no block"
    # the blocks of every page that has any: none is dropped by the extraction
    assert {n for n, _ in PYTHON} >= {"README.md", "mesh.md", "render.md", "step.md",
                                      "import.md"}


@pytest.mark.parametrize("name,body", PYTHON,
                         ids=[f"{n}:{b.splitlines()[0][:40]}" for n, b in PYTHON])
def test_python_block_runs(name, body, tmp_path, untracked_before):
    why = _skip_reason(name, body)
    if why is not None:
        pytest.skip(f"listed in NOT_RUN: {why}")
    folder = _scratch(tmp_path)
    script = folder / "example.py"
    script.write_text(body)
    r = subprocess.run([sys.executable, str(script)], cwd=folder, capture_output=True,
                       text=True, timeout=300, env=_env())
    assert r.returncode == 0, f"{name}:\n{body}\n{r.stdout}\n{r.stderr}"
    assert "Traceback" not in r.stderr
    assert _untracked() <= untracked_before, "the example wrote into the repository"


def _commands(body: str) -> list[tuple[str, int]]:
    """(`wfbridge ...` command, documented exit) of a console block, in order."""
    lines = body.splitlines()
    out = []
    for i, line in enumerate(lines):
        if not line.startswith("$ wfbridge "):
            continue
        shown = []
        for nxt in lines[i + 1:]:
            if nxt.startswith("$ "):
                break
            shown.append(nxt)
        code = 0
        rest = [x for x in lines[i + 1:] if x.startswith("$ ")]
        if rest and rest[0] == "$ echo $?":
            code = int(lines[lines.index(rest[0], i + 1) + 1])
        elif any(re.match(r"\s+failed\s+[1-9]", s) for s in shown):
            code = 1
        out.append((line[2:], code))
    return out


@pytest.mark.parametrize("name,body", CONSOLE,
                         ids=[f"{n}:{b.splitlines()[0][:40]}" for n, b in CONSOLE])
def test_console_lines_run_and_exit_as_documented(name, body, tmp_path, untracked_before):
    folder = _scratch(tmp_path)
    for command, code in _commands(body):
        argv = [sys.executable, "-m", "wfbridge", *command.split()[1:]]
        r = subprocess.run(argv, cwd=folder, capture_output=True, text=True, timeout=300,
                           env=_env())
        assert r.returncode == code, f"{name}: {command}\n{r.stdout}\n{r.stderr}"
        assert "Traceback" not in r.stderr
    assert _untracked() <= untracked_before, "a command wrote into the repository"


def test_readme_run_starts_in_a_scratch_folder():
    run = (ROOT / "README.md").read_text().split("## Run", 1)[1]
    first = FENCE.search(run)
    assert first is not None
    assert first.group(2).splitlines()[0] == \
        '$ repo=$PWD && cd "$(mktemp -d)" && ln -s "$repo/corpus" corpus'


def test_named_test_paths_and_functions_exist():
    missing = []
    for doc in DOCS:
        text = doc.read_text()
        for path in re.findall(r"tests/[\w/]+\.py", text):
            if not (ROOT / path).exists():
                missing.append(f"{doc.name}: {path}")
        for func in set(re.findall(r"`(?:[\w/.]+::)?(test_\w+)`", text)):
            if not any(f"def {func}(" in p.read_text() for p in (ROOT / "tests").rglob("*.py")):
                missing.append(f"{doc.name}: {func}")
    assert missing == []
