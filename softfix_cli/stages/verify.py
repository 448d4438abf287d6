"""Escape-path certificates: re-check every stored escape path independently of the planner.

A path found by a planner is a certificate for its escape-energy bound only if (1) it starts at the
frame's (resolved) start configuration, (2) it ends in the goal region, (3) every configuration along
it is collision-free within the collision tolerance and (4) its peak energy minus E(ξ_s) equals the
reported escape energy. Every state must be a configuration: finite numbers, and a unit quaternion
(to rounding, `taskstore.STATE_QUATERNION_SLACK`). A frame's start is one too: the frames table is
refused when read if it is not (`frames.check_frames`).

`verify_run` does not re-check the states certification checked. (3) is checked for every edge as a
continuum (`sweep_edge`): by conservative advancement, no configuration on it — not only sampled
ones — penetrates an obstacle, or two links that can meet each other, deeper than the tolerance,
with PyBullet's signed distances (and the convex-mesh margins added back, as the collision check
reads them) taken as exact to `SWEEP_SLACK`; where the path grazes at nearly the tolerance's depth,
states a tenth of the tolerance of motion apart. This is an independent, finer check, not a proof
(PyBullet's distances are a solver's, not exact bounds). A band's path is checked the same way
(`sweep_band_edge`: its segments' clearance from the obstacles, no self-collision, its points
moving at most its largest point move per unit of t; an inextensible band's waypoints must not be
overstretched, and then no state between is: a segment's length is convex along a straight edge),
its goal the band's (`band_problem`). (4) evaluates the energy at `REFINE`
states per OMPL checking segment, 4× as many as certification checks (between them an articulated
object's energy may peak a little higher: `ENERGY_RELATIVE_SLACK`; a rigid object's energy is
affine along an edge, so its peak is exact). The energy slacks are the task store's
(`taskstore.ENERGY_SLACK`), which checks a stored result against its own path with them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..physics.band_world import BandWorld
from ..physics.configuration import POSITION, QUATERNION, interpolate
from ..physics.world import World
from ..planning.band_problem import BandProblem
from ..planning.band_space import straight
from ..planning.dispatch import space_of
from ..planning.goal import GOAL_THRESHOLD
from ..planning.problem import EscapeProblem
from ..planning.refine import CERTIFICATE_REFINE
from ..runs.rundir import RunDir, read_frames, read_table
from ..runs.tasks import (
    AnalyzeSettings,
    FrameInput,
    frame_inputs,
    scene_frame_problem,
    scene_world,
    state_names,
)
from ..runs.taskstore import ENERGY_RELATIVE_SLACK, ENERGY_SLACK, STATE_QUATERNION_SLACK
from ..scene.specs import Scene

#: States per OMPL checking segment at which verification evaluates the energy: 4× certification's.
REFINE = 4 * CERTIFICATE_REFINE
#: How far (m) PyBullet's signed distances are trusted: each swept step keeps this in hand.
SWEEP_SLACK = 1e-6
#: Below this fraction of the tolerance a sweep step is too short to advance: the path grazes an
#: obstacle at nearly the tolerance's depth, and states are checked `FINE_STEP` τ of motion apart.
STALL_FRACTION = 1e-3
FINE_STEP = 0.1


@dataclass(frozen=True)
class Verdict:
    """The outcome for one stored path: `ok`, and `reason` (empty when ok)."""

    frame: int
    planner: str
    run: int
    ok: bool
    reason: str
    states_checked: int
    peak_rise: float
    reported: float


def verify_run(run: RunDir, refine: int = REFINE, tolerance: float | None = None) -> pd.DataFrame:
    """Verify every escape a run reports; one row per escape found (see `Verdict`): each edge of its
    path swept for collisions as a continuum (`sweep_edge`), its energy evaluated at `refine` states
    per OMPL checking segment.

    Paths are re-checked with the scene's collision tolerance (or `tolerance`, m), never with one
    stored beside the results; an escape reported without its stored path, or with a number that
    is not finite, fails."""
    frames, scene, _ = read_frames(run)
    escape, meta = read_table(run.escape, "run `softfix analyze` first")
    paths, _ = read_table(run.paths, "run `softfix analyze` first")
    stored = {k: v for k, v in _stored_settings(meta).items() if k in ("resolution", "max_start_correction")}
    settings = AnalyzeSettings.from_scene(scene, **stored, collision_tolerance=tolerance)
    inputs = frame_inputs(frames, scene)
    names = state_names(scene_world(scene, settings.tolerance))
    verdicts: list[Verdict] = []
    groups = dict(iter(paths.groupby(["frame", "planner", "run"], sort=True))) if len(paths) else {}
    found = escape[escape["found"].astype(bool)] if "found" in escape.columns else escape.iloc[:0]
    row: Any  # (a row's fields are the table's columns, which pandas-stubs cannot know)
    for row in found.sort_values(["frame", "planner", "run"]).itertuples():
        key = (int(row.frame), str(row.planner), int(row.run))
        reported = float(row.escape_energy)
        group = groups.get((row.frame, row.planner, row.run))
        if group is None:
            verdicts.append(Verdict(*key, False, "an escape is reported but its path is not stored", 0,
                                    float("nan"), reported))  # fmt: skip
            continue
        if key[0] not in inputs:
            why = "its frame is not in the frames table"
            verdicts.append(Verdict(*key, False, why, 0, float("nan"), reported))
            continue
        states = waypoints_of(group, names)
        verdicts.append(check_path(scene, inputs[key[0]], states, reported, settings, refine, key))
    return pd.DataFrame([v.__dict__ for v in verdicts], columns=list(Verdict.__dataclass_fields__))


def waypoints_of(rows: pd.DataFrame, names: list[str]) -> np.ndarray:
    """The waypoints (K, len(names)) of one stored path's rows of paths.parquet, in order."""
    states: np.ndarray = rows[rows["kind"] == "waypoint"].sort_values("index")[names].to_numpy(dtype=float)
    return states


def _stored_settings(meta: dict[str, Any]) -> dict[str, Any]:
    """The analysis settings recorded in a table's metadata (lists back to tuples)."""
    stored = dict(meta.get("settings", {}))
    if "planners" in stored:
        stored["planners"] = tuple(stored["planners"])
    return stored


def check_path(
    scene: Scene,
    frame_input: FrameInput,
    waypoints: np.ndarray,
    reported: float,
    settings: AnalyzeSettings,
    refine: int,
    key: tuple[int, str, int],
) -> Verdict:
    """Check one path (waypoints (K, 7 + nj)) against the four certificate conditions."""
    frame, planner, run_no = key

    def verdict(ok: bool, reason: str, checked: int = 0, peak: float = float("nan")) -> Verdict:
        return Verdict(frame, planner, run_no, ok, reason, checked, peak, reported)

    if not math.isfinite(reported) or reported < 0:
        return verdict(False, f"the reported escape energy {reported!r} J is not a finite bound >= 0")
    _, problem = scene_frame_problem(scene, frame_input, settings)
    reason, checked, rise = path_certificate(problem, waypoints, refine)
    if reason:
        return verdict(False, reason, checked)
    slack = ENERGY_SLACK + ENERGY_RELATIVE_SLACK * abs(reported)
    if not abs(rise - reported) <= slack:
        why = f"peak energy rise {rise:.6g} J differs from the reported {reported:.6g} J"
        return verdict(False, why, checked, rise)
    return verdict(True, "", checked, rise)


def path_certificate(
    problem: EscapeProblem | BandProblem, waypoints: np.ndarray, refine: int = REFINE
) -> tuple[str, int, float]:
    """Is `waypoints` (K, d) an escape path of `problem`: from its start to the goal region, and no
    configuration on any of its edges penetrating deeper than the world's tolerance (swept,
    `sweep_edge`; a band's `sweep_band_edge`)? Returns why not ('' if it is), the number of states
    whose separations were measured, and the path's peak energy rise above the start over `refine`
    states per OMPL checking segment (J; NaN unless it is an escape path)."""
    nan = float("nan")
    if len(waypoints) < 2:
        return "the path has fewer than two states", 0, nan
    if waypoints.shape[1] != len(problem.start):
        return (
            f"the path's states have {waypoints.shape[1]} numbers, the object's {len(problem.start)}",
            0,
            nan,
        )
    if not np.all(np.isfinite(waypoints)):
        return "the path has a state with a number that is not finite", 0, nan
    reason = _not_states(problem, waypoints)
    if reason:
        return reason, 0, nan
    if not np.allclose(waypoints[0], problem.start, atol=1e-9):
        moved = _moved(problem, waypoints[0])
        return f"the path does not start at the frame's start ({moved:.4g} m away)", 0, nan
    miss = problem.goal_distance(waypoints[-1])
    if miss > GOAL_THRESHOLD:
        where = (
            "short of the goal region" if isinstance(problem, BandProblem) else "inside the obstacles' reach"
        )
        return f"the path ends {miss:.4g} m {where} (not in the goal)", 0, nan
    world = problem.world
    checked = 0
    for i, (a, b) in enumerate(zip(waypoints, waypoints[1:])):
        reason, queries = (
            sweep_band_edge(world, a, b) if isinstance(world, BandWorld) else sweep_edge(world, a, b)
        )
        checked += queries
        if reason:
            return f"edge {i} {reason}", checked, nan
    space = space_of(problem)
    states = space.interpolate_path(waypoints, refine * space.segment_counts(waypoints))
    peak = float(np.max(world.energy.total(states)))
    return "", checked, max(peak - problem.start_energy, 0.0)


def _not_states(problem: EscapeProblem | BandProblem, waypoints: np.ndarray) -> str:
    """Why `waypoints` are not configurations of the problem's object ('' if they are): a state
    whose quaternion is not of unit length, or an inextensible band's overstretched state."""
    if isinstance(problem, BandProblem):
        model = problem.model
        over = np.flatnonzero(model.overstretched(waypoints))
        if len(over):
            k = int(over[0])
            j = int(np.argmax(model.segment_lengths(waypoints[k])[0] - model.rest_length))
            return (
                f"state {k} of the path stretches segment {j} of an inextensible band beyond its rest length"
            )
        return ""
    norms = np.linalg.norm(waypoints[:, QUATERNION], axis=1)
    off = np.flatnonzero(~(np.abs(norms - 1.0) <= STATE_QUATERNION_SLACK))
    if len(off):
        k = int(off[0])
        return f"state {k} of the path has a quaternion of norm {norms[k]:.6g}: no orientation"
    return ""


def _moved(problem: EscapeProblem | BandProblem, state: np.ndarray) -> float:
    """How far (m) `state` is from the problem's start: its base's distance, a band's largest
    point move."""
    if isinstance(problem, BandProblem):
        return float(problem.model.largest_move(problem.start, state))
    return float(np.linalg.norm(state[POSITION] - problem.start[POSITION]))


def sweep_edge(world: World, a: np.ndarray, b: np.ndarray) -> tuple[str, int]:
    """'' if no configuration on the edge a → b (the geodesic `configuration.interpolate` follows)
    penetrates an obstacle, or two of the object's checked link pairs each other, deeper than the
    world's tolerance τ; otherwise why not. Also returns the number of states measured.

    Conservative advancement from t = 0: at the state at t the signed distances to the obstacles
    d_o and between the link pairs d_l are measured (`World.separations`, PyBullet's distances
    taken as exact to `SWEEP_SLACK`). Between the states at t and t' no point of the object moves
    further than v |t' − t| (`Reach.speed`); an obstacle's signed distance to a convex piece of the
    object changes by at most that much (for penetrating pieces too: the depth of a convex overlap
    grows at most as fast as the pieces move) and a pair of links' by twice that. So every state up
    to t + β / v with β = min(d_o + τ, (d_l + τ) / 2) − `SWEEP_SLACK` is within the tolerance, and
    the next state measured is that one. Where the path grazes an obstacle at nearly the tolerance's
    depth (β below `STALL_FRACTION` τ) the sweep cannot advance; there states are checked one
    tenth of τ of motion apart (`FINE_STEP`) until β recovers: finer than certification, but
    sampled, not swept — the count of such states is the second number `sweep_edge` returns."""
    tolerance = world.tolerance

    def room(state: np.ndarray, cap: float) -> float:
        obstacles, links = world.separations(state, cap)
        return min(obstacles + tolerance, 0.5 * (links + tolerance))

    def penetrating(state: np.ndarray) -> list[Any]:
        return list(world.penetrations(state, include_self=True))

    return advance(a, b, world.reach().speed(a, b), interpolate, room, penetrating, tolerance)


def sweep_band_edge(world: BandWorld, a: np.ndarray, b: np.ndarray) -> tuple[str, int]:
    """`sweep_edge` for a band's straight edge a → b: the room a state leaves is its clearance
    from the obstacles plus τ (`BandWorld.clearance`, a lower bound on the segments' distance; a
    band does not collide with itself), and no point of the band moves faster than its largest
    point move (`BandModel.largest_move`) per unit of t."""
    tolerance = world.tolerance

    def room(state: np.ndarray, cap: float) -> float:
        return world.clearance(state, cap) + tolerance

    def penetrating(state: np.ndarray) -> list[Any]:
        return list(world.penetrations(state))

    speed = float(world.model.largest_move(a, b))
    return advance(a, b, speed, straight, room, penetrating, tolerance)


def advance(
    a: np.ndarray,
    b: np.ndarray,
    speed: float,
    along: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    room: Callable[[np.ndarray, float], float],
    penetrating: Callable[[np.ndarray], list[Any]],
    tolerance: float,
) -> tuple[str, int]:
    """Conservative advancement along the edge a → b (`sweep_edge`): `speed` bounds how far (m)
    any point of the object moves per unit of t, `along` interpolates the edge, `room(state, cap)`
    is how far (m, up to about `cap`) every point may move from `state` and stay within the
    tolerance τ, `penetrating(state)` the contacts deeper than τ there. Returns why the edge is
    not within the tolerance ('' if it is) and the number of states measured."""
    if speed <= 0.0:
        free = room(a, 2 * SWEEP_SLACK) > 0.0
        return ("" if free else _penetration(penetrating(a), 0.0, tolerance)), 1
    t, queries = 0.0, 0
    while True:
        state = a if t == 0.0 else along(a, b, np.array([t]))[0]
        remaining = (1.0 - t) * speed
        budget = room(state, remaining + 2 * SWEEP_SLACK) - SWEEP_SLACK
        queries += 1
        if budget >= remaining:
            return "", queries
        if budget < STALL_FRACTION * tolerance:
            contacts = penetrating(state)
            if contacts:
                return _penetration(contacts, t, tolerance), queries
            if t >= 1.0:  # (the end state, within SWEEP_SLACK of τ deep, is checked as a state)
                return "", queries
            budget = FINE_STEP * tolerance
        t = min(t + budget / speed, 1.0)


def _penetration(contacts: list[Any], t: float, tolerance: float) -> str:
    """Why the state at t of an edge is not within the tolerance: its deepest penetration
    (`contacts`: those deeper than the tolerance there)."""
    if not contacts:
        return f"at t = {t:.6f}: within {SWEEP_SLACK:g} m of penetrating by the tolerance"
    worst = max(contacts, key=lambda c: c.depth)
    depth = f"by {worst.depth:.4g} m (tolerance {tolerance:g} m)"
    return f"at t = {t:.6f}: penetrates obstacle '{worst.obstacle}' {depth}"
