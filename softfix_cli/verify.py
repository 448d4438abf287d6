"""Escape-path certificates: re-check every stored escape path independently of the planner.

A path found by a planner is a certificate for its escape-energy bound only if (1) it starts at
the frame's (resolved) start configuration, (2) it ends in the goal region, (3) every state along
it is collision-free within the collision tolerance and (4) its peak energy minus E(ξ_s) equals
the reported escape energy. `verify_run` checks all four with every edge split into `refine`
times as many states as planning checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .analyze import AnalyzeSettings, FrameInput, frame_inputs, frame_problem
from .config import Scene
from .configuration import POSITION, interpolate
from .frames import BASE_COLUMNS, joint_columns
from .planning.goal import GOAL_THRESHOLD
from .planning.problem import goal_distance
from .planning.refine import CERTIFICATE_REFINE as REFINE
from .rundir import RunDir, read_frames, read_table
from .world import process_world

#: Allowed difference (J) between the re-evaluated peak and the reported bound, beyond rounding:
#: finer sampling may find a slightly higher peak on an articulated object's edge.
ENERGY_SLACK = 1e-6
ENERGY_RELATIVE_SLACK = 1e-3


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


def verify_run(run: RunDir, refine: int = REFINE) -> pd.DataFrame:
    """Verify every stored escape path of a run; one row per path (see `Verdict`)."""
    frames, scene, _ = read_frames(run)
    escape, meta = read_table(run.escape, "run `softfix analyze` first")
    paths, _ = read_table(run.paths, "run `softfix analyze` first")
    settings = AnalyzeSettings.from_scene(scene, **_stored_settings(meta))
    inputs = frame_inputs(frames, scene)
    world = process_world(scene, settings.collision_tolerance)
    verdicts: list[Verdict] = []
    if paths.empty:
        return pd.DataFrame(columns=list(Verdict.__dataclass_fields__))
    for (frame, planner, run_no), group in paths.groupby(["frame", "planner", "run"], sort=True):
        row = escape[(escape["frame"] == frame) & (escape["planner"] == planner) & (escape["run"] == run_no)]
        reported = float(row["escape_energy"].iloc[0]) if len(row) else float("nan")
        waypoints = group[group["kind"] == "waypoint"].sort_values("index")
        names = BASE_COLUMNS + joint_columns(world.chain.dof_count)
        states = waypoints[names].to_numpy(dtype=float)
        verdicts.append(
            check_path(scene, inputs[int(frame)], states, reported, settings, refine,
                       (int(frame), str(planner), int(run_no)))
        )  # fmt: skip
    return pd.DataFrame([v.__dict__ for v in verdicts])


def _stored_settings(meta: dict) -> dict:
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
    from .planning.context import PlanningContext

    frame, planner, run_no = key
    world, problem = frame_problem(scene, frame_input, settings)
    space = PlanningContext.build(problem).space

    def verdict(ok: bool, reason: str, checked: int = 0, peak: float = float("nan")) -> Verdict:
        return Verdict(frame, planner, run_no, ok, reason, checked, peak, reported)

    if len(waypoints) < 2:
        return verdict(False, "the path has fewer than two states")
    if not np.allclose(waypoints[0], problem.start, atol=1e-9):
        moved = float(np.linalg.norm(waypoints[0][POSITION] - problem.start[POSITION]))
        return verdict(False, f"the path does not start at the frame's start ({moved:.4g} m away)")
    miss = goal_distance(problem.reach_lower, problem.reach_upper, waypoints[-1])
    if miss > GOAL_THRESHOLD:
        return verdict(False, f"the path ends {miss:.4g} m inside the obstacles' reach (not in the goal)")
    counts = [refine * n for n in space.segment_counts(waypoints)]
    energy = world.energy
    peak = -np.inf
    checked = 0
    for i, n in enumerate(counts):
        states = interpolate(waypoints[i], waypoints[i + 1], np.arange(n + 1) / n)
        peak = max(peak, float(np.max(energy.total(states))))
        for j, state in enumerate(states):
            checked += 1
            contacts = world.penetrations(state, include_self=True)
            if contacts:
                worst = max(contacts, key=lambda c: c.depth)
                return verdict(
                    False,
                    f"edge {i}, state {j}/{n}: penetrates obstacle '{worst.obstacle}' by {worst.depth:.4g} m "
                    f"(tolerance {world.tolerance:g} m)",
                    checked,
                )
    rise = max(peak - problem.start_energy, 0.0)
    slack = ENERGY_SLACK + ENERGY_RELATIVE_SLACK * abs(reported)
    if not abs(rise - reported) <= slack:
        why = f"peak energy rise {rise:.6g} J differs from the reported {reported:.6g} J"
        return verdict(False, why, checked, rise)
    return verdict(True, "", checked, rise)
