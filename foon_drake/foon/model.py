"""The assembly FOON data model: nodes, motions, functional units (paper section II.A).

Every value here is immutable and hashable, so nodes and units can be set members and dict
keys; that is what makes merging (Algorithm 1) a hash lookup instead of a pairwise scan.

Conventions
-----------
* A *component* is the tuple of part types stacked at one place, **bottom to top**:
  ``("O1", "O2")`` is O2 standing on O1 (the paper writes that "O2O1", top first).
* A *location* is ``"stock"`` or a grid cell ``"G1"`` ... ``"G9"``.
* An :class:`ObjectState` is a component at a location; all stock copies of a part type share
  one node (``("O3",) @ stock``).
* An :class:`AssemblyState` is the content of the whole grid (cell -> component). It records
  where the assembly stands before and after a unit; it is *not* part of a unit's identity
  (README, "Nodes and units": with it, stage 2 would have 17 units, not 16).
"""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from foon_drake.limits import MAX_STACK_HEIGHT

STOCK = "stock"
# The paper's workcell (plans/workcell.yaml); another workcell's names come from its file as a
# Vocabulary (foon_drake.workcell.layout.Workcell.vocabulary).
PARTS: tuple[str, ...] = ("O1", "O2", "O3", "O4", "O5")
CELLS: tuple[str, ...] = tuple(f"G{i}" for i in range(1, 10))
LOCATIONS: tuple[str, ...] = (STOCK, *CELLS)

Component = tuple[str, ...]

# a part type's name: an identifier ("-" names an instance in recordings, "," and "@" are the
# labels' separators)
PART_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
CELL_NAME = re.compile(r"^G[1-9][0-9]*$")  # G1 .. Gn, numbered as docs/workcell.md says


def names_text(names: Sequence[str]) -> str:
    """``O1-O5`` for a numbered run of names, else the names separated by commas."""
    m = [re.fullmatch(r"([A-Za-z_]+)([1-9][0-9]*)", n) for n in names]
    if len(names) > 2 and all(m) and len({x.group(1) for x in m}) == 1:
        numbers = [int(x.group(2)) for x in m]
        if numbers == list(range(numbers[0], numbers[0] + len(numbers))):
            return f"{names[0]}-{names[-1]}"
    return ", ".join(names)


@dataclass(frozen=True)
class Vocabulary:
    """The names the task level accepts, from one workcell: its part types, its grid cells
    (G1..Gn in the documented order) and how many parts a stack may hold. Demonstrations,
    goals and FOON files naming anything else are refused, naming it and the workcell."""

    parts: tuple[str, ...] = PARTS
    cells: tuple[str, ...] = CELLS
    max_height: int = MAX_STACK_HEIGHT
    workcell: str = field(default="plans/workcell.yaml", compare=False)  # named in messages

    def __post_init__(self) -> None:
        bad = [p for p in self.parts if not PART_NAME.match(p)]
        if bad or not self.parts:
            raise ValueError(f"part type names must be identifiers, got {bad or 'none'}")
        if STOCK in self.cells or not self.cells:
            raise ValueError("a grid needs cells, none named 'stock'")

    @property
    def locations(self) -> tuple[str, ...]:
        return (STOCK, *self.cells)

    def parts_text(self) -> str:
        return names_text(self.parts)

    def cells_text(self) -> str:
        return names_text(self.cells)

    def where(self) -> str:
        """`` in plans/workcell_bricks.yaml`` for a message; nothing for the paper's names."""
        return "" if self == PAPER else f" in {self.workcell}"


PAPER = Vocabulary()


def paper_name(component: Component) -> str:
    """The paper's spelling of a component, top part first: ``("O1","O2")`` -> ``"O2O1"``."""
    return "".join(reversed(component))


class Action(enum.StrEnum):
    """The observed manipulations a demonstration can contain."""

    PICK_PLACE = "pick_place"  # one part from the stock onto a cell
    MOVE = "move"  # the whole component standing at a cell
    MOVE_TOP = "move_top"  # only the top part of a cell's stack
    SWITCH = "switch"  # swap the top two parts of a stack (both arms)


class ManipulationKind(enum.StrEnum):
    """The paper's three manipulation classes (section II.B)."""

    SINGLE_ARM_SINGLE_PART = "single-arm-single-part"
    SINGLE_ARM_MULTI_PARTS = "single-arm-multi-parts"
    DUAL_ARM_SINGLE_COMPONENT = "dual-arm-single-component"


@dataclass(frozen=True, order=True, slots=True)
class ObjectState:
    """A part or component in one place: an object-state node of the FOON."""

    component: Component
    location: str

    @property
    def label(self) -> str:
        """Compact, unambiguous text: ``O1,O2@G5`` (bottom to top)."""
        return f"{','.join(self.component)}@{self.location}"

    @property
    def paper_label(self) -> str:
        """The paper's style: ``O2O1 at G5``."""
        return f"{paper_name(self.component)} at {self.location}"

    @property
    def in_stock(self) -> bool:
        return self.location == STOCK

    @classmethod
    def parse(cls, text: str) -> ObjectState:
        """Inverse of :attr:`label`."""
        comp, sep, loc = text.partition("@")
        if not sep or not comp or not (loc == STOCK or CELL_NAME.match(loc)):
            raise ValueError(f"not an object state label: {text!r}")
        parts = tuple(comp.split(","))
        if not all(PART_NAME.match(p) for p in parts):
            raise ValueError(f"not an object state label: {text!r}")
        return cls(parts, loc)


@dataclass(frozen=True, order=True, slots=True)
class AssemblyState:
    """The state of the whole assembly zone: which component stands on which cell.

    Stored as a sorted tuple of ``(cell, component)`` pairs with empty cells left out, so two
    equal grids are equal values.
    """

    cells: tuple[tuple[str, Component], ...] = ()

    @classmethod
    def from_mapping(cls, grid: Mapping[str, Iterable[str]]) -> AssemblyState:
        items = tuple(sorted((c, tuple(s)) for c, s in grid.items() if tuple(s)))
        return cls(items)

    def as_dict(self) -> dict[str, Component]:
        return dict(self.cells)

    def object_states(self) -> frozenset[ObjectState]:
        """One object-state node per occupied cell: the goal decomposition of retrieval."""
        return frozenset(ObjectState(comp, cell) for cell, comp in self.cells)

    def part_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for _, comp in self.cells:
            for part in comp:
                counts[part] = counts.get(part, 0) + 1
        return counts

    @property
    def label(self) -> str:
        if not self.cells:
            return "empty grid"
        return " ".join(f"{cell}:{','.join(comp)}" for cell, comp in self.cells)


@dataclass(frozen=True, order=True, slots=True)
class Motion:
    """A motion node: the manipulation and its attributes.

    ``parts`` is what moves (bottom to top); for ``switch`` it is the two parts swapped, as
    they stood before (lower, upper). ``onto`` is the component the moved parts are put on
    (empty tuple: an empty cell); for ``switch`` it is the rest of the stack below them.
    """

    action: Action
    parts: Component
    source: str
    target: str
    onto: Component = ()

    @property
    def kind(self) -> ManipulationKind:
        if self.action is Action.SWITCH:
            return ManipulationKind.DUAL_ARM_SINGLE_COMPONENT
        if self.action is Action.MOVE and len(self.parts) > 1:
            return ManipulationKind.SINGLE_ARM_MULTI_PARTS
        return ManipulationKind.SINGLE_ARM_SINGLE_PART

    @property
    def onto_stack(self) -> bool:
        return bool(self.onto) and self.action is not Action.SWITCH

    @property
    def label(self) -> str:
        what = ",".join(self.parts)
        if self.action is Action.SWITCH:
            return f"switch {what} at {self.source}"
        onto = f" onto {','.join(self.onto)}" if self.onto else ""
        return f"{self.action.value} {what} {self.source}->{self.target}{onto}"

    @property
    def paper_label(self) -> str:
        if self.action is Action.SWITCH:
            return f"switch {paper_name(self.parts)} at {self.source}"
        verb = {"pick_place": "pick-place", "move": "move", "move_top": "move top"}[self.action]
        return f"{verb} {paper_name(self.parts)}\n{self.source} -> {self.target}"


@dataclass(frozen=True, slots=True)
class FunctionalUnit:
    """Input nodes, one motion node, output nodes: the FOON's minimum learning unit.

    Two units are equal iff their input set, output set and motion are equal (Algorithm 1).
    The hash is computed once (merging and indexing hash each unit many times); the sort key
    is built on first use.
    """

    inputs: frozenset[ObjectState]
    motion: Motion
    outputs: frozenset[ObjectState]
    _hash: int = field(init=False, repr=False, compare=False)
    _key: tuple | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hash", hash((self.inputs, self.motion, self.outputs)))

    def __hash__(self) -> int:
        return self._hash

    def __reduce__(self):
        # Rebuild on unpickling: a hash of strings is only valid in the process that made it.
        return (FunctionalUnit, (self.inputs, self.motion, self.outputs))

    @property
    def key(self) -> tuple:
        """A total order on units (used for deterministic output and tie-breaking): motion,
        then sorted inputs, then sorted outputs - the order of the fields, as plain tuples
        of strings so that comparing two keys runs no Python code."""
        key = self._key
        if key is None:
            m = self.motion
            key = (
                (m.action.value, m.parts, m.source, m.target, m.onto),
                tuple(sorted((n.component, n.location) for n in self.inputs)),
                tuple(sorted((n.component, n.location) for n in self.outputs)),
            )
            object.__setattr__(self, "_key", key)
        return key

    def __lt__(self, other: FunctionalUnit) -> bool:
        return self.key < other.key

    @property
    def label(self) -> str:
        """One line that identifies the unit: ``inputs -> motion -> outputs``."""
        ins = " + ".join(n.label for n in sorted(self.inputs))
        outs = " + ".join(n.label for n in sorted(self.outputs))
        return f"{ins} -[{self.motion.label}]-> {outs}"

    @property
    def grid_inputs(self) -> tuple[ObjectState, ...]:
        return tuple(n for n in sorted(self.inputs) if not n.in_stock)


# -- building many values at once ---------------------------------------------------------------
# The JSON reader's fast path builds one Motion and one FunctionalUnit per unit of a file
# (100,000 for a large universal FOON). A frozen dataclass's __init__ sets each field through
# ``object.__setattr__``, which looks the slot up by name every time; these set the slots
# through their descriptors, found once. Same values as the constructors (tested).
_new = object.__new__
_MOTION_SLOTS = tuple(Motion.__dict__[f].__set__ for f in Motion.__slots__)
_UNIT_SLOTS = tuple(
    FunctionalUnit.__dict__[f].__set__ for f in ("inputs", "motion", "outputs", "_hash", "_key")
)


def make_motion(
    action: Action, parts: Component, source: str, target: str, onto: Component
) -> Motion:
    """``Motion(action, parts, source, target, onto)``, built faster (see above)."""
    set_action, set_parts, set_source, set_target, set_onto = _MOTION_SLOTS
    motion = _new(Motion)
    set_action(motion, action)
    set_parts(motion, parts)
    set_source(motion, source)
    set_target(motion, target)
    set_onto(motion, onto)
    return motion


def make_unit(
    inputs: frozenset[ObjectState], motion: Motion, outputs: frozenset[ObjectState]
) -> FunctionalUnit:
    """``FunctionalUnit(inputs, motion, outputs)``, built faster (see above): the same hash,
    the sort key not yet built."""
    set_inputs, set_motion, set_outputs, set_hash, set_key = _UNIT_SLOTS
    unit = _new(FunctionalUnit)
    set_inputs(unit, inputs)
    set_motion(unit, motion)
    set_outputs(unit, outputs)
    set_hash(unit, hash((inputs, motion, outputs)))
    set_key(unit, None)
    return unit


@dataclass(frozen=True, order=True, slots=True)
class Observation:
    """Where a unit was seen: a demonstration, the step number (1-based) and the grid around it."""

    demo: str
    step: int
    before: AssemblyState
    after: AssemblyState
