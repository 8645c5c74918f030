"""Interrupted runs leave nothing new; Ctrl-C never prints a traceback; no Drake chatter.

Ctrl-C is sent to the whole process group, as a terminal does, so worker processes get it
too.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from .conftest import REPO

pytestmark = [pytest.mark.drake, pytest.mark.slow]

PLANS = REPO / "plans"


def start(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "foon_drake", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=env,
        start_new_session=True,  # its own process group: killpg is a terminal's Ctrl-C
    )


class Reader:
    """Collects a pipe in a thread; ``wait_for`` returns once a text has appeared."""

    def __init__(self, pipe):
        self.text = ""
        self._thread = threading.Thread(target=self._run, args=(pipe,), daemon=True)
        self._thread.start()

    def _run(self, pipe) -> None:
        for chunk in iter(lambda: pipe.read(1), ""):
            self.text += chunk

    def wait_for(self, needle: str, proc: subprocess.Popen, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if needle in self.text:
                return True
            if proc.poll() is not None:
                return needle in self.text
            time.sleep(0.05)
        return False

    def finish(self) -> str:
        self._thread.join(timeout=30)
        return self.text


def interrupt(proc: subprocess.Popen, out: Reader, err: Reader) -> tuple[int, str, str]:
    os.killpg(proc.pid, signal.SIGINT)
    code = proc.wait(timeout=120)
    return code, out.finish(), err.finish()


# The interrupted commands plan without the trajectory store (--no-cache): a store warmed by
# other tests would make them finish before Ctrl-C arrives.


def test_interrupted_demo_leaves_no_report_and_no_half_written_file(tmp_path):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "old.txt").write_text("a file from before", encoding="utf-8")
    proc = start("demo", "--kinematic", "--no-progress", "--no-cache", "-o", str(out_dir))
    out, err = Reader(proc.stdout), Reader(proc.stderr)
    try:
        # the first task (stacking) is planned, played back and written; then Ctrl-C
        assert out.wait_for("task stacking:", proc, timeout=300), out.text + err.text
        assert proc.poll() is None, "demo finished before it could be interrupted"
        code, _, stderr = interrupt(proc, out, err)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 130, stderr[-2000:]
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1] == "foon-drake: interrupted"
    # nothing new: no report (claiming success or not), no plan, no recording, no staging
    assert sorted(p.name for p in out_dir.iterdir()) == ["old.txt"]
    assert (out_dir / "old.txt").read_text(encoding="utf-8") == "a file from before"


def test_interrupted_run_into_a_new_folder_leaves_no_folder(tmp_path):
    demos = [str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))]
    out_dir = tmp_path / "new" / "out"
    goal = str(PLANS / "tasks" / "stacking.yaml")
    proc = start("run", goal, "--demos", *demos, "--kinematic", "--no-cache", "-o", str(out_dir))
    out, err = Reader(proc.stdout), Reader(proc.stderr)
    try:
        assert err.wait_for("step 1 ", proc, timeout=300), out.text + err.text
        code, _, stderr = interrupt(proc, out, err)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 130 and "Traceback" not in stderr, stderr[-2000:]
    assert not (tmp_path / "new").exists()


def test_ctrl_c_of_motion_with_two_workers_prints_no_worker_traceback(tmp_path):
    from foon_drake.cli import main

    plan = tmp_path / "plan.json"
    demos = [str(p) for p in sorted((PLANS / "demos").glob("*.yaml"))]
    assert (
        main(["plan", str(PLANS / "tasks" / "shape.yaml"), "--demos", *demos, "-o", str(plan)]) == 0
    )
    timed = tmp_path / "TIMED.json"
    proc = start("motion", str(plan), "-o", str(timed), "--workers", "2", "--no-cache")
    out, err = Reader(proc.stdout), Reader(proc.stderr)
    try:
        # the candidates of step 1 are being evaluated by the two workers
        assert err.wait_for("step 1 ", proc, timeout=300), err.text
        time.sleep(1.0)
        code, _, stderr = interrupt(proc, out, err)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 130, stderr[-2000:]
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-3000:]
    assert not timed.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_simulate_prints_no_drake_log_lines(one_step_sim):
    """A Meshcat instance records the HTML, but without --meshcat nothing announces or
    offers a server, and Drake's INFO lines stay off stderr."""
    proc, out = one_step_sim
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Meshcat" not in proc.stderr and "Meshcat" not in proc.stdout
    assert "INFO" not in proc.stderr and "drake:" not in proc.stderr
    assert not [p for p in Path(out).iterdir() if p.name.startswith(".")]  # staging removed
