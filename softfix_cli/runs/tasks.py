"""The task types the analysis and its task store share: the settings an analysis runs with
(`AnalyzeSettings`), one planner run (`Task`) and what a frame's analysis starts from
(`FrameInput`, read from a frames table by `frame_inputs`), and a frame's escape problem
(`scene_frame_problem`, as the scene's object is; `frame_problem` for a rigid or articulated
object)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from ..errors import SoftfixError
from ..physics.band_world import BandWorld, process_band_world
from ..physics.world import World, process_world
from ..planning.band_problem import BandProblem
from ..planning.planners import PLANNERS
from ..planning.problem import EscapeProblem
from ..scene.checks import check_fields
from ..scene.frames import BASE_COLUMNS, band_columns, frame_configurations, frame_obstacles, joint_columns
from ..scene.specs import AnalyzeSpec, Scene, planner_seconds


@dataclass(frozen=True)
class AnalyzeSettings(AnalyzeSpec):
    """The settings one analysis runs with: the scene's `analyze:` section (see `AnalyzeSpec`)
    with the command line's overrides applied and checked."""

    @staticmethod
    def from_scene(
        scene: Scene, name_of: Callable[[str], str] | None = None, **overrides: Any
    ) -> AnalyzeSettings:
        """The scene's `analyze:` defaults with the given (non-None) overrides applied; an
        automatic collision tolerance is resolved for the scene's object (`World`)."""
        settings = AnalyzeSettings(**asdict(scene.analyze)).with_overrides(name_of, **overrides)
        if settings.collision_tolerance is None:
            settings = replace(settings, collision_tolerance=scene_world(scene, None).tolerance)
        return settings

    @property
    def tolerance(self) -> float:
        """The collision tolerance (m), resolved (see `from_scene`)."""
        if self.collision_tolerance is None:
            raise ValueError("an automatic collision tolerance is resolved by AnalyzeSettings.from_scene")
        return self.collision_tolerance

    def with_overrides(
        self, name_of: Callable[[str], str] | None = None, **overrides: Any
    ) -> AnalyzeSettings:
        """These settings with the given (non-None) overrides applied and checked against the
        ranges `AnalyzeSpec` declares — the same checks as the YAML reader's. `name_of(field)`
        names a setting in messages (default: the field name, as the Python API takes it)."""
        unknown = sorted(set(overrides) - set(AnalyzeSpec.__dataclass_fields__))
        if unknown:
            raise SoftfixError(f"unknown analysis setting(s) {', '.join(unknown)}")
        given = {k: v for k, v in overrides.items() if v is not None}
        name = name_of or (lambda key: key)
        if "planner_stall" in given:
            given["planner_stall"] = planner_seconds(given["planner_stall"], name("planner_stall"))
        checked = check_fields(AnalyzeSpec, given, name)
        settings = replace(self, **checked)
        for p in settings.planners:
            if p not in PLANNERS:
                raise SoftfixError(f"unknown planner '{p}' (choose from {', '.join(PLANNERS)} or all)")
        return settings


@dataclass(frozen=True)
class Task:
    """One planner run: frame number, planner name, run index and its OMPL seed."""

    frame: int
    planner: str
    run: int
    seed: int

    @property
    def stem(self) -> str:
        """The start of its task file's name: f00007-bitstar-r002."""
        return f"f{self.frame:05d}-{self.planner}-r{self.run:03d}"


@dataclass(frozen=True)
class FrameInput:
    """What a frame's analysis starts from: the object's configuration and, for scenes whose
    obstacles were recorded, every obstacle's configuration at that frame."""

    start: np.ndarray
    obstacles: list[np.ndarray] | None


def frame_inputs(table: pd.DataFrame, scene: Scene) -> dict[int, FrameInput]:
    """FrameInput per frame number of a frames table."""
    configs = frame_configurations(table)
    obstacles = frame_obstacles(table, len(scene.obstacles))
    return {
        int(f): FrameInput(configs[i], obstacles[i] if obstacles is not None else None)
        for i, f in enumerate(table["frame"])
    }


def scene_frame_problem(
    scene: Scene, frame: FrameInput, settings: AnalyzeSettings
) -> tuple[World | BandWorld, EscapeProblem | BandProblem]:
    """This process's world for the scene's kind of object (`scene_world`) with the obstacles placed
    as in the frame, and the frame's escape problem (`planning.band_problem.build_band_problem` for
    a band, `planning.problem.build_problem` otherwise)."""
    from ..planning.band_problem import build_band_problem
    from ..planning.problem import build_problem

    world = scene_world(scene, settings.tolerance)
    given = (frame.start, settings.resolution, settings.max_start_correction, frame.obstacles)
    if isinstance(world, BandWorld):
        return world, build_band_problem(world, *given)
    return world, build_problem(world, *given)


def frame_problem(scene: Scene, frame: FrameInput, settings: AnalyzeSettings) -> tuple[World, EscapeProblem]:
    """`scene_frame_problem` for a rigid or articulated object's scene (SoftfixError for a band's)."""
    _, problem = scene_frame_problem(scene, frame, settings)
    if not isinstance(problem, EscapeProblem):
        raise SoftfixError("a band has no rigid or articulated object's escape problem (scene_frame_problem)")
    return problem.world, problem


def scene_world(scene: Scene, tolerance: float | None) -> World | BandWorld:
    """This process's world for the scene's kind of object (`process_band_world` for a band,
    `process_world` otherwise)."""
    return process_band_world(scene, tolerance) if scene.is_band else process_world(scene, tolerance)


def state_names(world: World | BandWorld) -> list[str]:
    """The columns a configuration of the world's object is stored under (paths, frames): a
    band's `band_columns`, or the base pose and joint angles."""
    if isinstance(world, BandWorld):
        return band_columns(world.model.point_count)
    return BASE_COLUMNS + joint_columns(world.chain.dof_count)
