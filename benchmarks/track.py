"""Camera benchmark: the six paper demonstrations filmed by the simulated camera and tracked.

For each demonstration (plans/demos) and seed: ``record --camera`` (default camera,
plans/camera.yaml, 640x480 at 30 Hz unless ``--fps``; the recorder's default human) into a
temporary folder of PNGs, then the tracker on those images (OpenCV limited to one thread),
then segmentation. Reported per demonstration and in total:

* steps: whether the inferred steps equal plans/demos (the acceptance test);
* position error of every tracked sample against the simulation's ground truth of the part
  it was matched to (median and 95th percentile, mm);
* detection rate: of the (part, frame) pairs where the part's whole top face is visible
  (five points of it seen at its height in the depth image), the fraction with a sample;
* identity switches: changes of the ground-truth part nearest to a track's samples;
* speeds: rendering (RgbdSensor + noise, frames/s), tracking (detection and association,
  frames/s, one core; reading and decoding the PNGs is reported apart).

    python benchmarks/track.py [--seeds 1] [--fps 30] [--write]

Prints a Markdown section (``--write``: into docs/benchmarks.md, "## Camera tracking").
"""

from __future__ import annotations

import argparse
import itertools
import platform
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.motion import write_section  # noqa: E402
from foon_drake.camera.render import record_camera  # noqa: E402
from foon_drake.foon import load_demonstration  # noqa: E402
from foon_drake.perceive.calibration import load_camera_settings  # noqa: E402
from foon_drake.perceive.camformat import read_camera  # noqa: E402
from foon_drake.perceive.segment import segment  # noqa: E402
from foon_drake.perceive.tracker import track_frames  # noqa: E402
from foon_drake.perceive.tracks import Recording, part_type  # noqa: E402
from foon_drake.workcell.layout import load_layout  # noqa: E402

DEMOS = ("stacking_1", "stacking_2", "stacking_3", "shape_1", "shape_2", "shape_3")
HEADING = "## Camera tracking"


def _truth_at(truth: Recording, t: float) -> dict[str, np.ndarray]:
    out = {}
    for name, tr in truth.parts.items():
        i = int(np.clip(np.searchsorted(tr.t, t), 0, len(tr) - 1))
        out[name] = tr.xyz[i]
    return out


def _visible(truth_xyz, layout, calib, height_map) -> set[str]:
    """Parts whose top face (centre and four points 40 % of the side out) is seen at its
    height: not covered by a hand or by a part above it."""
    out = set()
    h, w = height_map.shape
    for name, p in truth_xyz.items():
        size = layout.part_type(part_type(name)).size
        top = p[2] + size[2] / 2
        pts = [
            (p[0] + dx * size[0], p[1] + dy * size[1], top)
            for dx, dy in ((0, 0), (0.4, 0.4), (-0.4, 0.4), (0.4, -0.4), (-0.4, -0.4))
        ]
        uv, _ = calib.project(np.array(pts))
        ok = True
        for u, v in np.rint(uv).astype(int):
            if not (0 <= u < w and 0 <= v < h) or not abs(height_map[v, u] - top) < 0.008:
                ok = False
                break
        if ok:
            out.add(name)
    return out


def run_one(name: str, seed: int, fps: float | None, layout, settings, folder: Path) -> dict:
    demo = load_demonstration(REPO / "plans" / "demos" / f"{name}.yaml")
    out = folder / f"{name}_{seed}"
    cam = record_camera(demo, layout, settings, out, seed=seed, rate_hz=fps)
    truth = cam.truth
    camera = read_camera(out)
    visible: list[set[str]] = []
    times: list[float] = []
    outside = [0.0]  # reading and decoding the PNGs

    def frames():
        it = camera.frames()
        while True:
            t0 = time.perf_counter()
            f = next(it, None)
            outside[0] += time.perf_counter() - t0
            if f is None:
                return
            hmap = camera.calibration.height_map(f.depth)
            visible.append(_visible(_truth_at(truth, f.t), layout, camera.calibration, hmap))
            times.append(f.t)
            yield f

    result = track_frames(frames(), camera.calibration, layout, str(out) + ".csv")
    read_s = outside[0]
    rec = result.recording
    # match each track to ground truth, sample by sample
    errors, switches = [], 0
    detected: set[tuple[str, int]] = set()
    index_of = {t: k for k, t in enumerate(times)}
    for tname, tr in rec.parts.items():
        labels = []
        for t, p in zip(tr.t, tr.xyz, strict=True):
            gt = _truth_at(truth, float(t))
            same = {n: q for n, q in gt.items() if part_type(n) == part_type(tname)}
            best = min(same, key=lambda n: float(np.linalg.norm(same[n] - p)))
            errors.append(float(np.linalg.norm(same[best] - p)))
            labels.append(best)
            detected.add((best, index_of[float(t)]))
        switches += sum(a != b for a, b in itertools.pairwise(labels))
    visible_pairs = 0
    hits = 0
    for k, vis in enumerate(visible):
        visible_pairs += len(vis)
        hits += sum((n, k) in detected for n in vis)
    try:
        seg = segment(rec, layout)
        same = [s.step.as_dict() for s in seg.steps] == [s.as_dict() for s in demo.steps]
        low = sum(s.low_confidence for s in seg.steps)
        verdict = "same" if same else "DIFFERENT"
        if low:
            verdict += f" ({low} low)"
    except Exception as exc:  # reported in the table
        verdict, same = f"error: {str(exc)[:60]}", False
    return {
        "name": f"{name} (seed {seed})",
        "same": same,
        "verdict": verdict,
        "frames": cam.frames,
        "render_fps": cam.frames / cam.render_seconds,
        "track_fps": result.frames_per_second,
        "read_fps": cam.frames / max(read_s, 1e-9),
        "errors": errors,
        "switches": switches,
        "detect": hits / max(visible_pairs, 1),
        "parts": len(rec.parts),
    }


def run(seeds: int, fps: float | None) -> str:
    cv2.setNumThreads(1)
    layout = load_layout()
    settings = load_camera_settings()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in DEMOS:
            for seed in range(seeds):
                r = run_one(name, seed, fps, layout, settings, Path(tmp))
                shutil_rm(Path(tmp) / f"{name}_{seed}")
                print(
                    f"{r['name']}: {r['verdict']}, {r['frames']} frames, "
                    f"render {r['render_fps']:.1f}/s, track {r['track_fps']:.0f}/s",
                    file=sys.stderr,
                )
                rows.append(r)
    all_err = np.concatenate([r["errors"] for r in rows]) * 1000
    c = settings.calibration
    lines = [
        HEADING,
        "",
        "The six paper demonstrations filmed by the simulated top-view camera (plans/camera.yaml:"
        f" {c.width}x{c.height}, {2 * np.degrees(np.arctan(c.width / 2 / c.fx)):.0f} deg "
        f"horizontal field of view, {fps or settings.rate_hz:.0f} Hz, 1 m above the bench, "
        "sensor noise as in the file; the recorder's default human) and tracked "
        "(docs/camera.md). Command:",
        "",
        f"    python benchmarks/track.py --seeds {seeds}"
        + (f" --fps {fps:g}" if fps else "")
        + " --write",
        "",
        f"Machine: {platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, OpenCV {cv2.__version__} on one thread; the machine's 2 "
        "cores were shared with other jobs while this ran, so speeds are lower bounds.",
        "",
        "| demonstration | steps vs plans/demos | frames | position error median / p95 (mm) "
        "| detection rate of visible parts | identity switches | rendering (frames/s) "
        "| tracking (frames/s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        e = np.array(r["errors"]) * 1000
        lines.append(
            f"| {r['name']} | {r['verdict']} | {r['frames']} | {np.median(e):.1f} / "
            f"{np.percentile(e, 95):.1f} | {100 * r['detect']:.1f} % | {r['switches']} | "
            f"{r['render_fps']:.1f} | {r['track_fps']:.0f} |"
        )
    n_same = sum(r["same"] for r in rows)
    frames = sum(r["frames"] for r in rows)
    lines += [
        "",
        f"All: {n_same} of {len(rows)} recordings give exactly the steps of plans/demos; "
        f"{len(all_err)} tracked samples, position error median {np.median(all_err):.1f} mm, "
        f"p95 {np.percentile(all_err, 95):.1f} mm, max {all_err.max():.1f} mm; detection rate "
        f"{100 * np.mean([r['detect'] for r in rows]):.1f} % (mean); "
        f"{sum(r['switches'] for r in rows)} identity switches. Speeds over {frames} frames: "
        f"rendering {frames / sum(r['frames'] / r['render_fps'] for r in rows):.1f} frames/s, "
        f"tracking {frames / sum(r['frames'] / r['track_fps'] for r in rows):.0f} frames/s, "
        f"reading the PNGs {frames / sum(r['frames'] / r['read_fps'] for r in rows):.0f} "
        "frames/s.",
        "",
    ]
    return "\n".join(lines)


def shutil_rm(path: Path) -> None:
    import shutil

    shutil.rmtree(path, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--fps", type=float, default=None)
    parser.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = parser.parse_args()
    text = run(args.seeds, args.fps)
    print(text)
    if args.write:
        write_section(text, heading=HEADING)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
