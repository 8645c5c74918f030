"""A robot that speaks EGM, on this machine: the tests' and first tries' YuMi (docs/robot.md).

Each cycle both emulated arms send ``EgmRobot`` feedback to the sensor's ports (where
``foon-drake stream`` listens) and move towards the last target received: what they
received is recorded, so a test can compare it with the plan.
"""

from __future__ import annotations

import contextlib
import math
import random
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from foon_drake.robot.egm import LOOPBACK, Endpoint, robot_message, target_joints
from foon_drake.workcell.model import ARMS, Arm


@dataclass
class Received:
    """Targets an emulated arm received: arrival times (s from the emulator's start),
    sequence numbers, axes 1..7 in degrees."""

    t: list[float] = field(default_factory=list)
    seqno: list[int] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)


class EgmEmulator:
    """A YuMi's two EGM channels on this machine: every ``cycle`` each arm sends its feedback
    to the sensor's port and moves towards the last target it received (first-order ``lag``,
    Gaussian ``noise`` in degrees). ``silent_after`` (s from the first target) stops the
    feedback, as a robot whose EGM session ended or whose cable was pulled; ``idle_stop``
    ends the run that long after the last target (once there was one)."""

    def __init__(
        self,
        sensor: Endpoint,
        start_abb_deg: dict[Arm, np.ndarray],
        *,
        cycle: float = 0.004,
        lag: float = 0.01,
        noise: float = 0.0,
        silent_after: float | None = None,
        idle_stop: float | None = None,
        seven: bool = False,
        seed: int = 0,
    ):
        self.sensor, self.cycle, self.lag, self.noise = sensor, cycle, lag, noise
        self.silent_after, self.idle_stop = silent_after, idle_stop
        self.seven = seven  # axis 7 as the 7th of joints, not as an external joint
        self.q = {arm: np.asarray(start_abb_deg[arm], float).copy() for arm in ARMS}
        self.target = {arm: self.q[arm].copy() for arm in ARMS}
        self.received = {arm: Received() for arm in ARMS}
        self.sent_times: list[float] = []
        self._rng = random.Random(seed)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._socks = {}
        for arm in ARMS:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind((LOOPBACK, 0))
            s.setblocking(False)
            self._socks[arm] = s

    def start(self) -> EgmEmulator:
        self._thread = threading.Thread(target=self.run, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for s in self._socks.values():
            with contextlib.suppress(OSError):
                s.close()

    def run(self, duration: float | None = None) -> None:
        t0 = time.perf_counter()
        first_target: float | None = None
        seq = 0
        k = 0
        alpha = 1.0 - math.exp(-self.cycle / self.lag) if self.lag > 0 else 1.0
        while not self._stop.is_set():
            now = time.perf_counter() - t0
            if duration is not None and now > duration:
                return
            last = max((r.t[-1] for r in self.received.values() if r.t), default=None)
            if self.idle_stop is not None and last is not None and now - last > self.idle_stop:
                return
            silent = (
                self.silent_after is not None
                and first_target is not None
                and now - first_target > self.silent_after
            )
            if not silent:
                self.sent_times.append(now)
                for arm in ARMS:
                    seq += 1
                    noise = np.array([self._rng.gauss(0, self.noise) for _ in range(7)])
                    msg = robot_message(seq, int(1000 * now), self.q[arm] + noise, self.seven)
                    with contextlib.suppress(OSError):  # no sensor listening (yet)
                        self._socks[arm].sendto(
                            msg.SerializeToString(), (self.sensor.host, self.sensor.ports[arm])
                        )
            k += 1
            wake = t0 + k * self.cycle
            while True:  # receive until the next cycle is due
                remaining = wake - time.perf_counter()
                self._take_targets(t0)
                if remaining <= 0:
                    break
                time.sleep(min(remaining, 0.0005))
            if first_target is None and any(r.t for r in self.received.values()):
                first_target = min(r.t[0] for r in self.received.values() if r.t)
            for arm in ARMS:
                self.q[arm] = self.q[arm] + alpha * (self.target[arm] - self.q[arm])

    def _take_targets(self, t0: float) -> None:
        for arm, sock in self._socks.items():
            while True:
                try:
                    data = sock.recv(65536)
                except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                    break
                except OSError:
                    return
                got = target_joints(data)
                if got is None:
                    continue
                seqno, q = got
                rec = self.received[arm]
                rec.t.append(time.perf_counter() - t0)
                rec.seqno.append(seqno)
                rec.q.append(q)
                self.target[arm] = q
