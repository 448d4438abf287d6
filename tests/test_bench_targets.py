"""The benchmark's issue-36 numbers (benchmarks/bench.py): per-seed time and states to within a
fraction of the reference, the worst seed, the final bounds' range, and the "every seed within x % in
≤ 10 s" target rows — on hand-made traces whose answers are read off by hand."""

from __future__ import annotations

import math
import sys

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench  # noqa: E402


def run(k: int, trace: list[tuple[float, float]], states: list[int], used: float) -> dict:
    """A convergence run as `bench.converge_run` returns it: bound trace (s, J) and states at each."""
    return {"k": k, "seed": k, "trace": trace, "trace_states": states, "escape_energy": trace[-1][1],
            "first": trace[0][0], "overrun": 0.0, "stopped_by": "states", "iterations_per_s": 1.0,
            "checks_per_s": 1.0, "states_used": states[-1], "time_used": used}  # fmt: skip


RUNS = [
    # reference 1.0 J: within 2 % (≤ 1.02 J) at 3.0 s / 600 states, within 1 % at 8.0 s / 1,600
    run(100, [(0.5, 1.5), (3.0, 1.015), (8.0, 1.005)], [100, 600, 1600], 20.0),
    # within 2 % and 1 % at once, 12.0 s / 2,400 states; never within 0.5 %
    run(101, [(1.0, 1.2), (12.0, 1.008)], [200, 2400], 20.0),
]


def test_summarise_gives_every_seed_and_the_worst() -> None:
    s = bench.summarise(RUNS, 1.0)
    assert [r["to_2pct_s"] for r in s["per_run"]] == [3.0, 12.0]
    assert [r["to_2pct_states"] for r in s["per_run"]] == [600, 2400]
    assert [r["to_1pct_s"] for r in s["per_run"]] == [8.0, 12.0]
    assert s["to_1pct_s"] == 10.0 and s["to_1pct_s_worst"] == 12.0  # median of 8 and 12, and 12
    assert s["to_2pct_states_worst"] == 2400 and s["to_5pct_states"] == 1500  # (600 + 2400) / 2
    assert (s["min_J"], s["worst_J"]) == (1.005, 1.008)


def test_every_seed_within_needs_the_worst_seed_in_time() -> None:
    s = bench.summarise(RUNS, 1.0)
    text, shown, met = bench.every_seed_within("t", s, 0.02)
    assert not met and "k = 101, 12.00 s / 2,400 states" in shown and "1/2 seeds" in shown
    faster = [RUNS[0], run(101, [(1.0, 1.2), (9.0, 1.008)], [200, 2400], 20.0)]
    assert bench.every_seed_within("t", bench.summarise(faster, 1.0), 0.01)[2]
    # a run that ran out of its work budget before 10 s without getting there is said as such
    short = [RUNS[0], run(101, [(1.0, 1.2), (4.0, 1.1)], [200, 2400], 4.0)]
    _, shown, met = bench.every_seed_within("t", bench.summarise(short, 1.0), 0.01)
    assert not met and "ran out of their work budget by 4.0 s" in shown
    assert math.isinf(bench.summarise(short, 1.0)["to_1pct_s_worst"])
