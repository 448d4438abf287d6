"""A band's simulation (`physics.band_motion`, `softfix simulate` and `replay` of a band): the
integrator against closed forms, contacts against real PyBullet obstacles, the stage end to end."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.optimize import brentq
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.errors import ConfigError, SoftfixError, StartInCollisionError
from softfix_cli.physics.band import BandModel
from softfix_cli.physics.band_motion import SWING, BandHealth, BandMotion, BandProjection
from softfix_cli.physics.band_world import BandWorld
from softfix_cli.physics.health import SimulationError
from softfix_cli.runs.rundir import RunDir, read_frames
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.frames import band_columns, frame_configurations
from softfix_cli.scene.specs import BandSpec
from softfix_cli.stages.replay import replay_poses
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import make_scene

G = 9.81
DT = 1.0 / 240.0
BOX = """<robot name="box"><link name="base"><collision><origin xyz="0 0 -0.05"/>
<geometry><box size="0.3 0.3 0.1"/></geometry></collision></link></robot>"""
# A post of radius 1 cm, 0.2 m tall, on a plate (top at z = 0), with a cap of radius 3 cm on top.
POST = """<robot name="post"><link name="base">
<collision><origin xyz="0 0 -0.01"/><geometry><box size="0.2 0.2 0.02"/></geometry></collision>
<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
<collision><origin xyz="0 0 0.205"/><geometry><cylinder radius="0.03" length="0.01"/></geometry></collision>
</link></robot>"""
# A plate on a prismatic joint along z (a lift), its top at z = 0 when the joint is at 0.
LIFT = """<robot name="lift"><link name="ground"/>
<link name="plate"><inertial><mass value="1"/>
<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
<collision><origin xyz="0 0 -0.01"/><geometry><box size="0.3 0.3 0.02"/></geometry></collision></link>
<joint name="lift" type="prismatic"><parent link="ground"/><child link="plate"/><axis xyz="0 0 1"/>
<limit lower="0" upper="0.2" effort="100" velocity="1"/></joint></robot>"""


def ring(count: int, radius: float, z: float) -> list[list[float]]:
    """`count` points evenly on a horizontal circle about the z axis (m)."""
    angles = np.linspace(0.0, 2 * np.pi, count + 1)[:-1]
    return [[radius * math.cos(a), radius * math.sin(a), z] for a in angles]


def winding(config: np.ndarray) -> float:
    """How many times a closed band winds about the z axis (from its points' angles)."""
    p = np.asarray(config).reshape(-1, 3)
    angles = np.arctan2(p[:, 1], p[:, 0])
    turns = (np.diff(np.r_[angles, angles[0]]) + np.pi) % (2 * np.pi) - np.pi
    return float(np.sum(turns) / (2 * np.pi))


def linking_number(a: np.ndarray, b: np.ndarray) -> float:
    """The Gauss linking number of two closed polylines a (n, 3) and b (m, 3): the sum over all
    pairs of edges of the signed solid angle one edge sweeps as seen along the other, over 4 π
    (the exact formula for straight edges: Klenin & Langowski 2000). An integer when they do
    not meet."""
    p1, p2 = a[:, None], np.roll(a, -1, axis=0)[:, None]
    p3, p4 = b[None], np.roll(b, -1, axis=0)[None]
    r13, r14, r23, r24 = p3 - p1, p4 - p1, p3 - p2, p4 - p2
    faces = [np.cross(r13, r14), np.cross(r14, r24), np.cross(r24, r23), np.cross(r23, r13)]
    faces = [f / np.linalg.norm(f, axis=-1, keepdims=True) for f in faces]
    angle = sum(np.arcsin(np.clip(np.sum(faces[i] * faces[(i + 1) % 4], axis=-1), -1, 1)) for i in range(4))
    sign = np.sign(np.sum(np.cross(p4 - p3, p2 - p1) * r13, axis=-1))
    return float(np.sum(angle * sign) / (4 * math.pi))


def band_scene(tmp_path, urdf: str, band: dict, **extra):
    path = tmp_path / "obstacle.urdf"
    path.write_text(urdf)
    return make_scene({"band": band}, [{"urdf": str(path), "name": "obstacle"}], **extra)


def model_of(gravity: float = G, **band) -> BandModel:
    return BandModel.of(BandSpec(**band), gravity)


# ---- the integrator in free space -------------------------------------------------------------
def test_a_free_band_falls_as_velocity_verlet_says() -> None:
    # Slack springs (every segment shorter than ℓ₀) pull nothing: each point falls freely, and a
    # kick–drift–kick step is exact for a constant force: z = z0 − g t² / 2, v = −g t.
    k, mass = 40.0, 0.018
    points = ((0.0, 0.0, 1.0), (0.01, 0.0, 1.0), (0.005, 0.008, 1.0))
    model = model_of(points=points, stiffness=k, rest_length=0.05, mass=mass)
    motion = BandMotion(model, np.ravel(points), DT, damping=0.0)
    substeps = math.ceil(DT * 2 * math.sqrt(k / (mass / 3)) / SWING)  # ω_max = 2 √(k / m)
    assert motion.substeps == substeps == 3
    steps = 100
    for _ in range(steps):
        motion.step()
    t = steps * DT
    assert np.allclose(motion.configuration[2::3], 1.0 - 0.5 * G * t * t, rtol=0, atol=1e-12)
    assert np.allclose(motion.v, [[0.0, 0.0, -G * t]] * 3, rtol=0, atol=1e-12)
    assert np.allclose(motion.configuration.reshape(-1, 3)[:, :2], np.asarray(points)[:, :2], atol=1e-15)
    assert motion.time == pytest.approx(t)
    assert motion.mechanical() == pytest.approx(model.total_one(np.ravel(points)), rel=1e-12)


def test_a_stretched_band_with_damping_loses_energy_every_step() -> None:
    # No gravity, released stretched to 1.5 × ℓ₀: elastic energy only, which the drag force
    # −γ m v takes away (dE/dt = −γ m v² ≤ 0); the energy measured each step never rises.
    s = 0.03
    points = ((0, 0, 0), (s, 0, 0), (s / 2, 0.8 * s, 0), (0, s / 2, 0.01))
    model = model_of(0.0, points=points, stiffness=100.0, rest_length=0.02, mass=0.04, damping=2.0)
    motion = BandMotion(model, np.ravel(points), DT, damping=2.0)
    energies = [motion.mechanical()]
    for _ in range(480):
        motion.step()
        energies.append(motion.mechanical())
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < 0.01 * energies[0]
    # Momentum: the forces between the points cancel and the drag is proportional to velocity,
    # so the centroid of a band released at rest stays where it was.
    assert np.allclose(motion.x.mean(axis=0), np.asarray(points).mean(axis=0), atol=1e-12)


def test_undamped_springs_keep_their_energy_within_the_substep_rules_drift() -> None:
    # With no damping nothing takes energy away: over 2 s the integrator keeps it within 5 %
    # (the kink of max(0, L − ℓ₀) is what makes symplectic Euler drift at all).
    s = 0.03
    points = ((0, 0, 0), (s, 0, 0), (s / 2, 0.8 * s, 0), (0, s / 2, 0.01))
    model = model_of(0.0, points=points, stiffness=100.0, rest_length=0.02, mass=0.04)
    motion = BandMotion(model, np.ravel(points), DT, damping=0.0)
    start = motion.mechanical()
    energies = []
    for _ in range(480):
        motion.step()
        energies.append(motion.mechanical())
    assert max(abs(e - start) for e in energies) < 0.05 * start


def test_a_band_of_no_mass_relaxes_where_it_is() -> None:
    # Mass 0: no weight, so it does not fall; its stretch relaxes (quasi-statically) until no
    # segment is longer than ℓ₀, its centroid fixed (the springs' forces cancel).
    points = ((0, 0, 0.5), (0.1, 0, 0.5), (0.05, 0.08, 0.5))
    model = model_of(points=points, stiffness=50.0, rest_length=0.02, mass=0.0)
    motion = BandMotion(model, np.ravel(points), DT, damping=1.0)
    assert motion.quasi_static and motion.kinetic() == 0.0
    start = model.elastic(motion.configuration[None])[0]
    for _ in range(240):
        motion.step()
    assert model.elastic(motion.configuration[None])[0] < 1e-6 * start
    assert np.allclose(motion.x.mean(axis=0), np.asarray(points).mean(axis=0), atol=1e-12)
    assert np.allclose(motion.configuration[2::3], 0.5, atol=1e-12)


def test_length_projection_leaves_no_segment_longer_than_its_rest_length() -> None:
    rng = np.random.default_rng(3)
    for closed in (True, False):
        ends = () if closed else ((-0.1, 0.0, 0.0), (0.1, 0.0, 0.0))
        points = tuple(map(tuple, rng.uniform(-0.05, 0.05, (6, 3))))
        segments = 6 if closed else 7
        rest = tuple(rng.uniform(0.03, 0.06, segments))
        model = model_of(points=points, closed=closed, ends=ends, rest_length=rest, inextensible=True)
        projection = BandProjection(model)
        for _ in range(50):
            x = rng.uniform(-0.15, 0.15, (6, 3))
            limited = projection.limit_lengths(x)
            assert np.all(model.segment_lengths(limited.reshape(1, -1))[0] <= model.rest_length * (1 + 1e-12))
            assert not model.overstretched(limited.reshape(1, -1))[0]
        within = 0.5 * np.asarray(points)  # (every segment within its ℓ₀: left as it is)
        if np.all(model.segment_lengths(within.reshape(1, -1))[0] <= model.rest_length):
            assert np.array_equal(projection.limit_lengths(within), within)


def test_an_inextensible_band_never_exceeds_its_rest_length_and_hangs_as_a_catenary() -> None:
    # A chain of 6 points of equal mass between two fixed ends 0.2 m apart, 7 links of 4 cm
    # (0.28 m): let go straight, it falls until taut and swings; after every step no link is longer
    # than 4 cm. At rest it is the discrete catenary: the horizontal tension H is the same in every
    # link and each point's weight w turns it, so link j (of 7) slopes at tan θ_j = (3 − j) w / H,
    # H set by Σ ℓ cos θ_j = 0.2 m; the middle link is level at 0.3 m − ℓ (sin θ_0 + sin θ_1 + sin θ_2).
    ends = ((-0.1, 0.0, 0.3), (0.1, 0.0, 0.3))
    points = tuple((x, 0.0, 0.3) for x in np.linspace(-0.1, 0.1, 8)[1:-1])
    model = model_of(points=points, closed=False, ends=ends, rest_length=0.04, inextensible=True, mass=0.06)
    motion = BandMotion(model, np.ravel(points), DT, damping=2.0)
    longest = []
    for _ in range(1200):
        motion.step()
        longest.append(float(np.max(model.segment_lengths(motion.configuration[None])[0])))
    assert max(longest) <= 0.04 * (1 + 1e-12)
    assert min(longest[600:]) > 0.04 * (1 - 1e-9)  # (taut: the constraints were at work)
    ratio = brentq(lambda a: sum(0.04 * math.cos(math.atan((3 - j) * a)) for j in range(7)) - 0.2, 1e-6, 100)
    lowest = 0.3 - sum(0.04 * math.sin(math.atan((3 - j) * ratio)) for j in range(3))
    z = motion.configuration[2::3]
    assert z[2] == pytest.approx(lowest, abs=1e-5) and z[3] == pytest.approx(lowest, abs=1e-5)


def test_a_contact_stops_a_taut_hanging_loop_as_a_whole() -> None:
    # A loop of two vertical strands (6 points, links of ℓ₀ = 5 cm at full length) hung by its
    # level top link, every point falling at 1 m/s: a contact under the top link's middle stops
    # the whole loop (no point may fall without lengthening a taut link or sinking the contact:
    # the least change of Σ |Δv|² sets every z velocity to 0; x and y stay 0). Its push up of
    # 1 mm lifts the loop by 1 mm as a whole — the least Σ |Δp|² that moves the contact point
    # up 1 mm with no link longer than ℓ₀. (Projected one after the other, the length
    # projection took back all but 1/3 of each push here.)
    ell = 0.05
    points = [(0, 0, 0), (0, 0, -ell), (0, 0, -2 * ell), (ell, 0, -2 * ell), (ell, 0, -ell), (ell, 0, 0)]
    model = model_of(points=tuple(points), closed=True, rest_length=ell, inextensible=True)
    projection = BandProjection(model)
    x = np.asarray(points, dtype=float)
    rows = projection.rows(np.array([5]), np.array([0.5]), np.array([[0.0, 0.0, 1.0]]))
    stopped = projection.stop_inward(x, np.tile([0.0, 0.0, -1.0], (6, 1)), rows)
    assert np.allclose(stopped, 0.0, atol=1e-9)
    lifted = projection.project(x, rows, np.array([0.001]))
    assert np.allclose(lifted - x, [0.0, 0.0, 0.001], atol=1e-9)
    assert np.all(model.segment_lengths(lifted.reshape(1, -1))[0] <= ell)


def test_a_handbag_handle_on_a_hook_stays_on_it_for_a_second() -> None:
    # configs/band_handle_hook.yaml: a closed chain loop (8 links of 5 cm, 50 g) hanging in a J
    # hook's bend, let go at rest: a second (240 steps) must leave it on the hook — its linking
    # number with the hook's centre line (closed far above: shank and tip carried up to z = 50 m)
    # stays 1 after every step, and its energy stays above what any loop linked with the hook
    # has: a loop wholly below the centre line's lowest point z_b − R_b = 0.46 m could be pulled
    # down and away, unlinked, so one vertex is above it, and a vertex k links along the loop from
    # it is at most k ℓ₀ lower: the mean height is at least 0.46 m − N ℓ₀ / 4 = 0.36 m, and
    # E ≥ M g · 0.36 m = 0.1766 J. (Before contacts and lengths were projected together it sank
    # through the tube, 0.19245 J → −0.31 J.) Nothing does work on it and contacts are
    # inelastic: its energy may only fall, up to what a push out of a contact adds. Each step is
    # checked, and the end once settled is free.
    scene = load_scene("configs/band_handle_hook.yaml")
    world = BandWorld(scene, tolerance=scene.analyze.collision_tolerance)
    try:
        hook = scene.obstacles[0]
        assert hook.orientation == (0.0, 0.0, 0.0, 1.0)
        p = hook.params
        r, n = p["bend_radius"], int(p["segments"])
        bend = [(-r * math.cos(math.pi * i / n), 0.0, -r * math.sin(math.pi * i / n)) for i in range(n + 1)]
        shank, tip = (-r, 0.0, p["shank_length"]), (r, 0.0, p["tip_length"])
        line = [(-r, 0.0, 50.0), shank, *bend, tip, (r, 0.0, 50.0)]
        centre_line = np.asarray(line) + np.asarray(hook.position)
        x0 = world.start_configuration()
        assert linking_number(x0.reshape(-1, 3), centre_line) == pytest.approx(1.0, abs=1e-9)
        model = world.model
        band = scene.object
        assert isinstance(band, BandSpec) and band.rest_length == 0.05 and model.point_count == 8
        floor = band.mass * G * (hook.position[2] - r - 8 * 0.05 / 4)
        assert floor == pytest.approx(0.05 * G * 0.36)
        motion = BandMotion(model, x0, scene.simulate.time_step, scene.object.damping, world)
        start, highest = motion.mechanical(), -math.inf
        for _ in range(round(1.0 / scene.simulate.time_step)):
            motion.step()
            assert linking_number(motion.x, centre_line) == pytest.approx(1.0, abs=1e-6)
            energy = motion.mechanical()
            assert energy > floor
            highest = max(highest, energy)
            # (a substep moves no point further than its clearance plus r / 2 and projects once:
            # what it leaves is shallower than that, taken out by the next)
            assert world.deepest(motion.configuration)[0] < 0.5 * band.radius
        assert highest <= start + 1e-6
        assert motion.settle() == 0 and not world.in_collision(motion.configuration)
    finally:
        world.close()


# ---- contacts with real obstacles -------------------------------------------------------------
def test_a_band_resting_on_a_box_stays_on_it(tmp_path) -> None:
    r = 0.003
    band = {"points": ring(6, 0.05, r), "stiffness": 50.0, "rest_length": 0.05, "radius": r, "mass": 0.01}
    scene = band_scene(tmp_path, BOX, band, simulate={"duration": 1.0, "frames": 11})
    frames, stored, meta = read_frames(simulate_scene(scene, tmp_path / "run"))
    tolerance = stored.analyze.collision_tolerance
    assert tolerance == pytest.approx(0.02 * r)  # (the automatic tolerance of a band: 2 % of r)
    configs = frame_configurations(frames)
    z = configs[:, 2::3]
    assert np.all(z >= r - tolerance) and np.all(z <= r + 1e-9)  # never sinks beyond the tolerance
    # Frictionless, but pushed straight up and pulled by no spring (its segments are at ℓ₀): it
    # stays where it was put, within a micrometre.
    assert np.allclose(configs[:, 0::3], configs[0, 0::3], atol=1e-6)
    assert np.allclose(configs[:, 1::3], configs[0, 1::3], atol=1e-6)
    world = BandWorld(stored)
    try:
        assert not any(world.in_collision(c) for c in configs)
    finally:
        world.close()
    assert meta["band_substeps"] == math.ceil(DT * 2 * math.sqrt(50.0 / (0.01 / 6)) / SWING)


def test_a_closed_band_dropped_around_a_capped_post_stays_around_it(tmp_path) -> None:
    # Stretched around the post below its cap (8 links of ℓ₀ = 6 mm on a circle of 13.5 mm), it
    # slides down the frictionless post and comes to rest on the plate, still around the post.
    r = 0.003
    band = {
        "points": ring(8, 0.0135, 0.15),
        "stiffness": 20.0,
        "rest_length": 0.006,
        "radius": r,
        "mass": 0.01,
    }
    scene = band_scene(tmp_path, POST, band, simulate={"duration": 1.0, "frames": 11})
    frames, stored, _ = read_frames(simulate_scene(scene, tmp_path / "run"))
    configs = frame_configurations(frames)
    assert [round(winding(c), 9) for c in configs] == [1.0] * len(configs)
    assert np.all(configs[:, 2::3] < 0.2 - r)  # (below the cap throughout)
    tolerance = stored.analyze.collision_tolerance
    assert np.all(np.abs(configs[-1, 2::3] - r) <= tolerance)  # resting on the plate
    # Still stretched around the post: each link at least as long as a side of the square
    # inscribed in the circle of radius 1 cm + r about the axis (any 8-gon around it is longer).
    lengths = BandModel.of(stored.object, G).segment_lengths(configs[-1][None])[0]
    assert np.sum(lengths) > 8 * 0.006 and frames["energy_elastic"].iloc[-1] > 0


def test_a_band_on_a_lift_rises_with_it(tmp_path) -> None:
    # The lift's plate follows its keyframes (0 → 5 cm in 0.5 s, then held): the band rides on it.
    r = 0.003
    band = {"points": ring(6, 0.05, r), "stiffness": 50.0, "rest_length": 0.05, "radius": r, "mass": 0.01}
    (tmp_path / "lift.urdf").write_text(LIFT)
    lift = {"urdf": str(tmp_path / "lift.urdf"), "name": "lift", "motion": [{"time": 0.5, "joints": [0.05]}]}
    scene = make_scene({"band": band}, [lift], simulate={"duration": 1.0, "frames": 5})
    frames, stored, _ = read_frames(simulate_scene(scene, tmp_path / "run"))
    assert frames["obstacle_0_joint_0"].to_numpy() == pytest.approx([0.0, 0.025, 0.05, 0.05, 0.05], abs=1e-9)
    z = frame_configurations(frames)[:, 2::3]
    tolerance = stored.analyze.collision_tolerance
    assert np.all(np.abs(z[2:] - (0.05 + r)) <= tolerance)  # on the plate where it stopped


def test_a_start_inside_an_obstacle_is_refused(tmp_path) -> None:
    band = {"points": ring(6, 0.05, -0.03), "stiffness": 50.0, "rest_length": 0.05, "radius": 0.003}
    scene = band_scene(tmp_path, BOX, band)
    with pytest.raises(StartInCollisionError, match="object.band.points.*obstacle"):
        simulate_scene(scene, tmp_path / "run")


def test_an_overstretched_inextensible_start_is_refused(tmp_path) -> None:
    band = {"points": ring(6, 0.05, 0.1), "rest_length": 0.04, "radius": 0.003, "inextensible": True}
    scene = band_scene(tmp_path, BOX, band)
    with pytest.raises(
        ConfigError,
        match=r"object.band.points: segment \d is 0.05 m long, longer than its rest_length 0.04 m",
    ):
        simulate_scene(scene, tmp_path / "run")


def test_springs_too_stiff_for_any_substep_count_are_refused() -> None:
    # k = 10⁷ N/m on points of 1/30 g: ω = 2 √(k / m) ≈ 1.1 × 10⁶ rad/s needs ⌈18,257.4⌉ substeps
    # of 1/240 s (ω h ≤ 0.25), more than the 10,000 allowed.
    model = model_of(points=tuple(map(tuple, ring(3, 0.01, 0.0))), stiffness=1e7, mass=1e-4)
    with pytest.raises(SimulationError, match=r"object.band.stiffness = 1e\+07 N/m.*18258 substeps"):
        BandMotion(model, np.ravel(ring(3, 0.01, 0.0)), DT, damping=0.0)


def test_the_health_checks_refuse_a_band_that_left_physics(tmp_path) -> None:
    r = 0.003
    band = {"points": ring(6, 0.05, 0.05), "stiffness": 50.0, "rest_length": 0.05, "radius": r, "mass": 0.01}
    scene = band_scene(tmp_path, BOX, band).with_tolerance(0.02 * r)
    world = BandWorld(scene)
    try:
        x0 = world.start_configuration()
        motion = BandMotion(world.model, x0, DT, 1.0, world)
        health = BandHealth(motion, world, scene, moving=False)
        health.frame(1, DT)  # (at rest where it started: physics)
        motion.v[:] = [0.0, 0.0, 500.0]  # (faster than a fall from 5 cm, ×3, + 10 m/s explains)
        with pytest.raises(SimulationError, match="frame 2.*500 m/s.*diverged"):
            health.frame(2, 2 * DT)
        # Raised 1 m with no work done: m g h = 0.098 J more than at the start (> 5 % of 1 J + E0).
        motion.v[:] = 0.0
        motion.x[:, 2] += 1.0
        with pytest.raises(SimulationError, match="frame 3.*energy grew.*diverged"):
            health.frame(3, 3 * DT)
        motion.x[:, 2] -= 1.05 + 0.025  # (its axis 2.5 cm inside the box: more than 2 cm explains)
        with pytest.raises(SimulationError, match="frame 4.*inside obstacle 'obstacle'"):
            health.frame(4, 4 * DT)
    finally:
        world.close()


def test_a_zero_duration_records_the_start_as_given(tmp_path) -> None:
    r = 0.003
    band = {"points": ring(6, 0.05, r - 0.001), "stiffness": 50.0, "rest_length": 0.05, "radius": r}
    scene = band_scene(tmp_path, BOX, band, simulate={"duration": 0.0})
    frames, _, _ = read_frames(simulate_scene(scene, tmp_path / "run"))
    assert len(frames) == 1  # (1 mm inside the box, as given: the analysis frees it)
    assert np.array_equal(frame_configurations(frames)[0], np.ravel(band["points"]))


# ---- the stage end to end ---------------------------------------------------------------------
def test_softfix_simulate_writes_a_band_run_end_to_end(tmp_path) -> None:
    (tmp_path / "box.urdf").write_text(BOX)
    r = 0.003
    config = {
        "name": "band_drop",
        "object": {"band": {"points": ring(5, 0.04, 0.03), "stiffness": 30.0, "rest_length": 0.05,
                            "radius": r, "mass": 0.02}},
        "obstacles": [{"urdf": "box.urdf", "name": "table"}],
        "simulate": {"duration": 0.5, "frames": 6},
    }  # fmt: skip
    path = tmp_path / "band.yaml"
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["simulate", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "preview" / "frames.png").stat().st_size > 0  # (the band drawn as a tube)
    assert (out / "preview" / "drop.gif").stat().st_size > 0
    frames, stored, meta = read_frames(RunDir(out))
    assert stored.is_band and meta["pybullet_time_step"] == pytest.approx(DT)
    assert list(frames.columns[2:17]) == band_columns(5)
    assert "obstacle_0_x" in frames.columns
    configs = frame_configurations(frames)
    assert np.allclose(configs[0], np.ravel(config["object"]["band"]["points"]))
    # Energies of the recorded points: m g Σ z (here every segment is slack: no elastic part).
    assert np.allclose(
        frames["energy_gravitational"], 0.02 / 5 * G * configs[:, 2::3].sum(axis=1), rtol=1e-12
    )
    assert np.all(frames["energy_elastic"] == 0.0)
    # Dropped 3 cm (its axis 2.7 cm above the touching height): after 0.5 s it lies on the box.
    assert np.all(np.abs(configs[-1, 2::3] - r) <= stored.analyze.collision_tolerance)
    assert frames["time"].iloc[-1] == pytest.approx(0.5)


def test_the_cli_says_a_bad_band_start_in_one_line(tmp_path) -> None:
    (tmp_path / "box.urdf").write_text(BOX)
    config = {"name": "bad", "object": {"band": {"points": ring(6, 0.05, -0.03), "radius": 0.003}},
              "obstacles": [{"urdf": "box.urdf", "name": "table"}]}  # fmt: skip
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    result = CliRunner().invoke(app, ["simulate", str(path), "--out", str(tmp_path / "run"), "--no-preview"])
    assert result.exit_code != 0
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("softfix: error:") and "table" in lines[0]


# ---- replay -----------------------------------------------------------------------------------
def test_simulated_band_frames_replay_to_the_same_frames(tmp_path) -> None:
    r = 0.003
    band = {"points": ring(6, 0.05, 0.02), "stiffness": 50.0, "rest_length": 0.05, "radius": r, "mass": 0.01}
    scene = band_scene(tmp_path, BOX, band, simulate={"duration": 0.4, "frames": 5})
    frames, _, _ = read_frames(simulate_scene(scene, tmp_path / "sim"))
    frames.to_csv(tmp_path / "poses.csv", index=False)
    again, _, meta = read_frames(replay_poses(scene, tmp_path / "poses.csv", tmp_path / "replay"))
    assert list(again.columns) == list(frames.columns)
    assert np.allclose(again.to_numpy(float), frames.to_numpy(float), rtol=0, atol=1e-12)
    # Points only (no energies, times or obstacles): the energies are the model's of the points.
    points = frames[band_columns(6)]
    points.to_parquet(tmp_path / "points.parquet")
    bare, _, _ = read_frames(replay_poses(scene, tmp_path / "points.parquet", tmp_path / "bare"))
    assert np.allclose(bare["energy_total"], frames["energy_total"], rtol=1e-12)


def test_band_replay_refuses_bad_tables_naming_the_frame(tmp_path) -> None:
    r = 0.003
    band = {"points": ring(6, 0.05, 0.02), "stiffness": 50.0, "rest_length": 0.05, "radius": r}
    scene = band_scene(tmp_path, BOX, band)
    rows = [dict(zip(band_columns(6), np.ravel(ring(6, 0.05, z)))) for z in (0.02, r, -0.03)]
    pd.DataFrame(rows).to_csv(tmp_path / "deep.csv", index=False)
    with pytest.raises(StartInCollisionError, match=r"deep.csv: frame 2 \(row 3\).*obstacle"):
        replay_poses(scene, tmp_path / "deep.csv", tmp_path / "a")
    pd.DataFrame(rows[:1]).drop(columns=["z_5"]).to_csv(tmp_path / "short.csv", index=False)
    with pytest.raises(ConfigError, match="missing column.*z_5"):
        replay_poses(scene, tmp_path / "short.csv", tmp_path / "b")
    pd.DataFrame([{**rows[0], "x_6": 0.0}]).to_csv(tmp_path / "long.csv", index=False)
    with pytest.raises(ConfigError, match="column x_6: the band has 6 control points"):
        replay_poses(scene, tmp_path / "long.csv", tmp_path / "c")
    with pytest.raises(SoftfixError, match="--origin link"):
        replay_poses(scene, tmp_path / "long.csv", tmp_path / "d", origin="link")
