"""Per-task results in a run directory: written as each task finishes, found again on resume.

```
runs/<scene>/tasks/
  f00007-bitstar-r002-<key>.json      one finished (frame, planner, run): rows of all three tables
  f00007-bitstar-r002-<key>.failed    a task that failed (its error), retried on the next analyze
  .lock                               held by the analyze process writing here
```
A task's key hashes everything its result depends on: the softfix version and a digest of its
source code, frame, planner, run, seed, the settings that change planning, the frame's start and
obstacle configurations, and the scene's bodies (geometry, collision settings and the bytes of the
user's URDF and mesh files). An analysis with other settings (another time limit, say), another
softfix version or edited source code has other keys, so it never picks up results it did not
compute. Files are written atomically; the directory is consistent at every instant.

Each file also records its own key and a digest (SHA-256) of its contents. A file is used only
if both match: one copied in from elsewhere under this name (another scene, other settings or
another frame: its key is not the name's) or edited after it was written (its digest no longer
matches) is said in one line and computed again. An analysis result must moreover follow from
its own certificate (`result_damage`): its stored path's energies, re-evaluated with the scene's
energy model, give its start energy and its escape energy. The digest involves no secret: it
catches edits and misplaced files, not a forger who recomputes it — `softfix verify` re-checks
the paths themselves.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import math
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..errors import RunDirError
from ..files import atomic_write_bytes
from ..physics.band import BandModel
from ..scene.frames import BASE_COLUMNS, state_columns
from ..version import __version__, source_digest
from .rundir import RunDir

if TYPE_CHECKING:
    from ..physics.energy import EnergyModel
    from ..scene.specs import Scene
    from .tasks import AnalyzeSettings, FrameInput, Task

log = logging.getLogger("softfix")
#: The numeric columns of a stored path state (joint columns, and a band's x_i, y_i, z_i, are
#: checked by their form too: `_is_number_column`).
PATH_NUMBERS = {"x", "y", "z", "qx", "qy", "qz", "qw", "energy"}
QUATERNION = BASE_COLUMNS[3:]
#: How far a stored path state's quaternion norm may be off 1: rounding only (a planner's states
#: are unit to ~1e-15; a frame's start was normalised when read).
STATE_QUATERNION_SLACK = 1e-6
#: Energies (J) re-evaluated from stored configurations agree with the stored ones to rounding.
ENERGY_ROUNDING = 1e-9
#: Allowed difference (J) between a path's re-evaluated peak and its reported bound, beyond rounding
#: (a stored result's check here and `softfix verify`): finer sampling may find a slightly higher peak
#: on an articulated object's edge.
ENERGY_SLACK = 1e-6
ENERGY_RELATIVE_SLACK = 1e-3

#: Settings that do not change a task's result (which tasks exist is decided by the task list).
NOT_IN_KEY = {"planners", "runs", "bound_time", "bound_cells"}  # (the bound is computed after the tasks)


def inputs_key(parts: list[Any], frame: FrameInput, scene: Scene, files: str) -> str:
    """A hex digest of `parts` (a task and its settings, as JSON-able values), the softfix version
    and its source's digest (`version.source_digest`), `frame`'s inputs and `scene`'s bodies
    (geometry, collision settings, gravity) with `files`, a digest of the user files they are made
    of: a static scene with another or an edited obstacle keeps its frame inputs, and must not keep
    its results."""
    inputs = [np.asarray(frame.start, dtype=float).tolist()]
    if frame.obstacles is not None:
        inputs += [np.asarray(o, dtype=float).tolist() for o in frame.obstacles]
    geometry = {k: v for k, v in scene.to_dict().items() if k in ("gravity", "object", "obstacles")}
    blob = json.dumps(
        [__version__, source_digest(), *parts, inputs, geometry, files], sort_keys=True, default=str
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def task_key(task: Task, settings: AnalyzeSettings, frame: FrameInput, scene: Scene, files: str = "",
             hint: np.ndarray | None = None) -> str:  # fmt: skip
    """A hex digest identifying `task` run with `settings` on `frame`'s inputs in `scene` (see
    `inputs_key`), and with `hint`, the warm-start path it was offered."""
    relevant = {k: v for k, v in asdict(settings).items() if k not in NOT_IN_KEY}
    # Only this task's planner's stall changes its result.
    relevant["stall"] = settings.stall_of(task.planner)
    del relevant["planner_stall"]
    if not relevant.get("budget_states"):  # (no work budget: the keys of earlier analyses)
        relevant.pop("budget_states", None)
    parts: list[Any] = [asdict(task), relevant]
    if hint is not None:
        parts.append(hashlib.sha256(np.ascontiguousarray(hint, dtype=float).tobytes()).hexdigest())
    return inputs_key(parts, frame, scene, files)


class StoredTask(Protocol):
    """What a task store keeps results of: a task that names its own files."""

    @property
    def stem(self) -> str: ...


class TaskStore:
    """A folder of per-task results in a run directory: `tasks/` of the analysis by default.

    `check(task, output)` says what is wrong with a stored output (None: nothing); a damaged
    output is computed again."""

    def __init__(self, run: RunDir, folder: str = "tasks",
                 check: Callable[[Any, Any], str | None] | None = None) -> None:  # fmt: skip
        self.folder = run.path / folder
        self.check: Callable[[Any, Any], str | None] = check or damage

    def _stem(self, task: StoredTask, key: str) -> str:
        return f"{task.stem}-{key}"

    def path(self, task: StoredTask, key: str) -> Path:
        """The file of a finished task's output."""
        return self.folder / f"{self._stem(task, key)}.json"

    def examine(self, task: StoredTask, key: str) -> tuple[dict[str, Any] | None, str | None]:
        """The stored output of a finished task (None: none stored, or one that is not to be
        used) and what is wrong with its file (None: nothing, or no file): unreadable, not this
        task's, of other inputs than its name says, edited after it was written, or damaged."""
        path = self.path(task, key)
        if not path.is_file():
            return None, None
        try:
            output = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            return None, f"unreadable ({type(exc).__name__})"
        if not isinstance(output, dict):
            return None, "not a task result"
        stored_key, digest = output.pop("key", None), output.pop("digest", None)
        if stored_key is None or digest is None:
            return None, "without its key and digest (written by hand, or by an older softfix)"
        if stored_key != key:
            return None, (f"a foreign file: its key {stored_key} is not {key}, the one its name gives (it "
                          "was computed for another scene, frame or settings)")  # fmt: skip
        if digest != _digest({**output, "key": stored_key}):
            return None, "edited after it was written (its contents no longer match their digest)"
        problem = self.check(task, output)
        return (output, None) if problem is None else (None, problem)

    def load(self, task: StoredTask, key: str) -> dict[str, Any] | None:
        """The stored output of a finished task, or None: none stored, or a file that is
        unreadable, damaged, foreign or edited (`examine`; said once, and the task is computed
        again)."""
        output, problem = self.examine(task, key)
        if problem is not None:
            log.warning("%s: %s; computing the task again", self.path(task, key), problem)
        return output

    def save(self, task: StoredTask, key: str, output: dict[str, Any]) -> None:
        """Store a finished task's output with its key and digest (and clear an earlier failure
        of it)."""
        record = {**output, "key": key}
        record["digest"] = _digest(record)
        atomic_write_bytes(self.path(task, key), json.dumps(record, default=_plain).encode())
        (self.folder / f"{self._stem(task, key)}.failed").unlink(missing_ok=True)

    def save_failure(self, task: StoredTask, key: str, error: str) -> None:
        atomic_write_bytes(self.folder / f"{self._stem(task, key)}.failed", error.encode())

    def finished(self) -> list[Path]:
        return sorted(self.folder.glob("*.json"))

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's lock while one process writes it; RunDirError if another holds it."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / ".lock"
        with open(path, "a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "?"
                raise RunDirError(
                    f"{self.folder.parent}: another softfix process (pid {holder}) is writing "
                    f"{self.folder.name}/; wait for it to finish"
                ) from None
            fh.truncate(0)
            fh.write(str(os.getpid()))
            fh.flush()
            try:
                yield
            finally:
                fh.truncate(0)
                fcntl.flock(fh, fcntl.LOCK_UN)


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays as JSON values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in a task file")


def _digest(record: dict[str, Any]) -> str:
    """A hex SHA-256 of a task file's contents, as they read back from JSON (sorted keys)."""
    plain = json.loads(json.dumps(record, default=_plain))
    return hashlib.sha256(json.dumps(plain, sort_keys=True).encode()).hexdigest()


def file_count(folder: Path) -> int:
    """Finished task files in a tasks folder (for progress and tests)."""
    return len(list(Path(folder).glob("*.json")))


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def damage(task: Task, output: Any) -> str | None:
    """What is wrong with a stored task output (None: nothing): the task's own rows of the three
    tables, with finite numbers where numbers must be, a bound ≥ 0 or +inf, and a stored path for
    every escape found."""
    if not isinstance(output, dict) or not {"escape", "convergence", "paths"} <= set(output):
        return "not a task result"
    row, trace, paths = output["escape"], output["convergence"], output["paths"]
    if not isinstance(row, dict) or not isinstance(trace, list) or not isinstance(paths, list):
        return "not a task result"
    if (row.get("frame"), row.get("planner"), row.get("run")) != (task.frame, task.planner, task.run):
        return "the result of another task"
    bound = row.get("escape_energy")
    if not isinstance(bound, (int, float)) or math.isnan(bound) or bound < 0:
        return f"escape energy {bound!r} is not a bound (>= 0 J or +inf)"
    if row.get("found") is not math.isfinite(bound) or not _finite(row.get("start_energy")):
        return "its found flag or start energy does not match its bound"
    rows = [r for r in trace if isinstance(r, dict)]
    finite = all(_finite(r.get("time")) and _finite(r.get("escape_energy")) for r in rows)
    if len(rows) < len(trace) or not finite:
        return "a convergence row with a number that is not finite"
    if row["found"]:
        waypoints = [r for r in paths if isinstance(r, dict) and r.get("kind") == "waypoint"]
        if len(waypoints) < 2:
            return "an escape found without its stored path"
        for r in paths:
            if not isinstance(r, dict):
                return "a path state that is not a row"
            numbers = [v for k, v in r.items() if _is_number_column(k)]
            if not all(_finite(v) for v in numbers):
                return "a path state with a number that is not finite"
            band = "x_0" in r  # (a band's state has no orientation)
            if (
                not band
                and not abs(math.hypot(*(r.get(c, 0.0) for c in QUATERNION)) - 1.0) <= STATE_QUATERNION_SLACK
            ):
                return "a path state whose quaternion is not of unit length"
    return None


def _is_number_column(key: str) -> bool:
    """Whether a path row's column holds a number: `PATH_NUMBERS`, joint_k, or a band's x_k/y_k/z_k."""
    if key in PATH_NUMBERS or key.startswith("joint_"):
        return True
    axis, _, index = key.partition("_")
    return axis in ("x", "y", "z") and index.isdigit()


def result_damage(energy: EnergyModel | BandModel) -> Callable[[Task, Any], str | None]:
    """A task-file check: `damage`, and then whether the result follows from its own path with the
    scene's energy model `energy`: each stored state's energy (J) is its configuration's, the
    start energy is the first waypoint's, and the escape energy is the critical configuration's
    rise above the start, max(E(ξ_c) − E(ξ_s), 0), within the energy slack `verify` allows too."""

    def check(task: Task, output: Any) -> str | None:
        problem = damage(task, output)
        if problem is not None or not output["escape"]["found"]:
            return problem
        rows = sorted(
            (r for r in output["paths"] if r.get("kind") == "waypoint"), key=lambda r: r.get("index", 0)
        )
        critical = [r for r in output["paths"] if r.get("kind") == "critical"]
        if len(critical) != 1:
            return "an escape found without its critical configuration"
        states = rows + critical
        columns = state_columns(rows[0])
        try:
            configs = np.array([[float(r[c]) for c in columns] for r in states])
            stored = np.array([float(r["energy"]) for r in states])
        except (KeyError, TypeError, ValueError):
            return "a path state without its configuration or energy"
        mismatch = _kind_mismatch(energy, columns)
        if mismatch:
            return mismatch
        energies = energy.total(configs)
        scale = ENERGY_ROUNDING * max(1.0, float(np.max(np.abs(energies))))
        if not np.all(np.abs(energies - stored) <= scale):
            worst = int(np.argmax(np.abs(energies - stored)))
            return (f"a path state's stored energy {stored[worst]:.9g} J is not its configuration's "
                    f"{energies[worst]:.9g} J")  # fmt: skip
        row = output["escape"]
        if not abs(float(row["start_energy"]) - energies[0]) <= scale:
            start = float(row["start_energy"])
            return f"its start energy {start:.9g} J is not its path's first state's {energies[0]:.9g} J"
        rise = max(float(energies[-1]) - float(row["start_energy"]), 0.0)
        bound = float(row["escape_energy"])
        if not abs(rise - bound) <= ENERGY_SLACK + ENERGY_RELATIVE_SLACK * abs(bound):
            return f"its escape energy {bound:.6g} J is not its critical configuration's rise {rise:.6g} J"
        return None

    return check


def _kind_mismatch(energy: EnergyModel | BandModel, columns: list[str]) -> str:
    """Why stored path states with these configuration columns are not the scene's object's
    ('' when they are)."""
    band = columns[0] == "x_0"
    if isinstance(energy, BandModel):
        points = len(columns) // 3 if band else 0
        if points != energy.point_count:
            return f"path states of {points} band points: the band has {energy.point_count}"
        return ""
    if band:
        return "path states of a band: the object is not one"
    nj = len(columns) - len(BASE_COLUMNS)
    if nj != energy.chain.dof_count:
        return f"path states of {nj} joint angles: the object has {energy.chain.dof_count} joints"
    return ""
