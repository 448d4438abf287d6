"""Validity checks per second of the fish in its bowl (a benchmark, not a test; issue 36).

usage: PYTHONPATH=$PWD python benchmarks/fish_checks.py [N] [REPEATS]

The fish of configs/fish_bowl.yaml is dropped into the bowl (`bench.prepare`, its last frame: the
resting pose). Two sets of N configurations (default 5000): random in the search bounds (any
orientation and joint angles) and near the rest (the base moved by 5 mm, the quaternion by 0.02,
the joints by 0.05 rad, standard deviations; most touch the bowl). Each set is checked REPEATS
times (default 5) with `World.in_collision`; printed: the median rate in checks per CPU second of
this process (`time.process_time`, less disturbed than the wall clock on a shared machine) and
every repeat's rate, and the share of configurations in collision.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench import ROOT, prepare, random_configs

from softfix_cli.scene.config import load_scene


def near_rest(start: np.ndarray, lower: np.ndarray, upper: np.ndarray, n: int, rng: np.random.Generator):
    """n configurations scattered about the resting pose `start` (joints kept within their limits)."""
    configs = np.repeat(start[None], n, axis=0)
    configs[:, :3] += rng.normal(scale=0.005, size=(n, 3))  # m
    q = configs[:, 3:7] + rng.normal(scale=0.02, size=(n, 4))
    configs[:, 3:7] = q / np.linalg.norm(q, axis=1)[:, None]
    configs[:, 7:] = np.clip(configs[:, 7:] + rng.normal(scale=0.05, size=(n, start.size - 7)), lower, upper)
    return configs


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5000
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    start = prepare(load_scene(ROOT / "configs" / "fish_bowl.yaml"), "last", Path(tempfile.mkdtemp()))
    world, problem = start.problem()
    problem.place()
    rng = np.random.default_rng(7)
    sets = {
        "random": random_configs(problem, n, rng),
        "near rest": near_rest(start.start, problem.joint_lower, problem.joint_upper, n, rng),
    }
    for name, configs in sets.items():
        rates, hits = [], 0
        for _ in range(repeats):
            t = time.process_time()
            hits = sum(world.in_collision(q) for q in configs)
            rates.append(n / (time.process_time() - t))
        median = float(np.median(rates))
        every = ", ".join(f"{r:.0f}" for r in rates)
        print(f"{name}: median {median:.0f} checks/s ({1e6 / median:.1f} µs a check; repeats {every}), "
              f"{100 * hits / n:.1f} % in collision")  # fmt: skip


if __name__ == "__main__":
    main()
