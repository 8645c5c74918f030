"""Content digests: SHA-256 over a canonical JSON of a value, and of the code that plans.

Used by the measurement cache (foon_drake/measure/cache.py) and the trajectory store
(foon_drake/motion/store.py): equal contents give equal keys, any change of the content or
of the planning code gives another key. Drake-free.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import math
from collections.abc import Mapping, Sequence, Set
from pathlib import Path
from typing import Any


def canonical(value: Any) -> Any:
    """``value`` as plain JSON data, the same for equal contents: dataclasses by field
    (private ones left out), mappings with sorted string keys, sets
    sorted, enums by value, floats by ``repr`` (exact, and finite or not)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: canonical(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not f.name.startswith("_")
        }
    if isinstance(value, enum.Enum):
        return canonical(value.value)
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return repr(value) if not math.isfinite(value) else value
    if isinstance(value, Mapping):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, Set):
        return sorted((canonical(v) for v in value), key=lambda v: json.dumps(v, sort_keys=True))
    if isinstance(value, Sequence):
        return [canonical(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return canonical(value.tolist())
    raise TypeError(f"cannot make a cache key of {type(value).__name__}")


def digest(value: Any) -> str:
    text = json.dumps(canonical(value), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# What a planned result depends on besides its inputs: the motion level (every room), the
# workcell code, the TIMED.json types, the shared limits and settings loader, and the model.
PLANNING_CODE = ("motion", "workcell", "timed", "limits.py", "settings.py")


def code_digest(package: Path | None = None, model: Path | None = None) -> str:
    """:func:`files_digest` of this package and model, read once per process (the code a
    process runs does not change under it), or of the ``package`` and ``model`` given."""
    if package is None and model is None:
        return _running_code_digest()
    return files_digest(package, model)


@functools.cache
def _running_code_digest() -> str:
    return files_digest(None, None)


def files_digest(package: Path | None = None, model: Path | None = None) -> str:
    """SHA-256 over the files that decide a measurement: :data:`PLANNING_CODE` of the
    package (every ``.py`` file in those folders and their sub-folders: the motion level's
    rooms included) and every file of the robot model (path and bytes of each, in sorted
    order)."""
    from foon_drake.paths import repo_root

    package = package or Path(__file__).resolve().parent
    model = model or repo_root() / "models" / "yumi"
    files = []
    for name in PLANNING_CODE:
        where = package / name
        files += [where] if where.is_file() else sorted(where.rglob("*.py"))
    files += sorted(p for p in model.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    h = hashlib.sha256()
    for f in files:
        name = f.relative_to(package if f.is_relative_to(package) else model.parent).as_posix()
        h.update(name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()
