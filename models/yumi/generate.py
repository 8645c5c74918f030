"""Generate the YuMi model shipped in this folder from the kinematic facts.

Reads ``yumi_facts.json`` (beside this file: the joint origins, axes, limits and speeds of the
ABB YuMi IRB 14000 and its servo gripper) and writes

* ``yumi.urdf``   - both 7-joint arms, the torso ``yumi_body``, two servo grippers with a TCP
  frame each; primitive collision geometry; masses and inertias computed from that geometry;
  joint acceleration limits (``drake:acceleration``); collision filters for always-touching
  pairs;
* ``limits.yaml`` - the same joint limits (position, velocity, acceleration, effort) and the
  ABB Cartesian figures, for readers that do not load Drake.

The kinematics (joint origins, axes, limits, speeds) are copied exactly from the facts file;
everything else (shapes, masses, acceleration limits) is authored here and explained in
comments and in ``docs/workcell.md``.  Run from the repository root::

    python models/yumi/generate.py

The output is deterministic; ``tests/workcell`` checks that the shipped files are current.
Needs numpy and pydrake (for the inertia of the primitives).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import SpatialInertia

HERE = Path(__file__).resolve().parent
FACTS_PATH = HERE / "yumi_facts.json"
URDF_PATH = HERE / "yumi.urdf"
LIMITS_PATH = HERE / "limits.yaml"

# --------------------------------------------------------------------------------------------
# Colours (RGBA): the YuMi is light grey with darker joint rings; the SmartGripper is grey with
# yellow fingers here.
LINK_GREY = (0.86, 0.86, 0.86, 1.0)
JOINT_GREY = (0.42, 0.43, 0.46, 1.0)
BODY_GREY = (0.80, 0.80, 0.80, 1.0)
BASE_GREY = (0.30, 0.31, 0.33, 1.0)
GRIPPER_GREY = (0.55, 0.56, 0.58, 1.0)
FINGER_YELLOW = (0.96, 0.78, 0.10, 1.0)

# --------------------------------------------------------------------------------------------
# Mass budget (kg).  ABB gives 38 kg for the whole robot and 0.215 kg for the servo gripper
# module (RAPID tooldata).  ABB publishes no per-link masses; we assume 6.0 kg of links per
# arm (for scale: the single-arm YuMi IRB 14050, arm plus its own base, is about 9.5 kg) and
# give the rest to the torso, which houses the controller.  Each group's mass is spread over
# its primitives with one effective density, so every link's mass, centre of mass and
# inertia follow from its geometry.
ROBOT_MASS = 38.0
GRIPPER_MASS = 0.215
FINGER_DENSITY = 2700.0  # aluminium fingers: ~0.019 kg each (facts: 0.01 .. 0.04 kg)
ARM_LINKS_MASS = 6.0

# --------------------------------------------------------------------------------------------
# Gripper (in the gripper base frame: z = approach direction, x = jaw direction).
HOUSING_SIZE = (0.075, 0.050, 0.080)  # x (jaw), y, z; from the flange-side face upward
FINGER_THICKNESS = 0.008  # along the jaw axis, outside the contact face
FINGER_WIDTH = 0.020
FINGER_LENGTH = 0.040  # from the finger joint origin to the tip
FINGER_ROOT = 0.004  # part of the finger inside the carriage, below the joint origin
# The TCP sits between the fingertips: finger joint z (0.0837) + finger length (0.040) =
# 0.1237 m from the gripper base, 0.1307 m from the flange (roboticstoolbox uses Tz = 0.13).
FINGER_PAD_MU = 0.8
PAD_MODULUS = 1.0e7  # Pa, compliant hydroelastic pads (docs/execution.md)
# The pad is the last PAD_HEIGHT of the finger, at the tip; above it the finger's inner face
# is set back by PAD_RECESS, so only the pad touches what the gripper holds.  10 mm keeps a
# part standing on the grasped block (a carried component, grasped 11 mm deep) out of the
# pads: it rides on friction alone (docs/motion.md, "Carried loose parts").
PAD_HEIGHT = 0.010
PAD_RECESS = 0.0015

# --------------------------------------------------------------------------------------------
# Acceleration limits.  ABB publishes only the TCP figures (max TCP acceleration 11 m/s^2,
# max TCP speed 1.5 m/s).  For joint i we take
#     a_i = min(11 m/s^2 / r_i,  v_i / T_RAMP)
# where r_i is the largest distance from joint axis i to the TCP over the joint ranges
# (sampled, below), so that one joint accelerating at its limit moves the TCP at no more than
# 11 m/s^2; T_RAMP = 0.15 s caps the joints close to the tool (whose r_i is small or zero) so
# that no joint reaches full speed in less than 0.15 s.  Values are rounded down to 0.5.
TCP_ACCELERATION = 11.0
TCP_SPEED = 1.5
T_RAMP = 0.15
RADIUS_SAMPLES = 4000

# --------------------------------------------------------------------------------------------
# Collision geometry per arm link, in the link frame: capsules from the link origin (the
# joint axis) to the next joint origin, with radii from the YuMi's outer shell (about 96 mm
# across at the shoulder, 70 mm at the wrist).  The flange (link 7) is a short cylinder.
ARM_RADII = {1: 0.048, 2: 0.045, 3: 0.042, 4: 0.040, 5: 0.036, 6: 0.034}
# The upper-arm shell (link 2) and the forearm shell (link 5) stop short of the next joint
# axis: the elbow and wrist housings there turn with links 3 and 6 (whose capsules cover
# them), so the elbow and the wrist can bend without the shells touching across them.
ARM_SHELL_FRACTION = {2: 0.8, 5: 0.6}
FLANGE_RADIUS = 0.030
FLANGE_LENGTH = 0.012  # from z = -0.005 to the gripper mount face at z = +0.007


@dataclass(frozen=True)
class Prim:
    """One primitive of a link: a capsule, cylinder or box at a pose in the link frame."""

    kind: str  # "capsule" | "cylinder" | "box"
    dims: tuple[float, ...]  # capsule/cylinder: (radius, length); box: (x, y, z)
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    colour: tuple[float, float, float, float]
    collision: bool = True
    mass_group: str | None = None  # None: visual only, no mass
    name: str = ""
    pad: bool = False  # finger pad: compliant hydroelastic, friction

    def volume(self) -> float:
        if self.kind == "box":
            return self.dims[0] * self.dims[1] * self.dims[2]
        r, length = self.dims
        if self.kind == "cylinder":
            return math.pi * r * r * length
        return math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3

    def inertia(self, density: float) -> SpatialInertia:
        """Spatial inertia about the link origin, expressed in the link frame."""
        if self.kind == "box":
            m_g = SpatialInertia.SolidBoxWithDensity(density, *self.dims)
        elif self.kind == "cylinder":
            m_g = SpatialInertia.SolidCylinderWithDensity(density, *self.dims, [0, 0, 1])
        else:
            m_g = SpatialInertia.SolidCapsuleWithDensity(density, *self.dims, [0, 0, 1])
        x_lg = RigidTransform(RollPitchYaw(*self.rpy), list(self.xyz))
        m_l = m_g.ReExpress(x_lg.rotation())  # about Go, expressed in L
        return m_l.Shift(-x_lg.translation())  # about Lo


def segment(
    p0: tuple[float, float, float], p1: tuple[float, float, float], radius: float
) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    """Centre, roll-pitch-yaw (z along p0->p1) and length of a capsule from p0 to p1."""
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    rot = RotationMatrix.MakeFromOneVector(z, 2)
    rpy = RollPitchYaw(rot).vector()
    centre = (a + b) / 2.0
    return tuple(float(v) for v in centre), tuple(float(v) for v in rpy), length


def capsule_between(p0, p1, radius, colour, group, name) -> Prim:
    centre, rpy, length = segment(p0, p1, radius)
    return Prim("capsule", (radius, length), centre, rpy, colour, True, group, name)


def arm_link_prims(facts: dict, side: str, k: int) -> list[Prim]:
    """Geometry of arm link k (1..7) of arm ``side``, in the link frame."""
    joints = facts["arms"][side]["joints"]
    prims: list[Prim] = []
    if k < 7:
        nxt = np.asarray(joints[k]["origin_xyz_m"])  # origin of joint k+1 in link k
        r = ARM_RADII[k]
        end = tuple(float(v) for v in nxt * ARM_SHELL_FRACTION.get(k, 1.0))
        prims.append(capsule_between((0, 0, 0), end, r, LINK_GREY, "arm", "shell"))
        # Darker joint ring around this link's own axis (visual only).
        prims.append(
            Prim("cylinder", (r + 0.002, 1.3 * r), (0, 0, 0), (0, 0, 0), JOINT_GREY, False)
        )
    else:
        prims.append(
            Prim(
                "cylinder",
                (FLANGE_RADIUS, FLANGE_LENGTH),
                (0, 0, 0.007 - FLANGE_LENGTH / 2),
                (0, 0, 0),
                JOINT_GREY,
                True,
                "arm",
                "flange",
            )
        )
    return prims


def torso_prims() -> list[Prim]:
    """The torso as boxes (an envelope of the real body; dimensions approximate).

    The arms' home pose hangs the elbows and hands at |y| = 0.18 .. 0.21 m beside the torso,
    so the upright part is 0.25 m wide; the foot plate is wider but only 0.06 m high.
    """
    return [
        Prim(
            "box",
            (0.40, 0.44, 0.06),
            (-0.06, 0.0, 0.03),
            (0, 0, 0),
            BASE_GREY,
            True,
            "torso",
            "foot",
        ),
        Prim(
            "box",
            (0.26, 0.25, 0.32),
            (-0.07, 0.0, 0.22),
            (0, 0, 0),
            BODY_GREY,
            True,
            "torso",
            "trunk",
        ),
        Prim(
            "box",
            (0.16, 0.13, 0.14),
            (-0.03, 0.0, 0.43),
            (0, 0, 0),
            BODY_GREY,
            True,
            "torso",
            "chest",
        ),
    ]


def gripper_base_prims() -> list[Prim]:
    hx, hy, hz = HOUSING_SIZE
    return [
        Prim(
            "box",
            (hx, hy, hz),
            (0.0, 0.0, hz / 2),
            (0, 0, 0),
            GRIPPER_GREY,
            True,
            "gripper",
            "housing",
        ),
    ]


def finger_prims() -> list[Prim]:
    """One finger in its own frame: contact face at x = 0 (the pad, at the tip), the rest of
    the finger set back by PAD_RECESS, body on the -x side."""
    z0, z_pad, z1 = -FINGER_ROOT, FINGER_LENGTH - PAD_HEIGHT, FINGER_LENGTH
    body = FINGER_THICKNESS - PAD_RECESS
    return [
        Prim(
            "box",
            (FINGER_THICKNESS, FINGER_WIDTH, z1 - z_pad),
            (-FINGER_THICKNESS / 2, 0.0, (z_pad + z1) / 2),
            (0, 0, 0),
            FINGER_YELLOW,
            True,
            "finger",
            "pad",
            pad=True,
        ),
        Prim(
            "box",
            (body, FINGER_WIDTH, z_pad - z0),
            (-PAD_RECESS - body / 2, 0.0, (z0 + z_pad) / 2),
            (0, 0, 0),
            FINGER_YELLOW,
            True,
            "finger",
            "body",
        ),
    ]


# --------------------------------------------------------------------------------------------
# Forward kinematics in numpy (for the acceleration-limit radii).


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    return RollPitchYaw(r, p, y).ToRotationMatrix().matrix()


def _tf(xyz, rpy) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _rpy(*rpy)
    m[:3, 3] = xyz
    return m


def _rz(q: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _rpy(0, 0, q)
    return m


def tcp_offset_in_link7(facts: dict) -> np.ndarray:
    g = facts["gripper"]
    x_7b = _tf(g["mount"]["xyz"], g["mount"]["rpy"])
    z_tcp = g["finger_joints"][0]["xyz"][2] + FINGER_LENGTH
    return x_7b @ _tf([0, 0, z_tcp], [0, 0, 0])


def axis_radii(facts: dict, side: str, samples: int = RADIUS_SAMPLES) -> list[float]:
    """Largest distance from each joint axis to the TCP over the joint ranges (sampled)."""
    joints = facts["arms"][side]["joints"]
    rng = np.random.default_rng(7)
    x_7t = tcp_offset_in_link7(facts)
    radii = np.zeros(7)
    lows = np.array([j["lower_rad"] for j in joints])
    highs = np.array([j["upper_rad"] for j in joints])
    for _ in range(samples):
        q = rng.uniform(lows, highs)
        frames = []
        m = np.eye(4)
        for j, qi in zip(joints, q, strict=True):
            m = m @ _tf(j["origin_xyz_m"], j["origin_rpy_rad"]) @ _rz(qi)
            frames.append(m.copy())
        p = (m @ x_7t)[:3, 3]
        for i, f in enumerate(frames):
            d = p - f[:3, 3]
            z = f[:3, 2]
            radii[i] = max(radii[i], float(np.linalg.norm(d - d.dot(z) * z)))
    return [float(r) for r in radii]


def acceleration_limits(facts: dict, side: str) -> list[float]:
    """Joint acceleration limits (rad/s^2), URDF joint order; see the comment at the top."""
    joints = facts["arms"][side]["joints"]
    out = []
    for j, r in zip(joints, axis_radii(facts, side), strict=True):
        a = min(TCP_ACCELERATION / max(r, 1e-9), j["velocity_rad_s"] / T_RAMP)
        out.append(math.floor(a * 2.0) / 2.0)
    return out


# --------------------------------------------------------------------------------------------
# URDF writing.


def _f(v: float) -> str:
    s = f"{v:.9g}"
    return "0" if s == "-0" else s


def _v(vals) -> str:
    return " ".join(_f(float(v)) for v in vals)


def _geometry(p: Prim) -> str:
    if p.kind == "box":
        return f'<box size="{_v(p.dims)}"/>'
    if p.kind == "cylinder":
        return f'<cylinder radius="{_f(p.dims[0])}" length="{_f(p.dims[1])}"/>'
    return f'<capsule radius="{_f(p.dims[0])}" length="{_f(p.dims[1])}"/>'


def _inertial(prims: list[Prim], densities: dict[str, float], indent: str) -> str:
    total = SpatialInertia.Zero()
    for p in prims:
        if p.mass_group is not None:
            total += p.inertia(densities[p.mass_group])
    mass = total.get_mass()
    com = total.get_com()
    i_com = total.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return (
        f"{indent}<inertial>\n"
        f'{indent}  <origin xyz="{_v(com)}" rpy="0 0 0"/>\n'
        f'{indent}  <mass value="{_f(mass)}"/>\n'
        f'{indent}  <inertia ixx="{_f(i_com[0, 0])}" ixy="{_f(i_com[0, 1])}" '
        f'ixz="{_f(i_com[0, 2])}" iyy="{_f(i_com[1, 1])}" iyz="{_f(i_com[1, 2])}" '
        f'izz="{_f(i_com[2, 2])}"/>\n'
        f"{indent}</inertial>\n"
    )


def _link(name: str, prims: list[Prim], densities: dict[str, float]) -> str:
    ind = "    "
    out = [f'  <link name="{name}">\n', _inertial(prims, densities, ind)]
    for i, p in enumerate(prims):
        origin = f'<origin xyz="{_v(p.xyz)}" rpy="{_v(p.rpy)}"/>'
        colour = _v(p.colour)
        out.append(
            f'{ind}<visual name="{name}_visual_{i}">{origin}<geometry>{_geometry(p)}</geometry>'
            f'<material name="rgba_{colour.replace(" ", "_")}"><color rgba="{colour}"/>'
            "</material></visual>\n"
        )
        if p.collision:
            props = ""
            if p.pad:
                props = (
                    "<drake:proximity_properties><drake:compliant_hydroelastic/>"
                    f'<drake:hydroelastic_modulus value="{_f(PAD_MODULUS)}"/>'
                    f'<drake:mu_dynamic value="{_f(FINGER_PAD_MU)}"/>'
                    f'<drake:mu_static value="{_f(FINGER_PAD_MU)}"/>'
                    "</drake:proximity_properties>"
                )
            out.append(
                f'{ind}<collision name="{name}_{p.name or "collision"}">{origin}'
                f"<geometry>{_geometry(p)}</geometry>{props}</collision>\n"
            )
    out.append("  </link>\n")
    return "".join(out)


def _revolute(j: dict, accel: float) -> str:
    return (
        f'  <joint name="{j["urdf_name"]}" type="revolute">\n'
        f'    <parent link="{j["parent"]}"/>\n    <child link="{j["child"]}"/>\n'
        f'    <origin xyz="{_v(j["origin_xyz_m"])}" rpy="{_v(j["origin_rpy_rad"])}"/>\n'
        f'    <axis xyz="{_v(j["axis"])}"/>\n'
        f'    <limit lower="{_f(j["lower_rad"])}" upper="{_f(j["upper_rad"])}" '
        f'velocity="{_f(j["velocity_rad_s"])}" effort="{_f(j["effort_Nm"])}" '
        f'drake:acceleration="{_f(accel)}"/>\n'
        f'    <dynamics damping="{_f(j["damping"])}"/>\n'
        "  </joint>\n"
    )


def _transmission(joint: str) -> str:
    return (
        f'  <transmission name="{joint}_tran">\n'
        "    <type>transmission_interface/SimpleTransmission</type>\n"
        f'    <joint name="{joint}"><hardwareInterface>'
        "hardware_interface/EffortJointInterface</hardwareInterface></joint>\n"
        f'    <actuator name="{joint}_motor"><mechanicalReduction>1</mechanicalReduction>'
        "</actuator>\n"
        "  </transmission>\n"
    )


# Finger acceleration: full stroke speed of ABB's servo is 25 mm/s; the URDF's 2 m/s is a
# placeholder.  We keep ABB's 25 mm/s (reached in 0.05 s -> 0.5 m/s^2).
FINGER_SPEED = 0.025
FINGER_ACCELERATION = 0.5


def _finger_joint(fj: dict, side: str, accel: float) -> str:
    name = fj["name"].replace("{r|l}", side)
    child = fj["child"].replace("{r|l}", side)
    parent = fj["parent"].replace("{r|l}", side)
    mimic = ""
    if "mimic" in fj:
        master = fj["mimic"].split()[0].replace("{r|l}", side)
        mimic = f'    <mimic joint="{master}" multiplier="1" offset="0"/>\n'
    return (
        f'  <joint name="{name}" type="prismatic">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{_v(fj["xyz"])}" rpy="{_v(fj["rpy"])}"/>\n'
        f'    <axis xyz="{_v(fj["axis"])}"/>\n'
        f'    <limit lower="{_f(fj["lower_m"])}" upper="{_f(fj["upper_m"])}" '
        f'velocity="{_f(FINGER_SPEED)}" effort="{_f(fj["effort_N"])}" '
        f'drake:acceleration="{_f(accel)}"/>\n'
        f'    <dynamics damping="{_f(fj["damping"])}"/>\n'
        f"{mimic}"
        "  </joint>\n"
    )


# Pairs that touch in every configuration (besides parent/child pairs, which Drake filters
# itself), found by sampling random configurations: link 6 always overlaps the gripper
# housing (27 mm, the compact wrist), and the two fingers of one gripper touch when closed
# (they cannot reach each other otherwise).
def filter_groups(side: str) -> list[tuple[str, list[str]]]:
    s = side
    return [
        (f"wrist_6_gripper_{s}", [f"yumi_link_6_{s}", f"gripper_{s}_base"]),
        (f"fingers_{s}", [f"gripper_{s}_finger_r", f"gripper_{s}_finger_l"]),
    ]


def _filter_group(name: str, members: list[str]) -> str:
    inner = "".join(f'    <drake:member link="{m}"/>\n' for m in members)
    return (
        f'  <drake:collision_filter_group name="{name}">\n{inner}'
        f'    <drake:ignored_collision_filter_group name="{name}"/>\n'
        "  </drake:collision_filter_group>\n"
    )


def densities_for(facts: dict) -> dict[str, float]:
    """Effective densities that give the mass budget above."""
    arm_volume = sum(
        p.volume()
        for k in range(1, 8)
        for p in arm_link_prims(facts, "r", k)
        if p.mass_group == "arm"
    )
    finger_volume = sum(p.volume() for p in finger_prims())
    housing_volume = sum(p.volume() for p in gripper_base_prims())
    torso_volume = sum(p.volume() for p in torso_prims())
    finger_mass = FINGER_DENSITY * finger_volume
    torso_mass = ROBOT_MASS - 2 * (ARM_LINKS_MASS + GRIPPER_MASS)
    return {
        "arm": ARM_LINKS_MASS / arm_volume,
        "finger": FINGER_DENSITY,
        "gripper": (GRIPPER_MASS - 2 * finger_mass) / housing_volume,
        "torso": torso_mass / torso_volume,
    }


def build_urdf(facts: dict) -> tuple[str, dict]:
    """The URDF text and the limits table."""
    dens = densities_for(facts)
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- GENERATED by models/yumi/generate.py from yumi_facts.json; do not edit. -->\n",
        "<!-- ABB YuMi IRB 14000 with two servo grippers, authored for foon-drake. -->\n",
        '<robot name="yumi" xmlns:drake="http://drake.mit.edu">\n',
        _link("yumi_body", torso_prims(), dens),
    ]
    limits: dict = {"joints": {}}
    g = facts["gripper"]
    for side in ("r", "l"):
        arm = facts["arms"][side]
        accels = acceleration_limits(facts, side)
        for k, (j, a) in enumerate(zip(arm["joints"], accels, strict=True), start=1):
            parts.append(_link(j["child"], arm_link_prims(facts, side, k), dens))
            parts.append(_revolute(j, a))
            limits["joints"][j["urdf_name"]] = {
                "lower": j["lower_rad"],
                "upper": j["upper_rad"],
                "velocity": j["velocity_rad_s"],
                "acceleration": a,
                "effort": j["effort_Nm"],
            }
        base = f"gripper_{side}_base"
        parts.append(_link(base, gripper_base_prims(), dens))
        parts.append(
            f'  <joint name="yumi_link_7_{side}_joint" type="fixed">\n'
            f'    <parent link="yumi_link_7_{side}"/>\n    <child link="{base}"/>\n'
            f'    <origin xyz="{_v(g["mount"]["xyz"])}" rpy="{_v(g["mount"]["rpy"])}"/>\n'
            "  </joint>\n"
        )
        for fj in g["finger_joints"]:
            parts.append(_link(fj["child"].replace("{r|l}", side), finger_prims(), dens))
            parts.append(_finger_joint(fj, side, FINGER_ACCELERATION))
            name = fj["name"].replace("{r|l}", side)
            limits["joints"][name] = {
                "lower": fj["lower_m"],
                "upper": fj["upper_m"],
                "velocity": FINGER_SPEED,
                "acceleration": FINGER_ACCELERATION,
                "effort": fj["effort_N"],
            }
        z_tcp = g["finger_joints"][0]["xyz"][2] + FINGER_LENGTH
        parts.append(
            f'  <frame name="gripper_{side}_tcp" link="{base}" xyz="0 0 {_f(z_tcp)}" '
            'rpy="0 0 0"/>\n'
        )
        for j in arm["joints"]:
            parts.append(_transmission(j["urdf_name"]))
        # One servo drives both fingers: only the master finger joint is actuated; the
        # other follows through <mimic> (a coupler constraint in a discrete SAP plant).
        parts.append(_transmission(g["finger_joints"][0]["name"].replace("{r|l}", side)))
        for name, members in filter_groups(side):
            parts.append(_filter_group(name, members))
    parts.append("</robot>\n")
    limits["tcp"] = {"max_speed": TCP_SPEED, "max_acceleration": TCP_ACCELERATION}
    limits["tcp_offset_from_flange"] = float(tcp_offset_in_link7(facts)[2, 3])
    return "".join(parts), limits


def limits_yaml(limits: dict) -> str:
    lines = [
        "# GENERATED by models/yumi/generate.py; do not edit.",
        "# Joint limits of the YuMi model (SI units: rad, rad/s, rad/s^2, Nm; fingers m, m/s, N).",
        "# position and velocity: ABB (facts file).  acceleration: chosen so that one joint at",
        "# its limit moves the TCP by at most ABB's 11 m/s^2 (a = 11 / r, r = largest distance",
        "# from the joint axis to the TCP), capped at velocity / 0.15 s.  effort: the public",
        "# URDFs' fictitious 300 Nm (ABB publishes no joint torques); fingers 20 N (ABB).",
        "joints:",
    ]
    for name, lim in limits["joints"].items():
        vals = ", ".join(f"{k}: {_f(float(v))}" for k, v in lim.items())
        lines.append(f"  {name}: {{{vals}}}")
    lines.append(
        f"tcp: {{max_speed: {_f(limits['tcp']['max_speed'])}, "
        f"max_acceleration: {_f(limits['tcp']['max_acceleration'])}}}"
    )
    lines.append(f"tcp_offset_from_flange: {_f(limits['tcp_offset_from_flange'])}")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    facts = json.loads(FACTS_PATH.read_text(encoding="utf-8"))
    urdf, limits = build_urdf(facts)
    check = "--check" in argv
    outputs = {URDF_PATH: urdf, LIMITS_PATH: limits_yaml(limits)}
    stale = [p for p, text in outputs.items() if not p.exists() or p.read_text() != text]
    if check:
        for p in stale:
            print(f"stale: {p}")
        return 1 if stale else 0
    for p, text in outputs.items():
        p.write_text(text, encoding="utf-8")
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
