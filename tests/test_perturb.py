"""Perturbation trials: kicks of known kinetic energy, escape counts on closed-form scenes, the
cross-check's verdicts and the `softfix perturb` command. Seeded and bounded in trials."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.perturb.crosscheck import cross_check, escape_rates
from softfix_cli.perturb.kick import (
    kinetic_energy,
    kinetic_energy_now,
    mass_matrix,
    random_velocity,
    set_velocity,
)
from softfix_cli.perturb.perturb import frame_levels, perturb_run
from softfix_cli.perturb.trial import PerturbSettings
from softfix_cli.physics.world import World
from softfix_cli.runs.rundir import write_table
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES

CASE = {c.name: c for c in CASES}


def test_a_kick_has_the_kinetic_energy_asked_for(sphere_in_cup) -> None:
    """For a solid sphere T = ½ m |v|² + ½ (2/5 m r²) |ω|², computed by hand from the velocity
    PyBullet holds after the kick."""
    world = World(sphere_in_cup)
    try:
        world.set_configuration(world.start_configuration())
        m, r = sphere_in_cup.object.params["mass"], sphere_in_cup.object.params["radius"]
        matrix = mass_matrix(world)
        assert matrix[:3, :3] == pytest.approx(m * np.eye(3))
        assert matrix[3:, 3:] == pytest.approx(0.4 * m * r * r * np.eye(3))
        rng = np.random.default_rng(3)
        for energy in (0.01, 0.5, 7.0):
            velocity = random_velocity(rng, matrix, energy, world.object_radius())
            set_velocity(world, velocity)
            v, w = velocity[:3], velocity[3:]
            by_hand = 0.5 * m * v @ v + 0.5 * 0.4 * m * r * r * w @ w
            assert by_hand == pytest.approx(energy, rel=1e-9)
            assert kinetic_energy_now(world) == pytest.approx(energy, rel=1e-6)
    finally:
        world.close()


def test_an_articulated_kick_counts_the_links_energy() -> None:
    """The mass matrix of a chain agrees with the links' energy ½ Σ mᵢ|vᵢ|² + ωᵢᵀIᵢωᵢ summed
    from PyBullet's own link velocities, for random joint rates too."""
    world = World(load_scene(CASE["chain_plate"].config))
    try:
        world.set_configuration(world.start_configuration())
        matrix = mass_matrix(world)
        rng = np.random.default_rng(0)
        velocity = random_velocity(rng, matrix, 0.3, world.object_radius())
        assert np.any(velocity[6:] != 0)
        set_velocity(world, velocity)
        assert kinetic_energy(matrix, velocity) == pytest.approx(0.3)
        assert kinetic_energy_now(world) == pytest.approx(0.3, rel=1e-6)
    finally:
        world.close()


def _kick_counts(tmp_path, name: str, multiples: list[float], trials: int) -> pd.DataFrame:
    scene = load_scene(CASE[name].config)
    run = simulate_scene(scene, tmp_path / name)
    truth = CASE[name].truth(scene)
    energies = [m * truth for m in multiples] if math.isfinite(truth) else multiples
    result = perturb_run(run, frames="0", energies=energies, trials=trials, jobs=2)
    return escape_rates(result.trials)


def test_no_kick_below_the_truth_escapes_and_some_well_above_do(tmp_path) -> None:
    """Sphere in a cup, truth m g H = 0.2943 J: below it energy conservation forbids an escape;
    at 4 m g H 7 of 20 kicks escaped when measured (inelastic contacts eat most kicks)."""
    rates = _kick_counts(tmp_path, "sphere_cup", [0.5, 0.9, 4.0], trials=20)
    escapes = dict(zip(rates["level"], rates["escapes"]))
    assert escapes[0] == 0 and escapes[1] == 0
    assert escapes[2] >= 1


def test_a_caged_sphere_never_escapes(tmp_path) -> None:
    """A sphere closed in a box: no kick gets it out, not even 20 J (about 100 times its weight
    times the box), so a kick cannot tunnel through a wall at the trials' time step."""
    rates = _kick_counts(tmp_path, "sphere_box", [1.0, 20.0], trials=6)
    assert rates["escapes"].sum() == 0


def _trials(
    rows: list[tuple[float, bool, bool | None]], gain: float = -0.001, rise: float = 0.3
) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "frame": 4,
                "level": i,
                "energy": e,
                "relative": math.nan,
                "trial": 0,
                "seed": 10 + i,
                "escaped": esc,
                "certified": cert,
                "certified_rise": rise if cert else math.nan,
                "energy_gain": gain,
                "certificate": "" if cert else "edge 3",
                "obstacles": "hold",
            }
            for i, (e, esc, cert) in enumerate(rows)
        ]
    ).astype({"certified": "boolean"})


def test_the_cross_check_names_violations_and_suspects() -> None:
    weight, tolerance = 2.0, 0.001  # margin m g t = 0.002 J
    consistent = cross_check(_trials([(0.5, False, None), (1.2, True, None)]), {4: 1.0}, weight, tolerance)
    assert consistent["verdict"].tolist() == ["consistent"] and consistent["smallest_escape"].iloc[0] == 1.2
    within = cross_check(_trials([(0.999, True, None)]), {4: 1.0}, weight, tolerance)
    assert within["verdict"].tolist() == ["consistent"]  # (within the margin a planner may sink)
    violation = cross_check(_trials([(0.5, True, True), (0.7, True, True)]), {4: 1.0}, weight, tolerance)
    row = violation.iloc[0]
    assert row["verdict"] == "violation" and row["smallest_escape"] == 0.5 and row["seed"] == 10
    suspect = cross_check(_trials([(0.5, True, False)]), {4: 1.0}, weight, tolerance)
    assert suspect["verdict"].tolist() == ["suspect"] and "edge 3" in suspect["detail"].iloc[0]
    caged = cross_check(_trials([(0.5, True, True)]), {4: math.inf}, weight, tolerance)
    assert caged["verdict"].tolist() == ["violation"]
    nothing = cross_check(_trials([(0.5, False, None)]), {4: 1.0}, weight, tolerance)
    assert nothing["verdict"].tolist() == ["no escape"]
    assert cross_check(_trials([(0.5, True, None)]), {}, weight, tolerance)["verdict"].tolist() == [
        "not analysed"
    ]
    # A trial whose simulation gained energy (more than 1 % of its kick) proves nothing ...
    pumped = cross_check(_trials([(0.5, True, False)], gain=0.2), {4: 1.0}, weight, tolerance).iloc[0]
    assert pumped["verdict"] == "no escape" and pumped["unphysical"] == 1 and pumped["escapes"] == 1
    # ... and a certified path is a proof by its own peak rise, not by its kick.
    high = cross_check(_trials([(0.5, True, True)], gain=0.7, rise=1.1), {4: 1.0}, weight, tolerance)
    assert high["verdict"].tolist() == ["no escape"]


def test_relative_levels_need_a_finite_positive_bound() -> None:
    assert frame_levels(3, 2.0, None, [0.5, 2]) == [(1.0, 0.5), (4.0, 2.0)]
    assert frame_levels(3, 2.0, [1.0], None) == [(1.0, 0.5)]
    with pytest.raises(Exception, match="frame 3: no escape path"):
        frame_levels(3, math.inf, None, [1.0])
    with pytest.raises(Exception, match="0 J"):
        frame_levels(3, 0.0, None, None)
    with pytest.raises(Exception, match="analyze"):
        frame_levels(3, None, None, None)


def test_perturb_command_finds_a_planted_loose_bound(tmp_path) -> None:
    """A stored bound of 8 m g H for the sphere in a cup (truth m g H) is loose: kicks of half of
    it escape along trajectories that certify as escape paths, each rising more than the truth;
    `softfix perturb` writes the trials, says so and exits 1. Run again, it reuses them."""
    scene = load_scene(CASE["sphere_cup"].config)
    run = simulate_scene(scene, tmp_path / "cup")
    truth = CASE["sphere_cup"].truth(scene)
    planted = pd.DataFrame(
        [
            {
                "frame": 0,
                "planner": "bitstar",
                "run": 0,
                "escape_energy": 8 * truth,
                "found": True,
                "collision_tolerance": 0.001,
                "time_limit": 1.0,
            }
        ]
    )
    write_table(planted, run.escape, {})
    args = ["perturb", "--run", str(run.path), "--relative", "0.5", "--trials", "20", "--jobs", "2"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1, result.output
    assert "violation" in result.output and "cross-check failed for frame(s) 0" in result.output
    trials = pd.read_parquet(run.path / "perturb.parquet")
    certified = trials[trials["certified"].fillna(False).astype(bool)]
    assert len(certified) >= 1 and bool((certified["certified_rise"] >= truth - 0.2 * 9.81 * 0.001).all())
    seen: list[tuple[int, int]] = []
    resumed = perturb_run(run, relative=[0.5], trials=20, jobs=2, progress=lambda d, n: seen.append((d, n)))
    assert seen[0] == (20, 20)  # every trial found stored: none run again
    assert resumed.trials["escaped"].tolist() == trials["escaped"].tolist()
    both = CliRunner().invoke(app, [*args, "--energies", "0.1", "--relative", "1"])
    assert both.exit_code == 1 and "not both" in both.output


def test_perturb_settings_are_checked() -> None:
    with pytest.raises(Exception, match="--obstacles wobble: choose from hold, script"):
        PerturbSettings().with_overrides(lambda k: "--" + k, obstacles="wobble")
    with pytest.raises(Exception, match="--trials = 0"):
        PerturbSettings().with_overrides(lambda k: "--" + k, trials=0)


def test_trials_run_on_a_dask_cluster(tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    scene = load_scene(CASE["sphere_cup"].config)
    run = simulate_scene(scene, tmp_path / "cup")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        result = perturb_run(run, frames="0", energies=[0.1, 0.25], trials=3, backend="dask",
                             scheduler=cluster.scheduler_address)  # fmt: skip
    assert len(result.trials) == 6 and not result.trials["escaped"].any()  # (both below m g H = 0.294 J)
    assert len(list((run.path / "perturb_tasks").glob("*.json"))) == 6


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--energies", "abc"], "--energies abc: expected numbers"),
        (["--energies", "nan"], "every level must be a number > 0"),
        (["--relative", "0"], "every level must be a number > 0"),
        (["--frame", "99"], "frame 99 does not exist"),
        (["--trials", "0"], "--trials = 0: must be >= 1"),
        (["--time-step", "1"], "--time-step = 1.0: must be > 0 and <= 0.01 s"),
        (["--obstacles", "x"], "--obstacles x: choose from hold, script"),
        (["--frame", "0"], "frame 0 has no escape energy"),
        ([], "no analysed frames"),
    ],
)
def test_bad_perturb_options_end_in_one_line(tmp_path, args, message) -> None:
    run = simulate_scene(load_scene(CASE["sphere_cup"].config), tmp_path / "cup")
    result = CliRunner().invoke(app, ["perturb", "--run", str(run.path), *args])
    errors = [line for line in result.output.splitlines() if line.startswith("softfix: error:")]
    assert result.exit_code == 1 and len(errors) == 1 and message in errors[0], result.output
    assert "Traceback" not in result.output
