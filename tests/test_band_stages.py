"""Bands through perturb, report and validate, against answers derived by hand.

The scene: a closed band of N = 6 points (M = 0.06 kg, k = 20 N/m, r = 3 mm) dropped onto the
floor of an open cup with walls H = 5 cm high (2 cm thick). To escape, some control point must
first cross a wall — over its top, the only way out of a cup: at the first instant any point
is H + r − τ high (its capsule clear of the wall's top face by the tolerance τ), every other
point is still inside, above the floor: z ≥ r − τ. So the energy rises by at least

    L = min over i of  m g (H + r − τ − zᵢ) + Σⱼ≠ᵢ m g (r − τ − zⱼ)  − elastic(start),

m = M / N, z the start's heights: no kick below L can get the band out, in any direction, as
long as the simulation does not make energy. (Planners find about M g H, lifting it whole.)
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.errors import SoftfixError
from softfix_cli.perturb.crosscheck import escape_rates
from softfix_cli.perturb.kick import band_mass_matrix, band_velocity, kinetic_energy
from softfix_cli.perturb.perturb import perturb_run
from softfix_cli.physics.band import BandModel
from softfix_cli.physics.band_motion import BandMotion
from softfix_cli.physics.band_world import TUBE_RGBA, BandWorld
from softfix_cli.report.render import auto_camera, render
from softfix_cli.report.report import write_report
from softfix_cli.runs.rundir import RunDir, read_frames
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.frames import frame_configurations
from softfix_cli.scene.specs import CameraSpec
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.band_truths import capped_band_truth
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES, markdown, validate
from tests.conftest import make_scene
from tests.test_band_simulation import LIFT, ring

G = 9.81
N, MASS, RADIUS, H = 6, 0.06, 0.003, 0.05  # points, kg, m, m
CASE = {c.name: c for c in CASES}


def hexagon(circumradius: float, z: float) -> list[list[float]]:
    return [[circumradius * math.cos(2 * math.pi * i / N), circumradius * math.sin(2 * math.pi * i / N), z]
            for i in range(N)]  # fmt: skip


def band_in_cup(**simulate: float):
    band = {"points": hexagon(0.04, 0.004), "radius": RADIUS, "mass": MASS, "stiffness": 20.0,
            "rest_length": 0.045}  # fmt: skip
    cup = {"asset": "cup", "params": {"inner_width": 0.15, "wall_height": H}}
    return make_scene({"band": band}, [cup], simulate={"duration": 0.3, "frames": 3, **simulate})


@pytest.fixture(scope="module")
def cup_run(tmp_path_factory) -> RunDir:
    """The band dropped into the cup (0.3 s, 3 frames) and its last frame analysed by BIT* in a
    work budget of 2000 states."""
    run = simulate_scene(band_in_cup(), tmp_path_factory.mktemp("band") / "cup")
    analyze_run(run, frames="last", jobs=1, planners=("bitstar",), runs=1, time_limit=600.0,
                budget_states=2000)  # fmt: skip
    return run


def cup_lower_bound(run: RunDir) -> tuple[float, int]:
    """L of the module docstring (J) for the run's last frame, and that frame's number."""
    frames, scene, _ = read_frames(run)
    world = BandWorld(scene)
    try:
        x = frame_configurations(frames)[-1]
        m, tau = world.model.point_mass, world.tolerance
        z = x[2::3]
        floor = m * G * (RADIUS - tau - z)
        over = m * G * (H + RADIUS - tau - z)
        lower = float(np.min(over + floor.sum() - floor)) - float(world.model.elastic(x)[0])
    finally:
        world.close()
    return lower, int(frames["frame"].iloc[-1])


# ----------------------------------------------------------------------------- perturb


def test_a_band_kick_has_the_energy_asked_for_and_moves_its_centre_of_mass_ballistically() -> None:
    """½ m Σ|vᵢ|² = K by hand; the mass matrix is m I (m = M / N). Free of obstacles and undamped,
    the springs' forces cancel in the sum, so the centre of mass flies as a thrown point:
    c(t) = c₀ + V t − ½ g t² ẑ with V the mean velocity, and the energy stays K."""
    scene = band_in_cup()
    model = BandModel.of(scene.object, scene.gravity)  # type: ignore[arg-type]
    assert np.allclose(band_mass_matrix(model), MASS / N * np.eye(3 * N))
    rng = np.random.default_rng(5)
    x0 = np.array(hexagon(0.05, 0.5)).reshape(-1)  # stretched: the springs pull
    for energy in (0.002, 0.3, 4.0):
        velocity = band_velocity(rng, model, energy)
        assert 0.5 * (MASS / N) * float(velocity @ velocity) == pytest.approx(energy, rel=1e-12)
        assert kinetic_energy(band_mass_matrix(model), velocity) == pytest.approx(energy, rel=1e-12)
        motion = BandMotion(model, x0, 0.001, 0.0)
        motion.v = velocity.reshape(-1, 3)
        assert motion.kinetic() == pytest.approx(energy, rel=1e-12)
        e0 = motion.mechanical()
        for _ in range(100):
            motion.step()
        t = 0.1
        centre = x0.reshape(-1, 3).mean(axis=0) + velocity.reshape(-1, 3).mean(axis=0) * t
        centre[2] -= 0.5 * G * t * t
        np.testing.assert_allclose(motion.x.mean(axis=0), centre, atol=1e-9)
        assert motion.mechanical() == pytest.approx(e0, rel=1e-3)
    # Directions are uniform in R^3N: each coordinate's share of |v|² averages 1 / 3N.
    shares = np.array([v * v / (v @ v) for v in (band_velocity(rng, model, 1.0) for _ in range(4000))])
    np.testing.assert_allclose(shares.mean(axis=0), 1 / (3 * N), atol=0.01)


def test_no_kick_below_the_closed_form_gets_the_band_out_and_strong_ones_do(cup_run) -> None:
    lower, frame = cup_lower_bound(cup_run)
    assert lower == pytest.approx(MASS / N * G * H, rel=0.05)
    result = perturb_run(cup_run, frames=str(frame), relative=[0.1, 30.0], trials=4, jobs=1, duration=0.5)
    bound = float(result.check["bound"].iloc[0])
    assert lower <= bound <= 1.1 * MASS * G * H  # (BIT*'s bound: about M g H)
    assert 0.1 * bound < lower  # level 0 is below the closed form
    rates = escape_rates(result.trials)
    escapes = dict(zip(rates["level"], rates["escapes"]))
    assert escapes[0] == 0 and escapes[1] >= 1, rates
    check = result.check.iloc[0]
    assert check["unphysical"] == 0 and check["verdict"] == "consistent", check.to_dict()
    # The band's final points are stored under its columns.
    assert {"final_x_0", "final_z_5"} <= set(result.trials.columns) and "final_qw" not in result.trials


def test_a_band_on_a_lift_is_held_or_carried(tmp_path) -> None:
    """A band resting on a lift's plate, kicked with K = 1 µJ: with the plate held its centre of
    mass rises at most K / (M g) ≈ 10 µm; with the plate on its script (up 5 cm in 0.5 s) it is
    carried out of the frame's obstacle box — the obstacles did the work, so nothing is judged."""
    (tmp_path / "lift.urdf").write_text(LIFT)
    band = {"points": ring(6, 0.05, 0.003), "stiffness": 50.0, "rest_length": 0.05, "radius": 0.003,
            "mass": 0.01}  # fmt: skip
    lift = {"urdf": str(tmp_path / "lift.urdf"), "name": "lift", "motion": [{"time": 0.5, "joints": [0.05]}]}
    run = simulate_scene(make_scene({"band": band}, [lift], simulate={"duration": 0.0}), tmp_path / "run")
    kick = 1e-6
    held = perturb_run(run, frames="0", energies=[kick], trials=2, jobs=1, duration=0.3)
    assert not held.trials["escaped"].any() and held.check["verdict"].iloc[0] == "no escape"
    assert (held.trials["peak_height"] <= 0.003 + kick / (0.01 * G) + 1e-9).all()
    carried = perturb_run(
        run, frames="0", energies=[kick], trials=2, jobs=1, duration=0.3, obstacles="script"
    )
    assert carried.trials["escaped"].all() and (carried.trials["energy_gain"] > 0).all()
    assert carried.check["verdict"].iloc[0] == "not checked"


def test_a_massless_band_cannot_be_kicked(tmp_path) -> None:
    run = simulate_scene(load_scene(CASE["band_capped_cylinder"].config), tmp_path / "post")
    with pytest.raises(SoftfixError, match="object.band.mass is 0 kg: a massless band"):
        perturb_run(run, frames="0", energies=[0.01], trials=1, jobs=1)
    result = CliRunner().invoke(
        app, ["perturb", "--run", str(run.path), "--frame", "0", "--energies", "0.01"]
    )
    errors = [line for line in result.output.splitlines() if line.startswith("softfix: error:")]
    assert result.exit_code == 1 and len(errors) == 1 and "cannot be kicked" in errors[0], result.output


# ----------------------------------------------------------------------------- report


def test_report_of_a_band_run(cup_run) -> None:
    _, frame = cup_lower_bound(cup_run)
    perturb_run(cup_run, frames=str(frame), relative=[0.1, 30.0], trials=4, jobs=1, duration=0.5)
    index = write_report(cup_run, animate=frame)
    out = cup_run.report
    written = {p.name for p in out.iterdir()}
    expected = {"energy_curves.png", "convergence.png", f"critical_{frame}.png", f"escape_{frame}.gif",
                "perturbation.png", "index.html"}  # fmt: skip
    assert expected <= written, written
    page = index.read_text()
    sources = re.findall(r'<img src="([^"]*)"', page)
    assert len(sources) == 5  # every figure and picture embedded
    assert f"Frame {frame}: the start configuration and the maximum-energy state" in page
    assert f"The best escape path of frame {frame}." in page
    assert "bands are not covered by the certified lower bound" in page  # (no L claimed)


def test_a_band_picture_shows_the_tube(cup_run) -> None:
    """The tube is drawn: a picture with the band differs from one without it, and the pixels
    that differ are the tube's colour (red over the grey cup); the camera sees every point."""
    frames, scene, _ = read_frames(cup_run)
    world = BandWorld(scene)
    try:
        x = frame_configurations(frames)[-1]
        far = x + np.tile([0.0, 0.0, 0.3], N)  # 30 cm above the cup
        camera = auto_camera(world, CameraSpec(width=160, height=120), far[None])
        with_band = render(world, far, camera).astype(int)
        world.hide_tube()
        without = render(world, None, camera).astype(int)
    finally:
        world.close()
    changed = np.any(with_band != without, axis=2)
    assert changed.sum() > 50
    tube = np.array(TUBE_RGBA[:3]) * 255
    pixels = with_band[changed]
    reddish = (pixels[:, 0] > pixels[:, 1] + 40) & (pixels[:, 0] > pixels[:, 2] + 40)
    assert reddish.mean() > 0.8 and np.linalg.norm(pixels.mean(axis=0) - tube) < 120
    # The lifted band is in view: no changed pixel on the picture's border rows and columns.
    assert not (changed[0].any() or changed[-1].any() or changed[:, 0].any() or changed[:, -1].any())


# ----------------------------------------------------------------------------- validate


def test_the_validation_band_is_scored_against_its_closed_form(tmp_path) -> None:
    """The capped post's band: truth E* = 6 · ½ · 5 N/m · (2 · 0.062 m · tan 30° − 0.02 m)²
    (the config's header, by hand), its floor the same with ρ − τ; no lower bound is claimed."""
    case = CASE["band_capped_cylinder"]
    scene = load_scene(case.config)
    rho = 0.06 + 0.002
    assert case.truth(scene) == pytest.approx(6 * 0.5 * 5.0 * (2 * rho * math.tan(math.pi / 6) - 0.02) ** 2)
    tau = 0.0002
    assert case.floor(scene, tau) == pytest.approx(capped_band_truth(scene, tau))
    assert case.floor(scene, tau) == pytest.approx(
        6 * 0.5 * 5.0 * (2 * (rho - tau) * math.tan(math.pi / 6) - 0.02) ** 2
    )
    table = validate(("bitstar",), time_limit=600.0, runs=1, out=tmp_path, jobs=1, cases=(case,),
                     descents=(True,), budget_states=2000)  # fmt: skip
    row = table.iloc[0]
    assert row["found"] == 1 and not row["below_floor"] and row["estimate_mean"] >= case.floor(scene, tau)
    assert math.isnan(row["lower_bound"]) and row["bound_ok"] and "not bounded" in row["bound_detail"]
    assert "| band_capped_cylinder | bitstar | on | 0.03993 |" in markdown(table, 600.0, 1, 2000)
