"""Scene files as people write them: PyBullet's habits for finding files, YAML as YAML defines it,
URDF checks that know a body's role, robots as obstacles (joints by name, prismatic fingers,
`<mimic>`, xacro), and a tolerance that fits a small object."""

from __future__ import annotations

import math
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from softfix_cli.errors import ConfigError, GeometryWarning
from softfix_cli.physics.world import World
from softfix_cli.runs.rundir import read_frames
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.simulate import simulate_scene

DATA = Path(pybullet_data.getDataPath())
PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1", "panda_finger_joint2"]


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def box_urdf(name: str, mass: str = "0", extra: str = "", joints: str = "") -> str:
    """A URDF of one 0.1 m box link `name` (plus `extra` links and `joints`), mass `mass` kg,
    zero inertia — the way URDF marks a fixed body."""
    inertia = '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
    box = '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
    inertial = f'<inertial><mass value="{mass}"/>{inertia}</inertial>'
    return f'<robot name="r"><link name="{name}">{inertial}{box}</link>{extra}{joints}</robot>'


# ---- finding files ---------------------------------------------------------------------------


def test_a_relative_urdf_resolves_against_the_scene_then_search_paths_then_pybullet_data(tmp_path) -> None:
    scene_text = (
        "name: s\nobject: {asset: sphere, position: [0, 0, 1]}\nobstacles: [{urdf: tray/traybox.urdf}]\n"
    )
    scene = load_scene(write(tmp_path / "a" / "scene.yaml", scene_text))
    assert Path(scene.obstacles[0].urdf) == DATA / "tray" / "traybox.urdf"
    # A file of the same name in a listed search folder comes first, and one beside the scene before that.
    write(tmp_path / "lib" / "tray" / "traybox.urdf", box_urdf("tray"))
    listed = scene_text + "search_paths: [../lib]\n"
    scene = load_scene(write(tmp_path / "a" / "scene.yaml", listed))
    assert Path(scene.obstacles[0].urdf) == (tmp_path / "lib" / "tray" / "traybox.urdf").resolve()
    write(tmp_path / "a" / "tray" / "traybox.urdf", box_urdf("tray"))
    scene = load_scene(write(tmp_path / "a" / "scene.yaml", listed))
    assert Path(scene.obstacles[0].urdf) == (tmp_path / "a" / "tray" / "traybox.urdf").resolve()


def test_a_missing_file_says_where_it_looked(tmp_path) -> None:
    write(tmp_path / "lib" / "x.txt", "")
    text = "name: s\nobject: {asset: sphere}\nobstacles: [{urdf: nowhere.urdf}]\nsearch_paths: [lib]\n"
    with pytest.raises(ConfigError) as error:
        load_scene(write(tmp_path / "scene.yaml", text))
    message = str(error.value)
    assert "obstacles[0].urdf: file not found: nowhere.urdf" in message
    for folder in (tmp_path, tmp_path / "lib", DATA):
        assert str(folder.resolve()) in message
    with pytest.raises(ConfigError, match=r"search_paths\[0\] = 'nope': not a folder"):
        load_scene(write(tmp_path / "scene.yaml", text.replace("[lib]", "[nope]")))


def test_mesh_names_resolve_as_pybullets_importer_finds_them(tmp_path) -> None:
    # package://meshes/cube.obj below the URDF's folder (PyBullet keeps the package name as a
    # folder, as pybullet_data's Panda needs), package://my_pkg/... below an ancestor named my_pkg
    # (the ROS convention), and a plain name below a folder above the URDF's.
    cube = DATA / "cube.obj"
    shutil.copy(cube, write(tmp_path / "my_pkg" / "robot" / "meshes" / "cube.obj", "").parent / "cube.obj")
    shutil.copy(cube, write(tmp_path / "my_pkg" / "parts" / "block.obj", "").parent / "block.obj")
    shutil.copy(cube, write(tmp_path / "my_pkg" / "up.obj", "").parent / "up.obj")
    links = "".join(
        f'<link name="{name}"><collision><geometry><mesh filename="{file}" scale="0.05 0.05 0.05"/>'
        "</geometry></collision></link>"
        for name, file in (("a", "package://meshes/cube.obj"), ("b", "package://my_pkg/parts/block.obj"),
                           ("c", "up.obj"))
    )  # fmt: skip
    joints = "".join(
        f'<joint name="j{c}" type="fixed"><parent link="a"/><child link="{c}"/>'
        f'<origin xyz="0 0 {0.2 * k}"/></joint>'
        for k, c in ((1, "b"), (2, "c"))
    )
    write(tmp_path / "my_pkg" / "robot" / "r.urdf", f'<robot name="r">{links}{joints}</robot>')
    scene = write(tmp_path / "s.yaml", "name: s\nobject: {asset: sphere, position: [0, 0, 2]}\n"
                                       "obstacles: [{urdf: my_pkg/robot/r.urdf}]\n")  # fmt: skip
    world = World(load_scene(scene))
    assert {p.name for p in world.sources} == {"r.urdf", "cube.obj", "block.obj", "up.obj"}
    world.close()
    write(tmp_path / "my_pkg" / "robot" / "r.urdf", f'<robot name="r">{links.replace("up.obj", "gone.obj")}'
          f"{joints}</robot>")  # fmt: skip
    with pytest.raises(ConfigError, match=r"link 'c': mesh file gone.obj not found \(looked in: .*robot"):
        World(load_scene(scene))


# ---- YAML as YAML defines it -----------------------------------------------------------------


def test_yaml_anchors_and_merge_keys_share_an_obstacle(tmp_path) -> None:
    text = (
        "name: s\nobject: {asset: sphere, position: [0, 0, 1]}\n"
        "wall: &wall {asset: box, params: {size_x: 0.02, size_y: 0.5, size_z: 0.2},\n"
        "             position: [0.3, 0, 0.1]}\n"
        "obstacles:\n  - *wall\n  - <<: *wall\n    position: [-0.3, 0, 0.1]\n    name: other\n"
    )
    with pytest.raises(ConfigError, match="unknown key 'wall'"):  # (an anchor must live somewhere known)
        load_scene(write(tmp_path / "s.yaml", text))
    text = text.replace("wall: &wall", "obstacles:\n  - &wall").replace("obstacles:\n  - *wall\n", "")
    scene = load_scene(write(tmp_path / "s.yaml", text))
    first, second = scene.obstacles
    assert first.params == second.params == {"size_x": 0.02, "size_y": 0.5, "size_z": 0.2}
    assert first.position == (0.3, 0.0, 0.1) and second.position == (-0.3, 0.0, 0.1)
    assert second.name == "other"
    with pytest.raises(ConfigError, match="key 'name' given twice"):  # duplicates stay an error
        load_scene(write(tmp_path / "s.yaml", text + "    name: again\n"))


def test_base_60_numbers_and_huge_files_are_refused(tmp_path) -> None:
    text = "name: s\nobject: {asset: sphere}\nobstacles: []\nanalyze: {time_limit: 1:30}\n"
    with pytest.raises(ConfigError, match=r"'1:30' is a base-60 number in YAML 1.1 \(it would read as 90\)"):
        load_scene(write(tmp_path / "s.yaml", text))
    scene = load_scene(write(tmp_path / "s.yaml", text.replace("1:30", "90")))
    assert scene.analyze.time_limit == 90.0
    big = write(tmp_path / "big.yaml", "name: s\n" + "# padding\n" * 200_000)
    with pytest.raises(ConfigError, match=r"2.0 MB is not a scene config \(at most 1 MB\)"):
        load_scene(big)


# ---- checks that know a body's role ---------------------------------------------------------


def test_a_fixed_body_written_the_urdf_way_is_an_obstacle_but_not_an_object(tmp_path) -> None:
    body = write(tmp_path / "b.urdf", box_urdf("block"))  # mass 0, zero inertia
    as_obstacle = write(tmp_path / "o.yaml", f"name: s\nobject: {{asset: sphere, position: [0, 0, 1]}}\n"
                                             f"obstacles: [{{urdf: {body}}}]\n")  # fmt: skip
    World(load_scene(as_obstacle)).close()
    as_object = write(tmp_path / "x.yaml", f"name: s\nobject: {{urdf: {body}, position: [0, 0, 1]}}\n")
    with pytest.raises(
        ConfigError, match=r"object \(.*b.urdf\): link 'block' has mass 0.0 kg \(expected > 0"
    ):
        World(load_scene(as_object))


def test_a_joint_axis_and_limits_are_checked_only_where_the_joint_type_uses_them(tmp_path) -> None:
    extra = '<link name="c"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>'

    def scene(kind: str, axis: str, limit: str, role: str) -> Path:
        joint = (f'<joint name="j" type="{kind}"><parent link="block"/><child link="c"/><axis xyz="{axis}"/>'
                 f"{limit}</joint>")  # fmt: skip
        body = write(tmp_path / f"{kind}{role}.urdf", box_urdf("block", "1", extra, joint))
        obj = (
            f"{{urdf: {body}, position: [0, 0, 1]}}"
            if role == "object"
            else "{asset: sphere, position: [0, 0, 2]}"
        )
        obstacles = f"[{{urdf: {body}}}]" if role == "obstacle" else "[]"
        return write(tmp_path / f"{kind}{role}.yaml", f"name: s\nobject: {obj}\nobstacles: {obstacles}\n")

    # A fixed joint with a zero axis (as Franka's panda_joint8 has): fine in both roles.
    for role in ("object", "obstacle"):
        World(load_scene(scene("fixed", "0 0 0", "", role))).close()
    # A revolute joint with a zero axis: refused in both roles, naming the role.
    for role, name in (("object", "object"), ("obstacle", "obstacles[0] (obstacle)")):
        with pytest.raises(
            ConfigError, match=rf"{re.escape(name)}: .*joint 'j' <axis>: xyz = '0 0 0': a revolute"
        ):
            World(load_scene(scene("revolute", "0 0 0", '<limit lower="-1" upper="1"/>', role)))
    # lower > upper bounds the object's search space; an obstacle's joint PyBullet reads as unlimited.
    reversed_limit = '<limit lower="1" upper="-1"/>'
    with pytest.raises(ConfigError, match="lower = 1 rad is above upper = -1 rad"):
        World(load_scene(scene("revolute", "0 0 1", reversed_limit, "object")))
    World(load_scene(scene("revolute", "0 0 1", reversed_limit, "obstacle"))).close()


def test_a_floating_joint_is_warned_about_on_an_obstacle(tmp_path) -> None:
    extra = '<link name="c"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>'
    joint = '<joint name="f" type="floating"><parent link="block"/><child link="c"/></joint>'
    body = write(tmp_path / "f.urdf", box_urdf("block", "0", extra, joint))
    path = write(tmp_path / "s.yaml", f"name: s\nobject: {{asset: sphere, position: [0, 0, 2]}}\n"
                                      f"obstacles: [{{urdf: {body}}}]\n")  # fmt: skip
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        World(load_scene(path)).close()
    assert any(
        issubclass(w.category, GeometryWarning) and "joint 'f' is floating" in str(w.message) for w in said
    )


def test_a_continuous_joint_of_the_object_turns_within_a_full_turn(tmp_path) -> None:
    extra = '<link name="c"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>'
    joint = '<joint name="w" type="continuous"><parent link="block"/><child link="c"/><axis xyz="0 0 1"/>'
    joint += '<origin xyz="0.2 0 0"/></joint>'
    body = write(tmp_path / "w.urdf", box_urdf("block", "1", extra, joint))
    world = World(load_scene(write(tmp_path / "s.yaml", f"name: s\nobject: {{urdf: {body}}}\n")))
    assert world.chain.lower.tolist() == [-math.pi] and world.chain.upper.tolist() == [math.pi]
    world.close()


def test_a_small_object_gets_a_tolerance_that_fits_it(tmp_path) -> None:
    # pybullet_data's 1 cm sphere: its reach (half the diagonal of its 1 cm bounding cube) is
    # 0.005 √3 m, so the automatic tolerance is 2 % of that, 0.173 mm, not 1 mm.
    text = (
        "name: s\nobject: {urdf: sphere_1cm.urdf, position: [0, 0, 0.5]}\nobstacles: [{urdf: plane.urdf}]\n"
    )
    path = write(tmp_path / "s.yaml", text + "simulate: {duration: 0}\n")
    run = simulate_scene(load_scene(path), tmp_path / "run")
    _, stored, _ = read_frames(run)
    assert stored.analyze.collision_tolerance == pytest.approx(0.02 * 0.005 * math.sqrt(3), rel=1e-3)
    explicit = write(tmp_path / "e.yaml", path.read_text() + "analyze: {collision_tolerance: 0.001}\n")
    with pytest.raises(
        ConfigError, match="not small against the object .* or leave it out for the automatic one"
    ):
        scene = load_scene(explicit)
        World(scene, tolerance=scene.analyze.collision_tolerance)


# ---- robots as obstacles -------------------------------------------------------------------------


def panda_scene(tmp_path: Path, joints: str, motion: str = "", duration: float = 0.5) -> Path:
    text = (f"name: panda\nobject: {{asset: sphere, position: [0.6, 0.6, 0.1]}}\n"
            f"obstacles:\n  - urdf: franka_panda/panda.urdf\n    collision: {{mode: hull}}\n"
            f"    joints: {joints}\n{motion}"
            f"simulate: {{duration: {duration}, frames: 3}}\n")  # fmt: skip
    return write(tmp_path / "panda.yaml", text)


def obstacle_joints(run) -> np.ndarray:
    frames, _, _ = read_frames(run)
    return frames[[f"obstacle_0_joint_{i}" for i in range(9)]].to_numpy()


def test_a_robot_is_held_where_its_joints_are_set_by_name(tmp_path) -> None:
    # Franka's arm set by joint name (the others at 0, inside all their limits).
    path = panda_scene(tmp_path, "{panda_joint2: 0.5, panda_joint6: 1.0, panda_finger_joint1: 0.03}")
    values = obstacle_joints(simulate_scene(load_scene(path), tmp_path / "run"))
    expected = [0, 0.5, 0, 0, 0, 1.0, 0, 0.03, 0.03]  # the second finger mimics the first
    assert np.allclose(values, expected, atol=2e-3), values
    # pybullet_data's biped2d has joints without motors (effort 0): left to PyBullet, its prismatic
    # z_to_y slides 3.4 m down in a second under gravity; softfix holds it where the scene sets it.
    text = ("name: biped\nobject: {asset: sphere, position: [2, 2, 0.1]}\nobstacles:\n"
            "  - {urdf: biped/biped2d_pybullet.urdf, joints: {torso_to_rightleg: 0.3}}\n"
            "simulate: {duration: 1.0, frames: 2}\n")  # fmt: skip
    frames, _, _ = read_frames(simulate_scene(load_scene(write(tmp_path / "b.yaml", text)), tmp_path / "b"))
    held = frames[[f"obstacle_0_joint_{i}" for i in range(9)]].to_numpy()[-1]
    assert np.allclose(held, [0, 0, 0, 0.3, 0, 0, 0, 0, 0], atol=2e-3), held


def test_a_prismatic_finger_follows_its_script_by_index_and_its_mimic_follows_it(tmp_path) -> None:
    # PyBullet index 9 is panda_finger_joint1 (joints 7 and 8 are fixed): 0.04 m open → 0.01 m.
    motion = "    motion:\n      - {time: 0.4, joints: {9: 0.01}}\n"
    path = panda_scene(tmp_path, "{9: 0.04, panda_joint4: -2.0, panda_joint6: 2.0}", motion, duration=0.8)
    values = obstacle_joints(simulate_scene(load_scene(path), tmp_path / "run"))
    assert np.allclose(values[0, 7:], [0.04, 0.04], atol=1e-3)
    assert np.allclose(values[-1, 7:], [0.01, 0.01], atol=2e-3), values[-1]
    assert np.allclose(values[-1, [3, 5]], [-2.0, 2.0], atol=2e-3)  # the others keep their target
    with pytest.raises(
        ConfigError, match=r"obstacles\[0\].joints.panda_joint9: obstacle 0 has no movable joint"
    ):
        World(load_scene(panda_scene(tmp_path, "{panda_joint9: 1}")))


def test_a_scripted_joint_that_moves_a_massless_link_is_refused(tmp_path) -> None:
    inertial = (
        '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    box = '<collision><geometry><box size="0.3 0.02 0.02"/></geometry></collision>'
    extra = f'<link name="arm">{inertial}{box}</link>'
    joint = ('<joint name="swing" type="revolute"><parent link="block"/><child link="arm"/>'
             '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>')  # fmt: skip
    body = write(tmp_path / "arm.urdf", box_urdf("block", "0", extra, joint))
    motion = "motion: [{time: 1, joints: 0.5}]"
    path = write(tmp_path / "s.yaml", f"name: s\nobject: {{asset: sphere, position: [0, 0, 2]}}\n"
                                      f"obstacles: [{{urdf: {body}, {motion}}}]\n")  # fmt: skip
    with pytest.raises(
        ConfigError, match="joint 'swing' moves link 'arm' of mass 0.0 kg; PyBullet does not move"
    ):
        World(load_scene(path))


def test_a_xacro_file_is_expanded_with_its_arguments_and_find(tmp_path) -> None:
    shutil.copy(DATA / "cube.obj", write(tmp_path / "my_pkg" / "meshes" / "x", "").parent / "cube.obj")
    write(
        tmp_path / "my_pkg" / "urdf" / "blocks.urdf.xacro",
        """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="blocks">
  <xacro:arg name="width" default="0.1"/>
  <xacro:property name="w" value="$(arg width)"/>
  <xacro:macro name="block" params="name x">
    <link name="${name}"><collision><origin xyz="${x} 0 0"/><geometry><box size="${w} 0.05 0.05"/></geometry>
    </collision></link>
  </xacro:macro>
  <xacro:block name="base" x="0"/>
  <xacro:block name="tip" x="${2*w}"/>
  <link name="top"><collision><geometry>
    <mesh filename="$(find my_pkg)/meshes/cube.obj" scale="0.05 0.05 0.05"/>
  </geometry></collision></link>
  <joint name="j" type="fixed"><parent link="base"/><child link="tip"/></joint>
  <joint name="k" type="fixed"><parent link="base"/><child link="top"/><origin xyz="0 0 0.3"/></joint>
</robot>""",
    )
    body = "{urdf: my_pkg/urdf/blocks.urdf.xacro, xacro_args: {width: 0.2}}"
    path = write(
        tmp_path / "s.yaml", f"name: s\nobject: {{asset: sphere, position: [0, 0, 1]}}\nobstacles: [{body}]\n"
    )
    world = World(load_scene(path))
    lo, hi = world.obstacle_aabb()
    world.close()
    # width 0.2 m: the base spans ±0.1 m, the tip (at x = 2 w) reaches 0.5 m; the 0.05 m cube is at 0.3 m.
    assert lo[0] == pytest.approx(-0.1, abs=2e-3) and hi[0] == pytest.approx(0.5, abs=2e-3)
    assert hi[2] == pytest.approx(0.325, abs=4e-3)  # (PyBullet pads a mesh's box by its margin)
    with pytest.raises(ConfigError, match="xacro_args only applies to a urdf: given as .xacro"):
        load_scene(write(tmp_path / "t.yaml", "name: s\nobject: {asset: sphere}\nobstacles:\n"
                                              "  - {urdf: plane.urdf, xacro_args: {a: 1}}\n"))  # fmt: skip


# ---- PyBullet's own tray, as a PyBullet user would use it ---------------------------------------


def test_a_box_edge_is_checked_where_the_urdf_puts_it() -> None:
    # PyBullet rounds a box's edges by its collision margin (1 mm); softfix checks sharp ones. A
    # sphere (r = 0.03 m) 1.4 mm deep into the tray wall's top edge, by the exact distance of its
    # centre to the tilted 0.02 × 0.15 m section (θ = 0.575469961 rad about y, centred at
    # (0.25, 0.059) m), must read 1.4 mm deep (PyBullet's rounded edge reads 1.0 mm).
    theta = 0.575469961
    edge = np.array([0.25 - 0.01 * math.cos(theta) + 0.075 * math.sin(theta),
                     0.059 + 0.01 * math.sin(theta) + 0.075 * math.cos(theta)])  # fmt: skip
    centre = edge + [-0.0001, 0.0286]
    turn = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
    local = turn.T @ (centre - [0.25, 0.059])  # (x, z) in the wall's section
    outside = np.abs(local) - [0.01, 0.075]
    exact = float(np.linalg.norm(np.maximum(outside, 0)) + min(outside.max(), 0.0)) - 0.03
    scene = load_scene(Path(__file__).resolve().parent.parent / "scenes" / "validation" / "sphere_tray.yaml")
    world = World(scene)
    contacts = world.penetrations(np.array([centre[0], 0.0, centre[1], 0, 0, 0, 1.0]))
    world.close()
    assert exact == pytest.approx(-0.0014, abs=2e-5)
    assert [c.depth for c in contacts] == [pytest.approx(-exact, abs=2e-6)]


def test_a_sphere_dropped_into_pybullets_tray_escapes_over_the_rim(tmp_path) -> None:
    # sphere_small.urdf dropped into tray/traybox.urdf, both found in pybullet_data: once it rests
    # on the floor, its escape is m g (z_top + r − z_rest), z_rest its recorded height.
    from softfix_cli.stages.analyze import analyze_run

    text = ("name: tray\nobject: {urdf: sphere_small.urdf, position: [0.05, -0.03, 0.3]}\n"
            "obstacles: [{urdf: tray/traybox.urdf}]\nsimulate: {duration: 1.5, frames: 2}\n")  # fmt: skip
    run = simulate_scene(load_scene(write(tmp_path / "tray.yaml", text)), tmp_path / "run")
    frames, _, _ = read_frames(run)
    z_rest = float(frames["z"].iloc[-1])
    assert z_rest == pytest.approx(0.045, abs=2e-3)  # on the floor (top at 0.015 m), r = 0.03 m
    theta = 0.575469961
    z_top = 0.059 + 0.01 * math.sin(theta) + 0.075 * math.cos(theta)
    weight = 0.1 * 9.81
    escape = analyze_run(run, frames="last", planners=("bitstar",), runs=1, time_limit=4.0, jobs=1, seed=3)
    value = float(escape["escape_energy"].iloc[0])
    truth = weight * (z_top + 0.03 - z_rest)
    assert truth - weight * (0.001 + 1e-5) <= value <= 1.03 * truth
