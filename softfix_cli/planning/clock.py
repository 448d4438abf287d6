"""A run's budget: a wall-clock time limit, optionally a work budget beside it, and the stall rule.

Every decision a run makes about how long something may take — the search's end, the stall, the
share reserved for the final polish, each peak descent's allowance, the baseline's round caps —
is taken in one unit, the budget's *deciding unit*:

- **seconds** of wall-clock time (`Budget(seconds)`): the default, as `--time-limit` gives it. How
  far a run gets then depends on how fast the machine is, and how busy.
- **states** (`Budget(seconds, states=N)`, `--budget-states N`): the states the run has checked,
  counted by `PlanningContext.work` (every configuration placed in the world for a collision
  query — the planners', the probe's, peak descent's, certification's and the warm start's —
  and every state a sublevel set refused by its energy alone). With a fixed seed every decision
  then follows from counts alone, so the same bound comes out on any machine and at any load. The
  wall-clock limit still holds: the run ends at whichever comes first, and `hit_time` says when
  the time limit cut a work-budgeted run short (its result is then the machine's again).

Under a work budget, settings given in seconds (the stall) are counted as states at
`NOMINAL_STATES_PER_S`, a stated conversion (not a measurement of this machine).

Certification may run past the budget by a stated allowance (`allowance_of`): a path found just
before the limit is certified before it is kept, and only that — a certification still running
at the limit plus the allowance is cut (`beyond`), and its path is not kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from ompl import base as ob

#: States counted per second of a setting given in seconds (a stall) under a work budget. Of the
#: order of the planners' own rates on the ring-hook (README: BIT* 17,600 and RRT 36,600 states/s
#: on an idle core; the fish's and the meshes' are lower), so that `--stall 0.4` stays a short stall.
NOMINAL_STATES_PER_S = 10_000
#: A run may certify a path for this share of its budget past the limit, and at least
#: `ALLOWANCE_FLOOR_S` (s; under a work budget that many seconds' worth of states at
#: `NOMINAL_STATES_PER_S`): certifying one path took up to 0.07 s on the ring-hook and the fish in
#: the measurements of softfix 0.3.12 (see `refine.certify`).
ALLOWANCE_SHARE = 0.05
ALLOWANCE_FLOOR_S = 0.25


def allowance_of(limit: float, per_second: float) -> float:
    """How far past a limit of `limit` units certification may run: `ALLOWANCE_SHARE` of it, at
    least `ALLOWANCE_FLOOR_S` s worth (`per_second` units per s: 1 for seconds)."""
    return max(ALLOWANCE_SHARE * limit, ALLOWANCE_FLOOR_S * per_second)


class Budget:
    """The budget of one run, started at construction: `seconds` s of wall-clock time and, with
    `states`, at most that many states checked (counted by `work()`, attached with `count`).

    `now()` is the run's progress in the deciding unit (s, or states under a work budget) and
    `limit` the budget in it; deadlines are values of `now()`. OMPL's planners evaluate a
    `condition()` once per iteration, so `iterations` counts them. With `stall` > 0 (s) the run
    also ends once that long (under a work budget: `stall` × `NOMINAL_STATES_PER_S` states) has
    passed since its bound last improved (`improved()`); before a first bound the whole budget
    stays available.
    """

    def __init__(self, seconds: float, stall: float = 0.0, states: int | None = None) -> None:
        self.seconds = float(seconds)
        self.states = None if states is None or states <= 0 else int(states)
        self.stall = float(stall)
        self.t0 = time.perf_counter()
        self.iterations = 0
        self.hit_time = False  # (a work budget's run was cut by the wall-clock limit)
        self._work: Callable[[], int] = lambda: 0
        self._reserve = 0.0
        self._reserving: Callable[[], bool] = lambda: False
        self._improved_at: float | None = None

    @property
    def by_work(self) -> bool:
        """Whether decisions count states (a work budget) rather than seconds."""
        return self.states is not None

    @property
    def limit(self) -> float:
        """The budget in the deciding unit (s or states)."""
        return float(self.states) if self.states is not None else self.seconds

    @property
    def per_second(self) -> float:
        """Deciding units per second of a setting given in seconds (1, or the nominal rate)."""
        return float(NOMINAL_STATES_PER_S) if self.by_work else 1.0

    def count(self, work: Callable[[], int]) -> None:
        """Count the run's work with `work()` (states checked since the run started)."""
        self._work = work

    def work(self) -> int:
        """States the run has checked so far."""
        return self._work()

    def units(self, seconds: float) -> float:
        """A duration given in seconds (a stall) in the deciding unit."""
        return seconds * self.per_second

    def elapsed(self) -> float:
        """Wall-clock seconds since the run started."""
        return time.perf_counter() - self.t0

    def now(self) -> float:
        """The run's progress in the deciding unit: elapsed s, or states checked."""
        return float(self._work()) if self.by_work else self.elapsed()

    def clock(self) -> float:
        """`now()` for deadlines: under a work budget, +inf once the wall-clock limit has passed
        (every deadline has then passed too)."""
        if self.by_work:
            if self.elapsed() >= self.seconds:
                self.hit_time = True
                return math.inf
            return float(self._work())
        return self.elapsed()

    def reserve(self, amount: float, when: Callable[[], bool]) -> None:
        """End the search `amount` (deciding units) early once `when()` holds (to leave that much
        of the budget to polish what was found)."""
        self._reserve, self._reserving = float(amount), when

    def improved(self) -> None:
        """Note that the bound improved now (restarts the stall clock)."""
        self._improved_at = self.now()

    @property
    def improved_at(self) -> float | None:
        """When (a value of `now()`) the bound last improved (`improved()`); None before."""
        return self._improved_at

    def end(self) -> float:
        """The end of the search, a value of `now()`."""
        end = self.limit - (self._reserve if self._reserving() else 0.0)
        if self.stall > 0 and self._improved_at is not None:
            end = min(end, self._improved_at + self.units(self.stall))
        return end

    def tick(self) -> None:
        """Count one iteration of a planner that is not OMPL's (softfix's BIT*: one edge popped)."""
        self.iterations += 1

    def remaining(self) -> float:
        """How much of the search's budget is left (deciding units; ≤ 0: the search is over)."""
        return self.end() - self.clock()

    def over(self) -> bool:
        """Whether the budget itself is spent (the stall and the reserve aside)."""
        return self.clock() >= self.limit

    def beyond(self) -> bool:
        """Whether the run is past its budget and the certification allowance (`allowance_of`),
        in wall-clock time or in states."""
        late = self.elapsed() >= self.seconds + allowance_of(self.seconds, 1.0)
        if self.states is not None:
            late = late or self._work() >= self.states + allowance_of(self.states, self.per_second)
        return late

    def stopped_by(self) -> str:
        """What ended the run, asked at its end: 'time' (the wall-clock limit), 'states' (the work
        budget) or '' (neither: the run converged, stalled or had nothing left to search)."""
        if self.hit_time or (not self.by_work and self.elapsed() >= self.seconds):
            return "time"
        if self.states is not None and self._work() >= self.states:
            return "states"
        return ""

    def condition(self, stop_when: Callable[[], bool] | None = None) -> ob.PlannerTerminationCondition:
        """An OMPL termination condition: true at the end of the search, or as soon as
        `stop_when()` is."""

        def done() -> bool:
            self.iterations += 1
            return self.remaining() <= 0 or (stop_when is not None and stop_when())

        return ob.PlannerTerminationCondition(done)
