"""CLI: ``foon-drake record DEMO -o REC`` - a demonstration as a human and a tracker, or the
simulated RGB-D camera (``--camera``), would record it (docs/recordings.md, docs/camera.md).

The simulated sensors sit above perception and the workcell: the recorder's human is
foon_drake.perceive.recorder, the camera renders with Drake (foon_drake.camera.render,
imported inside the command).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.options import load_layout_option


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "record", help="simulate a human doing a demonstration: a recording of its tracks"
    )
    p.add_argument("demo", help="demonstration .yaml (plans/demos format)")
    p.add_argument("-o", "--output", required=True, help="REC.csv, or a directory for a ROS 2 bag")
    p.add_argument(
        "--noise",
        default="default",
        help="preset default|limit|wide|none, then key=value overrides, e.g. "
        "'limit,rate_hz=15:15' or 'wide,hands=0' (docs/recordings.md)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same file)")
    p.add_argument("--storage", choices=("sqlite3", "mcap"), default="sqlite3", help="bag storage")
    p.add_argument("--layout", help="workcell file (default plans/workcell.yaml)")
    p.add_argument(
        "--camera",
        nargs="?",
        const="",
        metavar="CAMERA.yaml",
        help="film it with the simulated RGB-D camera (default plans/camera.yaml): -o DIR is "
        "a folder of PNGs, or a ROS 2 bag with --bag (docs/camera.md); --noise then sets only "
        "the human (the camera file sets the sensor noise)",
    )
    p.add_argument("--bag", action="store_true", help="with --camera: write a ROS 2 bag")
    p.add_argument("--fps", type=float, help="with --camera: frame rate (default the camera's)")
    p.set_defaults(func=cmd_record)


def cmd_record(args: argparse.Namespace) -> int:
    from foon_drake.foon.demo import load_demonstration
    from foon_drake.perceive.demofile import recording_summary
    from foon_drake.perceive.formats import save_recording
    from foon_drake.perceive.recorder import Noise, record

    try:
        noise = Noise.parse(args.noise)
    except ValueError as exc:
        raise InputError(str(exc), "--noise") from None
    out = Path(args.output)
    if out.suffix.lower() in (".yaml", ".yml", ".json", ".txt"):
        raise InputError("the recording must be a .csv file or a bag directory", str(out))
    layout = load_layout_option(args.layout)[0]
    demo = load_demonstration(args.demo, layout.vocabulary)
    if args.camera is not None:
        return _record_camera(args, demo, noise, out)
    if args.bag or args.fps is not None:
        raise InputError("--bag and --fps need --camera", str(out))
    recording, log = record(demo, layout, noise, args.seed, str(out))
    save_recording(recording, out, args.storage)
    kind = "CSV" if out.suffix.lower() == ".csv" else f"ROS 2 bag ({args.storage})"
    print(
        f"recorded {demo.name}: {len(demo.steps)} steps, {recording_summary(recording)}, "
        f"{len(log.noops)} no-op lift(s), {len(log.nudges)} nudge(s) -> {out} ({kind})"
    )
    return 0


def _record_camera(args: argparse.Namespace, demo, noise, out: Path) -> int:
    from foon_drake.outputs import check_output_dir
    from foon_drake.perceive.calibration import load_camera_settings

    if out.suffix.lower() == ".csv":
        raise InputError("a camera recording is a folder (of PNGs, or a bag with --bag)", str(out))
    if args.fps is not None and not 0 < args.fps <= 1000:
        raise InputError(f"--fps must be in (0, 1000], got {args.fps}", str(out))
    settings = load_camera_settings(args.camera or None)  # "": plans/camera.yaml
    check_output_dir(out)
    from foon_drake.camera.render import record_camera

    run = record_camera(
        demo,
        load_layout_option(args.layout)[0],
        settings,
        out,
        noise=noise,
        seed=args.seed,
        bag=args.bag,
        storage=args.storage,
        rate_hz=args.fps,
    )
    kind = f"ROS 2 bag ({args.storage})" if args.bag else "folder of PNGs"
    fps = run.frames / max(run.render_seconds, 1e-9)
    print(
        f"filmed {demo.name}: {len(demo.steps)} steps, {run.frames} frames "
        f"{settings.calibration.width}x{settings.calibration.height}, "
        f"{run.truth.end - run.truth.start:.1f} s, rendered at {fps:.1f} frames/s -> {out} ({kind})"
    )
    return 0
