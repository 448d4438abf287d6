"""The stored references (benchmarks/references.json): made apart from the runs they judge, and
applied only to the frame they were made for."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from softfix_cli.stages.analyze import task_seed
from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import references  # noqa: E402


class Frame:
    def __init__(self, start: np.ndarray, obstacles: list[np.ndarray] | None) -> None:
        self.start, self.obstacles = start, obstacles


@pytest.fixture
def stored(tmp_path, monkeypatch) -> Frame:
    frame = Frame(np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]), [np.zeros(7)])
    entry = {"reference_J": 0.5, "runs_J": {"bitstar/1000": 0.5}, "start": references.signature(frame)}
    path = tmp_path / "references.json"
    path.write_text(__import__("json").dumps({"references": {"bench/x": entry}}))
    monkeypatch.setattr(references, "PATH", path)
    return frame


def test_a_stored_reference_applies_only_to_its_own_frame(stored: Frame) -> None:
    assert references.lookup("bench/x", stored) == 0.5
    moved = Frame(stored.start + np.array([0, 0, 1e-5, 0, 0, 0, 0]), stored.obstacles)
    assert references.lookup("bench/x", moved) is None  # the frame changed: no reference
    other = Frame(stored.start, [np.full(7, 0.01)])
    assert references.lookup("bench/x", other) is None  # the obstacles moved
    assert references.lookup("bench/y", stored) is None


def test_the_shipped_references_are_the_lowest_of_their_runs_with_seeds_no_table_uses() -> None:
    shipped = references.load()
    assert shipped, "benchmarks/references.json is missing: make references"
    judged = {task_seed(0, frame, k) for frame in range(200) for k in range(200)} | {7}
    for key, entry in shipped.items():
        bounds = [*entry["runs_J"].values(), *entry.get("earlier_runs_J", {}).values()]
        assert entry["reference_J"] == min(bounds), key
        assert set(entry["planners"]) == {"bitstar", "incremental"} and entry["descent"], key
        assert not set(entry["seeds"] + entry.get("drop_seeds", [])) & judged, key


def test_a_refresh_keeps_the_earlier_bounds_at_the_same_frame_so_a_reference_only_falls() -> None:
    frame = Frame(np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]), None)
    earlier = {"reference_J": 0.50, "runs_J": {"bitstar/1000": 0.50, "incremental/1000": 0.60},
               "made": "2026-12-20", "start": references.signature(frame)}  # fmt: skip
    higher = {"reference_J": 0.52, "runs_J": {"bitstar/1000": 0.52}, "made": "2026-12-21",
              "start": references.signature(frame)}  # fmt: skip
    merged = references.merge(higher, earlier)
    assert merged["reference_J"] == 0.50  # the refresh's runs ended higher: the earlier bound stays
    assert merged["earlier_runs_J"] == {"2026-12-20/bitstar/1000": 0.50, "2026-12-20/incremental/1000": 0.60}
    lower = {**higher, "reference_J": 0.45, "runs_J": {"bitstar/1000": 0.45}}
    assert references.merge(lower, earlier)["reference_J"] == 0.45
    again = references.merge({**higher, "made": "2026-12-22"}, merged)  # earlier runs carried on
    assert again["reference_J"] == 0.50 and len(again["earlier_runs_J"]) == 3
    moved = Frame(frame.start + np.array([0, 0, 1e-5, 0, 0, 0, 0]), None)
    elsewhere = {**earlier, "start": references.signature(moved)}
    assert references.merge(higher, elsewhere) == higher  # another frame's bounds do not apply
