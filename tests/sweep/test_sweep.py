"""Sweeps on Dask: seeds, resume, no recomputation, a worker killed mid-run, the summary.

One small ``distributed.LocalCluster`` (2 worker processes, 1 thread each) serves the module.
Computations are counted by the marker each task attempt writes (``attempts/``).
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pandas as pd
import pytest

from constrained_control.config import ConfigError
from constrained_control.config.sweep import SweepFile
from constrained_control.sweep import (
    load_sweep,
    plan,
    read_result,
    run_sweep,
    run_task,
    write_summary,
)
from constrained_control.sweep.tasks import ATTEMPTS

distributed = pytest.importorskip("distributed")

BASE = """
[plant]
num = [2.0]
den = [5.0, 1.0]

[actuator]
lower = -1.0
upper = 1.0

[controller]
type = "pid"
gain = 3.0
integral_time = 2.0
sample_time = 0.1

[scenario]
duration = 5.0
reference = 1.2

[scenario.noise]
kind = "gaussian"
std = 0.01
seed = 0
"""
SWEEP = """
name = "test sweep"
base = "loop.toml"
seed = 2026

[grid]
"controller.gain" = [1.0, 2.0, 3.0]

[monte_carlo]
draws = 2

[monte_carlo.parameters]
"plant.num[0]" = {{ distribution = "normal", mean = 2.0, std = 0.2 }}

[options]
retries = {retries}
"""


@pytest.fixture(scope="module")
def client():
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the test task functions
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as connected:
        connected.run(importlib.import_module, "constrained_control.sweep.tasks")  # warm up
        yield connected


def _sweep(tmp_path: Path, retries: int = 2) -> tuple[SweepFile, Path]:
    (tmp_path / "loop.toml").write_text(BASE, encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(retries=retries), encoding="utf-8")
    return load_sweep(path), path


def _attempts(out: Path) -> list[str]:
    folder = out / ATTEMPTS
    return sorted(p.name.split(".")[0] for p in folder.iterdir()) if folder.exists() else []


def test_plan_grid_order_and_spawned_seeds(tmp_path):
    sweep, path = _sweep(tmp_path)
    tasks = plan(sweep, path)
    assert [t.parameters["controller.gain"] for t in tasks] == [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]
    assert [t.draw for t in tasks] == [0, 1] * 3
    # task i draws from default_rng(SeedSequence(2026).spawn(6)[i]); noise seed from it too
    children = np.random.SeedSequence(2026).spawn(6)
    for task, child in zip(tasks, children, strict=True):
        expected = np.random.default_rng(child).normal(2.0, 0.2)
        assert task.parameters["plant.num[0]"] == expected
        assert task.document["plant"]["num"] == [expected]
        assert task.parameters["scenario.noise.seed"] == int(child.generate_state(1, np.uint32)[0])
    assert len({t.parameters["plant.num[0]"] for t in tasks}) == 6
    again = plan(sweep, path)
    assert [t.key for t in again] == [t.key for t in tasks]  # reproducible
    # a changed base file gives new task keys: old results are not taken for new ones
    (tmp_path / "loop.toml").write_text(BASE.replace("duration = 5.0", "duration = 6.0"))
    assert not {t.key for t in plan(sweep, path)} & {t.key for t in tasks}


def test_run_rerun_and_resume_after_losing_half(tmp_path, client):
    sweep, path = _sweep(tmp_path)
    out = tmp_path / "out"
    first = run_sweep(sweep, path, out, client=client)
    assert first.complete and first.computed == list(range(6)) and not first.failed
    assert len(_attempts(out)) == 6
    metrics = {i: read_result(p)["metrics"] for i, p in first.results.items()}

    again = run_sweep(sweep, path, out, client=client)  # finished: nothing recomputed
    assert again.computed == [] and again.skipped == list(range(6))
    assert len(_attempts(out)) == 6

    for index in (0, 2, 4):  # lose half of the results
        first.results[index].unlink()
    resumed = run_sweep(sweep, path, out, client=client)
    assert resumed.computed == [0, 2, 4] and resumed.skipped == [1, 3, 5]
    assert resumed.complete
    attempts = _attempts(out)
    assert len(attempts) == 9
    for index in (0, 2, 4):
        assert attempts.count(first.tasks[index].key) == 2
        assert read_result(resumed.results[index])["metrics"] == metrics[index]  # deterministic


def failing_after_three(task, results):
    """An interrupted sweep: tasks 3, 4, 5 never finish."""
    if task.index >= 3:
        raise RuntimeError(f"interrupted before task {task.index} finished")
    return run_task(task, results)


def test_interrupted_sweep_resumes_where_it_stopped(tmp_path, client):
    sweep, path = _sweep(tmp_path, retries=0)
    out = tmp_path / "out"
    partial = run_sweep(sweep, path, out, client=client, task_function=failing_after_three)
    assert not partial.complete
    assert sorted(partial.failed) == [3, 4, 5] and partial.computed == [0, 1, 2]
    assert "interrupted before task 3" in partial.failed[3]
    resumed = run_sweep(sweep, path, out, client=client)
    assert resumed.computed == [3, 4, 5] and resumed.skipped == [0, 1, 2]
    assert resumed.complete
    assert sorted(_attempts(out)) == sorted(t.key for t in resumed.tasks)  # each ran once


def crash_first_attempt(task, results):
    """Kill the worker process on the first attempt at task 1 (marker file: crashed once)."""
    marker = Path(results).parent / "crashed-once"
    if task.index == 1 and not marker.exists():
        marker.touch()
        os._exit(1)
    return run_task(task, results)


def test_worker_killed_mid_run_every_result_exactly_once(tmp_path, client):
    sweep, path = _sweep(tmp_path)
    out = tmp_path / "out"
    outcome = run_sweep(sweep, path, out, client=client, task_function=crash_first_attempt)
    assert (out / "crashed-once").exists()  # a worker really died
    assert outcome.complete and not outcome.failed
    files = sorted((out / "results").iterdir())
    assert [f.name for f in files] == sorted(f"{t.key}.parquet" for t in outcome.tasks)
    assert sorted(read_result(f)["index"] for f in files) == list(range(6))
    # the killed attempt never reached run_task: every task computed exactly once
    assert sorted(_attempts(out)) == sorted(t.key for t in outcome.tasks)


def test_summary_matches_the_task_files(tmp_path, client):
    sweep, path = _sweep(tmp_path)
    outcome = run_sweep(sweep, path, tmp_path / "out", client=client)
    files = write_summary(outcome, sweep)
    summary = pd.read_csv(files["summary_csv"])
    records = [read_result(outcome.results[i]) for i in range(6)]
    for gain in (1.0, 2.0, 3.0):
        values = [r["metrics"]["index"] for r in records
                  if r["parameters"]["controller.gain"] == gain]
        row = summary[summary["value"] == gain].iloc[0]
        assert row["tasks"] == 2
        assert row["index_mean"] == pytest.approx(np.mean(values), rel=1e-12)
        assert row["index_std"] == pytest.approx(np.std(values, ddof=1), rel=1e-12)
        assert row["max_limit_violation_mean"] == 0.0
    tasks = pd.read_csv(files["tasks"])
    assert list(tasks["task"]) == list(range(6))
    for key in ("bands", "metrics_figure"):
        assert files[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trajectory = read_result(outcome.results[0], trajectory=True)["trajectory"]
    assert len(trajectory) == 50 and "y1_unconstrained" in trajectory


def test_sweep_file_errors_name_the_key(tmp_path):
    _, path = _sweep(tmp_path)
    bad = path.read_text().replace('"controller.gain" = [1.0, 2.0, 3.0]',
                                   '"controller.gian.x" = [1.0]')
    path.write_text(bad)
    with pytest.raises(ConfigError) as caught:
        plan(load_sweep(path), path)
    message = str(caught.value)
    assert message.startswith(f'{path}: grid["controller.gian.x"]: expected values the base '
                              "scenario accepts (task 0: controller.gian.x = 1.0")
    assert "loop.toml: controller.gian: expected no such key (valid keys: " in message
    path.write_text(bad.replace('"controller.gian.x"', '"plant.num[3]"'))
    with pytest.raises(ConfigError) as caught:
        plan(load_sweep(path), path)
    assert str(caught.value) == (f"{path}: grid.plant.num[3]: expected an index inside a list "
                                 "of the base scenario")
    path.write_text(SWEEP.format(retries=2).replace("[1.0, 2.0, 3.0]", "[1.0, 0.0]"))
    with pytest.raises(ConfigError) as caught:
        plan(load_sweep(path), path)
    message = str(caught.value)
    assert message.startswith(f'{path}: grid["controller.gain"]: expected values the base '
                              "scenario accepts (task 2: controller.gain = 0.0, plant.num[0]")
    assert message.endswith("controller.gain: expected a non-zero proportional gain, got 0.0)")
    path.write_text(SWEEP.format(retries=2).replace('distribution = "normal"',
                                                    'distribution = "gauss"'))
    with pytest.raises(ConfigError, match=r"monte_carlo.parameters.plant.num\[0\]."
                                          r"distribution: expected one of 'normal', "
                                          r"'uniform' or 'choice', got 'gauss'"):
        load_sweep(path)


@pytest.mark.slow  # a real Ctrl-C of the command line, then the rerun (about 15 s)
def test_ctrl_c_then_rerun_completes_without_recomputing(tmp_path, client):
    import re
    import signal
    import subprocess
    import time

    (tmp_path / "loop.toml").write_text(BASE.replace("duration = 5.0", "duration = 400.0"))
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(retries=2).replace("draws = 2", "draws = 6"))
    out = tmp_path / "out"
    address = client.scheduler.address
    command = [sys.executable, "-m", "constrained_control.cli", "sweep", str(path),
               "--scheduler", address, "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list((out / "results").glob("*.parquet")):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "interrupted" in err
    time.sleep(1.0)  # tasks already running on the cluster may still finish and write
    done_before = {p.name for p in (out / "results").glob("*.parquet")}
    assert 1 <= len(done_before) < 18
    rerun = subprocess.run(command, capture_output=True, text=True, check=False)
    assert rerun.returncode == 0, rerun.stderr
    results = sorted(p.name for p in (out / "results").glob("*.parquet"))
    assert len(results) == 18 and done_before <= set(results)
    # (a task still running on the cluster when the command stopped may have finished since)
    counts = re.search(r"18 tasks: (\d+) computed, (\d+) already done, 0 failed", rerun.stdout)
    assert counts is not None, rerun.stdout
    computed, already = int(counts.group(1)), int(counts.group(2))
    assert computed + already == 18 and already >= len(done_before) and computed >= 1
    # a finished result is never recomputed: its task has exactly one attempt ...
    attempts = _attempts(out)
    for name in done_before:
        assert attempts.count(name.removesuffix(".parquet")) == 1
    # ... and no file is left half-written
    assert not list((out / "results").glob("*.tmp"))
