"""Perception sub-commands: ``track`` (camera images -> a recording) and ``segment``
(a recording -> its demonstration); ``record`` is foon_drake/camera/commands.py."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from foon_drake.errors import InputError
from foon_drake.options import load_layout_option


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "track", help="track the parts in a camera recording: images -> a recording of poses"
    )
    p.add_argument("images", help="a folder of PNGs (frames.csv, camera.yaml) or a camera bag")
    p.add_argument("-o", "--output", required=True, help="REC.csv, or a directory for a ROS 2 bag")
    p.add_argument("--storage", choices=("sqlite3", "mcap"), default="sqlite3", help="bag storage")
    p.add_argument("--layout", help="workcell file (default plans/workcell.yaml)")
    p.add_argument(
        "--draw", metavar="PNG", help="also draw the detections on the first frame into PNG"
    )
    p.set_defaults(func=cmd_track)

    p = subparsers.add_parser(
        "segment", help="infer the demonstration in a recording (CSV or ROS 2 bag)"
    )
    p.add_argument("recording", help="REC.csv or a ROS 2 bag directory")
    p.add_argument("-o", "--output", required=True, help="the inferred demonstration .yaml")
    p.add_argument("--review", metavar="DIR", help="also write DIR/<name>.html to review it")
    p.add_argument(
        "--taught", metavar="TAUGHT.yaml", help="also write the carried paths as taught via-points"
    )
    p.add_argument("--task", help="task name (default: the file name without _<number>)")
    p.add_argument("--layout", help="workcell file (default plans/workcell.yaml)")
    p.set_defaults(func=cmd_segment)


def cmd_track(args: argparse.Namespace) -> int:
    from foon_drake.outputs import check_output, check_output_dir
    from foon_drake.perceive.camformat import read_camera
    from foon_drake.perceive.demofile import recording_summary
    from foon_drake.perceive.formats import save_recording
    from foon_drake.perceive.tracker import track_camera

    out = Path(args.output)
    if out.suffix.lower() in (".yaml", ".yml", ".json", ".txt", ".png"):
        raise InputError("the recording must be a .csv file or a bag directory", str(out))
    camera = read_camera(args.images)
    (check_output if out.suffix.lower() == ".csv" else check_output_dir)(out)
    result = track_camera(camera, load_layout_option(args.layout)[0], draw_first=args.draw)
    save_recording(result.recording, out, args.storage)
    print(
        f"tracked {camera.count} frames of {args.images} at {result.frames_per_second:.0f} "
        f"frames/s: {recording_summary(result.recording)} -> {out}"
    )
    return 0


def cmd_segment(args: argparse.Namespace) -> int:
    from foon_drake.atomic import write_text_atomic
    from foon_drake.foon.demo import demonstration_from_yaml, subgraph
    from foon_drake.perceive.demofile import format_segmented
    from foon_drake.perceive.formats import load_recording
    from foon_drake.perceive.learn import describe_inferred
    from foon_drake.perceive.segment import segment

    out = Path(args.output)
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise InputError("the inferred demonstration must be a .yaml file", str(out))
    layout = load_layout_option(args.layout)[0]
    recording = load_recording(args.recording, layout)
    try:
        seg = segment(recording, layout, task=args.task)
    except InputError as exc:
        if args.review:  # show why, then refuse as always
            from foon_drake.perceive.review import write_refused

            page = write_refused(args.review, recording, exc, layout)
            print(f"review page of the refused recording: {page}")
            sys.stdout.flush()
        raise
    text = format_segmented(seg, recording)
    subgraph(demonstration_from_yaml(text, str(out), layout.vocabulary))  # learns as is
    write_text_atomic(out, text)
    for line in describe_inferred(seg):
        print(line)
    for note in seg.notes:
        print(f"  dropped: {note}")
    print(f"written to {out}")
    if args.review:
        from foon_drake.perceive.review import write_review

        page = write_review(args.review, recording, seg, layout)
        print(f"review page: {page}")
    if args.taught:
        from foon_drake.perceive.taught_paths import format_taught, taught_paths

        paths = taught_paths(recording, seg)
        write_text_atomic(args.taught, format_taught(paths))
        print(f"{len(paths)} taught path(s) written to {args.taught}")
    sys.stdout.flush()
    return 0
