"""Where the repository's data folders (``plans/``, ``models/``) are.

The package is installed from the checkout (``pip install -e .``), so the data sits beside
the ``foon_drake`` folder. ``FOON_DRAKE_HOME`` overrides that (a folder holding ``plans/``
and ``models/``); the current directory is the last resort.
"""

from __future__ import annotations

import os
from pathlib import Path


def repo_root() -> Path:
    env = os.environ.get("FOON_DRAKE_HOME")
    candidates = [Path(env)] if env else []
    candidates += [Path(__file__).resolve().parent.parent, Path.cwd()]
    for path in candidates:
        if (path / "plans").is_dir():
            return path
    raise FileNotFoundError(
        "cannot find the foon-drake data folder 'plans/'; install from the checkout with "
        "'pip install -e .' or set FOON_DRAKE_HOME"
    )


def plans_dir() -> Path:
    return repo_root() / "plans"


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/foon-drake`` (``~/.cache/foon-drake``): where the measurement cache
    and the trajectory store live by default."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "foon-drake"
