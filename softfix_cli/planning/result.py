"""What one planner run returns: the escape-energy upper bound and how it was found."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunResult:
    """The outcome of one (frame, planner, seed) run.

    `escape_energy` is the best upper bound in J (+inf when no escape path was found within the
    budget); `path` holds the waypoints (K, 7 + nj) of the escape path achieving it and
    `critical` its maximum-energy configuration; `trace` is the convergence trace as
    (elapsed s, best bound J) pairs; times are in s. `probe_energy` is the trivial escapes'
    bound and `planner_energy` the best bound of the planner's own paths, both before peak
    descent (J, +inf if none); `warm_start_energy` the bound of the previous frame's path carried
    over (J, +inf if none was offered or it is no escape here). `certified`: every edge of `path`
    passed `refine.certify` (collision-free at the certificate resolution); `uncertified` counts
    the escape paths proposed that failed it and were not kept. `stall`: the stall (s) the run
    ended its search on (0: none; shortened after a steady warm start).
    """

    planner: str
    seed: int
    start_energy: float
    escape_energy: float = math.inf
    path: np.ndarray | None = None
    critical: np.ndarray | None = None
    trace: list[tuple[float, float]] = field(default_factory=list)
    time_to_first_solution: float = math.nan
    time_used: float = 0.0
    iterations: int = 0
    validity_checks: int = 0
    improvements: int = 0
    probe_energy: float = math.inf
    planner_energy: float = math.inf
    warm_start_energy: float = math.inf
    certified: bool = False
    uncertified: int = 0
    stall: float = 0.0

    @property
    def found(self) -> bool:
        return math.isfinite(self.escape_energy)

    def improve(self, elapsed: float, bound: float) -> bool:
        """Record a bound (J) reached after `elapsed` s if it beats the best so far."""
        bound = max(bound, 0.0)
        if bound >= self.escape_energy:
            return False
        if not self.found:
            self.time_to_first_solution = elapsed
        self.escape_energy = bound
        self.trace.append((elapsed, bound))
        self.improvements += 1
        return True

    def accept_path(self, elapsed: float, bound: float, path: np.ndarray, critical: np.ndarray,
                    certified: bool = False) -> bool:  # fmt: skip
        """Keep an escape path whose re-evaluated bound (J) is the best so far (up to rounding);
        True if it was kept. `certified`: the path passed `refine.certify`."""
        self.improve(elapsed, bound)
        if bound > self.escape_energy + 1e-9 * max(1.0, abs(self.start_energy)):
            return False
        self.escape_energy = max(min(self.escape_energy, bound), 0.0)
        self.path = path
        self.critical = critical
        self.certified = certified
        return True
