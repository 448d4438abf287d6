"""Scene configs: the YAML format every stage is driven by, parsed into frozen dataclasses.

`load_scene(path)` reads a YAML file; `scene_from_dict(data, base_dir)` does the same for a
dict (e.g. the copy stored in a run directory). Both raise `ConfigError` with a one-line
message naming the file, the key and the value at fault. Units are SI throughout.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, NoReturn

import yaml

from ..errors import ConfigError
from .assets import ASSETS, check_params
from .assets.search import first_file, looked_in, scene_folders
from .checks import SettingError, check, check_fields, ranges, setting
from .planner_names import DEFAULT_PLANNERS, PLANNER_NAMES

#: Upper bounds that keep a mistyped setting from running for ever: a day of simulated time or of
#: planning per run, a million frames.
MAX_SECONDS = 86_400.0
MAX_FRAMES = 1_000_000
#: The largest work budget of one run (states): about a day of checks at the fastest rate measured
#: here (190,000 states/s, capsules).
MAX_STATES = 20_000_000_000

#: How a non-convex collision mesh becomes shapes PyBullet can check (see `CollisionSpec`).
COLLISION_MODES: tuple[str, ...] = ("decompose", "hull", "concave")
#: Which convex decomposition "decompose" runs (see `CollisionSpec`).
DECOMPOSERS: tuple[str, ...] = ("auto", "coacd", "vhacd")


@dataclass(frozen=True)
class CollisionSpec:
    """How a body's collision meshes become collision shapes.

    `mode` "decompose" (default) splits every non-convex mesh into convex pieces (cached);
    "hull" takes each mesh's single convex hull (fast; fills holes and hollows); "concave" keeps
    the exact triangle surface (fixed obstacles only). A convex mesh, and an OBJ whose objects
    are each convex (a decomposition made elsewhere), is used as it is in every mode.
    `decomposer` is "coacd" (CoACD, which cuts the mesh itself and keeps concave features such
    as notches and slots), "vhacd" (PyBullet's built-in V-HACD) or "auto" (default: CoACD, and
    V-HACD for meshes of over 50,000 triangles, which CoACD takes many minutes on). Pieces that
    stand more than `max_bulge` m outside the mesh are refined, then refused (None: twice the
    analysis's collision tolerance, at least 0.5 mm). CoACD's setting: `threshold`, the
    concavity a piece may keep, as a fraction of the mesh's half-size. V-HACD's:
    `resolution` (voxels of the voxelisation), `concavity` (the largest concavity a piece may
    keep, a fraction of the mesh's size) and `max_vertices_per_hull`.
    """

    mode: str = "decompose"
    decomposer: str = "auto"
    max_bulge: float | None = setting(None, low=0.0, high=1.0, low_open=True, unit="m")
    threshold: float = setting(0.02, low=0.001, high=1.0)
    resolution: int = setting(1_000_000, "integer", 10_000, 64_000_000, unit="voxels")
    concavity: float = setting(0.001, low=0.0, high=1.0, low_open=True)
    max_vertices_per_hull: int = setting(64, "integer", 4, 1024)


@dataclass(frozen=True)
class BodySpec:
    """Where a body's geometry comes from and where it starts.

    Exactly one of `asset` (a built-in procedural asset, see `softfix_cli.scene.assets`), `urdf` (an
    absolute path to a user URDF, or to a `.xacro` file expanded with the arguments `xacro_args`)
    and `mesh` (an absolute path to one OBJ or STL mesh, scaled by `scale`; an object's mesh
    weighs `mass` kg, spread uniformly over its volume) is set.
    `position` is the base link's centre of mass in m for the object and the URDF base frame
    (the mesh's own origin) for an obstacle, `orientation` a unit quaternion (x, y, z, w).
    `collision` says how collision meshes are turned into shapes.
    """

    asset: str | None = None
    urdf: str | None = None
    mesh: str | None = None
    params: dict[str, float] = field(default_factory=dict)
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    mass: float | None = setting(None, low=0.0, high=1e4, low_open=True, unit="kg")
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    collision: CollisionSpec = CollisionSpec()
    xacro_args: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class ObjectSpec(BodySpec):
    """The manipulated object: a chain of rigid links with torsion springs at its revolute joints.

    `joints` are the start joint angles in rad (empty: all zero, or the limit nearest zero where
    zero is outside a joint's limits; the springs rest at zero all the same), `stiffness` the spring
    constants in N·m/rad (one scalar for all joints, or one per joint), `joint_limit` the bound
    a in rad of every joint angle (None: the URDF's own limits).
    """

    joints: tuple[float, ...] = ()
    # (one range for the scalar and for each element of a list)
    stiffness: float | tuple[float, ...] = setting(0.0, low=0.0, high=1e4, unit="N·m/rad")
    joint_limit: float | None = setting(None, low=0.0, high=math.pi - 1e-6, low_open=True, unit="rad")


#: Joint values of an obstacle as a scene gives them (rad for revolute joints, m for prismatic):
#: one number for every joint, one per joint in order, or a mapping from joint names (or PyBullet
#: joint indices, as strings) to values.
JointValues = tuple[float, ...] | dict[str, float]


@dataclass(frozen=True)
class Keyframe:
    """A scripted obstacle joint target reached at `time` s (`JointValues`; a mapping moves the
    joints it names, the others keep their previous target)."""

    time: float
    joints: JointValues


@dataclass(frozen=True)
class ObstacleSpec(BodySpec):
    """An obstacle with a fixed base. `name` labels it in messages. An articulated obstacle starts
    at `joints` (`JointValues` of its revolute and prismatic joints, rad and m; joints not given
    start at 0, or at the limit nearest 0 when 0 is outside their limits; a joint with a URDF
    `<mimic>` that is not named follows its leader) and follows `motion`: joint targets
    interpolated linearly between keyframes, held after the last; it moves under position control,
    stiff enough that the object cannot push it."""

    name: str = ""
    joints: JointValues = ()
    motion: tuple[Keyframe, ...] = ()


@dataclass(frozen=True)
class SimulateSpec:
    """The drop simulation: `duration` s of simulated time, `frames` recorded evenly in it."""

    duration: float = setting(3.0, low=0.0, high=MAX_SECONDS, unit="s")
    frames: int = setting(100, "integer", 1, MAX_FRAMES)
    time_step: float = setting(1.0 / 240.0, low=0.0, high=0.1, low_open=True, unit="s")
    joint_damping: float = setting(0.0, low=0.0, high=1e3, unit="N·m·s/rad")


@dataclass(frozen=True)
class CameraSpec:
    """Overrides of the automatic render camera (None: automatic): the point looked at `target`
    (m), `distance` (m), `yaw` and `pitch` (degrees), `fov` (vertical, degrees), image `width`
    and `height` (pixels)."""

    target: tuple[float, float, float] | None = None
    distance: float | None = setting(None, low=0.0, high=1e4, low_open=True, unit="m")
    yaw: float | None = setting(None, low=-1e4, high=1e4, unit="degrees")
    pitch: float | None = setting(None, low=-1e4, high=1e4, unit="degrees")
    fov: float | None = setting(None, low=0.0, high=179.0, low_open=True, unit="degrees")
    width: int | None = setting(None, "integer", 16, 4096, unit="pixels")
    height: int | None = setting(None, "integer", 16, 4096, unit="pixels")


@dataclass(frozen=True)
class AnalyzeSpec:
    """Defaults for `softfix analyze` (each can be overridden on the command line).

    `time_limit` is the planning budget of one run in s; `budget_states` (0: none) is a work
    budget beside it, the states one run may check (`planning.clock`): a run ends at whichever
    comes first, and under a work budget every decision within a run counts states, so a seed
    gives the same bound on any machine however busy (as long as the time limit does not come
    first). `collision_tolerance` the penetration
    depth in m below which a contact does not count as collision (None: automatic, 1 mm or 2 % of
    the object's reach if that is less — `world.automatic_tolerance`; `simulate` and `replay`
    store the value they used in the run directory's scene), `max_start_correction` the
    largest move in m allowed to bring a recorded start within that tolerance, `resolution` the
    edge-checking resolution as a fraction of the search space's extent; `probe` tries the
    trivial escapes first and `descent` polishes every new best path by peak descent.
    `warm_start` offers each run the escape path the same run found for the previous frame
    (frames are then analysed in order, a wave of tasks per frame); `stall` ends a run once its
    bound has not improved for that many s (0: every run uses its whole time limit; with warm
    starts the runs of a segment's first frame, offered no path, never stall), and
    `planner_stall` sets it per planner ((name, s) pairs; the others take `stall`).
    """

    # `planner_names.DEFAULT_PLANNERS` when a scene names none; the shipped configs ask for both.
    planners: tuple[str, ...] = DEFAULT_PLANNERS
    runs: int = setting(5, "integer", 1, 10_000)
    time_limit: float = setting(120.0, low=0.0, high=MAX_SECONDS, low_open=True, unit="s")
    budget_states: int = setting(0, "integer", 0, MAX_STATES, unit="states")
    seed: int = setting(0, "integer", 0, 2**31 - 2)
    collision_tolerance: float | None = setting(None, low=0.0, high=0.05, unit="m")
    max_start_correction: float = setting(0.02, low=0.0, high=1.0, unit="m")
    resolution: float = setting(0.005, low=0.0, high=0.1, low_open=True, unit="of the space's extent")
    probe: bool = setting(True, "flag")
    descent: bool = setting(True, "flag")
    warm_start: bool = setting(False, "flag")
    stall: float = setting(0.0, low=0.0, high=MAX_SECONDS, unit="s")
    planner_stall: tuple[tuple[str, float], ...] = ()

    def stall_of(self, planner: str) -> float:
        """The stall (s) of `planner`'s runs."""
        return dict(self.planner_stall).get(planner, self.stall)


def planner_seconds(value: Any, name: str) -> tuple[tuple[str, float], ...]:
    """Per-planner seconds from a mapping {planner: s}, a string 'bitstar=0.4,incremental=1' or
    (planner, s) pairs, checked like `stall` and sorted by planner; SettingError naming `name`."""
    if isinstance(value, str):
        pairs: list[Any] = []
        for item in filter(None, (part.strip() for part in value.split(","))):
            planner, sep, seconds = item.partition("=")
            if not sep:
                raise SettingError(f"{name} = {value!r}: expected planner=seconds, e.g. incremental=1.0")
            try:
                pairs.append((planner.strip(), float(seconds)))
            except ValueError:
                why = f"{seconds.strip()!r} is not a number of seconds"
                raise SettingError(f"{name} = {value!r}: {why}") from None
    elif isinstance(value, dict):
        pairs = list(value.items())
    elif isinstance(value, (list, tuple)) and all(isinstance(p, (list, tuple)) and len(p) == 2
                                                  for p in value):  # fmt: skip
        pairs = [tuple(p) for p in value]
    else:
        raise SettingError(f"{name} = {value!r}: expected a mapping of planner names to seconds")
    seconds_range = ranges(AnalyzeSpec)["stall"]
    out: dict[str, float] = {}
    for planner, seconds in pairs:
        if planner not in PLANNER_NAMES:
            raise SettingError(
                f"{name}: unknown planner {planner!r} (choose from {', '.join(PLANNER_NAMES)})"
            )
        out[planner] = check(seconds, seconds_range, f"{name}.{planner}")
    return tuple(sorted(out.items()))


@dataclass(frozen=True)
class Scene:
    """A whole scene: the object, the obstacles and the settings of each stage. `search_paths`
    are the folders (absolute) that relative file names resolve against after the scene file's
    own folder and before `pybullet_data` (see `assets.search`)."""

    name: str
    object: ObjectSpec
    obstacles: tuple[ObstacleSpec, ...]
    search_paths: tuple[str, ...] = ()
    gravity: float = setting(9.81, low=0.0, high=1000.0, unit="m/s²")
    simulate: SimulateSpec = SimulateSpec()
    analyze: AnalyzeSpec = AnalyzeSpec()
    camera: CameraSpec = CameraSpec()

    def with_tolerance(self, tolerance: float) -> Scene:
        """This scene with `analyze.collision_tolerance` (m) set where it was automatic (None)."""
        if self.analyze.collision_tolerance is not None:
            return self
        return replace(self, analyze=replace(self.analyze, collision_tolerance=float(tolerance)))

    def to_dict(self) -> dict[str, Any]:
        """A plain dict that `scene_from_dict` turns back into an equal Scene."""
        data = asdict(self)
        for body in [data["object"], *data["obstacles"]]:
            for key in [k for k, v in body.items() if v is None or (k == "motion" and not v)]:
                del body[key]
            if "mesh" not in body:
                del body["scale"]
            if "asset" in body:
                del body["collision"]
            if not body.get("xacro_args"):
                body.pop("xacro_args", None)
        data["analyze"] = {k: v for k, v in data["analyze"].items() if v is not None}
        if not data["search_paths"]:
            del data["search_paths"]
        plain: dict[str, Any] = _plain(data)
        return plain


def _plain(value: Any) -> Any:
    """Tuples → lists, recursively, so the dict dumps cleanly as YAML or JSON."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


class _StrictLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (YAML would keep the last),
    with anchors, aliases and merge keys (`<<: *base`) as YAML defines them (a key written in the
    mapping overrides a merged one), `1e-3` and `2E6` read as numbers (YAML 1.1 wants a dot and
    would make them strings), and YAML 1.1's base-60 numbers refused (`time_limit: 1:30` would
    silently be 90 s)."""


def _mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # (`<<`: merged by construct_mapping below)
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool, type(None))):
            continue  # (an unhashable key: construct_mapping reports it)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} given twice (line {mark.line + 1})", mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


def _number(loader: _StrictLoader, node: yaml.ScalarNode) -> Any:
    """An int or float scalar, refusing YAML 1.1's base-60 form (`1:30` is 90 there)."""
    construct = (
        yaml.SafeLoader.construct_yaml_int
        if node.tag.endswith(":int")
        else yaml.SafeLoader.construct_yaml_float
    )
    value = construct(loader, node)
    if ":" in str(node.value):
        why = f"{node.value!r} is a base-60 number in YAML 1.1 (it would read as {value:g}); write the number"
        raise yaml.constructor.ConstructorError(None, None, why, node.start_mark)
    return value


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _number)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _number)
_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789")
)

#: A scene config is a page of settings; a file larger than this (bytes) is not one.
MAX_SCENE_BYTES = 1_000_000


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file; relative URDF paths resolve against its folder."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: scene config not found")
    size = path.stat().st_size
    if size > MAX_SCENE_BYTES:
        why = f"{size / 1e6:.1f} MB is not a scene config (at most {MAX_SCENE_BYTES / 1e6:g} MB)"
        raise ConfigError(f"{path}: {why}")
    try:
        data = yaml.load(path.read_text(), Loader=_StrictLoader)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(exc, "problem", None) or "malformed YAML"
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file") from None
    return scene_from_dict(data, path.parent.resolve(), source=str(path))


def scene_from_dict(data: Any, base_dir: str | Path = ".", source: str = "scene") -> Scene:
    """Validate a scene given as a dict; errors name `source` and the offending key."""
    r = _Reader(source, Path(base_dir))
    top = r.mapping(data, "")
    r.known(
        top, "", {"name", "gravity", "object", "obstacles", "simulate", "analyze", "camera", "search_paths"}
    )
    r.search_paths = r.folders(top.get("search_paths", []), "search_paths")
    name = r.string(r.required(top, "name", ""), "name")
    if not name.replace("_", "").replace("-", "").isalnum():
        r.fail("name", name, "use letters, digits, '_' and '-' only (it names the run directory)")
    gravity = r.settings(Scene, {"gravity": top.get("gravity", 9.81)}, "")["gravity"]
    obj = r.object(r.required(top, "object", ""))
    obstacles_raw = top.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        r.fail("obstacles", obstacles_raw, "expected a list of obstacles")
    obstacles = tuple(r.obstacle(o, i) for i, o in enumerate(obstacles_raw))
    return Scene(
        name=name,
        search_paths=tuple(str(p) for p in r.search_paths),
        gravity=gravity,
        object=obj,
        obstacles=obstacles,
        simulate=r.simulate(top.get("simulate", {})),
        analyze=r.analyze(top.get("analyze", {})),
        camera=r.camera(top.get("camera", {})),
    )


class _Reader:
    """Typed access to a config dict with error messages that name source and key."""

    def __init__(self, source: str, base_dir: Path) -> None:
        self.source = source
        self.base_dir = base_dir
        self.search_paths: list[Path] = []

    def folders(self, value: Any, key: str) -> list[Path]:
        """Existing folders named by a list of strings, relative to the config's folder."""
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list):
            self.fail(key, value, "expected a list of folders")
        out = []
        for i, item in enumerate(value):
            path = Path(self.string(item, f"{key}[{i}]")).expanduser()
            path = (path if path.is_absolute() else self.base_dir / path).resolve()
            if not path.is_dir():
                self.fail(f"{key}[{i}]", item, f"not a folder ({path})")
            out.append(path)
        return out

    def fail(self, key: str, value: Any, why: str) -> NoReturn:
        shown = repr(value)
        if len(shown) > 60:
            shown = shown[:57] + "..."
        raise ConfigError(f"{self.source}: {key} = {shown}: {why}")

    def mapping(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            if key:
                self.fail(key, value, "expected a mapping of keys to values")
            raise ConfigError(f"{self.source}: expected a mapping of keys at the top level")
        return value

    def known(self, data: dict[str, Any], prefix: str, allowed: set[str]) -> None:
        for key in data:
            if key not in allowed:
                where = f"{prefix}{key}"  # repr: a key may hold any character, even a newline
                raise ConfigError(
                    f"{self.source}: unknown key {where!r} (allowed here: {', '.join(sorted(allowed))})"
                )

    def required(self, data: dict[str, Any], key: str, prefix: str) -> Any:
        if key not in data:
            raise ConfigError(f"{self.source}: missing required key '{prefix}{key}'")
        return data[key]

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            self.fail(key, value, "expected a non-empty string")
        return value

    def number(
        self,
        value: Any,
        key: str,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(key, value, "expected a finite number")
        if positive and value <= 0:
            self.fail(key, value, "must be > 0")
        if minimum is not None and value < minimum:
            self.fail(key, value, f"must be >= {minimum}")
        return float(value)

    def integer(self, value: Any, key: str, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, value, "expected an integer")
        if value < minimum:
            self.fail(key, value, f"must be >= {minimum}")
        return int(value)

    def vector(self, value: Any, key: str, length: int | None) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length):
            want = f"a list of {length} numbers" if length is not None else "a list of numbers"
            self.fail(key, value, f"expected {want}")
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(value))

    def quaternion(self, value: Any, key: str) -> tuple[float, float, float, float]:
        q = self.vector(value, key, 4)
        norm = math.sqrt(sum(c * c for c in q))
        if abs(norm - 1.0) > 1e-3:
            self.fail(key, value, f"expected a unit quaternion [x, y, z, w] (norm is {norm:.4g})")
        return tuple(c / norm for c in q)  # type: ignore[return-value]

    def body(self, data: dict[str, Any], prefix: str) -> dict[str, Any]:
        sources = [k for k in ("asset", "urdf", "mesh") if k in data]
        if len(sources) != 1:
            raise ConfigError(f"{self.source}: {prefix} needs exactly one of 'asset', 'urdf' or 'mesh'")
        out: dict[str, Any] = {}
        params = self.mapping(data.get("params", {}), f"{prefix}.params")
        if sources == ["mesh"]:
            out.update(self.mesh_body(data, prefix))
        elif "mass" in data or "scale" in data:
            key = "mass" if "mass" in data else "scale"
            raise ConfigError(f"{self.source}: {prefix}.{key} only applies to a body given as 'mesh'")
        if "collision" in data:
            if "asset" in data:
                raise ConfigError(
                    f"{self.source}: {prefix}.collision only applies to meshes ('urdf' or 'mesh'); "
                    "built-in assets are primitive shapes"
                )
            out["collision"] = self.collision(data["collision"], f"{prefix}.collision")
        if sources == ["asset"]:
            asset = self.string(data["asset"], f"{prefix}.asset")
            if asset not in ASSETS:
                self.fail(f"{prefix}.asset", asset, f"unknown asset (built-in: {', '.join(sorted(ASSETS))})")
            try:
                check_params(asset, params)
            except ValueError as exc:
                raise ConfigError(f"{self.source}: {prefix}.params: {exc}") from None
            out["asset"] = asset
        else:
            if sources == ["urdf"]:
                out["urdf"] = str(self.file(data["urdf"], f"{prefix}.urdf"))
            if "xacro_args" in data:
                if not out.get("urdf", "").endswith(".xacro"):
                    raise ConfigError(
                        f"{self.source}: {prefix}.xacro_args only applies to a urdf: given as .xacro"
                    )
                args = self.mapping(data["xacro_args"], f"{prefix}.xacro_args")
                for name, value in args.items():
                    if not isinstance(value, (str, int, float, bool)):
                        self.fail(
                            f"{prefix}.xacro_args.{name}", value, "expected a text, number or true/false"
                        )
                out["xacro_args"] = {str(k): str(v).lower() if isinstance(v, bool) else str(v)
                                     for k, v in args.items()}  # fmt: skip
            if params:
                raise ConfigError(f"{self.source}: {prefix}.params only applies to built-in assets")
        out["params"] = {k: self.number(v, f"{prefix}.params.{k}") for k, v in params.items()}
        out["position"] = self.vector(data.get("position", [0, 0, 0]), f"{prefix}.position", 3)
        out["orientation"] = self.quaternion(data.get("orientation", [0, 0, 0, 1]), f"{prefix}.orientation")
        return out

    def file(self, value: Any, key: str) -> Path:
        """An existing file named by a config value: absolute, or relative to the config's folder,
        then to each of `search_paths`, then to `pybullet_data` (`assets.search`)."""
        path = Path(self.string(value, key)).expanduser()
        folders = scene_folders(self.base_dir, self.search_paths)
        found = first_file(path, folders)
        if found is None:
            candidates = [path] if path.is_absolute() else [f / path for f in folders]
            directory = next((c for c in candidates if c.is_dir()), None)
            if directory is not None:
                raise ConfigError(f"{self.source}: {key}: {directory.resolve()} is a directory, not a file")
            where = "" if path.is_absolute() else f" ({looked_in(folders)})"
            raise ConfigError(f"{self.source}: {key}: file not found: {path}{where}")
        return found

    def mesh_body(self, data: dict[str, Any], prefix: str) -> dict[str, Any]:
        """The `mesh:` short form: one OBJ or STL file, its scale and (objects) its mass."""
        mesh = self.file(data["mesh"], f"{prefix}.mesh")
        if mesh.suffix.lower() not in (".obj", ".stl"):
            self.fail(f"{prefix}.mesh", str(mesh), "expected an OBJ or STL file (what PyBullet reads)")
        out: dict[str, Any] = {"mesh": str(mesh)}
        scale = data.get("scale", 1.0)
        if isinstance(scale, (int, float)) and not isinstance(scale, bool):
            scale = [scale] * 3
        out["scale"] = self.vector(scale, f"{prefix}.scale", 3)
        if any(v <= 0 for v in out["scale"]):
            self.fail(f"{prefix}.scale", scale, "must be > 0 (one factor, or one per axis)")
        if prefix == "object":  # (obstacles are fixed: they have no `mass` key)
            mass = self.required(data, "mass", "object.")
            out["mass"] = self.settings(BodySpec, {"mass": mass}, "object.")["mass"]
        return out

    def collision(self, value: Any, key: str) -> CollisionSpec:
        data = self.mapping(value, key)
        self.known(data, f"{key}.", set(CollisionSpec.__dataclass_fields__))
        if data.get("max_bulge", 0) is None:  # (null: the default, as `to_dict` writes it)
            data = {k: v for k, v in data.items() if k != "max_bulge"}
        mode = data.get("mode", CollisionSpec().mode)
        if mode not in COLLISION_MODES:
            self.fail(f"{key}.mode", mode, f"choose from {', '.join(COLLISION_MODES)}")
        decomposer = data.get("decomposer", CollisionSpec().decomposer)
        if decomposer not in DECOMPOSERS:
            self.fail(f"{key}.decomposer", decomposer, f"choose from {', '.join(DECOMPOSERS)}")
        return CollisionSpec(**self.settings(CollisionSpec, data, f"{key}."))

    def object(self, value: Any) -> ObjectSpec:
        data = self.mapping(value, "object")
        self.known(
            data,
            "object.",
            {"asset", "urdf", "mesh", "mass", "scale", "collision", "params", "position", "orientation",
             "joints", "stiffness", "joint_limit", "xacro_args"},
        )  # fmt: skip
        body = self.body(data, "object")
        if body.get("collision", CollisionSpec()).mode == "concave":
            self.fail("object.collision.mode", "concave",
                      "a triangle mesh only collides as a fixed obstacle; use decompose or hull")  # fmt: skip
        declared = ranges(ObjectSpec)
        stiffness_raw = data.get("stiffness", 0.0)
        try:
            if isinstance(stiffness_raw, list):
                stiffness: float | tuple[float, ...] = tuple(
                    check(k, declared["stiffness"], f"object.stiffness[{i}]")
                    for i, k in enumerate(stiffness_raw)
                )
            else:
                stiffness = check(stiffness_raw, declared["stiffness"], "object.stiffness")
            limit = data.get("joint_limit")
            if limit is not None:
                limit = check(limit, declared["joint_limit"], "object.joint_limit")
        except SettingError as exc:
            raise ConfigError(f"{self.source}: {exc}") from None
        return ObjectSpec(
            **body,
            joints=self.vector(data.get("joints", []), "object.joints", None),
            stiffness=stiffness,
            joint_limit=limit,
        )

    def obstacle(self, value: Any, index: int) -> ObstacleSpec:
        prefix = f"obstacles[{index}]"
        data = self.mapping(value, prefix)
        self.known(
            data,
            f"{prefix}.",
            {"asset", "urdf", "mesh", "scale", "collision", "params", "position", "orientation", "name",
             "joints", "motion", "xacro_args"},
        )  # fmt: skip
        body = self.body(data, prefix)
        default_name = body.get("asset") or Path(body.get("urdf") or body["mesh"]).stem
        name = self.string(data.get("name", default_name), f"{prefix}.name")
        joints = self.joint_values(data.get("joints", []), f"{prefix}.joints")
        motion_raw = data.get("motion", [])
        if not isinstance(motion_raw, list):
            self.fail(f"{prefix}.motion", motion_raw, "expected a list of {time, joints} keyframes")
        motion: list[Keyframe] = []
        for k, frame in enumerate(motion_raw):
            key = f"{prefix}.motion[{k}]"
            frame = self.mapping(frame, key)
            self.known(frame, f"{key}.", {"time", "joints"})
            time = self.number(self.required(frame, "time", f"{key}."), f"{key}.time", minimum=0.0)
            if motion and time <= motion[-1].time:
                self.fail(f"{key}.time", time, "keyframe times must increase")
            values = self.joint_values(self.required(frame, "joints", f"{key}."), f"{key}.joints")
            motion.append(Keyframe(time=time, joints=values))
        return ObstacleSpec(**body, name=name, joints=joints, motion=tuple(motion))

    def joint_values(self, value: Any, key: str) -> JointValues:
        """An obstacle's joint values (rad or m): a number (for every joint), a list of numbers (one
        per joint) or a mapping from joint names or PyBullet joint indices to numbers."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return (self.number(value, key),)
        if isinstance(value, dict):
            out: dict[str, float] = {}
            for name, number in value.items():
                if isinstance(name, bool) or not isinstance(name, (str, int)):
                    self.fail(key, name, "expected joint names or PyBullet joint indices as keys")
                out[str(name)] = self.number(number, f"{key}.{name}")
            return out
        return self.vector(value, key, None)

    def settings(self, cls: type, data: dict[str, Any], prefix: str) -> dict[str, Any]:
        """The fields of `data` checked against `cls`'s declared ranges (a ConfigError naming
        `prefix` + key otherwise)."""
        try:
            return check_fields(cls, data, lambda key: f"{prefix}{key}")
        except SettingError as exc:
            raise ConfigError(f"{self.source}: {exc}") from None

    def simulate(self, value: Any) -> SimulateSpec:
        data = self.mapping(value, "simulate")
        self.known(data, "simulate.", set(SimulateSpec.__dataclass_fields__))
        spec = SimulateSpec(**self.settings(SimulateSpec, data, "simulate."))
        if 0 < spec.duration < spec.time_step:
            why = f"longer than simulate.duration = {spec.duration:g} s (no step would be taken)"
            self.fail("simulate.time_step", spec.time_step, why)
        return spec

    def camera(self, value: Any) -> CameraSpec:
        data = self.mapping(value if value is not None else {}, "camera")
        self.known(data, "camera.", set(CameraSpec.__dataclass_fields__))
        out: dict[str, Any] = {k: v for k, v in data.items() if v is not None}
        if "target" in out:
            out["target"] = self.vector(out["target"], "camera.target", 3)
        return CameraSpec(**self.settings(CameraSpec, out, "camera."))

    def analyze(self, value: Any) -> AnalyzeSpec:
        data = self.mapping(value, "analyze")
        fields = {
            "planners", "runs", "time_limit", "budget_states", "seed", "collision_tolerance",
            "max_start_correction", "resolution", "probe", "descent", "warm_start", "stall", "planner_stall",
        }  # fmt: skip
        self.known(data, "analyze.", fields)
        planners = data.get("planners", list(AnalyzeSpec().planners))
        if isinstance(planners, str):
            planners = [planners]
        if not isinstance(planners, list) or not planners:
            self.fail("analyze.planners", planners, f"expected a list from {list(PLANNER_NAMES)}")
        for p in planners:
            if p not in PLANNER_NAMES:
                self.fail("analyze.planners", p, f"unknown planner (choose from {', '.join(PLANNER_NAMES)})")
        values = self.settings(AnalyzeSpec, {k: v for k, v in data.items() if k != "planners"}, "analyze.")
        if "planner_stall" in values:
            try:
                values["planner_stall"] = planner_seconds(values["planner_stall"], "analyze.planner_stall")
            except SettingError as exc:
                raise ConfigError(f"{self.source}: {exc}") from None
        return AnalyzeSpec(planners=tuple(planners), **values)
