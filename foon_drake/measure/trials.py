"""Physics trials of one unit's trajectory: W_SR as a measured success rate.

``foon-drake measure --trials N`` executes the chosen trajectory of every executable unit
(its one-step TIMED plan, :func:`foon_drake.measure.units.plan_unit`) N times in the physics
simulation of :mod:`foon_drake.execute.diagram`, each time under conditions drawn from a
randomisation file (``plans/trials.yaml``, :func:`load_randomisation`): the blocks stand off
their nominal poses (the trajectory was planned for the nominal ones), their friction and
mass differ, the arms' joints have a calibration offset and their PD gains differ.  A trial
succeeds when the simulation's own outputs (poses, contact results) say the unit's output
state was reached (:class:`UnitTrials`); W_SR is the Laplace estimate (k + 1) / (N + 2)
with a Wilson 95 % interval (:func:`estimate`).  docs/trials.md has the whole story.

The per-unit work is one picklable job, for a process pool or a Ray worker::

    job = TrialJob(unit, timed_doc, layout, randomisation, trials=20, seed=0, sim=SimConfig)
    outcome = run_unit_trials(job)          # -> TrialOutcome (JSON: to_json / from_json)

:class:`UnitTrials` builds the unit's diagram once and runs any trial index on it; trial
``i`` draws its conditions from ``SeedSequence([seed, digest(unit), i])``, so the outcomes
do not depend on which worker runs which trial, nor in what order.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from foon_drake.errors import FoonError, InputError
from foon_drake.measure.randomisation import Randomisation

TRIALS_FORMAT = 1  # bump when what a stored trial outcome means changes
MAX_TRIALS = 10_000
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile

# What can make a trial fail (TrialResult.cause), first in time wins (docs/trials.md).
CAUSES = (
    "miss",  # the fingers closed without holding the block (not between them, a pad free)
    "dropped",  # held after closing, then lost during the carry
    "slip",  # the grasped block moved in the fingers, or a carried part on it slid / fell
    "knocked",  # a block the unit does not move was moved (a neighbour knocked over)
    "misplaced",  # a moved part is not within tolerance of its place in the output stack
    "goal",  # the grid is not the unit's output state
    "physics",  # the simulation itself failed
)


# --------------------------------------------------------------------------------------------
# Conditions of one trial.


def unit_entropy(unit: str) -> int:
    """A stable 64-bit number of a unit's label (its part of every trial's seed)."""
    return int(hashlib.sha256(unit.encode("utf-8")).hexdigest()[:16], 16)


def trial_rng(seed: int, unit: str, index: int) -> np.random.Generator:
    """Trial ``index`` of ``unit``: its own stream, whoever runs it and in whatever order."""
    return np.random.default_rng(np.random.SeedSequence([seed, unit_entropy(unit), index]))


@dataclass(frozen=True)
class Conditions:
    """What trial ``index`` changes from the nominal world (SI units, factors)."""

    index: int
    block_offsets: dict[str, tuple[float, float, float]]  # block -> (dx, dy, dyaw)
    friction: dict[str, float]  # block -> factor
    mass: dict[str, float]  # block -> factor
    joint_offsets: dict[str, tuple[float, ...]]  # arm -> 7 offsets (rad)
    gains: dict[str, float]  # arm -> factor on kp and kd

    @classmethod
    def draw(
        cls, spec: Randomisation, seed: int, unit: str, index: int, blocks: Sequence[str]
    ) -> Conditions:
        """Trial ``index``'s draw: blocks sorted by name, then the arms r, l (fixed order)."""
        rng = trial_rng(seed, unit, index)
        names = sorted(blocks)
        n = len(names)
        dx, dy = spec.position.draw(rng, n), spec.position.draw(rng, n)
        dyaw = spec.yaw.draw(rng, n)
        fr = 1.0 + spec.friction.draw(rng, n)
        ms = 1.0 + spec.mass.draw(rng, n)
        offsets = {arm: tuple(map(float, spec.joint_offset.draw(rng, 7))) for arm in ("r", "l")}
        gains = {arm: float(1.0 + spec.gain.draw(rng, 1)[0]) for arm in ("r", "l")}
        return cls(
            index,
            {b: (float(dx[i]), float(dy[i]), float(dyaw[i])) for i, b in enumerate(names)},
            {b: float(fr[i]) for i, b in enumerate(names)},
            {b: float(ms[i]) for i, b in enumerate(names)},
            offsets,
            gains,
        )


# --------------------------------------------------------------------------------------------
# Results.


@dataclass(frozen=True)
class TrialResult:
    index: int
    success: bool
    cause: str | None  # one of CAUSES when failed
    detail: str  # one line: what failed, where, by how much ("" on success)
    sim_seconds: float
    wall_seconds: float


@dataclass(frozen=True)
class Estimate:
    """W_SR from k successes in n trials: the Laplace (rule of succession) estimate
    (k + 1) / (n + 2) and the Wilson score 95 % interval of the success probability."""

    successes: int
    trials: int
    value: float
    low: float
    high: float
    estimator: str = "laplace (k + 1) / (n + 2)"
    interval: str = "wilson 95 %"


def estimate(k: int, n: int) -> Estimate:
    """:class:`Estimate` of k successes in n > 0 trials."""
    if not (isinstance(k, int) and isinstance(n, int) and 0 <= k <= n and n > 0):
        raise ValueError(f"need 0 <= k <= n, n > 0 (got k={k}, n={n})")
    p = k / n
    z2 = Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if k == 0:
        low = 0.0
    if k == n:
        high = 1.0
    return Estimate(k, n, (k + 1) / (n + 2), low, high)


@dataclass(frozen=True)
class TrialOutcome:
    """All trials of one unit and the success rate they give."""

    unit: str
    seed: int
    trials: tuple[TrialResult, ...]
    randomisation: str  # its digest

    @property
    def successes(self) -> int:
        return sum(t.success for t in self.trials)

    @property
    def estimate(self) -> Estimate:
        return estimate(self.successes, len(self.trials))

    def causes(self) -> dict[str, int]:
        """Failed trials per cause, in the order of :data:`CAUSES`."""
        out = {c: 0 for c in CAUSES}
        for t in self.trials:
            if not t.success and t.cause:
                out[t.cause] += 1
        return {c: k for c, k in out.items() if k}

    def first_failure(self) -> TrialResult | None:
        return next((t for t in self.trials if not t.success), None)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": TRIALS_FORMAT,
            "unit": self.unit,
            "seed": self.seed,
            "randomisation": self.randomisation,
            "trials": [asdict(t) for t in self.trials],
        }

    @classmethod
    def from_json(cls, doc: Any) -> TrialOutcome | None:
        """The outcome stored by :meth:`to_json`, or None when ``doc`` is not one."""
        try:
            if doc["format"] != TRIALS_FORMAT or not doc["trials"]:
                return None
            trials = tuple(
                TrialResult(
                    int(t["index"]),
                    bool(t["success"]),
                    None if t["cause"] is None else str(t["cause"]),
                    str(t["detail"]),
                    float(t["sim_seconds"]),
                    float(t["wall_seconds"]),
                )
                for t in doc["trials"]
            )
            if any(t.cause not in (None, *CAUSES) for t in trials):
                return None
            return cls(str(doc["unit"]), int(doc["seed"]), trials, str(doc["randomisation"]))
        except (KeyError, TypeError, ValueError):
            return None


# --------------------------------------------------------------------------------------------
# Running trials.


@dataclass(frozen=True)
class TrialJob:
    """One unit's trials, everything a worker needs (picklable; no Drake objects)."""

    unit: str  # the unit's label
    timed_doc: Mapping[str, Any]  # TIMED.json of its one-step plan (with its goal)
    layout: Any  # foon_drake.workcell.layout.Workcell
    randomisation: Randomisation
    trials: int
    seed: int
    sim: Any  # foon_drake.execute.config.SimConfig
    first: int = 0  # trial indices first .. first + trials - 1 (a job may be split)


def run_unit_trials(job: TrialJob) -> TrialOutcome:
    """Run ``job``'s trials on one scene (top level, so a process pool or Ray can call it)."""
    from foon_drake.interrupts import raise_if_interrupted

    runner = UnitTrials(job.unit, job.timed_doc, job.layout, job.randomisation, job.seed, job.sim)
    results = []
    for i in range(job.first, job.first + job.trials):
        raise_if_interrupted()
        results.append(runner.run(i))
    return TrialOutcome(job.unit, job.seed, tuple(results), job.randomisation.digest())


class UnitTrials:
    """The physics scene of one unit's timed plan, built once; :meth:`run` does trial i.

    Per trial a fresh context of the same diagram, nothing rebuilt: block poses and masses
    (plant context), friction (the SceneGraph context's proximity properties) and joint
    offsets (the diagram's desired-state offset) are set in it; the arms' PD gains are set
    as the actuators' defaults just before the context is created (pydrake binds no
    per-context gains).
    """

    def __init__(
        self,
        unit: str,
        timed_doc: Mapping[str, Any],
        layout: Any,
        spec: Randomisation,
        seed: int,
        sim: Any,
    ):
        from foon_drake.execute.diagram import build_sim_diagram
        from foon_drake.execute.outcome import check_stock, places_after
        from foon_drake.execute.simulate import SimRun
        from foon_drake.timed.reader import parse_timed
        from foon_drake.workcell.model import ARMS, arm_joint_names

        timed = parse_timed(dict(timed_doc), f"<{unit}>")
        if not timed.ok:
            raise InputError(f"the timed plan of {unit} is not executable: {timed.failure}")
        check_stock(layout, timed)
        self.places = places_after(layout, timed)  # validates the grasps (InputError)
        self.unit, self.layout, self.timed = unit, layout, timed
        self.spec, self.seed, self.cfg = spec, seed, sim
        self.sd = build_sim_diagram(layout, timed, sim, state_offset=True)
        self.run_state = SimRun(layout, timed, sim, self.sd)
        plant = self.sd.plant
        arm_of = {j: str(arm) for arm in ARMS for j in arm_joint_names(arm)}
        self.nominal_gains = []  # (actuator, arm or "" for a finger, (kp, kd))
        for index in plant.GetJointActuatorIndices(self.sd.models.yumi):
            actuator = plant.get_joint_actuator(index)
            g = actuator.get_controller_gains()
            self.nominal_gains.append(
                (actuator, arm_of.get(actuator.joint().name(), ""), (g.p, g.d))
            )
        self.t_end = float(timed.t[-1]) + sim.settle_time

    # -- one trial ------------------------------------------------------------------------

    def conditions(self, index: int) -> Conditions:
        return Conditions.draw(self.spec, self.seed, self.unit, index, list(self.sd.block_bodies))

    def run(self, index: int) -> TrialResult:
        """Trial ``index``: draw its conditions, simulate, judge from the outputs."""
        from pydrake.systems.analysis import Simulator

        wall0 = time.perf_counter()
        root, start = self.context(self.conditions(index))
        sim = Simulator(self.sd.diagram, root)
        sim.set_target_realtime_rate(0.0)
        sim.Initialize()
        ctx = self.sd.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        self.run_state.ctx = ctx
        try:
            cause, detail = self._simulate(sim, ctx, start)
        except FoonError as exc:
            cause, detail = "physics", str(exc)
        now = sim.get_context().get_time()
        return TrialResult(
            index,
            cause is None,
            cause,
            detail,
            round(now, 4),
            round(time.perf_counter() - wall0, 3),
        )

    def context(self, cond: Conditions):
        """A fresh diagram context with ``cond`` set, and every block's start pose in it."""
        self._set_gains(cond)
        root = self.sd.diagram.CreateDefaultContext()
        return root, self._apply(cond, root)

    def _set_gains(self, cond: Conditions) -> None:
        from pydrake.multibody.tree import PdControllerGains

        # pydrake binds no per-context gains: the actuators' defaults, which a context
        # copies when it is created, are set from the nominal gains before every trial
        for actuator, arm, (kp, kd) in self.nominal_gains:
            k = cond.gains[arm] if arm else 1.0
            actuator.set_controller_gains(PdControllerGains(p=kp * k, d=kd * k))

    def _apply(self, cond: Conditions, root) -> dict:
        """Set ``cond`` in a fresh diagram context; returns every block's start pose."""
        from pydrake.geometry import ProximityProperties, RoleAssign
        from pydrake.math import RigidTransform, RotationMatrix
        from pydrake.multibody.plant import CoulombFriction

        from foon_drake.workcell.model import ARMS, arm_joint_names

        plant, sg = self.sd.plant, self.sd.scene_graph
        pc = plant.GetMyMutableContextFromRoot(root)
        sgc = sg.GetMyMutableContextFromRoot(root)
        start = {}
        for name, body in self.sd.block_bodies.items():
            x = plant.GetFreeBodyPose(pc, body)
            dx, dy, dyaw = cond.block_offsets[name]
            rot = RotationMatrix.MakeZRotation(dyaw) @ x.rotation()
            pose = RigidTransform(rot, x.translation() + np.array([dx, dy, 0.0]))
            plant.SetFreeBodyPose(pc, body, pose)
            start[name] = pose
            body.SetMass(pc, body.default_mass() * cond.mass[name])
        inspector = sg.model_inspector()
        source = plant.get_source_id()
        for name, body in self.sd.block_bodies.items():
            for gid in plant.GetCollisionGeometriesForBody(body):
                props = ProximityProperties(inspector.GetProximityProperties(gid))
                mu = props.GetProperty("material", "coulomb_friction")
                f = cond.friction[name]
                props.UpdateProperty(
                    "material",
                    "coulomb_friction",
                    CoulombFriction(mu.static_friction() * f, mu.dynamic_friction() * f),
                )
                sg.AssignRole(sgc, source, gid, props, RoleAssign.kReplace)
        if self.sd.state_offset is not None:
            n = len(self.sd.actuated)
            offset = np.zeros(2 * n)
            for arm in ARMS:
                for j, joint in enumerate(arm_joint_names(arm)):
                    offset[self.sd.actuated.index(joint)] = cond.joint_offsets[str(arm)][j]
            src_ctx = self.sd.state_offset.GetMyMutableContextFromRoot(root)
            self.sd.state_offset.get_mutable_source_value(src_ctx).set_value(offset)
        return start

    def _simulate(self, sim, ctx, start: dict) -> tuple[str | None, str]:
        """Advance to the end, watching the grasps and the carried parts; then judge."""
        from foon_drake.execute.outcome import carried_blocks
        from foon_drake.execute.simulate import MONITOR_PERIOD, advance

        run, cfg, timed = self.run_state, self.cfg, self.timed
        carried = carried_blocks(self.layout, timed)
        watch = []  # grasp, grasped block, riders, t of the grip check
        for g in timed.grasps:
            blocks = carried[g]
            t_check = min(g.t_grip + 2 * cfg.squeeze_ramp, 0.5 * (g.t_grip + g.t_open))
            watch.append((g, blocks[0], blocks[1:], t_check))
        ref_in_tcp: dict[int, np.ndarray] = {}
        ref_rider: dict[tuple[int, str], np.ndarray] = {}
        failure: tuple[str, str] | None = None
        t = 0.0
        while t < self.t_end - 1e-9:
            t = min(t + MONITOR_PERIOD, self.t_end)
            advance(sim, t)
            if failure is not None:
                return failure  # the first failure decides the trial: no need to run on
            for i, (g, block, riders, t_check) in enumerate(watch):
                if not t_check <= t <= g.t_open - cfg.squeeze_ramp:
                    continue
                label = timed.steps[g.step].label()
                offset = run.grasp_offset(ctx, g, block)
                rel = self._in_tcp(ctx, g.arm, block)
                if i not in ref_in_tcp:  # the grip check: closed on the block?
                    forces = run.finger_forces(ctx, g.arm, block)
                    if offset > cfg.held_tolerance or min(forces) <= 0.0:
                        failure = (
                            "miss",
                            f"{label}: {g.part} ({block}) not gripped by {g.arm.word} arm: "
                            f"{offset * 1000:.1f} mm from the grasp, pad forces "
                            f"{forces[0]:.1f} / {forces[1]:.1f} N at t={t:.2f} s",
                        )
                        break
                    ref_in_tcp[i] = rel
                    for r in riders:
                        ref_rider[(i, r)] = run.relative_position(ctx, r, block)
                    continue
                if offset > cfg.held_tolerance:
                    failure = (
                        "dropped",
                        f"{label}: {g.part} ({block}) lost by the {g.arm.word} arm: "
                        f"{offset * 1000:.1f} mm from the grasp at t={t:.2f} s",
                    )
                    break
                moved = float(np.linalg.norm(rel - ref_in_tcp[i]))
                if moved > cfg.position_tolerance:
                    failure = (
                        "slip",
                        f"{label}: {g.part} ({block}) slid {moved * 1000:.1f} mm in the "
                        f"{g.arm.word} gripper at t={t:.2f} s",
                    )
                    break
                for r in riders:
                    d = run.relative_position(ctx, r, block) - ref_rider[(i, r)]
                    if float(np.linalg.norm(d)) > cfg.position_tolerance:
                        failure = (
                            "slip",
                            f"{label}: the carried {self._part(r)} ({r}) slid "
                            f"{np.linalg.norm(d) * 1000:.1f} mm on {g.part} ({block}) at "
                            f"t={t:.2f} s",
                        )
                        break
                if failure is not None:
                    break
        if failure is not None:
            return failure
        return self._final(ctx, start) or (None, "")

    def _part(self, block: str) -> str:
        return self.places[block].part

    def _in_tcp(self, ctx, arm, block: str) -> np.ndarray:
        run = self.run_state
        x_wt = run.tcp[arm].CalcPoseInWorld(ctx)
        x_wb = run.plant.EvalBodyPoseInWorld(ctx, self.sd.block_bodies[block])
        return (x_wt.inverse() @ x_wb).translation()

    def _final(self, ctx, start: dict) -> tuple[str, str] | None:
        """After the settle time: every block the unit does not move where it started (as
        placed, off-nominal), every moved part at its nominal place in the output stack,
        the grid the unit's output state."""
        from foon_drake.execute.outcome import (
            check_poses,
            describe,
            goal_mismatch,
            observed_grid,
        )

        cfg = self.cfg
        places = {
            name: p if p.moved else replace(p, pose=start[name]) for name, p in self.places.items()
        }
        poses = self.run_state.block_poses(ctx)
        parts = check_poses(
            self.layout,
            self.timed,
            poses,
            places,
            position_tolerance=cfg.position_tolerance,
            angle_tolerance=cfg.angle_tolerance,
            stock_tolerance=cfg.stock_tolerance,
            stock_angle_tolerance=cfg.stock_angle_tolerance,
        )
        knocked = [p for p in parts if not p.ok and not p.goal_part]
        if knocked:
            return "knocked", _describe_all(knocked, describe)
        wrong = [p for p in parts if not p.ok]
        if wrong:
            return "misplaced", _describe_all(wrong, describe)
        if self.timed.goal is not None:
            grid = observed_grid(self.layout, poses, {n: p.part for n, p in places.items()})
            why = goal_mismatch(self.timed.goal.as_dict(), grid)
            if why:
                return "goal", why
        return None


def _describe_all(bad: list, describe) -> str:
    more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
    return describe(bad[0]) + more
