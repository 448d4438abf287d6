"""The seam between softfix's planning and the kind of object it plans for.

One BIT*, one incremental baseline, one certification, one objective and one run driver serve
every kind of object; what differs from kind to kind — how a configuration is interpolated, how
finely an edge is checked, how configurations embed for nearest neighbours, where the goal region
is, how states are sampled, how a state in collision is pushed out — is asked of the problem and
its state space, through the protocols here:

- **rigid and articulated objects** (SE(3) × Rⁿ): `problem.EscapeProblem` and
  `space.EscapeSpace` (the configuration functions of `physics.configuration`, the
  `neighbours.embed` embedding, the reach box's goal), sampled by `sampler.InformedSampler`;
- **bands** (R³ᴺ, N control points): `band_problem.BandProblem` and `band_space.BandSpace`,
  sampled by `band_sampler.BandSampler`.

`dispatch` makes a problem's space and sampler.

Generic code types its problem and space with `Problem` and `Space`; a kind's own code (the SE(3)
sampler, the reach box's probe) keeps its concrete types.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Energy(Protocol):
    """An object's potential energy E (J) over configurations: `physics.energy.EnergyModel`, or a
    band's `physics.band.BandModel`."""

    @property
    def weight(self) -> float: ...

    @property
    def is_rigid(self) -> bool: ...

    def total(self, configs: np.ndarray) -> np.ndarray: ...

    def total_one(self, config: np.ndarray) -> float: ...


class PlanningWorld(Protocol):
    """The collision queries planning asks of a loaded scene: `physics.world.World`, or a band's
    `physics.band_world.BandWorld`. `queries` counts the queries answered (a run's work)."""

    tolerance: float
    queries: int

    @property
    def energy(self) -> Energy: ...

    def in_collision(self, config: np.ndarray, tolerance: float | None = None) -> bool: ...

    def clearance(self, config: np.ndarray, cap: float) -> float: ...

    def object_radius(self) -> float: ...


class Sampler(Protocol):
    """Draws states of a problem's informed set {E < E(x_s) + bound} (seeded); `draws` counts the
    candidates drawn. `sample`: spread over the whole set; `near`: near the high-energy states of
    the best path (K, d); `toward`: `step` from the nearest of `reached` towards uniform targets."""

    draws: int

    def sample(self, n: int, bound: float) -> np.ndarray: ...

    def near(self, states: np.ndarray, n: int, bound: float, reach: float) -> np.ndarray: ...

    def toward(self, reached: np.ndarray, n: int, bound: float, step: float) -> np.ndarray: ...


class Space(Protocol):
    """A problem's OMPL state space and the configuration-kind operations on arrays.

    `dimension` is the manifold's dimension (BIT*'s neighbourhood size); `interpolate(a, b, t)`
    the states at fractions t (N,) along the edge a → b, ends exact; `segment_count(a, b)` the
    number of checking segments of that edge (≥ 1) and `segment_counts(waypoints)` each edge's of a
    path; `check_count(a, b)` the segments softfix's BIT* checks on that edge (`segment_count` or
    finer); `embed` a Euclidean embedding for nearest neighbours; `distance` the space's metric
    (batched); `step_bounds(a, b, n, steps)` upper bounds (m) on how far any point of the object
    moves between two states of the edge a → b that are `steps` apart in states k / n, and
    `speed(a, b)` such a bound per unit of t; `perturb(config, step, rng)` a random state about
    `step` from `config` (peak descent's detours); `goal(si)` the goal region on a
    SpaceInformation of this space; `check_with(checker)` sets `si` up with the run's validity
    checker, `information(checker)` makes another SpaceInformation with its own."""

    space: Any
    si: Any
    resolution: float
    dimension: int

    def check_with(self, checker: Any) -> None: ...  # (a `validity.ValidityChecker`)

    def information(self, checker: Any) -> Any: ...

    def read(self, state: Any) -> np.ndarray: ...

    def write(self, state: Any, config: np.ndarray) -> None: ...

    def state(self, config: np.ndarray) -> Any: ...

    def interpolate(self, a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray: ...

    def interpolate_path(self, waypoints: np.ndarray, counts: list[int] | np.ndarray) -> np.ndarray: ...

    def segment_count(self, a: np.ndarray, b: np.ndarray) -> int: ...

    def segment_counts(self, waypoints: np.ndarray) -> np.ndarray: ...

    def check_count(self, a: np.ndarray, b: np.ndarray) -> int: ...

    def embed(self, configs: np.ndarray) -> np.ndarray: ...

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray: ...

    def step_bounds(self, a: np.ndarray, b: np.ndarray, n: int, steps: np.ndarray) -> np.ndarray: ...

    def speed(self, a: np.ndarray, b: np.ndarray) -> float: ...

    def perturb(self, config: np.ndarray, step: float, rng: np.random.Generator) -> np.ndarray: ...

    def goal(self, si: Any) -> Any: ...


class Problem(Protocol):
    """The escape problem of one frame, whatever the object's kind (see the module docstring).

    `start` (resolved), `start_shift` (m it was moved to clear penetrations), `start_energy`
    (J), `obstacles` (the frame's obstacle configurations, put in place by `place`), `lower` /
    `upper` the search bounds (m), `resolution` the edge-checking resolution (a fraction of the
    space's extent), `energy_epsilon` (J) the bound treated as zero. `goal_distance(config)` is
    0 in the goal region and positive (m) outside it, `goal_distances` the same batched;
    `collides(config, tolerance)` whether a configuration is invalid (penetrates an obstacle
    deeper than the tolerance, or is not a shape the object can take); `push_out(config,
    max_move)` a configuration moved out of the obstacles by at most about `max_move` m and the
    contacts still too deep (empty: freed); `probe_paths(lift)` the trivial escape paths after
    lifting by `lift` m; `room_above()` how far (m) the object can be lifted inside the bounds.
    Its state space and informed sampler are `dispatch.space_of` and `dispatch.sampler_of`."""

    start: np.ndarray
    start_shift: float
    start_energy: float
    obstacles: list[np.ndarray] | None
    lower: np.ndarray
    upper: np.ndarray
    resolution: float
    energy_epsilon: float

    @property
    def world(self) -> PlanningWorld: ...

    def place(self) -> None: ...

    def goal_distance(self, config: np.ndarray) -> float: ...

    def goal_distances(self, configs: np.ndarray) -> np.ndarray: ...

    def in_goal(self, config: np.ndarray) -> bool: ...

    def collides(self, config: np.ndarray, tolerance: float | None = None) -> bool: ...

    def push_out(self, config: np.ndarray, max_move: float) -> tuple[np.ndarray, list[Any]]: ...

    def probe_paths(self, lift: float = 0.0) -> list[np.ndarray]: ...

    def room_above(self) -> float: ...
