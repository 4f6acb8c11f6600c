"""Running a scenario file: metrics recomputed independently from the written files.

The double-tank file is the "full experiment" of Table 2.6 with Ms: its index over the
whole run is the thesis's min(I) of the Full column, 0.0478 (Table 2.6; DETAILS.md 1.6).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from constrained_control.config import load_scenario, run_loop, write_run
from constrained_control.config.run import first_step, limit_violation
from constrained_control.core.actuator import Actuator
from constrained_control.sim.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def pi_run(tmp_path_factory):
    loop = load_scenario(EXAMPLES / "first_order_pi.toml")
    result = run_loop(loop)
    folder = tmp_path_factory.mktemp("run")
    files = write_run(result, folder, "PI")
    return loop, result, files


def test_files_hold_the_same_trajectory(pi_run):
    _, result, files = pi_run
    csv = pd.read_csv(files["trajectory_csv"])
    parquet = pd.read_parquet(files["trajectory_parquet"])
    pd.testing.assert_frame_equal(csv, parquet, check_exact=False, rtol=1e-12)
    np.testing.assert_array_equal(parquet["temperature"], result.trajectory.y[:, 0])
    np.testing.assert_array_equal(parquet["temperature_unconstrained"],
                                  result.unconstrained.y[:, 0])
    assert files["figure"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads(files["metrics"].read_text()) == result.metrics


def test_metrics_recomputed_from_the_parquet_file(pi_run):
    *_, files = pi_run
    frame = pd.read_parquet(files["trajectory_parquet"])
    metrics = json.loads(files["metrics"].read_text())
    y, twin, t = frame["temperature"], frame["temperature_unconstrained"], frame["t"]
    # (2.190): mean absolute difference over the run
    assert metrics["index"] == pytest.approx(np.mean(np.abs(y - twin)), rel=1e-12)
    # the applied input respects |u| <= 1 and |du/dt| <= 2 (from the second sample on:
    # without initial_input nothing is held before t = 0)
    u = frame["heater"].to_numpy()
    assert np.max(np.abs(u)) <= 1.0
    assert np.max(np.abs(np.diff(u))) <= 2.0 * 0.05 + 1e-12
    assert metrics["max_limit_violation"] == 0.0
    # overshoot of the first step (1.5 until t = 15 s), by hand
    first = (t < 15.0 - 1e-9).to_numpy()
    out = metrics["outputs"]["temperature"]
    assert out["step_reference"] == 1.5 and out["step_window"] == [0.0, 15.0]
    assert out["overshoot"] == pytest.approx((np.max(y[first]) - 1.5) / 1.5, rel=1e-12)
    assert out["unconstrained"]["overshoot"] == pytest.approx(
        (np.max(twin[first]) - 1.5) / 1.5, rel=1e-12)
    # the limits slow the rise: constrained rise time > unconstrained
    assert out["rise_time"] > out["unconstrained"]["rise_time"]


def test_double_tank_index_is_table_2_6_min_full():
    result = run_loop(load_scenario(EXAMPLES / "double_tank_pid.toml"))
    assert result.metrics["index"] == pytest.approx(0.0478, abs=5e-4)  # Table 2.6, Ms, Full
    assert result.metrics["max_limit_violation"] == 0.0


def test_limit_violation_measures_magnitude_and_rate():
    t = np.arange(4.0) * 0.5
    u = np.array([[0.0], [1.5], [1.5], [-0.5]])
    run = Trajectory(t, u, u, u, u, u, u)
    actuator = Actuator(-1.0, 1.0, rate_lower=-2.0, rate_upper=2.0)
    # magnitude: 1.5 - 1 = 0.5; rate: |1.5 - 0| = 1.5 > 2 * 0.5 = 1 by 0.5, |-2| by 1
    assert limit_violation(run, actuator) == {"magnitude": 0.5, "rate": 1.0}
    assert limit_violation(run, actuator, initial_input=[-1.0]) == {"magnitude": 0.5,
                                                                    "rate": 1.0}


def test_first_step_window():
    assert first_step([0.0, 0.0, 1.0, 1.0, 2.0]) == (2, 4)
    assert first_step([0.0, 0.0]) == (0, 2)
