"""The one runner: ``fn(task, threads) -> result`` mapped over tasks in this process, on a process
pool or on Ray, results in task order (docs/index.md, "Run folders, records and runners")."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol

from cobot_drill.errors import ConfigError, RunError
from cobot_drill.run import mujoco_log

TaskFn = Callable[[Any, int], Any]
Progress = Callable[[int, int], None]

#: At most this many workers per core (more only slows a 2-core machine down).
MAX_WORKERS_PER_CORE = 4

#: Environment variable: the threads one loop may step its arms' physics on (a positive integer;
#: unset: the process's cores). The process and Ray workers set it to 1 (one core each).
PHYSICS_THREADS_ENV = "COBOT_DRILL_PHYSICS_THREADS"


def cores() -> int:
    """CPU cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def max_workers() -> int:
    """The most workers allowed: :data:`MAX_WORKERS_PER_CORE` per usable core."""
    return MAX_WORKERS_PER_CORE * cores()


def physics_threads() -> int:
    """Threads a loop may step its physics on: :data:`PHYSICS_THREADS_ENV`, else :func:`cores`
    (ConfigError: not an integer >= 1)."""
    text = os.environ.get(PHYSICS_THREADS_ENV)
    if text is None:
        return cores()
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ConfigError(f"{PHYSICS_THREADS_ENV} = {text!r} must be an integer >= 1")
    return n


def _worker_init(log: str | None) -> None:
    """A pool worker: SIGINT ignored (the parent ends it), MuJoCo's log to ``log``, one thread."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    mujoco_log.route_mujoco_log(log)
    os.environ[PHYSICS_THREADS_ENV] = "1"


def _one_thread(fn: TaskFn, task: Any, threads: int) -> Any:
    """``fn(task, threads)`` with one physics thread (a Ray task has one CPU)."""
    os.environ[PHYSICS_THREADS_ENV] = "1"
    return fn(task, threads)


class Backend(Protocol):
    """Maps ``fn(task, threads)`` over tasks; results in task order."""

    name: str

    def map(self, fn: TaskFn, tasks: Sequence[Any], progress: Progress | None = None) -> list: ...


def _collect(results: Iterable[Any], n: int, progress: Progress | None) -> list:
    """The ``n`` results in the order they come, ``progress(done, n)`` after each."""
    out = []
    for r in results:
        out.append(r)
        if progress is not None:
            progress(len(out), n)
    return out


def _check_workers(workers: int, what: str = "workers") -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ConfigError(f"{what} = {workers!r} must be an integer >= 0 (0: all cores)")
    if workers > (limit := max_workers()):
        raise ConfigError(
            f"{what} = {workers} is more than {MAX_WORKERS_PER_CORE} per core ({limit} here)"
        )
    return workers or cores()


@dataclasses.dataclass(frozen=True)
class LocalBackend:
    """The tasks in order in this process; each may use ``threads`` threads (0: all cores)."""

    threads: int = 0
    name: str = "local"

    def map(self, fn: TaskFn, tasks: Sequence[Any], progress: Progress | None = None) -> list:
        n = _check_workers(self.threads, "threads")
        return _collect((fn(t, n) for t in tasks), len(tasks), progress)


@dataclasses.dataclass(frozen=True)
class ProcessBackend:
    """A local pool of ``workers`` processes (0: one per core), one thread per task."""

    workers: int = 0
    name: str = "process"

    def map(self, fn: TaskFn, tasks: Sequence[Any], progress: Progress | None = None) -> list:
        n = min(_check_workers(self.workers), max(1, len(tasks)))
        if n == 1 or len(tasks) <= 1:
            return LocalBackend(threads=1).map(fn, tasks, progress)
        ctx = multiprocessing.get_context("spawn")
        log = os.environ.get(mujoco_log.MUJOCO_LOG_ENV)  # the workers log where the run does
        pool = cf.ProcessPoolExecutor(
            max_workers=n, mp_context=ctx, initializer=_worker_init, initargs=(log,)
        )
        try:
            futs = {pool.submit(fn, t, 1): i for i, t in enumerate(tasks)}
            done = ((futs[f], f.result()) for f in cf.as_completed(futs))
            results = _collect(done, len(tasks), progress)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # a failed task or an interruption
            raise
        pool.shutdown(wait=True)
        return [r for _, r in sorted(results, key=lambda ir: ir[0])]


@dataclasses.dataclass(frozen=True)
class RayBackend:
    """One Ray task per task. ``address=None`` starts a local Ray with ``num_cpus`` CPUs (0: all
    cores); an address (``"auto"``, ``"ray://host:10001"``) joins an existing cluster."""

    address: str | None = None
    num_cpus: int = 0
    name: str = "ray"

    def map(self, fn: TaskFn, tasks: Sequence[Any], progress: Progress | None = None) -> list:
        try:
            import ray  # optional dependency (the "cluster" extra)
        except ImportError:
            raise ConfigError(
                "backend 'ray' needs the optional dependency ray: pip install -e '.[cluster]'"
            ) from None
        if not ray.is_initialized():
            if self.address is None:
                cpus = _check_workers(self.num_cpus, "num_cpus")
                kw = {"num_cpus": cpus, "include_dashboard": False}
            else:
                kw = {"address": self.address}
            try:
                ray.init(ignore_reinit_error=True, log_to_driver=False, **kw)
            except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ...
                raise RunError(f"could not start or reach Ray ({self.address}): {exc}") from None
        remote = ray.remote(num_cpus=1)(_one_thread)
        refs = [remote.remote(fn, t, 1) for t in tasks]
        return _collect((ray.get(ref) for ref in refs), len(tasks), progress)


BACKENDS = ("local", "process", "ray")


def make_backend(name: str = "local", workers: int = 0, address: str | None = None) -> Backend:
    """``local`` (``workers`` threads a task), ``process`` (processes) or ``ray`` (CPUs, or the
    cluster at ``address``); ConfigError: unknown backend, negative or oversubscribing workers."""
    _check_workers(workers)
    if name in ("local", "thread"):  # "thread": the earlier name of the local backend
        return LocalBackend(threads=workers)
    if name == "process":
        return ProcessBackend(workers=workers)
    if name == "ray":
        return RayBackend(address=address, num_cpus=workers)
    raise ConfigError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")


def chunks(items: Sequence[Any], size: int) -> list[tuple[Any, ...]]:
    """``items`` in consecutive chunks of at most ``size`` (an integer >= 1)."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ConfigError(f"chunk_size = {size!r} must be an integer >= 1")
    return [tuple(items[i : i + size]) for i in range(0, len(items), size)]
