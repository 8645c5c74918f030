"""Taught via-points: joint configurations a user recorded (``plans/taught/*.yaml``).

Format (angles in degrees, the 7 joints of one arm in URDF order 1, 2, 7, 3, 4, 5, 6)::

    taught:
      - name: high_r                 # unique in the file
        arm: r                       # r | l
        joints_deg: [10, -110, -120, 30, 0, 60, 0]
        match: {action: pick_place, part: O3, to: G5}   # optional: which steps may use it

Each matching via-point adds candidates whose transfer passes through it (a rest there).

Taught paths recorded from demonstrations (docs/recordings.md, ``foon-drake segment
--taught``) give Cartesian via-points instead: the centre of the carried part in the world
frame, any arm::

      - name: stacking_1_step3
        cartesian: [[0.352, -0.041, 0.861], [0.391, -0.004, 0.858]]   # m
        match: {action: move, part: O1, to: G5}
        demonstration: {recording: stacking_1.csv, step: 3}            # informational

The motion level turns each point into a joint configuration by IK (the grasp's own
orientation, the TCP where it holds the part) when it builds the candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.paths import plans_dir
from foon_drake.readers import parse_yaml, read_text
from foon_drake.workcell.model import Arm, arm_limits

DEFAULT_TAUGHT_DIR = plans_dir() / "taught"
MATCH_KEYS = ("action", "part", "to")


@dataclass(frozen=True)
class TaughtVia:
    """Taught via-points of a transfer: one joint configuration of one arm (``q``), or a
    Cartesian path of the carried part's centre for any arm (``points``)."""

    name: str
    arm: Arm | None  # None: either arm (Cartesian paths)
    q: tuple[float, ...] | None  # 7 joints, URDF order, rad
    action: str | None = None
    part: str | None = None
    to: str | None = None
    points: tuple[tuple[float, float, float], ...] = ()  # world frame, m

    @property
    def cartesian(self) -> bool:
        return bool(self.points)

    def applies(self, action: str, part: str, to: str) -> bool:
        return (
            (self.action is None or self.action == action)
            and (self.part is None or self.part == part)
            and (self.to is None or self.to == to)
        )


def parse_taught(text: str, source: str) -> list[TaughtVia]:
    """Parse one taught file; every problem is a one-line InputError naming the key."""
    data, _ = parse_yaml(text, source)
    if (
        not isinstance(data, dict)
        or set(data) != {"taught"}
        or not isinstance(data["taught"], list)
    ):
        raise InputError("expected a mapping with one key 'taught' holding a list", source)
    out, names = [], set()
    for i, raw in enumerate(data["taught"]):
        key = f"taught[{i}]"
        if not isinstance(raw, dict):
            raise InputError(f"{key}: expected a mapping", source)
        unknown = set(raw) - {"name", "arm", "joints_deg", "cartesian", "match", "demonstration"}
        if unknown:
            raise InputError(f"{key}: unknown key {sorted(unknown)[0]!r}", source)
        if "name" not in raw:
            raise InputError(f"{key}: missing key 'name'", source)
        name = raw["name"]
        if not isinstance(name, str) or not name or name in names:
            raise InputError(f"{key}.name: expected a unique non-empty string", source)
        names.add(name)
        match = raw.get("match") or {}
        if not isinstance(match, dict) or set(match) - set(MATCH_KEYS):
            raise InputError(f"{key}.match: keys must be among {', '.join(MATCH_KEYS)}", source)
        which = (match.get("action"), match.get("part"), match.get("to"))
        if "cartesian" in raw:
            if "joints_deg" in raw or "arm" in raw:
                raise InputError(f"{key}: a cartesian path has no 'arm' or 'joints_deg'", source)
            out.append(TaughtVia(name, None, None, *which, points=_points(raw, key, source)))
            continue
        for k in ("arm", "joints_deg"):
            if k not in raw:
                raise InputError(f"{key}: missing key {k!r} (or give 'cartesian')", source)
        arm = raw["arm"]
        if arm not in ("r", "l"):
            raise InputError(f"{key}.arm: must be 'r' or 'l', not {arm!r}", source)
        q = raw["joints_deg"]
        if (
            not isinstance(q, list)
            or len(q) != 7
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in q)
        ):
            raise InputError(f"{key}.joints_deg: expected 7 numbers (degrees)", source)
        rad = tuple(math.radians(x) for x in q)
        lim = arm_limits(arm)
        for j, x in enumerate(rad):
            if not lim["q_lower"][j] - 1e-9 <= x <= lim["q_upper"][j] + 1e-9:
                raise InputError(
                    f"{key}.joints_deg[{j}]: {q[j]} deg is outside the joint limits", source
                )
        out.append(TaughtVia(name, Arm(arm), rad, *which))
    return out


MAX_CARTESIAN_POINTS = 20
WORKSPACE_RADIUS = 2.0  # m from the world origin: anything farther is a unit mistake


def _points(raw: dict, key: str, source: str) -> tuple[tuple[float, float, float], ...]:
    pts = raw["cartesian"]
    if not isinstance(pts, list) or not 1 <= len(pts) <= MAX_CARTESIAN_POINTS:
        raise InputError(
            f"{key}.cartesian: expected 1 to {MAX_CARTESIAN_POINTS} points [x, y, z]", source
        )
    out = []
    for j, p in enumerate(pts):
        if (
            not isinstance(p, list)
            or len(p) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in p)
            or not all(math.isfinite(x) and abs(x) <= WORKSPACE_RADIUS for x in p)
        ):
            raise InputError(
                f"{key}.cartesian[{j}]: expected [x, y, z] in metres (world frame)", source
            )
        out.append((float(p[0]), float(p[1]), float(p[2])))
    return tuple(out)


def load_taught(directory: str | Path | None = None) -> list[TaughtVia]:
    """Every via-point in ``directory``/*.yaml (default plans/taught; missing dir: none)."""
    d = Path(directory) if directory is not None else DEFAULT_TAUGHT_DIR
    if not d.is_dir():
        if directory is not None:  # asked for by name: not silently nothing
            raise InputError("not a folder of taught via-points (*.yaml)", str(d))
        return []
    out = []
    for path in sorted(d.glob("*.yaml")):
        out += parse_taught(read_text(path, "taught file"), str(path))
    return out
