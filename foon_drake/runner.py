"""Run a job on many work items in long-lived workers: in this process, in a local pool of
processes, or on Ray actors (docs/motion.md, "Measuring on many cores or a cluster").

The job is pluggable: a picklable *factory* (a module-level function, a
``functools.partial`` of one, or an instance of a module-level class) is called once in every
worker and returns the function that runs one item there.  So each worker pays for its
set-up (a planning scene, a physics plant) once and then runs many items; the runner knows
nothing of what an item is.  :func:`run_items` yields ``(index, result)`` the moment each
item finishes, in whatever order they finish: the caller stores each result as it arrives
(a cache entry) and puts them back in item order itself.

A worker that dies (a crash, the OOM killer, a node lost) has its item run again by another
worker, up to ``max_attempts`` times an item; an exception raised by the job is not retried
(it is the same on every worker) and comes back to the caller as it is.

Workers ignore Ctrl-C; the caller's process handles it, stops the workers and exits.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from foon_drake.errors import FoonError, InputError
from foon_drake.interrupts import raise_if_interrupted

__all__ = [
    "JobFactory",
    "LocalPool",
    "RayCluster",
    "Serial",
    "WorkerLost",
    "init_ray",
    "ray_available",
    "require_ray",
    "run_items",
    "start_local_ray",
]

Job = Callable[[Any], Any]
JobFactory = Callable[[], Job]  # picklable; called once per worker

MAX_ATTEMPTS = 3  # runs of one item on workers that died before it is given up
POLL_SECONDS = 0.25  # how often a waiting driver looks for Ctrl-C


class WorkerLost(FoonError):
    """An item whose workers died ``max_attempts`` times (a job that kills its process)."""


@dataclass(frozen=True)
class Serial:
    """The items one after another in this process (one job built)."""


@dataclass(frozen=True)
class LocalPool:
    """``workers`` processes on this machine, each builds the job once."""

    workers: int


@dataclass(frozen=True)
class RayCluster:
    """Ray actors, one per CPU of the cluster (or ``actors``), each builds the job once.

    ``address``: ``auto`` (a cluster started on this machine with ``ray start``, or
    ``RAY_ADDRESS``; without one a local instance with ``num_cpus`` CPUs is started for
    this run) or a cluster's address (``HOST:PORT``, ``ray://HOST:PORT``).  When Ray is
    already initialised in this process (a test) that instance is used."""

    address: str = "auto"
    actors: int | None = None
    num_cpus: int | None = None


Backend = Serial | LocalPool | RayCluster


def run_items(
    factory: JobFactory,
    items: Sequence[Any],
    backend: Backend,
    *,
    max_attempts: int = MAX_ATTEMPTS,
) -> Iterator[tuple[int, Any]]:
    """``(index, factory()(items[index]))`` for every item, as each finishes.

    A generator: close it (``contextlib.closing``) to stop the workers early."""
    if isinstance(backend, Serial):
        run = _serial(factory, items)
    elif isinstance(backend, LocalPool):
        run = _local_pool(factory, items, backend.workers, max_attempts)
    elif isinstance(backend, RayCluster):
        run = _ray(factory, items, backend, max_attempts)
    else:
        raise TypeError(f"not a backend: {backend!r}")
    if items:  # no workers started for nothing
        yield from run


def _serial(factory: JobFactory, items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    job = factory()
    for i, item in enumerate(items):
        raise_if_interrupted()
        yield i, job(item)


# ---- a local pool of processes ------------------------------------------------------------

_JOB: Job | None = None  # the job of this worker process (set by _init_process)


def _init_process(factory: JobFactory) -> None:
    """Process-pool initializer: ignore Ctrl-C (the driver handles it), build the job."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    global _JOB
    _JOB = factory()


def _run_in_process(item: Any) -> Any:
    assert _JOB is not None
    return _JOB(item)


def _local_pool(
    factory: JobFactory, items: Sequence[Any], workers: int, max_attempts: int
) -> Iterator[tuple[int, Any]]:
    """Every item submitted to a pool of ``workers`` processes.  A process that dies breaks
    the whole pool (``BrokenProcessPool`` for every pending item, without saying whose
    process died): a new pool runs the unfinished items, up to ``max_attempts`` pools."""
    todo = list(range(len(items)))
    for _attempt in range(max_attempts):
        pool = ProcessPoolExecutor(
            min(workers, len(todo)), initializer=_init_process, initargs=(factory,)
        )
        try:
            pending = {pool.submit(_run_in_process, items[i]): i for i in todo}
            broken = False
            while pending and not broken:
                raise_if_interrupted()
                done, _ = wait(pending, timeout=POLL_SECONDS, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    i = pending.pop(future)
                    todo.remove(i)
                    yield i, result
        except BaseException:  # Ctrl-C, or the caller stopped: do not wait for the items
            _kill_processes(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        if not todo:
            return
    raise WorkerLost(
        f"{len(todo)} item(s) not finished: their worker processes died {max_attempts} times"
    )


def _kill_processes(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's processes (their items are lost anyway), so that shutting it down
    does not wait for the items in flight: ProcessPoolExecutor has no public way before
    Python 3.14 (``terminate_workers``)."""
    terminate = getattr(pool, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            process.kill()


# ---- Ray ----------------------------------------------------------------------------------


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def require_ray() -> None:
    """InputError (one line, exit 2) when Ray is not installed."""
    if not ray_available():
        raise InputError("--ray needs Ray, which is not installed: pip install 'foon-drake[ray]'")


def quiet_ray_environment() -> dict[str, str]:
    """Environment for a Ray instance started here: no usage statistics (and no prompt
    about them)."""
    return {"RAY_USAGE_STATS_ENABLED": "0"}


_QUIET = {
    "include_dashboard": False,
    "logging_level": logging.ERROR,
    "log_to_driver": False,  # the workers' output stays in Ray's session logs
    "configure_logging": True,
}


def start_local_ray(num_cpus: int | None = None) -> None:
    """A new local Ray instance for this process, quiet, with ``num_cpus`` CPUs (default
    all).  Ray 2.61 binds its servers on every interface whatever address it is given
    (docs/motion.md, "Ray"); its own token authentication guards them."""
    import ray

    for key, value in quiet_ray_environment().items():
        os.environ.setdefault(key, value)
    ray.init(num_cpus=num_cpus or os.cpu_count() or 1, **_QUIET)


def init_ray(address: str = "auto", num_cpus: int | None = None) -> bool:
    """Connect to (``address``) or start (``auto`` without a cluster) a Ray instance, quiet;
    True when this call initialised Ray (so the caller shuts it down)."""
    import ray

    if ray.is_initialized():
        return False
    for key, value in quiet_ray_environment().items():
        os.environ.setdefault(key, value)
    try:
        if address != "auto" or os.environ.get("RAY_ADDRESS"):
            ray.init(address=None if address == "auto" else address, **_QUIET)
            return True
        try:  # a cluster started on this machine with `ray start --head`
            ray.init(address="auto", **_QUIET)
        except ConnectionError:  # none: a local instance for this run
            start_local_ray(num_cpus)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise InputError(f"--ray {address}: cannot connect to a Ray cluster ({exc})") from None
    return True


class _Actor:
    """A Ray actor: builds the job once, then runs items on it."""

    def __init__(self, factory: JobFactory):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        self.job = factory()

    def run(self, item: Any) -> Any:
        return self.job(item)

    def pid(self) -> int:
        return os.getpid()


def _ray(
    factory: JobFactory, items: Sequence[Any], backend: RayCluster, max_attempts: int
) -> Iterator[tuple[int, Any]]:
    """One item in flight per actor; a finished actor gets the next item.  An actor that
    dies (``RayActorError``) is dropped and its item goes to the front of the queue, for an
    idle actor or a new one (so the number of actors stays)."""
    import ray
    from ray.exceptions import RayActorError, RayTaskError

    started = init_ray(backend.address, backend.num_cpus)
    actor_class = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_Actor)
    actors: list[Any] = []
    try:
        factory_ref = ray.put(factory)
        n_actors = backend.actors or max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = deque(range(len(items)))
        attempts = [0] * len(items)
        flying: dict[Any, tuple[Any, int]] = {}  # object ref -> (actor, item index)
        idle: list[Any] = []

        def give(actor) -> None:
            if not queue:
                idle.append(actor)
                return
            i = queue.popleft()
            attempts[i] += 1
            flying[actor.run.remote(items[i])] = (actor, i)

        def new_actor() -> Any:
            actors.append(actor_class.remote(factory_ref))
            return actors[-1]

        for _ in range(min(n_actors, len(items))):
            give(new_actor())
        while flying:
            raise_if_interrupted()
            ready, _ = ray.wait(list(flying), num_returns=1, timeout=POLL_SECONDS)
            for ref in ready:
                actor, i = flying.pop(ref)
                try:
                    result = ray.get(ref)
                except RayTaskError as exc:  # the job raised: the same on any worker
                    raise exc.as_instanceof_cause() from None
                except RayActorError as exc:  # the worker died: its item to another one
                    if attempts[i] >= max_attempts:
                        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                        raise WorkerLost(
                            f"item {i}: its worker died {attempts[i]} times ({first})"
                        ) from None
                    queue.appendleft(i)
                    actors.remove(actor)
                    with contextlib.suppress(Exception):
                        ray.kill(actor)
                    give(idle.pop() if idle else new_actor())
                    continue
                give(actor)
                yield i, result
    finally:
        for actor in actors:
            with contextlib.suppress(Exception):
                ray.kill(actor)
        if started:
            ray.shutdown()
