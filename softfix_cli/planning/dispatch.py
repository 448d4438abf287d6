"""Which state space and informed sampler serve an escape problem, by the kind of its object.

The problem modules know nothing of OMPL or of sampling (`kinds`); this is where a problem meets
its space — `space.EscapeSpace` (SE(3) × Rⁿ) for an `EscapeProblem`, `band_space.BandSpace` (R³ᴺ)
for a `BandProblem` — and its informed sampler (`sampler.InformedSampler`,
`band_sampler.BandSampler`).
"""

from __future__ import annotations

import numpy as np

from .band_problem import BandProblem
from .band_sampler import BandSampler
from .band_space import BandSpace
from .kinds import Problem, Sampler, Space
from .problem import EscapeProblem
from .sampler import InformedSampler
from .space import EscapeSpace


def space_of(problem: Problem) -> Space:
    """The OMPL state space of `problem` (with the seam's operations on arrays)."""
    if isinstance(problem, BandProblem):
        return BandSpace(problem)
    if isinstance(problem, EscapeProblem):
        return EscapeSpace(problem)
    raise TypeError(f"no state space for a {type(problem).__name__}")


def sampler_of(problem: Problem, rng: np.random.Generator) -> Sampler:
    """The informed sampler of `problem`, drawing from `rng`."""
    if isinstance(problem, BandProblem):
        return BandSampler(problem, rng)
    if isinstance(problem, EscapeProblem):
        return InformedSampler(problem, rng)
    raise TypeError(f"no informed sampler for a {type(problem).__name__}")
