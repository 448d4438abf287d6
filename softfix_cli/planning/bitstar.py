"""softfix's BIT* for max-energy escape paths (the paper's planner, built for this cost).

Batch Informed Trees grow a random geometric graph in batches of samples and search it in order
of a lower bound on the cost of a solution through each edge, evaluating edges lazily. With the
paper's path cost — the peak energy rise max E − E(ξ_s) along the path, combined by max — that
structure becomes simple and exact:

- **Informed batches.** A better path than the bound u only visits E < E(ξ_s) + u, so every batch
  is drawn from that set directly (the problem's sampler: `sampler.InformedSampler` for an
  object, `band_problem.BandSampler` for a band), and states outside it drop out of the graph as
  u falls.
- **An energy-ordered queue.** The lower bound of a solution through an edge (v, x) reached at
  cost g(v) is max(g(v), E(x) − E(ξ_s)): any path through x rises at least to E(x). The queue
  pops edges in that order, so the search is a bottleneck Dijkstra from the start: the first
  time a vertex is reached its cost is final for the graph, and the first goal reached is the
  graph's best escape (for a rigid object, whose energy is affine along an edge, exactly).
- **Lazy edges.** An edge is collision-checked only when it is popped, at its check count
  (`kinds.Space.check_count`: OMPL's segment count, or for an articulated object the finer count
  by its largest point move), and only if its energy could
  still beat u; results are cached across batches. Sample states are checked when drawn.
- **Rewiring.** Each batch searches the grown graph again from the start (edge results cached),
  so every vertex gets its best parent in the new graph.
- **Kept paths.** An escape kept from outside the graph — the probe's, a path lowered by peak
  descent, not a warm start — joins it as vertices along the path (its edges certified already), so
  the bound it sets prunes no route the graph can still improve on, and the samples drawn near
  its peak connect to it; the region is grown only from vertices reached below the bound.
- **Goal.** Every sample in the goal region (outside the reach box; a band: clear of the
  obstacles' box beyond one face) is a goal; the search bounds reach a shell around it. Among
  edges of equal bound, those nearer the goal (`kinds.Problem.goal_distance`) go first.
- **Asymptotic optimality** as for BIT*: k = rewire factor · e (1 + 1/d) log n nearest
  neighbours in the space's embedding (`neighbours` for SE(3) × Rⁿ; R³ᴺ itself for a band).
The planner is the same for every kind of object: what depends on the kind (interpolation,
segment counts, embedding, goal distances, sampling) is asked of the problem and its space
(`kinds`).
Every escape found is proposed at once; the bound that comes back (after peak descent, if on)
prunes the rest.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np
from ompl import util as ou

from .clock import Budget
from .context import PlanningContext
from .dispatch import sampler_of
from .neighbours import Neighbourhoods
from .planner import Incumbent, Propose, between_batches
from .refine import CERTIFICATE_REFINE
from .validity import check_order

#: Samples per batch (measured on ring_peg and the ring-hook, 10 seeds: 500 beat 200, 1000, 2000).
SAMPLES_PER_BATCH = 500
REWIRE_FACTOR = 1.2
#: An escape is proposed when it beats the last one proposed by this fraction (the best one is
#: proposed at the end in any case): each proposal is certified, which costs checks.
PROPOSE_GAIN = 2e-3
#: Share of a batch drawn near the best path's high-energy states once there is one.
FOCUS_SHARE = 0.5
#: While no escape is known after `GROW_AFTER` batches, this share of a batch grows the searched
#: region as RRT grows a tree: `GROW_STEP` × the space's extent from the nearest reached state
#: towards a uniform target. (Measured: without it BIT* found nothing in 5 s on the starfish
#: frames 15–16, where the baseline's RRT finds 0.09 J; from the first batch on it delayed the
#: fish's first solution from 0.3 to 1.0 s.)
GROW_SHARE = 0.5
GROW_STEP = 0.05
GROW_AFTER = 4
#: After `FINE_AFTER` batches still without an escape, the passages out are narrower than that step
#: can thread: `FINE_SHARE` of a batch grows by `FINE_STEP` instead. (Measured on softfix 0.3.2's
#: starfish gripper, whose closed roof left a gap of the 1 mm collision tolerance, at frame 22,
#: 5 seeds of 10 s, planner alone: escapes found in 0/5 runs before, 5/5 with it (0.015–0.018 J,
#: the first at 2.0–3.4 s; the baseline finds 4/5); frame 19: 1/5 → 3/5. Growing finely from the
#: 4th batch on found those too but delayed the first solution of the ring-hook from 0.66 to
#: 1.1–2.1 s and of box_slot from 0.8 to 2.2–4.1 s; from the 17th batch on, those and the fish's
#: are unchanged.)
FINE_AFTER = 16
FINE_SHARE = 0.9
FINE_STEP = 0.02
#: Once an escape is known but the bound has not fallen by `PROPOSE_GAIN` for `KNOWN_GROW_STALL`
#: batches, this share of each batch (after the `GROW_AFTER`th) grows the searched region again (by
#: `GROW_STEP`, after `FINE_AFTER` batches by `FINE_STEP`), so that BIT* does not stay in the first
#: escape's route — often the probe's, which fixes where the focused samples go. (Measured, planner
#: alone, 10 s runs with the benchmark's seeds, medians: the starfish with thumb C lying open,
#: frame 3, 10 seeds: 0.0101 J without growth, 0.0033 J growing whenever an escape is known,
#: 0.0030 J after a stall of 8 batches, 0.0049 J after 20. Growing whenever one is known slowed the
#: ring-hook to 5 % from 0.74 to 1.77 s (5 seeds); after a stall of 8 batches: 0.83 s; meshed
#: ring-hook 1.74 / 2.06 / 1.66 s, fish 6.1 / 6.2 / 5.6 s, box_slot 2.7 s / – / 2.5 s. Softfix
#: 0.3.7 grows sooner and more, after 4 stalled batches by half of each batch, against the 8 and
#: 0.25 before: the starfish at frame 13, 10 seeds, median 0.0420 → 0.0349 J and worst run 0.189 →
#: 0.093 J, one run no longer trapped over the fingertips; frame 3 0.0051 → 0.0040 J (6 seeds);
#: to within 5 % / 1 %, 6 seeds: ring-hook 1.10 → 0.79 / 2.27 → 1.57 s, meshed ring-hook 1.99 →
#: 1.65 / 3.74 → 2.85 s, box_slot to 5 % 2.00 → 1.81 s; unchanged within noise, side by side: the
#: fish (10 seeds, median 0.1181 → 0.1185 J), the 12-link chain (6 seeds, 0.1233 → 0.1200 J),
#: starfish frame 16. With the focused half, a stalled batch has no uniform samples left.)
KNOWN_GROW_SHARE = 0.5
KNOWN_GROW_STALL = 4
#: The least share of every batch drawn uniformly over the informed set (`sampler.sample`), what
#: keeps BIT* asymptotically complete and optimal: those draws have positive density on the whole
#: sublevel set, whatever the focused and grown shares do. (Before, a stalled batch with a known
#: escape was half focused and half grown, with no uniform draws at all.)
UNIFORM_SHARE = 0.1


def batch_shares(batches: int, known: bool, stalled: int) -> tuple[int, int, int]:
    """How many of the `batches`-th batch's `SAMPLES_PER_BATCH` samples are drawn uniformly over
    the informed set, near the best path and grown from the searched region: (uniform, focus,
    grow), summing to the batch, uniform at least `UNIFORM_SHARE` of it. `known`: an escape is
    kept; `stalled`: batches since the bound last fell by `PROPOSE_GAIN`."""
    focus = int(FOCUS_SHARE * SAMPLES_PER_BATCH) if known else 0
    share, _ = grow_step(batches)
    if known:
        share = KNOWN_GROW_SHARE if stalled >= KNOWN_GROW_STALL else 0.0
    grow = 0 if batches <= GROW_AFTER else int(share * SAMPLES_PER_BATCH)
    least = math.ceil(UNIFORM_SHARE * SAMPLES_PER_BATCH)
    grow = min(grow, SAMPLES_PER_BATCH - least - focus)
    return SAMPLES_PER_BATCH - focus - grow, focus, grow


def grow_step(batches: int) -> tuple[float, float]:
    """The grown share of a batch without a known escape and its step (a fraction of the space's
    extent): `FINE_SHARE`, `FINE_STEP` after `FINE_AFTER` batches, else `GROW_SHARE`, `GROW_STEP`."""
    return (FINE_SHARE, FINE_STEP) if batches > FINE_AFTER else (GROW_SHARE, GROW_STEP)


class _Graph:
    """The samples of one run (the start is vertex 0) and the edges evaluated so far.

    Edges are checked at `fine` × OMPL's segment count (1 at first). An edge of a proposed path
    that fails certification (`refuse`) is invalid from then on, and the failure shows that the
    scene has features the checks stepped over — an edge tunnelled through a thin part — so
    `fine` doubles (up to `refine.CERTIFICATE_REFINE`, the resolution certification checks):
    every edge evaluated from then on, and every valid one met again, is checked at the finer
    resolution (only its states not checked before)."""

    def __init__(self, ctx: PlanningContext) -> None:
        problem = ctx.problem
        self.ctx = ctx
        self.world = problem.world
        self.e_start = problem.start_energy
        self.rigid = problem.world.energy.is_rigid
        self.space = ctx.space
        self.configs = problem.start[None].copy()
        self.rise = np.zeros(1)
        self.points = ctx.space.embed(self.configs)
        self.depth = np.array([problem.goal_distance(problem.start)])
        self.edges: dict[tuple[int, int], float] = {}
        self.fine = 1
        self.checked: dict[tuple[int, int], int] = {}  # the fineness each valid edge was checked at

    def add(self, configs: np.ndarray, stop: Callable[[], bool] | None = None) -> int:
        """Add the collision-free ones of new sample configurations; returns how many. Once
        `stop()` holds (asked before each check) the rest are dropped."""
        checker = self.ctx.checker
        valid = np.zeros(len(configs), dtype=bool)
        for k, config in enumerate(configs):
            if stop is not None and stop():
                configs, valid = configs[:k], valid[:k]
                break
            valid[k] = checker.valid(config)
        new = configs[valid]
        self.add_unchecked(new)
        return len(new)

    def add_unchecked(self, new: np.ndarray) -> None:
        """Add configurations known to be collision-free as vertices."""
        if len(new):
            p = self.ctx.problem
            self.configs = np.concatenate([self.configs, new])
            self.rise = np.concatenate([self.rise, self.world.energy.total(new) - self.e_start])
            self.points = np.concatenate([self.points, self.space.embed(new)])
            self.depth = np.concatenate([self.depth, p.goal_distances(new)])

    def add_path(self, states: np.ndarray) -> np.ndarray:
        """Add the densified states (K, 7 + nj) of a certified escape path from the start (its
        first state), not checked again, with its edges known: each consecutive pair is one
        checking segment of a certified edge, its rise that of its higher end. Returns the new
        vertices' indices (the start excluded)."""
        before = len(self.rise)
        self.add_unchecked(states[1:])
        chain = np.concatenate([[0], np.arange(before, len(self.rise))])
        for a, b in zip(chain[:-1].tolist(), chain[1:].tolist()):
            self.edges[(a, b)] = max(float(self.rise[a]), float(self.rise[b]))
            self.checked[(a, b)] = CERTIFICATE_REFINE
        return chain[1:]

    def refuse(self, i: int, j: int) -> None:
        """Edge i–j failed certification: it is invalid, and edges are checked finer from now on."""
        key = (i, j) if i < j else (j, i)
        self.edges[key] = math.inf
        self.fine = min(2 * self.fine, CERTIFICATE_REFINE)

    def edge(self, i: int, j: int, bound: float, kept: float = math.inf) -> float:
        """The energy rise (J) of edge i–j, +inf if it collides or cannot beat `bound`. Only an
        edge that cannot beat `kept`, the kept bound — certified, and only ever falling — is
        cached as such (never needed again); one that only cannot beat a lower, uncertified
        `bound` (`_Search.cut`) is priced again when it is next asked for."""
        key = (i, j) if i < j else (j, i)
        cost = self.edges.get(key)
        done = self.checked.get(key, 0)
        if cost is not None and (math.isinf(cost) or done >= self.fine):
            return cost
        a, b = self.configs[i], self.configs[j]
        n = self.space.check_count(a, b)
        if cost is None:
            if self.rigid:  # E = m g z is affine along the edge: its endpoints bound it
                cost = max(self.rise[i], self.rise[j])
            else:
                states = self.space.interpolate(a, b, np.arange(n + 1) / n)
                cost = float(np.max(self.world.energy.total(states))) - self.e_start
            if cost >= bound:
                if cost >= kept:
                    self.edges[key] = math.inf
                return math.inf
        fine = self.fine
        if n * fine > 1:
            order = check_order(n * fine)
            if done:  # (the states of the coarser check are known to be free)
                order = order[(order * done) % fine != 0]
            checker = self.ctx.checker
            for state in self.space.interpolate(a, b, order / (n * fine)):
                if not checker.valid(state):
                    cost = math.inf
                    break
        self.edges[key] = cost
        if math.isfinite(cost):
            self.checked[key] = fine
        return cost

    def chain(self, parent: dict[int, int], x: int) -> list[int]:
        """The vertices of the search tree's path from the start to x, in order."""
        chain = [x]
        while chain[-1] != 0:
            chain.append(parent[chain[-1]])
        return chain[::-1]


class _Search:
    """The best-first search of the growing graph, kept across batches: g (the best cost from the
    start found so far, J) and parents only ever improve, so a batch only pushes the edges that
    its new samples open, and a vertex reached more cheaply is expanded again — until a proposed
    path fails certification: then its failed edges are invalid, the costs found through them
    wrong, and the search starts again from the start (`restart`; edge results stay cached).

    What it prunes for good — the edges it caches as useless, the bound it returns, the samples
    of later batches — rests on u, the kept bound, which certification has vouched for. The cost
    of the graph's own best escape, not certified until it is proposed, bounds only the current
    search (`cut`), and a refusal restarts that. (softfix ≤ 0.3.12 lowered u to that cost: a path
    that then failed left u there and its edge valid, and a tunnelled one, below the true
    optimum, locked the run out of every better escape.)"""

    def __init__(self, graph: _Graph) -> None:
        self.graph = graph
        self.best: int | None = None  # the goal vertex of the best escape in the graph
        self.proposed = math.inf  # the cost of the last escape proposed (J)
        self.g: dict[int, float] = {0: 0.0}
        self.parent: dict[int, int] = {}
        self.queue: list[tuple[float, float, int, int]] = []
        self.near: Neighbourhoods | None = None
        self.k = 1
        self.seeded: np.ndarray = np.empty(0, dtype=int)  # vertices of a kept path, to expand
        self.chains: list[np.ndarray] = []  # every kept path taken in (`seed`), for `restart`

    def neighbours(self, near: Neighbourhoods, k: int, new: np.ndarray, u: float) -> None:
        """Use the neighbourhoods of a new batch: queue the edges from reached vertices to the new
        samples `new` (the start's edges on the first batch)."""
        first, self.near, self.k = self.near is None, near, k
        if first:
            self.expand(0, u)
        for v in self.seeded.tolist():
            if self.g[v] < u:
                self.expand(v, u)
        self.seeded = np.empty(0, dtype=int)
        if not len(new):
            return
        rise, depth, g = self.graph.rise, self.graph.depth, self.g
        for x, vs in zip(new.tolist(), near.nearest_many(self.graph.points[new], k).tolist()):
            for v in vs:
                gv = g.get(v)
                if gv is not None and v != x:
                    key = max(gv, rise[x])
                    if key < u:
                        heapq.heappush(self.queue, (key, depth[x], v, x))

    def seed(self, chain: np.ndarray) -> None:
        """Take the vertices `chain` of a kept escape path (in order from the start, their edges
        known: `_Graph.add_path`) into the search: each is reached at the path's rise so far, and
        those below the bound are expanded with the next batch's neighbourhoods. (A kept path
        found outside the graph — the probe's, a descended one — is lower than any
        of the graph's: without it, the bound cuts off every vertex the graph reached, and the
        samples drawn near that path's peak have nothing to connect to.)"""
        g, rise, previous = self.g, self.graph.rise, 0
        for v in chain.tolist():
            cost = max(g[previous], float(rise[v]))
            if cost < g.get(v, math.inf):
                g[v], self.parent[v] = cost, previous
            previous = v
        self.seeded = np.concatenate([self.seeded, chain])
        self.chains.append(chain)

    def restart(self, u: float) -> None:
        """Search the graph again from the start, below the kept bound u (J): after an edge of a
        proposed path was refused, the costs reached through it are wrong. The kept paths are
        taken in again; the next escape beating u by `PROPOSE_GAIN` is proposed."""
        self.g.clear()
        self.g[0] = 0.0
        self.parent.clear()
        self.queue.clear()
        self.best, self.proposed = None, u
        chains, self.chains, self.seeded = self.chains, [], np.empty(0, dtype=int)
        for chain in chains:
            self.seed(chain)
        self.expand(0, u)
        for v in self.seeded.tolist():
            if self.g[v] < u:
                self.expand(v, u)
        self.seeded = np.empty(0, dtype=int)

    def below(self, u: float) -> np.ndarray:
        """The vertices reached at a cost below u (J): the only ones a better escape can pass
        through, so the only ones to grow from. (Growing from every vertex ever reached left the
        starfish's runs at 0.15–0.2 J in the closing gripper, against 0.024 J: once a descended
        path lowered u below every cost the graph had reached but the start's, all growth went
        from vertices no edge could extend.)"""
        alive: np.ndarray = np.fromiter((v for v, gv in self.g.items() if gv < u), dtype=int)
        return alive

    def expand(self, v: int, u: float) -> None:
        """Queue the edges from v to its nearest neighbours that could improve them."""
        graph, g, near = self.graph, self.g, self.near
        if near is None:
            raise RuntimeError("expand() before neighbours()")
        gv = g[v]
        ys = near.nearest(graph.points[v], self.k)
        keys = np.maximum(gv, graph.rise[ys])
        for y, key in zip(ys.tolist(), keys.tolist()):
            if y != v and key < u and key < g.get(y, math.inf):
                heapq.heappush(self.queue, (key, graph.depth[y], v, y))

    def propose(self, found: Callable[[np.ndarray], Incumbent]) -> float:
        """Propose the best escape in the graph; returns the bound to prune with (J): the kept
        one. If the path failed certification, its failed edges are refused (`_Graph.refuse`)
        and the search restarts."""
        best = self.best
        if best is None:
            raise RuntimeError("propose() without an escape in the graph")
        self.proposed = self.g[best]
        chain = self.graph.chain(self.parent, best)
        kept = found(self.graph.configs[chain])
        if kept.refused:
            for i in kept.refused:
                self.graph.refuse(chain[i], chain[i + 1])
            self.restart(kept.bound)
        return kept.bound

    def cut(self, u: float) -> float:
        """The bound this search of the graph prunes with (J): the kept bound u, or the cost of the
        graph's own best escape if that is lower. That cost is not certified (an escape is proposed
        only once it beats the last proposed by `PROPOSE_GAIN`), so it bounds only the current
        search — what is popped, expanded and sampled until the next batch — and never what is
        cached or kept: a refusal restarts the search (`restart`), and the cut is u again."""
        return min(u, self.g[self.best]) if self.best is not None else u

    def run(self, u: float, budget: Budget, found: Callable[[np.ndarray], Incumbent]) -> float:
        """Pop edges in order of their bound until none can beat the cut (`cut`); `found(path)`
        is called for every escape better than the last proposed by `PROPOSE_GAIN` and returns
        the escape kept. Returns the last kept bound u (J)."""
        graph, g, queue = self.graph, self.g, self.queue
        cut = self.cut(u)
        while queue and budget.remaining() > 0:
            key, depth, v, x = heapq.heappop(queue)
            budget.tick()
            if key >= cut:
                queue.clear()  # everything left is at least as expensive
                break
            gx = g.get(x, math.inf)
            if key >= gx:  # x has it better already
                continue
            cost = max(g[v], graph.edge(v, x, cut, u))
            if cost >= gx or cost >= cut:
                continue
            g[x], self.parent[x] = cost, v
            if depth == 0.0:  # x is in the goal region: the graph's best escape so far (below the cut)
                self.best = x
                if cost < (1.0 - PROPOSE_GAIN) * self.proposed:
                    u = self.propose(found)
                cut = self.cut(u)
                continue
            self.expand(x, cut)
        return u


class MaxEnergyBITstar:
    """The planner (see the module docstring). `max_samples` stops it after that many samples
    (for tests that must not depend on the machine's speed); by default only the budget does."""

    def __init__(self, max_samples: int | None = None) -> None:
        self.max_samples = max_samples

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, incumbent: Incumbent) -> None:
        rng = np.random.default_rng(ou.RNG().uniformInt(0, 2**31 - 2))  # seeded with the run
        sampler = sampler_of(ctx.problem, rng)
        graph = _Graph(ctx)
        search = _Search(graph)
        k_rgg = REWIRE_FACTOR * math.e * (1.0 + 1.0 / ctx.space.dimension)
        reach = ctx.problem.world.object_radius()
        best: list[np.ndarray] = []  # the densified states of the kept escape path

        pending: list[np.ndarray] = []  # the densified kept path, when the graph lacks it

        def keep(kept: Incumbent) -> float:
            if kept.path is not None:
                path = kept.path
                best[:] = [ctx.space.interpolate_path(path, ctx.space.segment_counts(path))]
                own = search.g[search.best] if search.best is not None else math.inf
                # A path from outside the graph joins it — not a warm start: on the paper's
                # warm-started fish frames (0.4 s stall) a carried path of ~440 states made the
                # first batch slow, and the runs ended at the carried bound (frame 5, 5 runs:
                # median 0.103–0.113 J taken in, 0.096 J not; 0.094–0.098 J with no path taken in).
                if kept.bound < (1.0 - PROPOSE_GAIN) * own and not kept.carried:
                    pending[:] = best
            return kept.bound

        u = keep(incumbent)
        batches = 0
        mark, stalled = u, 0  # the bound when it last fell by PROPOSE_GAIN; batches since

        def found(path: np.ndarray) -> Incumbent:
            kept = propose(path)
            keep(kept)
            return kept

        while budget.remaining() > 0 and u > ctx.problem.energy_epsilon:
            before = len(graph.rise)
            if self.max_samples is not None and before >= self.max_samples:
                break
            cut = search.cut(u)  # (u, or the graph's own best escape if lower: see `_Search.cut`)
            batches += 1
            uniform, focus, grow = batch_shares(batches, bool(best), stalled)
            _, step = grow_step(batches)
            batch = [sampler.sample(uniform, cut)]
            if focus:
                batch.append(sampler.near(best[0], focus, cut, reach))
            if grow:
                extent = ctx.space.si.getMaximumExtent()
                batch.append(sampler.toward(graph.configs[search.below(cut)], grow, cut, step * extent))
            if not sum(len(b) for b in batch):
                break  # the informed set is (nearly) empty: nothing left to improve
            if pending:
                search.seed(graph.add_path(pending.pop()))
            for samples in batch:
                graph.add(samples, stop=lambda: budget.remaining() <= 0)
            alive = np.flatnonzero(graph.rise < cut)
            k = int(math.ceil(k_rgg * math.log(len(alive)))) + 1
            new = np.arange(before, len(graph.rise))
            search.neighbours(Neighbourhoods(graph.points[alive], alive), k, new, cut)
            u = search.run(u, budget, found)
            kept = between_batches(propose)  # (the driver's turn: a stalled path polished)
            if kept is not None:
                u = keep(kept)
            cut = search.cut(u)
            mark, stalled = (cut, 0) if cut < (1.0 - PROPOSE_GAIN) * mark else (mark, stalled + 1)
        if search.best is not None and search.g[search.best] < search.proposed:
            search.propose(found)
