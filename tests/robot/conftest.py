"""Fixtures of the real-robot tests: TIMED.json files of real paper plans (through the
session's plan store, so planned once per test run with the other tests that need them) and
an EGM robot emulator in its own process (``foon-drake egm-emulator``)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ..cli import cli
from ..conftest import motion_of, task_plan

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session", autouse=True)
def _plans_from_the_store(plan_store):
    """Every plan of the robot tests through the session's plan store."""


@pytest.fixture(scope="session")
def paper_step(tmp_path_factory) -> Path:
    """TIMED.json of step 1 of the optimal stacking plan, planned as
    tests/execute/test_paper_motion.py plans it (the same plan: read from the store)."""
    d = tmp_path_factory.mktemp("robot_step")
    plan = task_plan("stacking")
    plan["plan"]["steps"] = plan["plan"]["steps"][:1]
    plan["goal"] = plan["plan"]["steps"][0]["after"]
    (d / "plan.json").write_text(json.dumps(plan))
    proc = cli(
        *("motion", d / "plan.json", "-o", d / "timed.json", "--workers", "2"),
        *("--schedule", "sequential", "--no-progress"),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return d / "timed.json"


@pytest.fixture(scope="session")
def paper_plans(tmp_path_factory) -> dict[str, Path]:
    """task -> TIMED.json of the two paper plans with the two-arm schedule (as
    tests/execute/test_two_arms.py plans them)."""
    d = tmp_path_factory.mktemp("robot_dual")
    out = {task: motion_of(task, d) for task in ("stacking", "shape")}
    return out


def free_udp_ports(n: int = 2) -> list[int]:
    """``n`` consecutive free UDP ports on loopback."""
    for _ in range(100):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        base = s.getsockname()[1]
        s.close()
        socks = []
        try:
            for k in range(n):
                t = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(t)
                t.bind(("127.0.0.1", base + k))
            return [base + k for k in range(n)]
        except OSError:
            continue
        finally:
            for t in socks:
                t.close()
    raise RuntimeError("no free UDP ports")


class Emulator:
    """``foon-drake egm-emulator`` in its own process, sending to ``port`` (ROB_L) and
    ``port + 1`` (ROB_R); ``result()`` waits for it and reads what it received."""

    def __init__(self, folder: Path, port: int, *args: str, duration: float = 20.0):
        self.record = folder / f"received_{port}.json"
        cmd = [sys.executable, "-m", "foon_drake", "egm-emulator"]
        cmd += ["--sensor", f"127.0.0.1:{port}", "--duration", str(duration)]
        cmd += ["--record", str(self.record), *args]
        self.proc = subprocess.Popen(
            cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        time.sleep(0.05)

    def result(self, timeout: float = 60.0) -> dict:
        _out, err = self.proc.communicate(timeout=timeout)
        assert self.proc.returncode == 0, err
        return json.loads(self.record.read_text())

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
