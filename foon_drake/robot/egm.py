"""EGM joint streaming of a TIMED.json, and a robot emulator that speaks EGM (docs/robot.md).

ABB's Externally Guided Motion: the controller sends an ``EgmRobot`` message (feedback
joints, motor and RAPID state) every cycle (4 ms) to a UDP port of this machine, one port
per mechanical unit (ROB_L, ROB_R); the sensor - :class:`EgmStreamer` - answers each with an
``EgmSensor`` message carrying the next joint target. Joints are in degrees, axes 1-6 in
``planned.joints`` and the YuMi's axis 7 in ``planned.externalJoints`` (RAPID's ``eax_a``).
The protobuf messages are ABB's egm.proto as shipped by ``abb-robot-client``.

The streamer is driven by the robot's feedback, never by its own clock: the k-th message of
an arm gets the target at plan time ``tau_k``, with ``tau_{k+1} = tau_k + cycle * speed``
(``--speed`` scales time, so the same path is followed slower). Targets are the simulator's
reference between the file's samples (:mod:`foon_drake.robot.tracks`). Before anything is
sent: both arms' first messages must arrive, the robot must stand within a tolerance of the
first sample, and every target of the run must lie within the joint limits (less an optional
margin); every target is checked again as it is sent. A stop (lost feedback, Ctrl-C, the
end) sends nothing after it: the controller holds the last target. Ctrl-C first slows the
plan's clock to rest over ``stop_ramp`` seconds along the same path, then stops.
"""

from __future__ import annotations

import errno
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from foon_drake.errors import FoonError, InputError
from foon_drake.robot.config import EgmSettings
from foon_drake.robot.tracks import (
    DEGREE,
    MECHANICAL_UNIT,
    ArmTrack,
    abb_order,
    limit_violation,
    urdf_order,
)
from foon_drake.workcell.model import ARMS, Arm

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 6511  # ROB_L; ROB_R on the next port (abb_ros2's YuMi configuration)


def egm_pb2():
    """ABB's EGM protobuf messages (egm.proto) as ``abb-robot-client`` ships them."""
    from abb_robot_client._egm_protobuf import egm_pb2 as pb

    return pb


class EgmStopped(FoonError):
    """Streaming stopped before the end (lost feedback): nothing was sent after it."""


@dataclass(frozen=True)
class Endpoint:
    host: str
    ports: dict[Arm, int]

    def __str__(self) -> str:
        return f"{self.host}:{self.ports[Arm.LEFT]},{self.ports[Arm.RIGHT]}"


def parse_endpoint(text: str, what: str = "--egm") -> Endpoint:
    """``HOST:PORT`` (ROB_L on PORT, ROB_R on PORT+1) or ``HOST:LEFT,RIGHT``."""
    host, sep, ports = text.rpartition(":")
    if not sep or not host:
        raise InputError(f"expected HOST:PORT or HOST:LEFT_PORT,RIGHT_PORT, got {text!r}", what)
    try:
        numbers = [int(p) for p in ports.split(",")]
    except ValueError:
        raise InputError(f"ports must be numbers, got {ports!r}", what) from None
    if len(numbers) == 1:
        numbers.append(numbers[0] + 1)
    if len(numbers) != 2 or not all(0 < p < 65536 for p in numbers) or numbers[0] == numbers[1]:
        raise InputError(f"expected one port or two different ports 1-65535, got {ports!r}", what)
    return Endpoint(host.strip("[]"), {Arm.LEFT: numbers[0], Arm.RIGHT: numbers[1]})


def _bind(host: str, port: int, what: str) -> socket.socket:
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except socket.gaierror as exc:
        raise InputError(f"unknown host {host!r}: {exc.strerror}", what) from None
    family, _, _, _, address = infos[0]
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.bind(address)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise InputError(f"UDP port {port} on {host} is in use", what) from None
        if exc.errno == errno.EADDRNOTAVAIL:
            raise InputError(f"{host} is not an address of this machine", what) from None
        raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}", what) from None
    sock.setblocking(False)
    return sock


# ------------------------------------------------------------------ messages


def robot_message(seqno: int, tm_ms: int, q_abb_deg: np.ndarray, seven: bool = False):
    """An ``EgmRobot`` feedback message in degrees: axes 1-6 in ``joints`` and axis 7 as
    the first external joint, or all seven in ``joints`` (``seven``)."""
    pb = egm_pb2()
    msg = pb.EgmRobot()
    msg.header.seqno = seqno
    msg.header.tm = tm_ms
    msg.header.mtype = pb.EgmHeader.MSGTYPE_DATA
    n = 7 if seven else 6
    for part in (msg.feedBack, msg.planned):
        part.joints.joints.extend(float(v) for v in q_abb_deg[:n])
        if not seven:
            part.externalJoints.joints.extend([float(q_abb_deg[6])])
    msg.motorState.state = pb.EgmMotorState.MOTORS_ON
    msg.rapidExecState.state = pb.EgmRapidCtrlExecState.RAPID_RUNNING
    return msg


def feedback_joints(data: bytes) -> np.ndarray | None:
    """Axes 1..7 (degrees) of an ``EgmRobot`` message; ``None`` if it has none. The YuMi's
    axis 7 comes as the first external joint after axes 1-6, or as the 7th of ``joints``
    (both layouts are read, and targets go back in the robot's: :func:`sensor_message`)."""
    pb = egm_pb2()
    msg = pb.EgmRobot()
    try:
        msg.ParseFromString(data)
    except Exception:  # protobuf's DecodeError: not an EGM message
        return None
    return _axes(msg.feedBack.joints.joints, msg.feedBack.externalJoints.joints)


def _axes(joints, external) -> np.ndarray | None:
    """Axes 1..7 from a message's ``joints`` and ``externalJoints`` (either layout of axis
    7), ``None`` when they are neither."""
    if len(joints) == 7:
        return np.array(joints, float)
    if len(joints) != 6 or len(external) < 1:
        return None
    return np.array([*joints, external[0]], float)


def axis7_in_joints(data: bytes) -> bool:
    """Whether an ``EgmRobot`` message states axis 7 as the 7th of ``feedBack.joints``."""
    pb = egm_pb2()
    msg = pb.EgmRobot()
    msg.ParseFromString(data)
    return len(msg.feedBack.joints.joints) == 7


def sensor_message(
    seqno: int, tm_ms: int, q_abb_deg: np.ndarray, v_abb_deg: np.ndarray, seven: bool = False
):
    """An ``EgmSensor`` joint target (and speed reference), degrees and degrees/s: axes 1-6
    in ``joints`` and axis 7 in ``externalJoints``, or all seven in ``joints`` (``seven``,
    for a robot whose feedback states them so)."""
    pb = egm_pb2()
    msg = pb.EgmSensor()
    msg.header.seqno = seqno
    msg.header.tm = tm_ms
    msg.header.mtype = pb.EgmHeader.MSGTYPE_CORRECTION
    n = 7 if seven else 6
    msg.planned.joints.joints.extend(float(v) for v in q_abb_deg[:n])
    msg.speedRef.joints.joints.extend(float(v) for v in v_abb_deg[:n])
    if not seven:
        msg.planned.externalJoints.joints.extend([float(q_abb_deg[6])])
        msg.speedRef.externalJoints.joints.extend([float(v_abb_deg[6])])
    return msg


def target_joints(data: bytes) -> tuple[int, np.ndarray] | None:
    """(seqno, axes 1..7 in degrees) of an ``EgmSensor`` joint target (either layout)."""
    pb = egm_pb2()
    msg = pb.EgmSensor()
    try:
        msg.ParseFromString(data)
    except Exception:
        return None
    q = _axes(msg.planned.joints.joints, msg.planned.externalJoints.joints)
    return None if q is None else (msg.header.seqno, q)


# ------------------------------------------------------------------ the streamer


def plan_times(duration: float, cycle: float, speed: float) -> np.ndarray:
    """Plan times of the targets of an uninterrupted run: every ``cycle * speed`` from 0,
    the last one the plan's end."""
    step = cycle * speed
    n = math.floor(duration / step + 1e-9)
    t = np.arange(n + 1) * step
    if t[-1] < duration - 1e-12:
        t = np.append(t, duration)
    return t


def run_targets(
    tracks: dict[Arm, ArmTrack], cycle: float, speed: float, margin: float
) -> dict[Arm, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per arm the targets of an uninterrupted run: plan times, joint targets and speed
    references (axes 1..7, degrees and degrees/s of wall time), every target checked against
    the joint limits less ``margin`` (rad) before anything is sent: an InputError names the
    first outside."""
    out = {}
    for arm in ARMS:
        tr = tracks[arm]
        times = plan_times(tr.duration, cycle, speed)
        q = tr.at(times)
        bad = limit_violation(tr, q, times, margin)
        if bad is not None:
            raise InputError(f"a target beyond a joint limit: {bad}; nothing was sent", "stream")
        out[arm] = (times, abb_order(q) / DEGREE, abb_order(tr.at(times, 1)) * speed / DEGREE)
    return out


@dataclass
class StreamReport:
    """What a streaming run did: targets sent per arm, the robot's cycle as measured from
    its messages' arrival, how it ended."""

    sent: dict[Arm, int] = field(default_factory=dict)
    plan_time: float = 0.0  # s of the plan reached
    cycle_mean: float = 0.0
    cycle_jitter: float = 0.0  # s, standard deviation of the intervals
    cycle_max: float = 0.0
    ended: str = "end"  # "end" | "interrupted" | "lost feedback"


class EgmStreamer:
    """Streams both arms of a plan to a robot (module docstring)."""

    def __init__(
        self,
        tracks: dict[Arm, ArmTrack],
        endpoint: Endpoint,
        settings: EgmSettings,
        *,
        speed: float = 1.0,
        margin: float = 0.0,
    ):
        if not 0.1 - 1e-12 <= speed <= 1.0 + 1e-12:
            raise InputError(f"--speed must be in [0.1, 1.0], got {speed:g}", "stream")
        self.tracks, self.endpoint, self.settings = tracks, endpoint, settings
        self.speed, self.margin = speed, margin
        self.stop_requested = threading.Event()  # Ctrl-C, or a test standing in for it
        self.seven = {arm: False for arm in ARMS}  # the robot states axis 7 in joints
        # refused before any socket is opened; the dry run prints these
        self.targets = run_targets(tracks, settings.cycle, speed, margin)

    def run(self, on_streaming: Callable[[], None] | None = None) -> StreamReport:
        """Listen, wait for the robot, check where it stands, stream; ``on_streaming`` is
        called once the first target is about to go out."""
        socks = {}
        try:
            for arm in ARMS:
                what = f"{MECHANICAL_UNIT[arm]} at {self.endpoint.host}:{self.endpoint.ports[arm]}"
                socks[arm] = _bind(self.endpoint.host, self.endpoint.ports[arm], what)
            return self._stream(socks, on_streaming)
        finally:
            for s in socks.values():
                s.close()

    def _receive(self, sock: socket.socket):
        """Every pending datagram of ``sock`` as (data, address, arrival)."""
        out = []
        while True:
            try:
                data, address = sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return out
            except ConnectionRefusedError:
                continue
            out.append((data, address, time.perf_counter()))

    def _stream(self, socks: dict[Arm, socket.socket], on_streaming=None) -> StreamReport:
        import select

        cfg = self.settings
        report = StreamReport(sent={arm: 0 for arm in ARMS})
        latest: dict[Arm, tuple[np.ndarray, tuple, float]] = {}
        deadline = time.perf_counter() + cfg.connect_timeout
        while len(latest) < len(ARMS):  # the robot's first messages
            wait = deadline - time.perf_counter()
            if wait <= 0:
                missing = next(a for a in ARMS if a not in latest)
                raise InputError(
                    f"no EGM message from {MECHANICAL_UNIT[missing]} within "
                    f"{cfg.connect_timeout:g} s: is the robot's EGM set to send to "
                    f"{self.endpoint.host}:{self.endpoint.ports[missing]}? Nothing was sent",
                    "stream",
                )
            select.select(list(socks.values()), [], [], min(wait, 0.05))
            for arm, sock in socks.items():
                for data, address, when in self._receive(sock):
                    q = feedback_joints(data)
                    if q is not None:
                        latest[arm] = (q, address, when)
                        self.seven[arm] = axis7_in_joints(data)
        for arm in ARMS:  # where the robot stands
            start = abb_order(self.tracks[arm].q[0]) / DEGREE
            far = np.abs(latest[arm][0] - start)
            j = int(np.argmax(far))
            if far[j] > cfg.start_tolerance_deg:
                axis = j + 1
                raise InputError(
                    f"{MECHANICAL_UNIT[arm]} axis {axis} is {far[j]:.2f} deg from the plan's "
                    f"first sample (tolerance {cfg.start_tolerance_deg:g} deg): move the robot "
                    "to the start first; nothing was sent",
                    "stream",
                )
        if on_streaming is not None:
            on_streaming()
        return self._loop(socks, latest, report)

    def _loop(self, socks, latest, report: StreamReport) -> StreamReport:
        """Answer every robot message: the k-th (from 0) gets the target at plan time
        ``k * cycle * speed`` (its ``seqno`` is k + 1), so the plan's clock is the robot's
        even where a message was answered late or not at all; after a stop request the
        clock slows to rest over ``stop_ramp`` seconds."""
        import select

        cfg = self.settings
        nominal = self.targets
        count = {arm: 1 for arm in ARMS}  # robot messages so far (the first one included)
        answered = {arm: 0 for arm in ARMS}  # robot cycles answered up to
        tau = {arm: 0.0 for arm in ARMS}  # plan time of the last target sent
        rate = {arm: self.speed for arm in ARMS}
        ramp_from: float | None = None
        last_seen = {arm: latest[arm][2] for arm in ARMS}
        address = {arm: latest[arm][1] for arm in ARMS}
        arrivals: list[float] = [latest[ARMS[0]][2]]
        finished = {arm: False for arm in ARMS}
        t0 = time.perf_counter()
        while True:
            now = time.perf_counter()
            if self.stop_requested.is_set() and ramp_from is None:
                ramp_from = now
                report.ended = "interrupted"
            for arm in ARMS:
                if not finished[arm] and now - last_seen[arm] > cfg.feedback_timeout:
                    report.ended = "lost feedback"
                    report.plan_time = min(tau.values())
                    self._cycle_stats(report, arrivals)
                    raise EgmStopped(
                        f"lost EGM feedback from {MECHANICAL_UNIT[arm]} at plan time "
                        f"{tau[arm]:.3f} s (no message for {1000 * (now - last_seen[arm]):.0f} "
                        "ms): stopped, nothing more sent; the robot holds its last target"
                    )
            for arm in ARMS:
                if finished[arm] or answered[arm] == count[arm]:
                    continue
                k = count[arm] - 1  # the newest robot message, from 0
                q, v, done = self._target(
                    arm, k, answered[arm], nominal[arm], tau, rate, ramp_from, now
                )
                bad = limit_violation(
                    self.tracks[arm],
                    urdf_order(q)[None] * DEGREE,
                    np.array([tau[arm]]),
                    self.margin,
                )
                if bad is not None:  # cannot happen after run_targets: never sent
                    raise EgmStopped(f"a target beyond a joint limit: {bad}; stopped")
                data = sensor_message(k + 1, max(0, int(1000 * (now - t0))), q, v, self.seven[arm])
                socks[arm].sendto(data.SerializeToString(), address[arm])
                report.sent[arm] += 1
                answered[arm] = count[arm]
                finished[arm] = done
            if all(finished.values()):
                report.plan_time = min(tau.values())
                self._cycle_stats(report, arrivals)
                return report
            select.select(list(socks.values()), [], [], cfg.cycle)
            for arm, sock in socks.items():
                for data, sender, when in self._receive(sock):
                    if feedback_joints(data) is None:
                        continue
                    count[arm] += 1
                    last_seen[arm], address[arm] = when, sender
                    if arm is ARMS[0]:
                        arrivals.append(when)

    def _target(self, arm, k, answered, nominal, tau, rate, ramp_from, now):
        """The target for the robot's k-th message (from 0), ``answered`` the cycles answered
        so far; ``tau`` and ``rate`` (per arm) advance. Returns (q, v, the last one)."""
        times, q_nom, v_nom = nominal
        if ramp_from is None:
            i = min(k, len(times) - 1)
            tau[arm] = float(times[i])
            return q_nom[i], v_nom[i], i == len(times) - 1
        tr, cfg = self.tracks[arm], self.settings
        for _ in range(k - answered + 1):  # every robot cycle since the last answer
            rate[arm] = self.speed * max(0.0, 1.0 - (now - ramp_from) / cfg.stop_ramp)
            tau[arm] = min(tau[arm] + cfg.cycle * rate[arm], tr.duration)
        q = abb_order(tr.at([tau[arm]])[0]) / DEGREE
        v = abb_order(tr.at([tau[arm]], 1)[0]) * rate[arm] / DEGREE
        return q, v, rate[arm] == 0.0 or tau[arm] >= tr.duration

    @staticmethod
    def _cycle_stats(report: StreamReport, arrivals: list[float]) -> None:
        if len(arrivals) > 2:
            d = np.diff(arrivals)
            report.cycle_mean = float(d.mean())
            report.cycle_jitter = float(d.std())
            report.cycle_max = float(d.max())
