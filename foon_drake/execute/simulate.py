"""Run a timed plan: physics simulation (or kinematic playback), checks and recording.

Physics mode advances a Drake ``Simulator`` over the diagram of
:mod:`foon_drake.execute.diagram` in 10 ms chunks and measures, on the way: the joint and TCP
tracking error of both arms, whether each grasped block is still in its gripper half-way
through the carry (and the contact force between the finger pads and the block then), and
every block's pose at the end of every step against the expected state after that step.  The
first mismatch names the part and the step.  Kinematic mode (``kinematic=True``) is a
preview: the robot follows the trajectory exactly and a grasped block is moved with its
gripper; no physics decides anything.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from tqdm import tqdm

from foon_drake.errors import FoonError, NoPlanError
from foon_drake.execute.config import SimConfig
from foon_drake.execute.diagram import SimDiagram, build_sim_diagram
from foon_drake.execute.outcome import (
    Outcome,
    PartResult,
    carried_blocks,
    check_poses,
    check_stock,
    describe,
    goal_mismatch,
    grasped_block,
    observed_grid,
    places_after,
)
from foon_drake.execute.riders import RiderMonitor
from foon_drake.execute.sim_result import CarriedPart, GraspReport, SimResult, Tracking
from foon_drake.interrupts import raise_if_interrupted
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.timed.results import GraspEvent
from foon_drake.workcell.blocks import grasp_depth
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, arm_joint_names, finger_joint_names

MONITOR_PERIOD = 0.01  # s between the runner's checks


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to loopback only (never every interface)."""
    return Meshcat(MeshcatParams(host="localhost"))


class SimRun:
    """Shared state of one run (physics or kinematic): the plant's handles and the
    measurements of the run (also used by the trials of foon_drake/measure/trials.py)."""

    def __init__(self, layout: Workcell, timed: TimedPlanFile, cfg: SimConfig, sd: SimDiagram):
        self.layout, self.timed, self.cfg, self.sd = layout, timed, cfg, sd
        self.plant = sd.plant
        self.yumi = sd.models.yumi
        self.arm_q_idx = {
            arm: np.array(
                [
                    self.plant.GetJointByName(n, self.yumi).position_start()
                    for n in arm_joint_names(arm)
                ]
            )
            for arm in ARMS
        }
        self.arm_v_idx = {
            arm: np.array(
                [
                    self.plant.GetJointByName(n, self.yumi).velocity_start()
                    for n in arm_joint_names(arm)
                ]
            )
            for arm in ARMS
        }
        self.tcp = {arm: self.plant.GetFrameByName(f"gripper_{arm}_tcp") for arm in ARMS}
        self.scratch = self.plant.CreateDefaultContext()
        self.errors: dict[str, list[float]] = {arm: [] for arm in ARMS}
        self.tcp_errors: dict[str, list[float]] = {arm: [] for arm in ARMS}
        self.t_log: list[float] = []
        self.q_log: list[np.ndarray] = []
        self.v_log: list[np.ndarray] = []
        self.ctx = None  # the plant context of the run (set by the runner)
        self.carried: list[CarriedPart] = []  # loose carried parts (physics runner)

    def planned(self, t: float) -> np.ndarray:
        """Planned positions of every trajectory column at ``t`` (linear between samples)."""
        tt = min(max(t, self.timed.t[0]), self.timed.t[-1])
        return np.array([np.interp(tt, self.timed.t, c) for c in self.timed.q.T])

    def planned_tcp(self) -> tuple[np.ndarray, np.ndarray]:
        """Speed and acceleration (N, 2 arms) of each TCP along the planned trajectory, from
        forward kinematics of TIMED.json's samples (central differences)."""
        ctx = self.plant.CreateDefaultContext()
        q0 = self.plant.GetPositions(ctx)
        cols = {arm: self.timed.arm_q(arm) for arm in ARMS}
        p = np.zeros((len(self.timed.t), len(ARMS), 3))
        for i in range(len(self.timed.t)):
            q = q0.copy()
            for arm in ARMS:
                q[self.arm_q_idx[arm]] = cols[arm][i]
            self.plant.SetPositions(ctx, q)
            for k, arm in enumerate(ARMS):
                p[i, k] = self.tcp[arm].CalcPoseInWorld(ctx).translation()
        v = np.gradient(p, self.timed.t, axis=0)
        a = np.gradient(v, self.timed.t, axis=0)
        return np.linalg.norm(v, axis=2), np.linalg.norm(a, axis=2)

    def planned_arm(self, t: float, arm: str) -> np.ndarray:
        row = self.planned(t)
        return np.array([row[self.timed.joint_names.index(n)] for n in arm_joint_names(arm)])

    def log(self, t: float, ctx, physics: bool) -> None:
        q, v = self.plant.GetPositions(ctx), self.plant.GetVelocities(ctx)
        self.t_log.append(t)
        self.q_log.append(np.concatenate([q[self.arm_q_idx[a]] for a in ARMS]))
        self.v_log.append(np.concatenate([v[self.arm_v_idx[a]] for a in ARMS]))
        if not physics:
            return
        q_des = q.copy()
        for arm in ARMS:
            q_des[self.arm_q_idx[arm]] = self.planned_arm(t, arm)
        self.plant.SetPositions(self.scratch, q_des)
        for arm in ARMS:
            err = q[self.arm_q_idx[arm]] - q_des[self.arm_q_idx[arm]]
            self.errors[arm].append(float(np.max(np.abs(err))))
            p_des = self.tcp[arm].CalcPoseInWorld(self.scratch).translation()
            p_act = self.tcp[arm].CalcPoseInWorld(ctx).translation()
            self.tcp_errors[arm].append(float(np.linalg.norm(p_des - p_act)))

    def block_poses(self, ctx) -> dict[str, RigidTransform]:
        return {n: self.plant.EvalBodyPoseInWorld(ctx, b) for n, b in self.sd.block_bodies.items()}

    def grasp_offset(self, ctx, g: GraspEvent, block: str) -> float:
        """Distance of the block centre from where the closed grasp should hold it."""
        x_wt = self.tcp[g.arm].CalcPoseInWorld(ctx)
        x_wb = self.plant.EvalBodyPoseInWorld(ctx, self.sd.block_bodies[block])
        h = self.layout.part_type(g.part).size[2]
        depth = grasp_depth(self.layout, g.part, g.riders)
        expected = np.array([0.0, 0.0, -(depth - h / 2)])
        return float(np.linalg.norm((x_wt.inverse() @ x_wb).translation() - expected))

    def relative_position(self, ctx, block: str, base: str) -> np.ndarray:
        """``block``'s centre in ``base``'s frame."""
        x_wb = self.plant.EvalBodyPoseInWorld(ctx, self.sd.block_bodies[base])
        x_wr = self.plant.EvalBodyPoseInWorld(ctx, self.sd.block_bodies[block])
        return (x_wb.inverse() @ x_wr).translation()

    def finger_forces(self, ctx, arm: str, block: str) -> list[float]:
        """Contact force magnitude between each finger of ``arm`` and ``block`` (N)."""
        plant = self.plant
        results = plant.get_contact_results_output_port().Eval(ctx)
        inspector = self.sd.scene_graph.model_inspector()
        fingers = [
            plant.GetBodyByName(f"gripper_{arm}_finger_{s}", self.yumi).index() for s in "rl"
        ]
        target = self.sd.block_bodies[block].index()
        force = {f: 0.0 for f in fingers}

        def body(gid):
            return plant.GetBodyFromFrameId(inspector.GetFrameId(gid)).index()

        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            s = info.contact_surface()
            pair = {body(s.id_M()), body(s.id_N())}
            for f in fingers:
                if pair == {f, target}:
                    force[f] += float(np.linalg.norm(info.F_Ac_W().translational()))
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = {info.bodyA_index(), info.bodyB_index()}
            for f in fingers:
                if pair == {f, target}:
                    force[f] += float(np.linalg.norm(info.contact_force()))
        return [round(force[f], 3) for f in fingers]


def run_timed(
    layout: Workcell,
    timed: TimedPlanFile,
    cfg: SimConfig,
    *,
    kinematic: bool = False,
    meshcat: Meshcat | None = None,
    record: bool = True,
    progress: bool = True,
) -> tuple[SimResult, Meshcat | None]:
    """Simulate (or play back) ``timed`` in a fresh workcell; returns the result and the
    Meshcat holding the recording (``None`` if neither ``record`` nor ``meshcat``)."""
    if not timed.ok:
        raise NoPlanError(f"{timed.source}: the timed plan is not executable: {timed.failure}")
    check_stock(layout, timed)
    places_after(layout, timed)  # validates the grasp sequence (InputError)
    if meshcat is None and record:
        meshcat = make_meshcat()
    if meshcat is not None:
        meshcat.Delete()
        meshcat.DeleteRecording()
    sd = build_sim_diagram(layout, timed, cfg, meshcat=meshcat, kinematic=kinematic)
    run = SimRun(layout, timed, cfg, sd)
    t_end = float(timed.t[-1]) + (0.0 if kinematic else cfg.settle_time)
    grasps = sorted(timed.grasps, key=lambda g: g.t_close)
    checks = sorted(
        [(g.t_grip + 0.5 * (g.t_open - g.t_grip), "grasp", g) for g in grasps]
        + [(min(s.end_time, float(timed.t[-1])), "step", s) for s in timed.steps],
        key=lambda c: c[0],
    )
    if sd.visualizer is not None and record:
        sd.visualizer.StartRecording()
    wall0 = time.perf_counter()
    if kinematic:
        reports, step_checks, failure = _kinematic(run, checks, t_end, progress, grasps)
    else:
        reports, step_checks, failure = _physics(run, checks, t_end, progress)
    wall = time.perf_counter() - wall0
    if sd.visualizer is not None and record:
        sd.visualizer.PublishRecording()
    final, reached, reason = _outcome(run, layout, timed, cfg, failure)
    if meshcat is not None:
        _camera(meshcat, cfg)
    tracking = [] if kinematic else _tracking(run)
    tcp_speed, tcp_acc = run.planned_tcp()
    result = SimResult(
        task=timed.task,
        mode="kinematic (playback, no physics)" if kinematic else "physics",
        simulated_seconds=t_end,
        wall_seconds=wall,
        outcome=Outcome(reached, reason, final),
        grasps=reports,
        tracking=tracking,
        step_checks=step_checks,
        carried=run.carried,
        samples_t=np.array(run.t_log),
        samples_q=np.array(run.q_log),
        samples_v=np.array(run.v_log),
        planned_tcp_speed=tcp_speed,
        planned_tcp_acceleration=tcp_acc,
    )
    return result, meshcat


def _outcome(run: SimRun, layout: Workcell, timed: TimedPlanFile, cfg: SimConfig, failure):
    """(every part's final check, goal reached, the reason if not): the poses at the end
    against the plan's places, then the observed grid against the plan's goal."""
    places = places_after(layout, timed)
    final = check_poses(
        layout,
        timed,
        run.block_poses(run.ctx),
        places,
        position_tolerance=cfg.position_tolerance,
        angle_tolerance=cfg.angle_tolerance,
        stock_tolerance=cfg.stock_tolerance,
        stock_angle_tolerance=cfg.stock_angle_tolerance,
    )
    reached = all(p.ok for p in final) and failure is None
    reason = ""
    if not reached:
        reason = failure or _final_reason(final)
    elif timed.goal is not None:  # the plan went as planned: but does it build the goal?
        grid = observed_grid(
            layout, run.block_poses(run.ctx), {name: place.part for name, place in places.items()}
        )
        reason = goal_mismatch(timed.goal.as_dict(), grid)
        reached = not reason
    return final, reached, reason


def _tracking(run: SimRun) -> list[Tracking]:
    """Each arm's joint (degrees) and TCP (mm) tracking error over the physics run."""
    out = []
    for arm in ARMS:
        e = np.degrees(np.array(run.errors[arm]))
        out.append(
            Tracking(
                arm,
                round(float(e.max()), 4),
                round(float(np.sqrt(np.mean(e**2))), 4),
                round(float(np.max(run.tcp_errors[arm])) * 1000, 3),
            )
        )
    return out


def _final_reason(final: list[PartResult]) -> str:
    bad = [p for p in final if not p.ok]
    first = bad[0]
    where = f"{first.step}: " if first.step else "stock: "
    return where + describe(first) + (f" (+{len(bad) - 1} more)" if len(bad) > 1 else "")


def _camera(meshcat: Meshcat, cfg: SimConfig) -> None:
    meshcat.SetCameraPose(
        camera_in_world=list(cfg.camera_position), target_in_world=list(cfg.camera_target)
    )


def _check(run: SimRun, ctx, kind: str, obj, t: float, reports, step_checks):
    """One scheduled check; returns a failure line or None."""
    layout, timed, cfg = run.layout, run.timed, run.cfg
    if kind == "grasp":
        g: GraspEvent = obj
        block = grasped_block(layout, timed, g)
        offset = run.grasp_offset(ctx, g, block)
        forces = run.finger_forces(ctx, g.arm, block)
        held = offset <= cfg.held_tolerance
        reports.append(
            GraspReport(
                timed.steps[g.step].label(),
                g.arm,
                g.part,
                block,
                g.t_close,
                round(t, 3),
                held,
                round(offset * 1000, 3),
                forces,
                round(float(np.mean(forces)), 3),
            )
        )
        if not held:
            return (
                f"{timed.steps[g.step].label()}: {g.part} ({block}) not held by gripper "
                f"{g.arm}: {offset * 1000:.1f} mm from the grasp at t={t:.2f} s"
            )
        return None
    step = obj
    holding = [grasped_block(layout, timed, g) for g in timed.grasps if g.t_close <= t < g.t_open]
    parts = check_poses(
        layout,
        timed,
        run.block_poses(ctx),
        places_after(layout, timed, t),
        position_tolerance=cfg.position_tolerance,
        angle_tolerance=cfg.angle_tolerance,
        stock_tolerance=cfg.stock_tolerance,
        stock_angle_tolerance=cfg.stock_angle_tolerance,
        skip=holding,
    )
    bad = [p for p in parts if not p.ok]
    step_checks.append(
        {"step": step.label(), "t": round(t, 3), "parts_out_of_place": [p.block for p in bad]}
    )
    if bad:
        return f"{step.label()}: " + describe(bad[0])
    return None


def advance(sim: Simulator, t: float) -> None:
    """``AdvanceTo`` that reports a solver failure as one line (exit 1), not a traceback."""
    try:
        sim.AdvanceTo(t)
    except RuntimeError as exc:
        now = sim.get_context().get_time()
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FoonError(f"the physics simulation failed at t={now:.3f} s: {first}") from exc


def _physics(run: SimRun, checks, t_end: float, progress: bool):
    sim = Simulator(run.sd.diagram)
    sim.set_target_realtime_rate(0.0)
    sim.Initialize()
    root = sim.get_mutable_context()
    ctx = run.plant.GetMyMutableContextFromRoot(root)
    run.ctx = ctx
    reports: list[GraspReport] = []
    step_checks: list[dict] = []
    failure = None
    pending = list(checks)
    bar = tqdm(
        total=round(t_end, 2),
        unit="sim s",
        file=sys.stderr,
        disable=not progress,
        desc=f"simulate {run.timed.task}",
        mininterval=1.0,
        bar_format="{l_bar}{bar}| {n:.1f}/{total} s",
    )
    t = 0.0
    run.log(0.0, ctx, True)
    riders = RiderMonitor(run)
    while t < t_end - 1e-9:
        raise_if_interrupted()
        t_next = min(t + MONITOR_PERIOD, t_end)
        while pending and pending[0][0] <= t_next + 1e-9:
            tc, kind, obj = pending.pop(0)
            tc = min(tc, t_next)
            if tc > sim.get_context().get_time():
                advance(sim, tc)
            msg = _check(run, ctx, kind, obj, tc, reports, step_checks)
            failure = failure or msg
        advance(sim, t_next)
        run.log(t_next, ctx, True)
        riders.update(t_next, ctx)
        bar.update(min(t_next, bar.total) - min(t, bar.total))
        t = t_next
    bar.close()
    run.carried = riders.results()
    return reports, step_checks, failure


def _kinematic(run: SimRun, checks, t_end: float, progress: bool, grasps: list[GraspEvent]):
    """Playback: set the robot's positions from the trajectory, move held blocks along."""
    plant, timed = run.plant, run.timed
    root = run.sd.diagram.CreateDefaultContext()
    ctx = plant.GetMyMutableContextFromRoot(root)
    run.ctx = ctx
    cols = []
    for k, name in enumerate(timed.joint_names):
        if plant.HasJointNamed(name, run.yumi):
            cols.append((k, plant.GetJointByName(name, run.yumi).position_start()))
    for arm in ARMS:  # the mimic finger follows the master if the file leaves it out
        master, mimic = finger_joint_names(arm)
        if mimic not in timed.joint_names:
            cols.append(
                (
                    timed.joint_names.index(master),
                    plant.GetJointByName(mimic, run.yumi).position_start(),
                )
            )
    attached: dict[str, tuple[GraspEvent, RigidTransform]] = {}  # block -> (grasp, X_TB)
    carried = carried_blocks(run.layout, timed)
    reports: list[GraspReport] = []
    step_checks: list[dict] = []
    failure = None
    pending = list(checks)
    period = 1.0 / run.cfg.publish_rate
    times = np.unique(
        np.concatenate([np.arange(0.0, t_end, period), [t_end], [c[0] for c in checks]])
    )
    for t in tqdm(
        times, file=sys.stderr, disable=not progress, desc=f"playback {timed.task}", mininterval=1.0
    ):
        row = run.planned(t)
        q = plant.GetPositions(ctx)
        for k, i in cols:
            q[i] = row[k]
        plant.SetPositions(ctx, q)
        for g in grasps:  # a grasped block and those riding on it follow the gripper
            for b in carried[g]:
                body = run.sd.block_bodies[b]
                if g.t_grip <= t < g.t_open and b not in attached:
                    x_wt = run.tcp[g.arm].CalcPoseInWorld(ctx)
                    attached[b] = (g, x_wt.inverse() @ plant.EvalBodyPoseInWorld(ctx, body))
                elif t >= g.t_open and b in attached and attached[b][0] is g:
                    del attached[b]  # only the grasp that took it lets it go
        for b, (g, x_tb) in attached.items():
            plant.SetFreeBodyPose(
                ctx, run.sd.block_bodies[b], run.tcp[g.arm].CalcPoseInWorld(ctx) @ x_tb
            )
        root.SetTime(float(t))
        run.log(float(t), ctx, False)
        while pending and pending[0][0] <= t + 1e-9:
            tc, kind, obj = pending.pop(0)
            msg = _check(run, ctx, kind, obj, tc, reports, step_checks)
            failure = failure or msg
        if run.sd.visualizer is not None:
            run.sd.diagram.ForcedPublish(root)
    return reports, step_checks, failure
