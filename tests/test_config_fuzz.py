"""Hostile input: random and mutated scene configs either load or raise ConfigError, never
anything else (property-based: a fixed set of examples in `make test`, many random ones in
`make fuzz`; the profiles are in conftest.py)."""

from __future__ import annotations

import copy

import yaml
from hypothesis import given
from hypothesis import strategies as st

from softfix_cli.errors import ConfigError
from softfix_cli.scene.config import load_scene, scene_from_dict
from softfix_cli.scene.specs import Scene
from tests.conftest import ROOT

BASE = yaml.safe_load((ROOT / "configs" / "starfish_gripper.yaml").read_text())

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.sampled_from(["sphere", "cup", "gripper", "urdf", "../../etc/passwd", "-1", ""]),
)  # fmt: skip
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=10), st.dictionaries(st.text(max_size=10), inner, max_size=5)
    ),
    max_leaves=20,
)


def _paths(data, prefix=()):
    """Every (path, value) in a nested dict/list config."""
    yield prefix, data
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p, _ in _paths(BASE) if p]


def _set(data, path, value):
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


def _loads_or_config_error(data) -> None:
    try:
        scene = scene_from_dict(data, ROOT / "configs", source="fuzz.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("fuzz.yaml"), str(exc)
        assert "\n" not in str(exc)
    else:
        assert isinstance(scene, Scene)


@given(st.lists(st.tuples(st.sampled_from(PATHS), values), min_size=1, max_size=4))
def test_mutated_configs_load_or_raise_config_error(mutations) -> None:
    data = copy.deepcopy(BASE)
    for path, value in mutations:
        try:
            _set(data, path, value)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation replaced the container
    _loads_or_config_error(data)


@given(values)
def test_random_documents_load_or_raise_config_error(data) -> None:
    _loads_or_config_error(data)


@given(st.text(max_size=200))
def test_random_yaml_text_loads_or_raises_config_error(tmp_path_factory, text) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "scene.yaml"
    path.write_text(text)
    try:
        load_scene(path)
    except ConfigError:
        pass
