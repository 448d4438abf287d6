"""Convex decomposition of non-convex meshes (CoACD or PyBullet's V-HACD), checked and cached.

PyBullet checks a collision mesh as the convex hull of each object in the file, so a bowl
becomes a dome and a ring a disc. `decompose` splits a mesh into convex pieces (one OBJ object
each) once, and measures what matters for the escape energy: how far the pieces' hulls stand
outside the mesh (their *bulge*, `mesh_distance.bulge`: a one-sided Hausdorff distance sampled densely
on the hulls). A decomposition that bulges more than the limit (`CollisionSpec.max_bulge`,
by default `BULGE_FACTOR` × the collision tolerance) is redone with finer settings, and refused
with a one-line error naming the file and the bulge if the finest still does: an obstacle that
stands 27 mm into a notch changes the answer, not just its precision.

CoACD (the default below `COACD_MAX_TRIANGLES`) cuts the mesh with planes and keeps concave
features by design; V-HACD voxelises it and merges hulls, whose pieces stood 27 mm into the
corners of a voxel basket's notch (the cube's escape energy came out 84 % high) and 8.5 mm up
from a slot box's floor (see benchmarks/RESULTS.md). Both run in a child process: they print to
the C-level standard output, and a crash in one must not take the caller down.

Results are cached under the user's cache directory (`SOFTFIX_CACHE`, else
`$XDG_CACHE_HOME/softfix`, else `~/.cache/softfix`), keyed by the mesh file's content, the
decomposer, its settings and version; nothing is written into the user's (or softfix's)
repository. An entry is an OBJ and a JSON record holding the OBJ's SHA-256 digest and piece
count, each written atomically, the OBJ first: a truncated or damaged entry fails the check and
is decomposed again.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..files import atomic_write_bytes
from .mesh_distance import SurfaceDistance, bulge
from .mesh_flat_regions import merge_flat_regions
from .meshes import LARGE_MESH_TRIANGLES, hull_volume, obj_objects, read_mesh, triangle_count
from .specs import CollisionSpec

log = logging.getLogger("softfix")

#: The default bulge limit, as a multiple of the collision tolerance, and its floor (m): convex
#: pieces cannot follow a curved (faceted) concave surface exactly.
BULGE_FACTOR = 2.0
MIN_BULGE = 0.0005
#: The collision tolerance (m) assumed where none is known (the analysis's default).
DEFAULT_TOLERANCE = 0.001
#: CoACD's time here grows with the triangles (20 s for 6,744, 45 s for 16,240, 283 s for 81,920,
#: over 15 min for 1.3 million, with another job on the second core): "auto" uses it up to this.
COACD_MAX_TRIANGLES = 50_000
COACD_SECONDS_PER_TRIANGLE = 0.0035
#: Bumped when the cache's format changes: older entries are then decomposed again.
CACHE_FORMAT = 3

_VHACD = """
import json, sys
import pybullet
args = json.loads(sys.argv[1])
pybullet.vhacd(args["input"], args["output"], args["log"], **args["settings"])
"""

_COACD = """
import json, sys
import coacd, trimesh
args = json.loads(sys.argv[1])
mesh = trimesh.load(args["input"], force="mesh", process=True)
coacd.set_log_level("error")
parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), **args["settings"])
lines, offset = [], 0
for k, (vertices, faces) in enumerate(parts):
    lines.append(f"o piece{k}")
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"f {a + offset + 1} {b + offset + 1} {c + offset + 1}" for a, b, c in faces]
    offset += len(vertices)
with open(args["output"], "w") as fh:
    fh.write("\\n".join(lines) + "\\n")
"""


@dataclass(frozen=True)
class Decomposition:
    """A decomposed mesh: the OBJ `path` of its convex pieces (`pieces` objects, in the input's
    units), made by `method` with `settings` in `seconds`; `bulge`, how far (input units) their
    hulls stand outside the mesh where sampled, and `bulge_bound`, an upper bound on it (see
    `mesh_distance.Bulge`); their hulls' volume as a multiple of the mesh's (`volume_ratio`, nan for an
    open surface)."""

    path: Path
    pieces: int
    method: str
    settings: dict[str, Any]
    seconds: float
    bulge: float
    bulge_bound: float
    volume_ratio: float


def cache_dir() -> Path:
    """Where decompositions are kept (created on first use)."""
    root = os.environ.get("SOFTFIX_CACHE") or (
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "softfix"
    )
    return Path(root) / "decompositions"


def bulge_limit(tolerance: float) -> float:
    """The default bulge limit (m) for a collision tolerance (m): `BULGE_FACTOR` × tolerance, at
    least `MIN_BULGE`. A piece standing b outside an obstacle can raise an escape energy by up
    to m g b, as the tolerance can lower it by m g × tolerance."""
    return max(BULGE_FACTOR * tolerance, MIN_BULGE)


def vhacd_settings(spec: CollisionSpec) -> dict[str, Any]:
    """The keyword arguments of `pybullet.vhacd` for a collision spec."""
    return {
        "resolution": int(spec.resolution),
        "concavity": float(spec.concavity),
        "maxNumVerticesPerCH": int(spec.max_vertices_per_hull),
    }


def decomposer(mesh: Path, spec: CollisionSpec) -> str:
    """The decomposer for a mesh: the spec's, where "auto" is CoACD for meshes of up to
    `COACD_MAX_TRIANGLES` triangles and V-HACD (whose time grows with its voxels, not with the
    triangles) for larger ones, with a notice."""
    if spec.decomposer != "auto":
        return spec.decomposer
    count = triangle_count(mesh)
    if count <= COACD_MAX_TRIANGLES:
        return "coacd"
    log.warning(
        "%s has %s triangles: CoACD would take about %.0f min here, so it is decomposed with V-HACD "
        "(its pieces' bulge is checked all the same; collision: {decomposer: coacd} insists)",
        mesh.name, f"{count:,}", count * COACD_SECONDS_PER_TRIANGLE / 60,
    )  # fmt: skip
    return "vhacd"


def attempts(spec: CollisionSpec, method: str = "coacd") -> list[tuple[str, dict[str, Any]]]:
    """The decompositions `decompose` tries in turn with `method`, the spec's own settings first,
    then finer: CoACD at half and a quarter of the threshold (not below 0.005); V-HACD at 4 × the
    voxels."""
    if method == "vhacd":
        first = vhacd_settings(spec)
        finer = {**first, "resolution": min(4 * first["resolution"], 64_000_000)}
        return [("vhacd", s) for s in ([first, finer] if finer != first else [first])]
    thresholds = [spec.threshold] + [t for t in (spec.threshold / 2, spec.threshold / 4) if t >= 0.005]
    return [("coacd", {"threshold": float(t), "seed": 0}) for t in thresholds]


def _version(method: str) -> str:
    try:
        return version("coacd" if method == "coacd" else "pybullet")
    except PackageNotFoundError:
        return "missing"


def decomposition_key(mesh: Path, method: str, settings: dict[str, Any]) -> str:
    """A hex digest of the mesh file's bytes, the decomposer, its settings and version."""
    digest = hashlib.sha256(mesh.read_bytes())
    digest.update(json.dumps([method, settings, _version(method), CACHE_FORMAT], sort_keys=True).encode())
    return digest.hexdigest()[:24]


def decompose(mesh: str | Path, spec: CollisionSpec, scale: float = 1.0) -> Decomposition:
    """The convex pieces of a mesh file (OBJ or STL) whose bulge, times `scale` (the largest
    factor the mesh is scaled by), is within the spec's limit (m): the first of `attempts(spec)`
    that achieves it, each from the cache or computed. ConfigError naming the file, the bulge
    in mm and the remedies if none does, or if the decomposer fails."""
    mesh = Path(mesh)
    limit = spec.max_bulge if spec.max_bulge is not None else bulge_limit(DEFAULT_TOLERANCE)
    tried: list[Decomposition] = []
    todo = attempts(spec, decomposer(mesh, spec))
    for k, (method, settings) in enumerate(todo):
        result = _cached(mesh, method, settings) or _run(mesh, method, settings)
        if result.bulge * scale <= limit:
            return result
        tried.append(result)
        if k + 1 < len(todo):
            log.info("  %s: the pieces stand %.1f mm outside the mesh (limit %.1f mm); trying finer settings",
                     mesh.name, 1000 * result.bulge * scale, 1000 * limit)  # fmt: skip
    best = min(tried, key=lambda d: d.bulge)
    raise ConfigError(
        f"{mesh}: its convex pieces ({best.method}, {best.pieces} of them, settings {best.settings}) stand "
        f"{1000 * best.bulge * scale:.1f} mm outside the mesh even at the finest settings tried (limit "
        f"{1000 * limit:.1f} mm); use collision: {{mode: concave}} for a fixed obstacle (the exact surface), "
        "another collision.decomposer, an OBJ of your own convex pieces (one object each), or a larger "
        "collision.max_bulge (m) to accept it"
    )


def _read_entry(key: str, what: str, mesh: Path) -> tuple[Path, dict[str, Any]] | None:
    """The OBJ and record of cache entry `key` if both are there and intact (the OBJ's digest
    and its number of objects as recorded), else None; a damaged entry is reported (naming
    `what` it holds for `mesh`) and its record removed, so it is made again."""
    out, info = cache_dir() / f"{key}.obj", cache_dir() / f"{key}.json"
    if not info.is_file():
        return None
    try:
        data = json.loads(info.read_text())
        if hashlib.sha256(out.read_bytes()).hexdigest() != data["obj_sha256"]:
            raise ValueError("its OBJ does not match the digest recorded with it")
        if len(obj_objects(out)) != data["pieces"]:
            raise ValueError("its OBJ has another number of pieces than recorded")
        return out, dict(data)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else str(exc)
        log.warning("the cached %s %s of %s is damaged (%s): making it again", what, info, mesh.name, why)
        info.unlink(missing_ok=True)
        return None


def _write_entry(key: str, body: bytes, data: dict[str, Any]) -> Path:
    """Store an OBJ and its record (with the OBJ's digest added) as cache entry `key`: each
    atomically, the OBJ first, so a record always has its OBJ."""
    out, info = cache_dir() / f"{key}.obj", cache_dir() / f"{key}.json"
    atomic_write_bytes(out, body)
    atomic_write_bytes(
        info, json.dumps({**data, "obj_sha256": hashlib.sha256(body).hexdigest()}, indent=1).encode()
    )
    return out


def _cached(mesh: Path, method: str, settings: dict[str, Any]) -> Decomposition | None:
    """The cache's entry for this decomposition if it is complete and intact, else None."""
    entry = _read_entry(decomposition_key(mesh, method, settings), "decomposition", mesh)
    if entry is None:
        return None
    out, data = entry
    try:
        return Decomposition(path=out, pieces=int(data["pieces"]), method=method, settings=settings,
                             seconds=float(data["seconds"]), bulge=float(data["bulge"]),
                             bulge_bound=float(data["bulge_bound"]),
                             volume_ratio=float(data["volume_ratio"]))  # fmt: skip
    except (KeyError, TypeError, ValueError):
        return None


def _run(mesh: Path, method: str, settings: dict[str, Any]) -> Decomposition:
    """Decompose the mesh in a child process, measure the pieces' bulge, and cache the result."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    name = "CoACD" if method == "coacd" else "V-HACD"
    log.info("decomposing %s into convex pieces (%s, %s; once, cached in %s)", mesh, name, settings, folder)
    with tempfile.TemporaryDirectory(prefix="softfix-decompose-", dir=folder) as tmp:
        source = mesh
        if method == "vhacd" and mesh.suffix.lower() != ".obj":  # V-HACD reads OBJ only
            source = Path(tmp) / "input.obj"
            read_mesh(mesh).export(str(source))
        result = Path(tmp) / "pieces.obj"
        args = {"input": str(source), "output": str(result), "log": str(Path(tmp) / "vhacd.log"),
                "settings": settings}  # fmt: skip
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", _COACD if method == "coacd" else _VHACD, json.dumps(args)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        seconds = time.perf_counter() - t0
        if done.returncode != 0 or not result.is_file() or result.stat().st_size == 0:
            why = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
            if "No module named 'coacd'" in why:
                why += " (install it: pip install coacd; or use collision: {decomposer: vhacd})"
            raise ConfigError(f"{mesh}: convex decomposition ({name}) failed: {why}")
        body = result.read_bytes()
        pieces = obj_objects(result)
    whole = read_mesh(mesh)
    t0 = time.perf_counter()
    measured = bulge(pieces, SurfaceDistance(whole))
    measuring = time.perf_counter() - t0
    hull = sum(hull_volume(p) for p in pieces)
    ratio = hull / float(abs(whole.volume)) if whole.is_watertight and abs(whole.volume) > 0 else math.nan
    data = {"pieces": len(pieces), "seconds": seconds, "bulge_seconds": measuring, "bulge": measured.measured,
            "bulge_bound": measured.bound, "volume_ratio": ratio, "method": method, "settings": settings,
            "mesh": str(mesh)}  # fmt: skip
    out = _write_entry(decomposition_key(mesh, method, settings), body, data)
    log.info(
        "decomposed %s into %d convex pieces in %.1f s (%s); they stand at most %.2f mm outside the mesh "
        "(measured in %.1f s; their volume %.2f x the mesh's)",
        mesh.name, len(pieces), seconds, name, 1000 * measured.measured, measuring, ratio,
    )  # fmt: skip
    return Decomposition(path=out, pieces=len(pieces), method=method, settings=settings, seconds=seconds,
                         bulge=measured.measured, bulge_bound=measured.bound, volume_ratio=ratio)  # fmt: skip


def flat_merged(mesh: Path) -> Path:
    """The mesh's exact surface in fewer triangles for PyBullet's triangle-mesh collisions
    (`mesh_flat_regions.merge_flat_regions`: every flat region re-triangulated from its corners), cached like
    a decomposition; the file itself when nothing merges. PyBullet tests a convex body against
    every triangle its bounding box overlaps, so a voxel-built face of thousands of small
    triangles costs thousands of tests where its merged version costs a few (16,240 → 44
    triangles on the voxel slot box: 470 → 23,900 checks/s, benchmarks/RESULTS.md)."""
    key = decomposition_key(mesh, "flat", {})
    entry = _read_entry(key, "merged surface", mesh)
    if entry is not None:
        return mesh if entry[1].get("unchanged") else entry[0]
    whole = read_mesh(mesh)
    if len(whole.faces) > LARGE_MESH_TRIANGLES:  # (minutes of Python for a scan that rarely has flat parts)
        log.info("%s: not merging the flat regions of a mesh of over %s triangles", mesh.name,
                 f"{LARGE_MESH_TRIANGLES:,}")  # fmt: skip
        return mesh
    t0 = time.perf_counter()
    vertices, faces = merge_flat_regions(whole.vertices, whole.faces)
    seconds = time.perf_counter() - t0
    unchanged = len(faces) >= len(whole.faces)
    lines = [f"# {mesh.name}, flat regions merged: {len(whole.faces)} -> {len(faces)} triangles", "o merged"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces.tolist()]
    data = {"pieces": 1, "triangles": len(faces), "input_triangles": len(whole.faces), "seconds": seconds,
            "unchanged": unchanged, "mesh": str(mesh)}  # fmt: skip
    out = _write_entry(key, ("\n".join(lines) + "\n").encode(), data)
    if not unchanged:
        log.info("merged the flat regions of %s for exact collision: %d -> %d triangles in %.1f s (cached)",
                 mesh.name, len(whole.faces), len(faces), seconds)  # fmt: skip
    return mesh if unchanged else out
