"""Band shapes for scene configs: regular rings of control points, and a scene's band remade with
another number of points (the authors' "escape energy against the number of control points"
study). Lengths in m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from .specs import BandSpec, Scene


def ring_points(centre: Sequence[float], radius: float, n: int, z: float,
                phase: float = 0.0) -> tuple[tuple[float, float, float], ...]:  # fmt: skip
    """The n vertices of a regular n-gon of circumradius `radius` (m) in the horizontal plane at
    height `z` (m), centred on `centre` = (x, y) (m), counter-clockwise from the angle `phase`
    (rad, from +x)."""
    if n < 3:
        raise ValueError(f"a ring needs at least 3 points, not {n}")
    cx, cy = float(centre[0]), float(centre[1])
    angles = phase + 2 * math.pi * np.arange(n) / n
    return tuple((cx + radius * math.cos(a), cy + radius * math.sin(a), float(z)) for a in angles)


def circumradius(perimeter: float, n: int) -> float:
    """The circumradius (m) of the regular n-gon of the given perimeter (m)."""
    return perimeter / (2 * n * math.sin(math.pi / n))


def inradius(perimeter: float, n: int) -> float:
    """The inradius (m) of the regular n-gon of the given perimeter (m): its sides' distance from
    its centre."""
    return perimeter / (2 * n * math.tan(math.pi / n))


def enclosing_perimeter(radius: float, n: int) -> float:
    """2 n r tan(π/n): the least perimeter (m) of a convex polygon of at most n vertices that
    contains a disc of `radius` r (m) — the regular n-gon circumscribed about it. (A polygon with
    exterior angles θᵢ, Σθᵢ = 2π, containing the disc contains the one with the same edge
    directions whose edges all touch the disc, of perimeter 2 r Σ tan(θᵢ/2) ≥ 2 n r tan(π/n) by
    Jensen, tan being convex on [0, π/2); n tan(π/n) decreases with n.)"""
    return 2 * n * radius * math.tan(math.pi / n)


def total_rest_length(band: BandSpec) -> float:
    """Λ = Σ ℓ₀ⱼ over the band's segments (m)."""
    return float(np.sum(np.broadcast_to(np.asarray(band.rest_length, dtype=float), (band.segment_count,))))


def band_variant(scene: Scene, n: int) -> Scene:
    """The scene with its closed band remade with `n` control points: a regular n-gon with the
    band's total rest length Λ as its perimeter (every segment at its rest length Λ/n: no elastic
    energy), in the horizontal plane at the mean height of the band's points, centred on their
    mean (x, y), its first vertex in the direction of the band's first point; the band's other
    properties (stiffness, radius, total mass) unchanged. ValueError for an open band."""
    band = scene.object
    if not isinstance(band, BandSpec) or not band.closed:
        raise ValueError(f"scene {scene.name!r}: band_variant needs a closed band")
    points = np.asarray(band.points, dtype=float)
    centre = points.mean(axis=0)
    first = points[0] - centre
    rest = total_rest_length(band)
    ring = ring_points(centre[:2], circumradius(rest, n), n, float(centre[2]),
                       phase=math.atan2(first[1], first[0]))  # fmt: skip
    return replace(scene, name=f"{scene.name}_{n}", object=replace(band, points=ring, rest_length=rest / n))
