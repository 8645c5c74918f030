"""The six paper demonstrations, recorded and segmented, give the hand-written steps back,
so the universal FOONs - and Tables I-III - are the same as from plans/demos."""

from __future__ import annotations

import pytest

from foon_drake.foon import merge, subgraph
from foon_drake.foon.retrieval import retrieve
from foon_drake.foon.weights import paper_weights
from foon_drake.perceive.segment import segment

from .conftest import DEMO_NAMES

STAGES = {1: DEMO_NAMES[:3], 2: DEMO_NAMES[:4], 3: DEMO_NAMES}


@pytest.mark.parametrize("name", DEMO_NAMES)
def test_recorded_demo_segments_to_its_steps(recorded, demos, layout, name):
    demo = demos[name]
    for seed in range(10):
        recording, _ = recorded[(name, seed)]
        seg = segment(recording, layout)
        assert [s.step.as_dict() for s in seg.steps] == [s.as_dict() for s in demo.steps], seed
        assert seg.goal == demo.goal
        assert seg.task == demo.task  # "stacking_1.csv" -> task "stacking"
        assert all(s.confidence >= 0.5 for s in seg.steps), seed


def test_foons_and_tables_from_recordings_equal_those_from_yaml(recorded, demos, layout):
    weights = paper_weights()
    goals = {
        "stacking": demos["stacking_1"].goal,
        "shape": demos["shape_1"].goal,
    }
    yaml_subs = {n: subgraph(d) for n, d in demos.items()}
    for seed in range(10):
        rec_subs = {
            n: subgraph(segment(recorded[(n, seed)][0], layout).demonstration()) for n in DEMO_NAMES
        }
        for stage, names in STAGES.items():
            from_recordings = merge(*(rec_subs[n] for n in names))
            from_yaml = merge(*(yaml_subs[n] for n in names))
            assert from_recordings == from_yaml, (seed, stage)  # units and provenance
            assert from_recordings.counts() == from_yaml.counts()
            for goal in goals.values():
                a = retrieve(from_recordings, goal, weights)
                b = retrieve(from_yaml, goal, weights)
                assert (a.plan is None) == (b.plan is None)
                if a.plan is not None:
                    assert a.plan.units == b.plan.units


def test_tables_reproduced_from_segmented_files(tmp_path, capsys):
    """record -> segment (the CLI) for the six demonstrations; Tables I-III are unchanged."""
    import shutil

    from foon_drake.cli import main
    from foon_drake.foon.experiment import format_tables, run_reproduction

    from .conftest import PLANS

    plans = tmp_path / "plans"
    shutil.copytree(PLANS / "tasks", plans / "tasks")
    for name in DEMO_NAMES:
        rec = tmp_path / f"{name}.csv"
        assert main(["record", str(PLANS / "demos" / f"{name}.yaml"), "-o", str(rec)]) == 0
        out = plans / "demos" / f"{name}.yaml"
        assert main(["segment", str(rec), "-o", str(out)]) == 0
    capsys.readouterr()
    weights = paper_weights()
    ours = format_tables(run_reproduction(plans, weights))
    reference = format_tables(run_reproduction(PLANS, weights))
    assert ours == reference
