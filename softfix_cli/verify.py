"""Escape-path certificates: re-check every stored escape path independently of the planner.

A path found by a planner is a certificate for its escape-energy bound only if (1) it starts at the
frame's (resolved) start configuration, (2) it ends in the goal region, (3) every state along it is
collision-free within the collision tolerance and (4) its peak energy minus E(ξ_s) equals the
reported escape energy. Every state must be a configuration: finite numbers, and a unit quaternion
(to rounding, `taskstore.STATE_QUATERNION_SLACK`). A frame's start is one too: the frames table is
refused when read if it is not (`frames.check_frames`). `verify_run` checks all four with every edge
split into `refine` times as many states as planning checked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from .analyze import AnalyzeSettings, FrameInput, frame_inputs, frame_problem
from .config import Scene
from .configuration import POSITION, QUATERNION, interpolate
from .frames import BASE_COLUMNS, joint_columns
from .planning.goal import GOAL_THRESHOLD
from .planning.problem import EscapeProblem, goal_distance
from .planning.refine import CERTIFICATE_REFINE as REFINE
from .rundir import RunDir, read_frames, read_table
from .taskstore import STATE_QUATERNION_SLACK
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


def verify_run(run: RunDir, refine: int = REFINE, tolerance: float | None = None) -> pd.DataFrame:
    """Verify every escape a run reports; one row per escape found (see `Verdict`).

    Paths are re-checked with the scene's collision tolerance (or `tolerance`, m), never with one
    stored beside the results; an escape reported without its stored path, or with a number that
    is not finite, fails."""
    frames, scene, _ = read_frames(run)
    escape, meta = read_table(run.escape, "run `softfix analyze` first")
    paths, _ = read_table(run.paths, "run `softfix analyze` first")
    stored = {k: v for k, v in _stored_settings(meta).items() if k in ("resolution", "max_start_correction")}
    settings = AnalyzeSettings.from_scene(scene, **stored, collision_tolerance=tolerance)
    inputs = frame_inputs(frames, scene)
    world = process_world(scene, settings.tolerance)
    names = BASE_COLUMNS + joint_columns(world.chain.dof_count)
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
        states = group[group["kind"] == "waypoint"].sort_values("index")[names].to_numpy(dtype=float)
        verdicts.append(check_path(scene, inputs[key[0]], states, reported, settings, refine, key))
    return pd.DataFrame([v.__dict__ for v in verdicts], columns=list(Verdict.__dataclass_fields__))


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
    _, problem = frame_problem(scene, frame_input, settings)
    reason, checked, rise = path_certificate(problem, waypoints, refine)
    if reason:
        return verdict(False, reason, checked)
    slack = ENERGY_SLACK + ENERGY_RELATIVE_SLACK * abs(reported)
    if not abs(rise - reported) <= slack:
        why = f"peak energy rise {rise:.6g} J differs from the reported {reported:.6g} J"
        return verdict(False, why, checked, rise)
    return verdict(True, "", checked, rise)


def path_certificate(
    problem: EscapeProblem, waypoints: np.ndarray, refine: int = REFINE
) -> tuple[str, int, float]:
    """Is `waypoints` (K, 7 + nj) an escape path of `problem`: from its start to the goal region,
    collision-free within the world's tolerance at every state of every edge split into `refine`
    times as many states as planning checks? Returns why not ('' if it is), the number of states
    checked and the path's peak energy rise above the start (J; NaN unless it is one)."""
    from .planning.context import PlanningContext

    nan = float("nan")
    if len(waypoints) < 2:
        return "the path has fewer than two states", 0, nan
    if not np.all(np.isfinite(waypoints)):
        return "the path has a state with a number that is not finite", 0, nan
    norms = np.linalg.norm(waypoints[:, QUATERNION], axis=1)
    off = np.flatnonzero(~(np.abs(norms - 1.0) <= STATE_QUATERNION_SLACK))
    if len(off):
        k = int(off[0])
        return f"state {k} of the path has a quaternion of norm {norms[k]:.6g}: no orientation", 0, nan
    if not np.allclose(waypoints[0], problem.start, atol=1e-9):
        moved = float(np.linalg.norm(waypoints[0][POSITION] - problem.start[POSITION]))
        return f"the path does not start at the frame's start ({moved:.4g} m away)", 0, nan
    miss = goal_distance(problem.reach_lower, problem.reach_upper, waypoints[-1])
    if miss > GOAL_THRESHOLD:
        return f"the path ends {miss:.4g} m inside the obstacles' reach (not in the goal)", 0, nan
    world = problem.world
    space = PlanningContext.build(problem).space
    counts = [refine * n for n in space.segment_counts(waypoints)]
    peak = -np.inf
    checked = 0
    for i, n in enumerate(counts):
        states = interpolate(waypoints[i], waypoints[i + 1], np.arange(n + 1) / n)
        peak = max(peak, float(np.max(world.energy.total(states))))
        for j, state in enumerate(states):
            checked += 1
            contacts = world.penetrations(state, include_self=True)
            if contacts:
                worst = max(contacts, key=lambda c: c.depth)
                depth = f"by {worst.depth:.4g} m (tolerance {world.tolerance:g} m)"
                why = f"edge {i}, state {j}/{n}: penetrates obstacle '{worst.obstacle}' {depth}"
                return why, checked, nan
    return "", checked, max(peak - problem.start_energy, 0.0)
