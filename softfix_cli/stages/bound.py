"""The certified lower bound of every analysed frame, beside the upper bounds (`analyze --bound-time`).

For each frame the analysis covered, `bound_frames` takes the frame's best certified upper bound U
(the lowest `escape_energy` of its runs) and that run's stored path, and proves a lower bound L
with the cells of `bounds.search` within `bound_time` s (frames in parallel). The escape table
gets, per frame: `lower_bound` (J: L; +inf when the frame is proven caged; NaN where no bound
could be made, e.g. a shape the proof cannot model), `caged` (proven: no escape path at all in
the model), `bound_trivial` (an articulated object's base-only bound that could only be 0 J),
`bound_cells`, `bound_seconds` (s), `bound_tolerance` (m: tol′, see `bounds.frame`) and
`bound_note` (why there is none, or where the search stopped).

Bands are not covered by the certified lower bound (its cells model a rigid or articulated body in
SE(3) × Rⁿ): a band scene's frames get no bound — `lower_bound` NaN, "not bounded", with a note
saying so — and never a claimed one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from ..errors import SoftfixError
from ..runs.tasks import AnalyzeSettings, FrameInput, frame_problem
from ..scene.frames import BASE_COLUMNS
from ..scene.specs import Scene
from .verify import waypoints_of

#: The escape table's columns that `bound_frames` fills.
BOUND_COLUMNS = ("lower_bound", "caged", "bound_trivial", "bound_cells", "bound_seconds", "bound_tolerance",
                 "bound_note")  # fmt: skip


def best_path(paths: pd.DataFrame, escape: pd.DataFrame, frame: int) -> tuple[float, np.ndarray | None]:
    """A frame's lowest certified upper bound (J; inf: none found) and its run's waypoints."""
    rows = escape[(escape["frame"] == frame) & np.isfinite(escape["escape_energy"].astype(float))]
    if rows.empty:
        return math.inf, None
    best = rows.iloc[int(np.argmin(rows["escape_energy"].to_numpy(dtype=float)))]
    mine = paths[
        (paths["frame"] == frame) & (paths["planner"] == best["planner"]) & (paths["run"] == best["run"])
    ]
    names = BASE_COLUMNS + [c for c in mine.columns if str(c).startswith("joint_")]
    waypoints = waypoints_of(mine, names) if len(mine) else None
    return float(best["escape_energy"]), waypoints


def bound_one(scene: Scene, number: int, frame: FrameInput, settings: AnalyzeSettings, upper: float,
              path: np.ndarray | None, seconds: float, cells: int) -> dict[str, Any]:  # fmt: skip
    """One frame's bound as escape-table values (see the module docstring)."""
    from ..bounds.frame import BoundAboveUpper, frame_bound
    from ..bounds.search import StartExcluded

    _, problem = frame_problem(scene, frame, settings)
    try:
        found = frame_bound(problem, upper, path, time_limit=seconds, max_cells=cells)
    except (StartExcluded, BoundAboveUpper) as exc:  # a contradiction: said loudly, never a cage
        raise SoftfixError(f"frame {number}: the lower bound is inconsistent: {exc}") from None
    except (SoftfixError, ValueError) as exc:  # a shape the proof cannot model: no bound, said why
        return {"lower_bound": math.nan, "caged": False, "bound_trivial": False, "bound_cells": 0,
                "bound_seconds": 0.0, "bound_tolerance": math.nan, "bound_note": str(exc)}  # fmt: skip
    r = found.result
    return {
        "lower_bound": r.lower_J, "caged": r.caged, "bound_trivial": found.trivial, "bound_cells": r.cells,
        "bound_seconds": r.seconds, "bound_tolerance": r.tolerance_m, "bound_note": r.stopped,
    }  # fmt: skip


#: The note of a band frame's bound.
BAND_NOTE = "bands are not covered by the certified lower bound"


def bound_frames(scene: Scene, frames: dict[int, FrameInput], settings: AnalyzeSettings, escape: pd.DataFrame,
                 paths: pd.DataFrame, seconds: float, jobs: int) -> pd.DataFrame:  # fmt: skip
    """The escape table with the bound columns filled for `frames` (other frames keep theirs);
    a band's frames with none (`BAND_NOTE`)."""
    chosen = sorted(f for f in frames if (escape["frame"] == f).any())
    calls = []
    for f in chosen if not scene.is_band else ():
        upper, path = best_path(paths, escape, f)
        calls.append(
            delayed(bound_one)(scene, f, frames[f], settings, upper, path, seconds, settings.bound_cells)
        )
    results = Parallel(n_jobs=min(jobs, max(len(calls), 1)))(calls) if calls else []
    out = escape.copy()
    unset: dict[str, Any] = {"lower_bound": math.nan, "caged": False, "bound_trivial": False,
                             "bound_cells": 0, "bound_seconds": 0.0, "bound_tolerance": math.nan,
                             "bound_note": "not bounded"}  # fmt: skip
    if scene.is_band:
        results = [{**unset, "bound_note": BAND_NOTE}] * len(chosen)
    for column, value in unset.items():
        if column not in out:
            out[column] = value
    for f, values in zip(chosen, results):
        rows = out["frame"] == f
        for column, value in values.items():
            out.loc[rows, column] = value
    return out
