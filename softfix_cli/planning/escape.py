"""The escape table (`escape.parquet`): one row per (frame, planner, run), and its statistics."""

from __future__ import annotations

import math
from typing import SupportsInt, cast

import numpy as np
import pandas as pd

#: Standard deviations over runs are population ones (ddof = 0), over runs that found a path.
STD_DDOF = 0


def escape_stats(escape: pd.DataFrame) -> pd.DataFrame:
    """Escape energy statistics per (frame, planner) over runs.

    Columns: `frame`, `planner`, `time_limit` (s, NaN if the runs' budgets differ),
    `budget_states` (the work budget, states; 0: none; NaN if the runs' budgets differ), `runs`,
    `runs_found` (runs with a finite escape energy),
    `escape_energy_mean`, `escape_energy_std` (J, over finite values only; NaN when none is finite).
    """
    rows = []
    for key, group in escape.groupby(["frame", "planner"], sort=True):
        frame, planner = cast("tuple[SupportsInt, str]", key)  # (the stubs' keys are only Hashable)
        values = group["escape_energy"].to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        limits = sorted(set(group["time_limit"])) if "time_limit" in group.columns else []
        works = sorted(set(group["budget_states"].fillna(0))) if "budget_states" in group.columns else [0]
        rows.append({
            "frame": int(frame),
            "planner": str(planner),
            # The budget of the runs (one after `analyze`, which replaces a pair's rows as a whole).
            "time_limit": float(limits[0]) if len(limits) == 1 else math.nan,
            "budget_states": float(works[0]) if len(works) == 1 else math.nan,
            "runs": len(group),
            "runs_found": len(finite),
            "escape_energy_mean": float(finite.mean()) if len(finite) else math.nan,
            "escape_energy_std": float(finite.std(ddof=STD_DDOF)) if len(finite) > STD_DDOF
            else math.nan,
        })  # fmt: skip
    columns = ["frame", "planner", "time_limit", "budget_states", "runs", "runs_found", "escape_energy_mean",
               "escape_energy_std"]  # fmt: skip
    return pd.DataFrame(rows, columns=columns)
