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
    (elapsed s, best bound J) pairs, `trace_states` the states checked at each of its points;
    times are in s. `probe_energy` is the trivial escapes'
    bound and `planner_energy` the best bound of the planner's own paths, both before peak
    descent (J, +inf if none); `warm_start_energy` the bound of the previous frame's path carried
    over (J, +inf if none was offered or it is no escape here). `certified`: every edge of `path`
    passed `refine.certify` (collision-free at the certificate resolution; the reported path
    swept too, `run.PathFound.settle`); `uncertified` counts
    the escape paths proposed that failed it and were not kept, `unfinished` those whose
    certification the run's limit and allowance cut short (not kept either). `stall`: the stall
    (s) the run ended its search on (0: none; shortened after a steady warm start).
    `time_used`: wall-clock s the whole run took (probe, warm starts, planner, certification,
    polish); `overrun`: how many of those were past the time limit (s); `states_used`: the states
    it checked (`PlanningContext.work`, what a work budget counts) before `swept_states`, those
    the sweep of its reported path checked after the budget (`run.PathFound.settle`); `stopped_by`: 'time' or
    'states' when that limit ended the run, '' when it ended before either.
    """

    planner: str
    seed: int
    start_energy: float
    escape_energy: float = math.inf
    path: np.ndarray | None = None
    critical: np.ndarray | None = None
    trace: list[tuple[float, float]] = field(default_factory=list)
    trace_states: list[int] = field(default_factory=list)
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
    unfinished: int = 0
    stall: float = 0.0
    overrun: float = 0.0
    states_used: int = 0
    swept_states: int = 0
    stopped_by: str = ""

    @property
    def found(self) -> bool:
        return math.isfinite(self.escape_energy)

    def improve(self, elapsed: float, bound: float, states: int = 0) -> bool:
        """Record a bound (J) reached after `elapsed` s and `states` states checked if it beats the
        best so far."""
        bound = max(bound, 0.0)
        if bound >= self.escape_energy:
            return False
        if not self.found:
            self.time_to_first_solution = elapsed
        self.escape_energy = bound
        self.trace.append((elapsed, bound))
        self.trace_states.append(states)
        self.improvements += 1
        return True

    def accept_path(self, elapsed: float, bound: float, path: np.ndarray, critical: np.ndarray,
                    certified: bool = False, states: int = 0) -> bool:  # fmt: skip
        """Keep an escape path whose re-evaluated bound (J) is the best so far (up to rounding),
        found after `elapsed` s and `states` states checked; True if it was kept. `certified`:
        the path passed `refine.certify`."""
        self.improve(elapsed, bound, states)
        if bound > self.escape_energy + 1e-9 * max(1.0, abs(self.start_energy)):
            return False
        self.escape_energy = max(min(self.escape_energy, bound), 0.0)
        self.path = path
        self.critical = critical
        self.certified = certified
        return True

    def settle(self, elapsed: float, bound: float, path: np.ndarray | None, critical: np.ndarray | None,
               states: int = 0) -> None:  # fmt: skip
        """Report `path` (swept: `run.PathFound.settle`) with its bound (J) instead of the kept
        one, after `elapsed` s and `states` states checked. A repair may move the bound a little
        either way: the trace drops its points below the reported bound (no reported path holds
        them) and ends at it, so it still only falls. `path` None: no kept path passed its sweep,
        and the run reports no escape, with an empty trace."""
        if path is None:
            self.escape_energy, self.path, self.critical, self.certified = math.inf, None, None, False
            self.trace, self.trace_states = [], []
            return
        bound = max(bound, 0.0)
        if bound != self.escape_energy:
            while self.trace and self.trace[-1][1] < bound:
                self.trace.pop()
                self.trace_states.pop()
            self.trace.append((elapsed, bound))
            self.trace_states.append(states)
        self.escape_energy, self.path, self.critical, self.certified = bound, path, critical, True
