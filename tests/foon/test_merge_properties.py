"""Algorithm 1 (merging) as properties: order-independent, idempotent, lossless files."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from foon_drake.foon import jsonformat, jsonwriter
from foon_drake.foon.demo import replay, subgraph
from foon_drake.foon.graph import Foon, merge

from .strategies import demonstrations, foons

SETTINGS = settings(max_examples=150, deadline=None)


@SETTINGS
@given(st.lists(demonstrations(), min_size=1, max_size=5), st.randoms(use_true_random=False))
def test_merge_is_order_independent(demos, rng):
    subs = [subgraph(d) for d in demos]
    shuffled = list(subs)
    rng.shuffle(shuffled)
    assert merge(*subs) == merge(*shuffled)
    # merging step by step (the paper's progressive stages) is the same as all at once
    acc = Foon()
    for s in subs:
        acc = merge(acc, s)
    assert acc == merge(*subs)


@SETTINGS
@given(foons(max_demos=5))
def test_merge_is_idempotent_and_self_merge_changes_nothing(foon):
    assert merge(foon, foon) == foon
    assert merge(foon) == foon
    assert merge(foon, Foon()) == foon


@SETTINGS
@given(st.lists(demonstrations(), min_size=1, max_size=5))
def test_merge_keeps_every_unit_once_with_its_provenance(demos):
    merged = merge(*(subgraph(d) for d in demos))
    seen = {}
    for demo in demos:
        for unit, obs in replay(demo):
            seen.setdefault(unit, set()).add(obs)
    assert set(merged.units) == set(seen)
    for unit, obs in seen.items():
        assert merged.observations(unit) == obs
    counts = merged.counts()
    assert counts["functional_units"] == counts["motion_nodes"] == len(seen)
    assert counts["object_state_nodes"] == len({n for u in seen for n in (*u.inputs, *u.outputs)})


@SETTINGS
@given(foons(max_demos=5))
def test_json_round_trip_is_lossless(foon):
    text = jsonwriter.dumps(foon)
    back = jsonformat.loads(text)
    assert back == foon
    assert back.units == foon.units  # order kept too
    assert jsonwriter.dumps(back) == text


@SETTINGS
@given(foons(max_demos=4))
def test_graph_is_bipartite_between_motions_and_states(foon):
    g = foon.graph
    for a, b in g.edges:
        kinds = {g.nodes[a]["kind"], g.nodes[b]["kind"]}
        assert "motion" in kinds and len(kinds) == 2
    assert sum(1 for _, k in g.nodes(data="kind") if k == "motion") == len(foon)
