"""Where the files a scene names are found: PyBullet's habits, written down.

A relative `urdf:` or `mesh:` in a scene resolves against the scene file's folder, then the
folders the scene lists under `search_paths:`, then `pybullet_data` — as a PyBullet script that
called `p.setAdditionalSearchPath(pybullet_data.getDataPath())` would find it, so `urdf:
tray/traybox.urdf` works in a scene file anywhere. A mesh file named inside a URDF resolves as
PyBullet's URDF importer resolves it (`UrdfFindMeshFile`): `file://` and `package://` are dropped
(the package name stays as the first folder), and the name is tried below the URDF's own folder
and then below each folder above it; softfix then also tries the ROS convention for
`package://pkg/rest` (`rest` below the nearest folder above the URDF named `pkg`), the scene's
search paths and `pybullet_data`. PyBullet's last resort — the process's working directory —
is left out: an answer must not depend on where softfix was started.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pybullet_data

from ...errors import ConfigError


def pybullet_data_folder() -> Path:
    """The folder of PyBullet's own models (`pybullet_data.getDataPath()`)."""
    return Path(pybullet_data.getDataPath()).resolve()


def scene_folders(scene_folder: Path, search_paths: Sequence[str | Path] = ()) -> list[Path]:
    """The folders a scene's relative file names resolve against, in order."""
    return list(
        dict.fromkeys([scene_folder.resolve(), *(Path(p) for p in search_paths), pybullet_data_folder()])
    )


def first_file(name: str | Path, folders: Sequence[Path]) -> Path | None:
    """The first `folder / name` that is a file (`name` itself when absolute), resolved; None if
    there is none."""
    path = Path(name)
    candidates = [path] if path.is_absolute() else [folder / path for folder in folders]
    return next((c.resolve() for c in candidates if c.is_file()), None)


def looked_in(folders: Sequence[Path]) -> str:
    """'looked in: A, B, C' for a not-found message."""
    return "looked in: " + ", ".join(str(f) for f in dict.fromkeys(folders))


def mesh_candidates(name: str, urdf_folder: Path, extra: Sequence[Path]) -> list[Path]:
    """The paths tried, in order, for a mesh file `name` written in a URDF in `urdf_folder`, with
    the scene's search folders `extra` (see the module docstring)."""
    package_scheme = name.startswith("package://")
    for scheme in ("file://", "package://", "model://"):
        if name.startswith(scheme):
            name = name[len(scheme) :]
            break
    if Path(name).is_absolute():
        return [Path(name)]
    above = [urdf_folder, *urdf_folder.parents]
    tries = [folder / name for folder in above]
    package, _, rest = name.partition("/")
    if package_scheme and rest:
        tries += [folder / rest for folder in above if folder.name == package]
    return tries + [folder / name for folder in extra]


def find_mesh(name: str, urdf_folder: Path, extra: Sequence[Path], key: str) -> Path:
    """The absolute path of mesh file `name` named in a URDF in `urdf_folder`; `extra` are the
    scene's search folders (pybullet_data last). ConfigError naming `key` and where it looked."""
    if not name:
        raise ConfigError(f"{key}: a <mesh> element without a filename")
    found = next((t.resolve() for t in mesh_candidates(name, urdf_folder, extra) if t.is_file()), None)
    if found is None:
        where = looked_in([urdf_folder, *extra])
        raise ConfigError(
            f"{key}: mesh file {name} not found ({where}, and every folder above {urdf_folder})"
        )
    return found
