"""The certified lower bound of one frame: its escape problem's geometry, tolerance and budget.

`frame_bound` gathers what `search.lower_bound` needs from a frame's `EscapeProblem`: balls inside
the object's pieces and the obstacles' pieces as the checker collides them (`geometry`), the
object's weight, the start, the reach box, and tol′.

**tol′, exactly.** An upper bound U comes from a path certified at states `CERTIFICATE_REFINE`
times finer than OMPL's checking segments, each within the tolerance τ; between two such states no
point of the object moves further than their step bound s (`Reach.step_bounds`), so every
configuration of the path is within s / 2 of a checked one and penetrates at most τ + s / 2
(penetration depth changes no faster than the pieces move). PyBullet's distances may differ from
the exact model by up to e (`geometry.model_error`, measured). With tol′ = τ + max s / 2 + e, U's
path is free in the tol′ model, so U ≥ the tol′ model's escape energy ≥ L, and L ≤ the escape
energy at τ too (a larger tolerance frees more configurations). An L above U is an error, never
clamped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.kinematics import moment_bound
from ..planning.problem import EscapeProblem
from .geometry import model_error, object_balls, obstacle_pieces
from .search import LowerBound, lower_bound


class BoundAboveUpper(RuntimeError):
    """A proven lower bound above a certified upper bound: one of the two is wrong."""


@dataclass(frozen=True)
class FrameBound:
    """A frame's bound: `result` (the search's), `trivial` whether the bound could only be 0 J
    (an articulated object whose base-only bound drops below the start), `sink_m` and
    `model_error_m` (the parts of tol′ beyond the tolerance, m)."""

    result: LowerBound
    trivial: bool
    sink_m: float
    model_error_m: float


def certificate_sink(problem: EscapeProblem, path: np.ndarray | None) -> float:
    """Half the largest step bound (m) between consecutive certified states of `path` (0 if none):
    how far it can sink between the states its certificate checked."""
    if path is None or len(path) < 2:
        return 0.0
    from ..planning.context import PlanningContext
    from ..planning.refine import CERTIFICATE_REFINE

    space = PlanningContext.build(problem).space
    reach = problem.world.reach()
    worst = 0.0
    for a, b, n in zip(path, path[1:], space.segment_counts(path)):
        steps = CERTIFICATE_REFINE * max(int(n), 1)
        worst = max(worst, float(reach.step_bounds(a, b, steps, np.array([1]))[0]))
    return 0.5 * worst


def frame_bound(
    problem: EscapeProblem,
    upper: float = math.inf,
    path: np.ndarray | None = None,
    time_limit: float = 10.0,
    max_cells: int = 200_000,
    gap: float = 0.0,
    per_piece: int = 12,
) -> FrameBound:
    """The certified lower bound (J) on the escape energy of `problem`'s start, given the frame's
    best certified upper bound `upper` (J) and its path (for tol′), within `time_limit` s and
    `max_cells` cells; stops early once L is within `gap` (a fraction) of `upper`."""
    world = problem.world
    if upper <= 0.0:  # an escape at no rise: 0 J is the bound, nothing to prove
        zero = LowerBound(0.0, False, 0, 0, 0.0, 0.0, "the upper bound is 0 J", world.tolerance)
        return FrameBound(zero, trivial=False, sink_m=0.0, model_error_m=0.0)
    problem.place()
    rigid = world.energy.is_rigid
    balls = object_balls(world, per_piece=per_piece, base_only=not rigid)
    pieces = obstacle_pieces(world)
    weight = world.energy.weight
    drop = 0.0
    if not rigid:
        chain = world.chain
        moment = moment_bound(chain, chain.lower, chain.upper)
        drop = world.energy.gravity * moment.value
    sink = certificate_sink(problem, path)
    error = model_error(world)
    tolerance = world.tolerance + sink + error
    result = lower_bound(
        problem.start, problem.start_energy, weight, problem.reach_lower, problem.reach_upper, balls, pieces,
        tolerance, upper=upper, max_cells=max_cells, time_limit=time_limit, gap=gap, drop=drop,
    )  # fmt: skip
    if result.lower_J > upper + 1e-9 and not (math.isinf(result.lower_J) and math.isinf(upper)):
        raise BoundAboveUpper(
            f"the proven lower bound {result.lower_J:.6g} J is above the certified upper bound {upper:.6g} J"
        )
    return FrameBound(result, trivial=not rigid and result.lower_J <= 0.0, sink_m=sink, model_error_m=error)
