"""The camera path (docs/camera.md): images -> tracks -> steps.

Synthetic frames drawn with OpenCV test the tracker's rules (no Drake); one demonstration
filmed by the Drake camera at 10 Hz is the acceptance test (the six at 30 Hz are in
benchmarks/track.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from foon_drake.errors import InputError
from foon_drake.perceive.calibration import load_calibration, load_camera_settings
from foon_drake.perceive.camformat import Frame, camera_writer, read_camera
from foon_drake.perceive.tracker import track_frames

from ..cli import cli
from .conftest import PLANS

CALIB = load_camera_settings().calibration
BENCH = 0.75
H = 0.025
RED = (217, 38, 38)  # O1 of plans/workcell.yaml
WOOD = (184, 153, 115)


def _depth_of_plane(z: float) -> np.ndarray:
    return ((z - CALIB.position[2]) / CALIB.world_z_per_depth).astype(np.float32)


def _frame(index: int, blocks, gloves=(), t0: float = 10.0) -> Frame:
    """A frame of the bench with red blocks (centre xy, level) and glove boxes (xy, z)."""
    rgb = np.empty((CALIB.height, CALIB.width, 3), np.uint8)
    rgb[:] = WOOD
    depth = _depth_of_plane(BENCH)
    items = [(xy, BENCH + level * H, RED, H / 2) for xy, level in blocks]
    items += [(xy, z, (236, 236, 230), 0.04) for xy, z in gloves]
    for (x, y), z, colour, half in sorted(items, key=lambda i: i[1]):
        corners = np.array([[x + dx, y + dy, z] for dx, dy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        corners[:, :2] = np.array([x, y]) + (corners[:, :2] - [x, y]) * half
        uv, _ = CALIB.project(corners)
        mask = np.zeros(depth.shape, np.uint8)
        cv2.fillConvexPoly(mask, np.rint(uv).astype(np.int32), 1)
        rgb[mask > 0] = colour
        depth[mask > 0] = _depth_of_plane(z)[mask > 0]
    return Frame(index, t0 + index / 30, rgb, depth, f"frame {index}")


def _track(frames, layout):
    return track_frames(iter(frames), CALIB, layout, "synthetic").recording


def test_a_block_is_found_where_it_is_and_at_its_level(layout):
    frames = [_frame(i, [((0.33, -0.20), 1), ((0.40, 0.0), 2)]) for i in range(5)]
    rec = _track(frames, layout)
    assert sorted(rec.parts) == ["O1-1", "O1-2"]
    got = sorted((tuple(np.round(tr.xyz[0], 4)) for tr in rec.parts.values()), key=lambda p: p[1])
    np.testing.assert_allclose(got[0], (0.33, -0.20, BENCH + H / 2), atol=0.0015)
    np.testing.assert_allclose(got[1], (0.40, 0.0, BENCH + 1.5 * H), atol=0.0015)


def test_a_hidden_part_has_no_samples_and_keeps_its_identity(layout):
    stock, cell = (0.33, -0.20), (0.40, 0.0)
    other = (0.47, 0.27)
    frames = [_frame(i, [(stock, 1), (other, 1)]) for i in range(5)]
    # a glove over the part at the stock, then over nothing while the part is carried
    frames += [_frame(i, [(stock, 1), (other, 1)], [(stock, BENCH + 0.07)]) for i in range(5, 9)]
    frames += [_frame(i, [(other, 1)], [(cell, BENCH + 0.07)]) for i in range(9, 14)]
    frames += [_frame(i, [(cell, 1), (other, 1)]) for i in range(14, 20)]
    rec = _track(frames, layout)
    assert len(rec.parts) == 2
    moved = next(tr for tr in rec.parts.values() if abs(tr.xyz[0, 1] - stock[1]) < 0.01)
    assert len(moved) == 11  # frames 0-4 and 14-19: nothing while hidden
    assert np.hypot(*(moved.xyz[-1, :2] - cell)) < 0.002  # the same instance, now at G5


def test_a_part_under_another_is_not_seen(layout):
    cell, stock = (0.40, 0.0), (0.33, -0.20)
    frames = [_frame(i, [(cell, 1), (stock, 1)]) for i in range(4)]
    frames += [_frame(i, [(cell, 1), (stock, 1)], [(stock, BENCH + 0.07)]) for i in range(4, 7)]
    frames += [_frame(i, [(cell, 1), ((0.4015, 0.0), 2)]) for i in range(7, 12)]
    rec = _track(frames, layout)
    assert len(rec.parts) == 2
    lower = next(tr for tr in rec.parts.values() if abs(tr.xyz[0, 1]) < 0.01)
    upper = next(tr for tr in rec.parts.values() if tr is not lower)
    assert len(lower) == 7  # not after frame 6: the 1.5 mm sliver left visible is not a part
    assert np.all(lower.xyz[:, 2] < BENCH + H)
    assert len(upper) == 9 and upper.xyz[-1, 2] > BENCH + H  # the stock part, now on top


def test_nothing_recognisable_and_bad_files_are_one_line_errors(tmp_path, layout):
    blank = Frame(0, 1.0, np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.float32), "x")
    with pytest.raises(InputError, match="nothing recognisable in frame 0"):
        track_frames(iter([blank]), CALIB, layout, "blank")
    folder = tmp_path / "cam"
    with camera_writer(folder, CALIB, bag=False) as w:
        for i in range(3):
            f = _frame(i, [((0.33, -0.20), 1)])
            w.add(i, f.t, f.rgb, f.depth)
    (folder / "color" / "000001.png").write_bytes(b"\x89PNG broken")
    cases = {
        "corrupt": (folder, "000001.png: corrupt or unreadable image"),
    }
    nocal = tmp_path / "nocal"
    with camera_writer(nocal, CALIB, bag=False) as w:
        f = _frame(0, [((0.33, -0.20), 1)])
        w.add(0, f.t, f.rgb, f.depth)
    (nocal / "camera.yaml").unlink()
    cases["calibration"] = (nocal, "camera.yaml: missing camera calibration")
    for path, message in cases.values():
        proc = cli("track", path, "-o", tmp_path / "r.csv")  # in-process (tests/cli.py)
        assert proc.returncode == 2, proc.stderr
        assert message in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_bag_and_folder_give_the_same_frames(tmp_path):
    frames = [_frame(i, [((0.33, -0.20), 1)], [((0.5, 0.1), BENCH + 0.08)]) for i in range(3)]
    for bag in (False, True):
        out = tmp_path / ("bag" if bag else "png")
        with camera_writer(out, CALIB, bag=bag) as w:
            for f in frames:
                w.add(f.index, f.t, f.rgb, f.depth)
        cam = read_camera(out)
        assert cam.count == 3
        np.testing.assert_allclose(cam.calibration.K, CALIB.K)
        np.testing.assert_allclose(cam.calibration.X_WC, CALIB.X_WC, atol=1e-6)
        for a, b in zip(cam.frames(), frames, strict=True):
            assert a.t == pytest.approx(b.t, abs=1e-6)
            assert np.array_equal(a.rgb, b.rgb)
            assert np.max(np.abs(a.depth - b.depth)) <= 0.0005 + 1e-6  # mm steps
    assert load_calibration(tmp_path / "png" / "camera.yaml").width == 640


@pytest.mark.slow
@pytest.mark.drake
def test_a_filmed_demonstration_tracks_and_segments_to_its_steps(tmp_path, layout):
    """Acceptance, short: stacking_1 (with a stack moved: its bottom part is never seen at
    the target) filmed at 10 Hz at the default camera, tracked, segmented, planned."""
    from foon_drake.cli import main
    from foon_drake.foon import load_demonstration
    from foon_drake.perceive.formats import load_recording
    from foon_drake.perceive.segment import segment

    demo_file = PLANS / "demos" / "stacking_1.yaml"
    out = tmp_path / "stacking_1"
    assert main(["record", str(demo_file), "--camera", "-o", str(out), "--fps", "10"]) == 0
    rec_csv = tmp_path / "stacking_1.csv"
    assert main(["track", str(out), "-o", str(rec_csv)]) == 0
    rec = load_recording(rec_csv, layout)
    truth = load_recording(out / "ground_truth.csv", layout)
    demo = load_demonstration(demo_file)
    seg = segment(rec, layout)
    assert [s.step.as_dict() for s in seg.steps] == [s.as_dict() for s in demo.steps]
    assert seg.goal == demo.goal and all(s.confidence >= 0.5 for s in seg.steps)
    errors = []
    for tr in rec.parts.values():
        for t, p in zip(tr.t, tr.xyz, strict=True):
            nearest = min(
                float(np.linalg.norm(g.xyz[np.searchsorted(g.t, t - 1e-6)] - p))
                for n, g in truth.parts.items()
                if n.split("-")[0] == tr.name.split("-")[0]
            )
            errors.append(nearest)
    assert np.median(errors) < 0.003 and np.max(errors) < 0.012
    # the folder is accepted wherever a recording is (learn, plan, run --demos)
    from foon_drake.foon import subgraph
    from foon_drake.foon.io import load_foon
    from foon_drake.perceive.learn import read_recording

    assert load_foon(out, layout=layout, report=None, read_recording=read_recording) == subgraph(
        demo
    )
    # the review page of a camera recording shows the frames at each step's start and end
    assert (
        main(["segment", str(out), "-o", str(tmp_path / "d.yaml"), "--review", str(tmp_path)]) == 0
    )
    page = (tmp_path / "stacking_1.html").read_text(encoding="utf-8")
    assert page.count("camera at its start and end") == len(demo.steps)
