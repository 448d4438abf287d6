"""The `softfix` command: a thin Typer layer over simulate_scene, analyze_run and write_report.

Errors in the user's input end the command with a one-line message and exit code 1.

(Over 400 lines for a reason: it is nine commands' option declarations, each option with its help
text and unit, and each command a few lines calling the Python API; split by command it would
scatter the shared options and the one error handler.)
"""

from __future__ import annotations

import functools
import logging
import math
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import typer
from typer.core import TyperGroup

from .errors import SoftfixError, interruption, stop_on_sigterm
from .scene.planner_names import PLANNER_NAMES
from .version import __version__


def one_line(text: str) -> str:
    """A message on one line (Click's messages may span several)."""
    return " ".join(text.split())


class _OneLineErrors(TyperGroup):
    """Click's own errors (a bad option value, an unknown option, a missing argument) in softfix's
    style: one line `softfix: error: …` and exit code 1, like every other error."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        try:
            code = super().main(*args, **kwargs)  # (without standalone mode an Exit comes back as its code)
            sys.exit(code if isinstance(code, int) else 0)
        except typer.Exit as exc:
            sys.exit(exc.exit_code)
        except typer.Abort as exc:  # (Click's word for a KeyboardInterrupt outside a command's body)
            what, code = interruption(exc.__cause__ or exc.__context__)
            typer.echo(f"softfix: {what}", err=True)
            sys.exit(code)
        except typer.TyperException as exc:  # Click's usage errors
            ctx = getattr(exc, "ctx", None)
            if type(exc).__name__ == "NoArgsIsHelpError" and ctx is not None:
                typer.echo(ctx.get_help())
                sys.exit(0)
            typer.echo(f"softfix: error: {one_line(exc.format_message())}", err=True)
            sys.exit(1)


app = typer.Typer(
    cls=_OneLineErrors,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: "[default: …]" is text, not markup
    help="Escape energies of soft fixtures: how much energy would it take for an object to escape "
    "the grip it is in? Pipeline: simulate SCENE.yaml → analyze → report. All quantities in SI units "
    "(m, kg, s, J, rad).",
)


RUN_HELP = "Run directory [default: the most recently simulated under runs/]."
#: The `--planner` values (the registry's names, `planning.planners`; "all": the paper's comparison).
PLANNER_HELP = f"{', '.join(PLANNER_NAMES)} or all (bitstar and incremental)"
#: The command-line option of each analysis setting (messages name what the user typed).
ANALYZE_OPTIONS = {
    "planners": "--planner", "runs": "--runs", "time_limit": "--time-limit",
    "budget_states": "--budget-states", "seed": "--seed",
    "probe": "--probe", "descent": "--descent", "collision_tolerance": "--tolerance",
    "warm_start": "--warm-start", "stall": "--stall", "planner_stall": "--planner-stall",
    "bound_time": "--bound-time", "bound_cells": "--bound-cells",
}  # fmt: skip


class _EchoHandler(logging.Handler):
    """Log records to whatever stderr is now (a handler holding the stream of its first command
    would write into a closed one when the app is invoked again in the same process)."""

    def emit(self, record: logging.LogRecord) -> None:
        typer.echo(self.format(record), err=True)


@app.callback()
def _setup() -> None:
    """Notes (a mesh being decomposed) and warnings (a hull far from its mesh) as one line each."""
    logger = logging.getLogger("softfix")
    if not logger.handlers:
        handler = _EchoHandler()
        handler.setFormatter(logging.Formatter("softfix: %(message)s"))
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False

    def show(message: Warning | str, category: type[Warning], *_args: object, **_kwargs: object) -> None:
        typer.echo(f"softfix: warning: {message}", err=True)

    warnings.showwarning = show


class Progress:
    """Progress of `total` units of work on standard error: a bar on a terminal; plain lines
    elsewhere (a cluster job, CI, `| tee`), at most every `EVERY` s: `planning: 12/40 tasks,
    35 s elapsed, about 80 s left`."""

    EVERY = 10.0

    def __init__(self, label: str, total: int, unit: str) -> None:
        self.label, self.total, self.unit = label, total, unit
        self.done, self.t0, self.said = 0, time.monotonic(), -math.inf
        self.bar = None
        if sys.stderr.isatty():
            self.bar = typer.progressbar(length=total, label=label, file=sys.stderr)
            self.bar.__enter__()

    def to(self, done: int) -> None:
        """Record that `done` units are finished (resumed work counts at once)."""
        if self.bar is not None:
            self.bar.update(done - self.done)
        self.done = done
        now = time.monotonic()
        if self.bar is None and (now - self.said >= self.EVERY or done >= self.total):
            self.said = now
            elapsed = now - self.t0
            rest = elapsed / done * (self.total - done) if 0 < done < self.total else None
            left = f", about {rest:.0f} s left" if rest is not None else ""
            line = f"{self.label}: {done}/{self.total} {self.unit}, {elapsed:.0f} s elapsed{left}"
            typer.echo(line, err=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)


class LazyProgress:
    """A `Progress` made on the first report, when the total is known: `bar(done, total)` as the
    progress callback of `analyze_run` and `perturb_run`; `close()` when done."""

    def __init__(self, label: str, unit: str) -> None:
        self.label, self.unit = label, unit
        self.bar: Progress | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            self.bar = Progress(self.label, total, self.unit)
        self.bar.to(done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_jobs(jobs: int | None) -> None:
    """Refuse a --jobs value outside 1…4096."""
    if jobs is not None and not 1 <= jobs <= 4096:
        _fail(f"--jobs = {jobs}: must be >= 1 and <= 4096")


def _fail(message: str, code: int = 1) -> NoReturn:
    typer.echo(f"softfix: error: {message}", err=True)
    raise typer.Exit(code)


def user_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn SoftfixError into a one-line message and exit code 1 (128 + the signal for an
    interruption: 130 for Ctrl-C, 143 for SIGTERM), no traceback."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except SoftfixError as exc:
            _fail(str(exc), getattr(exc, "exit_code", 1))
        except OSError as exc:  # a read-only run directory, a full disk, a file where a folder goes
            where = f"{exc.filename}: " if exc.filename else ""
            _fail(f"{where}{exc.strerror or exc}")
        except KeyboardInterrupt as exc:  # (Ctrl-C, or SIGTERM: `errors.Stopped`)
            what, code = interruption(exc)
            typer.echo(f"softfix: {what}", err=True)
            raise typer.Exit(code) from None

    return wrapper


@app.command()
@user_errors
def simulate(
    scene: Path = typer.Argument(..., help="Scene config (YAML)."),
    out: Path = typer.Option(None, "--out", help="Run directory to write [default: runs/<scene name>]."),
    frames: int = typer.Option(
        None, "--frames", help="Number of frames to record [default: simulate.frames]."
    ),
    duration: float = typer.Option(
        None,
        "--duration",
        help="Simulated time in s; 0: the start only [default: simulate.duration].",
    ),
    preview: bool = typer.Option(
        True, "--preview/--no-preview", help="Render DIR/preview/frames.png and drop.gif (headless)."
    ),
) -> None:
    """Drop the object onto the obstacles in PyBullet and record frames to DIR/frames.parquet.

    Also renders a contact sheet and an animated GIF of the drop to DIR/preview/.
    Example: softfix simulate configs/ring_hook.yaml --frames 20
    """
    from dataclasses import replace

    from .scene.checks import check_fields
    from .scene.config import load_scene
    from .scene.specs import SimulateSpec
    from .stages.simulate import frame_steps, simulate_scene

    spec = load_scene(scene)
    given = {k: v for k, v in {"frames": frames, "duration": duration}.items() if v is not None}
    changes = check_fields(SimulateSpec, given, lambda key: f"--{key}")
    spec = replace(spec, simulate=replace(spec.simulate, **changes))
    total = len(frame_steps(spec.simulate.duration, spec.simulate.frames, spec.simulate.time_step))
    bar = Progress("simulating", total, "frames")
    try:
        run = simulate_scene(spec, out, progress=lambda k: bar.to(bar.done + k))
    finally:
        bar.close()
    typer.echo(f"wrote {run.frames} ({total} frames)")
    if preview:
        _preview(run)


@app.command()
@user_errors
def replay(
    scene: Path = typer.Argument(..., help="Scene config (YAML): the object and the obstacles."),
    poses: Path = typer.Argument(
        ...,
        help="CSV or Parquet table of poses in frames.parquet's columns (x, y, z in m, qx … qw, "
        "joint_0 … in rad, optional time in s and obstacle_K_* columns).",
    ),
    out: Path = typer.Option(None, "--out", help="Run directory to write [default: runs/<scene name>]."),
    origin: str = typer.Option(
        "com",
        "--origin",
        help="What x, y, z and the quaternion locate: com (the base link's centre of "
        "mass, as in frames.parquet) or link (the URDF base link frame, as most recorders give).",
    ),
    preview: bool = typer.Option(
        True, "--preview/--no-preview", help="Render DIR/preview/frames.png and drop.gif (headless)."
    ),
) -> None:
    """Bring in poses recorded elsewhere (another simulator, motion capture, a robot) as frames.

    Writes DIR/frames.parquet like `simulate`, so analyze, report and verify work unchanged.
    Example: softfix replay configs/ring_hook.yaml recorded.csv --origin link
    """
    from .scene.config import load_scene
    from .stages.replay import replay_poses

    run = replay_poses(load_scene(scene), poses, out, origin=origin)
    typer.echo(f"wrote {run.frames}")
    if preview:
        _preview(run)


def _preview(run: Any) -> None:
    """Render a run's preview pictures and say where they are."""
    from .report.pictures import write_preview

    seconds = write_preview(run)
    typer.echo(f"wrote {run.path / 'preview'}/frames.png and drop.gif (rendered in {seconds:.1f} s)")


@app.command()
@user_errors
def analyze(
    run: Path = typer.Option(None, "--run", help=RUN_HELP),
    planner: str = typer.Option(
        None,
        "--planner",
        help=f"{PLANNER_HELP} [default: the scene's analyze.planners].",
    ),
    runs: int = typer.Option(
        None, "--runs", help="Independent seeded runs per frame and planner [default: analyze.runs]."
    ),
    time_limit: float = typer.Option(
        None, "--time-limit", help="Planning budget per run in s [default: analyze.time_limit]."
    ),
    budget_states: int = typer.Option(
        None,
        "--budget-states",
        help="Work budget per run: the states it may check (0: none). A run ends at this or the time "
        "limit, whichever comes first; under it a seed gives the same bound on any machine however busy, "
        "unless the time limit comes first (escape.parquet's stopped_by says which did) "
        "[default: analyze.budget_states].",
    ),
    frames: str = typer.Option(
        None, "--frames", help="Frames to analyse: 7, 0,5,9, 10-20 or last [default: all]."
    ),
    jobs: int = typer.Option(None, "--jobs", help="Worker processes [default: all cores]."),
    seed: int = typer.Option(
        None, "--seed", help="Base seed; each (frame, run) derives its own [default: analyze.seed]."
    ),
    probe: bool = typer.Option(
        None,
        "--probe/--no-probe",
        help="Try the trivial sideways-then-down escapes first [default: analyze.probe].",
    ),
    descent: bool = typer.Option(
        None,
        "--descent/--no-descent",
        help="Polish every new best escape path by peak descent [default: analyze.descent].",
    ),
    tolerance: float = typer.Option(
        None, "--tolerance", help="Collision tolerance: penetration depth in m that still counts as free."
    ),
    warm_start: bool = typer.Option(
        None,
        "--warm-start/--no-warm-start",
        help="Offer each run the escape path the same run found for the previous frame (frames then "
        "run in order, one wave of tasks per frame) [default: analyze.warm_start].",
    ),
    stall: float = typer.Option(
        None,
        "--stall",
        help="End a run once its bound has not improved for this many s; 0: use the whole "
        "time limit (so do the first frame's runs with --warm-start) [default: analyze.stall].",
    ),
    planner_stall: str = typer.Option(
        None,
        "--planner-stall",
        help="The stall of some planners, in s, e.g. bitstar=0.4,incremental=1 "
        "(the others take --stall) [default: analyze.planner_stall].",
    ),
    bound_time: float = typer.Option(
        None,
        "--bound-time",
        help="Budget in s of each frame's certified lower bound on its escape energy, proven by branch "
        "and bound over cells after the frame's runs (0 or --no-bound: none) [default: analyze.bound_time].",
    ),
    bound_cells: int = typer.Option(
        None,
        "--bound-cells",
        help="Budget of each frame's lower bound in cells [default: analyze.bound_cells].",
    ),
    no_bound: bool = typer.Option(False, "--no-bound", help="No certified lower bounds (as --bound-time 0)."),
    verify: bool = typer.Option(
        False, "--verify", help="Verify every escape path found afterwards (see `softfix verify`)."
    ),
    force: bool = typer.Option(
        False, "--force", help="Run every task again, even those already stored with the same settings."
    ),
    backend: str = typer.Option(
        "loky", "--backend", help="loky (local worker processes) or dask (a Dask cluster, see --scheduler)."
    ),
    scheduler: str = typer.Option(
        None, "--scheduler", help="Dask scheduler address for --backend dask, e.g. tcp://10.0.0.5:8786."
    ),
) -> None:
    """Estimate an escape-energy upper bound (J) for every frame with BIT* and/or the incremental RRT.

    Writes DIR/escape.parquet, DIR/convergence.parquet and DIR/paths.parquet, and each finished
    task to DIR/tasks/ at once: an interrupted analysis resumes where it stopped when run again.
    Example: softfix analyze --planner bitstar --runs 5 --time-limit 10
    """
    from .planning.escape import escape_stats
    from .runs.rundir import resolve_run
    from .stages.analyze import analyze_run

    planners = _planners(planner) if planner is not None else None
    _check_jobs(jobs)
    rundir = resolve_run(run)
    typer.echo(f"analysing {rundir.path}", err=True)
    progress = LazyProgress("planning", "tasks")

    try:
        escape = analyze_run(
            rundir, frames=frames, jobs=jobs, progress=progress, planners=planners, runs=runs,
            time_limit=time_limit, budget_states=budget_states, seed=seed, probe=probe, descent=descent,
            collision_tolerance=tolerance, warm_start=warm_start, stall=stall, planner_stall=planner_stall,
            bound_time=0.0 if no_bound else bound_time, bound_cells=bound_cells, force=force, backend=backend,
            scheduler=scheduler,
            name_of=lambda key: ANALYZE_OPTIONS.get(key, key),
        )  # fmt: skip
    finally:
        progress.close()
    summary = escape_stats(escape)
    typer.echo(f"wrote {rundir.escape}")
    works = bool(summary["budget_states"].fillna(1).any())  # (some budget in states, or mixed)
    bounds = _frame_bounds(escape)
    width = max(len(name) for name in PLANNER_NAMES)  # (the planner column fits every name)
    typer.echo(f"frame  {'planner':<{width}s}  time limit [s]  " + ("budget [states]  " if works else "")
               + "escape energy [J]      found" + ("  proven lower bound [J]" if bounds else ""))  # fmt: skip
    row: Any  # (a row's fields are the summary's columns, which pandas-stubs cannot know)
    for row in summary.itertuples():
        if row.runs_found:
            value = f"{row.escape_energy_mean:.4f} ± {row.escape_energy_std:.4f}"
        else:
            value = "no escape found"
        limit = f"{row.time_limit:g}" if math.isfinite(row.time_limit) else "mixed"
        states = f"{row.budget_states:.0f}" if math.isfinite(row.budget_states) else "mixed"
        found = f"{row.runs_found}/{row.runs}"
        work = f"{states:>15s}  " if works else ""
        proof = f"  {bounds.get(int(row.frame), '')}" if bounds else ""
        typer.echo(
            f"{row.frame:5d}  {row.planner:<{width}s}  {limit:>14s}  {work}{value:<21s}  {found:>5s}{proof}"
        )
    if verify:
        _verify(rundir)


def _frame_bounds(escape: Any) -> dict[int, str]:
    """Each bounded frame's proven lower bound as the table shows it ('caged (proven)', 'L J',
    'L J (trivial)' for an articulated object's base-only bound, or why there is none)."""
    from .planning.escape import CAGED, frame_intervals

    if "lower_bound" not in escape or not escape["bound_seconds"].astype(float).gt(0).any():
        return {}
    out = {}
    r: Any  # (a row's fields are frame_intervals' columns, which pandas-stubs cannot know)
    for r in frame_intervals(escape).itertuples(index=False):
        if r.caged:
            out[int(r.frame)] = CAGED
        elif math.isfinite(r.lower_bound):
            out[int(r.frame)] = f"{r.lower_bound:.4f}" + (" (trivial)" if r.trivial else "")
        else:
            out[int(r.frame)] = f"none: {r.note}"
    return out


def _verify(rundir: Any, tolerance: float | None = None) -> None:
    """Verify the stored paths of a run, print the outcome, fail on any bad certificate."""
    from .stages.verify import verify_run

    verdicts = verify_run(rundir, tolerance=tolerance)
    bad = verdicts[~verdicts["ok"]] if len(verdicts) else verdicts
    typer.echo(f"verified {len(verdicts)} escape paths: {len(verdicts) - len(bad)} ok, {len(bad)} failed")
    for v in bad.itertuples():
        typer.echo(f"  frame {v.frame} {v.planner} run {v.run}: {v.reason}", err=True)
    if len(bad):
        _fail(f"{len(bad)} escape path(s) failed verification in {rundir.path}")


@app.command("verify")
@user_errors
def verify_command(
    run: Path = typer.Option(None, "--run", help=RUN_HELP),
    tolerance: float = typer.Option(
        None,
        "--tolerance",
        help="Collision tolerance in m to check with [default: the scene's analyze.collision_tolerance].",
    ),
) -> None:
    """Re-check every reported escape: its stored path swept for collisions along every edge.

    Each escape found must have its path stored; the path must start at its frame's start
    configuration, end in the goal region, have no configuration on any edge (not only the states
    planning checked) deeper than the tolerance (m) in an obstacle, and have the reported peak
    energy rise (J, evaluated at 4x the certification's states), with every number finite.
    """
    from .runs.rundir import resolve_run

    _verify(resolve_run(run), tolerance)


@app.command()
@user_errors
def report(
    run: Path = typer.Option(None, "--run", help=RUN_HELP),
    frame: int = typer.Option(
        None, "--frame", help="Frame for the convergence plot [default: highest escape energy]."
    ),
    animate: int = typer.Option(
        None, "--animate", help="Also write an animated GIF of this frame's best escape path."
    ),
    pictures: bool = typer.Option(
        True, "--pictures/--no-pictures", help="Render start and critical configurations of a few frames."
    ),
) -> None:
    """Write energy curves (J per frame), a convergence plot (J over s), renders of the critical
    configurations and a self-contained index.html to DIR/report/."""
    from .report.report import write_report
    from .runs.rundir import resolve_run

    index = write_report(resolve_run(run), frame=frame, animate=animate, pictures=pictures)
    typer.echo(f"report: {index}")


def _levels(text: str | None, option: str) -> list[float] | None:
    """A comma-separated list of numbers (None when not given)."""
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        _fail(f"{option} {text}: expected numbers separated by commas, e.g. 0.5,1,2")


@app.command()
@user_errors
def perturb(
    run: Path = typer.Option(None, "--run", help=RUN_HELP),
    frame: str = typer.Option(
        None, "--frame", help="Frames to kick: 7, 0,5,9, 10-20 or last [default: every analysed frame]."
    ),
    trials: int = typer.Option(20, "--trials", help="Trials per frame and energy level."),
    energies: str = typer.Option(None, "--energies", help="Kick energies in J, e.g. 0.2,0.5,1."),
    relative: str = typer.Option(
        None,
        "--relative",
        help="Kick energies as multiples of each frame's best escape energy "
        "[default: 0.25,0.5,0.75,0.9,1.1,1.5,2,3,4,6,8].",
    ),
    seed: int = typer.Option(0, "--seed", help="Base seed; each trial derives its own."),
    obstacles: str = typer.Option(
        "hold",
        "--obstacles",
        help="hold (articulated obstacles held where the frame recorded them: the "
        "situation the escape energy describes) or script (they go on following their motion script).",
    ),
    duration: float = typer.Option(3.0, "--duration", help="Longest simulated time per trial in s."),
    time_step: float = typer.Option(0.001, "--time-step", help="Simulation time step of the trials in s."),
    certify: str = typer.Option(
        "below",
        "--certify",
        help="below (check the trajectories of escapes below the bound as escape "
        "paths) or all (every escape's: each certified one is a bound of its own; slower).",
    ),
    jobs: int = typer.Option(None, "--jobs", help="Worker processes [default: all cores]."),
    force: bool = typer.Option(False, "--force", help="Run every trial again, even those already stored."),
    backend: str = typer.Option(
        "loky", "--backend", help="loky (local worker processes) or dask (a Dask cluster, see --scheduler)."
    ),
    scheduler: str = typer.Option(
        None, "--scheduler", help="Dask scheduler address for --backend dask, e.g. tcp://10.0.0.5:8786."
    ),
) -> None:
    """Kick the object out of a frame's configuration with random kicks of given kinetic energy (J)
    and count how often it escapes: a physical cross-check of the escape energy.

    A kick of k J that escapes proves the escape energy is at most k (energy is conserved or
    dissipated); one below the stored bound by more than m g × tolerance is reported (exit 1 when
    its trajectory certifies as an escape path). Writes DIR/perturb.parquet; each finished trial
    goes to DIR/perturb_tasks/ at once (resume). Example: softfix perturb --frame 7 --trials 20
    """
    from .perturb.crosscheck import escape_rates
    from .perturb.perturb import perturb_run
    from .runs.rundir import resolve_run

    _check_jobs(jobs)
    rundir = resolve_run(run)
    typer.echo(f"kicking in {rundir.path}", err=True)
    progress = LazyProgress("trials", "trials")

    options = {"trials": "--trials", "seed": "--seed", "obstacles": "--obstacles", "duration": "--duration",
               "time_step": "--time-step", "certify": "--certify"}  # fmt: skip
    try:
        result = perturb_run(
            rundir, frames=frame, energies=_levels(energies, "--energies"),
            relative=_levels(relative, "--relative"), jobs=jobs, progress=progress, force=force,
            backend=backend, scheduler=scheduler, trials=trials, seed=seed, obstacles=obstacles,
            duration=duration, time_step=time_step, certify=certify,
            name_of=lambda key: options.get(key, key),
        )  # fmt: skip
    finally:
        progress.close()
    typer.echo(f"wrote {rundir.perturb}")
    result = result.now()
    typer.echo("frame  kick [J]   relative  escaped")
    row: Any
    for row in escape_rates(result.trials).itertuples():
        rel = f"{row.relative:.3g}" if math.isfinite(row.relative) else "–"
        typer.echo(f"{row.frame:5d}  {row.energy:8.4g}  {rel:>8s}  {row.escapes}/{row.trials}")
    violations = []
    for row in result.check.itertuples():
        bound = f"{row.bound:.4g} J" if math.isfinite(row.bound) else ("not analysed" if math.isnan(row.bound)
                                                                       else "no escape found")  # fmt: skip
        least = f"{row.smallest_escape:.4g} J" if math.isfinite(row.smallest_escape) else "none"
        broke = f" ({row.unphysical} trial(s) broke energy conservation: left out)" if row.unphysical else ""
        typer.echo(
            f"frame {row.frame}: bound {bound}, smallest kick that escaped {least}: {row.verdict}" + broke
        )
        if row.verdict in ("violation", "suspect"):
            replay = f"frame {row.frame}, level {row.level}, trial {row.trial}, seed {row.seed}"
            typer.echo(f"softfix: {'error' if row.verdict == 'violation' else 'warning'}: frame {row.frame}: "
                       f"{row.detail} ({replay})", err=True)  # fmt: skip
            if row.verdict == "violation":
                violations.append(int(row.frame))
    if violations:
        frames_failed = ", ".join(map(str, violations))
        _fail(f"cross-check failed for frame(s) {frames_failed}: physical escapes below the stored "
              "escape-energy bound (results are written)")  # fmt: skip


@app.command()
@user_errors
def validate(
    planner: str = typer.Option(
        None,
        "--planner",
        help=f"{PLANNER_HELP}, each judged by the exit status [default: bitstar and incremental, the "
        "exit status judging bitstar only].",
    ),
    time_limit: float = typer.Option(10.0, "--time-limit", help="Planning budget per run in s."),
    budget_states: int = typer.Option(
        0, "--budget-states", help="Work budget per run: the states it may check (0: none; see analyze)."
    ),
    runs: int = typer.Option(3, "--runs", help="Seeded runs per scene and planner."),
    jobs: int = typer.Option(None, "--jobs", help="Worker processes [default: all cores]."),
    out: Path = typer.Option(Path("runs/validation"), "--out", help="Where to write the runs and tables."),
    descent: str = typer.Option(
        "both", "--descent", help="Peak descent: on (the full pipeline), off (the planner alone) or both."
    ),
) -> None:
    """Run the planners on scenes with closed-form escape energies (J) and score them.

    Prints and writes OUT/validation.{csv,parquet,md}: truth, estimate, relative error, time to
    first solution and to within 5 % and 1 % of the truth (s), with peak descent on and off, and
    each scene's certified lower bound L (J). Exits 1 if a row of a judged planner fails: by
    default BIT*'s (the incremental baseline's rows are the paper's comparison), with --planner
    the named planners'; a row fails on its estimate or on its lower bound (L above the truth or
    the row's upper bound, or a scene of finite truth proven caged).
    """
    from .scene.checks import check_fields
    from .scene.specs import AnalyzeSpec
    from .stages.validation import failures, planners_of
    from .stages.validation import validate as run_validation

    try:
        planners, judged = planners_of(planner)
    except ValueError as exc:
        _fail(f"--planner {planner}: {exc}")
        raise
    given = {"time_limit": time_limit, "runs": runs, "budget_states": budget_states}
    checked = check_fields(AnalyzeSpec, given, ANALYZE_OPTIONS.__getitem__)
    time_limit, runs, budget_states = checked["time_limit"], checked["runs"], checked["budget_states"]
    _check_jobs(jobs)
    descents = {"both": (True, False), "on": (True,), "off": (False,)}.get(descent)
    if descents is None:
        _fail(f"--descent {descent}: choose from on, off, both")

    def announce(k: int, n: int, name: str) -> None:
        each = f"{budget_states} states" if budget_states else f"{time_limit:g} s"
        typer.echo(f"[{k + 1}/{n}] {name}: {len(planners)} planner(s) × {len(descents)} descent setting(s) "
                   f"× {runs} run(s) × {each}", err=True)  # fmt: skip

    table = run_validation(planners, time_limit, runs, out, jobs=jobs, on_case=announce, descents=descents,
                           budget_states=budget_states, judged=judged)  # fmt: skip
    typer.echo((out / "validation.md").read_text())
    typer.echo(f"wrote {out / 'validation.csv'}")
    failed, shown = failures(table, judged)
    if shown:
        typer.echo(f"not judged (the paper's comparison): {', '.join(shown)} not ok")
    if failed:
        _fail("validation failed for " + ", ".join(failed))
    typer.echo(f"validation passed: every row of {', '.join(judged)} is ok")


def _planners(planner: str) -> tuple[str, ...]:
    """The planners a --planner value names ('all': the compared ones)."""
    from .planning.planners import planner_names

    try:
        return planner_names(planner)
    except ValueError as exc:
        _fail(f"--planner {planner}: {exc}")
        raise


@app.command()
def version() -> None:
    """Print the softfix version."""
    typer.echo(__version__)


def main() -> None:
    """Entry point of the `softfix` console script. SIGTERM stops a command as Ctrl-C does
    (results kept, workers stopped, one line, exit code 143)."""
    stop_on_sigterm()
    app()


if __name__ == "__main__":
    main()
