"""The task level: assembly FOONs from demonstrations, merging, weights and retrieval.

This package never imports pydrake, so it is fast to test and usable on its own.
"""

from foon_drake.foon.demo import (
    Demonstration,
    Goal,
    demonstrated_process,
    load_demonstration,
    load_goal,
    subgraph,
)
from foon_drake.foon.graph import Foon, merge
from foon_drake.foon.model import (
    STOCK,
    Action,
    AssemblyState,
    FunctionalUnit,
    ManipulationKind,
    Motion,
    ObjectState,
    Observation,
)

__all__ = [
    "STOCK",
    "Action",
    "AssemblyState",
    "Demonstration",
    "Foon",
    "FunctionalUnit",
    "Goal",
    "ManipulationKind",
    "Motion",
    "ObjectState",
    "Observation",
    "demonstrated_process",
    "load_demonstration",
    "load_goal",
    "merge",
    "subgraph",
]
