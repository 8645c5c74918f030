"""The CLI in-process (issue 22, point 2): ``foon_drake.cli.main`` with its output captured.

A test of a command's exit status, message and outputs does not need a new Python process:
pydrake is imported once per test session instead of once per command, and the planned
results of the session's plan store (tests/plan_store.py) reach the commands that plan.
Real subprocesses stay where the process boundary is what is tested (Ctrl-C, SIGKILL, the
installed entry point, the README commands).
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class CliResult:
    """What ``subprocess.run(..., capture_output=True, text=True)`` would have given."""

    returncode: int
    stdout: str
    stderr: str


def cli(*args: str, cwd: Path = REPO) -> CliResult:
    """``foon-drake ARGS...`` run by :func:`foon_drake.cli.main` in this process, in ``cwd``
    (the repository, as the subprocesses ran), stdout and stderr captured."""
    from foon_drake.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's usage errors and --help
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.chdir(here)
    return CliResult(int(code), out.getvalue(), err.getvalue())
