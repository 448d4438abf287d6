"""OMPL's BIT* under the max-energy path cost (`objective.MaxEnergyObjective`), for comparison.

OMPL 2.0.1's Python bindings cannot hand BIT* a sampler, so it samples uniformly in the whole
search box and rejects by its heuristic; `softfix_cli.planning.bitstar` is softfix's own BIT*
that samples the informed set directly. Selectable as `--planner bitstar-ompl`; it runs as the
other OMPL planners do (`ompl_optimal.OmplOptimal`: every solution it improves to is proposed as
soon as BIT* has it).
"""

from __future__ import annotations

from ompl import base as ob
from ompl import geometric as og

from .ompl_optimal import OmplOptimal

SAMPLES_PER_BATCH = 1000
REWIRE_FACTOR = 1.2
# BIT*'s pruning removes samples one by one from its GNAT nearest-neighbour structure, which
# rebuilds itself on removals: measured here, a single prune stalled a run for 5–120 s past
# its budget. Without pruning BIT* keeps to the budget and converged lower on the ring-hook.
PRUNING = False


def configured_bitstar(si: ob.SpaceInformation) -> og.BITstar:
    """OMPL's BIT* on `si` with softfix's settings (batch size, rewire factor, no pruning, exact
    solutions only)."""
    planner = og.BITstar(si)
    planner.setSamplesPerBatch(SAMPLES_PER_BATCH)
    planner.setRewireFactor(REWIRE_FACTOR)
    planner.setPruning(PRUNING)
    planner.setConsiderApproximateSolutions(False)
    return planner


def bitstar_ompl() -> OmplOptimal:
    """OMPL's BIT*, run as an anytime planner."""
    return OmplOptimal(configured_bitstar)
