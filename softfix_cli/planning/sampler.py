"""Sampling where a better escape can be: the informed set {ξ : E(ξ) < E(ξ_s) + u}.

A path whose peak energy rise is below the current bound u only visits states with
E < E(ξ_s) + u, so no other state is worth sampling. Gravity makes that set a slab: for a rigid
object E = m g z, so z < z_s + u / (m g) exactly; for an articulated one the centre of mass sits
R w / M from the base's, w = Σ mᵢ (cᵢ − c₀) the mass moment in the base's frame and R its
orientation, so it is at most D = max |w| / M (over the joint box) below the base, and elastic
energy is never negative: M g (z − D) ≤ E and z < (E(ξ_s) + u) / (M g) + D. D is computed in
closed form (`link_offset_bound`), exactly for the chains and the fish. Samples are drawn
uniformly in the search bounds cut at that height — not by rejection from the whole box — and
then kept only if their exact energy is in the set (which also bounds the joints through the
springs). As u drops the slab shrinks and the samples crowd towards the critical region.
Orientations are uniform on SO(3) (Shoemake's method), joints uniform within their limits.

Near the kept path, an articulated object's samples are also *draped* (`drape`): a chain that
crosses an edge (the bowl's rim) lowest hangs down on both sides of it, a posture whose joints
bend together — random joint noise almost never makes one, so the search kept crossing with the
joints at scattered angles and the centre of mass at or above the rim. `drape` descends the
energy with one link held in place by projected steps (the energy falls at every step; enough steps
settle the chain at the posture hanging from that link, its joints at their limits or where the
springs balance gravity); a near-path sample takes one step, about a uniformly random link. Some
are first turned about the vertical through their highest link (`kinematics.highest_link`,
`kinematics.turn_about_vertical`), and draped about it: a rigid turn about a vertical axis keeps
every height and joint angle, so E exactly, and a chain lying across an edge is highest where it
crosses it, so the turn puts each side of the chain on the other side of the edge — a crossing
the other way round (the fish's head inside the bowl rather than outside) that no small step
reaches.
No collision query is made here: the planner checks every sample.

**Completeness.** Focused (`near`) and grown (`toward`) samples only go where the search already
is. What keeps BIT* asymptotically complete (and optimal) is that every batch draws at least
`bitstar.UNIFORM_SHARE` of its samples with `sample`: uniform over the informed part of the search
bounds, so with positive density on the whole sublevel set {E < E(ξ_s) + u} ∩ bounds — any open
subset of it is hit with probability → 1 as batches accumulate, whatever the other shares do.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..physics.configuration import (
    JOINTS,
    POSITION,
    QUATERNION,
    distance,
    interpolate,
    quat_from_axis_angle,
    quat_multiply,
)
from ..physics.energy import EnergyModel
from ..physics.kinematics import highest_link, hold_link, link_com_frames, moment_bound, turn_about_vertical
from .neighbours import embed
from .problem import EscapeProblem

#: Near-path samples favour path states within about this fraction of u of the peak.
PEAK_TEMPERATURE = 0.1
#: The largest near-path step, as a fraction of the object's reach (measured: 0.1 → 0.25 → 0.5
#: took the ring-hook's median time to within 5 % from 2.0 to 1.9 to 1.8 s, 10 seeds).
STEP_REACH = 0.5
#: Draws per wanted sample before giving up on a (nearly) empty informed set.
MAX_DRAWS_PER_SAMPLE = 50
#: Share of near-path samples turned by an angle log-uniform from 1 mrad to π (about a random axis)
#: instead of by the step: a crossing in another orientation — the slot's box flat rather than on
#: its side, 90° about its long axis — lies beside the kept one but out of the step's reach, and the
#: bound stays in the first route found. (Measured, planner alone, 10 s, benchmark seeds, 0 → 0.5
#: → 0.75: box_slot 10 seeds, median time to within 1 % 8.2 → 3.7 → 2.9 s, runs stuck 5 % high
#: 2 → 1 → 1; ring-hook 6 seeds 6.3 → 2.4 → 2.4 s; meshed ring-hook 7.3 → 2.7 → 4.3 s; the fish,
#: 10 seeds, to 5 % of 0.1199 J 7.3 → 5.4 s (0.75, 6 seeds: 10.1 s); ring_peg 0.23 → 0.19 → 0.24 s;
#: the open starfish (frame 3, 6 seeds) 0.0029 → 0.0049 J median, its one loss.)
WIDE_TURNS = 0.5
#: Share of an articulated object's near-path samples that are draped: their joints moved by an
#: angle log-uniform from `DRAPE_MIN` to `DRAPE_MAX` (rad, the joint vector's length) down the
#: energy's gradient, a uniformly random link held in place. (Holding the highest link, as softfix
#: 0.3.6–0.3.10 did, fails where the kept crossing is level: its links are about equally high, the
#: one held is seldom the one over the edge, and half the fish's runs ended at 0.12–0.13 J (the
#: three looked at crossing level). Measured in 0.3.11, planner alone, 10 s, highest → random: the fish,
#: seeds 1–8 and 9–24, median bound 0.1215 / 0.1192 → 0.1124 (seeds 1–16) / 0.1102 J, runs within
#: 5 % of 0.1059 J 8 of 24 → 16 of 32; the 12-link chain in the bowl, 8 seeds, 0.1065 → 0.1005 J.
#: A largest bend of 1 rad or a draped share of 0.75 then were no better: 0.1121 / 0.1124 J.)
#: (Measured in 0.3.6, planner alone, 10 s, benchmark seeds, 0 → 0.5: the fish, 10 seeds (two
#: sets with), median bound 0.1211 → 0.1164 / 0.1178 J, mean 0.1200 → 0.1136 / 0.1162 J, best
#: 0.1120 → 0.0971 / 0.1035 J (0.3.5's 60 s reference run: 0.1063 J); chains in the bowl, 6 seeds:
#: 4 links 0.1233 → 0.1111 J, 8 links 0.1249 → 0.1039 J. Shares of 0.35 and 0.75 and a largest
#: step of 0.25 or 1 rad were no better.)
DRAPE_SHARE = 0.5
#: Share of an articulated object's near-path samples turned about the vertical through their
#: highest link (`kinematics.highest_link`) by an angle uniform in (−π, π]
#: (`kinematics.turn_about_vertical`, which keeps E exactly), then draped about that link. A chain
#: lying across an edge is highest where it crosses it, and a half turn about that link puts the
#: parts of the chain on either side on the other side: the fish's cold runs crossed the bowl's rim
#: head first, with the heavy head outside, and never reached the lower tail-first crossing, the
#: head inside and the body bent over the rim, which such a turn reaches in one sample
#: (benchmarks/studies/issue36_routes.md). (Measured, 200,000 states, the bench's 5 seeds, median
#: [min–max] J. Turns about a uniformly random link, share 0 → 0.2 → 0.4 → 0.6: the fish, full
#: pipeline, 0.1030 → 0.1007 → 0.0976 [0.0974–0.1032] → 0.0989; the 12-link chain 0.1003 → 0.1030
#: → 0.1009, reaching 5 % after 140,454 states instead of 62,211. About the highest link, share
#: 0.4, against a random one: the fish 0.0976 → 0.0978 [0.0974–0.1111], 5 other seeds 0.0986 →
#: 0.0975 [0.0971–0.0977], within 5 % after 59,438 states instead of 114,545; without descent
#: 0.0989 → 0.0982 [0.0974–0.0993]; the planner alone, no probe, 0.1089 → 0.1048; the 12-link chain
#: 0.1009 → 0.0994 [0.0989–0.1001], 4-link 0.1113 → 0.1105, 8-link 0.1037 → 0.1040, 2-link 0.1064
#: → 0.1069 J.)
LINK_TURNS = 0.4
DRAPE_MIN = 1e-3
DRAPE_MAX = 0.5
#: A near-path sample is draped by one step (`drape` can take more). Multi-step drapes were no
#: better. (Measured, planner alone, 85,000 states, gap to the stored reference, mean / median,
#: main's one unprojected step → a bend split over 1–8 projected steps, a fifth of them taking all
#: 8 steps at the whole bend (up to 4 rad, about the hanging posture across the rim): the fish, 10
#: seeds (100–109), 3.9 / 3.7 % → 3.6 / 3.4 %; the 12-link chain, 10 seeds, 1.0 / 0.3 % → 2.0 /
#: 0.9 %. Seeds 100–104 only: the split steps alone, fish 4.3 → 3.8 %, chain 1.0 → 1.6 %; every
#: drape 1–8 whole steps, fish 6.6 %, chain 0.9 %; one projected step (this), fish 4.4 %, chain
#: 1.6 %. All within the seed-to-seed spread.)
#: The joint step (rad) of the central differences of the draping gradient.
DRAPE_DIFFERENCE = 1e-5


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """n uniformly distributed unit quaternions (x, y, z, w), shape (n, 4)."""
    u1, u2, u3 = rng.random(n), rng.random(n), rng.random(n)
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    return np.stack([a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2),
                     b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)], axis=1)  # fmt: skip


def drape(energy: EnergyModel, configs: np.ndarray, angle: np.ndarray, lower: np.ndarray,
          upper: np.ndarray, link: np.ndarray, steps: np.ndarray | int = 1) -> np.ndarray:  # fmt: skip
    """Each of `configs` (N, 7 + nj) bent about its link `link[i]` (0 = the base) by up to
    `steps[i]` projected descent steps of the energy with that link held in place: each step moves
    the joints `angle[i]` rad (the joint step's length) down the energy's gradient projected on the
    joint box [`lower`, `upper`] (rad) — components pushing out of the box at a limit dropped —
    clipped to the box, and the base moved so the held link stays where it was. A step that would
    not lower the energy is not taken and halves that configuration's `angle`, so the energy falls
    monotonically, and enough steps settle the chain at the posture hanging from the held link
    (a stationary point of E on the box, with the held link's frame fixed). One step of a
    configuration is the same for any `steps` ≥ 1, so `steps = j` gives the j-th iterate.
    Collisions are left to the planner's checks."""
    chain = energy.chain
    n, nj = configs.shape[0], configs.shape[1] - 7
    positions, orientations = link_com_frames(chain, configs)
    rows = np.arange(n)
    held_at, held_as = positions[rows, link], orientations[rows, link]
    count = np.broadcast_to(np.asarray(steps, dtype=int), (n,))
    length = np.asarray(angle, dtype=float).copy()
    current = configs.copy()
    level = energy.total(current)
    joints = np.arange(nj)
    for step in range(int(count.max(initial=0))):
        live = np.flatnonzero(count > step)
        m = len(live)
        # ∂E/∂α by central differences, each probe re-based on the held link.
        probes = np.repeat(current[live, None, :], 2 * nj, axis=1)
        probes[:, joints, 7 + joints] += DRAPE_DIFFERENCE
        probes[:, nj + joints, 7 + joints] -= DRAPE_DIFFERENCE
        each = np.repeat(live, 2 * nj)
        probes = hold_link(chain, probes.reshape(m * 2 * nj, -1), link[each], held_at[each], held_as[each])
        values = energy.total(probes).reshape(m, 2 * nj)
        gradient = (values[:, :nj] - values[:, nj:]) / (2 * DRAPE_DIFFERENCE)
        alpha = current[live][:, JOINTS]
        blocked = ((alpha >= upper) & (gradient < 0)) | ((alpha <= lower) & (gradient > 0))
        gradient[blocked] = 0.0
        norm = np.linalg.norm(gradient, axis=1, keepdims=True)
        moving = norm[:, 0] > 1e-12
        gradient /= np.maximum(norm, 1e-12)
        trial = current[live].copy()
        trial[:, JOINTS] = np.clip(alpha - gradient * length[live, None], lower, upper)
        trial = hold_link(chain, trial, link[live], held_at[live], held_as[live])
        after = energy.total(trial)
        better = moving & (after < level[live])
        current[live[better]] = trial[better]
        level[live[better]] = after[better]
        length[live[~better]] *= 0.5
    return current


def link_offset_bound(problem: EscapeProblem) -> float:
    """D = max |Σ mᵢ (cᵢ − c₀)| / M (m) over the joint box: how far below the base the object's
    centre of mass can hang in any orientation (`kinematics.moment_bound`: exact for a planar
    chain whose limits allow its aligned posture, the straight chain or fish; conservative
    otherwise; 0 for a rigid object)."""
    chain = problem.world.chain
    return moment_bound(chain, problem.joint_lower, problem.joint_upper).value / chain.total_mass


class InformedSampler:
    """Draws configurations of the informed set of one escape problem (seeded)."""

    def __init__(self, problem: EscapeProblem, rng: np.random.Generator) -> None:
        self.problem = problem
        self.rng = rng
        energy = problem.world.energy
        self.weight = energy.gravity * energy.chain.total_mass  # M g, N
        self.offset = link_offset_bound(problem)
        self.draws = 0

    def height_cap(self, bound: float) -> float:
        """The highest base z (m) of a state with E < E(ξ_s) + bound (J)."""
        if not math.isfinite(bound):
            return math.inf
        return (self.problem.start_energy + bound) / self.weight + self.offset

    def near(self, states: np.ndarray, n: int, bound: float, reach: float) -> np.ndarray:
        """Up to n informed configurations near the high-energy ones of `states` (K, 7 + nj), the
        states along the best path: where a slightly lower crossing is likeliest. Each is one of
        `states` drawn with weight exp(−(u − rise) / (0.1 u)) and moved by a random step whose
        size is log-uniform from 0.5 mm to half the object's `reach` (m) — rotations by that step
        over the reach (rad), or for a `WIDE_TURNS` share by up to π. An articulated object's
        samples are then, for a `LINK_TURNS` share, turned about the vertical through their
        highest link (`kinematics.highest_link`, `kinematics.turn_about_vertical`), and those and a
        `DRAPE_SHARE` of the rest draped (`drape`, one step about that link, for the rest a
        uniformly random one)."""
        p = self.problem
        rise = p.world.energy.total(states) - p.start_energy
        weights = np.exp(-(bound - rise) / max(PEAK_TEMPERATURE * bound, 1e-12))
        picks = self.rng.choice(len(states), size=2 * n, p=weights / weights.sum())
        base = states[picks].copy()
        step = np.exp(self.rng.uniform(math.log(5e-4), math.log(max(STEP_REACH * reach, 1e-3)), 2 * n))
        base[:, POSITION] += self.rng.normal(size=(2 * n, 3)) * step[:, None] / math.sqrt(3)
        axes = self.rng.normal(size=(2 * n, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        angle = self.rng.normal(size=2 * n) * step / max(reach, 1e-3)
        wide = self.rng.random(2 * n) < WIDE_TURNS
        angle[wide] = np.exp(self.rng.uniform(math.log(1e-3), math.log(math.pi), int(wide.sum())))
        turn = quat_from_axis_angle(axes, angle)
        base[:, QUATERNION] = quat_multiply(turn, base[:, QUATERNION])
        base[:, QUATERNION] /= np.linalg.norm(base[:, QUATERNION], axis=1, keepdims=True)
        if base.shape[1] > 7:
            base[:, JOINTS] += self.rng.normal(size=base[:, JOINTS].shape) * step[:, None] / max(reach, 1e-3)
            base[:, JOINTS] = np.clip(base[:, JOINTS], p.joint_lower, p.joint_upper)
            draped = self.rng.random(2 * n) < DRAPE_SHARE
            held = self.rng.integers(0, p.world.chain.link_count, 2 * n)
            turned = self.rng.random(2 * n) < LINK_TURNS
            if turned.any():
                heading = self.rng.uniform(-math.pi, math.pi, int(turned.sum()))
                held[turned] = highest_link(p.world.chain, base[turned])
                base[turned] = turn_about_vertical(p.world.chain, base[turned], held[turned], heading)
                draped |= turned
            if draped.any():
                count = int(draped.sum())
                bend = np.exp(self.rng.uniform(math.log(DRAPE_MIN), math.log(DRAPE_MAX), count))
                base[draped] = drape(
                    p.world.energy, base[draped], bend, p.joint_lower, p.joint_upper, held[draped]
                )
        inside = np.all((base[:, POSITION] >= p.lower) & (base[:, POSITION] <= p.upper), axis=1)
        base = base[inside]
        self.draws += 2 * n
        informed: np.ndarray = base[(p.world.energy.total(base) - p.start_energy) < bound][:n]
        return informed

    def toward(self, reached: np.ndarray, n: int, bound: float, step: float) -> np.ndarray:
        """Up to n informed configurations that grow the searched region as RRT grows its tree:
        for each of n uniform informed targets, the state `step` (OMPL's distance, m + rad) from
        the nearest `reached` configuration towards it (or the target, if nearer). The nearest
        reached state of a random target is most often one on the region's frontier, so these
        samples push into narrow passages out of the start's basin, where uniform ones are rare."""
        targets = self.sample(n, bound)
        if not len(targets) or not len(reached):
            return targets
        _, nearest = cKDTree(embed(reached)).query(embed(targets), 1)
        origins = reached[np.asarray(nearest).reshape(-1)]
        gap = distance(origins, targets)
        out = np.array([interpolate(a, b, np.array([min(1.0, step / d) if d > 0 else 1.0]))[0]
                        for a, b, d in zip(origins, targets, gap)])  # fmt: skip
        grown: np.ndarray = out[(self.problem.world.energy.total(out) - self.problem.start_energy) < bound]
        return grown

    def sample(self, n: int, bound: float) -> np.ndarray:
        """Up to n configurations (n', 7 + nj) with E − E(ξ_s) < bound (J), uniform in the
        informed part of the search bounds; fewer (maybe none) if that part is nearly empty."""
        p = self.problem
        lo, hi = p.lower.copy(), p.upper.copy()
        hi[2] = min(hi[2], self.height_cap(bound))
        if hi[2] <= lo[2]:
            return np.empty((0, 7 + len(p.joint_lower)))
        out, wanted = [], n
        for _ in range(MAX_DRAWS_PER_SAMPLE):
            m = max(2 * wanted, 64)
            self.draws += m
            configs = np.concatenate(
                [self.rng.uniform(lo, hi, (m, 3)), random_quaternions(self.rng, m),
                 self.rng.uniform(p.joint_lower, p.joint_upper, (m, len(p.joint_lower)))], axis=1,
            )  # fmt: skip
            rise = p.world.energy.total(configs) - p.start_energy
            kept = configs[rise < bound]
            out.append(kept[:wanted])
            wanted -= len(out[-1])
            if wanted <= 0:
                break
        return np.concatenate(out)
