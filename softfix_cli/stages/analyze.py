"""Analysis: every selected frame × planner × run becomes a task, run in parallel with joblib.

Each task rebuilds the frame's escape problem in its worker process (one PyBullet world per
process, cached) and returns plain rows. The parent stores each task's rows as soon as it
finishes (`taskstore`), skips tasks already stored with the same settings (resume), and then
rebuilds `escape.parquet`, `convergence.parquet` and `paths.parquet` from them. Rows of frames
and planners not analysed this time are kept from earlier analyses, so analysing a few frames
again loses nothing. Parallelism, crashed workers and the watchdog: see `execution`.
(Over 400 lines because `analyze_run` is one stage: its scheduling, resume and consolidation
share the task keys and the run's tables.)
"""

from __future__ import annotations

import logging
import math
import resource
from collections.abc import Callable
from dataclasses import asdict, astuple, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ..errors import RunDirError, SoftfixError, interruption
from ..runs.execution import Known, TaskCall, TaskFailure, check_backend, run_chained, worker_count
from ..runs.rundir import RunDir, earlier_rows, read_frames, read_table, write_table
from ..runs.tasks import (
    AnalyzeSettings,
    FrameInput,
    Task,
    frame_inputs,
    scene_frame_problem,
    scene_world,
    state_names,
)
from ..runs.taskstore import TaskStore, result_damage, task_key
from ..scene.frames import select_frames, state_columns
from ..scene.specs import Scene
from ..version import __version__

if TYPE_CHECKING:
    from ..physics.band import BandModel
    from ..physics.energy import EnergyModel
    from ..planning.warm_start import Hint

log = logging.getLogger("softfix")


def task_seed(base_seed: int, frame: int, run: int) -> int:
    """A seed in [1, 2³¹) for (frame, run), shared by both planners so they are paired."""
    state = np.random.SeedSequence([base_seed, frame, run]).generate_state(1)[0]
    return int(state % (2**31 - 2)) + 1


def make_tasks(frames: list[int], settings: AnalyzeSettings) -> list[Task]:
    """All tasks, frame-major, in a deterministic order."""
    return [
        Task(f, p, r, task_seed(settings.seed, f, r))
        for f in frames
        for p in settings.planners
        for r in range(settings.runs)
    ]


def run_task(
    scene: Scene, frame: FrameInput, task: Task, settings: AnalyzeSettings, hint: Hint | None = None
) -> dict[str, Any]:
    """Run one task in this process; returns its escape row, convergence rows and path rows.
    `hint`: an escape path of the previous frame offered as a warm start."""
    from ..planning.run import run_planner

    world, problem = scene_frame_problem(scene, frame, settings)
    result = run_planner(
        problem, task.planner, task.seed, settings.time_limit, probe=settings.probe, descent=settings.descent,
        stall=settings.stall_of(task.planner), hints=() if hint is None else (hint,),
        budget_states=settings.budget_states or None,
    )  # fmt: skip
    key = {"frame": task.frame, "planner": task.planner, "run": task.run}
    escape = {
        **key,
        "seed": task.seed,
        "start_energy": result.start_energy,
        "escape_energy": result.escape_energy,
        "found": result.found,
        "time_to_first_solution": result.time_to_first_solution,
        "time_used": result.time_used,
        "overrun": result.overrun,
        "states_used": result.states_used,
        "swept_states": result.swept_states,
        "stopped_by": result.stopped_by,
        "iterations": result.iterations,
        "validity_checks": result.validity_checks,
        "improvements": result.improvements,
        "probe_energy": result.probe_energy,
        "planner_energy": result.planner_energy,
        "warm_start_energy": result.warm_start_energy,
        "certified": result.certified,
        "uncertified_paths": result.uncertified,
        "unfinished_paths": result.unfinished,
        "stall": result.stall,
        "start_shift": problem.start_shift,
        # The worker's peak resident memory so far (ru_maxrss is in KiB on Linux).
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "time_limit": settings.time_limit,
        "budget_states": settings.budget_states,
        "collision_tolerance": settings.collision_tolerance,
    }
    convergence = [{**key, "time": t, "states": n, "escape_energy": e}
                   for (t, e), n in zip(result.trace, result.trace_states)]  # fmt: skip
    paths: list[dict[str, Any]] = []
    if result.path is not None:
        names = state_names(world)
        energies = world.energy.total(result.path)
        for i, (config, energy) in enumerate(zip(result.path, energies)):
            paths.append(
                {**key, "kind": "waypoint", "index": i, **dict(zip(names, config)), "energy": energy}
            )
        crit = result.critical
        if crit is None:
            raise ValueError("a run result with an escape path but no critical configuration")
        paths.append(
            {
                **key,
                "kind": "critical",
                "index": -1,
                **dict(zip(names, crit)),
                "energy": float(world.energy.total(crit[None])[0]),
            }
        )
    return {"escape": escape, "convergence": convergence, "paths": paths}


def _previous_frames(chosen: list[int], settings: AnalyzeSettings, jobs: int) -> dict[int, int | None]:
    """For warm starts: the frame whose paths each frame is offered (None: the first of its
    segment). The frames are split into as many consecutive segments as it takes for every
    worker to have a task in each wave (a wave: the tasks of one frame of every segment)."""
    per_frame = max(len(settings.planners) * settings.runs, 1)
    segments = max(1, min(len(chosen), -(-jobs // per_frame)))
    previous: dict[int, int | None] = {}
    for part in np.array_split(np.asarray(chosen, dtype=int), segments):
        for k, frame in enumerate(part):
            previous[int(frame)] = int(part[k - 1]) if k else None
    return previous


def _task_settings(
    settings: AnalyzeSettings, previous: dict[int, int | None]
) -> Callable[[Task], AnalyzeSettings]:
    """The settings each task runs with. With warm starts, the runs of the first frame of each
    segment (offered no earlier path) search their whole budget without a stall: a cold run
    stopped on a poor route would hand that route on frame after frame (measured: a BIT* run on a
    hanging ring-hook frame stalled at 1.32 J, 50 % above the others, and kept it for several
    frames)."""
    if not settings.warm_start:
        return lambda task: settings
    cold = {f for f, before in previous.items() if before is None}
    unstalled = replace(settings, stall=0.0, planner_stall=())
    return lambda task: unstalled if task.frame in cold else settings


#: Task outputs by (frame, planner, run).
Done = dict[tuple[int, str, int], dict[str, Any]]


def _before(done: Done, task: Task, previous: dict[int, int | None]) -> dict[str, Any] | None:
    """The output of the same planner's same run on the frame before `task`'s, if there is one."""
    before = previous.get(task.frame)
    return done.get((before, task.planner, task.run)) if before is not None else None


def _took(done: Done, task: Task, previous: dict[int, int | None]) -> float:
    """How long (s) the same planner's same run took on the previous frame (0 if unknown)."""
    output = _before(done, task, previous)
    return float(output["escape"].get("time_used", 0.0)) if output is not None else 0.0


def _hint(
    done: Done, task: Task, previous: dict[int, int | None], frames: dict[int, FrameInput]
) -> Hint | None:
    """The escape path (waypoints) the same planner's same run found for the previous frame, with
    its bound there, whether it was certified and whether the obstacles have moved since."""
    output = _before(done, task, previous)
    if output is None or not output["escape"].get("found"):
        return None
    rows = sorted((r for r in output["paths"] if r["kind"] == "waypoint"), key=lambda r: r["index"])
    if len(rows) < 2:
        return None
    columns = state_columns(rows[0])
    path = np.array([[float(r[c]) for c in columns] for r in rows])
    from ..planning.warm_start import Hint

    before = frames[previous[task.frame]]  # type: ignore[index]  # (_before found it)
    escape = output["escape"]
    return Hint(path, bound=float(escape["escape_energy"]), certified=bool(escape.get("certified")),
                unmoved=same_obstacles(before, frames[task.frame]))  # fmt: skip


def _path_of(hint: Hint | None) -> np.ndarray | None:
    return None if hint is None else hint.path


def same_obstacles(a: FrameInput, b: FrameInput) -> bool:
    """Whether every obstacle stands exactly where it stood (True for scenes whose obstacles are
    fixed: no recorded poses)."""
    if a.obstacles is None or b.obstacles is None:
        return a.obstacles is None and b.obstacles is None
    return len(a.obstacles) == len(b.obstacles) and all(
        np.array_equal(x, y) for x, y in zip(a.obstacles, b.obstacles)
    )


def check_starts(scene: Scene, frames: dict[int, FrameInput], settings: AnalyzeSettings) -> None:
    """Fail early, naming the frame, if a start is deeper in collision than a simulation explains."""
    for number, frame in frames.items():
        try:
            scene_frame_problem(scene, frame, settings)
        except SoftfixError as exc:
            raise type(exc)(f"frame {number}: {exc}") from None


def _merge(run: RunDir, path_attr: str, new: pd.DataFrame, done: set[tuple[int, str]],
           time_limit: float | None = None, budget_states: int = 0) -> pd.DataFrame:  # fmt: skip
    """New rows plus the earlier rows of (frame, planner) pairs not redone now. An unreadable
    earlier table is said and left out (the stored tasks still hold its results); replacing rows
    of another budget (`time_limit`, s, and `budget_states`) is said too, so a shorter analysis
    never silently hides a longer one's results."""
    split = earlier_rows(getattr(run, path_attr), ["frame", "planner"], set(done), "this analysis's tasks")
    if split is None:
        return new
    kept, replaced = split
    if time_limit is not None and "time_limit" in replaced.columns:
        states = (replaced["budget_states"].fillna(0) if "budget_states" in replaced.columns
                  else pd.Series(0, index=replaced.index))  # fmt: skip
        mismatch = (replaced["time_limit"] != time_limit) | (states != budget_states)
        other = replaced[mismatch]
        if len(other):
            budgets = sorted({_budget(t, n) for t, n in zip(other["time_limit"], states[mismatch])})
            log.warning(
                "replacing %d earlier results of the same frames and planners analysed with a budget "
                "of %s by these of %s (their task files stay in tasks/)", len(other), ", ".join(budgets),
                _budget(time_limit, budget_states),
            )  # fmt: skip
    return pd.concat([kept, new], ignore_index=True) if not new.empty else kept


def _budget(time_limit: float, budget_states: Any) -> str:
    """A run's budget as said in messages: '6 s' or '6 s and 100000 states'."""
    states = int(budget_states) if budget_states else 0
    return f"{time_limit:g} s" + (f" and {states} states" if states else "")


class AnalysisInterrupted(SoftfixError):
    """Ctrl-C or SIGTERM during an analysis: the finished tasks are stored; rerunning resumes.
    `exit_code`: 128 + the signal's number (`errors.interruption`)."""

    def __init__(self, message: str, exit_code: int = 130) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class TasksFailed(SoftfixError):
    """Some tasks failed (their errors are stored); the others' results are written."""


def analyze_run(
    run: RunDir,
    settings: AnalyzeSettings | None = None,
    frames: str | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    force: bool = False,
    backend: str = "loky",
    scheduler: str | None = None,
    task_runner: Callable[..., dict[str, Any]] | None = None,
    **overrides: Any,
) -> pd.DataFrame:
    """Estimate escape energies for the selected frames of a run; returns the escape table.

    `frames` is a spec like '7', '0,5,9', '10-20' or 'last' (None: all); `jobs` the number of
    worker processes (None: all cores); `progress(done, total)` is called after each task.
    Tasks already stored in the run's `tasks/` folder with the same settings are not run again
    unless `force`; `backend` is 'loky' (local processes) or 'dask' (a cluster at `scheduler`).
    `task_runner` replaces `run_task` (same signature; for tests and instrumentation).
    """
    check_backend(backend, scheduler)
    table, scene, _ = read_frames(run)
    name_of = overrides.pop("name_of", None)
    if settings is None:
        settings = AnalyzeSettings.from_scene(scene, name_of, **overrides)
    else:  # (keyword overrides apply to a given settings object too)
        settings = settings.with_overrides(name_of, **overrides)
    try:
        chosen = select_frames(frames, [int(f) for f in table["frame"]])
    except ValueError as exc:
        raise SoftfixError(f"--frames {frames}: {exc}") from None
    inputs = frame_inputs(table, scene)
    frames_in = {f: inputs[f] for f in chosen}
    check_starts(scene, frames_in, settings)
    tasks = make_tasks(chosen, settings)
    n_jobs = worker_count(jobs)
    runner = task_runner or run_task
    world = scene_world(scene, settings.tolerance)
    store = TaskStore(run, check=result_damage(world.energy))
    files = world.geometry_digest()
    previous = _previous_frames(chosen, settings, n_jobs)
    settings_of = _task_settings(settings, previous)
    warm = settings.warm_start
    with store.lock():
        outputs: dict[Task, dict[str, Any]] = {}
        failures: dict[Task, str] = {}
        by_key: Done = {}
        keys: dict[Task, str] = {}
        loaded: set[Task] = set()

        def call(t: Task) -> TaskCall | Known:
            """The task's warm start (the same run's output for the previous frame is in by now),
            its key, and its stored output or what to run."""
            hint = _hint(by_key, t, previous, frames_in) if warm else None
            keys[t] = task_key(t, settings_of(t), frames_in[t.frame], scene, files, _path_of(hint))
            stored = None if force else store.load(t, keys[t])
            if stored is not None:
                loaded.add(t)
                return Known(stored)
            args = (scene, frames_in[t.frame], t, settings_of(t))
            return runner, (*args, hint) if warm else args

        # With warm starts a task waits only for the same run's previous frame. Of the tasks ready,
        # the earliest frame goes first, and of a frame the longest (as long as the same run took
        # on the previous frame), so that no worker is left with a long one at the end.
        by_id = {(t.frame, t.planner, t.run): t for t in tasks}
        after = {t: by_id.get((before, t.planner, t.run)) for t in tasks
                 if (before := previous[t.frame]) is not None} if warm else {}  # fmt: skip

        def first(t: Task) -> tuple[int, float]:
            return t.frame, -_took(by_key, t, previous)

        storing: tuple[Task, dict[str, Any]] | None = None  # the task being stored, until counted
        try:
            for task, out in run_chained(tasks, call, after, settings.time_limit, min(n_jobs, len(tasks)),
                                         backend, scheduler, first):  # fmt: skip
                if isinstance(out, TaskFailure):
                    failures[task] = out.error
                    store.save_failure(task, keys[task], out.error)
                else:
                    out["escape"]["task_key"] = keys[task]  # (`report` finds the task file by it)
                    if task not in loaded:  # (stored first: a task counted as done is on disk)
                        storing = task, out
                        store.save(task, keys[task], out)
                    outputs[task] = by_key[(task.frame, task.planner, task.run)] = out
                    storing = None
                if progress:
                    progress(len(outputs) + len(failures), len(tasks))
        except KeyboardInterrupt as stop:  # (Ctrl-C, or SIGTERM: `errors.Stopped`)
            if storing is not None and store.load(storing[0], keys[storing[0]]) is not None:
                outputs[storing[0]] = storing[1]  # (stopped between storing a task and counting it)
            what, code = interruption(stop)
            if outputs:
                _consolidate(run, tasks, outputs, settings)
            raise AnalysisInterrupted(
                f"{what}: {len(outputs)} of {len(tasks)} tasks are done and stored in {store.folder}; "
                "run the same command again to resume", code,
            ) from None  # fmt: skip
        escape = _consolidate(run, tasks, outputs, settings)
        if settings.bound_time > 0 and not failures:
            escape = _with_bounds(run, scene, frames_in, settings, escape, n_jobs)
    if failures:
        names = ", ".join(f"frame {t.frame} {t.planner} run {t.run}" for t in sorted(failures, key=astuple))
        error = next(iter(failures.values()))
        raise TasksFailed(
            f"{len(failures)} of {len(tasks)} tasks failed ({names}); the others are written. "
            f"First error: {error}"
        )
    return escape


def check_stored_results(run: RunDir, escape: pd.DataFrame, energy: EnergyModel | BandModel) -> None:
    """RunDirError when a result in `escape` (the run's escape table) does not stand on its task
    file in `DIR/tasks/`: the file named by the row's `task_key` is foreign, edited or damaged
    (`TaskStore.examine`, with `result_damage(energy)`), or the row differs from the file's. The
    message names the file or row and the remedy: `softfix analyze` computes such a task again
    and rebuilds the table. A result whose task file is gone (a cleaned `tasks/`) is said once
    as a warning, as is a table too old to name its task files."""
    if escape.empty:
        return
    if "task_key" not in escape.columns:
        log.warning("%s does not name its task files (an older softfix wrote it): its results are not "
                    "checked against %s", run.escape, run.path / "tasks")  # fmt: skip
        return
    store = TaskStore(run, check=result_damage(energy))
    missing = 0
    row: Any
    for row in escape.itertuples(index=False):
        task = Task(int(row.frame), str(row.planner), int(row.run), int(row.seed))
        key = str(row.task_key)
        path = store.path(task, key)
        output, problem = store.examine(task, key)
        if problem is not None:
            raise RunDirError(f"{path}: {problem}; run `softfix analyze` again (it computes this task anew)")
        if output is None:
            missing += 1
            continue
        for column, stored in output["escape"].items():
            if column in escape.columns and not _same(getattr(row, column), stored):
                raise RunDirError(
                    f"{run.escape}: frame {task.frame} {task.planner} run {task.run}: {column} = "
                    f"{getattr(row, column)!r} differs from its task file {path.name} ({stored!r}); run "
                    "`softfix analyze` again to rebuild the table"
                )
    if missing:
        log.warning("%d of the %d results in %s have no task file in %s to check them against",
                    missing, len(escape), run.escape, store.folder)  # fmt: skip


def _same(value: Any, stored: Any) -> bool:
    """Whether a table cell holds what a task file holds (numbers as floats, NaN equal to NaN)."""
    if isinstance(stored, str) or isinstance(value, str):
        return str(value) == str(stored)
    try:
        a, b = float(value), float(stored)
    except (TypeError, ValueError):
        return bool(value == stored)
    return a == b or (math.isnan(a) and math.isnan(b))


def _with_bounds(run: RunDir, scene: Scene, frames: dict[int, FrameInput], settings: AnalyzeSettings,
                 escape: pd.DataFrame, jobs: int) -> pd.DataFrame:  # fmt: skip
    """The escape table with each analysed frame's certified lower bound (`stages.bound`), written."""
    from .bound import bound_frames

    paths, _ = read_table(run.paths, "escape paths")
    _, meta = read_table(run.escape, "escape energies")
    escape = bound_frames(scene, frames, settings, escape, paths, settings.bound_time, jobs)
    write_table(escape, run.escape, meta)
    return escape


def _consolidate(
    run: RunDir, tasks: list[Task], outputs: dict[Task, dict[str, Any]], settings: AnalyzeSettings
) -> pd.DataFrame:
    """Rebuild escape/convergence/paths.parquet: this analysis's task outputs plus earlier rows
    of the (frame, planner) pairs it does not cover."""
    order = ["frame", "planner", "run"]
    done = [outputs[t] for t in tasks if t in outputs]
    escape = pd.DataFrame([o["escape"] for o in done])
    convergence = pd.DataFrame(
        [row for o in done for row in o["convergence"]], columns=[*order, "time", "states", "escape_energy"]
    )
    path_rows = [row for o in done for row in o["paths"]]
    paths = (
        pd.DataFrame(path_rows) if path_rows else pd.DataFrame(columns=[*order, "kind", "index", "energy"])
    )
    pairs = {(t.frame, t.planner) for t in tasks}
    meta = {
        "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(settings).items()}
        | {"planner_stall": dict(settings.planner_stall)},
        "softfix_version": __version__,
        "versions": _versions(),
    }
    escape = _merge(run, "escape", escape, pairs, settings.time_limit, settings.budget_states)
    if not escape.empty:
        escape = escape.sort_values(order, ignore_index=True)
    write_table(escape, run.escape, meta)
    write_table(_merge(run, "convergence", convergence, pairs), run.convergence, meta)
    write_table(_merge(run, "paths", paths, pairs), run.paths, meta)
    return escape


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for pkg in ("ompl", "pybullet", "numpy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "unknown"
    return out
