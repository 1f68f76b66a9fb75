"""Docs stay in step with the code."""

from pathlib import Path

from wfbridge.diagnostics import code_table_markdown

ROOT = Path(__file__).resolve().parents[2]


def test_code_table_in_format_md_is_current():
    text = (ROOT / "docs" / "format.md").read_text()
    assert code_table_markdown() in text, "regenerate with: python -m wfbridge.diagnostics"


def test_readme_links_exist():
    import re

    readme = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#]+)\)", readme):
        if "://" not in target:
            assert (ROOT / target).exists(), target


def test_readme_commands_are_what_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text().splitlines()
    for line in ci.splitlines():
        if line.startswith(("INSTALL=", "TEST=")):
            cmd = line.split("=", 1)[1].strip("'")
            assert cmd in readme, cmd
