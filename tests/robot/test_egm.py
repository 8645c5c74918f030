"""EGM streaming into the robot emulator on loopback (issue 27): every target the emulator
received equals the simulator's reference of TIMED.json at its cycle's plan time (1e-6 rad),
the robot's 4 ms cycle with its jitter, and the refusals and stops: the robot far from the
start, a target beyond a joint limit, a port in use, lost feedback, Ctrl-C - nothing sent
after a stop. The emulator runs in its own process (``foon-drake egm-emulator``)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from foon_drake.robot.egm import plan_times
from foon_drake.robot.export import executable
from foon_drake.robot.tracks import DEGREE, urdf_order
from foon_drake.workcell.model import ARMS

from ..cli import cli
from .conftest import REPO, Emulator, free_udp_ports

pytestmark = pytest.mark.drake
CYCLE = 0.004


def received_equal_the_plan(timed_path, record: dict, speed: float = 1.0) -> dict:
    """Compare every received target with the reference at its cycle; returns per arm the
    fraction of the run's cycles answered, the robot cycle's mean and jitter and the largest
    difference of a target from the reference (rad)."""
    _, tracks = executable(timed_path)
    out = {}
    for arm in ARMS:
        rec = record[arm.word]
        seq = np.array(rec["seqno"])
        q = urdf_order(np.array(rec["q_deg"])) * DEGREE
        times = plan_times(tracks[arm].duration, CYCLE, speed)
        assert len(seq) > 0 and np.all(np.diff(seq) > 0)
        want = tracks[arm].at(times[np.minimum(seq - 1, len(times) - 1)])
        error = float(np.abs(q - want).max())
        assert error < 1e-6, arm
        # the plan's last target was sent (its value checked above): at its cycle, or later
        # when a loaded machine left a robot cycle unanswered (the robot holds meanwhile)
        assert seq[-1] >= len(times) and np.allclose(q[-1], tracks[arm].at([times[-1]])[0])
        sent = np.diff(rec["sent_t"])
        out[arm] = (len(seq) / len(times), float(sent.mean()), float(sent.std()), error)
    return out


def stream(timed_path, port, *extra):
    return cli("stream", timed_path, "--egm", f"127.0.0.1:{port}", *extra)


def streamed(timed_path, folder, *emulator_args: str, speed: float = 1.0) -> dict:
    """Stream a plan into the emulator (started at its first sample, ending when idle);
    every received target checked (:func:`received_equal_the_plan`), the robot's cycle kept:
    a late answer skips a target, never shifts the plan's clock. CI runs another worker
    beside this one, so only half the cycles must be answered here (docs/benchmarks.md gives
    the figures of an idle machine)."""
    port, _ = free_udp_ports(2)
    emu = Emulator(folder, port, "--start", str(timed_path), "--stop-when-idle", "0.3",
                   *emulator_args)  # fmt: skip
    try:
        r = stream(timed_path, port, "--speed", str(speed))
        assert r.returncode == 0, r.stderr
        assert "jitter" in r.stdout
        stats = received_equal_the_plan(timed_path, emu.result(), speed)
    finally:
        emu.stop()
    for answered, mean, jitter, _ in stats.values():
        assert answered > 0.5, answered
        assert mean == pytest.approx(CYCLE, rel=0.05)
        print(f"answered {answered:.3f}, cycle {1000 * mean:.3f} ms, jitter {1000 * jitter:.3f} ms")
    return stats


def test_one_paper_step_streamed_into_the_emulator(paper_step, tmp_path):
    streamed(paper_step, tmp_path)


def test_half_speed_follows_the_same_path(paper_step, tmp_path):
    streamed(paper_step, tmp_path, speed=0.5)


def test_a_robot_stating_axis_7_among_its_joints_gets_its_targets_so(paper_step, tmp_path):
    streamed(paper_step, tmp_path, "--seven-joints")


def test_a_robot_away_from_the_start_is_refused(paper_step, tmp_path):
    port, _ = free_udp_ports(2)
    emu = Emulator(tmp_path, port, "--start", str(paper_step), "--offset", "3", "--duration", "3")
    try:
        r = stream(paper_step, port)
        record = emu.result()
    finally:
        emu.stop()
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "axis 1 is 3.00 deg from the plan's first sample" in r.stderr
    assert all(not record[a.word]["seqno"] for a in ARMS)  # nothing was sent


def test_targets_beyond_the_limits_are_refused_before_anything_is_sent(paper_step):
    r = cli("stream", paper_step, "--joint-margin", "29", "--egm", "127.0.0.1:1")
    assert (
        r.returncode == 2 and "beyond a joint limit" in r.stderr and "nothing was sent" in r.stderr
    )
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_port_in_use_and_bad_endpoints(paper_step):
    port, _ = free_udp_ports(2)
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", port + 1))
    try:
        r = stream(paper_step, port)
    finally:
        busy.close()
    assert r.returncode == 2 and f"UDP port {port + 1} on 127.0.0.1 is in use" in r.stderr
    for bad in ("6511", "host:x", "127.0.0.1:70000", "192.0.2.1:6511"):
        r = cli("stream", paper_step, "--egm", bad)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (bad, r.stderr)
        errors = [line for line in r.stderr.splitlines() if "error:" in line]
        assert len(errors) == 1, r.stderr


def test_lost_feedback_stops_and_nothing_more_is_sent(paper_step, tmp_path):
    port, _ = free_udp_ports(2)
    emu = Emulator(
        tmp_path, port, "--start", str(paper_step), "--silent-after", "0.5", "--duration", "2"
    )
    try:
        r = stream(paper_step, port)
        record = emu.result()
    finally:
        emu.stop()
    assert r.returncode == 1 and "lost EGM feedback" in r.stderr, r.stderr
    for arm in ARMS:
        rec = record[arm.word]
        silent_from = rec["sent_t"][-1]  # the emulator's last feedback
        assert rec["t"], "targets were sent before the robot went silent"
        assert max(rec["t"]) < silent_from + 0.05  # only answers to its last messages


def test_dry_run_prints_every_target_and_opens_no_socket(paper_step):
    r = cli("stream", paper_step, "--dry-run", "--egm", "127.0.0.1:1")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    _, tracks = executable(paper_step)
    n = len(plan_times(tracks[ARMS[0]].duration, CYCLE, 1.0))
    assert lines[0].startswith("cycle,unit") and len(lines) == 1 + 2 * n
    assert "nothing sent" in r.stderr


@pytest.mark.slow
def test_ctrl_c_slows_to_rest_then_sends_nothing(paper_step, tmp_path):
    """The real signal to the real command: exit 130, the plan's clock slowed to rest (each
    target's step along the plan shrinks to 0), nothing after."""
    port, _ = free_udp_ports(2)
    emu = Emulator(tmp_path, port, "--start", str(paper_step), "--stop-when-idle", "0.5")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "foon_drake",
            "stream",
            str(paper_step),
            "--egm",
            f"127.0.0.1:{port}",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        while "streaming" not in (line := proc.stderr.readline()):
            assert line, "stream ended early"
        time.sleep(0.8)  # into the plan (2.7 s), however long the emulator took to start
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        record = emu.result()
    finally:
        emu.stop()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    _, tracks = executable(paper_step)
    for arm in ARMS:
        q = urdf_order(np.array(record[arm.word]["q_deg"])) * DEGREE
        assert len(q) < len(plan_times(tracks[arm].duration, CYCLE, 1.0))  # stopped early
        step = np.abs(np.diff(q, axis=0)).max(axis=1)  # plan progress per target
        assert step[-1] == 0.0  # the last target: at rest (the clock's rate reached 0)
        # the stop ramp (plans/robot.yaml: 0.3 s) follows the plan's path: every target of
        # it is the reference at some plan time (a 1 ms grid: within its speed times 0.5 ms)
        grid = np.arange(0.0, tracks[arm].duration, 1e-3)
        path = tracks[arm].at(grid)
        speed = np.abs(np.diff(path, axis=0)).max() / 1e-3
        for target in q[-int(0.3 / CYCLE) :]:
            assert np.abs(path - target).max(axis=1).min() < speed * 5e-4 + 1e-6
    json.dumps(record)


@pytest.mark.slow
@pytest.mark.parametrize("task", ["stacking", "shape"])
def test_the_paper_plans_streamed_into_the_emulator(paper_plans, task, tmp_path):
    streamed(paper_plans[task], tmp_path, "--noise", "0.01")


def test_egm_messages_in_both_layouts_of_axis_7():
    """ABB's egm.proto messages as built and read here: axes 1-6 in ``joints`` with axis 7
    as the first external joint, or all seven in ``joints``."""
    from foon_drake.robot.egm import (
        axis7_in_joints,
        egm_pb2,
        feedback_joints,
        robot_message,
        sensor_message,
        target_joints,
    )

    q = np.array([1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0])
    for seven in (False, True):
        data = robot_message(3, 12, q, seven).SerializeToString()
        assert axis7_in_joints(data) is seven
        np.testing.assert_array_equal(feedback_joints(data), q)
        msg = sensor_message(4, 16, q, 2 * q, seven)
        parsed = egm_pb2().EgmSensor()
        parsed.ParseFromString(msg.SerializeToString())
        assert len(parsed.planned.joints.joints) == (7 if seven else 6)
        assert len(parsed.planned.externalJoints.joints) == (0 if seven else 1)
        seq, back = target_joints(msg.SerializeToString())
        assert seq == 4
        np.testing.assert_array_equal(back, q)
    assert feedback_joints(b"not a message") is None
