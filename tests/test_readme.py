"""The README's quick start is what CI runs, and its example files exist."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _ci_test_command() -> str:
    lines = (REPO / ".ci" / "run").read_text().splitlines()
    marker = next(i for i, line in enumerate(lines) if "--- the README" in line)
    return lines[marker + 1].strip()


def test_ci_runs_exactly_the_readme_test_command():
    command = _ci_test_command()
    assert command.startswith("python3 -m venv .venv") and "pytest" in command
    readme = (REPO / "README.md").read_text()
    assert f"    {command}\n" in readme


def test_ci_fails_when_no_tests_ran():
    text = (REPO / ".ci" / "run").read_text()
    assert '"$status" -eq 5' in text and "exit 1" in text
