"""The perturb stage: perturbation trials over frames and energy levels, in parallel and stored.

`perturb_run` makes every (frame, level, trial) a task (`trial`), runs them like `analyze` runs
planner tasks (joblib or Dask, `execution`), stores each trial's row in `DIR/perturb_tasks/` as
it finishes (resume), then writes `DIR/perturb.parquet`, one row per trial, with the cross-check
(`crosscheck`) in its metadata. Levels are kick energies in J or multiples of each frame's best
stored escape energy. A band run is perturbed the same way (`trial`); a band of mass 0 is refused
(`check_kickable`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import pandas as pd

from ..errors import RunDirError, SoftfixError
from ..physics.band_world import BandWorld
from ..physics.world import World
from ..runs.execution import TaskCall, TaskFailure, check_backend, run_tasks, worker_count
from ..runs.rundir import RunDir, earlier_rows, read_frames, read_table, write_table
from ..runs.tasks import AnalyzeSettings, frame_inputs, scene_world
from ..runs.taskstore import TaskStore, inputs_key
from ..scene.frames import select_frames
from ..version import __version__
from .crosscheck import cross_check, frame_bounds
from .trial import WALL_PER_SIMULATED, PerturbSettings, Trial, run_trial, trial_damage, trial_seed

#: Default kick energies as multiples of the frame's best escape energy.
RELATIVE_LEVELS = (0.25, 0.5, 0.75, 0.9, 1.1, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


def frame_levels(
    frame: int, bound: float | None, energies: Sequence[float] | None, relative: Sequence[float] | None
) -> list[tuple[float, float]]:
    """The kick energies of a frame as (J, relative to its bound B): `energies` in J, or
    `relative` multiples of B (default `RELATIVE_LEVELS` when neither is given)."""
    if energies:
        rel = bound if bound is not None and math.isfinite(bound) and bound > 0 else math.nan
        return [(float(e), float(e) / rel) for e in energies]
    multiples = relative or RELATIVE_LEVELS
    if bound is None:
        raise RunDirError(
            f"frame {frame} has no escape energy in escape.parquet (run `softfix analyze` on it "
            "first, or give --energies in J)"
        )
    if not math.isfinite(bound):
        raise SoftfixError(
            f"frame {frame}: no escape path was found (caged?); --relative needs a finite "
            "escape energy: give --energies in J"
        )
    if bound <= 0:
        raise SoftfixError(
            f"frame {frame}: its escape energy is 0 J (it escapes for free); --relative "
            "multiples of it are all 0: give --energies in J"
        )
    return [(float(m) * bound, float(m)) for m in multiples]


def check_levels(values: Sequence[float] | None, option: str) -> None:
    """SoftfixError unless every value is a finite number > 0 (kick energies, multiples)."""
    for v in values or ():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 1e9):
            raise SoftfixError(f"{option} {v!r}: every level must be a number > 0 and <= 1e9")


def plan_trials(
    frames: list[int], bounds: dict[int, float], energies: Sequence[float] | None,
    relative: Sequence[float] | None, settings: PerturbSettings, margin: float,
) -> list[Trial]:  # fmt: skip
    """Every trial of `frames`: `settings.trials` per energy level, each with its own seed; an
    escape below the frame's bound minus `margin` (m g · tolerance, J) gets its trajectory
    certified (every escape with `settings.certify` 'all')."""
    tasks: list[Trial] = []
    for frame in frames:
        bound = bounds.get(frame)
        certify_below = -math.inf if bound is None else bound - margin
        if settings.certify == "all":
            certify_below = math.inf
        for level, (energy, rel) in enumerate(frame_levels(frame, bound, energies, relative)):
            seeds = [trial_seed(settings.seed, frame, level, k) for k in range(settings.trials)]
            tasks += [Trial(frame, level, energy, rel, k, s, certify_below) for k, s in enumerate(seeds)]
    return tasks


@dataclass(frozen=True)
class PerturbResult:
    """What `perturb_run` wrote: every trial's row and the cross-check per frame (frames
    perturbed earlier included), and the `frames` perturbed this time."""

    trials: pd.DataFrame
    check: pd.DataFrame
    frames: tuple[int, ...] = ()

    def now(self) -> PerturbResult:
        """The trials and cross-check of this time's frames only."""
        keep = list(self.frames)
        return PerturbResult(self.trials[self.trials["frame"].isin(keep)],
                             self.check[self.check["frame"].isin(keep)] if len(self.check) else self.check,
                             self.frames)  # fmt: skip


def check_kickable(world: World | BandWorld, run: RunDir) -> None:
    """SoftfixError for a band of mass 0: it holds no kinetic energy, so no kick can be given."""
    if isinstance(world, BandWorld) and world.model.point_mass <= 0.0:
        raise SoftfixError(
            f"{run.path}: object.band.mass is 0 kg: a massless band holds no kinetic energy, so it cannot be "
            "kicked (perturb needs a band with mass > 0)"
        )


class TrialsFailed(SoftfixError):
    """Some trials failed (their errors are stored); the others' results are written."""


def perturb_run(
    run: RunDir,
    frames: str | None = None,
    energies: Sequence[float] | None = None,
    relative: Sequence[float] | None = None,
    settings: PerturbSettings | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    force: bool = False,
    backend: str = "loky",
    scheduler: str | None = None,
    **overrides: Any,
) -> PerturbResult:
    """Run perturbation trials on the selected frames of an analysed (or only simulated) run and
    write `DIR/perturb.parquet`; rows of frames not perturbed now are kept.

    `frames` as for `analyze` ('7', '0,5,9', '10-20', 'last'; None: every analysed frame),
    `energies` kick energies in J or `relative` multiples of each frame's best escape energy
    (default `RELATIVE_LEVELS`), `settings`/`overrides` the trial settings (`PerturbSettings`).
    Trials already stored in `DIR/perturb_tasks/` with the same inputs are not run again unless
    `force`.
    """
    check_backend(backend, scheduler)
    table, scene, _ = read_frames(run)
    name_of = overrides.pop("name_of", None)
    settings = (settings or PerturbSettings()).with_overrides(name_of, **overrides)
    if energies and relative:
        raise SoftfixError("give kick energies either in J (--energies) or relative (--relative), not both")
    check_levels(energies, "--energies")
    check_levels(relative, "--relative")
    escape = read_table(run.escape, "")[0] if run.escape.is_file() else None
    bounds = frame_bounds(escape)
    available = [int(f) for f in table["frame"]]
    if frames is None and not bounds:
        raise RunDirError(f"{run.path}: no analysed frames (run `softfix analyze` first, or give --frame)")
    spec = frames if frames is not None else ",".join(str(f) for f in sorted(bounds) if f in set(available))
    try:
        chosen = select_frames(spec, available)
    except ValueError as exc:
        raise SoftfixError(f"--frame {frames}: {exc}") from None
    analysis = AnalyzeSettings.from_scene(scene)
    if escape is not None and "collision_tolerance" in escape.columns and len(escape):
        analysis = analysis.with_overrides(collision_tolerance=float(escape["collision_tolerance"].iloc[0]))
    world = scene_world(scene, analysis.tolerance)
    check_kickable(world, run)
    weight = world.energy.weight
    margin = weight * analysis.tolerance
    inputs = frame_inputs(table, scene)
    times = dict(zip(available, table["time"].astype(float)))
    tasks = plan_trials(chosen, bounds, energies, relative, settings, margin)
    files = world.geometry_digest()
    analysis_part = {
        k: asdict(analysis)[k] for k in ("collision_tolerance", "resolution", "max_start_correction")
    }
    keys = {
        t: inputs_key(["perturb", asdict(t), asdict(settings), analysis_part], inputs[t.frame], scene, files)
        for t in tasks
    }
    store = TaskStore(run, "perturb_tasks", trial_damage)
    n_jobs = worker_count(jobs)
    rows: dict[Trial, dict[str, Any]] = {}
    failures: dict[Trial, str] = {}
    with store.lock():
        if not force:
            for t in tasks:
                stored = store.load(t, keys[t])
                if stored is not None:
                    rows[t] = stored
        todo = [t for t in tasks if t not in rows]
        if progress:
            progress(len(rows), len(tasks))

        def call(t: Trial) -> TaskCall:
            return run_trial, (scene, inputs[t.frame], times[t.frame], t, settings, analysis)

        budget = WALL_PER_SIMULATED * settings.duration
        try:
            for trial, out in run_tasks(
                todo, call, budget, min(n_jobs, max(len(todo), 1)), backend, scheduler
            ):
                if isinstance(out, TaskFailure):
                    failures[trial] = out.error
                    store.save_failure(trial, keys[trial], out.error)
                else:
                    rows[trial] = out
                    store.save(trial, keys[trial], out)
                if progress:
                    progress(len(rows) + len(failures), len(tasks))
        finally:
            result = _write(run, tasks, rows, bounds, weight, analysis, settings)
    if failures:
        first = next(iter(failures.values()))
        raise TrialsFailed(
            f"{len(failures)} of {len(tasks)} trials failed; the others are written. First error: {first}"
        )
    return result


def _write(
    run: RunDir,
    tasks: list[Trial],
    rows: dict[Trial, dict[str, Any]],
    bounds: dict[int, float],
    weight: float,
    analysis: AnalyzeSettings,
    settings: PerturbSettings,
) -> PerturbResult:
    """Write perturb.parquet: this run's trials plus earlier rows of frames not perturbed now."""
    new = pd.DataFrame([rows[t] for t in tasks if t in rows])
    split = earlier_rows(run.perturb, ["frame"], {(t.frame,) for t in tasks}, "this run's trials")
    if split is not None:
        new = pd.concat([split[0], new], ignore_index=True)
    if not new.empty:
        new = new.sort_values(["frame", "level", "trial"], ignore_index=True)
        new["certified"] = new["certified"].astype("boolean")
    check = cross_check(new, bounds, weight, analysis.tolerance) if not new.empty else pd.DataFrame()
    meta = {
        "settings": asdict(settings),
        "collision_tolerance": analysis.collision_tolerance,
        "weight_n": weight,
        "bounds": {str(k): v for k, v in bounds.items()},
        # (as of writing; `read_perturb` checks again against the escape table of the moment)
        "cross_check": check.to_dict("records"),
        "softfix_version": __version__,
    }
    write_table(new, run.perturb, meta)
    return PerturbResult(new, check, tuple(sorted({t.frame for t in tasks})))


def read_perturb(run: RunDir) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """A run's trials and their cross-check against the run's current escape table (None: no
    perturb.parquet)."""
    path = run.perturb
    if not path.is_file():
        return None
    trials, meta = read_table(path, "")
    if trials.empty:
        return trials, pd.DataFrame()
    escape = read_table(run.escape, "")[0] if run.escape.is_file() else None
    check = cross_check(
        trials,
        frame_bounds(escape),
        float(meta.get("weight_n", 0.0)),
        float(meta.get("collision_tolerance", 0.0)),
    )
    return trials, check
