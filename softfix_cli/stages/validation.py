"""The analytic validation suite: scenes whose escape energy is known in closed form.

Each case pairs a static scene config under `scenes/validation/` with its truth, computed here
from the scene's own parameters (the derivations are in the configs' comments and below). A
correct upper bound is never below the truth by more than the collision tolerance allows: the
object may sink that deep into an edge, so the floor is truth − m g · tolerance (times a case's
geometric factor where a slanted contact lets it sink further). `validate` runs
the planners on every case through the ordinary simulate → analyze pipeline and scores them.

The analysis also proves each frame's certified lower bound L (`stages.bound`, analyze's default
budget), and `bound_verdict` checks it against the truth: L ≤ truth (for a finite truth, within
`BOUND_ROUNDING`; in theory L ≤ m g (H − τ) ≤ m g H on a cup, the bound being one for the
tolerance τ model, where the object may sink τ), L ≤ U (every run's upper bound), and a frame
proven caged only where the truth is +∞. On the caged case a cage proof that does not finish
within the budget (L finite) is no failure: the check is that no bound claims too much, not
how tight it is.

The cup cases rest on one fact: every chord of a sphere or capsule through its centre is at
least its smallest width w. While the centre is above a wall's footprint, the vertical chord
through it must clear the wall (or pass its opening), so the centre is at least w/2 above the
wall's top (or a notch's sill); at rest it is w/2 above the floor. The ring and the slotted lid
are derived in their configs (`ring_peg.yaml`, `box_slot.yaml`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..files import atomic_write_bytes
from ..planning.escape import frame_intervals
from ..planning.planners import COMPARED, DEFAULT, REGISTRY, planner_names
from ..runs.rundir import read_table, write_table
from ..scene.config import load_scene
from ..scene.specs import BandSpec, Scene
from .analyze import analyze_run
from .band_truths import capped_band_truth
from .simulate import simulate_scene

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes" / "validation"
#: How close each planner's mean estimate must come to a finite truth (relative).
TARGETS = {name: info.validation_target for name, info in REGISTRY.items()}
#: How far (J) a lower bound may lie above the truth or an upper bound: rounding only.
BOUND_ROUNDING = 1e-9


def _weight(scene: Scene) -> float:
    """m g of the object in N (from its asset parameters, or its URDF's masses; a band's mass)."""
    if isinstance(scene.object, BandSpec):
        return scene.object.mass * scene.gravity
    if scene.chain_object.urdf is not None:
        return urdf_mass(scene.chain_object.urdf) * scene.gravity
    return scene.chain_object.params["mass"] * scene.gravity


def _wall(scene: Scene) -> dict[str, float]:
    return scene.obstacles[0].params


def cup_truth(scene: Scene) -> float:
    """m g H: the centre passes w/2 above a wall's top, H above its rest height."""
    return _weight(scene) * _wall(scene)["wall_height"]


def notched_cup_truth(scene: Scene) -> float:
    """m g (H − d): the notch's sill is the lowest pass."""
    return _weight(scene) * (_wall(scene)["wall_height"] - _wall(scene)["notch_depth"])


def caged_truth(scene: Scene) -> float:
    """+inf: the object is enclosed; no escape path exists."""
    return math.inf


def ring_peg_truth(scene: Scene) -> float:
    """m g (r_k − r_p) / cos(π/n): lifting the ring (an n-gon of capsules) over the knob."""
    hook = _wall(scene)
    n = scene.chain_object.params.get("segments", 16)
    return _weight(scene) * (hook["knob_radius"] - hook["peg_radius"]) / math.cos(math.pi / n)


def ring_peg_sink(scene: Scene) -> float:
    """1/cos(π/n): the chords at the ring's top vertex lean π/n from horizontal, so a contact
    allowed to be t deep lets the ring hang t/cos(π/n) lower over the knob."""
    return 1.0 / math.cos(math.pi / scene.chain_object.params.get("segments", 16))


def slot_truth(scene: Scene) -> float:
    """m g (H + t): the box's lowest point must pass the lid's top face, and its centre is then at
    least half its smallest edge above it — as high above the lid as it rested above the floor."""
    lid = scene.obstacles[1].params
    return _weight(scene) * (_wall(scene)["wall_height"] + lid["thickness"])


def urdf_mass(path: str) -> float:
    """The total mass (kg) the `<mass>` elements of a URDF's links give."""
    root = ET.parse(path).getroot()
    return sum(float(m.get("value", "0")) for m in root.findall("link/inertial/mass"))


def box_top(collision: ET.Element) -> float:
    """The highest z (m, in the link frame) of a URDF `<collision>` box, turned by its origin's
    fixed-axis roll, pitch, yaw."""
    origin = collision.find("origin")
    box = collision.find("geometry/box")
    pose = {"xyz": "0 0 0", "rpy": "0 0 0", **(origin.attrib if origin is not None else {})}
    z = float(pose["xyz"].split()[2])
    roll, pitch, _ = [float(v) for v in pose["rpy"].split()]
    size = [float(v) for v in (box.get("size", "0 0 0") if box is not None else "0 0 0").split()]
    # The third row of R = Rz(yaw) Ry(pitch) Rx(roll): how each local axis rises.
    rise = (-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll))
    return z + sum(abs(r) * s / 2 for r, s in zip(rise, size))


def tray_truth(scene: Scene) -> float:
    """m g (z_top − z_floor): a sphere resting on the tray's floor passes over the lowest wall's
    highest edge with its centre r above it (derived in `sphere_tray.yaml`)."""
    tray = scene.obstacles[0]
    collisions = ET.parse(str(tray.urdf)).getroot().findall("link/collision")
    tops = sorted(box_top(c) for c in collisions)
    floor, rim = tops[0], min(tops[1:])  # the floor is the lowest box; the walls rise above it
    return _weight(scene) * (rim - floor)


def free_truth(scene: Scene) -> float:
    """0 J: the object slides off sideways at constant height."""
    return 0.0


@dataclass(frozen=True)
class ValidationCase:
    """A validation scene (`scenes/validation/<name>.yaml`) and its truth (J)."""

    name: str
    truth: Callable[[Scene], float]
    #: How far (m) the object can sink at the critical contact per m of collision tolerance.
    sink: Callable[[Scene], float] = lambda scene: 1.0
    #: The least energy (J) a correct upper bound may reach at collision tolerance τ (m), where
    #: the closed form gives it (a band's: its truth with the obstacles shrunk by τ); None: the
    #: truth less m g τ times `sink`.
    least: Callable[[Scene, float], float] | None = None

    @property
    def config(self) -> Path:
        return SCENES_DIR / f"{self.name}.yaml"

    def floor(self, scene: Scene, tolerance: float) -> float:
        """The least energy (J) a correct upper bound may reach at collision tolerance `tolerance`
        (m): `least`, or the truth less m g τ times `sink` (+inf for an infinite truth)."""
        truth = self.truth(scene)
        if not math.isfinite(truth):
            return math.inf
        if self.least is not None:
            return self.least(scene, tolerance)
        return truth - _weight(scene) * tolerance * self.sink(scene)


CASES: tuple[ValidationCase, ...] = (
    ValidationCase("sphere_cup", cup_truth),
    ValidationCase("sphere_notched_cup", notched_cup_truth),
    ValidationCase("sphere_box", caged_truth),
    ValidationCase("capsule_cup", cup_truth),
    ValidationCase("chain_plate", free_truth),
    ValidationCase("ring_peg", ring_peg_truth, ring_peg_sink),
    ValidationCase("box_slot", slot_truth),
    ValidationCase("sphere_tray", tray_truth),
    ValidationCase("band_capped_cylinder", capped_band_truth, least=capped_band_truth),
)


def time_within(trace: pd.DataFrame, target: float) -> float:
    """First time (s) the best bound of one run's trace is ≤ target (J); +inf if never."""
    hit = trace[trace["escape_energy"] <= target]
    return float(hit["time"].min()) if len(hit) else math.inf


def score(case: ValidationCase, scene: Scene, escape: pd.DataFrame, convergence: pd.DataFrame,
          tolerance: float, descent: bool = True) -> pd.DataFrame:  # fmt: skip
    """One row per planner: truth, estimate mean/std, relative error, times to 5 % and 1 %, and
    `ok`: within the planner's target (`TARGETS`) and never below the floor. `descent` says
    whether peak descent was on (it labels the rows). The scene's certified lower bound beside
    it: `lower_bound` (J: the highest L over the scene's frames — a static scene has one —,
    +inf when proven caged, NaN when none was made), `caged` (proven), and `bound_verdict`'s
    `bound_ok` and `bound_detail` against the truth and the planner's best upper bound."""
    truth = case.truth(scene)
    intervals = frame_intervals(escape)
    lowers = intervals["lower_bound"].to_numpy(dtype=float)
    lower = float(np.nanmax(lowers)) if (~np.isnan(lowers)).any() else math.nan
    caged = bool(intervals["caged"].any())
    note = "; ".join(dict.fromkeys(str(n) for n in intervals["note"]))
    weight = _weight(scene)
    floor = case.floor(scene, tolerance)
    rows = []
    for planner, g in escape.groupby("planner", sort=False):
        values = g["escape_energy"].to_numpy(dtype=float)
        finite = values[np.isfinite(values)]
        own = g["planner_energy"].to_numpy(dtype=float)
        mean = float(finite.mean()) if len(finite) == len(values) else math.inf
        hits: dict[str, list[float]] = {"5%": [], "1%": []}
        for run_no in g["run"]:
            trace = convergence[(convergence["planner"] == planner) & (convergence["run"] == run_no)]
            for label, frac in (("5%", 0.05), ("1%", 0.01)):
                # A truth of 0 J has no relative band: count lifting the object by 1 mm as "within".
                target = truth * (1 + frac) if truth > 0 else weight * 0.001
                hits[label].append(time_within(trace, target) if math.isfinite(truth) else math.nan)
        rows.append({
            "scene": case.name,
            "planner": planner,
            "descent": descent,
            "truth": truth,
            "estimate_mean": mean,
            "estimate_std": float(finite.std(ddof=0)) if len(finite) else math.nan,
            "runs": len(values),
            "found": int(len(finite)),
            "relative_error": (mean - truth) / truth if math.isfinite(truth) and truth > 0 else math.nan,
            # The planner's own paths only, before peak descent (and without the probe's).
            "planner_only_median": float(np.median(own)),
            "below_floor": bool(np.any(finite < floor - 1e-9)) if math.isfinite(truth) else False,
            "time_to_first_solution": float(np.nanmedian(g["time_to_first_solution"]))
            if g["found"].any() else math.inf,
            "time_to_5pct": float(np.median(hits["5%"])),
            "time_to_1pct": float(np.median(hits["1%"])),
            "ok": _ok(truth, mean, floor, finite, len(values), TARGETS.get(str(planner), 0.05), weight),
            "lower_bound": lower,
            "caged": caged,
            **dict(zip(("bound_ok", "bound_detail"),
                       bound_verdict(truth, lower, caged, float(values.min()) if len(values) else math.inf,
                                     note))),
        })  # fmt: skip
    return pd.DataFrame(rows)


def bound_verdict(truth: float, lower: float, caged: bool, upper: float, note: str = "") -> tuple[bool, str]:
    """Whether a scene's certified lower bound stands against its truth (J) and a planner's best
    upper bound U (J, +inf: none found), and what was checked (`note`: the bound's own, for a
    missing L). Fails (said in this order): a frame proven caged whose truth is finite; L > truth
    for a finite truth; L > U (each beyond `BOUND_ROUNDING`). Passes: a proven cage of a caged
    truth; a missing L (no bound made: nothing claimed); a finite L on a caged truth (the cage
    proof did not finish in its budget); L ≤ truth."""
    if caged:
        if math.isfinite(truth):
            return False, f"proven caged, but the truth is finite ({truth:.4g} J)"
        return True, "caged (proven)"
    if math.isnan(lower):
        return True, f"not bounded ({note})" if note else "not bounded"
    if math.isfinite(truth) and lower > truth + BOUND_ROUNDING:
        return False, f"L = {lower:.6g} J is above the truth {truth:.6g} J"
    if lower > upper + BOUND_ROUNDING:
        return False, f"L = {lower:.6g} J is above the upper bound U = {upper:.6g} J"
    if not math.isfinite(truth):
        return True, f"cage not proven within the budget (L = {lower:.4g} J)"
    return True, f"L = {lower:.4g} J ≤ truth"


def _ok(truth: float, mean: float, floor: float, finite: np.ndarray, runs: int, target: float,
        weight: float) -> bool:  # fmt: skip
    """Caged: every run +inf. Otherwise every run found a path, none is below the floor, and the
    mean is within `target` of the truth (for a truth of 0 J: within a lift of 1 mm)."""
    if not math.isfinite(truth):
        return len(finite) == 0
    band = truth * target if truth > 0 else weight * 0.001
    return len(finite) == runs and bool(np.all(finite >= floor - 1e-9)) and mean <= truth + band


def planners_of(spec: str | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The planners a `softfix validate --planner` value runs and those whose rows decide its exit
    status. Without a value it runs the paper's comparison (`COMPARED`: BIT* and the incremental
    baseline) but judges only the planner a user runs by default (`DEFAULT`): the baseline's rows
    stay in the table as the paper's comparison. A named planner, or `all`, is judged as run.
    ValueError for an unknown name."""
    if spec is None:
        return COMPARED, DEFAULT
    named = planner_names(spec)
    return named, named


def failures(table: pd.DataFrame, judged: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """The rows of a validation table that are not ok — the estimate (`ok`) or the lower bound
    (`bound_ok`; a table without it: ok) —, as 'scene/planner' ('… (no descent)' when peak
    descent was off; '… (lower bound: why)' when the bound fails): those of the `judged` planners,
    and those of the others."""
    bad: tuple[list[str], list[str]] = ([], [])
    bound_ok = table["bound_ok"].astype(bool) if "bound_ok" in table else pd.Series(True, index=table.index)
    r: Any
    for r, bound_fine in zip(table.itertuples(), bound_ok):
        if r.ok and bound_fine:
            continue
        why = "" if bound_fine else f" (lower bound: {r.bound_detail})"
        bad[0 if r.planner in judged else 1].append(
            f"{r.scene}/{r.planner}{'' if r.descent else ' (no descent)'}{why}"
        )
    return bad


def judgement(planners: tuple[str, ...], judged: tuple[str, ...]) -> str:
    """One sentence saying which planners' rows the exit status of `softfix validate` judges."""
    rest = [p for p in planners if p not in judged]
    text = f"The exit status judges the rows of {', '.join(judged)}"
    if not rest:
        return text + "."
    return (f"{text} (the default planner) only; {', '.join(rest)} is shown as the paper's comparison and "
            f"judged only when asked for (`--planner {rest[0]}` or `--planner all`).")  # fmt: skip


def validate(
    planners: tuple[str, ...],
    time_limit: float,
    runs: int,
    out: Path,
    jobs: int | None = None,
    cases: tuple[ValidationCase, ...] = CASES,
    seed: int = 0,
    on_case: Callable[[int, int, str], None] | None = None,
    descents: tuple[bool, ...] = (True, False),
    budget_states: int = 0,
    judged: tuple[str, ...] | None = None,
) -> pd.DataFrame:
    """Run every validation case, with peak descent on and/or off (`descents`), and write
    `validation.csv`, `.parquet` and `.md` to `out`; the Markdown says which planners' rows
    decide the exit status (`judged`, default: all of `planners`). `budget_states` (0: none) gives
    every run a work budget beside `time_limit` (see `AnalyzeSpec`).

    `on_case(k, n, name)` is called before case k of n starts (for progress messages).
    """
    tables = []
    for k, case in enumerate(cases):
        if on_case:
            on_case(k, len(cases), case.name)
        scene = load_scene(case.config)
        for descent in descents:
            run = simulate_scene(scene, out / (case.name if descent else f"{case.name}-no-descent"))
            escape = analyze_run(run, jobs=jobs, planners=planners, runs=runs, time_limit=time_limit,
                                 budget_states=budget_states, seed=seed, descent=descent)  # fmt: skip
            convergence, meta = read_table(run.convergence, "")
            tolerance = meta["settings"]["collision_tolerance"]
            tables.append(score(case, scene, escape, convergence, tolerance, descent))
    table = pd.concat(tables, ignore_index=True)
    judged = planners if judged is None else judged
    meta = {"time_limit": time_limit, "budget_states": budget_states, "runs": runs, "judged": list(judged)}
    write_table(table, out / "validation.parquet", meta)
    atomic_write_bytes(out / "validation.csv", table.to_csv(index=False).encode())
    atomic_write_bytes(
        out / "validation.md", markdown(table, time_limit, runs, budget_states, judged).encode()
    )
    return table


def _fmt(value: float, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "∞" if value > 0 else "−∞"
    return f"{value:.{digits}g}"


def _lower(row: Any) -> str:
    """A row's lower bound for the Markdown table (J; 'caged (proven)'; '–' when none was made)."""
    if getattr(row, "caged", False):
        return "caged (proven)"
    return _fmt(getattr(row, "lower_bound", math.nan))


def markdown(table: pd.DataFrame, time_limit: float, runs: int, budget_states: int = 0,
             judged: tuple[str, ...] | None = None) -> str:  # fmt: skip
    """The validation table as Markdown (energies in J, times in s, medians over runs), and which
    planners' rows the exit status judges (`judged`, default: every planner in the table)."""
    head = (
        "| scene | planner | descent | truth [J] | estimate [J] (mean ± std) | rel. error | found | "
        "first solution [s] | within 5 % [s] | within 1 % [s] | ok | planner alone [J] | lower bound [J] | "
        "bound ok |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|:---:|---:|---:|:---:|\n"
    )
    lines = []
    r: Any  # (a row's fields are the table's columns, which pandas-stubs cannot know)
    for r in table.itertuples():
        estimate = (
            "no escape found"
            if math.isinf(r.estimate_mean)
            else f"{r.estimate_mean:.4f} ± {r.estimate_std:.4f}"
        )
        rel = "–" if math.isnan(r.relative_error) else f"{100 * r.relative_error:+.2f} %"
        lines.append(
            f"| {r.scene} | {r.planner} | {'on' if r.descent else 'off'} | {_fmt(r.truth)} | {estimate} | "
            f"{rel} | {r.found}/{r.runs} | "
            f"{_fmt(r.time_to_first_solution, 3)} | {_fmt(r.time_to_5pct, 3)} | {_fmt(r.time_to_1pct, 3)} | "
            f"{'yes' if r.ok else 'NO'} | {_fmt(r.planner_only_median)} | {_lower(r)} | "
            f"{'yes' if getattr(r, 'bound_ok', True) else 'NO'} |"
        )
    each = f"{time_limit:g} s"
    if budget_states:
        each = f"{budget_states:,} states checked (at most {each})"
    note = (
        f"\n{runs} runs of {each} per scene, planner and descent setting (on: the full "
        "pipeline as `softfix analyze` runs it; off: `--no-descent`, the planner alone after the "
        "trivial-escape probe); times are medians over runs. 'planner alone' is the median best "
        "bound of the planner's own paths (∞: the planner never beat the probe's path). 'lower bound' "
        "is the scene's certified lower bound L (analyze's default budget; the same for every planner "
        "of a descent setting), 'bound ok' that L ≤ truth, L ≤ the planner's best upper bound, and that "
        "only a scene whose truth is ∞ is called caged (a cage not proven within the budget is ok). "
    )
    planners = tuple(str(p) for p in dict.fromkeys(table["planner"]))
    note += judgement(planners, planners if judged is None else judged) + "\n"
    return head + "\n".join(lines) + "\n" + note
