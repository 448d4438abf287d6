"""The potential energy E(ξ) of an object: gravitational Σ mᵢ g zᵢ plus elastic Σ ½ k_h α_h².

Collision (E = +∞) is the validity checker's business, not this module's: these functions
give the finite part for any configuration, batched over N configurations, in J.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .configuration import JOINTS, POSITION, quat_multiply, quat_rotate
from .kinematics import (
    Chain,
    PlanarChain,
    link_com_frames,
    link_com_positions,
    planar_form,
    planar_weighted_offset,
)

#: One vector v of a planar chain's joint as plain floats: (v, a × v, a·v) for the joint axis a.
PlanarVectorTerm = tuple[tuple[float, ...], tuple[float, ...], float]
#: One joint of a planar chain: (k, tail mass, its origin's terms, its child centre's terms).
PlanarTerm = tuple[float, float, PlanarVectorTerm, PlanarVectorTerm]


@dataclass(frozen=True)
class EnergyModel:
    """Masses and joint structure (`chain`), gravity g in m/s² along −z and stiffness k in N·m/rad."""

    chain: Chain
    gravity: float
    stiffness: np.ndarray
    planar: PlanarChain | None = None
    planar_terms: tuple[PlanarTerm, ...] = field(default=(), compare=False, repr=False)

    @staticmethod
    def build(chain: Chain, gravity: float, stiffness: float | tuple[float, ...]) -> EnergyModel:
        """Broadcast a scalar stiffness to every joint; check a per-joint list has the right length."""
        k = np.asarray(stiffness, dtype=float)
        if k.ndim == 0:
            k = np.full(chain.dof_count, float(k))
        if k.shape != (chain.dof_count,):
            raise ValueError(f"{len(k)} stiffness values for {chain.dof_count} joints")
        planar = planar_form(chain)
        terms = _planar_terms(planar, k) if planar is not None else ()
        return EnergyModel(
            chain=chain, gravity=float(gravity), stiffness=k, planar=planar, planar_terms=terms
        )

    @property
    def weight(self) -> float:
        """The object's weight M g in N."""
        return float(self.chain.total_mass) * self.gravity

    @property
    def is_rigid(self) -> bool:
        """True for one link: then E = m g z of the base, affine along every edge."""
        return self.chain.link_count == 1

    def total_one(self, config: np.ndarray) -> float:
        """E(ξ) of one configuration (J), without batching overhead for rigid objects."""
        if self.is_rigid:
            return self.gravity * float(self.chain.masses[0]) * float(config[2])
        if self.planar is not None:
            return _planar_total_one(self, config)
        return float(self.total(config[None])[0])

    def gravitational(self, configs: np.ndarray) -> np.ndarray:
        """Σ mᵢ g zᵢ over link centres of mass, shape (N,), J."""
        configs = np.atleast_2d(configs)
        if self.planar is not None:
            # Σ mᵢ zᵢ = M z_base + (third row of the base rotation) · Σ mᵢ (cᵢ − c₀)
            x, y, z, w = (configs[:, 3 + i] for i in range(4))
            row = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)
            offset = planar_weighted_offset(self.planar, configs[:, JOINTS])
            heights = self.chain.total_mass * configs[:, 2] + np.sum(row * offset, axis=1)
            planar_energy: np.ndarray = self.gravity * heights
            return planar_energy
        z = link_com_positions(self.chain, configs)[..., 2]
        energy: np.ndarray = self.gravity * (z @ self.chain.masses)
        return energy

    def elastic(self, configs: np.ndarray) -> np.ndarray:
        """Σ ½ k_h α_h² over the joints, shape (N,), J."""
        alpha = np.atleast_2d(configs)[:, JOINTS]
        energy: np.ndarray = 0.5 * (alpha * alpha) @ self.stiffness
        return energy

    def total(self, configs: np.ndarray) -> np.ndarray:
        """Gravitational plus elastic energy, shape (N,), J."""
        energy: np.ndarray = self.gravitational(configs) + self.elastic(configs)
        return energy

    def gradient(self, configs: np.ndarray) -> np.ndarray:
        """∇E in tangent coordinates, shape (N, 6 + nj): ∂E/∂(dx, dy, dz) in J/m, ∂E/∂ω in J/rad for
        a rotation vector ω (rad) turning the object about its base's centre of mass in the world
        frame (q ← q(ω) ⊗ q, the base position kept), and ∂E/∂α_j in J/rad.

        Exact (analytic): a small translation d lifts every centre by d_z, so ∇_pos E = M g ẑ;
        a small turn ω moves centre i by ω × rᵢ (rᵢ = cᵢ − p_base), so ∇_ω E = g Σ mᵢ rᵢ × ẑ; a
        small turn of joint j moves every centre beyond it by dα_j a_j × (cᵢ − o_j) about the
        joint's world axis a_j through its world origin o_j, so ∂E/∂α_j = g a_j · ((Σ mᵢ (cᵢ − o_j))
        × ẑ) + k_j α_j (sums over the links beyond the joint)."""
        configs = np.atleast_2d(configs)
        chain = self.chain
        g = self.gravity
        out = np.zeros((len(configs), 6 + chain.dof_count))
        out[:, 2] = g * chain.total_mass
        if chain.link_count == 1:
            return out
        positions, orientations = link_com_frames(chain, configs)
        base = configs[:, POSITION]
        masses = chain.masses.astype(float)
        weighted = masses[None, :, None] * positions  # mᵢ cᵢ (N, L, 3), kg·m
        moment = np.sum(weighted, axis=1) - chain.total_mass * base  # Σ mᵢ rᵢ
        out[:, 3], out[:, 4] = g * moment[:, 1], -g * moment[:, 0]  # r × ẑ = (r_y, −r_x, 0)
        # Mass and mass-weighted centre of each link's subtree (children come after parents).
        tail_moment, tail_mass = weighted.copy(), masses.copy()
        for j in reversed(range(chain.link_count - 1)):
            tail_moment[:, chain.parent[j]] += tail_moment[:, j + 1]
            tail_mass[chain.parent[j]] += tail_mass[j + 1]
        alpha = configs[:, JOINTS]
        for j in np.flatnonzero(chain.dof >= 0).tolist():
            parent = orientations[:, chain.parent[j]]
            origin = positions[:, chain.parent[j]] + quat_rotate(parent, chain.origin_position[j])
            frame = quat_multiply(parent, np.broadcast_to(chain.origin_orientation[j], parent.shape))
            axis = quat_rotate(frame, np.broadcast_to(chain.axis[j], origin.shape))
            lever = tail_moment[:, j + 1] - tail_mass[j + 1] * origin  # Σ mᵢ (cᵢ − o_j)
            dof = int(chain.dof[j])
            torque = axis[:, 0] * lever[:, 1] - axis[:, 1] * lever[:, 0]  # a · (lever × ẑ)
            out[:, 6 + dof] = g * torque + self.stiffness[dof] * alpha[:, dof]
        return out

    def parts(self, configs: np.ndarray) -> dict[str, np.ndarray]:
        """The three energies of the frames table, each shape (N,), J."""
        grav = self.gravitational(configs)
        elastic = self.elastic(configs)
        return {
            "energy_gravitational": grav,
            "energy_elastic": elastic,
            "energy_total": grav + elastic,
        }


def _planar_terms(p: PlanarChain, stiffness: np.ndarray) -> tuple[PlanarTerm, ...]:
    """Per-joint constants of a planar chain as plain floats, for `_planar_total_one`.

    For a vector v turned by θ about the axis a and projected on a unit row r:
    r·R(θ)v = (r·v − (r·a)(a·v)) cos θ + r·(a × v) sin θ + (r·a)(a·v). Each joint contributes this
    for its origin (angle before it) and its child's centre (angle after it), weighted by the mass
    beyond it; this returns, per joint, (k, tail mass, v, a × v, a·v) for both vectors.
    """

    def vector_terms(rodrigues: np.ndarray, j: int) -> PlanarVectorTerm:
        v, cross = rodrigues[0, j], rodrigues[1, j]  # (`kinematics.rodrigues_terms`)
        return tuple(map(float, v)), tuple(map(float, cross)), float(v @ p.axis)

    terms = []
    for j in range(len(p.tail_mass)):
        origin, com = vector_terms(p.origin_terms, j), vector_terms(p.com_terms, j)
        terms.append((float(stiffness[j]), float(p.tail_mass[j]), origin, com))
    return tuple(terms)


def _planar_total_one(model: EnergyModel, config: np.ndarray) -> float:
    """E(ξ) of one configuration of a planar chain in plain floats (no array overhead), J."""
    if model.planar is None:
        raise ValueError("_planar_total_one needs a planar chain")
    ax, ay, az = (float(v) for v in model.planar.axis)
    values: list[float] = config.tolist()
    x, y, z, w = values[3:7]
    r0, r1, r2 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    ra = r0 * ax + r1 * ay + r2 * az
    height = model.chain.total_mass * values[2]
    elastic = 0.0
    theta = 0.0
    for (k, tail, (o, ao, oa), (c, ac, ca)), alpha in zip(model.planar_terms, values[7:]):
        elastic += 0.5 * k * alpha * alpha
        co, so = math.cos(theta), math.sin(theta)
        theta += alpha
        cc, sc = math.cos(theta), math.sin(theta)
        step = (r0 * o[0] + r1 * o[1] + r2 * o[2] - ra * oa) * co + (
            r0 * ao[0] + r1 * ao[1] + r2 * ao[2]
        ) * so
        step += (r0 * c[0] + r1 * c[1] + r2 * c[2] - ra * ca) * cc + (
            r0 * ac[0] + r1 * ac[1] + r2 * ac[2]
        ) * sc
        height += tail * (step + ra * (oa + ca))
    return model.gravity * height + elastic
