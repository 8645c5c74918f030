"""The (universal) FOON: a set of functional units with where each came from.

Merging (the paper's Algorithm 1) is a dictionary union keyed by the units themselves:
linear in the number of units, independent of merge order and idempotent, instead of the
public FOON library's all-pairs comparison. Every unit keeps its observations (which
demonstration, which step, the grid before and after), so "why is this unit here" always has
an answer.

The networkx view (:attr:`Foon.graph`) is bipartite between motion nodes and state nodes, as
in the paper: object-state and assembly-state nodes point into motion nodes (inputs) and
motion nodes point to them (outputs). There is one motion node per functional unit, because
the paper lets motion nodes with equal attributes appear in several places.

A FOON read from a file may hold a unit's observations undecoded (a zero-argument callable
that returns them, see :mod:`foon_drake.foon.jsonformat`): they are decoded on first use, so
loading a large FOON to retrieve a plan does not build every observation of every unit.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from functools import cached_property

import networkx as nx

from foon_drake.foon.gcpause import paused_gc
from foon_drake.foon.model import AssemblyState, FunctionalUnit, ObjectState, Observation

Observations = frozenset[Observation]
# What a FOON stores per unit: its observations, or a decoder returning them (lazy loading).
Stored = Observations | Callable[[], Observations]


def _decoded(stored: Stored) -> Observations:
    return stored if isinstance(stored, frozenset) else stored()


class Foon:
    """An immutable FOON value. Build one with :func:`merge` or :meth:`from_units`."""

    def __init__(self, units: Mapping[FunctionalUnit, Iterable[Observation]] | None = None):
        self._units: dict[FunctionalUnit, Stored] = {
            unit: frozenset(obs) for unit, obs in (units or {}).items()
        }

    @classmethod
    def _stored(cls, units: dict[FunctionalUnit, Stored]) -> Foon:
        """A FOON over ``units`` as given (taken over, not copied): observations or decoders."""
        foon = cls.__new__(cls)
        foon._units = units
        return foon

    @classmethod
    def from_units(
        cls, units: Iterable[FunctionalUnit], observations: Iterable[Observation] = ()
    ) -> Foon:
        obs = frozenset(observations)
        return cls({unit: obs for unit in units})

    # -- the value ---------------------------------------------------------------------------
    @property
    def units(self) -> tuple[FunctionalUnit, ...]:
        """Units in insertion order (first demonstration first)."""
        return tuple(self._units)

    def observations(self, unit: FunctionalUnit) -> Observations:
        stored = self._units[unit]
        if not isinstance(stored, frozenset):
            stored = self._units[unit] = stored()
        return stored

    def sources(self, unit: FunctionalUnit) -> list[str]:
        """``demo#step`` strings, sorted: the unit's provenance in one line."""
        return sorted({f"{o.demo}#{o.step}" for o in self.observations(unit)})

    def items(self) -> Iterator[tuple[FunctionalUnit, Observations]]:
        """``(unit, observations)`` in unit order."""
        self._decode_all()
        return iter(self._units.items())  # type: ignore[arg-type]

    def _decode_all(self) -> None:
        units = self._units
        if not all(isinstance(stored, frozenset) for stored in units.values()):
            with paused_gc():
                for unit, stored in units.items():
                    if not isinstance(stored, frozenset):
                        units[unit] = stored()

    def __len__(self) -> int:
        return len(self._units)

    def __iter__(self):
        return iter(self._units)

    def __contains__(self, unit: object) -> bool:
        return unit in self._units

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Foon) or self._units.keys() != other._units.keys():
            return False
        return all(self.observations(u) == other.observations(u) for u in self._units)

    def __hash__(self) -> int:
        return hash(frozenset(self.items()))

    def __repr__(self) -> str:
        c = self.counts()
        return (
            f"Foon({c['functional_units']} units, {c['object_state_nodes']} object states, "
            f"{c['assembly_state_nodes']} assembly states)"
        )

    # -- derived views -----------------------------------------------------------------------
    @cached_property
    def object_states(self) -> frozenset[ObjectState]:
        return frozenset(n for u in self._units for n in (*u.inputs, *u.outputs))

    @cached_property
    def assembly_states(self) -> frozenset[AssemblyState]:
        return frozenset(s for _, obs in self.items() for o in obs for s in (o.before, o.after))

    @cached_property
    def producers(self) -> dict[ObjectState, tuple[FunctionalUnit, ...]]:
        """Object state -> units that output it (in unit order)."""
        index: dict[ObjectState, list[FunctionalUnit]] = {}
        for unit in self._units:
            for node in unit.outputs:
                index.setdefault(node, []).append(unit)
        return {node: tuple(units) for node, units in index.items()}

    @cached_property
    def consumers(self) -> dict[ObjectState, tuple[FunctionalUnit, ...]]:
        """Object state -> units that take it as input (in unit order)."""
        index: dict[ObjectState, list[FunctionalUnit]] = {}
        for unit in self._units:
            for node in unit.inputs:
                index.setdefault(node, []).append(unit)
        return {node: tuple(units) for node, units in index.items()}

    def counts(self) -> dict[str, int]:
        """Node and unit counts as the paper's Table I reports them."""
        return {
            "object_state_nodes": len(self.object_states),
            "assembly_state_nodes": len(self.assembly_states),
            "motion_nodes": len(self._units),
            "functional_units": len(self._units),
        }

    @cached_property
    def graph(self) -> nx.DiGraph:
        """The bipartite networkx graph (node ids: ``("O", state)``, ``("A", state)``,
        ``("M", index)``); node attribute ``kind`` is ``object``/``assembly``/``motion``."""
        g = nx.DiGraph()
        for index, (unit, obs) in enumerate(self.items()):
            m = ("M", index)
            g.add_node(m, kind="motion", unit=unit, label=unit.motion.label)
            for node in unit.inputs:
                g.add_node(("O", node), kind="object", label=node.label)
                g.add_edge(("O", node), m)
            for node in unit.outputs:
                g.add_node(("O", node), kind="object", label=node.label)
                g.add_edge(m, ("O", node))
            for o in obs:
                for state, into in ((o.before, True), (o.after, False)):
                    a = ("A", state)
                    g.add_node(a, kind="assembly", label=state.label)
                    if into:
                        g.add_edge(a, m)
                    else:
                        g.add_edge(m, a)
        return g


def merge(*foons: Foon) -> Foon:
    """Algorithm 1: the union of the units; observations of equal units are pooled.

    O(total units) with hashing; the result does not depend on the order of the arguments
    (as a value: ``==``), and ``merge(f, f) == f``. A unit found in one input only keeps its
    stored observations as they are (still undecoded, if they were).
    """
    with paused_gc():
        pooled: dict[FunctionalUnit, Stored] = {}
        more: dict[FunctionalUnit, list[Stored]] = {}
        for foon in foons:
            for unit, stored in foon._units.items():
                if unit in pooled:
                    more.setdefault(unit, []).append(stored)
                else:
                    pooled[unit] = stored
        for unit, others in more.items():
            union = set(_decoded(pooled[unit]))
            for stored in others:
                union.update(_decoded(stored))
            pooled[unit] = frozenset(union)
    return Foon._stored(pooled)
