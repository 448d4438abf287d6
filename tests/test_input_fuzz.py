"""Hostile input, property-based: random command-line option values, random analysis settings
through the Python API, and randomly mutated URDF files. Each either works, with values in their
declared ranges, or ends in one `softfix: error:` line (a SoftfixError in the API) — never a
traceback, never a crash of PyBullet. A fixed set of examples in `make test`, many in `make fuzz`.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict
from pathlib import Path

import pybullet as pb
from hypothesis import example, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.errors import SoftfixError
from softfix_cli.physics.world import World
from softfix_cli.runs.tasks import AnalyzeSettings
from softfix_cli.scene.checks import ranges
from softfix_cli.scene.config import scene_from_dict
from softfix_cli.scene.specs import AnalyzeSpec

runner = CliRunner()

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**12), 10**12),
    st.sampled_from([0, -0.0, 1e-300, 1e300, 0.001, 0.05, 0.051, 86400, 86401, 10000, 10001]),
)  # fmt: skip
texts = st.one_of(
    numbers.map(str), st.text(max_size=12),
    st.sampled_from(["nan", "inf", "-inf", "1e9", "0x10", "1_000", "", " ", "all", "last", "0-3", "3-0"]),
)  # fmt: skip

OPTIONS = ["--tolerance", "--time-limit", "--runs", "--seed", "--jobs", "--frames", "--planner", "--backend"]


@given(st.lists(st.tuples(st.sampled_from(OPTIONS), texts), min_size=1, max_size=3))
@example([("--tolerance", "nan")])
@example([("--seed", "-1")])
@example([("--time-limit", "1e300")])
def test_any_option_values_end_in_one_error_line(tmp_path_factory, options) -> None:
    # A run directory that does not exist: no combination of options can succeed, so every
    # invocation must end in exactly one error line and exit 1 — whichever check refuses first.
    missing = tmp_path_factory.getbasetemp() / "no-such-run"
    args = ["analyze", "--run", str(missing)] + [a for pair in options for a in pair]
    result = runner.invoke(app, args)
    assert result.exit_code == 1, (args, result.output)
    assert "Traceback" not in result.output, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("softfix: error:")]
    assert len(errors) == 1, (args, result.output)


SETTINGS_VALUES = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=6))


@given(st.dictionaries(st.sampled_from(sorted(ranges(AnalyzeSpec))), SETTINGS_VALUES, min_size=1))
@example({"collision_tolerance": -1.0})
@example({"time_limit": math.inf})
def test_api_settings_are_in_range_or_refused(overrides) -> None:
    base = AnalyzeSettings(**asdict(AnalyzeSpec()))
    try:
        settings = base.with_overrides(**overrides)
    except SoftfixError as exc:
        assert "\n" not in str(exc)
        return
    for name, rng in ranges(AnalyzeSpec).items():
        value = getattr(settings, name)
        if rng.kind == "flag":
            assert isinstance(value, bool)
            continue
        if value is None and getattr(AnalyzeSpec(), name) is None:
            continue  # (an automatic setting left automatic)
        assert math.isfinite(value), (name, value)
        assert rng.low is None or value >= rng.low, (name, value)
        assert rng.high is None or value <= rng.high, (name, value)


# ---- URDF contents ---------------------------------------------------------------------------

TWO_LINKS = """<robot name="pair">
  <link name="a">
    <inertial><origin xyz="0 0 0"/><mass value="0.1"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.1 0.02 0.02"/></geometry></collision>
  </link>
  <link name="b">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.1"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.05 0 0"/><geometry><capsule radius="0.01" length="0.08"/></geometry></collision>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="a"/><child link="b"/><origin xyz="0.05 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""
ELEMENTS = ["inertial", "collision", "geometry", "limit", "axis", "origin", "mass", "inertia", "parent",
            "child"]  # fmt: skip

attribute_values = st.one_of(
    texts, st.sampled_from(["0 0", "1 1 1 1", "nan nan nan", "-1 -1 -1", "1e308 0 0", "0 0 0", "a", "b"]),
)  # fmt: skip


def _mutate(data: st.DataObject) -> str:
    text = TWO_LINKS
    for _ in range(data.draw(st.integers(1, 3))):
        if data.draw(st.booleans()):
            spans = [(m.start(1), m.end(1)) for m in re.finditer(r'="([^"]*)"', text)]
            if not spans:
                continue
            start, end = data.draw(st.sampled_from(spans))
            value = data.draw(attribute_values).replace('"', "").replace("<", "").replace("&", "")
            text = text[:start] + value + text[end:]
        else:
            tag = data.draw(st.sampled_from(ELEMENTS))
            text = re.sub(rf"<{tag}\b[^>]*/>|<{tag}\b.*?</{tag}>", "", text, count=1, flags=re.S)
    return text


@settings(max_examples=max(10, settings().max_examples // 4))  # (a PyBullet world per example)
@given(st.data())
def test_mutated_urdfs_load_or_raise_one_line(tmp_path_factory, data) -> None:
    path = Path(tmp_path_factory.mktemp("urdf")) / "pair.urdf"
    path.write_text(_mutate(data))
    scene = scene_from_dict({
        "name": "fuzz", "object": {"urdf": str(path), "position": [0, 0, 0.3]},
        "obstacles": [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}],
    })  # fmt: skip
    try:
        world = World(scene)
    except SoftfixError as exc:
        assert "\n" not in str(exc), str(exc)
        return
    try:
        assert all(0 < m <= 1e4 for m in world.chain.masses), world.chain.masses
        for link in range(-1, len(world.chain.masses) - 1):
            for shape in pb.getCollisionShapeData(world.body, link, physicsClientId=world.client):
                dims = shape[3]
                assert all(math.isfinite(d) and d >= 0 for d in dims) and max(dims) > 0, dims
    finally:
        world.close()
