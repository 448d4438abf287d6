"""softfix: escape energies (J) of soft fixtures (energy-bounded cages) from simulated manipulation.

The Python API mirrors the command line (`softfix_cli.cli` is a thin layer over it): load a
scene, simulate it (or replay recorded poses), analyze the run, verify its escape paths, kick it
(perturb), report; every stage reads and writes the same run directory. For example:

    import softfix_cli as sf

    scene = sf.load_scene("configs/sphere_cup.yaml")              # a Scene (SI units throughout)
    run = sf.simulate_scene(scene, "runs/sphere_cup")             # frames.parquet → a RunDir
    escape = sf.analyze_run(run, planners=("bitstar",), runs=2, budget_states=20_000)
    print(sf.escape_stats(escape))                                # mean ± std escape energy (J)
    print(sf.frame_intervals(escape))                             # per frame L ≤ escape energy ≤ U (J)
    assert sf.verify_run(run)["ok"].all()                         # every stored path re-checked
    frames, scene, meta = sf.read_frames(run)                     # the frames table (m, rad, J)
    table, meta = sf.read_table(run.escape, "run analyze first")  # escape.parquet, one row a run
    print(sf.REGISTRY["bitstar"].summary, sf.PLANNERS)            # the planner registry
    print(sf.write_report(run))                                   # → runs/sphere_cup/report/index.html

A name is imported from its module on first use, so `import softfix_cli` (and `softfix --help`)
stays light: the stages load PyBullet, OMPL and matplotlib only when they are used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .version import __version__

if TYPE_CHECKING:
    from .errors import ConfigError, RunDirError, SoftfixError
    from .perturb.perturb import perturb_run
    from .planning.escape import escape_stats, frame_intervals
    from .planning.planners import COMPARED, PLANNERS, REGISTRY, PlannerInfo, planner_names
    from .report.report import write_report
    from .runs.rundir import RunDir, read_frames, read_table, resolve_run
    from .runs.tasks import AnalyzeSettings
    from .scene.config import load_scene, scene_from_dict
    from .scene.specs import Scene
    from .stages.analyze import analyze_run
    from .stages.replay import replay_poses
    from .stages.simulate import simulate_scene
    from .stages.validation import validate
    from .stages.verify import verify_run

__all__ = [
    "__version__",
    # errors
    "SoftfixError", "ConfigError", "RunDirError",
    # the scene
    "Scene", "load_scene", "scene_from_dict",
    # the stages, in pipeline order
    "simulate_scene", "replay_poses", "AnalyzeSettings", "analyze_run", "verify_run", "perturb_run",
    "write_report", "validate",
    # the run directory and its tables
    "RunDir", "resolve_run", "read_frames", "read_table", "escape_stats",
    "frame_intervals",
    # the planner registry
    "REGISTRY", "PLANNERS", "COMPARED", "PlannerInfo", "planner_names",
]  # fmt: skip

#: The module each public name lives in (below this package).
_HOMES = {
    "SoftfixError": "errors", "ConfigError": "errors", "RunDirError": "errors",
    "Scene": "scene.specs", "load_scene": "scene.config", "scene_from_dict": "scene.config",
    "simulate_scene": "stages.simulate", "replay_poses": "stages.replay", "AnalyzeSettings": "runs.tasks",
    "analyze_run": "stages.analyze", "verify_run": "stages.verify", "perturb_run": "perturb.perturb",
    "write_report": "report.report", "validate": "stages.validation",
    "RunDir": "runs.rundir", "resolve_run": "runs.rundir", "read_frames": "runs.rundir",
    "read_table": "runs.rundir", "escape_stats": "planning.escape",
    "frame_intervals": "planning.escape",
    "REGISTRY": "planning.planners", "PLANNERS": "planning.planners", "COMPARED": "planning.planners",
    "PlannerInfo": "planning.planners", "planner_names": "planning.planners",
}  # fmt: skip


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (then kept here)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
