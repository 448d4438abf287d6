"""The validation suite's machinery on its quickest scenes (short budgets)."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.scene.config import load_scene
from softfix_cli.stages import validation
from softfix_cli.stages.validation import (
    CASES,
    bound_verdict,
    failures,
    markdown,
    planners_of,
    score,
    validate,
)

G = 9.81


def test_truths_follow_from_the_scene_parameters() -> None:
    truths = {c.name: c.truth(load_scene(c.config)) for c in CASES}
    assert truths["sphere_cup"] == pytest.approx(0.2 * G * 0.15)
    assert truths["sphere_notched_cup"] == pytest.approx(0.2 * G * (0.15 - 0.08))
    assert truths["sphere_box"] == math.inf
    assert truths["capsule_cup"] == pytest.approx(0.2 * G * 0.15)
    assert truths["chain_plate"] == 0.0
    assert truths["ring_peg"] == pytest.approx(0.102 * G * 0.13 / math.cos(math.pi / 16))
    assert truths["box_slot"] == pytest.approx(0.2 * G * 0.17)
    # pybullet_data's tray: the walls' inner top edge, by hand from traybox.urdf (θ the walls' tilt).
    theta = 0.575469961
    z_top = 0.059 + 0.01 * math.sin(theta) + 0.075 * math.cos(theta)
    assert truths["sphere_tray"] == pytest.approx(0.1 * G * (z_top + 0.03 - 0.045))


def test_validate_scores_the_quick_cases(tmp_path) -> None:
    quick = tuple(c for c in CASES if c.name in ("sphere_cup", "sphere_box", "chain_plate"))
    table = validate(("bitstar", "incremental"), time_limit=3.0, runs=1, out=tmp_path, jobs=2, cases=quick)
    assert len(table) == 12 and set(table["descent"]) == {True, False}
    by = {(r.scene, r.planner): r for r in table.itertuples() if r.descent}
    for planner in ("bitstar", "incremental"):
        cup = by[("sphere_cup", planner)]
        # The accuracy claims come from full `softfix validate` runs; this checks the scoring.
        assert cup.found == 1 and abs(cup.relative_error) < 0.1 and not cup.below_floor
        assert cup.ok == (cup.relative_error <= (0.02 if planner == "bitstar" else 0.05))
        assert by[("sphere_box", planner)].estimate_mean == math.inf and by[("sphere_box", planner)].ok
        assert by[("chain_plate", planner)].estimate_mean == 0.0 and by[("chain_plate", planner)].ok
    # Every scene's certified lower bound stands: below the truth, and a cage only where there is one.
    assert table["bound_ok"].all(), table[["scene", "descent", "lower_bound", "bound_detail"]]
    for r in table.itertuples():
        if r.scene == "sphere_box":
            assert r.caged or math.isfinite(r.lower_bound)
        else:
            assert not r.caged and r.lower_bound <= r.truth + 1e-9
    text = (tmp_path / "validation.md").read_text()
    assert "| sphere_cup | bitstar | on | 0.2943 |" in text and "| lower bound [J] | bound ok |" in text
    assert "| sphere_cup | bitstar | off | 0.2943 |" in text
    assert (tmp_path / "validation.csv").is_file() and (tmp_path / "validation.parquet").is_file()


def test_the_default_run_judges_bitstar_and_shows_the_baseline() -> None:
    assert planners_of(None) == (("bitstar", "incremental"), ("bitstar",))
    assert planners_of("all") == (("bitstar", "incremental"), ("bitstar", "incremental"))
    assert planners_of("incremental") == (("incremental",), ("incremental",))
    assert planners_of("bitstar-ompl") == (("bitstar-ompl",), ("bitstar-ompl",))
    with pytest.raises(ValueError, match="unknown planner"):
        planners_of("rrt")


def _table(planners: tuple[str, ...]) -> pd.DataFrame:
    """Validation rows for `planners` on the notched cup, as the 0.3.11 run scored them: BIT* ok,
    the baseline 11 % high without descent (not ok)."""
    rows = []
    for planner in planners:
        for descent in (True, False):
            mean = 0.1530 if (planner == "incremental" and not descent) else 0.1355
            rows.append({"scene": "sphere_notched_cup", "planner": planner, "descent": descent,
                         "truth": 0.1373, "estimate_mean": mean, "estimate_std": 0.001, "runs": 5,
                         "found": 5, "relative_error": mean / 0.1373 - 1, "planner_only_median": mean,
                         "below_floor": False, "time_to_first_solution": 0.04, "time_to_5pct": 0.4,
                         "time_to_1pct": 0.5, "ok": mean <= 0.1373 * 1.05})  # fmt: skip
    return pd.DataFrame(rows)


def test_failures_split_judged_rows_from_the_comparison() -> None:
    table = _table(("bitstar", "incremental"))
    assert failures(table, ("bitstar",)) == ([], ["sphere_notched_cup/incremental (no descent)"])
    assert failures(table, ("bitstar", "incremental")) == (
        ["sphere_notched_cup/incremental (no descent)"],
        [],
    )
    text = markdown(table, 10.0, 5, judged=("bitstar",))
    assert "| sphere_notched_cup | incremental | off | 0.1373 |" in text  # (the baseline's row stays)
    assert "The exit status judges the rows of bitstar (the default planner) only; incremental" in text
    assert "The exit status judges the rows of bitstar, incremental." in markdown(table, 10.0, 5)


@pytest.mark.parametrize(
    ("args", "ran", "code", "said"),
    [
        ((), ("bitstar", "incremental"), 0, "validation passed: every row of bitstar is ok"),
        (
            ("--planner", "all"),
            ("bitstar", "incremental"),
            1,
            "validation failed for sphere_notched_cup/incremental",
        ),
        (
            ("--planner", "incremental"),
            ("incremental",),
            1,
            "validation failed for sphere_notched_cup/incremental",
        ),
        (("--planner", "bitstar"), ("bitstar",), 0, "validation passed: every row of bitstar is ok"),
    ],
)
def test_validate_exit_status_judges_the_planners_asked_for(
    monkeypatch, tmp_path, args, ran, code, said
) -> None:
    # The runs are replaced by the table they would score (`_table`); the command's judging is real.
    calls = []

    def scored(planners, time_limit, runs, out, **kwargs):
        calls.append(planners)
        table = _table(planners)
        (out / "validation.md").parent.mkdir(parents=True, exist_ok=True)
        (out / "validation.md").write_text(markdown(table, time_limit, runs, judged=kwargs["judged"]))
        return table

    monkeypatch.setattr(validation, "validate", scored)
    result = CliRunner().invoke(app, ["validate", "--out", str(tmp_path), *args])
    assert calls == [ran] and result.exit_code == code, result.output
    assert said in result.output and "Traceback" not in result.output
    shown = "not judged (the paper's comparison): sphere_notched_cup/incremental (no descent) not ok"
    assert (shown in result.output) == (args == ())
    assert "| sphere_notched_cup | incremental | off |" in result.output or "incremental" not in ran


def test_a_lower_bound_that_claims_too_much_fails() -> None:
    cup = 0.2 * G * 0.15  # m g H, sphere_cup's truth
    assert bound_verdict(cup, 0.2 * G * (0.15 - 0.001), False, 0.2924) == (True, "L = 0.2923 J ≤ truth")
    ok, why = bound_verdict(cup, cup + 1e-6, False, 0.30)  # a planted L just above m g H
    assert not ok and "above the truth" in why
    assert bound_verdict(cup, cup + 1e-10, False, 0.30)[0]  # (rounding, not a claim)
    ok, why = bound_verdict(cup, 0.25, False, 0.20)  # above the planner's own best upper bound
    assert not ok and "above the upper bound U = 0.2 J" in why
    ok, why = bound_verdict(cup, math.inf, True, math.inf)  # a finite truth proven caged
    assert not ok and "proven caged, but the truth is finite (0.2943 J)" == why
    # The caged scene: a proof that finished, one that did not (no failure), no bound made.
    assert bound_verdict(math.inf, math.inf, True, math.inf) == (True, "caged (proven)")
    assert bound_verdict(math.inf, 0.31, False, math.inf) == (
        True, "cage not proven within the budget (L = 0.31 J)")  # fmt: skip
    assert bound_verdict(0.0, math.nan, False, 0.0, "a cylinder") == (True, "not bounded (a cylinder)")


def _escape(lower: float, caged: bool, energies: tuple[float, ...]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A one-frame escape table of bitstar runs with the given energies (J) and the frame's bound
    columns, and its convergence table (each run's final bound at 1 s)."""
    runs = range(len(energies))
    escape = pd.DataFrame({
        "frame": 0, "planner": "bitstar", "run": list(runs), "escape_energy": energies,
        "planner_energy": energies, "found": [math.isfinite(e) for e in energies],
        "time_to_first_solution": 0.05, "lower_bound": lower, "caged": caged, "bound_trivial": False,
        "bound_note": "level search", "bound_seconds": 1.0,
    })  # fmt: skip
    convergence = pd.DataFrame(
        {"planner": "bitstar", "run": list(runs), "time": 1.0, "escape_energy": energies}
    )
    return escape, convergence


def test_score_judges_the_stored_lower_bound() -> None:
    case = next(c for c in CASES if c.name == "sphere_cup")
    scene = load_scene(case.config)
    truth = case.truth(scene)
    good = score(case, scene, *_escape(0.274, False, (0.2925, 0.2930)), 0.001).iloc[0]
    assert good.ok and good.bound_ok and good.lower_bound == 0.274 and not good.caged
    planted = score(case, scene, *_escape(truth + 0.01, False, (0.2925, 0.2930)), 0.001)
    assert planted.iloc[0].ok and not planted.iloc[0].bound_ok  # the estimate is fine, the bound not
    assert failures(planted, ("bitstar",)) == (
        [f"sphere_cup/bitstar (lower bound: L = {truth + 0.01:.6g} J is above the truth {truth:.6g} J)"],
        [],
    )
    called_caged = score(case, scene, *_escape(math.inf, True, (0.2925, 0.2930)), 0.001).iloc[0]
    assert called_caged.caged and not called_caged.bound_ok
    assert "| caged (proven) | NO |" in markdown(planted.assign(caged=True, bound_ok=False), 10.0, 2)

    box = next(c for c in CASES if c.name == "sphere_box")
    scene = load_scene(box.config)
    unproven = score(box, scene, *_escape(0.4, False, (math.inf, math.inf)), 0.001).iloc[0]
    assert unproven.ok and unproven.bound_ok and unproven.bound_detail.startswith("cage not proven")
    proven = score(box, scene, *_escape(math.inf, True, (math.inf, math.inf)), 0.001).iloc[0]
    assert proven.bound_ok and proven.caged and proven.bound_detail == "caged (proven)"


def test_validate_exits_1_on_a_lower_bound_above_the_truth(monkeypatch, tmp_path) -> None:
    # BIT*'s estimates are ok (`_table`); a planted L above the truth on one row fails the command.
    def scored(planners, time_limit, runs, out, **kwargs):
        detail = "L = 0.2 J is above the truth 0.1373 J"
        table = _table(planners).assign(
            lower_bound=0.12, caged=False, bound_ok=True, bound_detail="L ≤ truth"
        )
        table.loc[0, ["lower_bound", "bound_ok", "bound_detail"]] = [0.2, False, detail]
        out.mkdir(parents=True, exist_ok=True)
        (out / "validation.md").write_text(markdown(table, time_limit, runs, judged=kwargs["judged"]))
        return table

    monkeypatch.setattr(validation, "validate", scored)
    result = CliRunner().invoke(app, ["validate", "--out", str(tmp_path), "--planner", "bitstar"])
    assert result.exit_code == 1, result.output
    assert "validation failed for sphere_notched_cup/bitstar (lower bound: L = 0.2 J is above the truth" in (
        result.output
    )
    assert "| 0.2 | NO |" in result.output and "Traceback" not in result.output
