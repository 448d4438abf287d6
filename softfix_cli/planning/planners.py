"""The planners softfix can run: one registry that configs, the CLI, validation, reports and
benchmarks all read.

Each entry names a planner, says what it is, and where its implementation lives — imported only
when a run needs it, so reading a config or printing `--help` never imports OMPL.
`--planner all` means the planners of the paper's comparison (`COMPARED`), a scene without
`analyze.planners` the default one (`DEFAULT`); OMPL's planners (`bitstar-ompl`, `rrtstar`,
`informed-rrtstar`, `sorrtstar`, `prmstar`: `ompl_optimal`) run only when named.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from ..scene.planner_names import (
    BITSTAR,
    BITSTAR_OMPL,
    DEFAULT_PLANNERS,
    INCREMENTAL,
    INFORMED_RRTSTAR,
    PLANNER_NAMES,
    PRMSTAR,
    RRTSTAR,
    SORRTSTAR,
)


@dataclass(frozen=True)
class PlannerInfo:
    """A planner: its `name`, a one-line `summary`, the `module:attribute` of its class or factory
    (called with no arguments, it returns an `EscapePlanner`), whether it is part of the paper's
    comparison, the relative accuracy `softfix validate` asks of its mean estimate on a finite
    truth, its plot colour, and when peak descent polishes its paths: every new best one as it is
    found (`descend_each`), or only the best at the end, in the budget's last 10 %."""

    name: str
    summary: str
    implementation: str
    compared: bool
    validation_target: float
    colour: str
    descend_each: bool = True


REGISTRY: dict[str, PlannerInfo] = {
    info.name: info
    for info in (
        PlannerInfo(
            BITSTAR,
            "softfix's BIT* for max-energy paths: batches of informed samples, an energy-ordered "
            "edge queue, lazy edge checks",
            "softfix_cli.planning.bitstar:MaxEnergyBITstar",
            compared=True,
            validation_target=0.02,
            colour="tab:red",
            # Its own samples near the kept path refine it; descending every one of the dozens of
            # paths it proposes took the time that search needed (ring-hook: median time to
            # within 5 % 3.5 s with descent on each path, 1.3 s without).
            descend_each=False,
        ),
        PlannerInfo(
            INCREMENTAL,
            "the paper's baseline: OMPL's RRT in shrinking energy sublevel sets",
            "softfix_cli.planning.incremental:IncrementalRRT",
            compared=True,
            validation_target=0.05,
            colour="tab:orange",
        ),
        PlannerInfo(
            BITSTAR_OMPL,
            "OMPL's BIT* under a Python max-energy objective (uniform sampling; for comparison)",
            "softfix_cli.planning.bitstar_ompl:bitstar_ompl",
            compared=False,
            validation_target=0.02,
            colour="tab:purple",
        ),
        PlannerInfo(
            RRTSTAR,
            "OMPL's RRT* under the same objective (uniform sampling, k-nearest rewiring; for comparison)",
            "softfix_cli.planning.ompl_optimal:rrtstar",
            compared=False,
            validation_target=0.05,
            colour="tab:brown",
        ),
        PlannerInfo(
            INFORMED_RRTSTAR,
            "OMPL's Informed RRT* under the same objective (rejection-sampled informed set, pruning; "
            "for comparison)",
            "softfix_cli.planning.ompl_optimal:informed_rrtstar",
            compared=False,
            validation_target=0.05,
            colour="tab:pink",
        ),
        PlannerInfo(
            SORRTSTAR,
            "OMPL's SORRT* (Informed RRT* with heuristically ordered batches) under the same objective "
            "(for comparison)",
            "softfix_cli.planning.ompl_optimal:sorrtstar",
            compared=False,
            validation_target=0.05,
            colour="tab:olive",
        ),
        PlannerInfo(
            PRMSTAR,
            "OMPL's PRM* roadmap under the same objective, queried for its least-peak path by softfix "
            "(for comparison)",
            "softfix_cli.planning.ompl_optimal:prmstar",
            compared=False,
            validation_target=0.05,
            colour="tab:cyan",
        ),
    )
}
if tuple(REGISTRY) != PLANNER_NAMES:  # (a planner added here must be named where configs check names)
    raise ImportError(f"the planner registry {tuple(REGISTRY)} does not list planner_names' {PLANNER_NAMES}")
PLANNERS: tuple[str, ...] = PLANNER_NAMES
COMPARED: tuple[str, ...] = tuple(name for name, info in REGISTRY.items() if info.compared)
#: The planners a scene without `analyze.planners` runs (`planner_names.DEFAULT_PLANNERS`).
DEFAULT: tuple[str, ...] = DEFAULT_PLANNERS


def planner_names(spec: str) -> tuple[str, ...]:
    """The planners a `--planner` value names: 'all' (the compared ones) or one name;
    ValueError otherwise."""
    if spec == "all":
        return COMPARED
    if spec not in REGISTRY:
        raise ValueError(f"unknown planner '{spec}' (choose from {', '.join(PLANNERS)} or all)")
    return (spec,)


def make_planner(name: str) -> Any:
    """A fresh instance of the named planner (imports its implementation)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown planner '{name}' (choose from {', '.join(PLANNERS)})")
    module, _, attribute = REGISTRY[name].implementation.partition(":")
    return getattr(importlib.import_module(module), attribute)()
