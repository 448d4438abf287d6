"""A termination condition that stops at a time limit (or when the bound stalls) and counts
planner iterations."""

from __future__ import annotations

import time
from collections.abc import Callable

from ompl import base as ob


class Budget:
    """Wall-clock budget of one run, started at construction (s).

    OMPL's planners evaluate a `condition()` once per iteration, so `iterations` counts them.
    With `stall` > 0 the run also ends once `stall` s have passed since its bound last improved
    (`improved()`); before a first bound the whole budget stays available.
    """

    def __init__(self, seconds: float, stall: float = 0.0) -> None:
        self.seconds = float(seconds)
        self.stall = float(stall)
        self.t0 = time.perf_counter()
        self.iterations = 0
        self._reserve = 0.0
        self._reserving: Callable[[], bool] = lambda: False
        self._improved_at: float | None = None

    def reserve(self, seconds: float, when: Callable[[], bool]) -> None:
        """End `seconds` early once `when()` holds (to leave time to polish what was found)."""
        self._reserve, self._reserving = float(seconds), when

    def improved(self) -> None:
        """Note that the bound improved now (restarts the stall clock)."""
        self._improved_at = time.perf_counter()

    def end(self) -> float:
        """The deadline of the search, a `time.perf_counter()` value."""
        end = self.t0 + self.seconds - (self._reserve if self._reserving() else 0.0)
        if self.stall > 0 and self._improved_at is not None:
            end = min(end, self._improved_at + self.stall)
        return end

    def tick(self) -> None:
        """Count one iteration of a planner that is not OMPL's (softfix's BIT*: one edge popped)."""
        self.iterations += 1

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining(self) -> float:
        return self.end() - time.perf_counter()

    def condition(self, stop_when: Callable[[], bool] | None = None) -> ob.PlannerTerminationCondition:
        """An OMPL termination condition: true at the deadline, or as soon as `stop_when()` is."""
        clock, end = time.perf_counter, self.end

        def done() -> bool:
            self.iterations += 1
            return clock() >= end() or (stop_when is not None and stop_when())

        return ob.PlannerTerminationCondition(done)
