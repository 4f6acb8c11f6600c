"""Trajectory: the data frame holds every signal, the figure draws the data and the limits."""

import numpy as np

import constrained_control as cc
from constrained_control.studies import double_tank as tank


def _runs():
    ctrl = cc.StateSpaceController(tank.pid(), sample_time=0.5)
    scenario = cc.Scenario(100.0, reference=1.0)
    return (cc.simulate(tank.plant(), ctrl, tank.pump(), scenario),
            cc.simulate_unconstrained(tank.plant(), ctrl, scenario))


def test_to_dataframe_holds_every_signal_with_names():
    run, _ = _runs()
    frame = run.to_dataframe()
    assert list(frame.columns[:4]) == ["t", "r1", "lower level", "lower level_measured"]
    np.testing.assert_array_equal(frame["pump_cmd"], run.u_cmd[:, 0])
    np.testing.assert_array_equal(frame["pump"], run.u_applied[:, 0])
    np.testing.assert_array_equal(frame["upper level"], run.x[:, 0])
    assert len(frame) == 200
    # vector diagnostics become one column per entry
    np.testing.assert_array_equal(frame["controller_state[1]"], run.info["controller_state"][:, 1])


def test_to_dataframe_keeps_ragged_diagnostics_out():
    run, _ = _runs()
    run.info["active_set"] = [list(range(k % 3)) for k in range(len(run.t))]
    run.info["status"] = ["ok"] * len(run.t)
    frame = run.to_dataframe()
    assert "active_set" not in frame
    assert list(frame["status"][:2]) == ["ok", "ok"]


def test_plot_draws_the_data_and_the_limits():
    run, twin = _runs()
    fig = run.plot(unconstrained=twin)
    top, bottom = fig.axes
    np.testing.assert_array_equal(top.lines[0].get_ydata(), run.y[:, 0])
    np.testing.assert_array_equal(top.lines[1].get_ydata(), twin.y[:, 0])
    applied = next(line for line in bottom.lines if line.get_label() == "applied")
    np.testing.assert_array_equal(applied.get_ydata(), run.u_applied[:, 0])
    limits = sorted({float(line.get_ydata()[0]) for line in bottom.lines
                     if line.get_linestyle() == "--"})
    assert limits == [0.0, 1.0]
