"""TIMED.json's samples (timed/writer.py ``sample_plan``), Drake-free: a plan that ends within
the file's time step (1e-4 s) after a sample time gets one last sample at its end, not two
that the file's rounding would make equal (the reader refuses times that do not increase:
a plan of 2.670004 s once wrote 2.67 twice)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from foon_drake.timed.reader import check_trajectory
from foon_drake.timed.writer import TIME_STEP, sample_plan
from foon_drake.workcell.layout import load_layout
from foon_drake.workcell.model import ARMS, Arm, arm_joint_names


class _Segment:
    """A segment that turns one joint of the right arm by 0.2 rad, linearly in time."""

    moves_fingers = False
    finger_to = 0.0

    def __init__(self, duration: float, q0: np.ndarray):
        self.arm, self.duration, self.q0 = Arm.RIGHT, duration, q0
        self.q_end = q0.copy()
        self.q_end[0] += 0.2

    def positions(self, t: np.ndarray) -> np.ndarray:
        return self.q0 + np.outer(np.asarray(t) / self.duration, self.q_end - self.q0)


def _plan(duration: float):
    layout = load_layout()
    home = np.concatenate([np.array(layout.robot.home[a]) for a in ARMS])
    chosen = SimpleNamespace(segments=[_Segment(duration, home)])
    step = SimpleNamespace(ok=True, start_time=0.0, chosen=chosen)
    names = [n for a in ARMS for n in arm_joint_names(a)]
    return SimpleNamespace(steps=[step], q_home=home, layout=layout, position_names=names)


@pytest.mark.parametrize("extra", [0.0, 1e-8, 2e-6, 4e-5, 5e-5, 6e-5, 9.9e-5, 1e-4, 1.5e-4, 5e-3])
def test_the_last_sample_is_the_end_and_times_stay_distinct_in_the_file(extra):
    duration = 2.67 + extra
    names, t, q = sample_plan(_plan(duration), 100.0)
    assert t[-1] == pytest.approx(duration, abs=1e-12)
    written = [round(float(x), 4) for x in t]  # as the writer states them
    assert np.all(np.diff(written) > 0)
    assert np.all(np.diff(t) >= TIME_STEP - 1e-12)
    traj = {"joint_names": names, "t": written, "q": [[round(float(v), 7) for v in r] for r in q]}
    check_trajectory(traj, "<test>")  # the reader's checks hold
