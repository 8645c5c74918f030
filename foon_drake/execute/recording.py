"""Write a run's outputs: the standalone Meshcat HTML, the plots and the result JSON."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from pydrake.geometry import Meshcat

from foon_drake.atomic import write_text_atomic
from foon_drake.execute.plots import plot_joints, plot_tcp, plot_timeline
from foon_drake.execute.sim_result import SimResult
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.workcell.model import tcp_limits


@dataclass
class RunFiles:
    """Paths written for one task."""

    html: Path | None
    result_json: Path
    pngs: list[Path]

    def moved_to(self, folder: Path) -> RunFiles:
        """The same files after they were moved into ``folder`` (a staged output)."""
        return RunFiles(
            folder / self.html.name if self.html else None,
            folder / self.result_json.name,
            [folder / p.name for p in self.pngs],
        )

    def to_json(self, base: Path | None = None) -> dict:
        def rel(p: Path | None) -> str | None:
            if p is None:
                return None
            return str(p.relative_to(base)) if base is not None else str(p)

        return {
            "html": rel(self.html),
            "result": rel(self.result_json),
            "png": [rel(p) for p in self.pngs],
        }


def write_html(meshcat: Meshcat, path: str | Path) -> Path:
    """The recorded animation as one self-contained HTML page (no server needed)."""
    path = Path(path)
    write_text_atomic(path, meshcat.StaticHtml())
    return path


def write_run(
    out_dir: str | Path,
    timed: TimedPlanFile,
    result: SimResult,
    meshcat: Meshcat | None,
    stem: str | None = None,
) -> RunFiles:
    """Write ``<stem>.html``, ``<stem>_joints_{r,l}.png``, ``<stem>_timeline.png`` and
    ``<stem>_result.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = stem or timed.task
    html = write_html(meshcat, out / f"{stem}.html") if meshcat is not None else None
    result.html = html.name if html else None
    pngs = [
        plot_joints(
            timed,
            arm,
            out / f"{stem}_joints_{arm}.png",
            result.samples_t,
            result.samples_q,
            result.samples_v,
        )
        for arm in ("r", "l")
    ]
    if len(result.planned_tcp_speed):
        pngs.append(
            plot_tcp(
                timed,
                out / f"{stem}_tcp.png",
                result.planned_tcp_speed,
                result.planned_tcp_acceleration,
                tcp_limits(),
            )
        )
    pngs.append(plot_timeline(timed, out / f"{stem}_timeline.png"))
    data = result.to_json()
    data["png"] = [p.name for p in pngs]
    result_json = out / f"{stem}_result.json"
    write_text_atomic(result_json, json.dumps(data, indent=1) + "\n")
    return RunFiles(html, result_json, pngs)
