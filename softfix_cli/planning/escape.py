"""The escape table (`escape.parquet`): one row per (frame, planner, run), and its statistics.

`escape_stats`: the escape energy (an upper bound, J) per frame and planner over runs;
`frame_intervals`: per frame, the certified lower bound L beside the best upper bound U (J).
"""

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


#: A frame's state as `frame_intervals` names it.
BOUNDED = "bounded"
CAGED = "caged (proven)"
NONE_FOUND = "no escape found"
TRIVIAL = "trivial"
NOT_BOUNDED = "not bounded"


def frame_intervals(escape: pd.DataFrame) -> pd.DataFrame:
    """Each frame's interval L ≤ escape energy ≤ U, one row per frame of the escape table.

    Columns: `frame`; `lower_bound` (J: the certified lower bound L, +inf for a frame proven
    caged, NaN where none was made — and for every frame of a table written before bounds, or
    with `--no-bound`); `upper_bound` (J: U, the lowest `escape_energy` over all the frame's
    runs, +inf when none found a path); `gap` ((U − L) / U: 0 when U = L, a proven cage
    included; NaN where L or U is missing or infinite, or U = 0 J < L, which cannot happen);
    `caged` (proven: no escape path exists in the model); `trivial` (an articulated object's
    base-only bound, which could only be 0 J); `note` (the bound's `bound_note`: why there is
    none, or where the search stopped); and `state`, the first that holds of `caged (proven)`,
    `no escape found` (U = +inf, not a cage: L may still be finite), `not bounded` (no L),
    `trivial`, and `bounded`.
    """
    rows = []
    for key, group in escape.groupby("frame", sort=True):
        energies = group["escape_energy"].to_numpy(dtype=float)
        upper = float(energies.min()) if len(energies) else math.inf
        first = group.iloc[0]  # (the bound columns are the same on every row of a frame)
        lower = float(first.get("lower_bound", math.nan))
        caged, trivial = _flag(first.get("caged")), _flag(first.get("bound_trivial"))
        note = first.get("bound_note")
        note = NOT_BOUNDED if _missing(note) else str(note)
        if caged:
            state = CAGED
        elif not math.isfinite(upper):
            state = NONE_FOUND
        elif math.isnan(lower):
            state = NOT_BOUNDED
        else:
            state = TRIVIAL if trivial else BOUNDED
        rows.append({
            "frame": int(cast(SupportsInt, key)),
            "lower_bound": lower,
            "upper_bound": upper,
            "gap": interval_gap(lower, upper),
            "caged": caged,
            "trivial": trivial,
            "note": note,
            "state": state,
        })  # fmt: skip
    columns = ["frame", "lower_bound", "upper_bound", "gap", "caged", "trivial", "note", "state"]
    return pd.DataFrame(rows, columns=columns)


def interval_gap(lower: float, upper: float) -> float:
    """(U − L) / U, the interval's width relative to its upper end (J / J): 0 when U = L (a proven
    cage, L = U = +inf, included); NaN when either end is missing (NaN) or infinite, or U ≤ 0 J."""
    if lower == upper:
        return 0.0
    if not (math.isfinite(lower) and math.isfinite(upper)) or upper <= 0:
        return math.nan
    return (upper - lower) / upper


def _missing(value: object) -> bool:
    """Whether a cell holds nothing (None or NaN: a row the bound stage never filled)."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def _flag(value: object) -> bool:
    """A boolean cell (False when missing: bool(NaN) would be True)."""
    return False if _missing(value) else bool(value)
