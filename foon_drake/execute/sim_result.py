"""What a simulation run measured (foon_drake.execute.simulate fills it): the outcome, each
grasp, the arms' tracking, the loose carried parts, and the samples the plots are drawn from.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from foon_drake.execute.outcome import Outcome


@dataclass
class GraspReport:
    """How one grasp went: was the block still in the gripper half-way through the carry?"""

    step: str
    arm: str
    part: str
    block: str
    t_close: float
    t_check: float
    held: bool
    offset_mm: float  # block centre to where the grasp should hold it
    finger_forces_n: list[float]  # contact force magnitude, each finger pad on the block
    grip_force_n: float  # their mean


@dataclass
class Tracking:
    """Arm tracking error (physics mode) over the whole run."""

    arm: str
    max_joint_error_deg: float
    rms_joint_error_deg: float
    max_tcp_error_mm: float


@dataclass
class CarriedPart:
    """A part riding on a grasped block (a carried component): did the fingers (pads or
    the recessed finger above them) touch it, and how far did it slide on the grasped block
    between closing and opening?  Measured from contact results and poses in physics."""

    step: str
    arm: str
    part: str
    block: str
    on: str  # the grasped block it stands on (directly or on other riders)
    fingers_touch: bool  # any contact force between a finger of this arm and the part
    max_finger_force_n: float
    slip_mm: float  # largest displacement of the part in the grasped block's frame
    fell: bool  # it ended off the grasped block (more than half a block width away)


@dataclass
class SimResult:
    task: str
    mode: str  # "physics" | "kinematic (playback, no physics)"
    simulated_seconds: float
    wall_seconds: float
    outcome: Outcome
    grasps: list[GraspReport]
    tracking: list[Tracking]
    step_checks: list[dict]  # per step: number of parts out of place after it
    carried: list[CarriedPart] = field(default_factory=list)  # physics: loose carried parts
    samples_t: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    samples_q: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 14)))
    samples_v: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 14)))
    planned_tcp_speed: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 2)))
    planned_tcp_acceleration: np.ndarray = field(
        repr=False, default_factory=lambda: np.zeros((0, 2))
    )
    html: str | None = None

    @property
    def goal_reached(self) -> bool:
        return self.outcome.goal_reached

    @property
    def speed(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.simulated_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf

    def to_json(self) -> dict:
        return {
            "task": self.task,
            "mode": self.mode,
            "goal_reached": self.goal_reached,
            "reason": self.outcome.reason,
            "simulated_seconds": round(self.simulated_seconds, 3),
            "wall_seconds": round(self.wall_seconds, 3),
            "speed_sim_s_per_wall_s": round(self.speed, 3),
            "parts": [p.to_json() for p in self.outcome.parts],
            "grasps": [asdict(g) for g in self.grasps],
            "tracking": [asdict(t) for t in self.tracking],
            "step_checks": self.step_checks,
            "carried": [asdict(c) for c in self.carried],
            "html": self.html,
        }
