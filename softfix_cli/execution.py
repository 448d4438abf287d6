"""Running analysis tasks in parallel with joblib, through crashed workers and hung tasks.

`run_tasks` yields each task's output as soon as it finishes, in whatever order tasks finish,
so the caller can store it at once. Backends: local loky processes (default) or a Dask
distributed cluster through joblib's Dask backend. With one job on the local backend tasks run
in this process.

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
import threading
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from joblib import Parallel, delayed, parallel_config

from .errors import GeometryWarning, SoftfixError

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
            yield tasks[i], _isolated(i, tasks[i], call, watchdog)


def _isolated(index: int, task: Any, call: Callable[[Any], TaskCall], watchdog: float) -> Any:
    """Run one task alone in a worker process; a TaskFailure if the worker dies again."""
    try:
        parallel = Parallel(n_jobs=2, initializer=_worker_setup)
        (_, out), *_ = parallel([delayed(_guarded)(index, *call(task), watchdog)])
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
    try:
        from dask.distributed import Client
    except ImportError:
        raise SoftfixError(
            "--backend dask needs Dask distributed: pip install -e '.[dask]' in the softfix checkout"
        ) from None
    if not scheduler:
        raise SoftfixError("--backend dask needs --scheduler tcp://HOST:PORT")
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
