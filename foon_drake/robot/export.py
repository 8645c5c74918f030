"""``foon-drake export``: a TIMED.json as RAPID modules and/or a ROS 2 bag (docs/robot.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.robot.config import RobotConfig
from foon_drake.robot.tracks import ArmTrack, arm_tracks
from foon_drake.timed.reader import TimedPlanFile, load_timed
from foon_drake.workcell.model import Arm


def executable(path: str | Path) -> tuple[TimedPlanFile, dict[Arm, ArmTrack]]:
    """A validated TIMED.json that reached its goal, and its arms; an InputError otherwise."""
    timed = load_timed(path)
    if not timed.ok:
        raise InputError(
            f"the plan did not reach its goal ({timed.failure or 'not ok'}): nothing to run",
            str(path),
            "ok",
        )
    return timed, arm_tracks(timed)


@dataclass(frozen=True)
class RapidExport:
    files: list[Path]
    moves: dict[Arm, int]
    syncs: int
    planned: float  # s, the plan's makespan


def export_rapid(
    timed: TimedPlanFile, tracks: dict[Arm, ArmTrack], layout, folder: Path, config: RobotConfig
) -> RapidExport:
    """Write ``FoonPlan_L.mod`` and ``FoonPlan_R.mod`` into ``folder`` (a staging folder)."""
    from foon_drake.robot.cells import hand_overs, served_cells, tcp_positions
    from foon_drake.robot.rapid import MODULE_NAME, module_text, programs

    tcp = tcp_positions(tracks, layout)
    handed = hand_overs(tracks, tcp, layout, served_cells(timed))
    progs = programs(tracks, handed, config.rapid)
    files = []
    for arm, prog in progs.items():
        path = folder / f"{MODULE_NAME[arm]}.mod"
        path.write_text(module_text(prog, len(handed), config.rapid, timed.source, timed.task))
        files.append(path)
    return RapidExport(
        files,
        {arm: len(p.moves) for arm, p in progs.items()},
        len(handed),
        float(timed.t[-1] - timed.t[0]),
    )
