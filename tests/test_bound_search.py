"""The certified lower bound's cells and search, on obstacles made of boxes with exact distances.

Planted cases where a careless proof would be wrong: the closed form at the tolerance (a bound that
ignored the tolerance would still pass "L ≤ m g H"), a lid hole narrower than the sphere by 1.5
tolerances (passable with each side within the tolerance: it must not be called a cage), a closed
box (a cage: it must be proven), and excluded cells sampled against the exact model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.bounds.cells import Cells, face_boxes, on_cube, rotation_centres, rotation_sine
from softfix_cli.bounds.search import Balls, excluded_cells, lower_bound
from softfix_cli.physics.configuration import quat_rotate

G = 9.81


class BoxPiece:
    """An axis-aligned box with its exact signed distance (m): a convex function of the point."""

    convex_distance = True

    def __init__(self, name: str, centre: list[float], half: list[float]) -> None:
        self.name, self.c, self.h = name, np.asarray(centre, float), np.asarray(half, float)

    def sd_upper(self, points: np.ndarray, cap: float = math.inf) -> np.ndarray:
        q = np.abs(points - self.c) - self.h
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def cup(a: float, t: float, height: float, hole: float | None = None) -> list[BoxPiece]:
    """A square cup: floor top at z = 0, inner half-width a, walls t thick up to `height`; with
    `hole` a lid t thick on top (z from height to height + t) with a square hole of half-width
    `hole` at its centre (0: no hole)."""
    pieces = [BoxPiece("floor", [0, 0, -t / 2], [a + t, a + t, t / 2])]
    for s in (-1, 1):
        pieces.append(BoxPiece("wall x", [s * (a + t / 2), 0, height / 2], [t / 2, a + t, height / 2]))
        pieces.append(BoxPiece("wall y", [0, s * (a + t / 2), height / 2], [a + t, t / 2, height / 2]))
    if hole is not None:
        z, w = height + t / 2, a + t
        if hole == 0:
            pieces.append(BoxPiece("lid", [0, 0, z], [w, w, t / 2]))
        else:  # four slabs around the hole
            for s in (-1, 1):
                pieces.append(BoxPiece("lid x", [s * (hole + w) / 2, 0, z], [(w - hole) / 2, w, t / 2]))
                pieces.append(BoxPiece("lid y", [0, s * (hole + w) / 2, z], [hole, (w - hole) / 2, t / 2]))
    return pieces


def sphere_bound(pieces, r: float, m: float, tol: float, top: float, **budget) -> tuple:
    a = 0.06  # reach box: the obstacles' bounds inflated by the sphere's radius
    lo = np.array([-a - r, -a - r, -0.01 - r])
    hi = np.array([a + r, a + r, top + r])
    start = np.array([0.0, 0.0, r, 0.0, 0.0, 0.0, 1.0])
    balls = Balls(np.zeros((1, 3)), np.array([r]), np.zeros(1, int))
    return lower_bound(start, m * G * r, m * G, lo, hi, balls, pieces, tol, **budget), start


def test_the_bound_approaches_the_closed_form_at_the_tolerance_and_never_exceeds_it() -> None:
    # A 2 cm sphere (0.2 kg) in a cup 0.15 m deep: it escapes over the rim at m g (H − tol), the
    # rim grazed within the tolerance.
    r, m, tol, height = 0.02, 0.2, 0.001, 0.15
    result, _ = sphere_bound(cup(0.05, 0.01, height), r, m, tol, height, max_cells=20_000, time_limit=1e9)
    truth_at_tolerance = m * G * (height - tol)
    assert not result.caged
    assert result.lower_J <= truth_at_tolerance + 1e-9
    assert result.lower_J >= 0.97 * truth_at_tolerance, result


def test_a_hole_narrower_than_the_sphere_by_less_than_two_tolerances_is_not_a_cage() -> None:
    # A lid on the cup with a hole 1.5 tolerances narrower than the sphere: centred in it, the sphere
    # penetrates each side by 0.75 tol, within the tolerance, so it escapes — the bound must stay
    # finite (and below the lift to the lid's top, m g (H + t − tol) with the start at z = r).
    r, m, tol, height, t = 0.02, 0.2, 0.001, 0.15, 0.01
    hole = r - 0.75 * tol
    result, _ = sphere_bound(cup(0.05, t, height, hole=hole), r, m, tol, height + t, max_cells=20_000,
                             time_limit=1e9)  # fmt: skip
    assert not result.caged and math.isfinite(result.lower_J)
    assert result.lower_J <= m * G * (height + t - tol) + 1e-9


def test_a_closed_box_is_proven_caged() -> None:
    r, m, tol, height, t = 0.02, 0.2, 0.001, 0.15, 0.01
    result, _ = sphere_bound(cup(0.05, t, height, hole=0.0), r, m, tol, height + t, max_cells=50_000,
                             time_limit=1e9)  # fmt: skip
    assert result.caged and result.lower_J == math.inf


def test_a_hole_narrower_than_the_sphere_by_more_than_two_tolerances_is_a_cage() -> None:
    # 3 tolerances narrower: centred, each side takes 1.5 tol > tol — no free way through.
    r, m, tol, height, t = 0.02, 0.2, 0.001, 0.15, 0.01
    result, _ = sphere_bound(cup(0.05, t, height, hole=r - 1.5 * tol), r, m, tol, height + t,
                             max_cells=60_000, time_limit=1e9)  # fmt: skip
    assert result.caged


def test_sampled_configurations_of_excluded_cells_are_in_collision() -> None:
    # Random boxes and a bar of three balls (off its centre of mass, so rotation matters): every
    # configuration sampled in a cell the rule excludes has a ball deeper than the tolerance in
    # some box (a lower bound on the bar's penetration, so it is in collision).
    rng = np.random.default_rng(3)
    pieces = [BoxPiece(f"b{k}", rng.uniform(-0.1, 0.1, 3), rng.uniform(0.02, 0.06, 3)) for k in range(6)]
    balls = Balls(np.array([[-0.04, 0, 0], [0, 0, 0], [0.05, 0.01, 0]]), np.array([0.012, 0.015, 0.01]),
                  np.zeros(3, int))  # fmt: skip
    tol = 0.001
    cells = Cells()
    lo, hi = face_boxes()
    for _ in range(300):  # random cells: a position box and a dyadic rotation box
        centre, half = rng.uniform(-0.12, 0.12, 3), rng.uniform(0.0005, 0.006, 3)
        f = rng.integers(8)
        depth = rng.integers(2, 7)
        rlo, rhi = lo[f].copy(), hi[f].copy()
        for axis in range(4):
            if rlo[axis] != rhi[axis]:
                k = rng.integers(0, 2**depth)
                rlo[axis], rhi[axis] = -1 + 2 * k / 2**depth, -1 + 2 * (k + 1) / 2**depth
        cells.add((centre - half)[None], (centre + half)[None], rlo[None], rhi[None])
    idx = np.arange(len(cells))
    excluded = excluded_cells(cells, idx, balls, pieces, tol).excluded
    assert 20 < excluded.sum() < len(idx)  # the test exercises both outcomes
    for c in idx[excluded]:
        for k in range(38):  # the position box's corners (where the corner rule is tightest), then inside
            corner = np.array([(k >> i) & 1 for i in range(3)], dtype=bool)
            p = (
                np.where(corner, cells.pos_hi[c], cells.pos_lo[c])
                if k < 8
                else rng.uniform(cells.pos_lo[c], cells.pos_hi[c])
            )
            x = rng.uniform(cells.rot_lo[c], cells.rot_hi[c])
            q = x / np.linalg.norm(x)
            world = p + quat_rotate(np.repeat(q[None], 3, 0), balls.centres)
            depth = max(float(np.max(balls.radii - piece.sd_upper(world))) for piece in pieces)
            assert depth > tol


class TriangleCorners:
    """Triangles of size 0 (points) at the eight corners and the centre of a box, as one piece
    whose distance is the least over them (a soup's): not a convex function of the point, so its
    values at the corners and the centre say nothing of the rest of the box. `convex_distance`
    may be set to plant a careless proof."""

    name = "soup"

    def __init__(self, lo: np.ndarray, hi: np.ndarray, convex_distance: bool) -> None:
        self.convex_distance = convex_distance
        corners = [np.where([(k >> i) & 1 for i in range(3)], hi, lo) for k in range(8)]
        self.points = np.array([*corners, 0.5 * (lo + hi)])

    def sd_upper(self, points: np.ndarray, cap: float = math.inf) -> np.ndarray:
        return np.linalg.norm(points[:, None, :] - self.points[None], axis=2).min(axis=1)


@pytest.mark.parametrize("careless", [False, True])
def test_the_corner_rule_is_not_used_where_distance_is_not_convex(careless: bool) -> None:
    # A ball of 5 mm in a 10 cm cell with a triangle at each corner and at the centre: the centre
    # pose and every corner are in contact, but at a face's centre the ball is 5 cm from them all —
    # free. Read as convex (the careless proof), the corners would exclude the cell; the soup's own
    # flag keeps it.
    lo, hi = np.full(3, -0.05), np.full(3, 0.05)
    cells = Cells()
    cells.add(lo[None], hi[None], -np.ones((1, 4)), np.ones((1, 4)))
    balls = Balls(np.zeros((1, 3)), np.array([0.005]), np.zeros(1, int))
    piece = TriangleCorners(lo, hi, convex_distance=careless)
    assert piece.sd_upper(np.array([[0.05, 0.0, 0.0]]))[0] - 0.005 > 0.04  # a free pose of the cell
    excluded = excluded_cells(cells, np.arange(1), balls, [piece], 0.001).excluded
    assert bool(excluded[0]) is careless


def test_rotation_cells_cover_every_rotation_and_bound_its_angle() -> None:
    # Random quaternions lie in a face box of their cube point (or its negative), and the angle
    # from any point of a dyadic rotation box to its centre is within the box's bound (corners and
    # points within 1e-9 of facets included).
    rng = np.random.default_rng(5)
    lo, hi = face_boxes()
    for q in rng.normal(size=(2000, 4)):
        q /= np.linalg.norm(q)
        x = on_cube(q)
        assert np.any(np.all((lo - 1e-12 <= x) & (x <= hi + 1e-12), axis=1))
    for _ in range(400):
        f, depth = rng.integers(8), rng.integers(0, 6)
        rlo, rhi = lo[f].copy(), hi[f].copy()
        for axis in range(4):
            if rlo[axis] != rhi[axis]:
                k = rng.integers(0, 2**depth)
                rlo[axis], rhi[axis] = -1 + 2 * k / 2**depth, -1 + 2 * (k + 1) / 2**depth
        c = rotation_centres(rlo[None], rhi[None])[0]
        bound = rotation_sine(rlo[None], rhi[None])[0]
        points = rng.uniform(rlo, rhi, size=(200, 4))
        snap = rng.random(points.shape) < 0.3  # onto facets, and some to within 1e-9 of them
        points = np.where(snap, np.where(rng.random(points.shape) < 0.5, rlo, rhi), points)
        points = np.clip(points + rng.uniform(-1e-9, 1e-9, points.shape) * (rlo != rhi), rlo, rhi)
        v = points / np.linalg.norm(points, axis=1, keepdims=True)
        sine = np.linalg.norm(v - (v @ c)[:, None] * c, axis=1)
        assert np.all(v @ c > 0) and np.all(sine <= bound + 1e-9)


def test_split_cells_keep_exactly_the_neighbours_that_meet() -> None:
    # After random splits, the neighbour sets are exactly the pairs of alive cells that meet
    # (checked against the all-pairs test), across the eight faces' seams too.
    rng = np.random.default_rng(9)
    cells = Cells()
    rlo, rhi = face_boxes()
    first = cells.add(np.repeat([[-1.0, -1, -1]], 8, 0), np.repeat([[1.0, 1, 1]], 8, 0), rlo, rhi)
    cells.link_all(first)
    for _ in range(150):
        alive = np.flatnonzero(cells.alive)
        cells.split(int(rng.choice(alive)), bool(rng.random() < 0.6))
    alive = np.flatnonzero(cells.alive)
    met = cells.meet(alive, alive)
    for i, row in zip(alive, met):
        expected = {int(j) for j in alive[row] if j != i}
        assert cells.neighbours[int(i)] == expected


@pytest.mark.parametrize("spin", [False, True])
def test_a_start_cell_holds_the_start(spin: bool) -> None:
    cells = Cells()
    rlo, rhi = face_boxes()
    cells.add(np.repeat([[-1.0, -1, -1]], 8, 0), np.repeat([[1.0, 1, 1]], 8, 0), rlo, rhi)
    q = np.array([0.3, -0.5, 0.1, 0.8]) if spin else np.array([0.0, 0.0, 0.0, 1.0])
    q /= np.linalg.norm(q)
    assert cells.containing(np.zeros(3), q)
