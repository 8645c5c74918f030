"""The task level imports no pydrake: it is fast to test and usable alone."""

from __future__ import annotations

import subprocess
import sys

from .conftest import PLANS

CHECK = """
import sys
import foon_drake.foon
from foon_drake.foon import commands, draw, experiment, graphml, io, retrieval, textformat
from foon_drake.cli import build_parser, main
build_parser()
code = main(["plan", sys.argv[1], "--demos", *sys.argv[2:], "--json"])
assert code == 0, code
leaked = sorted(m for m in sys.modules if m.split(".")[0] in ("pydrake", "toppra"))
assert not leaked, leaked
"""


def test_task_level_and_cli_plan_import_no_drake():
    demos = [str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))]
    proc = subprocess.run(
        [sys.executable, "-c", CHECK, str(PLANS / "tasks" / "stacking.yaml"), *demos],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
