"""The perturbation cross-check: do the trials agree with the stored escape-energy bound?

Energy is conserved or dissipated: an object at rest in ξ_s that is given kinetic energy k and
then reaches the goal region has moved along a path whose potential energy never rose more than
k above E(ξ_s). So a kick of k that escapes — in a trial that kept to energy conservation
(`physical`) — shows the escape energy is at most k, and a bound B above it means the planners
missed a better path; a kick that does not escape proves nothing. An escape trajectory that
certifies as an escape path is a proof by its own peak rise, whatever the simulation did. Per
frame: 'violation' when such a proof rises less than B − m g · tolerance (the depth a planner's
path may sink into an obstacle), 'suspect' when a physical kick below that line escaped but its
trajectory is no such path (it sank in or tunnelled: a simulation artefact, or a miss), else
'consistent' or 'no escape'.
"""

from __future__ import annotations

import math
from typing import Any, SupportsInt, cast

import pandas as pd

#: A trial keeps to energy conservation while its energy never rose more than this share of
#: the kick (plus m g · tolerance) above what the object had after the kick.
ENERGY_GAIN_SHARE = 0.01


def frame_bounds(escape: pd.DataFrame | None) -> dict[int, float]:
    """Each analysed frame's best escape-energy bound (J): the least over planners and runs
    (+inf: no run found a path)."""
    if escape is None or escape.empty:
        return {}
    values = escape.groupby("frame")["escape_energy"].min()
    return {int(cast("SupportsInt", f)): float(v) for f, v in values.items()}


def physical(trials: pd.DataFrame, weight: float, tolerance: float) -> pd.Series:
    """Per trial: did the simulation keep to energy conservation — kinetic plus potential energy
    never more than `ENERGY_GAIN_SHARE` of the kick plus m g · tolerance above what the object had
    after it? (Stiff springs and joint-limit or contact corrections can add energy.)"""
    if "energy_gain" not in trials.columns:
        return pd.Series(True, index=trials.index)
    allowance = ENERGY_GAIN_SHARE * trials["energy"] + weight * tolerance
    kept: pd.Series = trials["energy_gain"] <= allowance
    return kept


def cross_check(
    trials: pd.DataFrame, bounds: dict[int, float], weight: float, tolerance: float
) -> pd.DataFrame:
    """One row per frame of `trials`: the frame's bound B (J; NaN: not analysed), the smallest
    kick that escaped (J) in a trial that kept to energy conservation (`physical`), with its
    trial and seed, how many trials did not (`unphysical`), and the `verdict`: 'violation' (an
    escape trajectory certified as an escape path rising less than B − m g · tolerance),
    'suspect' (a kick below that line escaped, but its trajectory is no such path), 'consistent',
    'no escape' (no kick escaped: proves nothing), 'not analysed' or 'not checked' (obstacles
    following their script do work)."""
    rows = []
    margin = weight * tolerance
    for number, group in trials.groupby("frame", sort=True):
        frame = int(cast("SupportsInt", number))
        bound = bounds.get(frame, math.nan)
        kept = physical(group, weight, tolerance)
        escaped = group[group["escaped"].astype(bool) & kept].sort_values(["energy", "trial"])
        escapes = int(group["escaped"].astype(bool).sum())
        row: dict[str, Any] = {"frame": frame, "bound": bound, "margin": margin, "trials": len(group),
                               "escapes": escapes, "unphysical": int((~kept).sum()),
                               "certified_rise": math.nan}  # fmt: skip
        line = bound - margin
        proofs = group[group["certified"].fillna(False).astype(bool)]
        proofs = proofs[proofs["certified_rise"] < line].sort_values(["certified_rise", "trial"])
        below = escaped[escaped["energy"] < line] if not math.isnan(bound) else escaped.iloc[:0]
        first: dict[Any, Any] | None = escaped.iloc[0].to_dict() if len(escaped) else None
        if (group["obstacles"] == "script").any():
            verdict, detail = "not checked", "the obstacles followed their script (they do work)"
        elif first is None and not len(proofs):
            verdict, detail = "no escape", "no kick escaped (this proves nothing)"
        elif math.isnan(bound):
            verdict, detail = "not analysed", "no escape energy stored for this frame"
        elif len(proofs):
            first = proofs.iloc[0].to_dict()
            row["certified_rise"] = rise = float(first["certified_rise"])
            verdict = "violation"
            detail = (f"a kick of {first['energy']:.4g} J escaped along a collision-free path with a peak "
                      f"rise of {rise:.4g} J: the bound {bound:.4g} J is not tight")  # fmt: skip
        elif len(below):
            first = below.iloc[0].to_dict()
            verdict = "suspect"
            why = first["certificate"] or "it was not checked"
            detail = (f"a kick of {first['energy']:.4g} J escaped, below {line:.4g} J, but its trajectory "
                      f"is no escape path below the bound: {why}")  # fmt: skip
        elif first is None:
            verdict, detail = "no escape", "no kick escaped in a trial that kept to energy conservation"
        else:
            verdict = "consistent"
            detail = (f"every escape needed >= {first['energy']:.4g} J (bound {bound:.4g} J, margin "
                      f"{margin:.3g} J)")  # fmt: skip
        rows.append({**row, **_named(first), "verdict": verdict, "detail": detail})
    return pd.DataFrame(rows)


def _named(trial: dict[Any, Any] | None) -> dict[str, Any]:
    """The cross-check's columns naming one trial (so it can be replayed): its kick energy (J),
    level, trial number and seed (NaN and -1 without one)."""
    if trial is None:
        return {"smallest_escape": math.nan, "level": -1, "trial": -1, "seed": -1}
    return {"smallest_escape": float(trial["energy"]), "level": int(trial["level"]),
            "trial": int(trial["trial"]), "seed": int(trial["seed"])}  # fmt: skip


def escape_rates(trials: pd.DataFrame) -> pd.DataFrame:
    """Per (frame, level): energy (J), relative, trials, escapes and the escape probability."""
    grouped = trials.groupby(["frame", "level"], sort=True)
    table = grouped.agg(
        energy=("energy", "first"),
        relative=("relative", "first"),
        trials=("trial", "size"),
        escapes=("escaped", "sum"),
    ).reset_index()
    table["probability"] = table["escapes"] / table["trials"]
    return table
