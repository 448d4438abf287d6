"""OMPL's SE(3) × Rⁿ state space for an escape problem, and state ⇄ array conversion.

A rigid object plans in SE(3); an articulated one in the compound SE(3) × Rⁿ with the joint
bounds. `EscapeSpace.read` / `write` convert between OMPL states and configuration arrays
(see `softfix_cli.physics.configuration`); `read_height` reads just the base height, the cheapest
thing a callback can ask for.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from ompl import base as ob

from ..physics.configuration import segment_counts
from .problem import EscapeProblem


class EscapeSpace:
    """The state space, its SpaceInformation, and fast accessors for states."""

    def __init__(self, problem: EscapeProblem) -> None:
        self.dof = problem.world.chain.dof_count
        se3 = ob.SE3StateSpace()
        bounds = ob.RealVectorBounds(3)
        for i in range(3):
            bounds.setLow(i, float(problem.lower[i]))
            bounds.setHigh(i, float(problem.upper[i]))
        se3.setBounds(bounds)
        if self.dof:
            joints = ob.RealVectorStateSpace(self.dof)
            jb = ob.RealVectorBounds(self.dof)
            for i in range(self.dof):
                jb.setLow(i, float(problem.joint_lower[i]))
                jb.setHigh(i, float(problem.joint_upper[i]))
            joints.setBounds(jb)
            self.space = ob.CompoundStateSpace()
            self.space.addSubspace(se3, 1.0)
            self.space.addSubspace(joints, 1.0)
        else:
            self.space = se3
        # (OMPL's states are untyped: the SE(3) part of a state)
        self._se3: Callable[[Any], Any] = (lambda s: s[0]) if self.dof else (lambda s: s)
        self.resolution = problem.resolution
        # The longest valid segment (m, rad, rad) of the position, rotation and joint parts: OMPL
        # checks each part of a compound space at the resolution × that part's own extent.
        f = problem.resolution
        joints = float(np.linalg.norm(problem.joint_upper - problem.joint_lower)) if self.dof else 1.0
        self.steps = (f * float(np.linalg.norm(problem.upper - problem.lower)), f * math.pi / 2, f * joints)
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityCheckingResolution(problem.resolution)

    def information(self, checker: Callable[[ob.State], bool]) -> ob.SpaceInformation:
        """Another SpaceInformation on this space with its own validity checker, set up."""
        si = ob.SpaceInformation(self.space)
        si.setStateValidityCheckingResolution(self.resolution)
        si.setStateValidityChecker(checker)
        si.setup()
        return si

    def read(self, state: ob.State) -> np.ndarray:
        """The configuration array of an OMPL state."""
        base = self._se3(state)
        r = base.rotation()
        values = [base.getX(), base.getY(), base.getZ(), r.x, r.y, r.z, r.w]
        if self.dof:
            joints = state[1]
            values += [joints[i] for i in range(self.dof)]
        return np.array(values)

    def read_position(self, state: ob.State) -> tuple[float, float, float]:
        """The base position (m) of an OMPL state."""
        base = self._se3(state)
        return (base.getX(), base.getY(), base.getZ())

    def read_height(self, state: ob.State) -> float:
        """The base's z coordinate (m) of an OMPL state."""
        z: float = self._se3(state).getZ()
        return z

    def write(self, state: ob.State, config: np.ndarray) -> None:
        """Set an OMPL state to a configuration array."""
        base = self._se3(state)
        base.setXYZ(float(config[0]), float(config[1]), float(config[2]))
        r = base.rotation()
        r.x, r.y, r.z, r.w = (float(v) for v in config[3:7])
        if self.dof:
            joints = state[1]
            for i in range(self.dof):
                joints[i] = float(config[7 + i])

    def state(self, config: np.ndarray) -> ob.State:
        """A new OMPL state holding `config` (freed by the garbage collector)."""
        s = self.si.allocState()
        self.write(s, config)
        return s

    def segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """OMPL's number of checked segments (≥ 1) on the edge between configurations a and b,
        computed as OMPL does (`configuration.segment_counts`; tested against
        `validSegmentCount`) without making OMPL states."""
        return int(segment_counts(a, b, *self.steps))

    def segment_counts(self, waypoints: np.ndarray) -> np.ndarray:
        """OMPL's number of checked segments on each edge of a path of configurations."""
        return segment_counts(waypoints[:-1], waypoints[1:], *self.steps)

    def ompl_segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """OMPL's own count for the edge a → b (what `segment_count` reproduces)."""
        return max(1, int(self.space.validSegmentCount(self.state(a), self.state(b))))
