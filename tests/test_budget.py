"""A run's budget: every part of a run keeps to its time limit (certification up to a stated
allowance, the rest said in the row), and a work budget in states gives the same result on any
machine. Time is faked (a virtual clock) or stretched, never measured: nothing here asserts how
fast this machine is."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from softfix_cli.cli import ANALYZE_OPTIONS
from softfix_cli.errors import ConfigError, SoftfixError
from softfix_cli.physics.world import World
from softfix_cli.planning.clock import NOMINAL_STATES_PER_S, allowance_of
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.probe import probe_paths
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from softfix_cli.runs.rundir import read_frames, read_table
from softfix_cli.runs.tasks import AnalyzeSettings, Task, frame_inputs
from softfix_cli.runs.taskstore import task_key
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES

NOTCHED = next(c for c in CASES if c.name == "sphere_notched_cup")


@pytest.fixture
def notched() -> World:
    scene = load_scene(NOTCHED.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    yield world
    world.close()


def virtual_clock(monkeypatch: pytest.MonkeyPatch, per_query: float) -> list[float]:
    """Replace `time.perf_counter` by a virtual clock that advances `per_query` s with every
    collision query (every placement of the object) and 1 µs with every reading: a machine whose
    checks are that slow, without waiting for it."""
    now = [0.0]

    def perf_counter() -> float:
        now[0] += 1e-6
        return now[0]

    place = World.set_configuration

    def slow(self: World, config: np.ndarray) -> list[float]:
        now[0] += per_query
        return place(self, config)

    monkeypatch.setattr(time, "perf_counter", perf_counter)
    monkeypatch.setattr(World, "set_configuration", slow)
    return now


def dense_lift(world: World, lift: float) -> np.ndarray:
    """The sphere's trivial escape lifted by `lift` m that is free, split into ~1,500 states:
    certifying it as a warm start costs a collision query or two per state."""
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    si, state = ctx.space.si, ctx.space.state
    path = next(p for p in probe_paths(ctx, lift=lift)
                if all(si.checkMotion(state(a), state(b)) for a, b in zip(p, p[1:])))  # fmt: skip
    t = np.linspace(0.0, 1.0, 500)[1:]
    return np.concatenate([path[:1], *(a + np.outer(t, b - a) for a, b in zip(path, path[1:]))])


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_a_slow_certification_is_cut_at_the_limit_and_the_allowance(planner, notched, monkeypatch) -> None:
    """On a machine where each collision query takes 2 ms, a run of 0.5 s is offered a warm start
    whose certificate takes some 3,000 queries (6 s). The run stops certifying at the limit plus
    the allowance (0.25 s), keeps no uncertified path, and its row says how long it took and how
    much of that was past the limit. (softfix ≤ 0.3.12 certified to the end: 6 s and more.)"""
    hint = dense_lift(notched, 0.16)  # (over every wall: free)
    problem = build_problem(notched, notched.start_configuration())
    virtual_clock(monkeypatch, 0.002)
    limit = 0.5
    result = run_planner(problem, planner, 3, limit, hints=[hint])
    allowance = allowance_of(limit, 1.0)
    assert allowance == pytest.approx(0.25)
    assert result.unfinished == 1 and math.isinf(result.warm_start_energy)
    # Past the limit and the allowance by at most one collision query and its bookkeeping.
    assert limit < result.time_used <= limit + allowance + 0.003
    assert result.overrun == pytest.approx(result.time_used - limit)
    assert result.stopped_by == "time"
    assert result.path is None or result.certified  # (whatever was kept is certified)


def test_a_work_budget_cuts_certification_at_its_states_and_allowance(notched) -> None:
    """The same under a work budget of 2,000 states: the warm start's certificate is cut at
    2,000 + max(5 %, 0.25 s × the nominal rate) = 4,500 states, the probe never gets a turn."""
    hint = dense_lift(notched, 0.16)
    problem = build_problem(notched, notched.start_configuration())
    result = run_planner(problem, "bitstar", 3, 600.0, hints=[hint], budget_states=2_000)
    allowance = allowance_of(2_000, NOMINAL_STATES_PER_S)
    assert allowance == 2_500
    assert result.unfinished == 1 and result.stopped_by == "states"
    assert 2_000 + allowance <= result.states_used <= 2_000 + allowance + 1
    assert math.isinf(result.probe_energy) and result.path is None


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_a_seed_and_a_work_budget_give_the_same_result_on_a_machine_50_times_slower(
    planner, notched, monkeypatch
) -> None:
    """The full pipeline (probe, planner, peak descent, certification) on the notched cup with a
    work budget of 25,000 states: run as it is, and again with every clock reading 50 times
    later (a machine 50 times slower, or as busy), the bound, the path, the states checked and
    the convergence trace in states are bit for bit the same. A time limit shorter than the
    slowed run then comes first, and the row says so."""
    problem = build_problem(notched, notched.start_configuration())
    plain = run_planner(problem, planner, 11, 600.0, budget_states=25_000)
    real = time.perf_counter
    monkeypatch.setattr(time, "perf_counter", lambda: 50.0 * real())
    slowed = run_planner(problem, planner, 11, 600.0, budget_states=25_000)
    assert plain.stopped_by == slowed.stopped_by == "states"
    assert slowed.time_used > 10 * plain.time_used  # (it did see a slower clock)
    assert plain.escape_energy == slowed.escape_energy and np.isfinite(plain.escape_energy)
    assert np.array_equal(plain.path, slowed.path)
    assert plain.states_used == slowed.states_used and plain.trace_states == slowed.trace_states
    assert [b for _, b in plain.trace] == [b for _, b in slowed.trace]
    truth = NOTCHED.truth(load_scene(NOTCHED.config))
    assert truth - 0.2 * 9.81 * notched.tolerance - 1e-9 <= plain.escape_energy
    cut = run_planner(problem, planner, 11, 0.5 * slowed.time_used, budget_states=25_000)
    assert cut.stopped_by == "time" and cut.states_used < plain.states_used


def test_an_analysis_with_a_work_budget_stores_it_and_repeats_itself(tmp_path) -> None:
    """`analyze_run(budget_states=…)`: every row carries the budget, the states checked and what
    ended the run; a second analysis (forced) gives the same table; a task of another budget is
    another task (its key differs), and no budget keeps the keys of analyses without one."""
    run = simulate_scene(load_scene(NOTCHED.config), tmp_path / "cup")
    first = analyze_run(run, jobs=1, planners=("bitstar", "incremental"), runs=1, time_limit=600.0,
                        budget_states=8_000)  # fmt: skip
    assert (first["budget_states"] == 8_000).all() and (first["stopped_by"] == "states").all()
    assert (first["states_used"] >= 8_000).all() and (first["overrun"] == 0.0).all()
    again = analyze_run(run, jobs=1, planners=("bitstar", "incremental"), runs=1, time_limit=600.0,
                        budget_states=8_000, force=True)  # fmt: skip
    same = ["escape_energy", "planner_energy", "states_used", "validity_checks", "task_key"]
    assert first[same].equals(again[same])
    table, scene, _ = read_frames(run)
    frame = frame_inputs(table, scene)[0]
    task = Task(0, "bitstar", 0, 1)
    base = AnalyzeSettings(planners=("bitstar",))
    keys = {n: task_key(task, base.with_overrides(budget_states=n), frame, scene) for n in (0, 8_000, 9_000)}
    assert len(set(keys.values())) == 3
    settings = {k: v for k, v in base.__dict__.items() if k != "budget_states"}
    assert "budget_states" not in settings and keys[0] == task_key(task, base, frame, scene)


def test_a_work_budget_is_read_from_a_scene_and_the_command_line_and_bad_ones_named(tmp_path) -> None:
    path = tmp_path / "scene.yaml"
    text = "name: a\nobject: {asset: ring}\nanalyze: {budget_states: %s}\n"
    path.write_text(text % "120000")
    assert load_scene(path).analyze.budget_states == 120_000
    assert load_scene(NOTCHED.config).analyze.budget_states == 0  # (none unless asked for)
    for bad, said in (("-1", "must be"), ("2.5", "expected an integer"), ("many", "expected an integer")):
        path.write_text(text % bad)
        with pytest.raises(ConfigError, match=f"analyze.budget_states = .*{said}"):
            load_scene(path)
    with pytest.raises(SoftfixError, match="--budget-states = -5"):
        AnalyzeSettings().with_overrides(lambda key: ANALYZE_OPTIONS.get(key, key), budget_states=-5)


def test_softfix_analyze_takes_a_work_budget(tmp_path) -> None:
    from typer.testing import CliRunner

    from softfix_cli.cli import app

    run = simulate_scene(load_scene(NOTCHED.config), tmp_path / "cup")
    args = ["analyze", "--run", str(run.path), "--planner", "bitstar", "--runs", "1", "--jobs", "1"]
    done = CliRunner().invoke(app, [*args, "--time-limit", "600", "--budget-states", "3000"])
    assert done.exit_code == 0, done.output
    assert "budget [states]" in done.output and " 3000 " in done.output
    escape = read_table(run.escape, "")[0]
    assert list(escape["budget_states"]) == [3000] and list(escape["stopped_by"]) == ["states"]
    bad = CliRunner().invoke(app, ["analyze", "--run", str(run.path), "--budget-states", "-1"])
    assert bad.exit_code != 0 and "--budget-states = -1" in bad.output
