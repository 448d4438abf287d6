"""The perturbation cross-check over the validation scenes → docs/perturb/validation.md.

For every closed-form validation scene: simulate, analyse with BIT* (the full pipeline), kick the
object with `softfix perturb` at multiples of the bound (absolute energies where the bound is
0 J or +inf), and set beside each other the truth, the bound, the smallest kick that escaped and
the cross-check's verdict; also whether every certified escape path rose at least the truth
minus m g × tolerance (a physical path can never beat the truth). Run: `make crosscheck`.
Knobs (environment): CROSSCHECK_TRIALS (20), CROSSCHECK_TIME_LIMIT (5 s), CROSSCHECK_OUT.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from pathlib import Path

import pandas as pd

from softfix_cli import __version__
from softfix_cli.perturb.crosscheck import escape_rates
from softfix_cli.perturb.perturb import perturb_run
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.specs import BandSpec
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES

ROOT = Path(__file__).resolve().parent.parent
OUT = Path(os.environ.get("CROSSCHECK_OUT", ROOT / "docs" / "perturb"))
RUNS = Path(os.environ.get("CROSSCHECK_RUNS", ROOT / "runs" / "crosscheck"))
TRIALS = int(os.environ.get("CROSSCHECK_TRIALS", "20"))
TIME_LIMIT = float(os.environ.get("CROSSCHECK_TIME_LIMIT", "5"))
#: Kick energies (J) where the bound gives no scale: caged (+inf) or free (0 J).
ABSOLUTE = [0.05, 0.2, 1.0, 5.0, 20.0]


def main() -> None:
    rows = []
    t_all = time.perf_counter()
    for case in CASES:
        t0 = time.perf_counter()
        scene = load_scene(case.config)
        if isinstance(scene.object, BandSpec) and scene.object.mass == 0:
            print(f"{case.name}: skipped (a band of mass 0 cannot be kicked)", file=sys.stderr)
            continue
        truth = case.truth(scene)
        run = simulate_scene(scene, RUNS / case.name)
        escape = analyze_run(run, planners=("bitstar",), runs=2, time_limit=TIME_LIMIT, jobs=2)
        bound = float(escape["escape_energy"].min())
        scaled = math.isfinite(bound) and bound > 0
        result = perturb_run(
            run, frames="0", energies=None if scaled else ABSOLUTE, trials=TRIALS, jobs=2, certify="all"
        )
        check = result.check.iloc[0]
        trials = result.trials
        certified = trials[trials["certified"].fillna(False).astype(bool)]
        margin = float(check["margin"])
        escaped = trials[trials["escaped"].astype(bool)]
        rates = escape_rates(trials)
        rows.append(
            {
                "scene": case.name,
                "truth [J]": truth,
                "bound [J]": bound,
                "kicks": len(trials),
                "escapes": len(escaped),
                "smallest escaping kick [J]": check["smallest_escape"],
                "kick ≥ truth − m g t": bool((escaped["energy"] >= truth - margin).all())
                if len(escaped)
                else True,
                "certified paths": len(certified),
                "their rise ≥ truth − m g t": bool((certified["certified_rise"] >= truth - margin).all()),
                "largest energy gain [J]": float(trials["energy_gain"].max()),
                "verdict": check["verdict"],
                "escape probability per level": ", ".join(
                    f"{e:.3g} J: {k}/{n}"
                    for e, k, n in zip(rates["energy"], rates["escapes"], rates["trials"])
                ),
                "seconds": round(time.perf_counter() - t0, 1),
            }
        )
        print(f"{case.name}: {rows[-1]['verdict']} ({rows[-1]['seconds']} s)", file=sys.stderr)
    table = pd.DataFrame(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    table.to_csv(OUT / "validation.csv", index=False)
    (OUT / "validation.md").write_text(markdown(table, time.perf_counter() - t_all))
    print((OUT / "validation.md").read_text())


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "∞" if value == math.inf else ("–" if math.isnan(value) else f"{value:.4g}")
    if isinstance(value, bool):
        return "yes" if value else "NO"
    return str(value)


def markdown(table: pd.DataFrame, seconds: float) -> str:
    """The table as Markdown, with how it was made."""
    head = "| " + " | ".join(table.columns) + " |\n|" + "---|" * len(table.columns) + "\n"
    body = "\n".join("| " + " | ".join(_cell(v) for v in row) + " |" for row in table.itertuples(index=False))
    absolute = ", ".join(f"{e:g}" for e in ABSOLUTE)
    how = (
        f"`make crosscheck` (benchmarks/crosscheck.py), softfix {__version__}, {platform.platform()}, "
        f"{os.cpu_count()} cores, {seconds:.0f} s in all. Per scene: BIT* (2 runs x {TIME_LIMIT:g} s, the "
        f"full pipeline) gives the bound; {TRIALS} random kicks per level (multiples 0.25...8 of the bound, "
        f"or {absolute} J where the bound is 0 J or inf), held obstacles, 1 ms steps, at most 3 s each. "
        "'kick ≥ truth − m g t': every kick that escaped carried at least the truth (energy "
        "conservation; t the collision tolerance). 'their rise': every escape trajectory that certified "
        "as an escape path (`--certify all`) rose at least that much (no physical path beats the truth). "
        "'largest energy gain': the most that kinetic plus potential energy ever exceeded what the "
        "object had after its kick, over all trials (> 0: the simulation added energy). A validation "
        "band of mass 0 (band_capped_cylinder) is left out: it holds no kinetic energy to kick."
    )
    return f"# Perturbation cross-check on the validation scenes\n\n{how}\n\n{head}{body}\n"


if __name__ == "__main__":
    main()
