"""The potential energy E(ξ) of an object: gravitational Σ mᵢ g zᵢ plus elastic Σ ½ k_h α_h².

Collision (E = +∞) is the validity checker's business, not this module's: these functions
give the finite part for any configuration, batched over N configurations, in J.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .configuration import JOINTS
from .kinematics import Chain, link_com_positions


@dataclass(frozen=True)
class EnergyModel:
    """Masses and joint structure (`chain`), gravity g in m/s² along −z and stiffness k in N·m/rad."""

    chain: Chain
    gravity: float
    stiffness: np.ndarray

    @staticmethod
    def build(chain: Chain, gravity: float, stiffness: float | tuple[float, ...]) -> EnergyModel:
        """Broadcast a scalar stiffness to every joint; check a per-joint list has the right length."""
        k = np.asarray(stiffness, dtype=float)
        if k.ndim == 0:
            k = np.full(chain.dof_count, float(k))
        if k.shape != (chain.dof_count,):
            raise ValueError(f"{len(k)} stiffness values for {chain.dof_count} joints")
        return EnergyModel(chain=chain, gravity=float(gravity), stiffness=k)

    @property
    def is_rigid(self) -> bool:
        """True for one link: then E = m g z of the base, affine along every edge."""
        return self.chain.link_count == 1

    def total_one(self, config: np.ndarray) -> float:
        """E(ξ) of one configuration (J), without batching overhead for rigid objects."""
        if self.is_rigid:
            return self.gravity * self.chain.masses[0] * float(config[2])
        return float(self.total(config[None])[0])

    def gravitational(self, configs: np.ndarray) -> np.ndarray:
        """Σ mᵢ g zᵢ over link centres of mass, shape (N,), J."""
        z = link_com_positions(self.chain, configs)[..., 2]
        return self.gravity * (z @ self.chain.masses)

    def elastic(self, configs: np.ndarray) -> np.ndarray:
        """Σ ½ k_h α_h² over the joints, shape (N,), J."""
        alpha = np.atleast_2d(configs)[:, JOINTS]
        return 0.5 * (alpha * alpha) @ self.stiffness

    def total(self, configs: np.ndarray) -> np.ndarray:
        """Gravitational plus elastic energy, shape (N,), J."""
        return self.gravitational(configs) + self.elastic(configs)

    def parts(self, configs: np.ndarray) -> dict[str, np.ndarray]:
        """The three energies of the frames table, each shape (N,), J."""
        grav = self.gravitational(configs)
        elastic = self.elastic(configs)
        return {
            "energy_gravitational": grav,
            "energy_elastic": elastic,
            "energy_total": grav + elastic,
        }


def peak_along_path(
    model: EnergyModel, waypoints: np.ndarray, counts: list[int] | np.ndarray
) -> tuple[float, np.ndarray]:
    """V(p): the maximum energy (J) over a piecewise-geodesic path, and the configuration where
    it is reached (the critical configuration).

    Edge i is evaluated at counts[i] + 1 evenly spaced states, as the validity checker sees it.
    """
    from .configuration import interpolate_path

    states = interpolate_path(np.asarray(waypoints, dtype=float), counts)
    energies = model.total(states)
    k = int(np.argmax(energies))
    return float(energies[k]), states[k]
