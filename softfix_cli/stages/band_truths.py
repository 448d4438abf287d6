"""Closed forms and hand estimates of the band scenes' escape energies (J), from the scenes' own
parameters.

`capped_band_truth` is a proven closed form (the validation scene
`scenes/validation/band_capped_cylinder.yaml`); the others are hand estimates along one explicit
escape route each, the derivations in their docstrings and in the configs' headers: a planner may
find a cheaper route (tilting, peeling), so they are references to compare with, not truths.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics.band import BandModel
from ..scene.band_shapes import enclosing_perimeter, total_rest_length
from ..scene.meshes import obj_objects
from ..scene.specs import BandSpec, ObstacleSpec, Scene


def least_stretch_energy(length: float, rest_total: float, segments: int, stiffness: float) -> float:
    """min Σⱼ ½ k max(0, Lⱼ − ℓ₀ⱼ)² over segment lengths with Σ Lⱼ = `length` (J): the stretches
    sⱼ = Lⱼ − ℓ₀ⱼ sum to L − Λ (Λ = `rest_total`, m), and g(s) = max(0, s)² is convex, so by Jensen
    Σ g(sⱼ) ≥ S g((L − Λ)/S), with equality for equal stretches. `segments` S, `stiffness` k N/m."""
    stretch = max(0.0, (length - rest_total) / segments)
    return segments * 0.5 * stiffness * stretch**2


def _band(scene: Scene) -> BandSpec:
    if not isinstance(scene.object, BandSpec):
        raise ValueError(f"scene {scene.name!r}: the object is not a band")
    return scene.object


def _obstacle(scene: Scene, asset: str) -> ObstacleSpec:
    for obstacle in scene.obstacles:
        if obstacle.asset == asset:
            if not np.allclose(obstacle.orientation, (0.0, 0.0, 0.0, 1.0)):
                why = "must stand upright (orientation [0, 0, 0, 1])"
                raise ValueError(f"scene {scene.name!r}: the {asset} {why}")
            return obstacle
    raise ValueError(f"scene {scene.name!r}: no obstacle is the asset {asset!r}")


def _params(obstacle: ObstacleSpec, defaults: dict[str, float]) -> dict[str, float]:
    return {**defaults, **obstacle.params}


def winding_number(points: np.ndarray, centre: np.ndarray) -> int:
    """The winding number of the closed polygon `points` (N, 2) m about `centre` (2,) m (the sum of
    the signed angles its edges subtend, over 2π)."""
    a = points - centre
    b = np.roll(a, -1, axis=0)
    angles = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b))
    return int(round(float(angles.sum()) / (2 * math.pi)))


CAPPED_POST_DEFAULTS = {"plate_width": 0.5, "plate_thickness": 0.02, "post_radius": 0.01,
                        "post_height": 0.1, "cap_radius": 0.06, "cap_height": 0.24}  # fmt: skip


def capped_band_truth(scene: Scene, tolerance: float = 0.0) -> float:
    """The escape energy (J) of a massless closed band around a capped post (asset `capped_post`):

        E* = N · ½ k · max(0, (2 N ρ tan(π/N) − Λ) / N)²,   ρ = R_c + r − τ,

    for N control points, stiffness k (N/m), total rest length Λ = Σ ℓ₀ⱼ (m), cap radius R_c,
    band radius r and collision tolerance τ (m; 0: the exact geometry, the truth; the tolerance
    the analysis used: the least energy a correct upper bound may reach, its floor).

    Assumptions (checked: ValueError otherwise): the band is closed and has no mass; the post
    stands upright; at the start every point lies below the cap's cylindrical part and the band's
    projection on the plate winds once round the post's axis; the cap's cylindrical part is at
    least P/2 long and the plate at least P wide, P = 2 N (R_c + r) tan(π/N). Collision as the
    band's model has it: every segment is a capsule of radius r, a state is free when no capsule
    penetrates an obstacle deeper than τ < r; the band may pass through itself.

    Lower bound. Along any continuous escape path whose energy stays below E*, the band's length
    L = Σ Lⱼ stays below P_τ = 2 N ρ tan(π/N) (E ≥ N ½ k max(0, (L − Λ)/N)² by Jensen,
    `least_stretch_energy`; E* > 0 makes that strict), hence below P ≤ 2 h and ≤ W (h the
    cylinder's length, W the plate's width). The axis is inside the obstacles (plate, post, cap)
    from the plate's bottom z_p to the cap's top, so the projection's winding number w about the
    axis can change only when a point is above the cap's cylinder top z_t or below z_p. Every goal
    state (beyond a side face: w = 0; beyond the top or bottom face) has a point above z_t or below
    z_p; let t₁ be the first moment one point reaches z_t or z_p: until then w = 1.
    (i) A point at z_p, being free, lies outside the plate's footprint, at least W/2 from the
    axis; a closed curve winding round the axis through a point W/2 from it also crosses the
    opposite ray, so L > W — excluded. (ii) A point at z_t: a closed curve of length L spans at
    most L/2 < h in height, so every point lies in the cap's cylindrical slab, where being free
    means being at least ρ from the axis (the nearest cap point of a point in the slab is level
    with it). The projected polygon (segments do not lengthen under projection, and segments
    between points in the slab stay in it) avoids the disc of radius ρ and winds once round its
    centre, so once round every point of it: its convex hull, a convex polygon of at most N
    vertices, contains the disc, and a closed polygon is at least as long as its convex hull:
    L ≥ P_τ (`enclosing_perimeter`) — excluded. So every escape path reaches E*.

    Attained (for τ = 0): stretch the band horizontally below the cap into the regular N-gon
    whose sides touch the circle of radius R_c + r (E rises monotonically to E*), lift it over the
    cap (E stays E*) until it is above the obstacles' box (the goal), let go.

    Why the cap must be tall: over a thin disc cap (thickness t) the band can pass through states
    far shorter than P — one strand straight across the cap's top face, the rest under it round
    the post: about 2ρ + 2 (t + 2r) + 2 √(ρ² + (R + r)²) (0.27 m for these numbers against
    P = 0.43 m) — so there the horizontal N-gon is no bound.
    """
    band = _band(scene)
    if not band.closed:
        raise ValueError(f"scene {scene.name!r}: capped_band_truth needs a closed band")
    if band.mass != 0:
        raise ValueError(f"scene {scene.name!r}: capped_band_truth holds for a massless band (mass: 0)")
    post = _obstacle(scene, "capped_post")
    p = _params(post, CAPPED_POST_DEFAULTS)
    n = band.point_count
    exact = enclosing_perimeter(p["cap_radius"] + band.radius, n)
    if p["cap_height"] < exact / 2 or p["plate_width"] < exact:
        raise ValueError(
            f"scene {scene.name!r}: the proof needs cap_height >= {exact / 2:.6g} m and plate_width >= "
            f"{exact:.6g} m (half and all of the enclosing perimeter 2 N (R_c + r) tan(pi/N))"
        )
    origin = np.asarray(post.position, dtype=float)
    points = np.asarray(band.points, dtype=float)
    slab_bottom = origin[2] + p["post_height"] + p["cap_radius"]
    if np.any(points[:, 2] >= slab_bottom) or np.any(points[:, 2] <= origin[2] - p["plate_thickness"]):
        raise ValueError(f"scene {scene.name!r}: the band must start between the plate and the cap")
    if winding_number(points[:, :2], origin[:2]) not in (1, -1):
        raise ValueError(f"scene {scene.name!r}: the band must start wound once round the post")
    if not 0 <= tolerance < band.radius:
        raise ValueError(f"tolerance = {tolerance!r} m: the proof needs 0 <= tolerance < the band's radius")
    perimeter = enclosing_perimeter(p["cap_radius"] + band.radius - tolerance, n)
    return least_stretch_energy(perimeter, total_rest_length(band), n, band.stiffness)


def _start_energy(band: BandSpec, gravity: float) -> float:
    """E of the band's start (J)."""
    return BandModel.of(band, gravity).total_one(np.asarray(band.points, dtype=float).ravel())


def _pass_energy(band: BandSpec, gravity: float, rim_radius: float, height: float) -> float:
    """E (J) of the band stretched into the horizontal regular N-gon whose sides touch the circle
    of radius `rim_radius` + r (the least stretch that passes a round rim level with it, as in
    `capped_band_truth`), all its points at `height` (m)."""
    n = band.point_count
    length = enclosing_perimeter(rim_radius + band.radius, n)
    stretch = least_stretch_energy(length, total_rest_length(band), n, band.stiffness)
    return stretch + band.mass * gravity * height


def hourglass_estimate(scene: Scene) -> dict[str, float]:
    """A hand estimate (J) of a closed band's escape from an hourglass given as a mesh obstacle
    named 'hourglass' (upright, `scenes/meshes/hourglass.obj`): `lower`, over the bottom rim;
    `upper`, over the top rim; `escape`, the cheaper.

    Route: the band, a horizontal regular N-gon, slides along a cone to a rim and passes it; to
    pass a rim of radius R it must be the N-gon whose sides touch the circle of radius R + r
    (the inflated frustum's widest section is the rim's, R + r; the frustum below or above it is
    narrower), so at the rim E = N ½ k ((2 N (R + r) tan(π/N) − Λ)/N)² + M g z_rim. Along a cone
    the N-gon's inradius follows the cone's inflated radius, linear in z, so E is convex in z and
    its largest value on the way is at the start or at the rim: the estimate is
    max(0, E_rim − E_start). For the bottom rim gravity helps (z_rim below the start); for the top
    it costs M g (z_top − z_start). R and the rims' heights are read from the mesh's vertices
    (the rim's 64-gon lies inside the circle R, so the route's true need is at most this).
    Not a proof: a band may tilt or peel over a rim one side first, more cheaply."""
    band = _band(scene)
    if not band.closed:
        raise ValueError(f"scene {scene.name!r}: hourglass_estimate needs a closed band")
    glass = next((o for o in scene.obstacles if o.name == "hourglass" and o.mesh is not None), None)
    if glass is None or not np.allclose(glass.orientation, (0.0, 0.0, 0.0, 1.0)):
        raise ValueError(f"scene {scene.name!r}: needs an upright mesh obstacle named 'hourglass'")
    vertices = np.concatenate(obj_objects(str(glass.mesh))) * np.asarray(glass.scale)
    vertices += np.asarray(glass.position)
    radius = np.linalg.norm(vertices[:, :2] - np.asarray(glass.position)[:2], axis=1)
    start = _start_energy(band, scene.gravity)
    out = {}
    for side, z in (("lower", vertices[:, 2].min()), ("upper", vertices[:, 2].max())):
        rim = float(radius[np.isclose(vertices[:, 2], z)].max())
        out[side] = max(0.0, _pass_energy(band, scene.gravity, rim, float(z)) - start)
    out["escape"] = min(out["lower"], out["upper"])
    return out


EAR_DEFAULTS = {"head_width": 0.2, "head_depth": 0.12, "head_height": 0.2, "stem_radius": 0.004, "gap": 0.012,
                "pinna_front": 0.01, "pinna_length": 0.06, "pinna_height": 0.07,
                "pinna_thickness": 0.008}  # fmt: skip


def _even_points(path: np.ndarray, n: int) -> np.ndarray:
    """n points (n, 3) spread evenly by length over the open polyline `path` (K, 3) m, its two ends
    excluded (where n free points of a band taut along it would lie)."""
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=1)
    at = np.concatenate([[0.0], np.cumsum(lengths)])
    s = at[-1] * np.arange(1, n + 1) / (n + 1)
    return np.stack([np.interp(s, at, path[:, k]) for k in range(3)], axis=1)


def mask_ear_estimate(scene: Scene) -> float:
    """A hand estimate (J) of an open band's escape from behind an ear (asset `ear`, upright), its
    ends fixed in front of the ear.

    The band enters the crease behind the pinna past the pinna's edge at two places (one from
    each end); to come off, those must travel round the pinna's outline and meet behind it — over
    the top and bottom back corners, the band then runs from each end to the corner point
    (x_b − r, ±(h/2 + r)) of the pinna's outline inflated by the band radius r, in the pinna's
    mid-plane, and down its back edge: L* = |e₀ − C₊| + 2 (h/2 + r) + |C₋ − e₁| (each end to its
    nearer corner). Along the way the length grows as the two places move back, so the pass is
    there: E ≈ S ½ k max(0, (L* − Λ)/S)² + M g z̄ − E_start, the N points spread evenly along the
    route for z̄. Not a bound: the inflated corners are rounded (the band may cut them by a
    fraction of r) and the band may pass tilted."""
    band = _band(scene)
    if band.closed:
        raise ValueError(f"scene {scene.name!r}: mask_ear_estimate needs an open band")
    ear = _obstacle(scene, "ear")
    p = _params(ear, EAR_DEFAULTS)
    origin = np.asarray(ear.position, dtype=float)
    r = band.radius
    back = p["pinna_front"] - p["pinna_length"] - r
    mid = p["gap"] + p["pinna_thickness"] / 2
    top = origin + (back, mid, p["pinna_height"] / 2 + r)
    bottom = origin + (back, mid, -p["pinna_height"] / 2 - r)
    e0, e1 = np.asarray(band.ends, dtype=float)
    if np.linalg.norm(e0 - top) + np.linalg.norm(e1 - bottom) > np.linalg.norm(e0 - bottom) + np.linalg.norm(
        e1 - top
    ):
        top, bottom = bottom, top
    route = np.array([e0, top, bottom, e1])
    length = float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))
    stretch = least_stretch_energy(length, total_rest_length(band), band.segment_count, band.stiffness)
    lift = band.mass * scene.gravity * float(_even_points(route, band.point_count)[:, 2].mean())
    return max(0.0, stretch + lift - _start_energy(band, scene.gravity))


def handle_hook_estimate(scene: Scene) -> float:
    """A hand estimate (J) of a closed chain loop's escape from a J hook (asset `hook`, upright),
    from a start hanging over the bend's lowest point: M g (tip_length + bend_radius).

    Route: lift the loop without changing its shape from the bend's lowest point over the tip's
    top. In its plane the loop hangs round the tube's cross-section at the bend's lowest vertex —
    a circle of the tube's radius r, stretched to r / cos(π/2n) vertically by the two chords
    meeting there (n bend segments, even) — and over the tip it hangs round the tip's round top,
    the circle of radius r about the tip's end: moved centre to centre, up tip_length + bend_radius,
    it fits (with the 2 % to spare). Not a bound: on the way the loop may change its shape and
    hang a little lower (by a fraction of r)."""
    band = _band(scene)
    if not (band.closed and band.inextensible):
        raise ValueError(f"scene {scene.name!r}: handle_hook_estimate needs a closed inextensible band")
    hook = _obstacle(scene, "hook")
    p = _params(hook, {"bend_radius": 0.15, "tip_length": 0.7, "segments": 8})
    if int(p["segments"]) % 2:
        raise ValueError(f"scene {scene.name!r}: the hook's bend needs an even number of segments")
    origin = np.asarray(hook.position, dtype=float)
    points = np.asarray(band.points, dtype=float)
    bottom = origin[1:] - (0.0, p["bend_radius"])  # the bend's lowest point in the (y, z) plane
    if winding_number(points[:, 1:], bottom) not in (1, -1) or abs(points[:, 0].mean() - origin[0]) > (
        p["bend_radius"] / 2
    ):
        raise ValueError(f"scene {scene.name!r}: the loop must start round the bend's lowest point")
    return band.mass * scene.gravity * (p["tip_length"] + p["bend_radius"])
