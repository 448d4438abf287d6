"""Running analysis tasks in parallel with joblib, through crashed workers and hung tasks.

`run_tasks` yields each task's output as soon as it finishes, in whatever order tasks finish,
so the caller can store it at once. Backends: local loky processes (default) or a Dask
distributed cluster through joblib's Dask backend. With one job on the local backend tasks run
in this process. `run_chained` does the same for tasks that need another task's output (a warm
start needs the previous frame's path): each starts as soon as the one it needs is done, so no
worker waits for unrelated tasks to finish.

Failures. A Python exception inside a task becomes that task's `TaskFailure`; the others go on.
A worker process that dies (a segfault in PyBullet or OMPL, out of memory, or the watchdog below)
takes the whole parallel batch down with it, and joblib cannot say which task was to blame: the
tasks that may have been running are then run again one at a time, each in a fresh worker; the
one that kills its worker again is recorded as failed, and the rest continue in parallel.

Watchdog. In a local worker process each task arms a real-time alarm at its time budget plus
`grace(time_limit)`; SIGALRM's default action ends the process even while C++ code holds the
interpreter, so no task overruns its budget by more than the grace.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
import traceback
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from typing import Any

from joblib import Parallel, delayed, parallel_config
from joblib.externals.loky.process_executor import ProcessPoolExecutor

from ..errors import GeometryWarning, SoftfixError

BACKENDS = ("loky", "dask")

#: What a task is run as: a function and its positional arguments.
TaskCall = tuple[Callable[..., Any], tuple[Any, ...]]


def worker_count(jobs: int | None) -> int:
    """The number of worker processes for `--jobs` (None: all cores); SoftfixError below 1."""
    count = jobs if jobs is not None else (os.cpu_count() or 1)
    if count < 1:
        raise SoftfixError(f"--jobs {jobs}: must be >= 1")
    return count


@dataclass(frozen=True)
class TaskFailure:
    """A task that did not produce an output: what went wrong, in one line."""

    error: str


@dataclass(frozen=True)
class Known:
    """What `run_chained`'s `call` gives for a task whose output is known without running it
    (stored by an earlier analysis)."""

    output: Any


def grace(time_limit: float) -> float:
    """Seconds (s) a task may run past its planning budget (world loading, path evaluation)."""
    return 10.0 + 0.2 * time_limit


def _worker_setup() -> None:
    """Worker start-up. Ctrl-C is the parent's to handle (it stops the workers); a worker that
    took it too would print a KeyboardInterrupt traceback into the user's terminal. Geometry
    warnings and notes were shown by the parent, which loaded the same scene first."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warnings.simplefilter("ignore", GeometryWarning)
    logging.getLogger("softfix").setLevel(logging.WARNING)


def _guarded(
    index: int, fn: Callable[..., Any], args: tuple[Any, ...], watchdog: float | None
) -> tuple[int, Any]:
    """Worker side: run fn(*args) under the watchdog; exceptions become a TaskFailure."""
    armed = watchdog is not None and threading.current_thread() is threading.main_thread()
    if armed and watchdog is not None:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_REAL, watchdog)
    try:
        return index, fn(*args)
    except Exception as exc:  # a task's own error must not stop the other tasks
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return index, TaskFailure(f"{type(exc).__name__}: {exc} ({where.filename}:{where.lineno})")
    finally:
        if armed:
            signal.setitimer(signal.ITIMER_REAL, 0)


def _worker_died(exc: BaseException) -> bool:
    """True for the errors joblib and Dask raise when a worker process is lost."""
    names = {type(e).__name__ for e in (exc, exc.__cause__, exc.__context__) if e is not None}
    return bool(names & {"TerminatedWorkerError", "BrokenProcessPool", "KilledWorker", "CommClosedError"})


#: How long (s) the address check waits for a Dask scheduler's port to accept a connection.
CONNECT_TIMEOUT = 3.0


def check_backend(backend: str, scheduler: str | None) -> None:
    """SoftfixError for an unknown `backend` and, for 'dask', a `scheduler` address that cannot
    work, at once rather than after Dask's connection timeout: missing, malformed (not
    SCHEME://HOST:PORT with a scheme Dask knows and a port 1-65535), a host name that does not
    resolve, or a TCP port where nothing accepts a connection within `CONNECT_TIMEOUT` s."""
    if backend not in BACKENDS:
        raise SoftfixError(f"--backend {backend}: choose from {', '.join(BACKENDS)}")
    if backend != "dask":
        return
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
        from distributed.comm.registry import get_backend
    except ImportError:
        raise SoftfixError(
            "--backend dask needs Dask distributed: pip install -e '.[dask]' in the softfix checkout"
        ) from None
    if not scheduler:
        raise SoftfixError("--backend dask needs --scheduler tcp://HOST:PORT")
    where = f"--scheduler {scheduler}"
    try:
        scheme, location = parse_address(scheduler)
        get_backend(scheme)
        if scheme == "inproc":
            return
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise SoftfixError(f"{where}: not a scheduler address like tcp://HOST:PORT ({exc})") from None
    if not 1 <= int(port) <= 65535:
        raise SoftfixError(f"{where}: port {port} is not in 1-65535")
    try:
        socket.getaddrinfo(host, port)
    except OSError as exc:
        raise SoftfixError(f"{where}: host {host!r} not found ({exc.strerror or exc})") from None
    if scheme == "tcp":
        try:
            socket.create_connection((host, port), timeout=CONNECT_TIMEOUT).close()
        except OSError as exc:
            why = exc.strerror or type(exc).__name__
            raise SoftfixError(f"{where}: no scheduler answers at {host}:{port} ({why})") from None


def run_tasks(
    tasks: Sequence[Any],
    call: Callable[[Any], TaskCall],
    time_limit: float,
    jobs: int,
    backend: str = "loky",
    scheduler: str | None = None,
) -> Iterator[tuple[Any, Any]]:
    """Yield (task, output or TaskFailure) for every task; `call(task)` gives (fn, args)."""
    if backend not in BACKENDS:
        raise SoftfixError(f"--backend {backend}: choose from {', '.join(BACKENDS)}")
    if backend == "dask":
        yield from _run_dask(tasks, call, time_limit, scheduler)
        return
    if jobs == 1:
        for task in tasks:
            fn, args = call(task)
            yield task, _guarded(0, fn, args, None)[1]
        return
    yield from _run_parallel(tasks, call, time_limit, jobs)


def _run_parallel(
    tasks: Sequence[Any], call: Callable[[Any], TaskCall], time_limit: float, jobs: int
) -> Iterator[tuple[Any, Any]]:
    watchdog = time_limit + grace(time_limit)
    pending = list(range(len(tasks)))
    while pending:
        done: set[int] = set()
        calls = (delayed(_guarded)(i, *call(tasks[i]), watchdog) for i in pending)
        try:
            parallel = Parallel(
                n_jobs=min(jobs, len(pending)), return_as="generator_unordered", initializer=_worker_setup
            )
            for i, out in parallel(calls):
                done.add(i)
                yield tasks[i], out
            return
        except Exception as exc:
            if not _worker_died(exc):
                raise
        pending = [i for i in pending if i not in done]
        # joblib dispatches in order, at most 2 × jobs ahead: the culprit is among these.
        suspects, pending = pending[: 2 * jobs], pending[2 * jobs :]
        for i in suspects:
            yield tasks[i], _isolated(call(tasks[i]), watchdog)


def run_chained(
    tasks: Sequence[Any],
    call: Callable[[Any], TaskCall | Known],
    after: Mapping[Any, Any],
    time_limit: float,
    jobs: int,
    backend: str = "loky",
    scheduler: str | None = None,
    first: Callable[[Any], Any] | None = None,
) -> Iterator[tuple[Any, Any]]:
    """Yield (task, output or TaskFailure) for every task, where a task starts only once the task
    `after[task]` (None or missing: none) has been yielded — so `call(task)`, made just before it
    starts, can use what the caller made of that output. `call` gives (fn, args), or `Known` for
    a task whose output is known already (yielded at once). Of the tasks ready to start, the one
    with the smallest `first(task)` starts first (default: `tasks` order). On the local backend
    with several jobs a task starts as soon as a worker is free; otherwise the tasks run in
    levels (those that need nothing, then those that need only these, ...) through `run_tasks`."""
    if backend == "loky" and jobs > 1:
        yield from _run_as_ready(tasks, call, after, time_limit, jobs, first)
        return
    level = {t: 0 for t in tasks}
    for t in tasks:  # (`after` points to earlier tasks: a chain's levels count up in `tasks` order)
        if after.get(t) is not None:
            level[t] = level[after[t]] + 1
    for k in range(max(level.values(), default=-1) + 1):
        calls: dict[Any, TaskCall] = {}
        members = [t for t in tasks if level[t] == k]
        for t in sorted(members, key=first) if first else members:
            made = call(t)
            if isinstance(made, Known):
                yield t, made.output
            else:
                calls[t] = made
        yield from run_tasks(list(calls), calls.__getitem__, time_limit, min(jobs, max(len(calls), 1)),
                             backend, scheduler)  # fmt: skip


#: This process's pool of workers for `run_chained`, by worker count: kept between analyses so
#: the workers keep their worlds (`world.process_world`); its own, not joblib's shared one, whose
#: bookkeeping joblib expects to have made itself.
_POOLS: dict[int, ProcessPoolExecutor] = {}


def _pool(jobs: int) -> ProcessPoolExecutor:
    if jobs not in _POOLS:
        _POOLS[jobs] = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_setup)
    return _POOLS[jobs]


#: The manager threads of pools dropped with their workers killed (see `_quiet_killed_pools`).
_KILLED: set[threading.Thread] = set()
#: The `threading.excepthook` that `_quiet_killed_pools` replaced, for every other thread.
_PREVIOUS_HOOK = threading.excepthook


def _quiet_killed_pools(args: threading.ExceptHookArgs) -> None:
    """A `threading.excepthook` that drops what the manager thread of a killed pool raises: loky
    empties a killed pool's pending work while that thread may still be taking ids from its queue
    (a `KeyError` printed with a traceback after Ctrl-C: 2 of some 45 interrupted test runs).
    Such a pool is abandoned; everything else goes to the hook that was there before."""
    if args.thread not in _KILLED:
        _PREVIOUS_HOOK(args)


def _drop_pool(jobs: int, kill: bool) -> None:
    global _PREVIOUS_HOOK
    pool = _POOLS.pop(jobs, None)
    if pool is not None:
        manager = getattr(pool, "_executor_manager_thread", None)
        if kill and manager is not None:
            _KILLED.add(manager)
            if threading.excepthook is not _quiet_killed_pools:  # (the hook in place now, not at import)
                _PREVIOUS_HOOK, threading.excepthook = threading.excepthook, _quiet_killed_pools
        pool.shutdown(wait=False, kill_workers=kill)


def _run_as_ready(
    tasks: Sequence[Any],
    call: Callable[[Any], TaskCall | Known],
    after: Mapping[Any, Any],
    time_limit: float,
    jobs: int,
    first: Callable[[Any], Any] | None,
) -> Iterator[tuple[Any, Any]]:
    """`run_chained` on local worker processes: up to 2 × `jobs` tasks in flight (queued ones
    reach a free worker without waiting for this process), the next ready one sent whenever one
    finishes. A worker that dies breaks the pool: the tasks then in flight are run again one at a
    time (`_isolated`), the rest go on in a fresh pool."""
    watchdog = time_limit + grace(time_limit)
    order = {t: i for i, t in enumerate(tasks)}
    rank = first or order.__getitem__
    waiting: dict[Any, list[Any]] = {}
    ready: list[Any] = []
    for t in tasks:
        before = after.get(t)
        (waiting.setdefault(before, []) if before is not None else ready).append(t)
    flying: dict[Future[Any], tuple[Any, TaskCall]] = {}
    try:
        while ready or flying:
            while ready and len(flying) < 2 * jobs:
                ready.sort(key=rank)
                task = ready.pop(0)
                made = call(task)
                if isinstance(made, Known):
                    yield task, made.output
                    ready += waiting.pop(task, [])
                    continue
                flying[_pool(jobs).submit(_guarded, order[task], made[0], made[1], watchdog)] = (task, made)
            if not flying:
                continue
            finished, _ = wait(list(flying), return_when=FIRST_COMPLETED)
            broken = False
            for future in finished:
                task, made = flying.pop(future)
                try:
                    _, out = future.result()
                except Exception as exc:
                    if not _worker_died(exc):
                        raise
                    flying[future] = (task, made)
                    broken = True
                    continue
                yield task, out
                ready += waiting.pop(task, [])
            if broken:  # every task in flight may have been the culprit
                suspects = list(flying.values())
                flying.clear()
                _drop_pool(jobs, kill=True)
                for task, made in suspects:
                    yield task, _isolated(made, watchdog)
                    ready += waiting.pop(task, [])
    except BaseException:
        if flying:  # (Ctrl-C or the caller's error: do not wait for the tasks in flight)
            _drop_pool(jobs, kill=True)
        raise


def _isolated(made: TaskCall, watchdog: float) -> Any:
    """Run one task (fn, args) alone in a worker process; a TaskFailure if the worker dies again."""
    fn, args = made
    try:
        parallel = Parallel(n_jobs=2, initializer=_worker_setup)
        (_, out), *_ = parallel([delayed(_guarded)(0, fn, args, watchdog)])
        return out
    except Exception as exc:
        if not _worker_died(exc):
            raise
        return TaskFailure(
            "the worker process died twice running this task (a crash in PyBullet or OMPL, out of "
            f"memory, or more than {watchdog:.0f} s: its budget plus grace)"
        )


def _run_dask(
    tasks: Sequence[Any], call: Callable[[Any], TaskCall], time_limit: float, scheduler: str | None
) -> Iterator[tuple[Any, Any]]:
    """Tasks on a Dask cluster; Dask itself retries a task whose worker died (KilledWorker)."""
    check_backend("dask", scheduler)
    from dask.distributed import Client

    try:
        client = Client(scheduler, timeout=10)
    except OSError as exc:
        raise SoftfixError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    try:
        with parallel_config(backend="dask"):
            calls = (delayed(_guarded)(i, *call(t), None) for i, t in enumerate(tasks))
            for i, out in Parallel(n_jobs=-1, return_as="generator_unordered")(calls):
                yield tasks[i], out
    finally:
        client.close()
