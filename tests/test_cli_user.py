"""The user's-own-plant commands: ``run``, ``awbt`` and ``sweep`` on the example files.

``awbt examples/double_tank_pid.toml`` must reproduce Table 2.6 (thesis values as printed,
L1664-1740; DETAILS.md 1.6). Every scenario file in examples/ runs; the sweep example runs
on a ``distributed.LocalCluster`` started here and passed by ``--scheduler``.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from constrained_control import cli

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENARIOS = sorted(p for p in EXAMPLES.glob("*.toml") if not p.stem.endswith("_sweep"))
SWEEPS = sorted(EXAMPLES.glob("*_sweep.toml"))

# Table 2.6 as printed: normed index per window, and min(I)
TABLE_2_6 = {
    "Ma": {"Full": 1.11, "Reference": 1.11, "Impulse": 1.11, "Load": 1.07},
    "Mk": {"Full": 1.34, "Reference": 1.50, "Impulse": 1.24, "Load": 1.04},
    "Mh": {"Full": 1.17, "Reference": 1.12, "Impulse": 1.21, "Load": 1.23},
    "Ms": {"Full": 1.00, "Reference": 1.00, "Impulse": 1.00, "Load": 1.00},
    "no AWBT": {"Full": 2.19, "Reference": 2.44, "Impulse": 1.96, "Load": 1.93},
}
TABLE_2_6_MIN = {"Full": 0.0478, "Reference": 0.0696, "Impulse": 0.0582, "Load": 0.0155}


def test_examples_exist():
    names = {p.name for p in SCENARIOS}
    assert {"double_tank_pid.toml", "first_order_pi.toml", "double_tank_mpc.toml"} <= names
    assert SWEEPS


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_run_every_example(path, tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["max_limit_violation"] == 0.0
    frame = pd.read_parquet(out / "trajectory.parquet")
    assert len(frame) == metrics["samples"]
    pd.testing.assert_frame_equal(pd.read_csv(out / "trajectory.csv"), frame,
                                  check_exact=False, rtol=1e-12)
    assert (out / "figure.png").read_bytes()[:4] == b"\x89PNG"
    stdout = capsys.readouterr().out
    assert "index (2.190) vs twin" in stdout


def test_awbt_reproduces_table_2_6(tmp_path, capsys):
    out = tmp_path / "awbt"
    assert cli.main(["awbt", str(EXAMPLES / "double_tank_pid.toml"), "--out", str(out)]) == 0
    document = json.loads((out / "awbt.json").read_text())
    normed = {d["name"]: d["normed"] for d in document["designs"]}
    for design, row in TABLE_2_6.items():
        for column, thesis in row.items():
            assert normed[design][column] == pytest.approx(thesis, abs=0.01), (design, column)
    for column, thesis in TABLE_2_6_MIN.items():
        assert document["min_index"][column] == pytest.approx(thesis, rel=0.01)
    assert document["rankings"] == {
        "Full": "Ms < Ma < Mh < Mk < no AWBT",
        "Reference": "Ms < Ma < Mh < Mk < no AWBT",
        "Impulse": "Ms < Ma < Mh < Mk < no AWBT",
        "Load": "Ms < Mk < Ma < Mh < no AWBT",
    }
    assert document["ranking"] == ["Ms", "Ma", "Mh", "Mk", "no AWBT"]
    table = pd.read_csv(out / "awbt.csv", index_col="design")
    assert table.loc["Ms", "Full"] == 1.0 and table.loc["min(I)", "Full"] == pytest.approx(
        0.0478, rel=0.01)
    stdout = capsys.readouterr().out
    assert "Full: Ms < Ma < Mh < Mk < no AWBT" in stdout


SMALL_STATESPACE = """
[plant]
A = [[-1.0]]
B = [[1.0]]
C = [[1.0]]

[actuator]
lower = -1.0
upper = 1.0

[controller]
type = "statespace"
sample_time = 0.05
anti_windup = "none"

[controller.matrices]   # a PI: u = 2 e + int e
F = [[0.0]]
Gr = [[1.0]]
Gy = [[1.0]]
H = [[1.0]]
Jr = [[2.0]]
Jy = [[2.0]]

[scenario]
duration = 10.0
reference = 1.5

[awbt]
max_evaluations = 12
"""


def test_awbt_search_is_no_worse_than_the_slowest_poles(tmp_path):
    path = tmp_path / "pi.toml"
    path.write_text(SMALL_STATESPACE)
    out = tmp_path / "awbt"
    assert cli.main(["awbt", str(path), "--search", "--out", str(out)]) == 0
    found = json.loads((out / "awbt.json").read_text())["search"]
    assert found["index"] <= found["slowest_index"]
    assert found["evaluations"] <= 13 and found["stable"]


def test_awbt_needs_a_statespace_controller(tmp_path, capsys):
    assert cli.main(["awbt", str(EXAMPLES / "first_order_pi.toml"),
                     "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"constrained-control: error: {EXAMPLES / 'first_order_pi.toml'}: "
                           'controller.type: expected "statespace" for the AWBT assistant (it '
                           "compares choices of M on a 2-DoF controller F, G, H, J), got 'pid'")


def test_bad_file_exits_2_in_one_line_without_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL_STATESPACE.replace('anti_windup = "none"',
                                             'anti_windup = "astrom"\npoles = [-1.0, -2.0]'))
    result = subprocess.run([sys.executable, "-m", "constrained_control.cli", "run", str(path)],
                            capture_output=True, text=True, cwd=tmp_path, check=False)
    assert result.returncode == 2
    assert result.stderr == (f"constrained-control: error: {path}: controller.poles: expected "
                             "shape (1,), got (2,)\n")
    assert "Traceback" not in result.stdout + result.stderr


@pytest.fixture(scope="module")
def scheduler():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:  # import the library in the workers once
            client.run(importlib.import_module, "constrained_control.sweep.tasks")
        yield cluster.scheduler_address


@pytest.mark.parametrize("path", SWEEPS, ids=[p.name for p in SWEEPS])
def test_sweep_example_on_a_given_scheduler_and_rerun(path, tmp_path, scheduler, capsys):
    out = tmp_path / "sweep"
    arguments = ["sweep", str(path), "--scheduler", scheduler, "--out", str(out)]
    assert cli.main(arguments) == 0
    stdout = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    tasks = pd.read_csv(out / "tasks.csv")
    assert f"{summary['tasks']} tasks: {summary['tasks']} computed, 0 already done" in stdout
    assert len(list((out / "results").glob("*.parquet"))) == summary["tasks"] == len(tasks)
    assert (tasks["max_limit_violation"] == 0.0).all()
    for row in summary["summary"]:
        part = tasks[tasks[row["parameter"]] == row["value"]]
        assert row["index_mean"] == pytest.approx(part["index"].mean(), rel=1e-12)
    assert (out / "bands.png").exists()
    assert cli.main(arguments) == 0  # finished: nothing recomputed
    assert (f"{summary['tasks']} tasks: 0 computed, {summary['tasks']} already done"
            in capsys.readouterr().out)


def test_connect_to_nothing_is_a_one_line_config_error():
    from constrained_control.config import ConfigError
    from constrained_control.sweep.runner import connect

    with pytest.raises(ConfigError) as caught:
        connect("tcp://127.0.0.1:9", timeout=0.5)
    assert str(caught.value).startswith("--scheduler: expected the address of a running Dask "
                                        "scheduler (tcp://127.0.0.1:9: ")


@pytest.mark.slow  # waits for the 5 s connection timeout
def test_sweep_unreachable_scheduler_exits_2(tmp_path, capsys):
    code = cli.main(["sweep", str(SWEEPS[0]), "--scheduler", "tcp://127.0.0.1:9",
                     "--out", str(tmp_path / "s")])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("constrained-control: error: --scheduler: expected the address of a "
                          "running Dask scheduler (tcp://127.0.0.1:9")
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["run", "awbt", "sweep"])
def test_help(command, capsys):
    assert cli.main([command, "--help"]) == 0
    assert "Exit codes" in capsys.readouterr().out
