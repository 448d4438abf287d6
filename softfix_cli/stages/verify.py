"""Escape-path certificates: re-check every stored escape path independently of the planner.

A path found by a planner is a certificate for its escape-energy bound only if (1) it starts at the
frame's (resolved) start configuration, (2) it ends in the goal region, (3) every configuration along
it is collision-free within the collision tolerance and (4) its peak energy minus E(ξ_s) equals the
reported escape energy. Every state must be a configuration: finite numbers, and a unit quaternion
(to rounding, `taskstore.STATE_QUATERNION_SLACK`). A frame's start is one too: the frames table is
refused when read if it is not (`frames.check_frames`).

`verify_run` re-builds every frame's problem from the scene and re-reads every path from disk. (3)
is checked for every edge as a continuum (`planning.sweep`): by conservative advancement, no
configuration on it — not only sampled ones — penetrates an obstacle, or two links that can meet
each other, deeper than the tolerance, with PyBullet's signed distances (and the convex-mesh
margins added back, as the collision check reads them) taken as exact to `sweep.SWEEP_SLACK`; where
the path grazes at nearly the tolerance's depth, states a tenth of the tolerance of motion apart.
A run sweeps the path it reports with the same function (`run.PathFound.settle`), so a reported
path passes here. This is a finer check than the planners', not a proof (PyBullet's
distances are a solver's, not exact bounds). A band's path is checked the same way (its
segments' clearance from the obstacles, no self-collision, its points moving at most its largest
point move per unit of t; an inextensible band's waypoints must not be overstretched, and then no
state between is: a segment's length is convex along a straight edge), its goal the band's
(`band_problem`). (4) evaluates the energy at `REFINE` states per OMPL checking segment, 4× as
many as certification checks (between them an articulated object's energy may peak a little
higher: `ENERGY_RELATIVE_SLACK`; a rigid object's energy is affine along an edge, so its peak is
exact). The energy slacks are the task store's
(`taskstore.ENERGY_SLACK`), which checks a stored result against its own path with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..physics.configuration import POSITION, QUATERNION
from ..planning.band_problem import BandProblem
from ..planning.dispatch import space_of
from ..planning.goal import GOAL_THRESHOLD
from ..planning.problem import EscapeProblem
from ..planning.refine import CERTIFICATE_REFINE
from ..planning.sweep import sweep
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
    path swept for collisions as a continuum (`planning.sweep`), its energy evaluated at `refine` states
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
    `planning.sweep.sweep`)? Returns why not ('' if it is), the number of states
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
    world, space = problem.world, space_of(problem)
    checked = 0
    for i, (a, b) in enumerate(zip(waypoints, waypoints[1:])):
        swept = sweep(world, space, a, b)
        checked += swept.queries
        if swept.t is not None:
            return f"edge {i} {swept.reason(world.tolerance)}", checked, nan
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
