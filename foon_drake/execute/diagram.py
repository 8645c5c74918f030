"""The simulation Diagram: the workcell plant with contact, trajectory sources and Meshcat.

Physics mode: a discrete ``MultibodyPlant`` (SAP, hydroelastic with fallback) holding the
YuMi, the bench and every block as a free body with friction.  Both arms and both master
finger joints are tracked by the plant's own PD-controlled actuators (implicit in SAP, so
stiff gains stay stable), fed with the desired state [q; v] of the timed trajectory and an
inverse-dynamics feed-forward along it.  While a grasp is closed the finger target lies
``grip_squeeze`` inside the block, so the fingers press with up to the actuator's 20 N and
hold the block by friction only: nothing is welded or attached.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
)
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex, PdControllerGains
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from foon_drake.execute.config import SimConfig
from foon_drake.execute.outcome import initial_blocks
from foon_drake.timed.reader import TimedPlanFile
from foon_drake.workcell.layout import Workcell
from foon_drake.workcell.model import ARMS, arm_joint_names, finger_joint_names
from foon_drake.workcell.scene import WorkcellModels, add_workcell, make_parser


@dataclass
class SimDiagram:
    """A built simulation diagram and the handles the runner needs."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: WorkcellModels
    actuated: list[str]  # joint names in actuator order
    desired: PiecewisePolynomial  # desired actuated positions (fingers squeezed)
    visualizer: MeshcatVisualizer | None = None
    block_bodies: dict[str, object] = field(default_factory=dict)  # block name -> RigidBody
    # with ``state_offset``: a constant added to the desired state [q; v] (actuator order), a
    # parameter of the context (an arm's joint calibration error; foon_drake/measure/trials.py)
    state_offset: ConstantVectorSource | None = None


def finger_targets(timed: TimedPlanFile, arm: str, cfg: SimConfig) -> np.ndarray:
    """The master finger's target over the samples: the trajectory, minus the squeeze
    while one of the arm's grasps is closed (ramped over ``squeeze_ramp``)."""
    f = timed.finger_q(arm).copy()
    t = timed.t
    squeeze = np.zeros_like(t)
    ramp = max(cfg.squeeze_ramp, 1e-6)
    for g in timed.grasps:
        if g.arm != arm:
            continue
        up = np.clip((t - g.t_grip) / ramp, 0.0, 1.0)
        down = np.clip((g.t_open - t) / ramp, 0.0, 1.0)
        squeeze = np.maximum(squeeze, cfg.grip_squeeze * np.minimum(up, down))
    return np.maximum(f - squeeze, 0.0)


def desired_positions(timed: TimedPlanFile, actuated: list[str], cfg: SimConfig) -> np.ndarray:
    """(N, len(actuated)) desired positions of the actuated joints."""
    cols = []
    fingers = {finger_joint_names(arm)[0]: arm for arm in ARMS}
    for name in actuated:
        if name in fingers:
            cols.append(finger_targets(timed, fingers[name], cfg))
        else:
            cols.append(timed.column(name))
    return np.stack(cols, axis=1)


def _contact_properties(plant: MultibodyPlant, scene_graph: SceneGraph, cfg: SimConfig) -> None:
    """Give every collision geometry the SAP relaxation time of the configuration."""
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    for gid in inspector.GetAllGeometryIds(Role.kProximity):
        props = ProximityProperties(inspector.GetProximityProperties(gid))
        if props.HasProperty("material", "relaxation_time"):
            props.UpdateProperty("material", "relaxation_time", cfg.relaxation_time)
        else:
            props.AddProperty("material", "relaxation_time", cfg.relaxation_time)
        scene_graph.AssignRole(source, gid, props, RoleAssign.kReplace)


def _feedforward(
    plant: MultibodyPlant, yumi: ModelInstanceIndex, actuated: list[str], traj, times: np.ndarray
) -> np.ndarray:
    """Inverse dynamics (M vdot + C v - tau_g) of the arms along the desired trajectory,
    as actuator inputs; fingers get none (their PD presses the block)."""
    ctx = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(n, yumi) for n in actuated]
    qi = [j.position_start() for j in joints]
    vi = [j.velocity_start() for j in joints]
    arm = np.array([not n.startswith("gripper") for n in actuated])
    dtraj, ddtraj = traj.MakeDerivative(1), traj.MakeDerivative(2)
    out = np.zeros((len(times), len(actuated)))
    q = plant.GetPositions(ctx)
    v = np.zeros(plant.num_velocities())
    for k, t in enumerate(times):
        q[qi] = traj.value(t).ravel()
        v[vi] = dtraj.value(t).ravel()
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        vdot = np.zeros(plant.num_velocities())
        vdot[vi] = ddtraj.value(t).ravel()
        m = plant.CalcMassMatrix(ctx)
        tau = m @ vdot + plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
        out[k] = np.where(arm, tau[vi], 0.0)
    return out


def build_sim_diagram(
    layout: Workcell,
    timed: TimedPlanFile,
    cfg: SimConfig,
    *,
    meshcat: Meshcat | None = None,
    kinematic: bool = False,
    state_offset: bool = False,
) -> SimDiagram:
    """The physics diagram (or, with ``kinematic``, only plant + scene graph + Meshcat for
    playback: no controller, the runner sets positions itself).  ``state_offset`` adds a
    constant (zero by default, set in the context) to the desired state the PD controllers
    track: the joints then stand off the trajectory by it, as with a calibration error."""
    builder = DiagramBuilder()
    plant_cfg = MultibodyPlantConfig(
        time_step=cfg.time_step,
        contact_model=cfg.contact_model,
        discrete_contact_approximation=cfg.discrete_contact_approximation,
        sap_near_rigid_threshold=cfg.sap_near_rigid_threshold,
    )
    plant, scene_graph = AddMultibodyPlant(plant_cfg, builder)
    models = add_workcell(
        plant, layout, parser=make_parser(plant), blocks=initial_blocks(layout, timed)
    )
    _set_pd_gains(plant, cfg)
    plant.Finalize()
    _contact_properties(plant, scene_graph, cfg)
    actuated = [
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices(models.yumi)
    ]
    qd = desired_positions(timed, actuated, cfg)
    traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        timed.t, qd.T, np.zeros(len(actuated)), np.zeros(len(actuated))
    )
    offset = None
    if not kinematic:
        offset = _add_tracking(builder, plant, models, actuated, traj, timed, state_offset)
    visualizer = None
    if meshcat is not None:
        params = MeshcatVisualizerParams(
            publish_period=1.0 / cfg.publish_rate, role=Role.kIllustration, prefix="workcell"
        )
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = builder.Build()
    diagram.set_name("foon_drake_execution")
    bodies = {name: plant.GetBodyByName(name, instance) for name, instance in models.blocks.items()}
    return SimDiagram(
        diagram,
        plant,
        scene_graph,
        models,
        actuated,
        traj,
        visualizer,
        bodies,
        offset,
    )


def _set_pd_gains(plant, cfg: SimConfig) -> None:
    """The arms' and fingers' PD gains on their actuators (the plant's own, implicit in SAP)."""
    gains = {}
    for arm in ARMS:
        for name, kp, kd in zip(arm_joint_names(arm), cfg.arm_kp, cfg.arm_kd, strict=True):
            gains[name] = (kp, kd)
        gains[finger_joint_names(arm)[0]] = (cfg.finger_kp, cfg.finger_kd)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        kp, kd = gains[actuator.joint().name()]
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))


def _add_tracking(builder, plant, models, actuated, traj, timed, state_offset: bool):
    """The desired state (``traj``, plus a constant offset source when ``state_offset``) into
    the PD controllers, and the inverse-dynamics feed-forward along it; the offset source or
    None."""
    source = builder.AddSystem(TrajectorySource(traj, 1, True))
    source.set_name("desired_state")
    desired = source.get_output_port()
    offset = None
    if state_offset:
        n = 2 * len(actuated)
        offset = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        offset.set_name("desired_state_offset")
        adder = builder.AddSystem(Adder(2, n))
        builder.Connect(desired, adder.get_input_port(0))
        builder.Connect(offset.get_output_port(), adder.get_input_port(1))
        desired = adder.get_output_port()
    builder.Connect(desired, plant.get_desired_state_input_port(models.yumi))
    times = np.arange(timed.t[0], timed.t[-1] + 0.02, 0.02)
    u = _feedforward(plant, models.yumi, actuated, traj, times)
    ff = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, u.T)))
    ff.set_name("feedforward")
    builder.Connect(ff.get_output_port(), plant.get_actuation_input_port(models.yumi))
    return offset
