"""Real-robot sub-commands: ``export`` (RAPID, ROS 2), ``stream`` (EGM joint streaming)
and ``egm-emulator`` (a robot on loopback for tests and first tries). docs/robot.md."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

import numpy as np

from foon_drake.errors import InputError

EXIT_INTERRUPTED, EXIT_STOPPED = 130, 1


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export",
        help="a timed plan as RAPID modules (IRC5) and/or a ROS 2 JointTrajectory bag",
        description=(
            "Write TIMED.json for a real YuMi: --rapid DIR gets one module per arm task "
            "(MoveAbsJ with the planned move times, SmartGripper calls, WaitSyncTask where "
            "the arms hand a cell over); --ros2-bag DIR a rosbag2 of JointTrajectory "
            "messages per arm and gripper controller and FollowJointTrajectory goals as "
            "YAML. Outputs are written atomically. docs/robot.md."
        ),
    )
    p.add_argument("timed", metavar="TIMED.json")
    p.add_argument("--rapid", metavar="DIR", help="write RAPID modules into DIR")
    p.add_argument("--ros2-bag", metavar="DIR", help="write a ROS 2 bag and goals into DIR")
    p.add_argument("--layout", help="workcell YAML (default: the file's layout or plans/)")
    _add_robot_config(p)
    p.set_defaults(func=cmd_export)
    _register_egm(subparsers)


def _add_robot_config(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot-config", metavar="YAML", help="robot settings (default plans/robot.yaml)"
    )


def cmd_export(args: argparse.Namespace) -> int:
    from foon_drake.execute.commands import resolve_layout
    from foon_drake.outputs import check_output_dir, staged_dir
    from foon_drake.robot.config import load_robot_config
    from foon_drake.robot.export import executable, export_rapid

    if not args.rapid and not args.ros2_bag:
        raise InputError("say what to write: --rapid DIR and/or --ros2-bag DIR", "export")
    outs = [Path(d) for d in (args.rapid, args.ros2_bag) if d]
    for out in outs:
        check_output_dir(out)
    config = load_robot_config(args.robot_config)
    path = Path(args.timed)
    timed, tracks = executable(path)
    if args.rapid:
        layout = resolve_layout(args.layout, timed.layout, path)
        with staged_dir(args.rapid) as stage:
            done = export_rapid(timed, tracks, layout, stage, config)
        moves = ", ".join(f"{arm.word} {n} moves" for arm, n in done.moves.items())
        sys.stdout.write(
            f"RAPID: {', '.join(f.name for f in done.files)} in {args.rapid} ({moves}, "
            f"{done.syncs} cell hand-over(s) as WaitSyncTask, plan {done.planned:.3f} s)\n"
        )
    if args.ros2_bag:
        from foon_drake.robot.ros2 import write_ros2

        with staged_dir(args.ros2_bag) as stage:
            files = write_ros2(tracks, stage, config.ros2)
        sys.stdout.write(
            f"ROS 2: {', '.join(f.name for f in files)} in {args.ros2_bag} "
            f"({len(timed.t)} points per trajectory)\n"
        )
    return 0


def _register_egm(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "stream",
        help="stream a timed plan to a YuMi over EGM (joint targets at 250 Hz)",
        description=(
            "Answer the robot's EGM messages (one UDP port per arm: ROB_L on PORT, ROB_R on "
            "PORT+1 unless two are given) with the plan's joint targets, one per 4 ms cycle. "
            "Refuses to start unless the robot stands within a tolerance of the plan's first "
            "sample and every target lies within the joint limits; stops on lost feedback "
            "(exit 1) or Ctrl-C (slows to rest, exit 130), sending nothing after a stop. "
            "Listens on loopback unless another address is named."
        ),
    )
    p.add_argument("timed", metavar="TIMED.json")
    p.add_argument(
        "--egm",
        metavar="HOST:PORT",
        default="127.0.0.1:6511",
        help="address of this machine the robot sends to (default 127.0.0.1:6511)",
    )
    p.add_argument("--speed", type=float, default=1.0, help="time scaling 0.1-1.0 (default 1)")
    p.add_argument(
        "--joint-margin",
        type=float,
        default=0.0,
        metavar="DEG",
        help="refuse targets closer than DEG to a joint limit (default 0)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print every target that would be sent (CSV) and open no socket",
    )
    _add_robot_config(p)
    p.set_defaults(func=cmd_stream)

    p = subparsers.add_parser(
        "egm-emulator",
        help="a YuMi's EGM channels on loopback, for tests and first tries of 'stream'",
        description=(
            "Send EGM feedback of both arms every 4 ms to the sensor address (where 'stream' "
            "listens), follow the targets received with a first-order lag and noise, and "
            "write what was received as JSON when it ends (--duration, or Ctrl-C)."
        ),
    )
    p.add_argument("--sensor", default="127.0.0.1:6511", metavar="HOST:PORT")
    p.add_argument(
        "--start",
        metavar="TIMED.json",
        help="stand at this plan's first sample (default: the YuMi's home pose)",
    )
    p.add_argument("--offset", type=float, default=0.0, metavar="DEG", help="added to axis 1")
    p.add_argument("--lag", type=float, default=0.01, help="s, first-order lag (default 0.01)")
    p.add_argument("--noise", type=float, default=0.0, help="deg, feedback noise (default 0)")
    p.add_argument("--duration", type=float, default=30.0, help="s to run (default 30)")
    p.add_argument("--silent-after", type=float, help="s after the first target: no feedback")
    p.add_argument(
        "--stop-when-idle", type=float, metavar="S", help="end S s after the last target"
    )
    p.add_argument(
        "--seven-joints",
        action="store_true",
        help="state axis 7 as the 7th of the feedback's joints (default: an external joint)",
    )
    p.add_argument("--record", metavar="JSON", help="write the received targets here")
    p.set_defaults(func=cmd_emulator)


def cmd_stream(args: argparse.Namespace) -> int:
    from foon_drake.interrupts import signalling_interrupts
    from foon_drake.robot.config import load_robot_config
    from foon_drake.robot.egm import LOOPBACK, EgmStopped, EgmStreamer, parse_endpoint
    from foon_drake.robot.export import executable
    from foon_drake.robot.tracks import DEGREE

    endpoint = parse_endpoint(args.egm)
    if not 0 <= args.joint_margin <= 30:
        raise InputError(f"must be in [0, 30] deg, got {args.joint_margin:g}", "--joint-margin")
    config = load_robot_config(args.robot_config)
    _, tracks = executable(args.timed)
    streamer = EgmStreamer(
        tracks, endpoint, config.egm, speed=args.speed, margin=args.joint_margin * DEGREE
    )
    if args.dry_run:
        return _dry_run(streamer, config.egm.cycle, args.speed)
    if endpoint.host not in (LOOPBACK, "localhost", "::1"):
        sys.stderr.write(f"foon-drake: streaming to a robot on {endpoint.host} (named)\n")
    sys.stderr.write(f"waiting for the robot's EGM messages on {endpoint} ...\n")
    try:
        with signalling_interrupts(streamer.stop_requested.set):
            report = streamer.run(
                lambda: sys.stderr.write("the robot stands at the plan's start: streaming\n")
            )
    except EgmStopped as exc:
        sys.stderr.write(f"foon-drake: {exc}\n")
        return EXIT_STOPPED
    sent = ", ".join(f"{arm.word} {n}" for arm, n in report.sent.items())
    sys.stdout.write(
        f"streamed {report.plan_time:.3f} s of the plan at speed {args.speed:g} ({report.ended}); "
        f"targets sent: {sent}; robot cycle {1000 * report.cycle_mean:.2f} ms, jitter "
        f"{1000 * report.cycle_jitter:.2f} ms (max {1000 * report.cycle_max:.2f} ms)\n"
    )
    return EXIT_INTERRUPTED if report.ended == "interrupted" else 0


def _dry_run(streamer, cycle: float, speed: float) -> int:
    """Every target the streamer would send (its checked run), as CSV on stdout."""
    from foon_drake.robot.tracks import MECHANICAL_UNIT

    out = sys.stdout
    out.write("cycle,unit,plan_time_s,ax1,ax2,ax3,ax4,ax5,ax6,ax7\n")
    count = 0
    for arm, (times, q, _) in streamer.targets.items():
        for k, (t, row) in enumerate(zip(times, q, strict=True)):
            out.write(f"{k},{MECHANICAL_UNIT[arm]},{t:.4f}," + ",".join(f"{v:.5f}" for v in row))
            out.write("\n")
        count = len(times)
    sys.stderr.write(
        f"dry run: {count} targets per arm every {1000 * cycle:g} ms "
        f"({count * cycle:.3f} s at speed {speed:g}); nothing sent\n"
    )
    return 0


def cmd_emulator(args: argparse.Namespace) -> int:
    from foon_drake.outputs import check_output, write_output
    from foon_drake.robot.egm import parse_endpoint
    from foon_drake.robot.egm_emulator import EgmEmulator
    from foon_drake.robot.tracks import DEGREE, abb_order
    from foon_drake.workcell.model import ARMS

    sensor = parse_endpoint(args.sensor, "--sensor")
    if args.record:
        check_output(args.record)
    if args.start:
        from foon_drake.robot.export import executable

        _, tracks = executable(args.start)
        start = {arm: abb_order(tracks[arm].q[0]) / DEGREE for arm in ARMS}
    else:
        from foon_drake.workcell.layout import load_layout

        layout = load_layout()
        home = {arm: np.asarray(layout.robot.home[arm], float) for arm in ARMS}
        start = {arm: abb_order(home[arm]) / DEGREE for arm in ARMS}
    for arm in ARMS:
        start[arm][0] += args.offset
    emu = EgmEmulator(
        sensor,
        start,
        lag=args.lag,
        noise=args.noise,
        silent_after=args.silent_after,
        idle_stop=args.stop_when_idle,
        seven=args.seven_joints,
    )
    sys.stderr.write(f"EGM emulator: sending to {sensor} for {args.duration:g} s\n")
    with contextlib.suppress(KeyboardInterrupt):
        emu.run(duration=args.duration)
    received = {arm.word: len(emu.received[arm].t) for arm in ARMS}
    if args.record:
        doc = {
            arm.word: {
                "t": emu.received[arm].t,
                "sent_t": emu.sent_times,
                "seqno": emu.received[arm].seqno,
                "q_deg": [list(map(float, q)) for q in emu.received[arm].q],
            }
            for arm in ARMS
        }
        write_output(Path(args.record), json.dumps(doc))
    sys.stdout.write(f"EGM emulator: targets received {received}\n")
    return 0
