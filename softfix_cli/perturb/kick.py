"""The kick of a perturbation trial: a random velocity of the object with a given kinetic energy.

The object's velocity is the generalised velocity q̇ = (v, ω, α̇): its base centre of mass's
linear velocity v (m/s, world frame), the base's angular velocity ω (rad/s, world frame) and
its joint rates α̇ (rad/s). Kinetic energy is quadratic in it, T = ½ q̇ᵀ M q̇, with M the
generalised mass matrix at the current configuration (Σ over links of mᵢ Jᵥᵢᵀ Jᵥᵢ + J_ωᵢᵀ Iᵢ J_ωᵢ,
the Jacobians read from PyBullet's link velocities).

**How the energy is split.** The direction of the kick is uniformly random in velocity space
measured by how fast the object's points move: a unit vector u of 6 + n normally distributed
numbers gives q̇ ∝ (u_v, u_ω / R, u_α / R), with R the object's reach (m), so the base's
speed and the speeds that its turning and its joints give its far points are all of the same
order; q̇ is then scaled so that T is exactly the kick's energy. How T divides among
translation, rotation and the joints follows from the masses: a ring of mass m and radius R
puts about as much into turning as into moving; a link with little inertia gets no more than
its share of speed (a split equal in energy would spin the thin links of a fish at hundreds of
rad/s).

**A band** (`physics.band`) is N point masses m = M / N at its free control points: its velocity
is ẋ (3N,) m/s, its mass matrix the closed form m I (every coordinate alike, no rotation), so the
kick's direction is uniformly random in R³ᴺ and T = ½ m |ẋ|² (`band_velocity`). A band of mass
0 has no kinetic energy to give: it cannot be kicked (`band_velocity` refuses it).
"""

from __future__ import annotations

import numpy as np

from ..physics.band import BandModel
from ..physics.bullet import pb
from ..physics.configuration import quat_to_matrix
from ..physics.world import World


def random_velocity(rng: np.random.Generator, mass_matrix: np.ndarray, energy: float,
                    reach: float) -> np.ndarray:  # fmt: skip
    """A generalised velocity of kinetic energy `energy` (J) under `mass_matrix`, in a random
    direction with rates scaled by the object's `reach` (m; see the module docstring)."""
    direction = rng.normal(size=len(mass_matrix))
    direction[3:] /= reach
    return scaled_to(direction, mass_matrix, energy)


def scaled_to(direction: np.ndarray, mass_matrix: np.ndarray, energy: float) -> np.ndarray:
    """The velocity along `direction` whose kinetic energy under `mass_matrix` is `energy` (J)."""
    velocity: np.ndarray = np.sqrt(energy / kinetic_energy(mass_matrix, direction)) * direction
    return velocity


def band_mass_matrix(model: BandModel) -> np.ndarray:
    """A band's mass matrix (3N square, kg): m I, m = M / N the mass of each free point."""
    matrix: np.ndarray = model.point_mass * np.eye(model.dimension)
    return matrix


def band_velocity(rng: np.random.Generator, model: BandModel, energy: float) -> np.ndarray:
    """A velocity ẋ (3N,) m/s of the band's free points with kinetic energy ½ m |ẋ|² = `energy`
    (J), its direction uniformly random in R³ᴺ; ValueError for a band of mass 0."""
    if model.point_mass <= 0.0:
        raise ValueError("a band of mass 0 kg has no kinetic energy to kick")
    return scaled_to(rng.normal(size=model.dimension), band_mass_matrix(model), energy)


def kinetic_energy(mass_matrix: np.ndarray, velocity: np.ndarray) -> float:
    """½ q̇ᵀ M q̇ in J."""
    return 0.5 * float(velocity @ mass_matrix @ velocity)


def set_velocity(world: World, velocity: np.ndarray) -> None:
    """Give the object the generalised velocity q̇ = (v, ω, α̇) where it is now."""
    client, body = world.client, world.body
    pb.resetBaseVelocity(body, list(velocity[:3]), list(velocity[3:6]), physicsClientId=client)
    for k, joint in enumerate(world.dof_joints):
        angle = pb.getJointState(body, joint, physicsClientId=client)[0]
        pb.resetJointState(body, joint, angle, float(velocity[6 + k]), physicsClientId=client)


def link_velocities(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Every link's centre-of-mass linear velocity (m/s) and angular velocity (rad/s), base first,
    in the world frame: two arrays (links, 3)."""
    client, body = world.client, world.body
    linear, angular = pb.getBaseVelocity(body, physicsClientId=client)
    v, w = [linear], [angular]
    links = list(range(pb.getNumJoints(body, physicsClientId=client)))
    if links:
        for state in pb.getLinkStates(body, links, computeLinkVelocity=1, computeForwardKinematics=1,
                                      physicsClientId=client):  # fmt: skip
            v.append(state[6])
            w.append(state[7])
    return np.asarray(v, dtype=float), np.asarray(w, dtype=float)


def _inertias(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Masses (kg) and world-frame inertia tensors (kg·m², (links, 3, 3)) of every link now."""
    client, body = world.client, world.body
    links = list(range(-1, pb.getNumJoints(body, physicsClientId=client)))
    orientations = [pb.getBasePositionAndOrientation(body, physicsClientId=client)[1]]
    if len(links) > 1:
        states = pb.getLinkStates(body, links[1:], computeForwardKinematics=1, physicsClientId=client)
        orientations += [s[1] for s in states]
    masses, tensors = [], []
    for link, quaternion in zip(links, orientations):
        info = pb.getDynamicsInfo(body, link, physicsClientId=client)
        rotation = quat_to_matrix(np.asarray(quaternion, dtype=float))
        masses.append(info[0])
        tensors.append(rotation @ np.diag(info[2]) @ rotation.T)
    return np.asarray(masses, dtype=float), np.asarray(tensors, dtype=float)


def kinetic_energy_now(world: World) -> float:
    """The object's kinetic energy (J) in the world now: Σ ½ mᵢ |vᵢ|² + ½ ωᵢᵀ Iᵢ ωᵢ over links."""
    masses, tensors = _inertias(world)
    v, w = link_velocities(world)
    return 0.5 * float(masses @ np.sum(v * v, axis=1) + np.einsum("li,lij,lj->", w, tensors, w))


def mass_matrix(world: World) -> np.ndarray:
    """The generalised mass matrix M (6 + n square; kg, kg·m, kg·m²) at the object's current
    configuration, from the link velocities of unit generalised velocities (the object is left
    at rest)."""
    masses, tensors = _inertias(world)
    n = 6 + len(world.dof_joints)
    linear, angular = [], []
    for i in range(n):
        unit = np.zeros(n)
        unit[i] = 1.0
        set_velocity(world, unit)
        v, w = link_velocities(world)
        linear.append(v)
        angular.append(w)
    set_velocity(world, np.zeros(n))
    jv = np.stack(linear, axis=-1)  # (links, 3, n)
    jw = np.stack(angular, axis=-1)
    translation = np.einsum("l,lai,laj->ij", masses, jv, jv)
    matrix: np.ndarray = translation + np.einsum("lai,lab,lbj->ij", jw, tensors, jw)
    symmetric: np.ndarray = 0.5 * (matrix + matrix.T)
    return symmetric
