"""One perturbation trial: kick the object out of a frame's configuration, see if it escapes.

The object starts at the frame's start configuration (freed of resting penetrations exactly as
the analysis frees it), the obstacles where the frame recorded them — either held there
(`hold`, the default: the situation an escape energy describes) or following their script from
the frame's time on (`script`: what would happen during the manipulation; the obstacles then do
work). It gets a random kick of kinetic energy k (`kick`), and the world is stepped as the drop
simulation steps it (`motion`: springs, stiff obstacle joints) until the object escapes — its
base leaves the reach box, the planners' goal region: beside, above or below all obstacles —,
settles (kinetic energy below `SETTLE_SHARE` · m g R for `SETTLE_TIME` s) or `duration` s have
passed. Its trajectory (the configuration every `RECORD_EVERY` steps) can be checked as an
escape path (`verify.path_certificate`); its energy gain — how far kinetic plus potential energy
ever rose above what the object had after the kick — says whether the simulation kept to energy
conservation.

A band (`scene.is_band`) is kicked the same way (`kick.band_velocity`: its points' velocities,
kinetic energy ½ m |ẋ|²) and moved by the band simulation's own step (`band_motion.BandMotion`,
its contacts settled before each recorded state as before each recorded frame); it has escaped
when it is in its planners' goal region, beyond one face of the obstacles' box
(`band_problem.BandProblem.in_goal`). A band of mass 0 cannot be kicked (`perturb` says so).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from ..errors import SoftfixError
from ..physics.band_motion import BandMotion, obstacle_script
from ..physics.motion import ObstacleScript, Stepper, held_scripts, scene_scripts
from ..physics.world import World
from ..planning.band_problem import BandProblem
from ..planning.problem import EscapeProblem, goal_distance
from ..runs.tasks import AnalyzeSettings, FrameInput, scene_frame_problem, state_names
from ..scene.checks import check_fields, setting
from ..scene.specs import BandSpec, Scene
from .kick import band_velocity, kinetic_energy_now, mass_matrix, random_velocity, set_velocity

#: Obstacle modes: held at the frame's configuration, or following their script.
OBSTACLE_MODES = ("hold", "script")
#: Which escapes have their trajectories certified: those the cross-check needs, or all.
CERTIFY_MODES = ("below", "all")
#: Settled: kinetic energy below this share of m g R (R the object's reach) for SETTLE_TIME s.
SETTLE_SHARE = 1e-4
SETTLE_TIME = 0.25
#: Steps between kinetic-energy checks, and between recorded trajectory states.
CHECK_EVERY = 10
RECORD_EVERY = 4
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
    moving = scene_scripts(world, world.scene, hold_others=False)
    bodies = {s.body for s in moving}
    return moving + [s for s in held if s.body not in bodies]


@dataclass
class Motion:
    """What a trial steps, for either kind of object: `step()` advances one time step (`settle`:
    finish its contacts before the state is recorded, as the drop simulation does before a
    frame), `configuration()` the object's configuration now, `kinetic()` its kinetic energy (J)."""

    step: Callable[[bool], None]
    configuration: Callable[[], np.ndarray]
    kinetic: Callable[[], float]


def kicked_object(problem: EscapeProblem, frame: FrameInput, frame_time: float, trial: Trial,
                 settings: PerturbSettings, damping: float) -> Motion:  # fmt: skip
    """The rigid or articulated object kicked out of the problem's start, stepped by PyBullet
    (`motion.Stepper`, joint damping `damping` N·m·s/rad)."""
    world = problem.world
    world.set_configuration(problem.start)
    velocity = random_velocity(
        np.random.default_rng(trial.seed), mass_matrix(world), trial.energy, world.object_radius()
    )
    set_velocity(world, velocity)
    t0 = frame_time if settings.obstacles == "script" else 0.0
    dt = trial_time_step(settings, world.scene)
    stepper = Stepper(world, _scripts(world, frame, settings.obstacles), dt, damping, t0)
    return Motion(lambda settle: stepper.step(), world.get_configuration, lambda: kinetic_energy_now(world))


def kicked_band(problem: BandProblem, frame_time: float, trial: Trial, settings: PerturbSettings) -> Motion:
    """The band kicked out of the problem's start (`kick.band_velocity`), its points moved by
    `band_motion.BandMotion` as the drop simulation moves them (its damping `object.band.damping`
    1/s; the obstacles held where the frame has them, or placed on their script)."""
    world = problem.world
    scene, spec = world.scene, world.scene.object
    assert isinstance(spec, BandSpec)
    place = obstacle_script(world, scene) if settings.obstacles == "script" else None
    t0 = frame_time if settings.obstacles == "script" else 0.0
    motion = BandMotion(world.model, problem.start, trial_time_step(settings, scene), spec.damping, world,
                        place, t0)  # fmt: skip
    motion.v = band_velocity(np.random.default_rng(trial.seed), world.model, trial.energy).reshape(-1, 3)

    def step(settle: bool) -> None:
        motion.step()
        if settle:
            motion.settle()

    return Motion(step, lambda: motion.configuration, motion.kinetic)


def simulate_trial(
    problem: EscapeProblem | BandProblem,
    frame: FrameInput,
    frame_time: float,
    trial: Trial,
    settings: PerturbSettings,
    damping: float,
) -> tuple[dict[str, Any], np.ndarray]:
    """Kick the object out of `problem`'s start and simulate (a band: `kicked_band`, whose own
    damping applies; otherwise `kicked_object` with joint damping `damping` N·m·s/rad); returns
    the trial's outcome (`escaped`, `settled`, `time_to_escape` and `time_simulated` in s,
    `energy_gain`, `peak_rise` in J, `peak_height` of the centre of mass in m) and its recorded
    trajectory (configurations every `RECORD_EVERY` steps, the last one where it escaped or
    stopped). Escaped: in the problem's goal region (a rigid object's base out of the reach box;
    a band beyond one face of the obstacles' box)."""
    world = problem.world
    if isinstance(problem, BandProblem):
        motion = kicked_band(problem, frame_time, trial, settings)
        in_goal: Callable[[np.ndarray], bool] = problem.in_goal
    else:
        motion = kicked_object(problem, frame, frame_time, trial, settings, damping)
        lo, hi = problem.reach_lower, problem.reach_upper

        def in_goal(config: np.ndarray) -> bool:
            return goal_distance(lo, hi, config) == 0.0

    dt = trial_time_step(settings, world.scene)
    settle = SETTLE_SHARE * world.energy.weight * world.object_radius()
    path = [problem.start]
    escaped = settled = in_goal(problem.start)
    still, gain = 0.0, -math.inf
    budget = problem.start_energy + trial.energy  # J: what the object has in all after the kick
    steps, done = int(round(settings.duration / dt)), 0
    recorded = True
    config = problem.start
    while not (escaped or settled) and done < steps:
        done += 1
        motion.step(done % RECORD_EVERY == 0)
        config = motion.configuration()
        escaped = in_goal(config)
        recorded = escaped or done % RECORD_EVERY == 0
        if recorded:
            path.append(config)
        if done % CHECK_EVERY == 0:
            kinetic = motion.kinetic()
            gain = max(gain, kinetic + world.energy.total_one(config) - budget)
            still = still + CHECK_EVERY * dt if kinetic < settle else 0.0
            settled = still >= SETTLE_TIME
    if not recorded:
        path.append(config)
    states = np.asarray(path)
    outcome = {
        "escaped": bool(escaped),
        "settled": bool(settled and not escaped),
        "time_to_escape": done * dt if escaped else math.nan,
        "time_simulated": done * dt,
        "energy_gain": gain if math.isfinite(gain) else 0.0,
        # Σ mᵢ g zᵢ / (M g): the centre of mass's height
        "peak_height": float(np.max(world.energy.gravitational(states)) / world.energy.weight),
        "peak_rise": float(np.max(world.energy.total(states)) - problem.start_energy),
    }
    return outcome, states


def run_trial(
    scene: Scene,
    frame: FrameInput,
    frame_time: float,
    trial: Trial,
    settings: PerturbSettings,
    analysis: AnalyzeSettings,
) -> dict[str, Any]:
    """Run one trial in this process; returns its row of `perturb.parquet`."""
    from ..stages.verify import path_certificate

    world, problem = scene_frame_problem(scene, frame, analysis)
    outcome, path = simulate_trial(problem, frame, frame_time, trial, settings, scene.simulate.joint_damping)
    certified: bool | None = None
    reason, rise = "", math.nan
    if outcome["escaped"] and trial.energy < trial.certify_below and settings.obstacles == "hold":
        reason, _, rise = path_certificate(problem, path)
        certified = not reason
    names = state_names(world)
    return {
        **{k: v for k, v in asdict(trial).items() if k != "certify_below"},
        "obstacles": settings.obstacles,
        **outcome,
        "start_energy": problem.start_energy,
        "certified": certified,
        "certified_rise": rise,
        "certificate": reason,
        **{f"final_{n}": float(v) for n, v in zip(names, path[-1])},
    }


def trial_damage(trial: Trial, output: Any) -> str | None:
    """What is wrong with a stored trial row (None: nothing)."""
    if not isinstance(output, dict) or not {"frame", "level", "trial", "seed", "escaped"} <= set(output):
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
