"""The measurement cache of ``foon-drake measure``: one small JSON file per measured unit.

A unit's result (valid or not, duration, reason, planning seconds, the chosen candidate) is
stored under a content key, SHA-256 over a canonical JSON of everything its one-step plan
depends on:

* the unit: its label (inputs -> motion -> outputs) and the grid before and after the step
  (:func:`foon_drake.measure.units.unit_step`);
* the workcell as parsed (every value of the layout file, not its name, comments or layout);
* the motion settings as loaded (``plans/motion.yaml`` with its defaults filled in);
* the taught via-points as loaded;
* the package version, :data:`CACHE_FORMAT` and a digest of the code and model that plan
  (:func:`foon_drake.digests.code_digest`: every file of foon_drake/motion with its rooms,
  foon_drake/workcell, foon_drake/timed, the shared limits and settings, and models/yumi): a
  change of the planner between two releases must not return results of the old one.

Beside the entries, other documents of a unit can be stored under a key
(:meth:`MeasureCache.put_doc`, ``DIR/<kind>/<key[:2]>/<key>.json``): the TIMED.json of its
one-step plan (``timed``, under the unit's key) and the physics trials of ``measure
--trials`` (``trials``, under a key of their own: foon_drake/measure/trials.py).

Change any of them and every key changes; merge another demonstration into the FOON and the
old units keep their keys, so only the new ones are planned.  Each entry is written
atomically the moment its unit has been measured, so a run killed at any point loses at most
the unit in flight, and the next run continues where it stopped.  An entry that cannot be
read or does not hold what it should (a truncated file, a different key) is ignored: the
unit is measured again and the entry replaced.

Default folder: ``$XDG_CACHE_HOME/foon-drake/measure`` (``~/.cache/foon-drake/measure``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from foon_drake.atomic import write_text_atomic
from foon_drake.digests import code_digest, digest
from foon_drake.errors import FoonError
from foon_drake.paths import user_cache_dir

CACHE_FORMAT = 2  # bump when what an entry means or how a key is made changes
MAX_ENTRY_BYTES = 64_000  # an entry is a few hundred bytes; anything larger is not ours


def default_cache_dir() -> Path:
    return user_cache_dir() / "measure"


def context_digest(layout: Any, config: Any, taught: Sequence[Any]) -> str:
    """The part of every key that is the same for all units of one run (the layout's
    ``source``, the file it was read from, left out: a copy elsewhere is the same workcell)."""
    from foon_drake import __version__

    if dataclasses.is_dataclass(layout) and hasattr(layout, "source"):
        layout = dataclasses.replace(layout, source="")

    return digest(
        {
            "format": CACHE_FORMAT,
            "version": __version__,
            "code": code_digest(),
            "layout": layout,
            "config": config,
            "taught": list(taught),
        }
    )


def unit_key(label: str, before: Mapping, after: Mapping, context: str) -> str:
    """The key of a unit (``FunctionalUnit.label``) planned from grid ``before`` to ``after``
    (its one-step plan, :func:`foon_drake.measure.units.unit_step`) in ``context``."""
    return digest({"context": context, "unit": label, "before": before, "after": after})


@dataclasses.dataclass(frozen=True)
class CachedResult:
    ok: bool
    duration: float | None
    reason: str | None
    planning_seconds: float
    chosen: str | None = None


class MeasureCache:
    """A folder of entries ``<key[:2]>/<key>.json``."""

    def __init__(self, directory: str | os.PathLike[str]):
        self.directory = Path(directory)
        self.hits = 0
        self.misses = 0
        self.write_failures = 0

    def path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> CachedResult | None:
        """The entry under ``key``, or None (missing, unreadable or not a valid entry)."""
        try:
            path = self.path(key)
            if path.stat().st_size > MAX_ENTRY_BYTES:
                return None
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):  # missing, unreadable, not UTF-8, not JSON
            return None
        result = _entry(doc, key)
        if result is not None:
            self.hits += 1
        return result

    def get_doc(self, kind: str, key: str, max_bytes: int = 4_000_000) -> dict | None:
        """A stored document of ``kind`` (a sub-folder: ``timed``, ``trials``) under ``key``,
        or None (missing, unreadable, too large, or stored under another key)."""
        try:
            path = self.directory / kind / key[:2] / f"{key}.json"
            if path.stat().st_size > max_bytes:
                return None
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get("format") != CACHE_FORMAT or doc.get("key") != key:
            return None
        body = doc.get("doc")
        return body if isinstance(body, dict) else None

    def put_doc(self, kind: str, key: str, body: dict) -> bool:
        """Store ``body`` atomically as ``kind/<key[:2]>/<key>.json``; False when it cannot
        be written (counted in ``write_failures``)."""
        doc = {"format": CACHE_FORMAT, "key": key, "doc": body}
        try:
            write_text_atomic(
                self.directory / kind / key[:2] / f"{key}.json",
                json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n",
            )
        except (OSError, FoonError, ValueError):
            self.write_failures += 1
            return False
        return True

    def get_timed(self, key: str) -> dict | None:
        """The TIMED.json document of the unit planned under ``key`` (``measure --trials``
        simulates it), or None; a stored document that does not parse is None too."""
        from foon_drake.errors import InputError
        from foon_drake.timed.reader import parse_timed

        doc = self.get_doc("timed", key)
        if doc is None:
            return None
        try:
            parse_timed(doc, str(self.directory))
        except InputError:
            return None
        return doc

    def put_timed(self, key: str, doc: dict) -> bool:
        return self.put_doc("timed", key, doc)

    def put(self, key: str, label: str, result: CachedResult) -> bool:
        """Store ``result`` atomically; False (and counted) when it cannot be written."""
        self.misses += 1
        doc = {
            "format": CACHE_FORMAT,
            "key": key,
            "unit": label,
            **dataclasses.asdict(result),
        }
        try:
            write_text_atomic(self.path(key), json.dumps(doc, indent=1, allow_nan=False) + "\n")
        except (OSError, FoonError, ValueError):
            self.write_failures += 1
            return False
        return True


def _entry(doc: Any, key: str) -> CachedResult | None:
    if not isinstance(doc, dict) or doc.get("format") != CACHE_FORMAT or doc.get("key") != key:
        return None
    ok, duration, reason = doc.get("ok"), doc.get("duration"), doc.get("reason")
    seconds, chosen = doc.get("planning_seconds"), doc.get("chosen")
    number = (int, float)
    if not isinstance(ok, bool) or not isinstance(seconds, number) or isinstance(seconds, bool):
        return None
    if ok and (
        not isinstance(duration, number)
        or isinstance(duration, bool)
        or not math.isfinite(duration)
        or duration <= 0
    ):
        return None
    if not ok and duration is not None:
        return None
    if reason is not None and not isinstance(reason, str):
        return None
    if chosen is not None and not isinstance(chosen, str):
        return None
    return CachedResult(ok, float(duration) if ok else None, reason, float(seconds), chosen)
