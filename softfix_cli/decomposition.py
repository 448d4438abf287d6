"""Convex decomposition of non-convex meshes with PyBullet's built-in V-HACD, cached on disk.

PyBullet checks a collision mesh as the convex hull of each object in the file, so a bowl
becomes a dome and a ring a disc. `decompose` splits a mesh into convex pieces (one OBJ object
each) once; the result is cached under the user's cache directory (`SOFTFIX_CACHE`, else
`$XDG_CACHE_HOME/softfix`, else `~/.cache/softfix`), keyed by the mesh file's content, the
V-HACD settings and the PyBullet version, so a changed mesh or setting is decomposed again and
nothing is ever written into the user's (or softfix's) repository.

V-HACD runs in a child process: it prints its progress to the C-level standard output, and a
crash in it must not take the caller down. Its time grows with the voxel count: measured here,
a 0.34 m round cup 3–9 s, a 1.4 m J-hook 8 s, a flat torus 43 s (V-HACD keeps at least 64
voxels across the thinnest side, so flat shapes get many more voxels than `resolution`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from importlib.metadata import version
from pathlib import Path

from .config import CollisionSpec
from .errors import ConfigError
from .meshes import mesh_shape, read_mesh
from .rundir import atomic_write_bytes

log = logging.getLogger("softfix")

_VHACD = """
import json, sys
import pybullet
args = json.loads(sys.argv[1])
pybullet.vhacd(args["input"], args["output"], args["log"], **args["settings"])
"""


@dataclass(frozen=True)
class Decomposition:
    """A decomposed mesh: the OBJ `path` of its convex pieces (`pieces` objects, in the input's
    units), their hulls' volume as a multiple of the mesh's (`volume_ratio`, nan for an open
    surface) and the `seconds` V-HACD took when it ran."""

    path: Path
    pieces: int
    volume_ratio: float
    seconds: float


def cache_dir() -> Path:
    """Where decompositions are kept (created on first use)."""
    root = os.environ.get("SOFTFIX_CACHE") or (
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "softfix"
    )
    return Path(root) / "vhacd"


def vhacd_settings(spec: CollisionSpec) -> dict[str, float]:
    """The keyword arguments of `pybullet.vhacd` for a collision spec."""
    return {
        "resolution": int(spec.resolution),
        "concavity": float(spec.concavity),
        "maxNumVerticesPerCH": int(spec.max_vertices_per_hull),
    }


def decomposition_key(mesh: Path, spec: CollisionSpec) -> str:
    """A hex digest of the mesh file's bytes, the V-HACD settings and the PyBullet version."""
    digest = hashlib.sha256(mesh.read_bytes())
    digest.update(json.dumps([vhacd_settings(spec), version("pybullet")], sort_keys=True).encode())
    return digest.hexdigest()[:24]


def decompose(mesh: str | Path, spec: CollisionSpec) -> Decomposition:
    """The convex pieces of a mesh file (OBJ or STL), from the cache or by running V-HACD."""
    mesh = Path(mesh)
    key = decomposition_key(mesh, spec)
    folder = cache_dir()
    out, info = folder / f"{key}.obj", folder / f"{key}.json"
    if out.is_file() and info.is_file():
        data = json.loads(info.read_text())
        return Decomposition(path=out, pieces=data["pieces"], volume_ratio=data["volume_ratio"],
                             seconds=data["seconds"])  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    log.info("decomposing %s into convex pieces (V-HACD, once; cached in %s)", mesh, folder)
    with tempfile.TemporaryDirectory(prefix="softfix-vhacd-", dir=folder) as tmp:
        source = mesh
        if mesh.suffix.lower() != ".obj":  # V-HACD reads OBJ only
            source = Path(tmp) / "input.obj"
            read_mesh(mesh).export(str(source))
        result = Path(tmp) / "pieces.obj"
        logfile = Path(tmp) / "vhacd.log"
        args = {"input": str(source), "output": str(result), "log": str(logfile),
                "settings": vhacd_settings(spec)}  # fmt: skip
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", _VHACD, json.dumps(args)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        seconds = time.perf_counter() - t0
        if done.returncode != 0 or not result.is_file() or result.stat().st_size == 0:
            why = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
            raise ConfigError(f"{mesh}: convex decomposition (V-HACD) failed: {why}")
        pieces = mesh_shape(result)
        whole = mesh_shape(mesh)
        ratio = pieces.hull_volume / whole.volume if whole.closed and whole.volume > 0 else float("nan")
        data = {"pieces": pieces.parts, "volume_ratio": ratio, "seconds": seconds,
                "mesh": str(mesh), "settings": asdict(spec)}  # fmt: skip
        os.replace(result, out)  # the pieces first: an info file always has its OBJ
        atomic_write_bytes(info, json.dumps(data, indent=1).encode())
    log.info(
        "decomposed %s into %d convex pieces in %.1f s (their volume %.2f x the mesh's)",
        mesh.name, pieces.parts, seconds, ratio,
    )  # fmt: skip
    return Decomposition(path=out, pieces=pieces.parts, volume_ratio=ratio, seconds=seconds)
