"""PNG plots of a run (matplotlib, Agg): joints and TCPs against their limits, a timeline.

Per arm one figure: the planned joint positions and velocities (solid) with the simulated
ones (dashed, physics mode) and each joint's limits (dotted), the step boundaries marked.
The timeline shows which arm does what in every step, and when each gripper is closed.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from foon_drake.atomic import write_bytes_atomic
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.workcell.model import ARMS, Arm, TcpLimits, arm_joint_names, arm_limits

ARM_COLOUR = {"r": "tab:red", "l": "tab:blue"}


def _save(fig, path: Path, dpi: int) -> None:
    """Render ``fig`` as PNG and write it atomically (never a half-written plot)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def planned_velocities(timed: TimedPlanFile, arm: str) -> np.ndarray:
    """(N, 7) velocities of the planned trajectory (central differences)."""
    return np.gradient(timed.arm_q(arm), timed.t, axis=0)


def _step_lines(ax, timed: TimedPlanFile) -> None:
    for s in timed.steps:
        ax.axvline(s.start_time, color="0.6", lw=0.6, ls="--")
    if timed.steps:
        ax.axvline(timed.steps[-1].end_time, color="0.6", lw=0.6, ls="--")


def plot_joints(
    timed: TimedPlanFile,
    arm: str,
    path: str | Path,
    sim_t: np.ndarray | None = None,
    sim_q: np.ndarray | None = None,
    sim_v: np.ndarray | None = None,
) -> Path:
    """Joint positions and velocities of ``arm`` against their limits (one PNG)."""
    path = Path(path)
    lim = arm_limits(arm)
    q, v = timed.arm_q(arm), planned_velocities(timed, arm)
    names = arm_joint_names(arm)
    off = 0 if arm == "r" else 7
    fig, axes = plt.subplots(7, 2, figsize=(12, 13), sharex=True)
    for j in range(7):
        for col, (data, lo, hi, unit) in enumerate(
            [
                (q[:, j], lim["q_lower"][j], lim["q_upper"][j], "rad"),
                (v[:, j], -lim["v_upper"][j], lim["v_upper"][j], "rad/s"),
            ]
        ):
            ax = axes[j, col]
            ax.plot(timed.t, data, color=ARM_COLOUR[arm], lw=1.0, label="planned")
            sim = sim_q if col == 0 else sim_v
            if sim_t is not None and sim is not None and len(sim_t):
                ax.plot(sim_t, sim[:, off + j], color="k", lw=0.7, ls="--", label="simulated")
            ax.axhline(lo, color="k", lw=0.8, ls=":")
            ax.axhline(hi, color="k", lw=0.8, ls=":")
            _step_lines(ax, timed)
            ax.set_ylabel(f"{names[j].removeprefix('yumi_')}\n[{unit}]", fontsize=7)
            ax.tick_params(labelsize=7)
    axes[0, 0].set_title(f"{Arm(arm).word} arm: positions (limits dotted)")
    axes[0, 1].set_title(f"{Arm(arm).word} arm: velocities (limits dotted)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time [s] (dashed: step boundaries)")
    fig.suptitle(f"{timed.task}: {Arm(arm).word} arm joints over the plan")
    fig.tight_layout()
    _save(fig, path, dpi=80)
    return path


def plot_tcp(
    timed: TimedPlanFile,
    path: str | Path,
    speed: np.ndarray,
    acceleration: np.ndarray,
    limits: TcpLimits,
) -> Path:
    """Each TCP's planned speed and acceleration against ABB's limits (one PNG)."""
    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(12, 5), sharex=True)
    for k, arm in enumerate(ARMS):
        axes[0].plot(timed.t, speed[:, k], color=ARM_COLOUR[arm], lw=1.0, label=f"{arm.word}")
        axes[1].plot(timed.t, acceleration[:, k], color=ARM_COLOUR[arm], lw=1.0)
    for ax, limit, unit in (
        (axes[0], limits.max_speed, "TCP speed [m/s]"),
        (axes[1], limits.max_acceleration, "TCP acceleration [m/s^2]"),
    ):
        ax.axhline(limit, color="k", lw=0.8, ls=":")
        _step_lines(ax, timed)
        ax.set_ylabel(unit, fontsize=8)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[0].set_title(f"{timed.task}: planned TCP speed and acceleration (ABB's limits dotted)")
    axes[1].set_xlabel("time [s] (dashed: step boundaries)")
    fig.tight_layout()
    _save(fig, path, dpi=80)
    return path


def plot_timeline(timed: TimedPlanFile, path: str | Path) -> Path:
    """Which arm does what, step by step, and when each gripper is closed."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(12, 2.8))
    rows = {"r": 1.0, "l": 0.0}
    for s in timed.steps:
        arms = list(s.arms) or [g.arm for g in s.grasps]
        for a in arms:
            ax.barh(
                rows[a],
                s.duration,
                left=s.start_time,
                height=0.6,
                color=ARM_COLOUR[a],
                alpha=0.35,
                edgecolor="k",
            )
            ax.text(
                s.start_time + s.duration / 2,
                rows[a] + 0.05,
                f"{s.index + 1}: {s.action} {s.part}\n{s.source}->{s.target}",
                ha="center",
                va="center",
                fontsize=7,
            )
        for g in s.grasps:
            ax.barh(rows[g.arm] - 0.25, g.t_open - g.t_close, left=g.t_close, height=0.1, color="k")
    busy = {g.arm for g in timed.grasps} | {a for s in timed.steps for a in s.arms}
    for a in ARMS:
        if a not in busy:
            ax.text(
                float(timed.t[-1]) / 2,
                rows[a],
                "idle (at home)",
                ha="center",
                va="center",
                fontsize=8,
                color="0.4",
            )
    ax.set_yticks([rows["l"], rows["r"]], ["left arm", "right arm"])
    ax.set_xlabel("time [s]   (black bar: gripper closed on a block)")
    ax.set_xlim(float(timed.t[0]), float(timed.t[-1]))
    ax.set_title(f"{timed.task}: arm timeline, total {timed.total_duration:.2f} s")
    fig.tight_layout()
    _save(fig, path, dpi=90)
    return path
