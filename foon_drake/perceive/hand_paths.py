"""How the simulated human's hands and the parts move (foon_drake.perceive.human): minimum-
jerk profiles, smooth carry arcs (up, across, down) and a timeline of such pieces per part
and hand, evaluated at any sample times.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


def min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


def carry_arc(p0, p1, lift: float, warp: float) -> Callable[[np.ndarray], np.ndarray]:
    """A smooth carry: up first, then across, then down; ``warp`` varies the speed."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)

    def at(u: np.ndarray) -> np.ndarray:
        u = u + warp * np.sin(2 * np.pi * u) / (2 * np.pi)
        across = min_jerk((u - 0.2) / 0.6)[:, None]
        out = p0 + (p1 - p0) * across
        out[:, 2] = p0[2] + (p1[2] - p0[2]) * min_jerk(u) + lift * np.sin(np.pi * u)
        return out

    return at


@dataclass(frozen=True)
class Piece:
    t0: float
    t1: float
    path: Callable[[np.ndarray], np.ndarray]  # u in [0, 1] -> (n, 3)
    u0: float
    u1: float
    yaw0: float
    yaw1: float


class Timeline:
    """Where every part and hand is over time, built piece by piece."""

    def __init__(self):
        self.pieces: dict[str, list[Piece]] = {}
        self.now: dict[str, float] = {}
        self.pos: dict[str, np.ndarray] = {}
        self.yaw: dict[str, float] = {}
        self.held: dict[str, list[tuple[float, float]]] = {}

    def place(self, name: str, t: float, pos, yaw: float = 0.0) -> None:
        self.pieces[name], self.now[name] = [], t
        self.pos[name], self.yaw[name] = np.asarray(pos, float), yaw
        self.held[name] = []

    def wait(self, name: str, t: float) -> None:
        if t > self.now[name] + 1e-12:
            p = self.pos[name].copy()
            self._add(name, t, lambda u, p=p: np.broadcast_to(p, (len(u), 3)), 0, 1, None)

    def _add(self, name, t1, path, u0, u1, yaw1) -> None:
        y0 = self.yaw[name]
        self.pieces[name].append(
            Piece(self.now[name], t1, path, u0, u1, y0, y0 if yaw1 is None else yaw1)
        )
        self.now[name] = t1
        self.pos[name] = np.asarray(path(np.array([u1]))[0], float).copy()
        if yaw1 is not None:
            self.yaw[name] = yaw1

    def go(self, name, t0, t1, path, u0=0.0, u1=1.0, yaw1=None) -> None:
        self.wait(name, t0)
        self._add(name, t1, path, u0, u1, yaw1)

    def evaluate(self, name: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xyz = np.repeat(self.pos[name][None, :], len(times), axis=0)
        yaw = np.full(len(times), self.yaw[name])
        for pc in self.pieces[name]:
            m = (times >= pc.t0) & (times < pc.t1)
            if not m.any():
                continue
            f = (times[m] - pc.t0) / max(pc.t1 - pc.t0, 1e-9)
            xyz[m] = pc.path(pc.u0 + (pc.u1 - pc.u0) * f)
            yaw[m] = pc.yaw0 + (pc.yaw1 - pc.yaw0) * min_jerk(f)
        return xyz, yaw
