"""Perturbation trials: kick the object out of a frame's configuration and see whether it escapes.

A physical cross-check of the escape energy, independent of the planners. Energy is conserved
or dissipated: an object at rest in configuration ξ_s that is given kinetic energy k and then
reaches the goal region has moved along a path whose potential energy never rose more than k
above E(ξ_s) (contacts and the springs' damping only take energy out). So a kick of k that
escapes proves that the true escape energy is at most k — and a planner bound B above such a k
means the planners missed a better path. A kick that does not escape proves nothing (the kick
may just have pointed the wrong way).

A **trial**: the object starts at the frame's start configuration (freed of resting
penetrations exactly as the analysis frees it), the obstacles where the frame recorded them —
either held there (`hold`, the default: the situation an escape energy describes) or following
their script from the frame's time on (`script`: what would happen during the manipulation; the
obstacles then do work, and the cross-check does not apply). The object gets a random kick of
kinetic energy k (`kick`), the world is stepped as the drop simulation steps it (`motion`:
springs, stiff obstacle joints) with `time_step`, until the object escapes — its base leaves
the reach box, the planners' goal region: beside, above or below all obstacles —, settles
(kinetic energy below `SETTLE_SHARE` · m g R for `SETTLE_TIME` s) or `duration` s have passed.

The **cross-check** (`cross_check`): per frame, the smallest k that escaped against the frame's
best stored bound B (over planners and runs). k < B − m g · tolerance (the depth a planner's
path may sink into an obstacle) is a violation. The escaping trial's trajectory (its
configuration every `RECORD_EVERY` steps) is then checked as an escape path would be
(`verify.path_certificate`): collision-free within the tolerance, from the start into the goal.
A certified trajectory proves the bound loose (its peak rise is a better bound); one that does
not certify (it tunnelled through or sank into an obstacle) is a simulation artefact, reported
as suspect.

Files: every trial's row in `DIR/perturb_tasks/` as it finishes (resume), then
`DIR/perturb.parquet`, one row per trial (see `TRIAL_COLUMNS`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, SupportsInt, cast

import numpy as np
import pandas as pd

from . import __version__
from .analyze import AnalyzeSettings, FrameInput, frame_inputs
from .checks import check_fields, setting
from .config import Scene
from .errors import RunDirError, SoftfixError
from .execution import TaskCall, TaskFailure, run_tasks
from .frames import BASE_COLUMNS, joint_columns, select_frames
from .kick import kinetic_energy_now, mass_matrix, random_velocity, set_velocity
from .motion import ObstacleScript, Stepper, held_scripts, scene_scripts
from .planning.problem import EscapeProblem, build_problem, goal_distance
from .rundir import RunDir, read_frames, read_table, write_table
from .taskstore import TaskStore, inputs_key
from .world import World, process_world

#: Obstacle modes: held at the frame's configuration, or following their script.
OBSTACLE_MODES = ("hold", "script")
#: Which escapes have their trajectories certified: those the cross-check needs, or all.
CERTIFY_MODES = ("below", "all")
#: Default kick energies as multiples of the frame's best escape energy.
RELATIVE_LEVELS = (0.25, 0.5, 0.75, 0.9, 1.1, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
#: Settled: kinetic energy below this share of m g R (R the object's reach) for SETTLE_TIME s.
SETTLE_SHARE = 1e-4
SETTLE_TIME = 0.25
#: Steps between kinetic-energy checks, and between recorded trajectory states.
CHECK_EVERY = 10
RECORD_EVERY = 4
#: A trial keeps to energy conservation while its energy never rose more than this share of
#: the kick (plus m g · tolerance) above what the object had after the kick.
ENERGY_GAIN_SHARE = 0.01
#: Wall-clock seconds a trial may take per simulated second before the watchdog ends it.
WALL_PER_SIMULATED = 40.0


@dataclass(frozen=True)
class PerturbSettings:
    """How trials run: `trials` per energy level, base `seed`, `obstacles` 'hold' or 'script',
    at most `duration` s of simulated time per trial with steps of at most `time_step` s (the
    scene's own step where it is shorter); `certify`
    'below' checks the trajectories of escapes below the cross-check's line as escape paths,
    'all' those of every escape (slower; each certified one is a bound of its own)."""

    trials: int = setting(20, "integer", 1, 100_000)
    seed: int = setting(0, "integer", 0, 2**31 - 1)
    obstacles: str = "hold"
    duration: float = setting(3.0, low=0.0, high=600.0, low_open=True, unit="s")
    time_step: float = setting(0.001, low=0.0, high=0.01, low_open=True, unit="s")
    certify: str = "below"

    def with_overrides(
        self, name_of: Callable[[str], str] | None = None, **overrides: Any
    ) -> PerturbSettings:
        """These settings with the given (non-None) overrides applied and checked."""
        names = {f.name for f in fields(PerturbSettings)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise SoftfixError(f"unknown perturbation setting(s) {', '.join(unknown)}")
        given = {k: v for k, v in overrides.items() if v is not None}
        name = name_of or (lambda key: key)
        checked = replace(self, **check_fields(PerturbSettings, given, name))
        if checked.obstacles not in OBSTACLE_MODES:
            raise SoftfixError(
                f"{name('obstacles')} {checked.obstacles}: choose from {', '.join(OBSTACLE_MODES)}"
            )
        if checked.certify not in CERTIFY_MODES:
            raise SoftfixError(f"{name('certify')} {checked.certify}: choose from {', '.join(CERTIFY_MODES)}")
        if checked.time_step > checked.duration:
            raise SoftfixError(
                f"{name('time_step')} = {checked.time_step:g} s is longer than the trial "
                f"duration {checked.duration:g} s"
            )
        return checked


@dataclass(frozen=True)
class Trial:
    """One kick: frame, energy level (index, J, and relative to the frame's bound B, NaN when
    given in J), trial number, its seed, and `certify_below` (J): an escape with a kick below this
    is checked as an escape path (B − m g · tolerance; −inf: none is)."""

    frame: int
    level: int
    energy: float
    relative: float
    trial: int
    seed: int
    certify_below: float

    @property
    def stem(self) -> str:
        """The start of its task file's name: f00007-k03-t0012."""
        return f"f{self.frame:05d}-k{self.level:02d}-t{self.trial:04d}"


def trial_time_step(settings: PerturbSettings, scene: Scene) -> float:
    """The trials' time step (s): `settings.time_step`, or the scene's own simulation step where
    that is shorter (a scene whose light links need short steps for stable springs)."""
    return min(settings.time_step, scene.simulate.time_step)


def trial_seed(base_seed: int, frame: int, level: int, trial: int) -> int:
    """A seed in [1, 2³¹) for one trial."""
    state = np.random.SeedSequence([base_seed, frame, level, trial, 7]).generate_state(1)[0]
    return int(state % (2**31 - 2)) + 1


# ----------------------------------------------------------------------------- one trial

def _scripts(world: World, frame: FrameInput, mode: str) -> list[ObstacleScript]:
    """What drives the articulated obstacles: held at the frame's angles, or (script mode) the
    scene's scripts for moving obstacles and holding for the others."""
    recorded = frame.obstacles if frame.obstacles is not None else world.obstacle_configurations()
    held = held_scripts(world, recorded)
    if mode == "hold":
        return held
    moving = scene_scripts(world, world.scene)
    bodies = {s.body for s in moving}
    return moving + [s for s in held if s.body not in bodies]


def _com_heights(world: World, configs: np.ndarray) -> np.ndarray:
    """The object's centre-of-mass height (m) in each configuration: Σ mᵢ g zᵢ / (M g)."""
    chain = world.energy.chain
    heights: np.ndarray = world.energy.gravitational(configs) / (chain.total_mass * world.energy.gravity)
    return heights


def simulate_trial(
    problem: EscapeProblem,
    frame: FrameInput,
    frame_time: float,
    trial: Trial,
    settings: PerturbSettings,
    damping: float,
) -> dict[str, Any]:
    """Kick the object out of `problem`'s start and simulate; returns the trial's outcome and its
    recorded trajectory (`path`: configurations every `RECORD_EVERY` steps, the last one where
    it escaped or stopped)."""
    world = problem.world
    world.set_configuration(problem.start)
    velocity = random_velocity(
        np.random.default_rng(trial.seed), mass_matrix(world), trial.energy, world.object_radius()
    )
    set_velocity(world, velocity)
    t0 = frame_time if settings.obstacles == "script" else 0.0
    dt = trial_time_step(settings, problem.world.scene)
    stepper = Stepper(world, _scripts(world, frame, settings.obstacles), dt, damping, t0)
    weight = world.energy.chain.total_mass * world.energy.gravity
    settle = SETTLE_SHARE * weight * world.object_radius()
    lo, hi = problem.reach_lower, problem.reach_upper
    path = [problem.start]
    escaped = settled = goal_distance(lo, hi, problem.start) == 0.0
    still, gain = 0.0, -math.inf
    budget = problem.start_energy + trial.energy  # J: what the object has in all after the kick
    steps = int(round(settings.duration / dt))
    recorded = True
    while not (escaped or settled) and stepper.steps < steps:
        stepper.step()
        config = world.get_configuration()
        escaped = goal_distance(lo, hi, config) == 0.0
        recorded = escaped or stepper.steps % RECORD_EVERY == 0
        if recorded:
            path.append(config)
        if stepper.steps % CHECK_EVERY == 0:
            kinetic = kinetic_energy_now(world)
            gain = max(gain, kinetic + world.energy.total_one(config) - budget)
            still = still + CHECK_EVERY * dt if kinetic < settle else 0.0
            settled = still >= SETTLE_TIME
    if not recorded:
        path.append(config)
    states = np.asarray(path)
    energies = world.energy.total(states)
    return {
        "escaped": bool(escaped),
        "settled": bool(settled and not escaped),
        "time_to_escape": stepper.steps * dt if escaped else math.nan,
        "time_simulated": stepper.steps * dt,
        "energy_gain": gain if math.isfinite(gain) else 0.0,
        "peak_height": float(np.max(_com_heights(world, states))),
        "peak_rise": float(np.max(energies) - problem.start_energy),
        "final": states[-1],
        "path": states,
    }


def run_trial(
    scene: Scene,
    frame: FrameInput,
    frame_time: float,
    trial: Trial,
    settings: PerturbSettings,
    analysis: AnalyzeSettings,
) -> dict[str, Any]:
    """Run one trial in this process; returns its row of `perturb.parquet`."""
    from .verify import path_certificate

    world = process_world(scene, analysis.collision_tolerance)
    problem = build_problem(
        world, frame.start, analysis.resolution, analysis.max_start_correction, frame.obstacles
    )
    outcome = simulate_trial(problem, frame, frame_time, trial, settings, scene.simulate.joint_damping)
    certified: bool | None = None
    reason, rise = "", math.nan
    if outcome["escaped"] and trial.energy < trial.certify_below and settings.obstacles == "hold":
        reason, _, rise = path_certificate(problem, outcome["path"])
        certified = not reason
    final = outcome["final"]
    names = BASE_COLUMNS + joint_columns(len(final) - len(BASE_COLUMNS))
    return {
        **{k: v for k, v in asdict(trial).items() if k != "certify_below"},
        "obstacles": settings.obstacles,
        "escaped": outcome["escaped"],
        "settled": outcome["settled"],
        "time_to_escape": outcome["time_to_escape"],
        "time_simulated": outcome["time_simulated"],
        "start_energy": problem.start_energy,
        "peak_height": outcome["peak_height"],
        "peak_rise": outcome["peak_rise"],
        "energy_gain": outcome["energy_gain"],
        "certified": certified,
        "certified_rise": rise,
        "certificate": reason,
        **{f"final_{n}": float(v) for n, v in zip(names, final)},
    }


def trial_damage(trial: Trial, output: Any) -> str | None:
    """What is wrong with a stored trial row (None: nothing)."""
    if not isinstance(output, dict) or not {"frame", "level", "trial", "escaped"} <= set(output):
        return "not a trial result"
    if (output["frame"], output["level"], output["trial"], output["seed"]) != (
        trial.frame,
        trial.level,
        trial.trial,
        trial.seed,
    ):
        return "the result of another trial"
    if not isinstance(output["escaped"], bool):
        return "its escaped flag is not true or false"
    return None


# ----------------------------------------------------------------------------- levels and bounds


def frame_bounds(escape: pd.DataFrame | None) -> dict[int, float]:
    """Each analysed frame's best escape-energy bound (J): the least over planners and runs
    (+inf: no run found a path)."""
    if escape is None or escape.empty:
        return {}
    values = escape.groupby("frame")["escape_energy"].min()
    return {int(cast("SupportsInt", f)): float(v) for f, v in values.items()}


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


# ----------------------------------------------------------------------------- the cross-check


def physical(trials: pd.DataFrame, weight: float, tolerance: float) -> pd.Series:
    """Per trial: did the simulation keep to energy conservation — kinetic plus potential energy
    never more than `ENERGY_GAIN_SHARE` of the kick plus m g · tolerance above what the object had
    after it? (Stiff springs and joint-limit or contact corrections can add energy.)"""
    if "energy_gain" not in trials.columns:
        return pd.Series(True, index=trials.index)
    allowance = ENERGY_GAIN_SHARE * trials["energy"] + weight * tolerance
    kept: pd.Series = trials["energy_gain"] <= allowance
    return kept


def cross_check(
    trials: pd.DataFrame, bounds: dict[int, float], weight: float, tolerance: float
) -> pd.DataFrame:
    """One row per frame of `trials`: the frame's bound B (J; NaN: not analysed), the smallest
    kick that escaped (J) in a trial that kept to energy conservation (`physical`), with its
    trial and seed, how many trials did not (`unphysical`), and the `verdict`: 'violation' (an
    escape trajectory certified as an escape path rising less than B − m g · tolerance),
    'suspect' (a kick below that line escaped, but its trajectory is no such path), 'consistent',
    'no escape' (no kick escaped: proves nothing), 'not analysed' or 'not checked' (obstacles
    following their script do work)."""
    rows = []
    margin = weight * tolerance
    for number, group in trials.groupby("frame", sort=True):
        frame = int(cast("SupportsInt", number))
        bound = bounds.get(frame, math.nan)
        kept = physical(group, weight, tolerance)
        escaped = group[group["escaped"].astype(bool) & kept].sort_values(["energy", "trial"])
        escapes = int(group["escaped"].astype(bool).sum())
        row: dict[str, Any] = {"frame": frame, "bound": bound, "margin": margin, "trials": len(group),
                               "escapes": escapes, "unphysical": int((~kept).sum()),
                               "certified_rise": math.nan}  # fmt: skip
        line = bound - margin
        proofs = group[group["certified"].fillna(False).astype(bool)]
        proofs = proofs[proofs["certified_rise"] < line].sort_values(["certified_rise", "trial"])
        below = escaped[escaped["energy"] < line] if not math.isnan(bound) else escaped.iloc[:0]
        first: dict[Any, Any] | None = escaped.iloc[0].to_dict() if len(escaped) else None
        if (group["obstacles"] == "script").any():
            verdict, detail = "not checked", "the obstacles followed their script (they do work)"
        elif first is None and not len(proofs):
            verdict, detail = "no escape", "no kick escaped (this proves nothing)"
        elif math.isnan(bound):
            verdict, detail = "not analysed", "no escape energy stored for this frame"
        elif len(proofs):
            first = proofs.iloc[0].to_dict()
            row["certified_rise"] = rise = float(first["certified_rise"])
            verdict = "violation"
            detail = (f"a kick of {first['energy']:.4g} J escaped along a collision-free path with a peak "
                      f"rise of {rise:.4g} J: the bound {bound:.4g} J is not tight")  # fmt: skip
        elif len(below):
            first = below.iloc[0].to_dict()
            verdict = "suspect"
            why = first["certificate"] or "it was not checked"
            detail = (f"a kick of {first['energy']:.4g} J escaped, below {line:.4g} J, but its trajectory "
                      f"is no escape path below the bound: {why}")  # fmt: skip
        elif first is None:
            verdict, detail = "no escape", "no kick escaped in a trial that kept to energy conservation"
        else:
            verdict = "consistent"
            detail = (f"every escape needed >= {first['energy']:.4g} J (bound {bound:.4g} J, margin "
                      f"{margin:.3g} J)")  # fmt: skip
        rows.append({**row, **_named(first), "verdict": verdict, "detail": detail})
    return pd.DataFrame(rows)


def _named(trial: dict[Any, Any] | None) -> dict[str, Any]:
    """The cross-check's columns naming one trial (so it can be replayed): its kick energy (J),
    level, trial number and seed (NaN and -1 without one)."""
    if trial is None:
        return {"smallest_escape": math.nan, "level": -1, "trial": -1, "seed": -1}
    return {"smallest_escape": float(trial["energy"]), "level": int(trial["level"]),
            "trial": int(trial["trial"]), "seed": int(trial["seed"])}  # fmt: skip


def escape_rates(trials: pd.DataFrame) -> pd.DataFrame:
    """Per (frame, level): energy (J), relative, trials, escapes and the escape probability."""
    grouped = trials.groupby(["frame", "level"], sort=True)
    table = grouped.agg(
        energy=("energy", "first"),
        relative=("relative", "first"),
        trials=("trial", "size"),
        escapes=("escaped", "sum"),
    ).reset_index()
    table["probability"] = table["escapes"] / table["trials"]
    return table


# ----------------------------------------------------------------------------- the stage


@dataclass(frozen=True)
class PerturbResult:
    """What `perturb_run` wrote: every trial's row, and the cross-check per frame."""

    trials: pd.DataFrame
    check: pd.DataFrame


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
    world = process_world(scene, analysis.collision_tolerance)
    weight = world.energy.chain.total_mass * world.energy.gravity
    margin = weight * analysis.collision_tolerance
    inputs = frame_inputs(table, scene)
    times = dict(zip(available, table["time"].astype(float)))
    tasks: list[Trial] = []
    for frame in chosen:
        bound = bounds.get(frame)
        certify_below = -math.inf if bound is None else bound - margin
        if settings.certify == "all":
            certify_below = math.inf
        for level, (energy, rel) in enumerate(frame_levels(frame, bound, energies, relative)):
            tasks += [
                Trial(frame, level, energy, rel, k, trial_seed(settings.seed, frame, level, k), certify_below)
                for k in range(settings.trials)
            ]
    files = world.geometry_digest()
    analysis_part = {
        k: asdict(analysis)[k] for k in ("collision_tolerance", "resolution", "max_start_correction")
    }
    keys = {
        t: inputs_key(["perturb", asdict(t), asdict(settings), analysis_part], inputs[t.frame], scene, files)
        for t in tasks
    }
    store = TaskStore(run, "perturb_tasks", trial_damage)
    n_jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if n_jobs < 1:
        raise SoftfixError(f"--jobs {jobs}: must be >= 1")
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
    path = run.path / PERTURB_PARQUET
    if path.is_file():
        try:
            old, _ = read_table(path, "")
        except RunDirError:
            old = None
        if old is not None and len(old) and "frame" in old.columns:
            redone = {t.frame for t in tasks}
            new = pd.concat([old[~old["frame"].isin(redone)], new], ignore_index=True)
    if not new.empty:
        new = new.sort_values(["frame", "level", "trial"], ignore_index=True)
        new["certified"] = new["certified"].astype("boolean")
    check = (
        cross_check(new, bounds, weight, analysis.collision_tolerance) if not new.empty else pd.DataFrame()
    )
    meta = {
        "settings": asdict(settings),
        "collision_tolerance": analysis.collision_tolerance,
        "weight_n": weight,
        "bounds": {str(k): v for k, v in bounds.items()},
        # (as of writing; `read_perturb` checks again against the escape table of the moment)
        "cross_check": check.to_dict("records"),
        "softfix_version": __version__,
    }
    write_table(new, path, meta)
    return PerturbResult(new, check)


PERTURB_PARQUET = "perturb.parquet"


def read_perturb(run: RunDir) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """A run's trials and their cross-check against the run's current escape table (None: no
    perturb.parquet)."""
    path = run.path / PERTURB_PARQUET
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
