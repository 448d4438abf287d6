"""The baseline's schedule of sublevel sets, against a scripted RRT (no sampling, no clock)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from softfix_cli.planning.clock import Budget
from softfix_cli.planning.incremental import SHRINK, SHRINK_MAX, SHRINK_START, IncrementalRRT
from softfix_cli.planning.planner import Incumbent

E_START = 2.0  # J
TRUTH = 0.5  # J: a round finds a path exactly when its sublevel set is above this


def scripted(monkeypatch: pytest.MonkeyPatch) -> tuple[list[tuple[float, bool]], list[float]]:
    """Replace RRT rounds by a script: a round below E_START + TRUTH finds nothing, one above it
    finds a path whose peak is halfway between the truth and its ceiling. Returns the rounds
    asked for (level above E_START in J, capped?) and the bounds proposed."""
    rounds: list[tuple[float, bool]] = []
    bounds: list[float] = []

    def fake_round(ctx, budget, ceiling, deadline):  # noqa: ANN001, ANN202
        level = ceiling - E_START
        rounds.append((level, deadline is not None))
        if level <= TRUTH:
            return None
        bounds.append(0.5 * (level + TRUTH))
        return np.array([bounds[-1]])

    monkeypatch.setattr(IncrementalRRT, "_round", staticmethod(fake_round))
    return rounds, bounds


def test_the_shrink_doubles_after_a_success_and_halves_after_a_failure(monkeypatch) -> None:
    rounds, bounds = scripted(monkeypatch)
    ctx = SimpleNamespace(problem=SimpleNamespace(start_energy=E_START, energy_epsilon=1e-6))
    u = [1.0]

    def propose(path: np.ndarray) -> Incumbent:
        u.append(min(u[-1], float(path[0])))
        return Incumbent(u[-1], path)

    IncrementalRRT().solve(ctx, Budget(1e6), propose, Incumbent(1.0, None))  # type: ignore[arg-type]
    # Every round searches strictly below the bound of its time, by the schedule's shrink.
    shrinks = [1.0 - level / bound for (level, _), bound in zip(rounds, u_at_rounds(rounds, bounds, 1.0))]
    assert shrinks[0] == pytest.approx(SHRINK)  # the paper's first round, uncapped
    assert not rounds[0][1]
    for (_, capped), shrink in zip(rounds, shrinks):
        assert SHRINK - 1e-12 <= shrink <= SHRINK_MAX + 1e-12
        assert capped == (shrink > SHRINK + 1e-12)
    for k in range(1, len(rounds)):
        if rounds[k - 1][0] > TRUTH:  # the round before found a path
            expected = min(SHRINK_MAX, max(SHRINK_START, 2 * shrinks[k - 1]))
        else:
            expected = max(SHRINK, shrinks[k - 1] / 2)
        assert shrinks[k] == pytest.approx(expected)
    # It ends with an uncapped round by a hair that finds nothing, the bound within that hair of
    # the truth, in few rounds (by the paper's hair alone: the bound would halve its gap to the
    # truth per round only once the shrink were as large as the gap).
    assert not rounds[-1][1] and rounds[-1][0] <= TRUTH
    assert TRUTH < u[-1] <= TRUTH / (1 - SHRINK) + 1e-9
    assert len(rounds) < 60
    assert math.isclose(u[-1], min(bounds))


def u_at_rounds(rounds: list[tuple[float, bool]], bounds: list[float], u0: float) -> list[float]:
    """The bound in force when each round started (J), replayed from the script's rule."""
    out, u, found = [], u0, iter(bounds)
    for level, _ in rounds:
        out.append(u)
        if level > TRUTH:
            u = next(found)
    return out
