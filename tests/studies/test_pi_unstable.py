"""The Fig 1.1 study (PI control of 1/(s - 1) with saturation): every check holds in quick mode."""

import numpy as np
import pytest

from constrained_control.studies import pi_unstable as study


@pytest.fixture(scope="module")
def quick():
    return study.run(quick=True)


def test_every_check_holds(quick):
    assert [c.quantity for c in quick.checks if not c.holds] == []


def test_numbers(quick):
    values = {c.quantity: c.ours for c in quick.checks}
    # python-control step_info on the continuous loop: 40.31 %; sampled at 1 ms: 40.43 %
    assert values["Unsaturated loop: overshoot of the unit step (%)"] == pytest.approx(
        quick.data["reference_overshoot"], abs=0.3)
    assert quick.data["reference_overshoot"] == pytest.approx(40.31, abs=0.01)
    # the recoverable region of x' = x + u, |u| <= 1.5 ends at u_max/a = 1.5
    assert values["Recoverable region edge u_max/a (saturated P loop, bisection on x(0))"] == (
        pytest.approx(1.5, abs=2e-3))
    critical = quick.data["critical"]
    # measured: 0.931 (no AWBT) < 1.101 (tau_t = Ti) < 1.310 (tau_t = T) < 1.5
    assert critical["PI, no anti-windup"] == pytest.approx(0.9314, abs=2e-3)
    assert (critical["PI, no anti-windup"] < 1.0 < critical["PI, back-calculation tau_t = Ti"]
            < critical["PI, back-calculation tau_t = T"] < 1.5)


def test_figure_runs(quick):
    saturated, free = quick.data["saturated"], quick.data["free"]
    # Fig 1.1: the saturated run's applied input sits on the limits, its output runs away
    assert np.max(np.abs(saturated.u_applied)) == pytest.approx(study.LIMIT)
    assert saturated.y[-1, 0] > 5.0
    assert free.u_cmd[0, 0] == pytest.approx(study.GAIN)  # u(0) = K r = 4
    assert "fig_1_1" in quick.figures


@pytest.mark.slow
def test_full_mode_holds():
    result = study.run(quick=False)
    assert [c.quantity for c in result.checks if not c.holds] == []
