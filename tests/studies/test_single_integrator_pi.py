"""The single-integrator PI study (2.6.1, (2.172)-(2.179)): every check holds in quick mode."""

import math

import numpy as np
import pytest

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.studies import single_integrator_pi as study


@pytest.fixture(scope="module")
def quick():
    return study.run(quick=True)


def test_every_check_holds(quick):
    assert [c.quantity for c in quick.checks if not c.holds] == []


def test_t_max_against_the_analytic_derivative():
    # (2.178) is a root of du/dt of the analytic u(t), and a maximum for zeta < 0.5
    for zeta in (0.05, 0.1, 0.25, 0.45):
        t = study.peak_input_time(zeta, 2.0)
        h = 1e-6
        u = study.input_response([t - h, t, t + h], zeta, 2.0)
        assert (u[2] - u[0]) / (2 * h) == pytest.approx(0.0, abs=1e-6)
        assert u[1] > u[0] and u[1] > u[2]
        # t_max scales as 1/wn
        assert study.peak_input_time(zeta, 1.0) == pytest.approx(2 * t)
    # the principal arctan would land on the undershoot for zeta > sqrt(3)/2; atan2 does not
    z = 0.95
    root = math.sqrt(1 - z * z)
    principal = math.atan(root * (1 - 4 * z * z) / (z * (3 - 4 * z * z))) / root
    u = study.input_response([principal - 1e-6, principal, principal + 1e-6], z, 1.0)
    assert u[1] < u[0] and u[1] < u[2]                   # a minimum
    assert study.peak_input_time(z, 1.0) < 0


def test_design_peaks_at_the_bound():
    for zeta in (0.2, 0.3, 0.45, 0.6, 0.9):
        k, tau_i = study.design(zeta, 0.8)
        wn = math.sqrt(k / tau_i)
        assert k == pytest.approx(2 * zeta * wn)
        t = max(study.peak_input_time(zeta, wn), 0.0)
        assert study.input_response(t, zeta, wn)[0] == pytest.approx(0.8, abs=1e-12)
    with pytest.raises(InvalidArgumentError, match="zeta"):
        study.design(1.5, 1.0)


def test_design_table(quick):
    table = quick.data["designs"]
    rule = table.loc["zeta = 0.7, k = 0.8 (2.179)"]
    assert rule["max u_cmd (step up)"] == pytest.approx(0.8, abs=1e-12)  # u(0) = k
    bad = table.loc["zeta = 0.3, k = 0.8 (rule misapplied)"]
    assert bad["max u_cmd (step up)"] > study.U_MAX and bad["max |y - y_u|"] > 0.1
    assert np.isfinite(table["k"]).all()
    assert {"input_responses", "design_rule"} <= set(quick.figures)


@pytest.mark.slow
def test_full_mode_holds():
    result = study.run(quick=False)
    assert [c.quantity for c in result.checks if not c.holds] == []
