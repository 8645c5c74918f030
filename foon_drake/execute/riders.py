"""Loose parts riding on a grasped block (a carried component): how far each slid on it,
whether a finger touched it, whether it fell - measured from poses and contact results of
the physics run (docs/execution.md, "Physics where it matters").
"""

from __future__ import annotations

import numpy as np

from foon_drake.execute.outcome import carried_blocks, places_after
from foon_drake.execute.sim_result import CarriedPart


class RiderMonitor:
    """Watches the parts riding on grasped blocks during their carries (physics only).

    ``run`` is the :class:`foon_drake.execute.simulate.SimRun` being simulated (its layout,
    plan, relative block positions and finger forces)."""

    def __init__(self, run):
        self.run = run
        self.watch = []  # (grasp, grasped block, rider block)
        for g, blocks in carried_blocks(run.layout, run.timed).items():
            self.watch += [(g, blocks[0], rider) for rider in blocks[1:]]
        self.ref: dict[int, np.ndarray] = {}
        self.slip = [0.0] * len(self.watch)
        self.force = [0.0] * len(self.watch)
        self.last = [np.zeros(3)] * len(self.watch)

    def update(self, t: float, ctx) -> None:
        for i, (g, base, rider) in enumerate(self.watch):
            if not g.t_grip <= t <= g.t_open:
                continue
            rel = self.run.relative_position(ctx, rider, base)
            ref = self.ref.setdefault(i, rel)
            self.slip[i] = max(self.slip[i], float(np.linalg.norm(rel - ref)))
            self.last[i] = rel - ref
            self.force[i] = max(self.force[i], sum(self.run.finger_forces(ctx, g.arm, rider)))

    def results(self) -> list[CarriedPart]:
        out = []
        places = places_after(self.run.layout, self.run.timed)
        part_of = {name: place.part for name, place in places.items()}
        for i, (g, base, rider) in enumerate(self.watch):
            step = self.run.timed.steps[g.step]
            width = self.run.layout.part_type(g.part).size[0]
            out.append(
                CarriedPart(
                    step.label(),
                    g.arm,
                    part_of[rider],
                    rider,
                    base,
                    self.force[i] > 0.0,
                    round(self.force[i], 3),
                    round(self.slip[i] * 1000, 3),
                    bool(np.linalg.norm(self.last[i][:2]) > width / 2),
                )
            )
        return out
