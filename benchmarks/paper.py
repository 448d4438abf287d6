"""The paper's evaluation, at its scale, with softfix's planners: `make paper` → docs/paper/.

Parts (each through the ordinary pipeline: simulate → analyze → figures):
1. The ring-hook, capsules and meshes: 100 frames of the drop, 5 runs per frame and planner,
   both planners — energy curves (Fig. 1 top) and BIT* against the baseline per frame (Fig. 2
   left). Runs are warm-started from the same run's previous frame and end when their bound
   has stalled (see docs/paper.md and docs/method.md, "Budgets").
2. Convergence at the frame about 1/5 into the drop where the ring hangs on the hook: 10 fresh
   runs per planner of `CONVERGE_SECONDS` s, median and 10–90 % band of the best bound over time,
   and a long reference run per planner (Fig. 2 right).
3. The fish falling into the bowl (Fig. 1 bottom) and the starfish in the closing gripper.
4. Accuracy: long reference runs at a few hanging frames of each ring-hook against the paper
   run's per-frame results there, and at the same frames the certified lower bound L
   (`stages.bound.bound_one`, `BOUND_SECONDS` s each; the meshed ring-hook's at the first
   `MESH_BOUND_FRAMES` of them) against the upper bound U: the gap (U − L) / U.
5. The authors' later scenes (issue 35: bands on an hourglass and behind an ear, a handle loop on
   a hook, a snap lock, a cube between two grippers, a starfish into a hand over a bowl):
   `LATER_FRAMES` frames of each scene's own simulation, one run per frame and planner of at most
   `LATER_SECONDS` s, their energy curves and a line each beside the scene's hand estimate.
6. docs/paper/summary.md: the paper's claims beside what softfix measured, wall times, settings,
   versions and the machine.

PAPER_SCALE (default 1: the paper's scale) shrinks frames, runs and budgets for a quick look;
PAPER_OUT (default docs/paper) and PAPER_RUNS (default runs/paper) move the outputs. PAPER_STATES
gives every task a work budget (states checked per run, the same on any machine: see
`softfix_cli.planning.clock`), and the convergence and reference runs as many more as their
seconds are more; the time limits are then PAPER_TIME_CAP (default 5) times longer, only as caps,
and the convergence figure's axis is the states checked. (Under a work budget a stall given in s
counts states at `clock.NOMINAL_STATES_PER_S`: with PAPER_STATES = 40000, 4 s at that rate, each
stall is the same share of a run's budget as it is of 4 s.)

The lower bound: PAPER_BOUND_SECONDS (default 5 s) per checked frame, two frames at a time; the
per-frame analyses prove none (PAPER_FRAME_BOUND, default 0 s: analyze's own default of 2 s on every
frame would add some 4 min on two cores — about 230 frames with a path — and push `make paper` past
20 min).
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from softfix_cli import __version__  # noqa: E402
from softfix_cli.planning.clock import NOMINAL_STATES_PER_S  # noqa: E402
from softfix_cli.planning.escape import escape_stats  # noqa: E402
from softfix_cli.planning.run import STEADY_STALL_SHARE  # noqa: E402
from softfix_cli.report.figures import plot_energy_curves  # noqa: E402
from softfix_cli.runs.rundir import RunDir, read_frames, read_table  # noqa: E402
from softfix_cli.runs.tasks import AnalyzeSettings, frame_inputs  # noqa: E402
from softfix_cli.scene.config import load_scene  # noqa: E402
from softfix_cli.scene.frames import frame_configurations, frame_obstacles  # noqa: E402
from softfix_cli.stages.analyze import analyze_run  # noqa: E402
from softfix_cli.stages.bound import best_path, bound_one  # noqa: E402
from softfix_cli.stages.simulate import simulate_scene  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import references as stored  # noqa: E402
from bench import Start  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCALE = float(os.environ.get("PAPER_SCALE", "1"))
OUT = Path(os.environ.get("PAPER_OUT", ROOT / "docs" / "paper"))
RUNS = Path(os.environ.get("PAPER_RUNS", ROOT / "runs" / "paper"))
PLANNERS = ("bitstar", "incremental")
LABEL = {"bitstar": "BIT* (softfix)", "incremental": "incremental RRT (baseline)"}
COLOUR = {"bitstar": "tab:blue", "incremental": "tab:orange"}

FRAMES = max(5, round(100 * SCALE))
RUNS_PER_FRAME = max(2, round(5 * SCALE))
TIME_LIMIT = 4.0  # s per run: the most a run may take
# s: a run ends once its bound has not improved (by 0.1 %) for this long. BIT* refines its own
# kept path, so its bound stalls for good sooner; the baseline improves in RRT rounds that start
# afresh, with longer gaps between improvements. Measured on 30 ring-hook frames x 5 runs: with
# 0.4 s instead of 1 s BIT* took 39 % less time for the same bounds (+0.05 %); the baseline ended up
# to 1.5 % above a 60 s reference on the meshed ring-hook with 0.4 s.
STALL = {"bitstar": 0.4, "incremental": 1.0}
# Scenes analysed without a stall: every run of both planners has its whole time limit. In the
# closing gripper the landscape changes from frame to frame, so a warm start rarely holds and the
# stall only cuts runs short — unequally: cold runs at the paper's frame 3 (10 seeds) ended at
# 0.0101 J with BIT*'s 0.4 s stall and at 0.0029 J (median) without it, the baseline's at
# 0.0083 J with its 1 s stall and 0.0059 J without. The fish: with the stall, BIT*'s runs on the
# settled fish (frames 16–23) ended after 3,900–7,600 states (a steady warm start's stall is 1,600
# states under the work budget), about two of its batches there (~3,700 states each): the plateau
# was what frame 15's runs had found, carried on, and its 5 runs spread 22–32 % per frame (the
# baseline's 2.4–3.9 %; `make paper` of 2026-12-21, 12:23 UTC).
FULL_BUDGET = ("starfish_gripper", "fish_bowl")
CONVERGE_RUNS = max(3, round(10 * SCALE))
CONVERGE_SECONDS = 10.0 * max(SCALE, 0.3)
# The checked frames' references are stored (benchmarks/references.py, `make references`) for
# PAPER_SCALE = 1; at another scale the frames differ, and a frame's reference is the lowest of one
# BIT* run of these seconds and every run at that frame (said as "own runs" in the summary).
REFERENCE_SECONDS = 30.0 * max(SCALE, 0.5)
CONVERGE_REFERENCE_SECONDS = 60.0 * max(SCALE, 0.25)
CHECKED_FRAMES = 4  # hanging frames of each ring-hook checked against a reference
#: The certified lower bound's time (s) per checked frame, and per frame of the ordinary analyses (0: none).
BOUND_SECONDS = float(os.environ.get("PAPER_BOUND_SECONDS", "5"))
FRAME_BOUND = float(os.environ.get("PAPER_FRAME_BOUND", "0"))

#: A work budget per task (states; 0: none, the time limits alone decide), and the time limits' factor
#: under one (a cap, not the budget).
WORK = int(os.environ.get("PAPER_STATES", "0"))
TIME_CAP = float(os.environ.get("PAPER_TIME_CAP", "5")) if WORK else 1.0


def budget(seconds: float) -> dict[str, Any]:
    """The `analyze_run` budget of runs meant to take `seconds` s: that time limit, or with
    PAPER_STATES a work budget as much larger than a task's as `seconds` is than `TIME_LIMIT`."""
    if not WORK:
        return {"time_limit": seconds}
    return {"time_limit": seconds * TIME_CAP, "budget_states": round(WORK * seconds / TIME_LIMIT)}


def budget_text(seconds: float) -> str:
    """A budget as the summary says it: '4 s', or 'N states (at most 20 s)'."""
    b = budget(seconds)
    return f"{seconds:g} s" if not WORK else f"{b['budget_states']:,} states (at most {b['time_limit']:g} s)"


SCENES = {
    "ring_hook": ("configs/ring_hook.yaml", FRAMES, None),
    "ring_hook_mesh": ("configs/ring_hook_mesh.yaml", FRAMES, None),
    "fish_bowl": ("configs/fish_bowl.yaml", max(5, round(24 * SCALE)), 1.1),
    "starfish_gripper": ("configs/starfish_gripper.yaml", max(5, round(23 * SCALE)), None),
}


#: The authors' later scenes (part 5): config, and the hand estimate the summary shows beside it
#: (the band scenes' from `stages.band_truths`, the others' from their configs' headers).
LATER = {
    "band_hourglass": "configs/band_hourglass.yaml",
    "band_mask_ear": "configs/band_mask_ear.yaml",
    "band_handle_hook": "configs/band_handle_hook.yaml",
    "snap_lock": "configs/snap_lock.yaml",
    "cube_two_grippers": "configs/cube_two_grippers.yaml",
    "starfish_hand_bowl": "configs/starfish_hand_bowl.yaml",
}
LATER_ESTIMATES = {
    "snap_lock": "0.041–0.046 J (springs at θ* = 0.208 rad, ± the lift)",
    "cube_two_grippers": "0 J while B's fingers are spread, then caged",
    "starfish_hand_bowl": "0.039 J open (over the bowl's rim); 0.105 J lifted out of the upright fingers",
}
LATER_FRAMES = max(3, round(6 * SCALE))
LATER_SECONDS = 3.0
#: The band scenes are static (their configured start, one frame): a longer run for it (the mask's
#: band needs some 60,000 states to find its first escape).
LATER_BAND_SECONDS = 8.0
#: The meshed ring-hook's lower bounds at only this many of its checked frames: each costs some 12 s
#: of set-up (`bounds` model error per frame), and L = 0 J there (benchmarks/RESULTS.md) — the
#: time goes to part 5.
MESH_BOUND_FRAMES = 2


def later_estimate(name: str, scene: Any) -> str:
    """The hand estimate of a later scene, as the summary shows it."""
    from softfix_cli.stages import band_truths

    if name == "band_hourglass":
        return f"{band_truths.hourglass_estimate(scene)['escape']:.4f} J (over the lower rim)"
    if name == "band_mask_ear":
        return f"{band_truths.mask_ear_estimate(scene):.4f} J (off the pinna's back edge)"
    if name == "band_handle_hook":
        return f"{band_truths.handle_hook_estimate(scene):.4f} J (lifted over the tip)"
    return LATER_ESTIMATES[name]


def later_scene(name: str) -> dict[str, Any]:
    """Part 5 for one scene: simulate `LATER_FRAMES` frames, analyse each with both planners (one
    run, at most `LATER_SECONDS` s, stalls as part 1), draw the energy curves."""
    scene = load_scene(ROOT / LATER[name])
    run = simulate_scene(replace(scene, simulate=replace(scene.simulate, frames=LATER_FRAMES)), RUNS / name)
    seconds = LATER_BAND_SECONDS if scene.is_band and scene.simulate.duration == 0 else LATER_SECONDS
    escape = analyze_run(run, planners=PLANNERS, runs=1, warm_start=True, stall=0.0, planner_stall=STALL,
                         bound_time=FRAME_BOUND, **budget(seconds))  # fmt: skip
    frames, _, _ = read_frames(run)
    plot_energy_curves(
        frames, escape, OUT / f"{name}_energy_curves.png", title=f"{name} (softfix {__version__})"
    )
    best = escape[escape["found"]].groupby("frame")["escape_energy"].min()
    first, last = int(frames["frame"].iloc[0]), int(frames["frame"].iloc[-1])
    bound = float(best.get(last, math.inf))
    picture(scene, frames, last, OUT / f"{name}_last_frame.png",
            f"{name}, t = {float(frames['time'].iloc[-1]):.2f} s: {_j(bound)}"
            + (" J" if math.isfinite(bound) else ""))  # fmt: skip
    return {
        "kind": "band" if scene.is_band else "rigid links",
        "frames": int(len(frames)),
        "first_J": float(best.get(first, math.inf)),
        "last_J": float(best.get(last, math.inf)),
        "estimate": later_estimate(name, scene),
        "paths_found": int(escape["found"].sum()),
        "tasks": int(len(escape)),
    }


def picture(scene: Any, frames: pd.DataFrame, frame: int, path: Path, caption: str) -> None:
    """A labelled picture of `frame` (the object at its recorded configuration, the obstacles where
    they were; a band drawn as a tube), PNG at `path`."""
    from softfix_cli.report.render import auto_camera, labelled, png_bytes, render
    from softfix_cli.runs.tasks import scene_world

    world = scene_world(scene, scene.analyze.collision_tolerance)
    frame_input = frame_inputs(frames, scene)[frame]
    if frame_input.obstacles is not None:
        world.set_obstacles(frame_input.obstacles)
    image = render(world, frame_input.start, auto_camera(world, scene.camera))
    path.write_bytes(png_bytes(labelled(image, caption)))


def later_sheet(names: list[str], path: Path) -> None:
    """The later scenes' last-frame pictures on one sheet (the README's figure of them)."""
    from PIL import Image

    from softfix_cli.report.render import contact_sheet, png_bytes

    images = [np.asarray(Image.open(OUT / f"{name}_last_frame.png").convert("RGB")) for name in names]
    path.write_bytes(png_bytes(contact_sheet(images, columns=3)))


def log(message: str) -> None:
    print(f"paper: {message}", file=sys.stderr, flush=True)


def simulate(name: str, root: Path = RUNS) -> RunDir:
    """The scene `name` simulated at the paper's frame count into `root / name`."""
    config, frames, duration = SCENES[name]
    scene = load_scene(ROOT / config)
    sim = replace(scene.simulate, frames=frames, **({"duration": duration} if duration else {}))
    return simulate_scene(replace(scene, simulate=sim), root / name)


def analyse(name: str, run: RunDir) -> pd.DataFrame:
    """Every frame, both planners (each with its own stall, none in `FULL_BUDGET`'s scenes),
    warm-started; the escape table. One analysis for both, so that each frame's wave holds all
    2 × runs tasks and no worker idles at the end of a wave (as it did with one analysis per
    planner: 5 tasks on 2 workers)."""
    stall = {p: 0.0 for p in STALL} if name in FULL_BUDGET else STALL
    return analyze_run(run, planners=PLANNERS, runs=RUNS_PER_FRAME, warm_start=True, stall=0.0,
                       planner_stall=stall, bound_time=FRAME_BOUND, **budget(TIME_LIMIT))  # fmt: skip


def per_frame(escape: pd.DataFrame) -> pd.DataFrame:
    """Mean, std and runs found per (frame, planner)."""
    return escape_stats(escape).pivot(index="frame", columns="planner")


def plot_bitstar_vs_baseline(stats: pd.DataFrame, path: Path, title: str) -> None:
    """Fig. 2 left: BIT*'s mean escape energy against the baseline's, one point per frame."""
    fig, ax = plt.subplots(figsize=(5.2, 5.0), layout="constrained")
    x = stats["escape_energy_mean"]["incremental"].to_numpy(float)
    y = stats["escape_energy_mean"]["bitstar"].to_numpy(float)
    xe = stats["escape_energy_std"]["incremental"].to_numpy(float)
    ye = stats["escape_energy_std"]["bitstar"].to_numpy(float)
    ok = np.isfinite(x) & np.isfinite(y)
    ax.errorbar(x[ok], y[ok], xerr=np.nan_to_num(xe[ok]), yerr=np.nan_to_num(ye[ok]), fmt="o", ms=3,
                alpha=0.7, color="tab:blue", ecolor="0.7")  # fmt: skip
    top = max(float(np.nanmax(np.r_[x[ok], y[ok]])) if ok.any() else 1.0, 1e-3) * 1.05
    ax.plot([0, top], [0, top], "k--", lw=1, label="equal")
    ax.set(xlim=(0, top), ylim=(0, top), xlabel="baseline escape energy [J] (mean over runs)",
           ylabel="BIT* escape energy [J] (mean over runs)", title=title)  # fmt: skip
    ax.legend(loc="upper left")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def frames_copy(source: RunDir, name: str) -> RunDir:
    """A fresh run directory `RUNS/name` holding only `source`'s frames (for extra analyses)."""
    run = RunDir(RUNS / name)
    if run.path.exists():
        shutil.rmtree(run.path)
    run.path.mkdir(parents=True)
    shutil.copy2(source.frames, run.frames)
    return run


def convergence_runs(source: RunDir, frame: int, name: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Fresh runs (no warm start, no stall) at one frame: the convergence table and the escape table."""
    run = frames_copy(source, f"{name}_convergence")
    escape = analyze_run(run, frames=str(frame), planners=PLANNERS, runs=CONVERGE_RUNS,
                         bound_time=FRAME_BOUND, **budget(CONVERGE_SECONDS))  # fmt: skip
    conv, _ = read_table(run.convergence, "")
    return conv, escape


def references(source: RunDir, name: str, frames: list[int], also: pd.DataFrame,
               seconds: float) -> pd.DataFrame:  # fmt: skip
    """The reference at each of `frames` (J) and where it comes from: the stored one
    (benchmarks/references.json, `make references`: long runs of both planners that no table judges)
    where it applies to the frame; otherwise — at another PAPER_SCALE — the lowest of one BIT* run of
    `seconds` s (descent on) and every run of `also` at that frame, said as "own runs". Also how
    many runs of `also` at the frame ended below it."""
    table, scene, _ = read_frames(source)
    obstacles = frame_obstacles(table, len(scene.obstacles))
    configs = frame_configurations(table)
    rows, missing = {}, []
    for frame in frames:
        start = Start(scene, configs[frame], obstacles[frame] if obstacles else None)
        value = stored.lookup(f"paper/{name}/{frame}", start)
        if value is None:
            missing.append(frame)
        else:
            rows[frame] = (value, "stored")
    if missing:
        run = frames_copy(source, f"{name}_reference")
        spec = ",".join(str(f) for f in missing)
        own = analyze_run(run, frames=spec, planners=("bitstar",), runs=1, seed=7, bound_time=FRAME_BOUND,
                          **budget(seconds))  # fmt: skip
        own = pd.concat([own, also[also["frame"].isin(missing)]], ignore_index=True)
        for frame, value in own.groupby("frame")["escape_energy"].min().items():
            rows[int(frame)] = (float(value), "own runs")
    out = pd.DataFrame([(f, v, src) for f, (v, src) in sorted(rows.items())],
                       columns=["frame", "reference_J", "source"]).set_index("frame")  # fmt: skip
    at = also[also["frame"].isin(frames)]
    floor = out["reference_J"] * (1 - 1e-9)
    below = [at[at["frame"] == f]["escape_energy"] < floor[f] for f in out.index]
    out["runs_below"] = [int(b.sum()) for b in below]
    return out


def lower_bounds(source: RunDir, escape: pd.DataFrame, reference: pd.DataFrame,
                 seconds: float = BOUND_SECONDS) -> list[dict[str, Any]]:  # fmt: skip
    """Per frame of `reference` (`references`): the certified lower bound L (J) within `seconds` s,
    given the frame's best run of `escape` (its bound and path, for tol′: `stages.bound.best_path`),
    and U = the lower of that run's bound and the reference (J); the gap (U − L) / U, and where the
    search stopped. Two frames at a time."""
    from joblib import Parallel, delayed

    table, scene, _ = read_frames(source)
    inputs = frame_inputs(table, scene)
    settings = AnalyzeSettings.from_scene(scene)
    paths, _ = read_table(source.paths, "escape paths")
    frames = [int(f) for f in reference.index]
    best = {f: best_path(paths, escape, f) for f in frames}
    cells = settings.bound_cells
    found = Parallel(n_jobs=min(2, len(frames)))(
        delayed(bound_one)(scene, f, inputs[f], settings, *best[f], seconds, cells) for f in frames
    )
    rows = []
    for f, bound in zip(frames, found):
        upper = min(best[f][0], float(reference.loc[f, "reference_J"]))
        low = float(bound["lower_bound"])
        rows.append({"frame": f, "lower_J": low, "upper_J": upper, "run_upper_J": best[f][0],
                     "gap": (upper - low) / upper if upper > 0 and math.isfinite(upper) else math.nan,
                     "caged": bool(bound["caged"]), "cells": int(bound["bound_cells"]),
                     "seconds": float(bound["bound_seconds"]), "tolerance_m": float(bound["bound_tolerance"]),
                     "stopped": str(bound["bound_note"])})  # fmt: skip
    return rows


def plot_convergence_band(conv: pd.DataFrame, escape: pd.DataFrame, reference: float, path: Path,
                          title: str) -> dict[str, dict[str, float]]:  # fmt: skip
    """Fig. 2 right: median and 10–90 % band of the best bound over time (under PAPER_STATES: over
    the states checked) per planner; returns per planner the median time (s, or states) to within
    5 % and 1 % of the reference."""
    fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    axis = "states" if WORK else "time"
    grid = np.linspace(0.0, budget(CONVERGE_SECONDS).get("budget_states", CONVERGE_SECONDS), 400)
    times: dict[str, dict[str, float]] = {}
    for planner in PLANNERS:
        curves, to5, to1 = [], [], []
        for run in sorted(escape.loc[escape["planner"] == planner, "run"]):
            rows = conv[(conv["planner"] == planner) & (conv["run"] == run)].sort_values(axis)
            t, e = rows[axis].to_numpy(float), rows["escape_energy"].to_numpy(float)
            idx = np.searchsorted(t, grid, side="right") - 1
            curve = np.where(idx >= 0, e[np.clip(idx, 0, None)] if len(e) else np.inf, np.inf)
            curves.append(curve)
            to5.append(next((a for a, b in zip(t, e) if b <= reference * 1.05), math.inf))
            to1.append(next((a for a, b in zip(t, e) if b <= reference * 1.01), math.inf))
        arr = np.array(curves)
        with np.errstate(invalid="ignore"):  # (+inf before a run's first bound)
            med = np.median(arr, axis=0)
            lo, hi = np.percentile(arr, 10, axis=0), np.percentile(arr, 90, axis=0)
        ax.plot(grid, np.where(np.isfinite(med), med, np.nan), color=COLOUR[planner], label=LABEL[planner])
        ax.fill_between(grid, np.where(np.isfinite(lo), lo, np.nan), np.where(np.isfinite(hi), hi, np.nan),
                        color=COLOUR[planner], alpha=0.2, lw=0)  # fmt: skip
        times[planner] = {
            "within_5_percent_s": float(np.median(to5)),
            "within_1_percent_s": float(np.median(to1)),
            "final_median_J": float(np.median(arr[:, -1])),
        }
    ax.axhline(reference, color="k", ls="--", lw=1, label=f"reference {reference:.4f} J")
    finite = np.isfinite(conv["escape_energy"].to_numpy(float))
    top = float(np.percentile(conv["escape_energy"].to_numpy(float)[finite], 95)) if finite.any() else 1.0
    ax.set(xlabel="states checked" if WORK else "time [s]", ylabel="best escape energy bound [J]",
           title=title, ylim=(reference * 0.9, max(top, reference * 1.2)))  # fmt: skip
    ax.legend()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return times


def checked_frames(count: int) -> list[int]:
    """`CHECKED_FRAMES` frames of the `count` spread over the second half of the drop (the ring
    caught on the hook); the first of them is also the convergence figure's frame."""
    late = np.arange(count)[count // 2 :]
    return sorted({int(f) for f in late[np.linspace(0, len(late) - 1, CHECKED_FRAMES).round().astype(int)]})


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    RUNS.mkdir(parents=True, exist_ok=True)
    wall: dict[str, float] = {}
    facts: dict[str, Any] = {"scale": SCALE}
    t_all = time.perf_counter()
    for name in ("ring_hook", "ring_hook_mesh", "fish_bowl", "starfish_gripper"):
        t0 = time.perf_counter()
        log(f"{name}: simulating {SCENES[name][1]} frames")
        run = simulate(name)
        each = budget_text(TIME_LIMIT)
        log(f"{name}: analysing ({RUNS_PER_FRAME} runs per frame and planner, ≤ {each} each)")
        escape = analyse(name, run)
        frames, _, _ = read_frames(run)
        stats = per_frame(escape)
        title = f"{name} (softfix {__version__})"
        plot_energy_curves(frames, escape, OUT / f"{name}_energy_curves.png", title=title)
        if name.startswith("ring_hook"):
            plot_bitstar_vs_baseline(stats, OUT / f"{name}_bitstar_vs_baseline.png",
                                     f"{name}: BIT* against the baseline per frame")  # fmt: skip
        wall[name] = time.perf_counter() - t0
        facts[name] = scene_facts(escape, frames, stats)
        if name.startswith("ring_hook"):
            t0 = time.perf_counter()
            checked = checked_frames(len(frames))
            ref = references(run, name, checked, escape, REFERENCE_SECONDS)
            log(f"{name}: references at frames {checked}: {', '.join(sorted(set(ref['source'])))}")
            facts[name]["accuracy"] = accuracy(stats, ref)
            wall[f"{name} references"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            bounded = ref if name == "ring_hook" else ref.iloc[:MESH_BOUND_FRAMES]
            log(f"{name}: lower bounds at frames {list(bounded.index)}, {BOUND_SECONDS:g} s each")
            facts[name]["bounds"] = lower_bounds(run, escape, bounded)
            wall[f"{name} lower bounds"] = time.perf_counter() - t0
        if name == "ring_hook":
            t0 = time.perf_counter()
            frame = checked[0]
            log(f"{name}: convergence at frame {frame}, {CONVERGE_RUNS} runs of {CONVERGE_SECONDS:g} s")
            conv, conv_escape = convergence_runs(run, frame, name)
            ref = references(run, name, [frame], conv_escape, CONVERGE_REFERENCE_SECONDS)
            reference = float(ref["reference_J"].iloc[0])
            title = f"ring_hook frame {frame}: {CONVERGE_RUNS} runs per planner"
            figure = OUT / "ring_hook_convergence.png"
            times = plot_convergence_band(conv, conv_escape, reference, figure, title)
            facts["convergence"] = {"frame": frame, "reference_J": reference, "source": ref["source"].iloc[0],
                                    "runs_below": int(ref["runs_below"].iloc[0]), **times}  # fmt: skip
            wall["ring_hook convergence"] = time.perf_counter() - t0
    facts["later"] = {}
    for name in LATER:
        t0 = time.perf_counter()
        log(f"{name}: {LATER_FRAMES} frames, one run per frame and planner")
        facts["later"][name] = later_scene(name)
        wall[name] = time.perf_counter() - t0
    later_sheet(list(LATER), OUT / "later_scenes.png")
    wall["total"] = time.perf_counter() - t_all
    facts["wall_s"] = wall
    (OUT / "facts.json").write_text(json.dumps(facts, indent=1, default=float))
    (OUT / "summary.md").write_text(summary(facts))
    log(f"wrote {OUT / 'summary.md'} in {wall['total']:.0f} s")


def scene_facts(escape: pd.DataFrame, frames: pd.DataFrame, stats: pd.DataFrame) -> dict[str, Any]:
    """The numbers the summary's claims are checked against."""
    mean = stats["escape_energy_mean"]
    found = stats["runs_found"]
    zero = [int(f) for f in mean.index if (mean.loc[f].fillna(np.inf) < 1e-3).all()]
    last = mean.iloc[len(mean) // 2 :]
    ratio = (mean["bitstar"] / mean["incremental"]).replace([np.inf, -np.inf], np.nan)
    return {
        "frames": int(len(frames)),
        "tasks": int(len(escape)),
        "zero_frames": zero,
        "plateau_J": {p: float(np.nanmedian(last[p])) for p in PLANNERS},
        "plateau_spread": run_spread(escape, [int(f) for f in last.index]),
        "bitstar_over_baseline_median": float(np.nanmedian(ratio)),
        "bitstar_lower_frames": int((ratio < 1.0 - 1e-9).sum()),
        "baseline_lower_frames": int((ratio > 1.0 + 1e-9).sum()),
        "compared_frames": int(ratio.notna().sum()),
        "no_path_frames": {p: [int(f) for f in found.index if found.loc[f, p] == 0] for p in PLANNERS},
        "mean_task_s": float(escape["time_used"].mean()),
        "paths_found": int(escape["found"].sum()),
    }


#: Issue 36: the fish's plateau is made of runs that agree within this (max / min − 1) at every frame.
PLATEAU_SPREAD = 0.02


def run_spread(escape: pd.DataFrame, frames: list[int]) -> dict[str, dict[int, float]]:
    """Per planner and frame of `frames`: how far the runs' bounds there spread, highest / lowest − 1
    (inf if some run found no path but another did or the lowest is 0 J; NaN if none found one)."""
    out: dict[str, dict[int, float]] = {}
    for p in PLANNERS:
        out[p] = {}
        for frame in frames:
            values = escape.loc[(escape["frame"] == frame) & (escape["planner"] == p), "escape_energy"]
            values = values.to_numpy(dtype=float)
            if not len(values) or not np.isfinite(values).any():
                out[p][frame] = math.nan
            elif not np.isfinite(values).all() or values.min() <= 0:
                out[p][frame] = math.inf
            else:
                out[p][frame] = float(values.max() / values.min() - 1)
    return out


def accuracy(stats: pd.DataFrame, reference: pd.DataFrame) -> list[dict[str, Any]]:
    """Per checked frame: the reference, where it comes from, the runs below it, and each planner's
    mean bound and its error relative to it."""
    rows = []
    for frame, entry in reference.iterrows():
        ref = float(entry["reference_J"])
        row: dict[str, Any] = {"frame": int(frame), "reference_J": ref, "source": entry["source"],
                               "runs_below": int(entry["runs_below"])}  # fmt: skip
        for p in PLANNERS:
            value = float(stats["escape_energy_mean"][p].get(frame, math.nan))
            row[f"{p}_J"] = value
            row[f"{p}_error"] = value / float(ref) - 1.0 if ref > 0 else math.nan
        rows.append(row)
    return rows


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %" if math.isfinite(x) else "–"


def summary(f: dict[str, Any]) -> str:
    """docs/paper/summary.md."""
    rh, rm, fish, star = f["ring_hook"], f["ring_hook_mesh"], f["fish_bowl"], f["starfish_gripper"]
    conv = f["convergence"]
    b5, i5 = conv["bitstar"]["within_5_percent_s"], conv["incremental"]["within_5_percent_s"]
    lines = [
        "# The paper's evaluation, reproduced by softfix",
        "",
        f"Written by `make paper` (softfix {__version__}, PAPER_SCALE = {f['scale']:g}) on "
        f"{time.strftime('%Y-%m-%d')}: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}. Settings: {RUNS_PER_FRAME} runs per frame and planner, each at "
        f"most {budget_text(TIME_LIMIT)}, warm-started from the same run's previous frame and ended once its "
        f"bound stalled for {STALL['bitstar']:g} s (BIT*) or {STALL['incremental']:g} s (baseline)"
        + (f" (under the work budget counted as states at {NOMINAL_STATES_PER_S:,} per s)" if WORK else "")
        + f", {STEADY_STALL_SHARE:g} of that after a steady warm start (obstacles unmoved, the carried "
        "bound within 5 % of the previous frame's) — except in "
        f"{', '.join(FULL_BUDGET)}, where every run has its whole budget; "
        f"convergence: {CONVERGE_RUNS} fresh runs per planner of "
        f"{budget_text(CONVERGE_SECONDS)}; reference at a checked frame: stored in "
        "benchmarks/references.json by `make references` (the lowest bound of long runs of both planners "
        "with seeds that no table here uses; see there how each was made) where it applies to the "
        'frame, else ("own runs") the lowest of one BIT* run of '
        f"{budget_text(REFERENCE_SECONDS)} and every run at that frame. A run below its reference is "
        "counted in the tables; an error below 0 means the reference is due for a refresh."
        + (" Budgets in states give the same bounds on any machine; the times do not." if WORK else ""),
        "",
        "| claim of the paper | softfix measured | agrees |",
        "|---|---|:---:|",
        _claim(
            "Ring-hook: escape energy 0 before the ring is caught",
            f"0 J at frames {_span(rh['zero_frames'])} (capsules), {_span(rm['zero_frames'])} (meshes)",
            bool(rh["zero_frames"]) and rh["zero_frames"][0] == 0,
        ),
        _claim(
            "Ring-hook: ≈ 1 J plateau of the 1 N ring once caught",
            f"median over the second half: BIT* {rh['plateau_J']['bitstar']:.3f} J, baseline "
            f"{rh['plateau_J']['incremental']:.3f} J (meshes: {rm['plateau_J']['bitstar']:.3f} / "
            f"{rm['plateau_J']['incremental']:.3f} J)",
            0.6 < rh["plateau_J"]["bitstar"] < 1.2,
        ),
        _claim(
            "BIT* ≈ baseline per frame",
            f"BIT*/baseline median {rh['bitstar_over_baseline_median']:.3f} (capsules), "
            f"{rm['bitstar_over_baseline_median']:.3f} (meshes); BIT* lower on "
            f"{rh['bitstar_lower_frames']} of {rh['compared_frames']} frames",
            abs(rh["bitstar_over_baseline_median"] - 1) < 0.1,
        ),
        _claim(
            "BIT* converges faster than the baseline",
            f"frame {conv['frame']}: median {'states checked' if WORK else 'time'} to within 5 % of "
            f"{conv['reference_J']:.4f} J: BIT* "
            f"{_s(b5)}, baseline {_s(i5)}",
            b5 < i5 or (math.isfinite(b5) and not math.isfinite(i5)),
        ),
        _claim(
            "Fish: the escape energy rises as the fish reaches the rim and settles in the bowl",
            f"0 J at frames {_span(fish['zero_frames'])}; plateau BIT* "
            f"{fish['plateau_J']['bitstar']:.3f} J, baseline {fish['plateau_J']['incremental']:.3f} J",
            fish["plateau_J"]["bitstar"] > 0.05,
        ),
        _claim(
            f"Fish (issue 36): the plateau's runs agree within {PLATEAU_SPREAD * 100:g} % at every frame",
            f"the widest spread of a frame's {RUNS_PER_FRAME} runs over the second half (max / min − 1): "
            + ", ".join(f"{LABEL[p]} {_spread(worst_spread(fish, p))}" for p in PLANNERS),
            worst_spread(fish, "bitstar") <= PLATEAU_SPREAD,
        ),
        _claim(
            "Starfish: a soft fixture whose escape energy rises as the gripper closes, then a cage",
            f"frames without any path: BIT* {_span(star['no_path_frames']['bitstar'])}, baseline "
            f"{_span(star['no_path_frames']['incremental'])}",
            bool(set(star["no_path_frames"]["bitstar"]) & set(star["no_path_frames"]["incremental"])),
        ),
        "",
        "## Accuracy against long reference runs",
        "",
        "| scene | frame | reference [J] | source | runs below it | BIT* mean [J] | error | "
        "baseline mean [J] | error |",
        "|---|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    for name in ("ring_hook", "ring_hook_mesh"):
        for row in f[name]["accuracy"]:
            lines.append(
                f"| {name} | {row['frame']} | {row['reference_J']:.4f} | {row['source']} | "
                f"{row['runs_below']} | {row['bitstar_J']:.4f} | {_pct(row['bitstar_error'])} | "
                f"{row['incremental_J']:.4f} | {_pct(row['incremental_error'])} |"
            )
    lines += [
        "",
        "## Certified lower bounds at the checked frames",
        "",
        f"L: proven by `softfix_cli.bounds` in {BOUND_SECONDS:g} s per frame (two frames at a time, given "
        "the frame's best run as the upper bound and its path for tol′); U: the lower of that run's bound "
        "and the reference above. Gap (U − L) / U. Seconds are wall-clock: L depends on the machine.",
        "",
        "| scene | frame | L [J] | U [J] | gap | cells | s | tol′ [mm] | stopped |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name in ("ring_hook", "ring_hook_mesh"):
        for row in f[name].get("bounds", []):
            low = "caged" if row["caged"] else f"{row['lower_J']:.4f}"
            gap = f"{100 * row['gap']:.1f} %" if math.isfinite(row["gap"]) else "–"
            lines.append(
                f"| {name} | {row['frame']} | {low} | {row['upper_J']:.4f} | {gap} | {row['cells']:,} | "
                f"{row['seconds']:.1f} | {1e3 * row['tolerance_m']:.2f} | {row['stopped']} |"
            )
    lines += [
        "",
        "## The authors' later scenes",
        "",
        f"Each scene's own simulation in {LATER_FRAMES} frames (the band scenes are static: their "
        f"configured start, one frame), one run per frame and planner of at most "
        f"{budget_text(LATER_SECONDS)} ({budget_text(LATER_BAND_SECONDS)} for a static band; stalls as "
        "above), warm-started; the best bound of the two planners at the first and the last frame, beside "
        "the scene's hand estimate (of its configured start). Single short runs, not converged "
        "references: a first look; benchmarks/RESULTS.md measures the bands' convergence.",
        "",
        "| scene | object | frames | first frame [J] | last frame [J] | hand estimate | paths found |",
        "|---|---|---:|---:|---:|---|---:|",
    ]
    sheet = "![the later scenes at their last frames, each with its best bound](later_scenes.png)"
    for name, row in f.get("later", {}).items():
        lines.append(
            f"| [{name}]({name}_energy_curves.png) | {row['kind']} | {row['frames']} | "
            f"{_j(row['first_J'])} | {_j(row['last_J'])} | {row['estimate']} | "
            f"{row['paths_found']}/{row['tasks']} |"
        )
    spread = fish.get("plateau_spread")
    if spread:
        lines += ["", f"## The fish's plateau: spread of the {RUNS_PER_FRAME} runs per frame", "",
                  "Highest / lowest bound − 1 of a frame's runs, over the second half of the drop (issue 36: "
                  f"within {PLATEAU_SPREAD * 100:g} %; ∞: some run found no path).", "",
                  "| frame | " + " | ".join(LABEL[p] for p in PLANNERS) + " |",
                  "|---:|" + "---:|" * len(PLANNERS)]  # fmt: skip
        for frame in spread[PLANNERS[0]]:
            lines.append(f"| {frame} | " + " | ".join(_spread(spread[p][frame]) for p in PLANNERS) + " |")
    lines += ["", sheet, "", "## Wall time (s)", "", "| part | s |", "|---|---:|"]
    lines += [f"| {k} | {v:.0f} |" for k, v in f["wall_s"].items()]
    lines += ["", "## Per scene", "", "| scene | frames | tasks | mean task [s] | paths found |",
              "|---|---:|---:|---:|---:|"]  # fmt: skip
    for name in ("ring_hook", "ring_hook_mesh", "fish_bowl", "starfish_gripper"):
        s = f[name]
        lines.append(
            f"| {name} | {s['frames']} | {s['tasks']} | {s['mean_task_s']:.2f} | {s['paths_found']} |"
        )
    return "\n".join(lines) + "\n"


def worst_spread(facts: dict[str, Any], planner: str) -> float:
    """The widest per-frame spread of a planner's runs over a scene's plateau (`run_spread`; NaN frames,
    where no run found a path, left out)."""
    values = [v for v in facts.get("plateau_spread", {}).get(planner, {}).values() if not math.isnan(v)]
    return max(values, default=math.nan)


def _spread(x: float) -> str:
    """A spread of runs (`run_spread`) as the summary says it."""
    return "no path" if math.isnan(x) else "∞" if math.isinf(x) else f"{100 * x:.2f} %"


def _claim(claim: str, measured: str, agrees: bool) -> str:
    return f"| {claim} | {measured} | {'yes' if agrees else 'NO'} |"


def _j(value: float) -> str:
    return f"{value:.4f}" if math.isfinite(value) else "no path"


def _span(frames: list[int]) -> str:
    if not frames:
        return "none"
    if len(frames) > 1 and frames == list(range(frames[0], frames[-1] + 1)):
        return f"{frames[0]}–{frames[-1]}"
    return ", ".join(map(str, frames))


def _s(x: float) -> str:
    if WORK:
        return (
            f"{x:,.0f} states"
            if math.isfinite(x)
            else f"> {budget(CONVERGE_SECONDS)['budget_states']:,} states"
        )
    return f"{x:.2f} s" if math.isfinite(x) else f"> {CONVERGE_SECONDS:g} s"


if __name__ == "__main__":
    main()
