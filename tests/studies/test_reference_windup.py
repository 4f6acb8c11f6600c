"""Study reference_windup (thesis Ch. 3): the claims hold, and the numbers behind them."""

import math

import numpy as np
import pytest

from constrained_control.studies import reference_windup as study
from constrained_control.studies.base import load_reference


@pytest.fixture(scope="module")
def result():
    return study.run(quick=True)


def test_every_check_holds(result):
    frame = result.compare()
    assert len(frame) == len(load_reference("reference_windup")["checks"])
    assert frame["holds"].all(), frame.loc[~frame["holds"], ["quantity", "thesis", "ours"]]


def test_windup_numbers(result):
    table = result.data["table"]
    a = table.loc["A saturation"]
    # the time-based reference runs away by more than 1 m; the closed loop keeps it < 2 cm
    # with the first-order law and < 2.5 cm with the second-order one (measured 0.019 and
    # 0.023: its path speed falls at most at a = 0.3 m/s^2 into a corner, not in one sample)
    assert a.loc["time", "max tracking error [m]"] > 1.0
    assert a.loc["path velocity, first order", "max tracking error [m]"] < 0.02
    assert a.loc["path velocity", "max tracking error [m]"] < 0.025
    assert a.loc["path velocity", "max lead [m]"] <= study.MAXIMUM_LEAD + 0.3 * study.SAMPLE_TIME
    # time-based runs never get within 5 cm; closed loop does, later than the nominal table
    assert math.isinf(a.loc["time", "completion time [s]"])
    nominal = study.saturation_plan().nominal_duration
    assert a.loc["path velocity", "completion time [s]"] > nominal
    # lower bound: 7 m of straights at the wheel limit 0.25 m/s take at least 28 s
    assert a.loc["path velocity", "completion time [s]"] > 7.0 / 0.25


def test_lead_grows_at_the_speed_mismatch():
    """Analytic: the table moves at 0.3 m/s, the saturated robot at 0.25 m/s."""
    run = study.run_mode(study.saturation_plan(), "time", scaling=False, duration=7.0)
    t = run["trajectory"].t
    window = (t >= 2.0) & (t <= 6.0)
    slope = np.polyfit(t[window], run["lead"][window], 1)[0]
    assert slope == pytest.approx(0.3 - study.WHEEL_LIMIT, abs=0.003)
    assert np.abs(run["trajectory"].u_applied[window]).max() == pytest.approx(study.WHEEL_LIMIT)


def test_figures_present(result):
    assert set(result.figures) == {"paths", "tracking_error", "wheel_velocities",
                                   "path_parameter", "path_speed", "obstacle"}
    assert all(len(ax.lines) == 4 for ax in result.figures["path_speed"].axes)  # 2 laws,
    # the profile and the wheel limit, over the whole run and on the first straight
    axes = result.figures["wheel_velocities"].axes
    assert len(axes) == 2 and all(len(ax.lines) >= 5 for ax in axes)  # 3 signals + 2 limits


def test_second_order_pvc_holds_the_wheel_limit_without_chattering(result):
    """At the wheel limit on the first straight (3-6 s) the second-order law's path speed stays
    within 1e-4 of 0.25 m/s (its admissible speed: the tracking command on the limits), while
    the first-order law chatters by a T = 0.012 m/s steps between about 0.244 and 0.256."""
    runs = result.data["runs_a"]
    windows = {}
    for name in ("path velocity", "path velocity, first order"):
        traj = runs[name]["trajectory"]
        window = (traj.t > 3.0) & (traj.t < 6.0)
        windows[name] = np.asarray(traj.info["speed"])[window]
    smooth, chatter = windows["path velocity"], windows["path velocity, first order"]
    assert np.abs(smooth - study.WHEEL_LIMIT).max() < 1e-4
    assert np.ptp(chatter) > 0.01 and np.abs(np.diff(chatter)).max() > 0.01
