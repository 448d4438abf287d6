"""The names of the planners softfix has, as a scene's `analyze.planners` and `--planner` give
them, and the ones a scene that names none runs. Only names: what each planner is, where it
lives and how it is judged is the registry's (`planning.planners`), which lists exactly these."""

from __future__ import annotations

BITSTAR = "bitstar"
INCREMENTAL = "incremental"
BITSTAR_OMPL = "bitstar-ompl"
#: OMPL's other asymptotically optimal planners under the same objective (for comparison).
RRTSTAR = "rrtstar"
INFORMED_RRTSTAR = "informed-rrtstar"
SORRTSTAR = "sorrtstar"
PRMSTAR = "prmstar"
#: Every planner, in the registry's order.
PLANNER_NAMES: tuple[str, ...] = (BITSTAR, INCREMENTAL, BITSTAR_OMPL, RRTSTAR, INFORMED_RRTSTAR, SORRTSTAR,
                                  PRMSTAR)  # fmt: skip
#: The planners a scene without `analyze.planners` runs: the one that converged faster in `make
#: bench` (benchmarks/RESULTS.md). `softfix validate` judges these unless told otherwise.
DEFAULT_PLANNERS: tuple[str, ...] = (BITSTAR,)
