"""softfix benchmarks (not tests): raw rates, convergence against truths, and parallel scaling.

Three parts, written to benchmarks/RESULTS.md and benchmarks/results.json by `make bench`:

1. Rates, per scene on one core: validity checks and energy evaluations per second on random
   configurations in the search bounds, and each planner's iterations and states checked per
   second in one run from the scene's start with the probe and peak descent off (raw planner).
2. Convergence, per scene and planner: time to first solution and to within 5 % and 1 % of the
   truth (analytic scenes) or of a reference (dynamic scenes: the lowest bound of a long
   incremental run and of all benchmark runs), median over `SEEDS` seeds, with the full pipeline
   (probe, planner, peak descent) as `softfix analyze` runs it. Also the medians of the planner's
   own bound (before descent), which shows what the planner alone achieves.
3. Scaling: the same ring-hook analysis with `--jobs 1` and `--jobs 2`, as tasks per minute and
   their ratio, and each worker's peak memory.

Budgets can be changed with BENCH_SECONDS (convergence runs, default 10 s).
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
from joblib import Parallel, delayed

from softfix_cli.analyze import analyze_run, task_seed
from softfix_cli.config import load_scene
from softfix_cli.frames import frame_configurations
from softfix_cli.planning import build_problem, run_planner
from softfix_cli.rundir import read_frames
from softfix_cli.simulate import simulate_scene
from softfix_cli.validation import CASES
from softfix_cli.world import process_world

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks"
SAMPLES = 20000
RATE_SECONDS = 5.0
CONVERGE_SECONDS = float(os.environ.get("BENCH_SECONDS", "10"))
REFERENCE_SECONDS = 60.0
SEEDS = 5
PLANNERS = ("bitstar", "incremental")
TRUTHS = {case.name: case for case in CASES}

#: (label, config, frame): dynamic scenes are simulated and analysed at the given frame.
SCENES = [
    ("ring_hook", ROOT / "configs" / "ring_hook.yaml", "last"),
    ("fish_bowl", ROOT / "configs" / "fish_bowl.yaml", "last"),
    ("starfish_gripper", ROOT / "configs" / "starfish_gripper.yaml", "last"),
    ("sphere_cup", ROOT / "scenes" / "validation" / "sphere_cup.yaml", 0),
    ("capsule_cup", ROOT / "scenes" / "validation" / "capsule_cup.yaml", 0),
    ("ring_peg", ROOT / "scenes" / "validation" / "ring_peg.yaml", 0),
    # Meshes decomposed by V-HACD (convex hulls): much harder for the collision checker.
    ("ring_hook_mesh", ROOT / "configs" / "ring_hook_mesh.yaml", "last"),
    ("sphere_cup_mesh", ROOT / "configs" / "sphere_cup_mesh.yaml", 0),
]
CONVERGENCE_SCENES = (
    "sphere_cup", "capsule_cup", "ring_peg", "sphere_cup_mesh", "ring_hook", "ring_hook_mesh", "fish_bowl"
)
#: Closed-form truths of scenes outside the validation suite (J): the mesh cup's m g H.
MESH_TRUTHS = {"sphere_cup_mesh": 0.2 * 9.81 * 0.15}


def prepare(config: Path, frame: str | int, tmp: Path) -> tuple[object, np.ndarray]:
    """The scene and the start configuration of the chosen frame (simulated if dynamic)."""
    scene = load_scene(config)
    frames, scene, _ = read_frames(simulate_scene(scene, tmp / scene.name))
    configs = frame_configurations(frames)
    return scene, configs[-1] if frame == "last" else configs[int(frame)]


def problem_of(scene, start: np.ndarray):
    world = process_world(scene, scene.analyze.collision_tolerance)
    return world, build_problem(world, start, scene.analyze.resolution, scene.analyze.max_start_correction)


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


def bench_rates(label: str, scene, start: np.ndarray) -> dict:
    world, problem = problem_of(scene, start)
    configs = random_configs(problem, SAMPLES, np.random.default_rng(0))
    row = {
        "scene": label,
        "dof": 6 + world.chain.dof_count,
        "validity_checks_per_s": rate(world.in_collision, configs),
        "energy_evals_per_s": rate(world.energy.total_one, configs),
    }
    t = time.perf_counter()
    world.energy.total(configs)
    row["batched_energy_evals_per_s"] = SAMPLES / (time.perf_counter() - t)
    for planner in PLANNERS:
        result = run_planner(problem, planner, seed=1, time_limit=RATE_SECONDS, probe=False, descent=False)
        row[f"{planner}_iterations_per_s"] = result.iterations / result.time_used
        row[f"{planner}_states_checked_per_s"] = result.validity_checks / result.time_used
    return row


def converge_run(scene, start: np.ndarray, planner: str, seed: int, seconds: float) -> dict:
    """One full-pipeline run; its trace, own planner bound and time to first solution."""
    _, problem = problem_of(scene, start)
    result = run_planner(problem, planner, seed, seconds)
    return {
        "planner": planner,
        "seed": seed,
        "trace": result.trace,
        "escape_energy": result.escape_energy,
        "planner_energy": result.planner_energy,
        "first": result.time_to_first_solution if result.found else math.inf,
    }


def time_within(trace: list[tuple[float, float]], target: float) -> float:
    return next((t for t, bound in trace if bound <= target), math.inf)


def bench_convergence(label: str, scene, start: np.ndarray) -> dict:
    calls = [delayed(converge_run)(scene, start, p, task_seed(0, 0, k), CONVERGE_SECONDS)
             for p in PLANNERS for k in range(SEEDS)]  # fmt: skip
    if label in TRUTHS or label in MESH_TRUTHS:
        reference = MESH_TRUTHS[label] if label in MESH_TRUTHS else TRUTHS[label].truth(scene)
        source = "truth"
    else:
        calls.append(delayed(converge_run)(scene, start, "incremental", 7, REFERENCE_SECONDS))
        source = "reference"
    runs = Parallel(n_jobs=2)(calls)
    if source == "reference":
        reference = min(r["escape_energy"] for r in runs)
        runs = runs[:-1]
    row: dict = {"scene": label, "reference_J": reference, "reference_source": source}
    for planner in PLANNERS:
        mine = [r for r in runs if r["planner"] == planner]
        row[f"{planner}_first_s"] = float(np.median([r["first"] for r in mine]))
        for frac in (0.05, 0.01):
            target = reference * (1 + frac)
            row[f"{planner}_to_{round(frac * 100)}pct_s"] = float(
                np.median([time_within(r["trace"], target) for r in mine])
            )
        row[f"{planner}_final_J"] = float(np.median([r["escape_energy"] for r in mine]))
        row[f"{planner}_planner_alone_J"] = float(np.median([r["planner_energy"] for r in mine]))
    for frac in ("5pct", "1pct"):
        b, i = row[f"bitstar_to_{frac}_s"], row[f"incremental_to_{frac}_s"]
        row[f"ratio_to_{frac}"] = b / i if math.isfinite(b) and math.isfinite(i) and i > 0 else math.nan
    return row


def bench_scaling(tmp: Path) -> dict:
    """The same ring-hook analysis (8 frames × 2 runs × BIT*, 3 s each) with 1 and 2 jobs.

    Throughput includes each job's start-up (worker processes import PyBullet and OMPL and load
    the world; one job runs in-process), as a user's analysis does; 16 tasks amortise it about as
    a short analysis would."""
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


def markdown(rates: list[dict], convergence: list[dict], scaling: dict) -> str:
    out = [
        "## Rates (one core)\n",
        "| scene | dof | validity checks/s | energy evals/s (one / batched) | BIT* iterations/s | "
        "BIT* states checked/s | RRT iterations/s | RRT states checked/s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    out += [
        f"| {r['scene']} | {r['dof']} | {r['validity_checks_per_s']:,.0f} | "
        f"{r['energy_evals_per_s']:,.0f} / {r['batched_energy_evals_per_s']:,.0f} | "
        f"{r['bitstar_iterations_per_s']:,.0f} | {r['bitstar_states_checked_per_s']:,.0f} | "
        f"{r['incremental_iterations_per_s']:,.0f} | {r['incremental_states_checked_per_s']:,.0f} |"
        for r in rates
    ]
    out += [
        "",
        f"## Convergence (median over {SEEDS} seeds, {CONVERGE_SECONDS:g} s runs, full pipeline)\n",
        "| scene | reference [J] | planner | first solution [s] | within 5 % [s] | within 1 % [s] | "
        "final [J] | planner alone [J] | BIT*/RRT time to 5 % / 1 % |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in convergence:
        for p in PLANNERS:
            ratio = f"{r['ratio_to_5pct']:.2f} / {r['ratio_to_1pct']:.2f}" if p == "bitstar" else ""
            out.append(
                f"| {r['scene']} | {r['reference_J']:.4f} ({r['reference_source']}) | {p} | "
                f"{_t(r[f'{p}_first_s'])} | {_t(r[f'{p}_to_5pct_s'])} | {_t(r[f'{p}_to_1pct_s'])} | "
                f"{r[f'{p}_final_J']:.4f} | {r[f'{p}_planner_alone_J']:.4f} | {ratio} |"
            )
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


def _by_scene(rows: list[dict]) -> dict[str, dict]:
    return {r["scene"]: r for r in rows}


def targets(rates: list[dict], convergence: list[dict], scaling: dict) -> str:
    """The issue's targets against this run's numbers: met or missed, and by how much."""
    rate, conv = _by_scene(rates), _by_scene(convergence)
    lines = ["| target | measured | |", "|---|---:|:---:|"]

    def row(text: str, value: float, ok: bool, unit: str = "") -> None:
        shown = "> budget" if math.isinf(value) else f"{value:,.2f}{unit}"
        lines.append(f"| {text} | {shown} | {'met' if ok else 'MISSED'} |")

    for scene, floor in (("ring_hook", 100_000), ("fish_bowl", 20_000)):
        if scene in rate:
            value = rate[scene]["validity_checks_per_s"]
            row(f"{scene}: ≥ {floor:,} validity checks/s", value, value >= floor)
    for scene in ("sphere_cup", "capsule_cup", "ring_peg"):
        if scene in conv:
            c = conv[scene]
            row(
                f"{scene}: BIT* within 5 % in ≤ 5 s",
                c["bitstar_to_5pct_s"],
                c["bitstar_to_5pct_s"] <= 5,
                " s",
            )
            row(
                f"{scene}: BIT* within 1 % in ≤ 30 s",
                c["bitstar_to_1pct_s"],
                c["bitstar_to_1pct_s"] <= 30,
                " s",
            )
    for scene in ("sphere_cup", "capsule_cup", "ring_peg", "ring_hook"):
        if scene not in conv:
            continue
        c = conv[scene]
        for frac in ("5pct", "1pct"):
            b, i = c[f"bitstar_to_{frac}_s"], c[f"incremental_to_{frac}_s"]
            text = f"{scene}: BIT* time to {frac[0]} % ≤ the baseline's (BIT*/RRT)"
            if math.isinf(b) and math.isinf(i):
                lines.append(f"| {text} | neither within the budget | MISSED |")
            elif math.isinf(b):
                lines.append(f"| {text} | BIT* not within the budget, RRT {i:.2f} s | MISSED |")
            else:
                ratio = b / i if i > 0 else math.inf
                verdict = "met" if ratio <= 1 else ("≈ (within 5 %)" if ratio <= 1.05 else "MISSED")
                lines.append(f"| {text} | {ratio:.2f} | {verdict} |")
    row("--jobs 2 ≥ 1.8× the throughput of --jobs 1", scaling["speedup"], scaling["speedup"] >= 1.8, "×")
    return "\n".join(lines) + "\n"


WHY = """
Where BIT* is slower than the baseline, what bounds it (profiles with py-spy, see the README): in
BIT* every state checked costs some 9–11 Python calls of the objective's heuristic, and half of
its time goes to `computeNumberOfSamplesInInformedSet` (one heuristic callback per sample per
batch), so it iterates some 30× slower than RRT on the ring-hook (rates table) and samples the
narrow passage around the hook's shank far more rarely. Peak descent makes both equally fast
on the analytic scenes (their times are those of the probe's polished path); on the hanging ring
of the dynamic ring-hook scene BIT*'s own paths take a higher route that descent cannot leave.
`analyze` therefore defaults to the incremental baseline when a scene names no planner.
"""


def write_results(rates: list[dict], convergence: list[dict], scaling: dict, header: str) -> str:
    text = header + markdown(rates, convergence, scaling) + "\n## Targets\n\n"
    text += targets(rates, convergence, scaling) + WHY
    (OUT / "RESULTS.md").write_text(text)
    return text


def main() -> None:
    import sys

    if "--rewrite" in sys.argv:  # RESULTS.md again from results.json, without measuring
        data = json.loads((OUT / "results.json").read_text())
        old = (OUT / "RESULTS.md").read_text() if (OUT / "RESULTS.md").is_file() else ""
        header = data.get("header") or old.split("## Rates")[0] or "# softfix benchmark results\n\n"
        print(write_results(data["rates"], data["convergence"], data["scaling"], header))
        return
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        starts = {label: prepare(config, frame, Path(tmp)) for label, config, frame in SCENES}
        rates = [bench_rates(label, *starts[label]) for label, _, _ in SCENES]
        convergence = [bench_convergence(label, *starts[label]) for label in CONVERGENCE_SCENES]
        scaling = bench_scaling(Path(tmp))
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
    machine += platform.python_version()
    header = (
        "# softfix benchmark results\n\n"
        f"Written by `make bench` on {time.strftime('%Y-%m-%d')} ({machine}) in "
        f"{time.perf_counter() - t0:.0f} s. Rates: {SAMPLES:,} uniformly random configurations in each "
        f"scene's search bounds, and one seeded {RATE_SECONDS:g} s planner run from the scene's start "
        "(the last frame of dynamic scenes) with probe and descent off; RRT = the incremental baseline. "
        "Convergence: the full pipeline as `softfix analyze` runs it (probe, planner, peak descent), two "
        "runs at a time on the two cores; 'planner alone' is the planner's own best bound before "
        "descent (∞: it never beat the probe's polished path); a reference that is not a closed-form "
        f"truth is the lowest bound of a {REFERENCE_SECONDS:g} s incremental run and all runs shown. "
        "Numbers vary by some 10 % between runs on this machine.\n\n"
    )
    text = write_results(rates, convergence, scaling, header)
    (OUT / "results.json").write_text(
        json.dumps(
            {"header": header, "rates": rates, "convergence": convergence, "scaling": scaling}, indent=2
        )
    )
    print(text)


if __name__ == "__main__":
    main()
