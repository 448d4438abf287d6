"""Configuration interpolation agrees with OMPL's SE(3) × Rⁿ geodesic and distance."""

from __future__ import annotations

import numpy as np
from ompl import base as ob

from softfix_cli.physics.configuration import distance, interpolate, interpolate_path, quat_from_axis_angle


def random_config(rng: np.random.Generator, joints: int) -> np.ndarray:
    q = rng.normal(size=4)
    return np.concatenate([rng.uniform(-1, 1, 3), q / np.linalg.norm(q), rng.uniform(-0.5, 0.5, joints)])


def ompl_space(joints: int):
    space = ob.CompoundStateSpace()
    se3 = ob.SE3StateSpace()
    b = ob.RealVectorBounds(3)
    b.setLow(-2)
    b.setHigh(2)
    se3.setBounds(b)
    space.addSubspace(se3, 1.0)
    rv = ob.RealVectorStateSpace(joints)
    jb = ob.RealVectorBounds(joints)
    jb.setLow(-1)
    jb.setHigh(1)
    rv.setBounds(jb)
    space.addSubspace(rv, 1.0)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()
    return space, si


def to_state(si, config):
    s = si.allocState()
    s[0].setXYZ(*config[:3])
    r = s[0].rotation()
    r.x, r.y, r.z, r.w = config[3:7]
    for i, v in enumerate(config[7:]):
        s[1][i] = v
    return s


def from_state(s, joints):
    r = s[0].rotation()
    return np.array(
        [s[0].getX(), s[0].getY(), s[0].getZ(), r.x, r.y, r.z, r.w, *[s[1][i] for i in range(joints)]]
    )


def test_interpolation_and_distance_match_ompl() -> None:
    rng = np.random.default_rng(3)
    space, si = ompl_space(2)
    out = si.allocState()
    for _ in range(20):
        a, b = random_config(rng, 2), random_config(rng, 2)
        sa, sb = to_state(si, a), to_state(si, b)
        assert abs(distance(a, b) - si.distance(sa, sb)) < 1e-9
        ts = np.array([0.0, 0.25, 0.5, 0.9, 1.0])
        mine = interpolate(a, b, ts)
        for t, row in zip(ts, mine):
            space.interpolate(sa, sb, float(t), out)
            theirs = from_state(out, 2)
            # Quaternions q and −q are the same rotation.
            sign = 1.0 if np.dot(theirs[3:7], row[3:7]) >= 0 else -1.0
            theirs[3:7] *= sign
            assert np.allclose(row, theirs, atol=1e-9)


def test_slerp_halfway_is_half_the_rotation() -> None:
    axis = np.array([0.0, 0.0, 1.0])
    a = np.concatenate([[0, 0, 0], quat_from_axis_angle(axis, 0.0)])
    b = np.concatenate([[2, 0, 0], quat_from_axis_angle(axis, 1.2)])
    mid = interpolate(a, b, np.array([0.5]))[0]
    assert np.allclose(mid[:3], [1, 0, 0])
    assert np.allclose(mid[3:7], quat_from_axis_angle(axis, 0.6))


def test_interpolate_path_holds_each_waypoint_once() -> None:
    w = np.array([[0, 0, 0, 0, 0, 0, 1.0], [1, 0, 0, 0, 0, 0, 1.0], [1, 1, 0, 0, 0, 0, 1.0]])
    states = interpolate_path(w, [4, 2])
    assert len(states) == 1 + 4 + 2
    assert np.allclose(states[0], w[0]) and np.allclose(states[4], w[1]) and np.allclose(states[-1], w[2])
