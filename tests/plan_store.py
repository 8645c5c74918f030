"""Plan once, share everywhere: the test session's store of planned results (issue 22).

Many tests need the same plans - the paper plans with both schedules, the component move,
the switch, the reference cases - and planning is what makes a Drake test slow. The session
fixture ``plan_store`` (tests/conftest.py) wraps :func:`foon_drake.motion.planner.plan_motions`
so that every call with the same arguments, in any test, any module and any pytest-xdist
worker, is planned once per test run and read back by the others.

A result is stored under a content key, SHA-256 over a canonical JSON of everything that
decides it (the way :mod:`foon_drake.measure.cache` keys a measured unit):

* every argument of ``plan_motions`` that can change what it plans, defaults filled in -
  task, steps (motion, grids), layout (every value, its file name included), goal,
  workers, the motion settings *as loaded* (``None`` becomes plans/motion.yaml, as
  ``plan_motions`` does), the taught via-points as loaded, initial cells, stop-at-failure
  and schedule. ``layout_path`` is only recorded in the result (TIMED.json's ``layout``):
  it is left out of the key and set on the copy read back, as ``plan_motions`` sets it;
* :func:`code_digest`: every file of the ``foon_drake`` package and of ``models/yumi``, so a
  changed planner, workcell or model never reads an old result.

Left out (:data:`UNKEYED`): ``progress`` (bars on stderr), ``scenes`` (planning scenes built
before; the planner keys them by content, so the result is the same as with fresh ones),
``source`` (named only by the InputError of an impossible step, and errors are not stored)
and ``store``: a call without a trajectory store is given the session's
(:meth:`PlanStore.trajectories`), so plans that are not the same still share their pieces.

Each entry is the pickled :class:`~foon_drake.timed.results.TimedPlan` as ``plan_motions``
returned it; every read unpickles a fresh copy, so no test sees another's changes to it. A
per-key lock file (``fcntl.flock``) makes a second process that asks for a plan in flight
wait for it rather than plan it again. An exception is never stored: the next call raises it
again. The folder is the session's temporary folder (shared by xdist workers), or
``$FOON_DRAKE_TEST_STORE`` to keep results between runs of an unchanged checkout.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import inspect
import pickle
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from foon_drake.atomic import write_bytes_atomic
from foon_drake.digests import digest

REPO = Path(__file__).resolve().parents[1]
STORE_FORMAT = 1  # bump when what an entry holds or how a key is made changes
ENV_FOLDER = "FOON_DRAKE_TEST_STORE"
# Arguments that cannot change a stored result: progress bars; scenes built before (keyed by
# their contents inside the planner); the ``source`` named by an InputError (an error is
# never stored); the trajectory store (its pieces are what planning them gives).
UNKEYED = ("progress", "scenes", "source", "store")


def code_digest(package: Path = REPO / "foon_drake", model: Path = REPO / "models" / "yumi") -> str:
    """SHA-256 over the path and bytes of every file of the package and the robot model."""
    h = hashlib.sha256()
    for root in (package, model):
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            if "__pycache__" in path.parts:
                continue
            h.update(str(path.relative_to(root.parent)).encode() + b"\0")
            h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def plan_key(code: str, **arguments: Any) -> str:
    """The key of one ``plan_motions`` call (``arguments`` by name, as it takes them)."""
    from foon_drake.motion.candidates.taught import load_taught
    from foon_drake.motion.config import MotionConfig

    args = dict(arguments)
    for name in UNKEYED:
        args.pop(name, None)
    if args.get("config") is None:
        args["config"] = MotionConfig()  # what plan_motions plans with
    if args.get("taught") is None:
        args["taught"] = load_taught()
    args["taught"] = list(args["taught"])
    args["steps"] = list(args["steps"])
    return digest({"format": STORE_FORMAT, "code": code, "arguments": args})


class PlanStore:
    """A folder of pickled results ``<key>.pickle``; counts what it planned and what it read."""

    def __init__(self, folder: Path, code: str):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.code = code
        self.planned = 0
        self.read = 0

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.pickle"

    @contextlib.contextmanager
    def _locked(self, key: str) -> Iterator[None]:
        with open(self.folder / f"{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def get_or_compute(self, key: str, compute: Callable[[], Any]) -> Any:
        """The result stored under ``key``, computed (and stored) first if there is none."""
        with self._locked(key):
            path = self.path(key)
            try:
                data = path.read_bytes()
            except FileNotFoundError:
                data = None
            if data is not None:
                with contextlib.suppress(Exception):  # a torn or foreign file: plan again
                    result = pickle.loads(data)
                    self.read += 1
                    return result
            result = compute()
            blob = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
            write_bytes_atomic(path, blob)
            self.planned += 1
            return pickle.loads(blob)  # a copy, as every later reader gets

    def trajectories(self, layout: Any, config: Any) -> Any:
        """The session's trajectory store (``<folder>/trajectories``) for this workcell and
        these settings: a plan that is not stored whole still reuses the pieces other plans
        of the session planned (the same plan as without them: tests/motion/test_store.py)."""
        from foon_drake.motion.config import MotionConfig
        from foon_drake.motion.segment.store import TrajectoryStore

        return TrajectoryStore(self.folder / "trajectories", layout, config or MotionConfig())

    def wrap(self, plan_motions: Callable[..., Any]) -> Callable[..., Any]:
        """``plan_motions`` through the store (same signature, same results)."""

        signature = inspect.signature(plan_motions)

        @functools.wraps(plan_motions)
        def stored(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()  # an argument left at its default keys as if given
            arguments = dict(bound.arguments)
            arguments["steps"] = list(arguments["steps"])
            # the one argument that is only recorded: the layout's name in TIMED.json, as
            # plan_motions records it (its ``layout_path or layout.source``)
            recorded = arguments["layout_path"] or arguments["layout"].source
            key = plan_key(self.code, **{**arguments, "layout_path": None})
            if arguments["store"] is None:  # the session's trajectory store: pieces shared too
                arguments["store"] = self.trajectories(arguments["layout"], arguments["config"])
            result = self.get_or_compute(key, lambda: plan_motions(**arguments))
            result.layout_path = recorded
            return result

        return stored
