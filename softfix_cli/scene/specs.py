"""The scene format: the frozen dataclasses a scene config is parsed into, one per section.

`Scene` holds the object (`ObjectSpec`), the obstacles (`ObstacleSpec`, scripted by `Keyframe`s)
and the settings of each stage (`SimulateSpec`, `AnalyzeSpec`, `CameraSpec`); `CollisionSpec`
says how a body's meshes become collision shapes. Each numeric field declares its type, range,
unit and default (`checks.setting`), which the YAML reader (`config`), the command line and the
Python API all enforce and the config reference is generated from. Units are SI throughout.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from .checks import SettingError, check, ranges, setting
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


@dataclass(frozen=True)
class BandSpec:
    """An elastic band (or a chain loop): N control points joined in a polyline by springs that
    pull only when stretched (`physics.band`).

    `points` are the start positions of the N free control points in m. A `closed` band (a loop:
    a rubber band round an hourglass) joins the last point back to the first; an open band has
    two `ends` fixed in the world (m; a mask's band hooked behind an ear), joined to the first and
    the last free point: its segments are ends[0] → points[0] → … → points[-1] → ends[1].
    `stiffness` k (N/m) and `rest_length` ℓ₀ (m; one value for every segment, or one per
    segment) give each segment of length L the energy ½ k max(0, L − ℓ₀)²; with `inextensible`
    a segment may not be longer than ℓ₀ at all (a chain of interlocking links or a rope: its
    points may come closer, never farther) and has no elastic energy. `radius` (m) is the band's
    thickness: every segment collides as a capsule of that radius. `mass` (kg) is spread equally
    over the free control points. `damping` γ (1/s) is the rate at which a point's velocity
    decays in `softfix simulate` (a drag force −γ m v on each point, as air would give; the
    band's contacts are frictionless, so this is what settles it); the analysis ignores it.
    """

    points: tuple[tuple[float, float, float], ...]
    closed: bool = True
    ends: tuple[tuple[float, float, float], ...] = ()
    stiffness: float = setting(10.0, low=0.0, high=1e7, unit="N/m")
    rest_length: float | tuple[float, ...] = setting(0.01, low=0.0, high=100.0, low_open=True, unit="m")
    radius: float = setting(0.002, low=0.0, high=1.0, low_open=True, unit="m")
    mass: float = setting(0.01, low=0.0, high=1e4, unit="kg")
    inextensible: bool = setting(False, "flag")
    damping: float = setting(1.0, low=0.0, high=1e3, unit="1/s")

    @property
    def point_count(self) -> int:
        """N, the free control points."""
        return len(self.points)

    @property
    def segment_count(self) -> int:
        """The springs: N for a closed band, N + 1 for an open one (its two ends included)."""
        return len(self.points) if self.closed else len(self.points) + 1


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
    the object's reach if that is less — `loading.automatic_tolerance`; `simulate` and `replay`
    store the value they used in the run directory's scene), `max_start_correction` the
    largest move in m allowed to bring a recorded start within that tolerance, `resolution` the
    edge-checking resolution as a fraction of the search space's extent; `probe` tries the
    trivial escapes first and `descent` polishes every new best path by peak descent.
    `warm_start` offers each run the escape path the same run found for the previous frame
    (frames are then analysed in order, a wave of tasks per frame); `stall` ends a run once its
    bound has not improved for that many s (0: every run uses its whole time limit; with warm
    starts the runs of a segment's first frame, offered no path, never stall), and
    `planner_stall` sets it per planner ((name, s) pairs; the others take `stall`). `bound_time`
    is the budget in s of each frame's certified lower bound on its escape energy (0: none;
    `stages.bound`), computed after the frame's runs, and `bound_cells` its budget in cells (the
    bound's search ends at whichever comes first; in cells it is the same on any machine).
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
    bound_time: float = setting(2.0, low=0.0, high=MAX_SECONDS, unit="s")
    bound_cells: int = setting(200_000, "integer", 1, 10**8, unit="cells")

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
    object: ObjectSpec | BandSpec
    obstacles: tuple[ObstacleSpec, ...]
    search_paths: tuple[str, ...] = ()
    gravity: float = setting(9.81, low=0.0, high=1000.0, unit="m/s²")
    simulate: SimulateSpec = SimulateSpec()
    analyze: AnalyzeSpec = AnalyzeSpec()
    camera: CameraSpec = CameraSpec()

    @property
    def is_band(self) -> bool:
        """True when the object is a band (`BandSpec`), not a chain of rigid links."""
        return isinstance(self.object, BandSpec)

    @property
    def chain_object(self) -> ObjectSpec:
        """The object of a scene whose object is a chain of rigid links (TypeError for a band)."""
        if isinstance(self.object, BandSpec):
            raise TypeError(f"scene {self.name!r}: the object is a band, not a chain of rigid links")
        return self.object

    def with_tolerance(self, tolerance: float) -> Scene:
        """This scene with `analyze.collision_tolerance` (m) set where it was automatic (None)."""
        if self.analyze.collision_tolerance is not None:
            return self
        return replace(self, analyze=replace(self.analyze, collision_tolerance=float(tolerance)))

    def to_dict(self) -> dict[str, Any]:
        """A plain dict that `scene_from_dict` turns back into an equal Scene."""
        data = asdict(self)
        if isinstance(self.object, BandSpec):
            data["object"] = {"band": data["object"]}
            if self.object.closed:
                del data["object"]["band"]["ends"]
        bodies = [] if isinstance(self.object, BandSpec) else [data["object"]]
        for body in [*bodies, *data["obstacles"]]:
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
