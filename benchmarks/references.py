"""Reference escape energies (J) for the benchmark's and the paper's frames that have no closed form.

A reference is the lowest bound of separate long runs — `SEEDS` seeds of each planner of the paper's
comparison, peak descent on, `seconds` s each; for the fish, `DROP_CHAINS` BIT* runs that follow its
drop into the bowl frame by frame, warm-started from the frame before (`drop_chain`); then
`POLISH_ROUNDS` rounds of `SEEDS` BIT* runs of `POLISH_SHARE` × `seconds` s each offered the best
path so far as a warm start — none of which is a run that a table then judges.
They are written to benchmarks/references.json, with how each was made (seeds, seconds, every run's
bound, the frame's start configuration, softfix's version, the date), by `make references`
(~65 min on two cores), and read by `benchmarks/bench.py` and `benchmarks/paper.py`: refreshed only
on purpose. A stored reference is used only for a frame whose start configuration (and obstacles'
configurations) match the stored ones to `MATCH` (simulation is deterministic, so they do unless a
scene or the simulator changed); a run that a table judges and that ends below its reference is
counted there, as a sign that the reference should be refreshed.

`python benchmarks/references.py [KEY ...]` remakes only the named references (keys as in
references.json: `bench/fish_bowl`, `paper/ring_hook/50`, ...); with none, all of them; a remade
entry keeps the earlier one's bounds at the same frame (`merge`). Each key's runs go two at a time
on the two cores, so a key takes about 3 × its seconds of wall-clock (the cold runs, then the two
polishing rounds) plus the simulation of every bench scene (~2.5 min once): `bench/fish_bowl`
~14 min (with its drop chains, 4 × 12 frames of 10 s), each `bench/chainN` ~6 min, the two
ring-hooks ~4.5 min each, the 8 paper frames ~1.5 min each. Issue 36's refresh, `python
benchmarks/references.py bench/fish_bowl bench/chain2 bench/chain4 bench/chain8 bench/chain12`,
takes ~41 min; all of them ~65 min.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from joblib import Parallel, delayed

sys.path.insert(0, str(Path(__file__).resolve().parent))

from softfix_cli import __version__  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PATH = Path(os.environ.get("REFERENCES", ROOT / "benchmarks" / "references.json"))
#: Seeds per planner: task seeds 1000, 1001, ... — not the benchmark's (task_seed(0, 0, k)) nor the
#: paper's, so no reference run is a run that a table judges.
SEEDS = 2
FIRST_SEED = 1000
#: REFERENCES_SCALE shortens every run (for a quick look at the machinery; never for the stored file).
SCALE = float(os.environ.get("REFERENCES_SCALE", "1"))
#: Largest difference (m, rad, unit quaternion components) between a frame's start configuration
#: (and its obstacles') and the stored one for which the stored reference still applies.
MATCH = 1e-6
#: Seconds per reference run: the fish's last frame, the ring-hooks' last frames, each chain in the
#: bowl, each of the paper's checked frames.
FISH_SECONDS, RING_HOOK_SECONDS, CHAIN_SECONDS, PAPER_SECONDS = 180.0, 90.0, 120.0, 30.0
#: Polishing rounds after the cold runs, and each polishing run's seconds as a share of the cold
#: runs'. Each round's runs (BIT*, new seeds) start from the best path so far, carried as a warm start
#: (`warm_start.carried_path`: the same frame, so it is an escape path here and a run's bound starts
#: at its), so a round can only lower the reference. Measured (2026-12-21): the two rounds lowered
#: the best cold run by 0.51 % (chain2), 0.21 % (chain4), 0 (chain8), 0.47 % (chain12) and 0.06 %
#: (the fish), and the fish's best drop chain by 1.0 % (0.0981 → 0.0971 J): the runs stay on the
#: route of the path they are given.
POLISH_ROUNDS = 2
POLISH_SHARE = 0.5
#: The fish's drop chains: `DROP_CHAINS` chains of BIT* runs, one per `DROP_STRIDE`-th frame of the
#: bench's simulation from `DROP_SINCE` of the way through it to its last frame (the target), of
#: `DROP_SECONDS` s each. Why: on the fish's last frame four cold runs of 180 s and two polishing
#: rounds ended at 0.1000 J at best, while one of `make paper`'s chains along the drop (24 frames
#: over 1.1 s, 40,000 states each) reached 0.0975 J at its last frame, where the fish lies within
#: 1.4 mrad of this frame's posture: a route the fish settles into while it falls is found from
#: the frames before, where escaping is cheap, and not from the settled frame.
DROP_CHAINS, DROP_STRIDE, DROP_SINCE, DROP_SECONDS = 4, 3, 0.4, 10.0


@dataclass(frozen=True)
class Target:
    """One frame to make a reference for: `key` in references.json, the frame's start (`bench.Start`),
    the seconds per run and, for `drop_chain`, the frames it follows (frame number and start; the
    last is the target's)."""

    key: str
    start: Any
    seconds: float
    drop: tuple[tuple[int, Any], ...] = ()


def signature(start: Any) -> list[list[float]]:
    """The start configuration and the obstacles' configurations of a frame, as stored."""
    rows = [np.asarray(start.start, float).tolist()]
    rows += [np.asarray(o, float).tolist() for o in (start.obstacles or [])]
    return rows


def same_start(stored: list[list[float]], now: list[list[float]]) -> bool:
    """Are two `signature`s the same frame: the same start and obstacles to `MATCH`?"""
    if len(stored) != len(now):
        return False
    return all(len(a) == len(b) and np.max(np.abs(np.subtract(a, b)), initial=0.0) <= MATCH
               for a, b in zip(stored, now))  # fmt: skip


def matches(entry: dict[str, Any], start: Any) -> bool:
    """Does a stored reference apply to this frame (`same_start`)?"""
    return same_start(entry["start"], signature(start))


def load() -> dict[str, Any]:
    """references.json's entries by key ({} if there is none)."""
    return json.loads(PATH.read_text())["references"] if PATH.exists() else {}


def lookup(key: str, start: Any) -> float | None:
    """The stored reference (J) for `key` if it applies to this frame (`matches`), else None."""
    entry = load().get(key)
    return float(entry["reference_J"]) if entry is not None and matches(entry, start) else None


def bench_targets(tmp: Path) -> list[Target]:
    """The benchmark's dynamic frames: the ring-hooks' and the fish's last frame, the chains'."""
    import bench

    from softfix_cli.scene.config import load_scene

    out = []
    for label, config, frame in bench.SCENES:
        if label in bench.CONVERGENCE_SCENES and label not in bench.TRUTHS and label not in bench.MESH_TRUTHS:
            if label == "fish_bowl":
                frames = bench.starts(load_scene(config), tmp)
                last = len(frames) - 1
                rows = range(last, round(DROP_SINCE * last) - 1, -DROP_STRIDE)
                drop = tuple((row, frames[row]) for row in reversed(rows))
                out.append(Target(f"bench/{label}", frames[-1], FISH_SECONDS, drop))
            else:
                start = bench.prepare(load_scene(config), frame, tmp)
                out.append(Target(f"bench/{label}", start, RING_HOOK_SECONDS))
    for links in bench.CHAIN_LINKS:
        start = bench.prepare(bench.chain_scene(links), "last", tmp)
        # 120 s (was 45 s, which the benchmark's own runs beat): issue 36 judges the chains to 1 %.
        out.append(Target(f"bench/chain{links}", start, CHAIN_SECONDS))
    return out


def paper_targets(tmp: Path) -> list[Target]:
    """`make paper`'s checked frames of each ring-hook at its full scale (their convergence frame is
    the first of them)."""
    import bench
    import paper

    from softfix_cli.runs.rundir import read_frames
    from softfix_cli.scene.frames import frame_configurations, frame_obstacles

    out = []
    for name in ("ring_hook", "ring_hook_mesh"):
        run = paper.simulate(name, tmp / "paper")
        frames, scene, _ = read_frames(run)
        obstacles = frame_obstacles(frames, len(scene.obstacles))
        configs = frame_configurations(frames)
        for frame in paper.checked_frames(len(frames)):
            start = bench.Start(scene, configs[frame], obstacles[frame] if obstacles else None)
            out.append(Target(f"paper/{name}/{frame}", start, PAPER_SECONDS))
    return out


def reference_run(
    start: Any, planner: str, seed: int, seconds: float, hint: np.ndarray | None = None
) -> dict[str, Any]:
    """One reference run of `seconds` s (a time limit, no work budget), peak descent on, offered
    `hint` (waypoints of an escape path of this frame) as a warm start: its planner, seed, bound
    (J, inf: none) and path (None: none)."""
    from softfix_cli.planning.run import run_planner

    _, problem = start.problem()
    hints = [] if hint is None else [hint]
    result = run_planner(problem, planner, seed, seconds, descent=True, probe=True, hints=hints)
    return {"planner": planner, "seed": seed, "bound": float(result.escape_energy), "path": result.path}


def drop_chain(drop: tuple[tuple[int, Any], ...], seed: int, seconds: float) -> dict[str, Any]:
    """BIT* at each of `drop`'s frames in order, `seconds` s each (a time limit), peak descent on,
    each run offered the previous frame's path as a warm start, as `softfix analyze --warm-start`
    does: the chain's planner, seed, bound (J) and path at the last frame. The runs' seeds are
    `drop_seeds`."""
    from softfix_cli.planning.run import run_planner
    from softfix_cli.planning.warm_start import Hint

    previous, result = None, None  # the frame before's start and its run
    for run_seed, (_, start) in zip(drop_seeds(seed, len(drop)), drop):
        hints = []
        if previous is not None and previous[1].found and previous[1].path is not None:
            before, done = previous
            unmoved = _same(before.obstacles, start.obstacles)  # from that frame to this one
            hints = [Hint(done.path, float(done.escape_energy), bool(done.certified), unmoved)]
        _, problem = start.problem()
        result = run_planner(problem, "bitstar", run_seed, seconds, descent=True, probe=True, hints=hints)
        previous = (start, result)
    assert result is not None
    return {"planner": "bitstar", "seed": seed, "bound": float(result.escape_energy), "path": result.path}


def drop_seeds(seed: int, frames: int) -> list[int]:
    """The seeds of a drop chain's runs, frame by frame: 100 × `seed` + the frame's place."""
    return [100 * seed + place for place in range(frames)]


def _same(a: list[np.ndarray] | None, b: list[np.ndarray] | None) -> bool:
    """Whether two frames' obstacle configurations are identical (None: the obstacles never move)."""
    if a is None or b is None:
        return a is None and b is None
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def make(target: Target) -> dict[str, Any]:
    """Long runs of both planners at one frame, the polishing rounds from the best path so far, and
    the lowest bound among them all."""
    import bench

    seconds = target.seconds * SCALE
    t0 = time.perf_counter()
    cold = [delayed(reference_run)(target.start, planner, FIRST_SEED + k, seconds)
            for planner in bench.PLANNERS for k in range(SEEDS)]  # fmt: skip
    runs = Parallel(n_jobs=2)(cold)
    bounds = {f"{r['planner']}/{r['seed']}": r["bound"] for r in runs}
    seed = FIRST_SEED + SEEDS
    if target.drop:
        chains = Parallel(n_jobs=2)(delayed(drop_chain)(target.drop, seed + k, DROP_SECONDS * SCALE)
                                    for k in range(DROP_CHAINS))  # fmt: skip
        seed += DROP_CHAINS
        bounds.update({f"drop/{r['planner']}/{r['seed']}": r["bound"] for r in chains})
        runs += chains
        print(f"references: {target.key}: drop chains: {min(r['bound'] for r in chains):.6f} J",
              file=sys.stderr, flush=True)  # fmt: skip
    for round_ in range(1, POLISH_ROUNDS + 1):
        best = min(runs, key=lambda r: r["bound"])
        if best["path"] is None:
            break
        share = seconds * POLISH_SHARE
        polish = [delayed(reference_run)(target.start, "bitstar", seed + k, share, best["path"])
                  for k in range(SEEDS)]  # fmt: skip
        seed += SEEDS
        done = Parallel(n_jobs=2)(polish)
        bounds.update({f"polish{round_}/{r['planner']}/{r['seed']}": r["bound"] for r in done})
        runs += done
        print(f"references: {target.key}: round {round_}: {min(r['bound'] for r in done):.6f} J",
              file=sys.stderr, flush=True)  # fmt: skip
    entry = {
        "reference_J": min(bounds.values()),
        "runs_J": bounds,
        "planners": list(bench.PLANNERS),
        "seeds": list(range(FIRST_SEED, seed)),
        "seconds_per_run": seconds,
        "polish_rounds": POLISH_ROUNDS,
        "polish_seconds_per_run": seconds * POLISH_SHARE,
        "budget_states_per_run": 0,
        "descent": True,
        "wall_s": round(time.perf_counter() - t0, 1),
        "softfix": __version__,
        "made": time.strftime("%Y-%m-%d"),
        "start": signature(target.start),
    }
    if target.drop:
        chain_seeds = range(FIRST_SEED + SEEDS, FIRST_SEED + SEEDS + DROP_CHAINS)
        entry["drop_frames"] = [row for row, _ in target.drop]
        entry["drop_seconds_per_frame"] = DROP_SECONDS * SCALE
        entry["drop_seeds"] = [s for k in chain_seeds for s in drop_seeds(k, len(target.drop))]
    return entry


def merge(entry: dict[str, Any], earlier: dict[str, Any] | None) -> dict[str, Any]:
    """`entry` (a new reference) keeping the bounds of the `earlier` entry of its key where that was
    made at the same frame (`same_start`; its runs under `earlier_runs_J`, named by the date they were
    made), and the reference the lowest of them all: a refresh can only lower a reference — a time
    limit makes a long run's end vary, so a refreshed run may end above the stored one."""
    if earlier is None or not same_start(earlier["start"], entry["start"]):
        return entry
    runs = dict(earlier.get("earlier_runs_J", {}))
    runs.update({f"{earlier['made']}/{name}": bound for name, bound in earlier["runs_J"].items()})
    return {**entry, "earlier_runs_J": runs, "reference_J": min(entry["reference_J"], *runs.values())}


def main(keys: list[str]) -> None:
    stored = load()
    with tempfile.TemporaryDirectory() as tmp:
        targets = bench_targets(Path(tmp))
        if not keys or any(key.startswith("paper/") for key in keys):  # (the paper's simulations are long)
            targets += paper_targets(Path(tmp))
        unknown = set(keys) - {t.key for t in targets}
        if unknown:
            raise SystemExit(
                f"references: unknown key(s) {sorted(unknown)}; known: {[t.key for t in targets]}"
            )
        for target in targets:
            if keys and target.key not in keys:
                continue
            print(f"references: {target.key}: {SEEDS} runs per planner of {target.seconds * SCALE:g} s",
                  file=sys.stderr, flush=True)  # fmt: skip
            stored[target.key] = merge(make(target), stored.get(target.key))
            print(f"references: {target.key} = {stored[target.key]['reference_J']:.6f} J", file=sys.stderr)
            PATH.write_text(json.dumps({"about": __doc__.split("\n\n")[1], "references": stored}, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
