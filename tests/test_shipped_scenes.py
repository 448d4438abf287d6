"""Every scene softfix ships or shows is accepted as written: the configs, the validation scenes
and every complete scene config in the README and the manual (a YAML block with `name:` and
`object:`), read from the folder its relative paths assume (a config's own; the repository's for
a block in a document)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from softfix_cli.physics.world import World
from softfix_cli.scene.config import load_scene, scene_from_dict
from softfix_cli.scene.strict_yaml import StrictLoader

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "scenes").rglob("*.yaml"))
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _blocks() -> list[tuple[str, str]]:
    out = []
    for doc in DOCUMENTS:
        for k, text in enumerate(re.findall(r"```yaml\n(.*?)```", doc.read_text(), flags=re.S)):
            data = yaml.safe_load(text)
            if isinstance(data, dict) and {"name", "object"} <= set(data):
                out.append((f"{doc.relative_to(ROOT)}#{k}", text))
    return out


BLOCKS = _blocks()


def _uses_meshes(path_or_data: dict) -> bool:
    bodies = [path_or_data.get("object", {}), *path_or_data.get("obstacles", [])]
    return any("mesh" in b or "mesh" in str(b.get("urdf", "")) for b in bodies if isinstance(b, dict))


@pytest.mark.parametrize("config", CONFIGS, ids=[str(c.relative_to(ROOT)) for c in CONFIGS])
def test_a_shipped_config_loads(config: Path) -> None:
    scene = load_scene(config)
    if scene.is_band:  # (their obstacles and starts: tests/test_band_scenes.py)
        band_world = pytest.importorskip("softfix_cli.physics.band_world")
        band_world.BandWorld(scene, tolerance=scene.analyze.collision_tolerance).close()
    elif not _uses_meshes(yaml.safe_load(config.read_text())):  # (mesh scenes: tests/test_meshes.py)
        World(scene, tolerance=scene.analyze.collision_tolerance).close()


def test_the_documents_show_scene_configs() -> None:
    assert any(name.startswith("README.md") for name, _ in BLOCKS)


@pytest.mark.parametrize(("name", "text"), BLOCKS, ids=[n for n, _ in BLOCKS])
def test_a_scene_config_shown_in_a_document_is_accepted(name: str, text: str) -> None:
    data = yaml.load(text, Loader=StrictLoader)  # noqa: S506 (softfix's own safe loader)
    scene = scene_from_dict(data, ROOT, source=name)
    if not _uses_meshes(data):
        World(scene, tolerance=scene.analyze.collision_tolerance).close()
