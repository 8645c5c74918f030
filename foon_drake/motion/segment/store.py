"""The trajectory store: timed, checked pieces of motion kept under content keys and reused.

The paper's robot chose among trajectories taught once for its workcell; here every piece
the planner computes - a rest-to-rest segment of one op, a run fused through gripper
events - is stored under a SHA-256 key of everything that decides it, and any later plan
that needs the same piece reads it instead of planning it again (docs/motion.md, "The
trajectory store"):

* ``segment``: the planning world's contents (the blocks standing, with their poses, and
  the blocks each arm holds), the op (arm, kind, label, end configuration, the pairs allowed
  to touch, whether loose parts ride), the start configuration, and whether the joint-space
  line or the optimiser plans it;
* ``run``: the ops, worlds and start configurations of the run's pieces and a digest of
  each piece's segment;
* and for every key the context: the store's format, the package version, the code that
  plans (:func:`foon_drake.digests.code_digest`), the workcell and the motion settings.

A piece is a deterministic function of its key (the same inputs give the same segment, bit
for bit: the limits of a segment depend on nothing but the arm, its load, the world and
the settings - docs/motion.md, "ABB's Cartesian limits"), so a plan read from the store is
the plan planned without it; tests/motion/test_store.py plans cold and warm and compares
every sample. Entries are JSON (no pickles: a store folder can be shared without trusting
code in it), one file per piece, written atomically; an entry that cannot be read or does
not match its key is planned again and replaced.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from foon_drake.atomic import write_text_atomic
from foon_drake.digests import code_digest, digest
from foon_drake.errors import FoonError
from foon_drake.motion.candidates.ops import Op
from foon_drake.motion.candidates.situation import world_key
from foon_drake.motion.failure import Failure, FailureKind
from foon_drake.paths import user_cache_dir

STORE_FORMAT = 1  # bump when what an entry means or how a key is made changes
MAX_ENTRY_BYTES = 8_000_000  # a fused run is ~100 kB; anything larger is not ours


def default_store_dir() -> Path:
    """``$XDG_CACHE_HOME/foon-drake/trajectories`` (``~/.cache/foon-drake/trajectories``)."""
    return user_cache_dir() / "trajectories"


class TrajectoryStore:
    """A folder of pieces ``<kind>/<key[:2]>/<key>.json`` for one workcell and settings."""

    def __init__(self, directory: str | os.PathLike[str], layout: Any, config: Any):
        from dataclasses import replace

        from foon_drake import __version__

        self.directory = Path(directory)
        self.context = digest(
            {
                "format": STORE_FORMAT,
                "version": __version__,
                "code": code_digest(),
                "layout": replace(layout, source=""),  # a copy elsewhere is the same workcell
                "config": config,
            }
        )
        self.hits = 0
        self.misses = 0
        self.write_failures = 0

    def key(self, kind: str, parts: Any) -> str:
        return digest({"context": self.context, "kind": kind, "parts": parts})

    def _path(self, kind: str, key: str) -> Path:
        return self.directory / kind / key[:2] / f"{key}.json"

    def get(self, kind: str, key: str):
        """The stored Segment or Failure under ``key``, or None (missing, unreadable, too
        large, stored under another key or of another format)."""
        from foon_drake.motion.segment.segments import segment_from_json

        try:
            path = self._path(kind, key)
            if path.stat().st_size > MAX_ENTRY_BYTES:
                return None
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("format") != STORE_FORMAT or doc.get("key") != key:
                return None
            if "failure" in doc:
                value = Failure(FailureKind(doc["failure"]), str(doc["detail"]))
            else:
                value = segment_from_json(doc["segment"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None  # missing, not JSON, not ours: planned again and replaced
        self.hits += 1
        return value

    def put(self, kind: str, key: str, value) -> None:
        """Store a Segment or Failure atomically (a failure to write is counted, not raised:
        the plan does not need the store)."""
        from foon_drake.motion.segment.segments import segment_to_json

        self.misses += 1
        doc: dict[str, Any] = {"format": STORE_FORMAT, "key": key}
        if isinstance(value, Failure):
            doc.update(failure=value.kind.value, detail=value.detail)
        else:
            doc["segment"] = segment_to_json(value)
        try:
            text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
            write_text_atomic(self._path(kind, key), text + "\n")
        except (OSError, FoonError, ValueError):
            self.write_failures += 1

    def entries(self) -> int:
        """How many pieces the folder holds (every process's)."""
        return sum(1 for _ in self.directory.glob("*/*/*.json"))


def exact(values) -> list[float]:
    """A configuration as exact floats for a key (``repr`` round-trips)."""
    return [float(x) for x in np.asarray(values, float).reshape(-1)]


def op_piece(op: Op, q0: np.ndarray, as_line: bool | None = None) -> dict:
    """Everything that decides the segment of ``op`` from ``q0`` besides the workcell, the
    settings and the code (a ``segment`` key's parts; ``as_line`` None: the faster of the
    optimised path and the line, as a run's pieces are)."""
    return {
        "world": world_key(op.world.obstacles, op.world.held),
        "arm": op.arm,
        "kind": op.kind,
        "label": op.label,
        "q0": exact(q0),
        "q_end": exact(op.q_end),
        "allowed": sorted(sorted(pair) for pair in op.allowed),
        "carry": op.carry,
        "line": as_line,
    }
