"""CSV and ROS 2 bags (sqlite3 and MCAP) round-trip; a bag learns the same FOON as the CSV."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from foon_drake.cli import main
from foon_drake.errors import InputError
from foon_drake.foon.io import load_and_merge, load_foon
from foon_drake.perceive.bagformat import read_bag, write_bag
from foon_drake.perceive.csvformat import format_csv, parse_csv, read_csv, write_csv
from foon_drake.perceive.formats import load_recording, save_recording
from foon_drake.perceive.learn import load_inputs, read_recording
from foon_drake.perceive.tracks import Recording, Track

from .conftest import PLANS

STORAGES = ("sqlite3", "mcap")


def test_csv_header_and_rows_are_exactly_as_documented(recorded):
    recording, _ = recorded[("stacking_1", 0)]
    text = format_csv(recording)
    lines = text.splitlines()
    assert lines[0] == "t,part,x,y,z,qw,qx,qy,qz"
    part_row = next(line for line in lines[1:] if line.split(",")[1] == "O1-1")
    hand_row = next(line for line in lines[1:] if line.split(",")[1] == "hand_left")
    assert len(part_row.split(",")) == 9 and all(part_row.split(",")[5:])
    assert hand_row.endswith(",,,,")  # hands: orientation left empty
    times = [float(line.split(",", 1)[0]) for line in lines[1:]]
    assert times == sorted(times)


def test_csv_round_trip(recorded, tmp_path):
    recording, _ = recorded[("shape_3", 4)]
    path = tmp_path / "r.csv"
    write_csv(recording, path)
    back = read_csv(path)
    assert back.same_as(recording, tol=1e-6)
    assert format_csv(back) == path.read_text()  # written text is a fixed point


@pytest.mark.parametrize("storage", STORAGES)
def test_bag_round_trip(recorded, tmp_path, storage, layout):
    recording, _ = recorded[("stacking_2", 3)]
    bag = tmp_path / "bag"
    write_bag(recording, bag, storage)
    suffix = ".db3" if storage == "sqlite3" else ".mcap"
    assert (bag / "metadata.yaml").is_file() and (bag / f"bag{suffix}").is_file()
    back = read_bag(bag)
    assert back.same_as(recording, tol=1e-9)
    assert load_recording(bag / f"bag{suffix}", layout).same_as(recording, tol=1e-9)
    # topics and frames as documented
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
    assert topics["/demo/parts/O1-1"] == "geometry_msgs/msg/PoseStamped"
    assert "/demo/hands/left" in topics and "/demo/hands/right" in topics
    assert len(topics) == len(recording.parts) + len(recording.hands)


@pytest.mark.parametrize("storage", STORAGES)
def test_bag_replaced_atomically(recorded, tmp_path, storage):
    a, _ = recorded[("stacking_1", 1)]
    b, _ = recorded[("stacking_1", 2)]
    bag = tmp_path / "bag"
    write_bag(a, bag, storage)
    write_bag(b, bag, storage)  # over an existing bag
    assert read_bag(bag).same_as(b, tol=1e-9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]  # no temporary left


@pytest.mark.parametrize("storage", STORAGES)
def test_recorded_bag_learns_the_same_foon_as_the_csv(tmp_path, capsys, storage, layout):
    demo = PLANS / "demos" / "stacking_3.yaml"
    csv_path, bag = tmp_path / "stacking_3.csv", tmp_path / "stacking_3"
    for out in (csv_path, bag):
        args = ["record", str(demo), "-o", str(out), "--seed", "7", "--storage", storage]
        assert main(args) == 0
    assert read_bag(bag).same_as(read_csv(csv_path), tol=1e-6)
    from_csv = load_foon(csv_path, layout=layout, report=None, read_recording=read_recording)
    from_bag = load_foon(bag, layout=layout, report=None, read_recording=read_recording)
    assert from_csv == from_bag
    assert from_csv == load_foon(demo)
    capsys.readouterr()
    assert main(["learn", str(bag), "-o", str(tmp_path / "u.json")]) == 0
    err = capsys.readouterr().err
    assert "5 step(s) inferred from the recording" in err and "switch at G8" in err


def test_learn_plan_accept_recordings(tmp_path, capsys, layout):
    recs = []
    for name in ("stacking_1", "stacking_2", "stacking_3"):
        rec = tmp_path / f"{name}.csv"
        main(["record", str(PLANS / "demos" / f"{name}.yaml"), "-o", str(rec), "--seed", "3"])
        recs.append(rec)
    capsys.readouterr()
    code = main(["plan", str(PLANS / "tasks" / "stacking.yaml"), "--demos", *map(str, recs)])
    out, err = capsys.readouterr()
    assert code == 0
    assert "move O1,O2 G1->G5" in out  # the stage-1 optimum repeats demonstration 1
    assert err.count("inferred from the recording") == 3
    yaml_foon = load_and_merge(sorted((PLANS / "demos").glob("stacking_*.yaml")))
    assert load_inputs(recs, layout=layout, report=None) == yaml_foon


def _recording(draw_tracks) -> Recording:
    parts, hands = {}, {}
    for name, rows in draw_tracks.items():
        t = np.cumsum([r[0] for r in rows]) + 100.0
        xyz = np.array([r[1:4] for r in rows])
        if name.startswith("hand_"):
            quat = np.full((len(rows), 4), np.nan)
            hands[name[5:]] = Track(name[5:], t, xyz, quat)
        else:
            q = np.array([r[4:8] for r in rows])
            quat = q / np.linalg.norm(q, axis=1, keepdims=True)
            parts[name] = Track(name, t, xyz, quat)
    return Recording("<hypothesis>", parts, hands)


coord = st.floats(-2, 2, allow_nan=False, allow_infinity=False)
qpart = st.floats(0.1, 1, allow_nan=False)
row = st.tuples(st.floats(1e-3, 1.0), coord, coord, coord, qpart, qpart, qpart, qpart)
track_names = st.sampled_from(["O1-1", "O3-2", "O5-1", "O2-10", "hand_left", "hand_right"])
recordings = st.dictionaries(track_names, st.lists(row, min_size=1, max_size=12), min_size=1)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recordings.filter(lambda d: any(not k.startswith("hand_") for k in d)))
def test_csv_round_trip_property(tracks):
    rec = _recording(tracks)
    back = parse_csv(format_csv(rec))
    assert back.same_as(rec, tol=2e-6)
    for name in rec.parts:
        assert np.allclose(np.linalg.norm(back.parts[name].quat, axis=1), 1.0, atol=1e-5)
    assert all(math.isnan(v) for h in back.hands.values() for v in h.quat.ravel())


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    recordings.filter(lambda d: any(not k.startswith("hand_") for k in d)),
    st.sampled_from(STORAGES),
)
def test_bag_round_trip_property(tmp_path_factory, layout, tracks, storage):
    rec = _recording(tracks)
    bag = tmp_path_factory.mktemp("bags") / "b"
    save_recording(rec, bag, storage)
    assert load_recording(bag, layout).same_as(rec, tol=1e-9)


def test_the_task_level_alone_names_a_recording_it_cannot_read(tmp_path):
    """foon_drake.foon imports no perception: without a reader a recording is refused in one
    line naming the file (the CLI and foon_drake.perceive.learn.load_inputs hand one down)."""
    rec = tmp_path / "stacking_1.csv"
    assert main(["record", str(PLANS / "demos" / "stacking_1.yaml"), "-o", str(rec)]) == 0
    with pytest.raises(InputError, match="no reader of recordings") as err:
        load_and_merge([rec], report=None)
    assert str(rec) in str(err.value) and "\n" not in str(err.value)
