"""softfix benchmarks (not tests): rates, convergence with and without peak descent, the starfish's
rise, scaling with degrees of freedom, and parallel scaling.

Written to benchmarks/RESULTS.md and benchmarks/results.json by `make bench`:

1. Rates, per scene on one core: validity checks and energy evaluations per second on random
   configurations in the search bounds, and each planner's iterations and states checked per
   second in one run from the scene's start with the probe and peak descent off.
2. Convergence, per scene, planner and descent setting: time to first solution and to within 5 %
   and 1 % of the truth (analytic scenes) or of a stored reference (dynamic scenes: references.py),
   median over `SEEDS` seeds. "Off" is `--no-descent`: the planner alone (after the trivial-escape
   probe); "on" the full pipeline. OMPL's BIT* (`bitstar-ompl`) is measured alone on the dynamic
   scenes and ring_peg. The fish's last frame also seed by seed: each run's time and states to
   within 2 % (issue 36's target), the worst run, the lowest and highest final bound.
3. The starfish in the closing gripper: per frame of the rise and of the closed roof, how many runs
   of each planner found a path and their median bound (planner alone).
4. Degrees of freedom: chains of 2, 4, 8 and 12 links (the same 0.24 m, 0.1 kg) resting in the
   fish's bowl, both planners after the probe and BIT*'s full pipeline: time and states to within
   5 % and 1 % of the reference, median and worst seed, lowest and highest final bound.
   Long runs agree: `LONG_SEEDS` (BENCH_LONG_SEEDS, default 3) runs of BIT*'s full pipeline at the
   fish's last frame of `LONG_SECONDS` (BENCH_LONG_SECONDS, default 120) s of wall-clock each — a
   time budget even under BENCH_STATES, as issue 36 asks for 120 s runs; the states each checked are
   shown — two at a time (about 2 × 120 s): final bounds and their spread (max / min − 1).
5. Parallel scaling: the same ring-hook analysis with `--jobs 1` and `--jobs 2`.
The Targets table checks issue 36's targets from these numbers (BIT*'s full pipeline: every seed of
the fish within 2 % and of each chain within 1 % in ≤ 10 s, the long runs within 1 % of each other)
beside the earlier planner issue's.
6. Every planner in the same budget (`make bench-planners`, `python benchmarks/bench.py --planners`,
   also part of `make bench`): each planner of the registry — the paper's two and OMPL's for
   comparison — really alone (no probe, no descent) for `PLANNERS_SECONDS` s (default 10, a time
   budget: the planners check states at very different costs), `PLANNERS_SEEDS` seeds (default 3),
   on `PLANNER_SCENES`: found, median bound, gap to the truth or stored reference, time to the
   first solution, the worst overrun. Written to benchmarks/planners.json and to its own section
   of RESULTS.md (between `PLANNERS_BEGIN` and `PLANNERS_END`, kept when the rest is rewritten);
   `--planners --rewrite` remakes the section from planners.json.

Budgets can be changed with BENCH_SECONDS (convergence runs, default 10 s). BENCH_STATES gives the
convergence, starfish and chain runs a work budget instead (states checked per run, the same for
every machine: see `softfix_cli.planning.clock`; a reference run gets as many more as its seconds are
more), with the time limits then `BENCH_TIME_CAP` (default 5) times longer, only as a cap; the tables
then also give the states each run took to within 5 % and 1 %, which do not depend on the machine.
BENCH_SEEDS (default 5) sets the number of seeds and BENCH_OUT (default benchmarks/) where
RESULTS.md and results.json go: a quick look at the machinery without touching the committed files is
`BENCH_OUT=/tmp/b BENCH_STATES=2000 BENCH_SEEDS=2 BENCH_LONG_SECONDS=5 python benchmarks/bench.py`
(about 6 min on 2 cores, mostly the rates and the scaling, which no knob shortens).
"""

from __future__ import annotations

import json
import math
import os
import platform
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import references
from joblib import Parallel, delayed

from softfix_cli.physics.world import process_world
from softfix_cli.planning.planners import COMPARED, REGISTRY
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from softfix_cli.runs.rundir import read_frames
from softfix_cli.scene.config import load_scene, scene_from_dict
from softfix_cli.scene.frames import frame_configurations, frame_obstacles
from softfix_cli.scene.specs import Scene
from softfix_cli.stages.analyze import analyze_run, task_seed
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES

ROOT = Path(__file__).resolve().parent.parent
OUT = Path(os.environ.get("BENCH_OUT", ROOT / "benchmarks"))
SAMPLES = 20000
RATE_SECONDS = 5.0
CONVERGE_SECONDS = float(os.environ.get("BENCH_SECONDS", "10"))
#: Seconds of the two runs that make a reference where no stored one applies (references.py).
REFERENCE_SECONDS = float(os.environ.get("BENCH_REFERENCE_SECONDS", "60"))
SEEDS = int(os.environ.get("BENCH_SEEDS", "5"))
#: The benchmark's seeds: k = 100, 101, ... (task seeds `task_seed(0, frame, k)`). BIT*'s constants
#: (batch size, focus share, rewire factor, draping) were tuned on k = 0–4 of these scenes; from
#: softfix 0.3.13 the tables are measured on seeds that played no part in that (BENCH_FIRST_SEED=0
#: gives the tuning seeds back).
FIRST_SEED = int(os.environ.get("BENCH_FIRST_SEED", "100"))
SEED_RANGE = range(FIRST_SEED, FIRST_SEED + SEEDS)
#: A work budget per convergence run (states; 0: none, the time limit alone decides).
CONVERGE_STATES = int(os.environ.get("BENCH_STATES", "0"))
#: With a work budget, the time limits are this many times longer: a cap, not the budget.
TIME_CAP = float(os.environ.get("BENCH_TIME_CAP", "5")) if CONVERGE_STATES else 1.0
PLANNERS = COMPARED  # the paper's comparison: softfix's BIT* and the incremental baseline
TRUTHS = {case.name: case for case in CASES}
#: Closed-form truths of scenes outside the validation suite (J): the mesh cup's m g H, the slot
#: box's m g (H + t) (derived in scenes/meshes/slot_box.yaml).
MESH_TRUTHS = {"sphere_cup_mesh": 0.2 * 9.81 * 0.15, "slot_box": 0.03 * 9.81 * 0.17}
#: Scenes that played no part in choosing any of BIT*'s constants, reported apart: a bar in a
#: closed mesh box (CoACD-decomposed) that must turn by 90° to leave through the lid's slot.
UNTUNED = [("slot_box", ROOT / "scenes" / "meshes" / "slot_box.yaml", 0)]

#: (label, config, frame): dynamic scenes are simulated and analysed at the given frame.
SCENES = [
    ("ring_peg", ROOT / "scenes" / "validation" / "ring_peg.yaml", 0),
    ("box_slot", ROOT / "scenes" / "validation" / "box_slot.yaml", 0),
    ("sphere_cup", ROOT / "scenes" / "validation" / "sphere_cup.yaml", 0),
    ("sphere_cup_mesh", ROOT / "configs" / "sphere_cup_mesh.yaml", 0),
    ("ring_hook", ROOT / "configs" / "ring_hook.yaml", "last"),
    # Meshes decomposed by V-HACD (convex hulls): harder for the collision checker.
    ("ring_hook_mesh", ROOT / "configs" / "ring_hook_mesh.yaml", "last"),
    ("fish_bowl", ROOT / "configs" / "fish_bowl.yaml", "last"),
    ("starfish_gripper", ROOT / "configs" / "starfish_gripper.yaml", 13),
]
#: Scenes measured with both planners, peak descent on and off.
CONVERGENCE_SCENES = ("ring_peg", "box_slot", "sphere_cup_mesh", "ring_hook", "ring_hook_mesh", "fish_bowl")
#: Scenes where OMPL's BIT* is measured too (planner alone).
OMPL_SCENES = ("ring_peg", "ring_hook", "ring_hook_mesh", "fish_bowl")
#: The scenes of "every planner in the same budget": two truths (the open cup, the ring threaded on
#: a peg) and the ring-hook's last frame (a stored reference).
PLANNER_SCENES = ("sphere_cup", "ring_peg", "ring_hook")
PLANNERS_SECONDS = float(os.environ.get("PLANNERS_SECONDS", "10"))
PLANNERS_SEEDS = int(os.environ.get("PLANNERS_SEEDS", "3"))
#: Markers of that section in RESULTS.md.
PLANNERS_BEGIN = "<!-- bench.py --planners: begin (generated by `make bench-planners`; reruns replace it) -->"
PLANNERS_END = "<!-- bench.py --planners: end -->"
#: Starfish frames: the rise as thumb C stands up (8–16) and the closing roof (19, 22).
STARFISH_FRAMES = (8, 13, 16, 19, 22)
CHAIN_LINKS = (2, 4, 8, 12)
#: "Long runs agree": this many runs (seeds k = BENCH_FIRST_SEED, ...) of BIT*'s full pipeline at the
#: fish's last frame, of this many seconds each (wall-clock).
LONG_SEEDS = int(os.environ.get("BENCH_LONG_SEEDS", "3"))
LONG_SECONDS = float(os.environ.get("BENCH_LONG_SECONDS", "120"))
#: Issue 36's targets: every seed of BIT*'s full pipeline within `FISH_TARGET` of the fish's
#: reference and within `CHAIN_TARGET` of each chain's, in at most `TARGET_SECONDS` s; the long runs'
#: final bounds within `LONG_TARGET` of each other (max / min − 1).
FISH_TARGET, CHAIN_TARGET, LONG_TARGET, TARGET_SECONDS = 0.02, 0.01, 0.01, 10.0


class Start:
    """A scene and one of its frames: the start configuration and the obstacles' configurations."""

    def __init__(self, scene: Scene, start: np.ndarray, obstacles: list[np.ndarray] | None) -> None:
        self.scene, self.start, self.obstacles = scene, start, obstacles

    def problem(self):
        world = process_world(self.scene, self.scene.analyze.collision_tolerance)
        a = self.scene.analyze
        return world, build_problem(world, self.start, a.resolution, a.max_start_correction, self.obstacles)


def starts(scene: Scene, tmp: Path) -> list[Start]:
    """Every frame of a scene (simulated if dynamic), in order."""
    frames, scene, _ = read_frames(simulate_scene(scene, tmp / scene.name))
    obstacles = frame_obstacles(frames, len(scene.obstacles))
    return [Start(scene, config, obstacles[row] if obstacles else None)
            for row, config in enumerate(frame_configurations(frames))]  # fmt: skip


def prepare(scene: Scene, frame: str | int, tmp: Path) -> Start:
    """The chosen frame of a scene (simulated if dynamic)."""
    frames = starts(scene, tmp)
    return frames[-1 if frame == "last" else int(frame)]


def random_configs(problem, n: int, rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    pos = rng.uniform(problem.lower, problem.upper, (n, 3))
    joints = rng.uniform(problem.joint_lower, problem.joint_upper, (n, len(problem.joint_lower)))
    return np.concatenate([pos, q, joints], axis=1)


def rate(fn, items) -> float:
    t = time.perf_counter()
    for item in items:
        fn(item)
    return len(items) / (time.perf_counter() - t)


def bench_rates(label: str, start: Start) -> dict:
    world, problem = start.problem()
    configs = random_configs(problem, SAMPLES, np.random.default_rng(0))
    row = {
        "scene": label,
        "dof": 6 + world.chain.dof_count,
        "search_box_m3": float(np.prod(problem.upper - problem.lower)),
        "validity_checks_per_s": rate(world.in_collision, configs),
        "energy_evals_per_s": rate(world.energy.total_one, configs),
    }
    t = time.perf_counter()
    world.energy.total(configs)
    row["batched_energy_evals_per_s"] = SAMPLES / (time.perf_counter() - t)
    for planner in PLANNERS:
        result = run_planner(problem, planner, seed=1, time_limit=RATE_SECONDS, probe=False, descent=False)
        row[f"{planner}_iterations_per_s"] = result.iterations / result.time_used
        row[f"{planner}_overrun_s"] = result.overrun
        row[f"{planner}_states_checked_per_s"] = result.validity_checks / result.time_used
    return row


def states_for(seconds: float) -> int:
    """The work budget of a run that would have `seconds` s (0: no work budget)."""
    return round(CONVERGE_STATES * seconds / CONVERGE_SECONDS) if CONVERGE_STATES else 0


#: The settings a convergence run can have (descent and the trivial-escape probe): "on" the full
#: pipeline; "off" `--no-descent`, the planner after the probe (whose path, where it finds one, joins
#: BIT*'s graph and steers its samples); "none" the planner really alone (no probe, no descent).
MODES = {"on": (True, True), "off": (False, True), "none": (False, False)}
#: How the tables name the modes.
MODE_LABEL = {"on": "on", "off": "off (after the probe)", "none": "off, no probe (alone)"}


def converge_run(start: Start, planner: str, seed: int, seconds: float, mode: str | bool,
                 by_work: bool = True) -> dict:  # fmt: skip
    """One run of `seconds` s (with `BENCH_STATES` and `by_work`: of its work budget, `states_for`)
    in one of `MODES` (True / False: "on" / "off"); its trace (in s and in states checked), own
    planner bound, time to first solution and rates."""
    mode = {True: "on", False: "off"}.get(mode, mode) if isinstance(mode, bool) else mode
    descent, probe = MODES[mode]
    _, problem = start.problem()
    states = states_for(seconds) if by_work else 0
    result = run_planner(problem, planner, seed, seconds * (TIME_CAP if states else 1.0), descent=descent,
                         probe=probe, budget_states=states or None)  # fmt: skip
    return {
        "planner": planner,
        "mode": mode,
        "seed": seed,
        "trace": result.trace,
        "trace_states": result.trace_states,
        "escape_energy": result.escape_energy,
        "planner_energy": result.planner_energy,
        "first": result.time_to_first_solution if result.found else math.inf,
        "iterations_per_s": result.iterations / max(result.time_used, 1e-9),
        "checks_per_s": result.validity_checks / max(result.time_used, 1e-9),
        "states_used": result.states_used,
        "stopped_by": result.stopped_by,
        "time_used": result.time_used,
        "overrun": result.overrun,
    }


def time_within(trace: list[tuple[float, float]], target: float) -> float:
    return next((t for t, bound in trace if bound <= target), math.inf)


def states_within(run: dict, target: float) -> float:
    """The states a run had checked when its bound first came within `target` (J; inf: never)."""
    return next((float(n) for n, (_, bound) in zip(run["trace_states"], run["trace"]) if bound <= target),
                math.inf)  # fmt: skip


#: The fractions above the reference at which the tables time the runs (5 %, 2 %: issue 36's target
#: for the fish, 1 %: its target for the chains).
FRACTIONS = (0.05, 0.02, 0.01)


def summarise(runs: list[dict], reference: float) -> dict:
    """Medians over the runs of one planner and descent setting, the worst run beside them (the
    latest to come within each of `FRACTIONS`, inf if one never did), the lowest and highest final
    bound, each run's own numbers (`per_run`, by seed) and how many a time limit cut short, under a
    work budget."""
    out = {"first_s": float(np.median([r["first"] for r in runs])),
           "found": sum(math.isfinite(r["escape_energy"]) for r in runs), "runs": len(runs),
           "overrun_s": float(max(r["overrun"] for r in runs))}  # fmt: skip
    per_run = [{"k": r.get("k"), "seed": r["seed"], "final_J": float(r["escape_energy"]),
                "states_used": int(r["states_used"]), "time_used_s": float(r["time_used"])}
               for r in runs]  # fmt: skip
    for frac in FRACTIONS:
        target, pct = reference * (1 + frac), round(frac * 100)
        times = [time_within(r["trace"], target) for r in runs]
        states = [states_within(r, target) for r in runs]
        out[f"to_{pct}pct_s"], out[f"to_{pct}pct_states"] = float(np.median(times)), float(np.median(states))
        out[f"to_{pct}pct_s_worst"], out[f"to_{pct}pct_states_worst"] = float(max(times)), float(max(states))
        for row, t, n in zip(per_run, times, states):
            row[f"to_{pct}pct_s"], row[f"to_{pct}pct_states"] = float(t), n
    out["cut_by_time"] = sum(r["stopped_by"] == "time" for r in runs) if CONVERGE_STATES else 0
    out["final_J"] = float(np.median([r["escape_energy"] for r in runs]))
    out["worst_J"] = float(np.max([r["escape_energy"] for r in runs]))
    out["min_J"] = float(np.min([r["escape_energy"] for r in runs]))
    out["shortest_run_s"] = float(min(r["time_used"] for r in runs))
    out["iterations_per_s"] = float(np.median([r["iterations_per_s"] for r in runs]))
    out["checks_per_s"] = float(np.median([r["checks_per_s"] for r in runs]))
    out["per_run"] = per_run
    return out


def bench_convergence(label: str, start: Start, settings: list[tuple[str, str]], seconds: float,
                      seeds: range | None = None, by_work: bool = True) -> dict:  # fmt: skip
    """Runs of every (planner, mode) setting (`MODES`), one per seed of `seeds` (task seeds
    `task_seed(0, 0, k)`; `by_work`: under `BENCH_STATES`' work budget, if set), against the truth or
    the stored reference (`references.py`; if none applies to this frame, the lowest bound of two
    `REFERENCE_SECONDS` runs and all runs, said as "own runs"), and how many runs ended below a
    stored reference."""
    # (seed by seed, every setting in turn: a change in the machine's load falls on all settings alike)
    calls = [delayed(converge_run)(start, p, task_seed(0, 0, k), seconds, m, by_work)
             for k in (seeds or SEED_RANGE) for p, m in settings]  # fmt: skip
    stored = None
    if label in TRUTHS or label in MESH_TRUTHS:
        reference = MESH_TRUTHS[label] if label in MESH_TRUTHS else TRUTHS[label].truth(start.scene)
        source = "truth"
    else:
        stored = references.lookup(f"bench/{label}", start)
        source = "stored" if stored is not None else "own runs"
        if stored is None:
            calls += [delayed(converge_run)(start, p, 7, REFERENCE_SECONDS, True, by_work) for p in PLANNERS]
    runs = Parallel(n_jobs=2)(calls)
    for run, k in zip(runs, [k for k in (seeds or SEED_RANGE) for _ in settings]):
        run["k"] = k  # the benchmark's seed k of the run (the reference runs after them have none)
    if source == "stored":
        reference = stored
    elif source == "own runs":
        reference = min(r["escape_energy"] for r in runs)
        runs = runs[: -len(PLANNERS)]
    below = sum(r["escape_energy"] < reference * (1 - 1e-9) for r in runs)
    row: dict = {"scene": label, "reference_J": reference, "reference_source": source, "runs_below": below,
                 "seeds": [min(seeds or SEED_RANGE), max(seeds or SEED_RANGE)], "settings": {}}  # fmt: skip
    for p, m in settings:
        mine = [r for r in runs if r["planner"] == p and r["mode"] == m]
        row["settings"][f"{p}|{m}"] = summarise(mine, reference)
    return row


def bench_starfish(tmp: Path) -> list[dict]:
    """Per starfish frame: runs that found a path and their median bound, per planner (alone)."""
    scene = load_scene(ROOT / "configs" / "starfish_gripper.yaml")
    frames, scene, _ = read_frames(simulate_scene(scene, tmp / "starfish_frames"))
    obstacles = frame_obstacles(frames, len(scene.obstacles))
    configs = frame_configurations(frames)
    rows = []
    for frame in STARFISH_FRAMES:
        start = Start(scene, configs[frame], obstacles[frame] if obstacles else None)
        calls = [delayed(converge_run)(start, p, task_seed(0, frame, k), CONVERGE_SECONDS, "off")
                 for p in PLANNERS for k in SEED_RANGE]  # fmt: skip
        runs = Parallel(n_jobs=2)(calls)
        row = {"frame": frame, "time_s": float(frames["time"].iloc[frame])}
        for p in PLANNERS:
            values = np.array([r["escape_energy"] for r in runs if r["planner"] == p])
            finite = values[np.isfinite(values)]
            row[f"{p}_found"] = int(len(finite))
            row[f"{p}_median_J"] = float(np.median(finite)) if len(finite) else math.inf
        rows.append(row)
    return rows


def chain_scene(links: int) -> Scene:
    """A chain of `links` capsules (0.24 m, 0.1 kg, ±0.5 rad joints with springs) dropped into the
    fish's bowl."""
    return scene_from_dict({
        "name": f"chain{links}_bowl",
        "object": {"asset": "chain", "params": {"links": links, "link_length": 0.24 / links, "radius": 0.01,
                                                "mass": 0.1, "joint_limit": 0.5},
                   "position": [-0.1, 0.0, 0.08], "stiffness": 0.02},
        "obstacles": [{"asset": "bowl", "params": {"radius": 0.25, "depth": 0.12, "thickness": 0.01,
                                                   "rings": 6, "rim_radius": 0.01}}],
        "simulate": {"duration": 1.0, "frames": 2, "time_step": 0.0005, "joint_damping": 0.0002},
    })  # fmt: skip


#: The chains' settings: both planners after the probe, and BIT*'s full pipeline (issue 36's target).
CHAIN_SETTINGS = [("bitstar", "on"), *((p, "off") for p in PLANNERS)]


def bench_dof(tmp: Path) -> list[dict]:
    """Time and states to within 5 % and 1 % per planner (after the probe) and for BIT*'s full
    pipeline, for chains of more and more links in the bowl."""
    rows = []
    for links in CHAIN_LINKS:
        start = prepare(chain_scene(links), "last", tmp)
        row = bench_convergence(f"chain{links}", start, CHAIN_SETTINGS, CONVERGE_SECONDS)
        row["dof"] = 6 + links - 1
        rows.append(row)
    return rows


def bench_long(start: Start) -> dict:
    """`LONG_SEEDS` runs of BIT*'s full pipeline at the fish's last frame, each of `LONG_SECONDS` s of
    wall-clock (a time budget even under BENCH_STATES: issue 36 asks for runs of 120 s; the states
    each checked are kept beside), two at a time: their final bounds and spread (max / min − 1)."""
    seeds = range(FIRST_SEED, FIRST_SEED + LONG_SEEDS)
    calls = [delayed(converge_run)(start, "bitstar", task_seed(0, 0, k), LONG_SECONDS, "on", False)
             for k in seeds]  # fmt: skip
    t0 = time.perf_counter()
    runs = Parallel(n_jobs=2)(calls)
    reference = references.lookup("bench/fish_bowl", start)
    finals = [float(r["escape_energy"]) for r in runs]
    return {
        "scene": "fish_bowl",
        "seconds": LONG_SECONDS,
        "reference_J": reference if reference is not None else math.nan,
        "runs": [
            {
                "k": k,
                "seed": r["seed"],
                "final_J": float(r["escape_energy"]),
                "states_used": int(r["states_used"]),
                "time_used_s": float(r["time_used"]),
                "overrun_s": float(r["overrun"]),
            }
            for k, r in zip(seeds, runs)
        ],  # fmt: skip
        "spread": max(finals) / min(finals) - 1 if all(map(math.isfinite, finals)) else math.inf,
        "wall_s": time.perf_counter() - t0,
    }


def bench_planners(tmp: Path) -> dict:
    """Every planner of the registry alone (no probe, no descent) on `PLANNER_SCENES`, the same
    time budget and seeds for each (`bench_convergence`)."""
    seeds = range(FIRST_SEED, FIRST_SEED + PLANNERS_SEEDS)
    settings = [(p, "none") for p in REGISTRY]
    rows, load, t0 = [], os.getloadavg()[0], time.perf_counter()
    for label, config, frame in SCENES:
        if label in PLANNER_SCENES:
            start = prepare(load_scene(config), frame, tmp)
            rows.append(bench_convergence(label, start, settings, PLANNERS_SECONDS, seeds, by_work=False))
    return {"seconds": PLANNERS_SECONDS, "seeds": [seeds.start, seeds.stop - 1], "rows": rows,
            "date": time.strftime("%Y-%m-%d"), "wall_s": time.perf_counter() - t0,
            "load": [load, os.getloadavg()[0]]}  # fmt: skip


def planners_section(data: dict) -> str:
    """RESULTS.md's section of `bench_planners` (between `PLANNERS_BEGIN` and `PLANNERS_END`)."""
    first, last = data["seeds"]
    out = [
        PLANNERS_BEGIN,
        f"## Every planner in the same budget (runs of {data['seconds']:g} s, seeds k = {first}–{last}; "
        f"{data['date']})\n",
        f"Written by `make bench-planners` in {data['wall_s']:.0f} s; the machine's 1-minute load "
        f"average was {data['load'][0]:.1f} when it started and {data['load'][1]:.1f} when it ended "
        "(2 cores: above 2, other work shared them).\n",
        "Each planner of the registry really alone — no trivial-escape probe, no peak descent — for "
        "the same wall-clock time: softfix's BIT* and the paper's incremental baseline (`--planner "
        "all`), and OMPL's planners under the same max-energy objective, which run only when named "
        "(docs/method.md, section Planners for comparison). A time budget, not a work budget: the "
        "planners pay very different costs per state checked (OMPL's call the Python objective many "
        "times per edge). Two runs at a time on the two cores of a machine shared with other work: "
        "times vary by some 10 % or more between runs. Gap: the median bound's distance above the "
        "reference (a closed-form truth, or stored in benchmarks/references.json); overrun: the most "
        "any run took past its limit (certification may take up to 5 % of the budget past it).\n",
        "| scene | reference [J] | planner | found | first solution [s] | median bound [J] | gap | "
        "worst [J] | within 5 % [s] | overrun [s] | states checked/s |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in data["rows"]:
        for key, s in r["settings"].items():
            planner = key.split("|")[0]
            median, reference = s["final_J"], r["reference_J"]
            finite = math.isfinite(median) and reference > 0
            gap = f"{100 * (median / reference - 1):+.1f} %" if finite else "—"
            out.append(
                f"| {r['scene']} | {_reference(r)} | {planner} | {s['found']}/{s['runs']} | "
                f"{_t(s['first_s'])} | {_j(median)} | {gap} | {_j(s['worst_J'])} | {_t(s['to_5pct_s'])} | "
                f"{s['overrun_s']:.2f} | {s['checks_per_s']:,.0f} |"
            )
    return "\n".join([*out, "", PLANNERS_END]) + "\n"


def write_section(path: Path, begin: str, end: str, text: str) -> None:
    """Put `text` (its markers included) in place of `path`'s section between `begin` and `end`
    (appended if there is none)."""
    old = path.read_text() if path.exists() else ""
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        old = head + rest.split(end, 1)[1].lstrip("\n")
    path.write_text(old.rstrip("\n") + "\n\n" + text if old.strip() else text)


def bench_scaling(tmp: Path) -> dict:
    """The same ring-hook analysis (8 frames × 2 runs × BIT*, 3 s each) with 1 and 2 jobs."""
    scene = load_scene(ROOT / "configs" / "ring_hook.yaml")
    scene = replace(scene, simulate=replace(scene.simulate, frames=10))
    row: dict = {"tasks": 16, "seconds_per_task": 3.0}
    for jobs in (1, 2):
        run = simulate_scene(scene, tmp / f"scaling{jobs}")
        t = time.perf_counter()
        escape = analyze_run(run, frames="2-9", jobs=jobs, planners=("bitstar",), runs=2, time_limit=3.0)
        wall = time.perf_counter() - t
        row[f"jobs{jobs}_wall_s"] = wall
        row[f"jobs{jobs}_tasks_per_min"] = 60 * len(escape) / wall
        row[f"jobs{jobs}_peak_memory_mb"] = float(escape["peak_memory_mb"].max())
    row["speedup"] = row["jobs2_tasks_per_min"] / row["jobs1_tasks_per_min"]
    return row


def _t(value: float) -> str:
    return "> budget" if math.isinf(value) else f"{value:.2f}"


def _j(value: float) -> str:
    """A bound in J, or "none" (+inf: no escape found)."""
    return "none" if math.isinf(value) else f"{value:.4f}"


def _s(value: float) -> str:
    return "> budget" if math.isinf(value) else f"{value:.2f} s"


def _n(value: float) -> str:
    return "> budget" if math.isinf(value) else f"{value:,.0f}"


def budget_text(data: dict) -> str:
    """The runs' budget as said beside each table: 'runs of 10 s', or the work budget and the cap."""
    seconds, states = data.get("seconds", CONVERGE_SECONDS), data.get("budget_states", 0)
    if not states:
        return f"runs of {seconds:g} s"
    return (f"runs of {states:,} states checked (a work budget: the same on any machine), "
            f"capped at {seconds * data.get('time_cap', TIME_CAP):g} s")  # fmt: skip


def _ratio(slow: float, fast: float) -> float:
    """How many times sooner `fast` is (inf when only it got there, nan when neither did)."""
    if math.isinf(fast):
        return math.nan
    return math.inf if math.isinf(slow) else slow / max(fast, 1e-9)


def _reference(r: dict) -> str:
    """A table row's reference: its value, where it comes from, and the runs below a stored one."""
    below = (
        f", {r['runs_below']} below" if r.get("reference_source") == "stored" and r.get("runs_below") else ""
    )
    return f"{r['reference_J']:.4f} ({r['reference_source']}{below})"


def convergence_table(rows: list[dict], work: int) -> list[str]:
    """The convergence table's lines: one per scene, planner and mode."""
    out = [
        "| scene | reference [J] | planner | descent | first solution [s] | within 5 % [s] | "
        "within 1 % [s] | "
        + ("within 5 % / 1 % [states] | " if work else "")
        + "final [J] (median / worst) | iterations/s | states checked/s |",
        "|---|---:|---|---|---:|---:|---:|" + ("---:|" if work else "") + "---:|---:|---:|",
    ]
    for r in rows:
        for key, s in r["settings"].items():
            p, m = key.split("|")
            states = f"{_n(s['to_5pct_states'])} / {_n(s['to_1pct_states'])} | " if work else ""
            out.append(
                f"| {r['scene']} | {_reference(r)} | {p} | {MODE_LABEL.get(m, m)} | "
                f"{_t(s['first_s'])} | {_t(s['to_5pct_s'])} | {_t(s['to_1pct_s'])} | {states}"
                f"{s['final_J']:.4f} / {s['worst_J']:.4f} | {s['iterations_per_s']:,.0f} | "
                f"{s['checks_per_s']:,.0f} |"
            )
    return out


def _within(s: dict, pct: int, key: str = "") -> str:
    """Time and states to within `pct` % of a summary (`key` "_worst": its worst run), "—" where an
    older results.json has no such number."""
    t, n = s.get(f"to_{pct}pct_s{key}", math.nan), s.get(f"to_{pct}pct_states{key}", math.nan)
    if math.isnan(t):
        return "—"
    return "> budget" if math.isinf(t) else f"{t:.2f} s / {n:,.0f}"


def _above(value: float, reference: float) -> str:
    """How far a bound is above (+) or below (−) the reference, in %."""
    return f"{100 * (value / reference - 1):+.2f} %" if math.isfinite(value) and reference > 0 else "—"


def seed_table(row: dict, pct: int) -> list[str]:
    """One row per setting of a scene, one column per seed: each run's time and states to within
    `pct` % of the reference, the worst run, and the lowest and highest final bounds."""
    settings = {k: s for k, s in row["settings"].items() if s.get("per_run")}
    if not settings:
        return []
    ks = [r["k"] for r in next(iter(settings.values()))["per_run"]]
    out = [
        "| planner | descent | " + " | ".join(f"k = {k}" for k in ks) + " | worst | final min / max [J] |",
        "|---|---|" + "---:|" * len(ks) + "---:|---:|",
    ]
    for key, s in settings.items():
        p, m = key.split("|")
        cells = " | ".join(_within(r, pct) for r in s["per_run"])
        out.append(f"| {p} | {MODE_LABEL.get(m, m)} | {cells} | {_within(s, pct, '_worst')} | "
                   f"{_j(s['min_J'])} / {_j(s['worst_J'])} |")  # fmt: skip
    return out


def chain_table(dof: list[dict]) -> list[str]:
    """The chains' table: per chain and setting, time and states to within 5 % and 1 % (median and
    worst over the seeds) and the final bounds (median, lowest, highest)."""
    out = [
        "| links | dof | reference [J] | planner | descent | within 5 % [s / states] | "
        "within 1 % [s / states] (median) | within 1 % (worst seed) | final [J] (median) | "
        "final min / max [J] |",
        "|---:|---:|---:|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in dof:
        for key, s in r["settings"].items():
            p, m = key.split("|")
            out.append(
                f"| {r['dof'] - 5} | {r['dof']} | {_reference(r)} | {p} | {MODE_LABEL.get(m, m)} | "
                f"{_within(s, 5)} | {_within(s, 1)} | {_within(s, 1, '_worst')} | {_j(s['final_J'])} | "
                f"{_j(s['min_J']) if 'min_J' in s else '—'} / {_j(s['worst_J'])} |"
            )
    return out


def long_section(long: dict) -> list[str]:
    """The section "Long runs agree": each long run's final bound, its states and time, the spread."""
    ref = long["reference_J"]
    out = [
        "",
        f"## Long runs agree (the fish's last frame, BIT*'s full pipeline, {len(long['runs'])} runs of "
        f"{long['seconds']:g} s)\n",
        f"Runs of {long['seconds']:g} s of wall-clock each (a time budget, also under BENCH_STATES: issue 36 "
        "asks for runs of 120 s; the states each checked are beside), two at a time on the two cores "
        f"{'(the last alone)' if len(long['runs']) % 2 else ''}, seeds k as in the convergence table; "
        f"{long['wall_s']:.0f} s in all. Their "
        "bounds depend on the machine's speed and load. Reference: the stored one of the convergence "
        "table (benchmarks/references.json, `bench/fish_bowl`).\n",
        "| seed k | final [J] | vs reference | states checked | time used [s] |",
        "|---:|---:|---:|---:|---:|",
    ]
    out += [f"| {r['k']} | {_j(r['final_J'])} | {_above(r['final_J'], ref)} | {r['states_used']:,} | "
            f"{r['time_used_s']:.1f} |" for r in long["runs"]]  # fmt: skip
    out += ["", f"Spread (highest / lowest final bound − 1): {100 * long['spread']:.2f} %."]
    return out


def markdown(data: dict) -> str:
    rates, convergence, starfish, dof, scaling = (data[k] for k in ("rates", "convergence", "starfish",
                                                                      "dof", "scaling"))  # fmt: skip
    out = [
        "## Rates (one core)\n",
        "| scene | dof | search box [m³] | validity checks/s | energy evals/s (one / batched) | "
        "BIT* iterations/s | BIT* states checked/s | RRT iterations/s | RRT states checked/s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    out += [
        f"| {r['scene']} | {r['dof']} | {r['search_box_m3']:.3g} | {r['validity_checks_per_s']:,.0f} | "
        f"{r['energy_evals_per_s']:,.0f} / {r['batched_energy_evals_per_s']:,.0f} | "
        f"{r['bitstar_iterations_per_s']:,.0f} | {r['bitstar_states_checked_per_s']:,.0f} | "
        f"{r['incremental_iterations_per_s']:,.0f} | {r['incremental_states_checked_per_s']:,.0f} |"
        for r in rates
    ]
    work = data.get("budget_states", 0)
    first = data.get("first_seed", 0)
    tuned = ", none used in tuning" if first >= SEEDS else ", the tuning seeds"
    seeds = f"seeds k = {first}–{first + SEEDS - 1}{tuned}"
    out += [
        "",
        f"## Convergence (median over {SEEDS} seeds, {seeds}; {budget_text(data)})\n",
        "Descent on: the full pipeline. Off (after the probe): `--no-descent`, the planner after the "
        "trivial-escape probe, whose path (where it finds one) joins BIT*'s graph and steers its "
        "samples. Off, no probe: the planner really alone. A reference is a closed-form truth or "
        "stored (benchmarks/references.json, long runs of both planners with seeds no table uses, then "
        "BIT* runs warm-started from the best path so far); "
        '"n below" counts this table\'s runs that ended below a stored reference.\n',
        *convergence_table(convergence, work),
    ]
    for r in convergence:
        if r["scene"] == "fish_bowl" and (table := seed_table(r, round(FISH_TARGET * 100))):
            out += [
                "",
                f"**The fish's last frame, seed by seed**: each run's time and states checked to within "
                f"{FISH_TARGET * 100:g} % of the reference, {r['reference_J']:.4f} J "
                f"({r['reference_source']}; issue 36: every seed of the full pipeline within "
                f"{FISH_TARGET * 100:g} % in ≤ {TARGET_SECONDS:g} s; {budget_text(data)}):\n",
                *table,
            ]
    if data.get("untuned"):
        out += [
            "",
            f"## A scene that played no part in tuning ({SEEDS} seeds, {budget_text(data)})\n",
            "slot_box (scenes/meshes/slot_box.yaml): a 0.24 m bar in a closed mesh box, CoACD-decomposed, "
            "that must turn by 90° to leave through the lid's slot; truth m g (H + t) derived in the "
            "scene file. No constant of BIT* or of the baseline was chosen on it.\n",
            *convergence_table(data["untuned"], work),
        ]
    out += [
        "",
        "**BIT* against the baseline** (how many times sooner BIT* is within 5 %; ∞: only BIT* got "
        "there; final bounds as median BIT* / median baseline):\n",
        "| scene | descent | baseline / BIT* time to 5 % | final BIT* / baseline |",
        "|---|---|---:|---:|",
    ]
    for r in convergence + data.get("untuned", []):
        for m in MODES:
            b, i = r["settings"].get(f"bitstar|{m}"), r["settings"].get(f"incremental|{m}")
            if b and i:
                ratio = _ratio(i["to_5pct_s"], b["to_5pct_s"])
                out.append(
                    f"| {r['scene']} | {MODE_LABEL[m]} | {ratio:.2f} | {b['final_J'] / i['final_J']:.3f} |"
                )
    out += [
        "",
        f"## The starfish in the closing gripper (after the probe, no descent; {SEEDS} "
        f"{budget_text(data)})\n",
        "| frame | time [s] | BIT* found | BIT* median [J] | baseline found | baseline median [J] |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in starfish:
        out.append(f"| {r['frame']} | {r['time_s']:.2f} | {r['bitstar_found']}/{SEEDS} | "
                   f"{_t(r['bitstar_median_J'])} | {r['incremental_found']}/{SEEDS} | "
                   f"{_t(r['incremental_median_J'])} |")  # fmt: skip
    out += [
        "",
        f"## Degrees of freedom: chains resting in the bowl ({SEEDS} seeds, {budget_text(data)})\n",
        "Both planners after the probe without descent, and BIT*'s full pipeline (descent on); time "
        "and states checked to within 5 % and 1 % of the reference, the median over the seeds and "
        f"the worst seed (issue 36: every seed within 1 % in ≤ {TARGET_SECONDS:g} s), and the lowest and "
        "highest final bound.\n",
        *chain_table(dof),
    ]
    if data.get("long"):
        out += long_section(data["long"])
    worst = max((r.get(f"{p}_overrun_s", 0.0) for r in rates for p in PLANNERS), default=0.0)
    out += ["", f"Time limits kept: the rate runs of the first table ({RATE_SECONDS:g} s each, "
            f"time-limited) ended at most {worst * 1e3:.0f} ms past their limit (the certification "
            "allowance included)."]  # fmt: skip
    s = scaling
    out += [
        "",
        "## Parallel scaling (ring-hook, the same 16 BIT* tasks of 3 s)\n",
        "| jobs | wall [s] | tasks/min | peak memory per worker [MB] |",
        "|---:|---:|---:|---:|",
        f"| 1 | {s['jobs1_wall_s']:.1f} | {s['jobs1_tasks_per_min']:.1f} | {s['jobs1_peak_memory_mb']:.0f} |",
        f"| 2 | {s['jobs2_wall_s']:.1f} | {s['jobs2_tasks_per_min']:.1f} | {s['jobs2_peak_memory_mb']:.0f} |",
        "",
        f"Speed-up with 2 jobs: {s['speedup']:.2f}×.",
    ]
    return "\n".join(out) + "\n"


def targets(data: dict) -> str:
    """The planner issue's targets against this run's numbers: met or missed, and by how much."""
    conv = {r["scene"]: r for r in data["convergence"]}
    lines = ["| target | measured | |", "|---|---:|:---:|"]

    def add(text: str, shown: str, ok: bool) -> None:
        lines.append(f"| {text} | {shown} | {'met' if ok else 'MISSED'} |")

    for scene in ("ring_peg", "ring_hook", "ring_hook_mesh", "fish_bowl"):
        if scene in conv:
            b, i = conv[scene]["settings"]["bitstar|off"], conv[scene]["settings"]["incremental|off"]
            ratio = _ratio(i["to_5pct_s"], b["to_5pct_s"])
            add(f"{scene}: BIT* within 5 % ≥ 2× sooner than the baseline (no descent)",
                f"{_s(b['to_5pct_s'])} vs {_s(i['to_5pct_s'])} ({ratio:.2f}×)", ratio >= 2)  # fmt: skip
    for scene, r in conv.items():
        for d in MODES:
            b, i = r["settings"].get(f"bitstar|{d}"), r["settings"].get(f"incremental|{d}")
            if b and i:
                add(
                    f"{scene} ({MODE_LABEL[d]}): BIT*'s bound ≤ the baseline's (medians)",
                    f"{b['final_J']:.4f} vs {i['final_J']:.4f} J",
                    b["final_J"] <= i["final_J"] * (1 + 1e-3),
                )
    if "ring_hook_mesh" in conv:
        b = conv["ring_hook_mesh"]["settings"]["bitstar|off"]
        add("ring_hook_mesh: BIT*'s first solution ≤ 1 s", _s(b["first_s"]), b["first_s"] <= 1.0)
        add("ring_hook_mesh: BIT* within 5 % ≤ 10 s", _s(b["to_5pct_s"]), b["to_5pct_s"] <= 10.0)
    star = data["starfish"]
    rise = [r for r in star if r["frame"] < 19]
    every = all(r["bitstar_found"] >= (SEEDS if r["incremental_found"] else 0) for r in rise)
    add("starfish: BIT* finds paths on every frame the baseline does (rise)", "see table", every)
    closed = [r for r in star if r["frame"] >= 19]
    neither = all(r["bitstar_found"] == 0 and r["incremental_found"] == 0 for r in closed)
    shown = ", ".join(f"frame {r['frame']}: {r['bitstar_found']}+{r['incremental_found']}" for r in closed)
    add("starfish: from frame 19 neither planner finds a path", shown, neither)
    for text, row, frac in [(f"{scene} (BIT*, full pipeline)", conv[scene], FISH_TARGET) for scene in
                            ("fish_bowl",) if scene in conv] + [
                           (f"{r['scene']} in the bowl (BIT*, full pipeline)", r, CHAIN_TARGET)
                           for r in data["dof"]]:  # fmt: skip
        if (s := row["settings"].get("bitstar|on")) and "per_run" in s:
            add(*every_seed_within(text, s, frac))
    if long := data.get("long"):
        add(f"Long runs agree: {len(long['runs'])} runs of {long['seconds']:g} s (fish, BIT*, full pipeline) "
            f"end within {LONG_TARGET * 100:g} % of each other (max / min − 1)",
            f"{100 * long['spread']:.2f} %", long["spread"] <= LONG_TARGET)  # fmt: skip
    add("--jobs 2 ≥ 1.8× the throughput of --jobs 1", f"{data['scaling']['speedup']:.2f}×",
        data["scaling"]["speedup"] >= 1.8)  # fmt: skip
    return "\n".join(lines) + "\n"


def every_seed_within(text: str, s: dict, frac: float) -> tuple[str, str, bool]:
    """A target row of issue 36's: every run of a setting within `frac` of the reference in at most
    `TARGET_SECONDS` s — the target's text, the worst seed's time and states (and how many seeds
    made it; the shortest run's length where one ended before `TARGET_SECONDS` without getting
    there), met or not."""
    pct, runs = round(frac * 100), s["per_run"]
    made = sum(r[f"to_{pct}pct_s"] <= TARGET_SECONDS for r in runs)
    worst = max(runs, key=lambda r: r[f"to_{pct}pct_s"])
    reached = _within(worst, pct)
    reached = f"{reached} states" if math.isfinite(worst[f"to_{pct}pct_s"]) else "not within it (> budget)"
    shown = f"worst: k = {worst['k']}, {reached}; {made}/{len(runs)} seeds in time"
    short = [r for r in runs if math.isinf(r[f"to_{pct}pct_s"]) and r["time_used_s"] < TARGET_SECONDS]
    if short:
        longest = max(r["time_used_s"] for r in short)
        shown += (
            f" ({len(short)} ran out of their work budget by {longest:.1f} s, before {TARGET_SECONDS:g} s)"
        )
    return (f"{text}: every one of {len(runs)} seeds within {pct} % in ≤ {TARGET_SECONDS:g} s", shown,
            made == len(runs))  # fmt: skip


def studies() -> str:
    """The hand-made studies of `benchmarks/studies/*.md` (each says how and when it was measured),
    which `make bench` keeps in RESULTS.md without repeating them."""
    files = sorted((OUT / "studies").glob("*.md"))
    if not files:
        return ""
    head = ("\n## Studies measured by hand\n\nMeasurements that `make bench` does not repeat, each with how "
            "and when it was made, kept in `benchmarks/studies/`:\n\n")  # fmt: skip
    return head + "\n".join(f.read_text().replace("\n## ", "\n### ").replace("## ", "### ", 1) for f in files)


def kept_sections(path: Path) -> str:
    """The sections of RESULTS.md that other runs write between their markers — `--planners`',
    benchmarks/bounds.py's and benchmarks/bands.py's — kept when this rewrites the rest ("" for
    each that is not there)."""
    import bands
    import bounds

    old = path.read_text() if path.exists() else ""
    kept = ""
    for begin, end in ((PLANNERS_BEGIN, PLANNERS_END), (bounds.BEGIN, bounds.END), (bands.BEGIN, bands.END)):
        if begin in old and end in old:
            kept += "\n" + begin + old.split(begin, 1)[1].split(end, 1)[0] + end + "\n"
    return kept


def write_results(data: dict, header: str) -> str:
    text = header + markdown(data) + "\n## Targets\n\n" + targets(data) + studies()
    path = OUT / "RESULTS.md"
    path.write_text(text + kept_sections(path))
    return text


def main_planners(rewrite: bool) -> None:
    """`--planners`: measure every planner in the same budget (or, with `rewrite`, take
    planners.json) and write its section of RESULTS.md."""
    if rewrite:
        data = json.loads((OUT / "planners.json").read_text())
    else:
        with tempfile.TemporaryDirectory() as tmp:
            data = bench_planners(Path(tmp))
        (OUT / "planners.json").write_text(json.dumps(data, indent=1))
    text = planners_section(data)
    write_section(OUT / "RESULTS.md", PLANNERS_BEGIN, PLANNERS_END, text)
    print(text)


def main() -> None:
    import sys

    if "--planners" in sys.argv:
        main_planners("--rewrite" in sys.argv)
        return
    if "--rewrite" in sys.argv:  # RESULTS.md again from results.json, without measuring
        data = json.loads((OUT / "results.json").read_text())
        print(write_results(data, data["header"]))
        return
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        starts = {label: prepare(load_scene(config), frame, Path(tmp)) for label, config, frame in SCENES}
        data: dict = {
            "rates": [bench_rates(label, starts[label]) for label, _, _ in SCENES],
            "seconds": CONVERGE_SECONDS,
            "budget_states": CONVERGE_STATES,
            "first_seed": FIRST_SEED,
            "time_cap": TIME_CAP,
        }
        every = [(p, m) for p in PLANNERS for m in MODES]
        data["convergence"] = []
        for label in CONVERGENCE_SCENES:
            settings = every + ([("bitstar-ompl", "off")] if label in OMPL_SCENES else [])
            data["convergence"].append(bench_convergence(label, starts[label], settings, CONVERGE_SECONDS))
        data["untuned"] = []
        for label, config, frame in UNTUNED:
            start = prepare(load_scene(config), frame, Path(tmp))
            data["untuned"].append(bench_convergence(label, start, every, CONVERGE_SECONDS))
        data["starfish"] = bench_starfish(Path(tmp))
        data["dof"] = bench_dof(Path(tmp))
        data["scaling"] = bench_scaling(Path(tmp))
        data["long"] = bench_long(starts["fish_bowl"])
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
    machine += platform.python_version()
    data["header"] = (
        "# softfix benchmark results\n\n"
        f"Written by `make bench` on {time.strftime('%Y-%m-%d')} ({machine}) in "
        f"{time.perf_counter() - t0:.0f} s. Rates: {SAMPLES:,} uniformly random configurations in each "
        f"scene's search bounds, and one seeded {RATE_SECONDS:g} s planner run from the scene's start "
        "(the last frame of dynamic scenes; starfish: frame 13) with probe and descent off; RRT = the "
        f"incremental baseline. Convergence: {budget_text(data)}, two at a time on the two cores; a "
        "reference that is not a closed-form truth is stored in benchmarks/references.json (`make "
        "references`: the lowest bound of long runs of both planners, descent on, with seeds that no "
        "table uses, and of BIT* runs warm-started from the best of them where the entry lists "
        'polishing rounds; each entry says how it was made), or where none applies ("own runs") the '
        "lowest "
        f"of two runs of {REFERENCE_SECONDS:g} s and all runs shown. Numbers measured in seconds vary "
        "by some 10 % between runs on this machine"
        + ("; bounds and states under a work budget do not.\n\n" if CONVERGE_STATES else ".\n\n")
    )
    text = write_results(data, data["header"])
    (OUT / "results.json").write_text(json.dumps(data, indent=1))
    print(text)


if __name__ == "__main__":
    main()
