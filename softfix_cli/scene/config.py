"""Scene configs read: a YAML file or a dict → a `Scene` (the dataclasses of `specs`), checked.

`load_scene(path)` reads a YAML file (in the dialect of `strict_yaml`); `scene_from_dict(data,
base_dir)` does the same for a dict (e.g. the copy stored in a run directory). Both raise
`ConfigError` with a one-line message naming the file, the key and the value at fault. Units are
SI throughout.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NoReturn

import yaml

from ..errors import ConfigError
from .assets import ASSETS, check_params
from .assets.search import first_file, looked_in, scene_folders
from .checks import SettingError, check, check_fields, ranges
from .planner_names import PLANNER_NAMES
from .specs import (
    COLLISION_MODES,
    DECOMPOSERS,
    AnalyzeSpec,
    BandSpec,
    BodySpec,
    CameraSpec,
    CollisionSpec,
    JointValues,
    Keyframe,
    ObjectSpec,
    ObstacleSpec,
    Scene,
    SimulateSpec,
    planner_seconds,
)
from .strict_yaml import StrictLoader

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
        data = yaml.load(path.read_text(), Loader=StrictLoader)  # noqa: S506 (a safe loader)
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

    def object(self, value: Any) -> ObjectSpec | BandSpec:
        data = self.mapping(value, "object")
        if "band" in data:
            self.known(data, "object.", {"band"})
            return self.band(data["band"])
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

    def band(self, value: Any) -> BandSpec:
        """`object: {band: {...}}`: an elastic band or a chain loop (`BandSpec`)."""
        data = self.mapping(value, "object.band")
        self.known(data, "object.band.", set(BandSpec.__dataclass_fields__))
        closed = data.get("closed", True)
        if not isinstance(closed, bool):
            self.fail("object.band.closed", closed, "expected true or false")
        points = self.points(self.required(data, "points", "object.band."), "object.band.points")
        least = 3 if closed else 1
        if len(points) < least:
            kind = "a closed band" if closed else "an open band"
            self.fail("object.band.points", data["points"], f"{kind} needs at least {least} points")
        ends: tuple[tuple[float, float, float], ...] = ()
        if closed and data.get("ends", []) != []:  # (an empty list says "no ends" too)
            self.fail("object.band.ends", data["ends"], "a closed band has no fixed ends (closed: false)")
        if not closed:
            ends = self.points(self.required(data, "ends", "object.band."), "object.band.ends")
            if len(ends) != 2:
                self.fail("object.band.ends", data["ends"], "expected two points [[x, y, z], [x, y, z]]")
        declared = ranges(BandSpec)
        segments = len(points) if closed else len(points) + 1
        rest_raw = data.get("rest_length", BandSpec.__dataclass_fields__["rest_length"].default)
        values: dict[str, Any] = {
            k: data[k] for k in ("stiffness", "radius", "mass", "inextensible", "damping") if k in data
        }
        try:
            if isinstance(rest_raw, list):
                if len(rest_raw) != segments:
                    why = f"expected one length or {segments} (one per segment)"
                    self.fail("object.band.rest_length", rest_raw, why)
                rest: float | tuple[float, ...] = tuple(
                    check(v, declared["rest_length"], f"object.band.rest_length[{i}]")
                    for i, v in enumerate(rest_raw)
                )
            else:
                rest = check(rest_raw, declared["rest_length"], "object.band.rest_length")
            values = check_fields(BandSpec, values, lambda key: f"object.band.{key}")
        except SettingError as exc:
            raise ConfigError(f"{self.source}: {exc}") from None
        return BandSpec(points=points, closed=closed, ends=ends, rest_length=rest, **values)

    def points(self, value: Any, key: str) -> tuple[tuple[float, float, float], ...]:
        """A list of [x, y, z] points (m)."""
        if not isinstance(value, list):
            self.fail(key, value, "expected a list of points [[x, y, z], ...]")
        return tuple(self.vector(v, f"{key}[{i}]", 3) for i, v in enumerate(value))  # type: ignore[misc]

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
            "bound_time", "bound_cells",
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
