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

    def part(self, fraction: float) -> Budget:
        """A budget that started with this one and ends after `fraction` of it."""
        part = Budget(self.seconds * fraction)
        part.t0 = self.t0
        return part

    def tick(self) -> None:
        """Count one iteration of a planner that is not OMPL's (softfix's BIT*: one edge popped)."""
        self.iterations += 1

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining(self) -> float:
        return self.seconds - self.elapsed()

    def condition(self, stop_when: Callable[[], bool] | None = None) -> ob.PlannerTerminationCondition:
        """An OMPL termination condition: true at the deadline, or as soon as `stop_when()` is."""
        clock, deadline = time.perf_counter, self.t0 + self.seconds

        def done() -> bool:
            self.iterations += 1
            return clock() >= deadline or (stop_when is not None and stop_when())

        return ob.PlannerTerminationCondition(done)
