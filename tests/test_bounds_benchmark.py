"""The lower-bound benchmark's arithmetic (benchmarks/bounds.py) on hand-made runs: the gap read off
a trace at a time, the time to a gap, and the targets table's verdicts."""

from __future__ import annotations

import math
import sys

import pytest

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import bounds  # noqa: E402


def run(scene: str, reference: float, trace: list[tuple[float, float, int]], budget: float = 60.0,
        **more: object) -> dict:  # fmt: skip
    last = trace[-1]
    return {"scene": scene, "reference_J": reference, "budget_s": budget, "trace": [list(t) for t in trace],
            "seconds": budget, "lower_J": last[1], "trivial": False, **more}  # fmt: skip


def test_the_gap_at_a_time_is_the_last_bound_proven_by_then() -> None:
    r = run("sphere_cup", 0.3, [(0.0, 0.0, 1), (1.0, 0.27, 10), (6.0, 0.297, 100)])
    assert bounds.gap_at(r, 0.5) == pytest.approx(1.0)
    assert bounds.gap_at(r, 5.0) == pytest.approx(0.1)  # (0.3 - 0.27) / 0.3
    assert bounds.gap_at(r, 60.0) == pytest.approx(0.01)
    assert bounds.time_to(r, 0.05) == 6.0 and bounds.time_to(r, 0.001) == math.inf


def test_a_cage_has_no_gap_once_proven() -> None:
    r = run("sphere_box", math.inf, [(0.0, 0.0, 1), (0.4, math.inf, 50)])
    assert bounds.gap_at(r, 0.1) == 1.0 and bounds.gap_at(r, 0.4) == 0.0 and bounds.caged_at(r) == 0.4


def test_the_targets_table_judges_each_target_by_its_own_time() -> None:
    rows = {
        "sphere_cup": run("sphere_cup", 0.3, [(0.0, 0.0, 1), (1.0, 0.27, 10), (6.0, 0.2985, 100)]),
        "sphere_notched_cup": run("sphere_notched_cup", 0.2, [(0.0, 0.0, 1), (4.0, 0.1990, 9)]),
        "box_slot": run("box_slot", 0.33, [(0.0, 0.0, 1)], budget=5.0),
        "sphere_box": run("sphere_box", math.inf, [(0.0, 0.0, 1), (0.4, math.inf, 50)]),
        "starfish_gripper/19": run("starfish_gripper/19", math.inf, [(0.0, 0.0, 1), (3.0, 0.01, 9)]),
        "chain2": run("chain2", 0.1, [(0.0, 0.0, 1)], trivial=True),
    }
    table = {target: (measured, verdict) for target, measured, verdict in bounds.targets(rows, {})}
    # 10 % at 5 s: missed, although 0.5 % by the end (reached at 6 s).
    assert table["sphere_cup: gap ≤ 1 % within 5 s"] == ("10.00 % at 5 s (≤ 1 % after 6.00 s)", "MISSED")
    assert table["sphere_notched_cup: gap ≤ 1 % within 5 s"][1] == "met"  # 0.5 % at 4 s
    assert table["box_slot: gap ≤ 15 % within 60 s"][1] == "not run"  # a 5 s budget cannot judge 60 s
    assert table["sphere_cup_mesh: gap ≤ 2 % within 30 s"][1] == "not run"
    assert table["sphere_box: proven caged within 5 s"] == ("caged after 0.40 s", "met")
    assert table["starfish_gripper/19: proven caged within 60 s"][1] == "MISSED"
    assert "trivial" in table["chain2 (articulated): the base-only bound"][0]


def test_each_generated_section_of_results_survives_the_others_rewrites(tmp_path) -> None:
    import bench

    path = tmp_path / "RESULTS.md"
    path.write_text("# head\n\nold tables\n")
    bench.write_section(path, bench.PLANNERS_BEGIN, bench.PLANNERS_END,
                        f"{bench.PLANNERS_BEGIN}\nplanners 1\n{bench.PLANNERS_END}\n")  # fmt: skip
    bounds.write_section(f"{bounds.BEGIN}\nbounds 1\n{bounds.END}\n", path)
    bench.write_section(path, bench.PLANNERS_BEGIN, bench.PLANNERS_END,
                        f"{bench.PLANNERS_BEGIN}\nplanners 2\n{bench.PLANNERS_END}\n")  # fmt: skip
    text = path.read_text()
    assert text.startswith("# head\n\nold tables\n") and text.count(bench.PLANNERS_BEGIN) == 1
    assert "planners 2" in text and "planners 1" not in text and "bounds 1" in text
    kept = bench.kept_sections(path)  # what bench.py keeps when it rewrites the rest
    assert "planners 2" in kept and "bounds 1" in kept and "old tables" not in kept
