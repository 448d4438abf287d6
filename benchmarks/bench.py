"""softfix benchmarks: raw rates of the pieces every planner run is made of (not tests).

Per scene, on one core: validity checks per second and energy evaluations per second on random
configurations in the search bounds, and the planners' throughput (iterations and states checked
per second) in fixed-length runs from the scene's start. Writes benchmarks/RESULTS.md and
benchmarks/results.json. Run with `make bench`.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from softfix_cli.config import load_scene
from softfix_cli.frames import frame_configurations
from softfix_cli.planning import build_problem, run_planner
from softfix_cli.rundir import read_frames
from softfix_cli.simulate import simulate_scene
from softfix_cli.world import World

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "benchmarks"
SAMPLES = 20000
PLAN_SECONDS = 5.0

#: (label, config, frame): dynamic scenes are simulated and analysed at their last frame.
SCENES = [
    ("ring_hook", ROOT / "configs" / "ring_hook.yaml", "last"),
    ("fish_bowl", ROOT / "configs" / "fish_bowl.yaml", "last"),
    ("sphere_cup", ROOT / "scenes" / "validation" / "sphere_cup.yaml", 0),
    ("capsule_cup", ROOT / "scenes" / "validation" / "capsule_cup.yaml", 0),
    ("ring_peg", ROOT / "scenes" / "validation" / "ring_peg.yaml", 0),
]


def start_of(config: Path, frame: str | int, tmp: Path) -> tuple[World, np.ndarray]:
    scene = load_scene(config)
    frames, scene, _ = read_frames(simulate_scene(scene, tmp / scene.name))
    configs = frame_configurations(frames)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    return world, configs[-1] if frame == "last" else configs[int(frame)]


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


def bench_scene(label: str, config: Path, frame, tmp: Path) -> dict:
    world, start = start_of(config, frame, tmp)
    problem = build_problem(world, start)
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
    for planner in ("bitstar", "incremental"):
        result = run_planner(problem, planner, seed=1, time_limit=PLAN_SECONDS, probe=False)
        row[f"{planner}_iterations_per_s"] = result.iterations / result.time_used
        row[f"{planner}_states_checked_per_s"] = result.validity_checks / result.time_used
        row[f"{planner}_bound_J"] = result.escape_energy
    world.close()
    return row


def markdown(rows: list[dict]) -> str:
    head = (
        "| scene | dof | validity checks/s | energy evals/s (one / batched) | BIT* iterations/s | "
        "BIT* states checked/s | RRT iterations/s | RRT states checked/s |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    lines = [
        f"| {r['scene']} | {r['dof']} | {r['validity_checks_per_s']:,.0f} | "
        f"{r['energy_evals_per_s']:,.0f} / {r['batched_energy_evals_per_s']:,.0f} | "
        f"{r['bitstar_iterations_per_s']:,.0f} | {r['bitstar_states_checked_per_s']:,.0f} | "
        f"{r['incremental_iterations_per_s']:,.0f} | {r['incremental_states_checked_per_s']:,.0f} |"
        for r in rows
    ]
    return head + "\n".join(lines) + "\n"


def main() -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        rows = [bench_scene(label, config, frame, Path(tmp)) for label, config, frame in SCENES]
    machine = f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}"
    text = (
        "# softfix benchmark results\n\n"
        f"Written by `make bench` on {time.strftime('%Y-%m-%d')} ({machine}), one process on one core.\n"
        f"Validity checks and energy evaluations: {SAMPLES:,} uniformly random configurations in each "
        "scene's search bounds. Planner throughput: one seeded run of "
        f"{PLAN_SECONDS:g} s from the scene's start (the last frame of dynamic scenes), probe off; "
        "RRT = the incremental baseline. Numbers vary by some 10 % between runs on this machine.\n\n"
        + markdown(rows)
    )
    (OUT / "RESULTS.md").write_text(text)
    (OUT / "results.json").write_text(json.dumps(rows, indent=2))
    print(text)


if __name__ == "__main__":
    main()
