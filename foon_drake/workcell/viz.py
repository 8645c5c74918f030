"""A standalone Meshcat HTML page of the workcell (robot at home, blocks in stock)."""

from __future__ import annotations

from pathlib import Path

from foon_drake.atomic import write_text_atomic
from foon_drake.workcell.layout import Workcell


def workcell_html(layout: Workcell) -> str:
    """The workcell drawn by Meshcat (bound to loopback) as one self-contained HTML page."""
    from pydrake.geometry import Meshcat, MeshcatParams

    from foon_drake.workcell.scene import build_scene

    meshcat = Meshcat(MeshcatParams(host="localhost"))
    scene = build_scene(layout, time_step=0.0, meshcat=meshcat)
    context = scene.diagram.CreateDefaultContext()
    scene.diagram.ForcedPublish(context)
    top = layout.bench_top
    meshcat.SetCameraPose(
        camera_in_world=[1.25, -0.75, top + 0.65], target_in_world=[0.25, 0, top + 0.1]
    )
    return meshcat.StaticHtml()


def write_workcell_html(layout: Workcell, path: str | Path) -> Path:
    """Write :func:`workcell_html` to ``path`` atomically; returns the path."""
    path = Path(path)
    write_text_atomic(path, workcell_html(layout))
    return path
