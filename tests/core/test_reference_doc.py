"""docs/reference.md, the project's format reference, and every citation of it.

Code, tests and docs cite the reference by section ("docs/reference.md 5.9",
"docs/reference.md section 4", "docs/reference.md 5.3-5.7"). These tests check that
the page exists with its fixed numbering (sections 1-7, subsections 5.1-5.11) and
that every citation in wfbridge/, converters/, tests/, docs/ and README.md names a
heading that exists, so a renumbered or missing section cannot go unnoticed.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest


def _root() -> Path:
    here = Path(__file__).resolve().parent
    for p in (here, *here.parents):
        if (p / "pyproject.toml").is_file() and (p / "wfbridge").is_dir():
            return p
    raise AssertionError("repository root not found")  # pragma: no cover


ROOT = _root()
REFERENCE = Path("docs") / "reference.md"
SCANNED = ("wfbridge", "converters", "tests", "docs", "README.md")
SUFFIXES = {".py", ".pyi", ".md", ".c", ".h", ".txt", ".toml", ".cfg", ".json"}
#: this file cites bad sections on purpose (to show the check fails); it is not scanned
SELF = Path(__file__).resolve()

_NUM = r"\d+(?:\.\d+)?"
#: "docs/reference.md" [":" | ","] ["section" | "sections"] N[.M]
#: [("-" | "/" | "," | "and" | "to") N[.M]]... ["[wfbridge]"]
CITATION = re.compile(
    rf"docs/reference\.md[:,]?\s+(?:sections?\s+)?({_NUM}(?:\s*(?:-|/|,|and|to)\s*{_NUM})*)"
    r"(\s*\[wfbridge\])?"
)
HEADING = re.compile(r"^(#{2,3}) (\d+(?:\.\d+)?)\.? (.+?)\s*$", re.MULTILINE)


def headings(text: str) -> dict[str, str]:
    """Section number -> heading text of every ``## N.`` and ``### N.M`` heading."""
    found: dict[str, str] = {}
    for level, num, title in HEADING.findall(text):
        if (level == "##") != ("." not in num):
            continue  # "## 5.1" or "### 5" would be a numbering mistake: not a heading here
        found[num] = title
    return found


def section_text(text: str, num: str) -> str:
    """The body of section ``num`` (up to the next heading of the same or a higher level)."""
    level = "##" if "." not in num else "###"
    m = re.search(rf"^{level} {re.escape(num)}\.? .*$", text, re.MULTILINE)
    if m is None:
        return ""
    stop = re.compile(r"^##? \d" if level == "##" else r"^#{2,3} \d", re.MULTILINE)
    nxt = stop.search(text, m.end())
    return text[m.start(): nxt.start() if nxt else len(text)]


def _expand(spec: str) -> list[str]:
    """'5.3-5.7' -> 5.3, 5.4, ..., 5.7; '4.1/4.5' -> 4.1, 4.5; '4 and 5' -> 4, 5."""
    out: list[str] = []
    parts = re.split(r"\s*(-|/|,|and|to)\s*", spec)
    nums, seps = parts[0::2], parts[1::2]
    out.append(nums[0])
    for sep, num in zip(seps, nums[1:], strict=True):
        lo = out[-1]
        if sep in ("-", "to"):
            a, b = lo.split("."), num.split(".")
            if len(a) == len(b) == 2 and a[0] == b[0]:
                out.extend(f"{a[0]}.{k}" for k in range(int(a[1]) + 1, int(b[1]) + 1))
                continue
            if len(a) == len(b) == 1:
                out.extend(str(k) for k in range(int(a[0]) + 1, int(b[0]) + 1))
                continue
        out.append(num)
    return out


def _texts(root: Path):
    """(path relative to root, text) of every scanned text file under root."""
    for name in SCANNED:
        p = root / name
        files = [p] if p.is_file() else sorted(p.rglob("*")) if p.is_dir() else []
        for q in files:
            if (not q.is_file() or q.suffix not in SUFFIXES or "__pycache__" in q.parts
                    or q.resolve() == SELF):
                continue
            try:
                yield str(q.relative_to(root)), q.read_text(encoding="utf-8")
            except (UnicodeDecodeError, OSError):
                continue


def citations(root: Path) -> list[tuple[str, int, str, bool]]:
    """(file, line, cited section spec, marked [wfbridge]) for every citation under root."""
    found = []
    for path, text in _texts(root):
        for m in CITATION.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            found.append((path, line, m.group(1), bool(m.group(2))))
    return found


def bad_citations(root: Path) -> list[str]:
    """Every citation under ``root`` that names no heading of docs/reference.md."""
    ref = root / REFERENCE
    if not ref.is_file():
        return [f"{REFERENCE} does not exist"]
    text = ref.read_text(encoding="utf-8")
    known = headings(text)
    bad = []
    for path, line, spec, decision in citations(root):
        for num in _expand(spec):
            if num not in known:
                bad.append(f"{path}:{line}: docs/reference.md {spec}: no section {num}")
            elif decision and "Decision [wfbridge]" not in section_text(text, num):
                bad.append(f"{path}:{line}: docs/reference.md {spec} [wfbridge]: section "
                           f"{num} records no decision")
    return bad


# -- the page ------------------------------------------------------------------------------


def test_reference_exists_with_sections_1_to_7():
    text = (ROOT / REFERENCE).read_text(encoding="utf-8")
    known = headings(text)
    top = [n for n in known if "." not in n]
    assert top == [str(k) for k in range(1, 8)], top


def test_reference_has_subsections_5_1_to_5_11():
    known = headings((ROOT / REFERENCE).read_text(encoding="utf-8"))
    fives = [n for n in known if n.startswith("5.")]
    assert fives == [f"5.{k}" for k in range(1, 12)], fives


def test_reference_titles_keep_their_meaning():
    # the numbers are cited for their content: a title moving to another number is a break
    known = headings((ROOT / REFERENCE).read_text(encoding="utf-8"))
    expected = {
        "1": "Lexical", "2": "Statements", "3": "State", "4": "Checks when `end` is read",
        "5": "Mathematics", "6": "Approximation", "7": "Superseded 2.11",
        "5.1": "Global to local", "5.2": "Rational", "5.3": "bspline", "5.4": "bezier",
        "5.5": "cardinal", "5.6": "taylor", "5.7": "bmatrix", "5.8": "Surfaces",
        "5.9": "Exact conversion", "5.10": "Trimming", "5.11": "Special curves and points",
    }
    for num, start in expected.items():
        assert known[num].startswith(start), (num, known[num])


def test_reference_marks_decisions_and_says_where_it_comes_from():
    text = (ROOT / REFERENCE).read_text(encoding="utf-8")
    head = text[: text.index("## 1.")]
    assert "machine translation" in head and "corpus/spec/" in head
    assert "docs/format.md" in text or "(format.md" in text
    for num in ("1", "2", "3", "4", "5.1", "5.9", "5.10", "6", "7"):
        assert "Decision [wfbridge]" in section_text(text, num), num


# -- the citations ------------------------------------------------------------------------


def test_citations_are_found():
    # guards the pattern itself: the code, tests and docs cite the reference often
    found = citations(ROOT)
    files = {f for f, *_ in found}
    assert len(found) >= 20, found
    assert {"docs/step.md", "docs/mesh.md"} <= files, files


def test_every_citation_names_an_existing_section():
    assert bad_citations(ROOT) == []


def test_no_citation_of_files_outside_the_repository():
    # the reference used to be a file outside the repository ("REFERENCE.md")
    offenders = []
    for path, text in _texts(ROOT):
        for m in re.finditer(r"\bREFERENCE\.md\b", text):
            offenders.append(f"{path}:{text.count(chr(10), 0, m.start()) + 1}")
        if path.endswith(".md") and re.search(r"\bshared/", text):
            offenders.append(f"{path}: names a shared/ folder outside the repository")
    assert offenders == []


# -- the checker itself can fail ------------------------------------------------------------


def _tree(tmp_path: Path, cite: str) -> Path:
    (tmp_path / "docs").mkdir()
    shutil.copy(ROOT / REFERENCE, tmp_path / REFERENCE)
    (tmp_path / "wfbridge").mkdir()
    (tmp_path / "wfbridge" / "x.py").write_text(f'"""See {cite}."""\n', encoding="utf-8")
    return tmp_path


@pytest.mark.parametrize("cite", [
    "docs/reference.md 5.12", "docs/reference.md section 8", "docs/reference.md 5.10-5.12",
    "docs/reference.md 4.1/4.9", "docs/reference.md sections 4 and 9",
    "docs/reference.md 5.4 [wfbridge]",
])
def test_a_bad_citation_is_reported(tmp_path, cite):
    bad = bad_citations(_tree(tmp_path, cite))
    assert len(bad) == 1 and "x.py:1" in bad[0], bad


@pytest.mark.parametrize("cite", [
    "docs/reference.md 5.9", "docs/reference.md section 6", "docs/reference.md 5.3-5.7",
    "docs/reference.md 4.1/4.5", "docs/reference.md sections 4 and 5",
    "docs/reference.md 2 [wfbridge]", "docs/reference.md 7: the spec writes only 3.0",
])
def test_a_good_citation_passes(tmp_path, cite):
    assert bad_citations(_tree(tmp_path, cite)) == []


def test_a_missing_reference_is_reported(tmp_path):
    (tmp_path / "wfbridge").mkdir()
    assert bad_citations(tmp_path) == [f"{REFERENCE} does not exist"]


def test_reference_links_resolve():
    # the page must be readable inside the repository: every relative link points at a file
    text = (ROOT / REFERENCE).read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert links
    missing = [t for t in links if "://" not in t and not (ROOT / "docs" / t).exists()]
    assert missing == []
