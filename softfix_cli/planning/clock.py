"""A termination condition that stops at a time limit and counts planner iterations."""

from __future__ import annotations

import time
from collections.abc import Callable

from ompl import base as ob


class Budget:
    """Wall-clock budget of one run, started at construction (s).

    `condition(on_iteration)` makes an OMPL termination condition; OMPL's planners evaluate it
    once per iteration, so `iterations` counts them. `on_iteration(elapsed)` runs each time.
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = float(seconds)
        self.t0 = time.perf_counter()
        self.iterations = 0

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining(self) -> float:
        return self.seconds - self.elapsed()

    def condition(
        self, on_iteration: Callable[[float], None] | None = None
    ) -> ob.PlannerTerminationCondition:
        clock, deadline = time.perf_counter, self.t0 + self.seconds

        def done() -> bool:
            self.iterations += 1
            now = clock()
            if on_iteration is not None:
                on_iteration(now - self.t0)
            return now >= deadline

        return ob.PlannerTerminationCondition(done)
