"""A termination condition that stops at a time limit and counts planner iterations."""

from __future__ import annotations

import time
from collections.abc import Callable

from ompl import base as ob


class Budget:
    """Wall-clock budget of one run, started at construction (s).

    OMPL's planners evaluate a `condition()` once per iteration, so `iterations` counts them.
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = float(seconds)
        self.t0 = time.perf_counter()
        self.iterations = 0
        self._reserve = 0.0
        self._reserving: Callable[[], bool] = lambda: False

    def reserve(self, seconds: float, when: Callable[[], bool]) -> None:
        """End `seconds` early once `when()` holds (to leave time to polish what was found)."""
        self._reserve, self._reserving = float(seconds), when

    def end(self) -> float:
        """The deadline, a `time.perf_counter()` value."""
        return self.t0 + self.seconds - (self._reserve if self._reserving() else 0.0)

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
