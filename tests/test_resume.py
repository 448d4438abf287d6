"""Analyses that survive: per-task results, resume after SIGINT/SIGKILL, crashed workers, the
watchdog, the run lock and the Dask backend give the same rows as one uninterrupted analysis."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from softfix_cli.errors import RunDirError
from softfix_cli.runs import execution
from softfix_cli.runs.execution import _guarded
from softfix_cli.runs.rundir import RunDir
from softfix_cli.runs.taskstore import TaskStore, file_count
from softfix_cli.stages.analyze import TasksFailed, analyze_run, run_task
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import ROOT, make_scene

KEYS = ["frame", "planner", "run", "seed"]
SETTINGS = {"planners": ("bitstar", "incremental"), "runs": 2, "time_limit": 0.5}
TASKS = 3 * 2 * 2  # frames × planners × runs


@pytest.fixture(scope="module")
def dropped(tmp_path_factory) -> RunDir:
    """A sphere dropped into a cup, 3 frames: in the air (escape 0 J) and resting (m g H)."""
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.25]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}],
        simulate={"duration": 0.6, "frames": 3},
    )
    return simulate_scene(scene, tmp_path_factory.mktemp("drop") / "run")


@pytest.fixture(scope="module")
def reference(dropped, tmp_path_factory) -> pd.DataFrame:
    """The uninterrupted analysis of a copy of the run."""
    copy = RunDir(tmp_path_factory.mktemp("ref") / "run")
    shutil.copytree(dropped.path, copy.path)
    return analyze_run(copy, jobs=2, **SETTINGS)


def fresh_copy(run: RunDir, tmp_path) -> RunDir:
    copy = RunDir(tmp_path / "run")
    shutil.copytree(run.path, copy.path)
    return copy


def assert_same_rows(table: pd.DataFrame, reference: pd.DataFrame) -> None:
    """Same tasks and seeds, no duplicates, and the same escape energies up to planner noise."""
    a = table.sort_values(KEYS, ignore_index=True)
    b = reference.sort_values(KEYS, ignore_index=True)
    assert not a.duplicated(["frame", "planner", "run"]).any()
    assert len(a) == TASKS
    pd.testing.assert_frame_equal(a[KEYS], b[KEYS])
    assert (a["found"] == b["found"]).all()
    # Runs are stopped by the clock, so bounds differ by planner noise only (descent: < 1 %).
    assert np.allclose(a["escape_energy"], b["escape_energy"], rtol=0.03, atol=0.2 * 9.81 * 0.002)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupt_midway(run: RunDir, sig: int, log) -> subprocess.CompletedProcess:
    """Start `softfix analyze` in its own process group and, once two tasks are stored, send `sig`
    to the whole group — as Ctrl-C in a terminal does, or as losing the machine does."""
    args = [sys.executable, "-m", "softfix_cli.cli", "analyze", "--run", str(run.path), "--jobs", "2",
            "--planner", "all", "--runs", str(SETTINGS["runs"]),
            "--time-limit", str(SETTINGS["time_limit"])]  # fmt: skip
    with open(log, "w") as err:
        # (SIGINT back to its default in the child: a shell starts background jobs with it ignored,
        # which a child inherits, and Python then never raises KeyboardInterrupt)
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=err, cwd=ROOT, start_new_session=True,
                                preexec_fn=_default_sigint)  # fmt: skip
        deadline = time.monotonic() + 120
        while file_count(run.path / "tasks") < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the analysis finished before it could be interrupted"
        os.killpg(proc.pid, sig)
        proc.wait(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "", open(log).read())


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_analysis_resumes_to_the_same_rows(dropped, reference, tmp_path, sig) -> None:
    run = fresh_copy(dropped, tmp_path)
    killed = interrupt_midway(run, sig, tmp_path / "stderr.txt")
    if sig == signal.SIGINT:
        assert killed.returncode == 130, killed.stderr
        assert "run the same command again to resume" in killed.stderr
        assert "Traceback" not in killed.stderr
    else:
        assert killed.returncode == -signal.SIGKILL
    stored = {p.name: p.stat().st_mtime_ns for p in TaskStore(run).finished()}
    assert 2 <= len(stored) < TASKS
    resumed = analyze_run(run, jobs=2, **SETTINGS)
    assert_same_rows(resumed, reference)
    # The tasks finished before the interruption were not run again.
    after = {p.name: p.stat().st_mtime_ns for p in TaskStore(run).finished()}
    assert all(after[name] == mtime for name, mtime in stored.items())
    assert len(after) == TASKS


def test_changed_settings_are_new_tasks_and_force_reruns(dropped, reference, tmp_path) -> None:
    run = fresh_copy(dropped, tmp_path)
    analyze_run(run, jobs=2, frames="0", **SETTINGS)
    assert file_count(run.path / "tasks") == 4
    analyze_run(run, jobs=2, frames="0", **{**SETTINGS, "time_limit": 0.4})  # another budget: new tasks
    assert file_count(run.path / "tasks") == 8
    first = {p.name: p.stat().st_mtime_ns for p in TaskStore(run).finished()}
    analyze_run(run, jobs=2, frames="0", force=True, **SETTINGS)
    again = {p.name: p.stat().st_mtime_ns for p in TaskStore(run).finished()}
    assert sum(again[n] != first[n] for n in first) == 4  # exactly the forced tasks were rerun


def crashing_runner(scene, frame, task, settings):
    """run_task, except that one task kills its worker process (as a segfault would)."""
    if task.frame == 2 and task.planner == "incremental" and task.run == 1:
        os._exit(3)
    return run_task(scene, frame, task, settings)


def test_a_crashing_task_fails_alone_and_is_reported(dropped, reference, tmp_path) -> None:
    run = fresh_copy(dropped, tmp_path)
    with pytest.raises(TasksFailed, match=r"1 of 12 tasks failed \(frame 2 incremental run 1\)"):
        analyze_run(run, jobs=2, task_runner=crashing_runner, **SETTINGS)
    assert file_count(run.path / "tasks") == TASKS - 1
    assert len(list((run.path / "tasks").glob("*.failed"))) == 1
    # Rerunning runs just the failed task.
    assert_same_rows(analyze_run(run, jobs=2, **SETTINGS), reference)
    assert not list((run.path / "tasks").glob("*.failed"))


def _sleep_guarded() -> None:
    _guarded(0, time.sleep, (30.0,), 0.2)


def test_watchdog_ends_a_task_that_overruns() -> None:
    proc = multiprocessing.get_context("spawn").Process(target=_sleep_guarded)
    start = time.monotonic()
    proc.start()
    proc.join(20)
    assert proc.exitcode == -signal.SIGALRM
    assert time.monotonic() - start < 10


def _raise_key_error() -> None:
    raise KeyError(5)


def test_a_killed_pool_is_dropped_without_a_traceback(monkeypatch) -> None:
    """loky's manager thread of a pool killed at Ctrl-C may raise (a race in loky); that must not
    reach the user's terminal, while any other thread's error still does."""
    reported: list[threading.Thread] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: reported.append(args.thread))
    monkeypatch.setattr(execution, "_PREVIOUS_HOOK", execution._PREVIOUS_HOOK)
    pool = execution._pool(1)
    pool.submit(int, "1").result(timeout=60)
    manager = pool._executor_manager_thread
    execution._drop_pool(1, kill=True)
    assert manager in execution._KILLED and threading.excepthook is execution._quiet_killed_pools
    quiet, loud = threading.Thread(target=_raise_key_error), threading.Thread(target=_raise_key_error)
    execution._KILLED.add(quiet)
    for thread in (quiet, loud):
        thread.start()
        thread.join()
    assert reported == [loud]


def test_a_second_analysis_of_the_same_run_is_refused(dropped, tmp_path) -> None:
    run = fresh_copy(dropped, tmp_path)
    with TaskStore(run).lock():
        with pytest.raises(RunDirError, match="another softfix process"):
            analyze_run(run, jobs=1, frames="0", **SETTINGS)
    analyze_run(run, jobs=1, frames="0", runs=1, time_limit=0.2)  # the lock was released


def test_dask_cluster_gives_the_same_rows(dropped, reference, tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    run = fresh_copy(dropped, tmp_path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        table = analyze_run(run, backend="dask", scheduler=cluster.scheduler_address, **SETTINGS)
    assert_same_rows(table, reference)


def test_results_of_other_source_code_are_new_tasks(tmp_path, monkeypatch) -> None:
    """The source digest follows every byte and name of the `.py` files and nothing else, and it
    is in every task's key: an edited softfix under the same version resumes nothing."""
    from softfix_cli import version
    from softfix_cli.runs import taskstore

    src = tmp_path / "pkg"
    (src / "sub").mkdir(parents=True)
    (src / "a.py").write_text("x = 1\n")
    (src / "sub" / "b.py").write_text("y = 2\n")
    first = version.sources_digest(src)
    (src / "notes.txt").write_text("data, not code")
    (src / "sub" / "b.cpython-311.pyc").write_bytes(b"\0compiled")
    assert version.sources_digest(src) == first
    (src / "sub" / "b.py").write_text("y = 3\n")
    edited = version.sources_digest(src)
    (src / "sub" / "b.py").rename(src / "b.py")
    moved = version.sources_digest(src)
    assert len({first, edited, moved}) == 3
    assert version.source_digest() == version.sources_digest(ROOT / "softfix_cli")

    class Frame:
        start, obstacles = np.zeros(7), None

    class Scene:
        @staticmethod
        def to_dict() -> dict[str, object]:
            return {}

    monkeypatch.setattr(taskstore, "source_digest", lambda: first)
    before = taskstore.inputs_key([{"frame": 0}], Frame(), Scene(), "")  # type: ignore[arg-type]
    monkeypatch.setattr(taskstore, "source_digest", lambda: edited)
    after = taskstore.inputs_key([{"frame": 0}], Frame(), Scene(), "")  # type: ignore[arg-type]
    assert before != after
