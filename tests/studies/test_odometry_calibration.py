"""Study odometry_calibration (thesis 4.2.5): quick pieces by default, the study under slow."""

import math

import numpy as np
import pytest

from constrained_control.core.errors import ArgumentTypeError, InvalidArgumentError
from constrained_control.robot.odometry import OdometryParameters
from constrained_control.studies import odometry_calibration as study
from constrained_control.studies.base import load_reference


def test_step1_noiseless_run_from_two_percent_converges():
    true = OdometryParameters(study.NOMINAL.right_gain / 1.02, study.NOMINAL.left_gain / 1.02,
                              study.NOMINAL.wheel_base)
    out = study.straight_run(study.NOMINAL, true, None)
    assert out["epsilon_a"][0] == pytest.approx(0.02)
    assert abs(out["epsilon_a"][-1]) < 5e-5  # 0.005 %: only encoder quantization left
    # the line controller keeps the true path straight (within a few mm over 4 m)
    assert np.max(np.abs(out["path"][:, 1])) < 5e-3


def test_small_monte_carlo_improves_every_factor():
    mc = study.monte_carlo(3, seed=11)
    for key in ("epsilon_a", "two_r", "two_b", "one_r", "one_b"):
        assert study.improvement(mc[key]) > 10.0, key
    assert mc["two_r"].shape == (3, len(study.square_commands()) + 1)


@pytest.mark.parametrize("argument", ["runs", "processes"])
@pytest.mark.parametrize("bad", [2.7, "2", 0])
def test_monte_carlo_counts_are_integers_named_in_the_error(argument, bad):
    # raised before any realization runs; "2" gave int()'s unnamed error before
    error = ArgumentTypeError if isinstance(bad, str) else InvalidArgumentError
    with pytest.raises(error, match=f"{argument}: expected an integer >= 1"):
        study.monte_carlo(**{"runs": 2, "processes": 1, argument: bad})


def test_table_4_1_reconstruction():
    table = study.observability_table()
    two = table["two-step (gamma_r, gamma_b)"].to_numpy()
    assert math.isinf(two[0])
    assert two[1] == pytest.approx(131.06, rel=1e-3)  # DETAILS 5.3: ~1.3e2
    assert two[2] == pytest.approx(238.13, rel=1e-3)  # DETAILS 5.3: ~2.4e2


def test_reference_file_is_consistent():
    ref = load_reference("odometry_calibration")
    quantities = {c["quantity"] for c in ref["checks"]}
    assert "Fig 4.3 improvement of gamma_a, S(0)/S(M)" in quantities
    thesis = {c["quantity"]: c["thesis"] for c in ref["checks"]}
    assert thesis["Fig 4.6 improvement of gamma_r, S(uncalibrated)/S(M)"] == 75.0
    assert thesis["Fig 4.6 improvement of gamma_b, S(uncalibrated)/S(M)"] == 81.0


def test_monte_carlo_does_not_depend_on_the_number_of_processes():
    quick = study.replace(study.SETUP, straight_duration=2.0, side=0.2)
    one = study.monte_carlo(3, seed=5, setup=quick)
    two = study.monte_carlo(3, seed=5, setup=quick, processes=2)
    assert set(one) == set(two)
    for key in one:
        np.testing.assert_array_equal(one[key], two[key], err_msg=key)
    # realization i is the i-th row whatever the batch, with or without the baseline filter
    np.testing.assert_array_equal(study.realization(2, 5, quick)["two_r"], one["two_r"][2])
    alone = study.monte_carlo(3, seed=5, setup=quick, baseline=False)
    assert "one_r" not in alone
    np.testing.assert_array_equal(alone["two_b"], one["two_b"])


def test_step2_inherits_the_step1_residual():
    """The cause of the Fig 4.6 factors: step 2 keeps the step-1 average gain, so its final
    k_r and b errors equal the step-1 residual (straights fit k_r - k_l, spot turns k_a / b)."""
    mc = study.monte_carlo(8, seed=21)
    residual = mc["epsilon_a"][:, -1]
    assert np.corrcoef(mc["two_r"][:, -1], residual)[0, 1] > 0.95  # 100 runs: 0.99
    assert np.corrcoef(mc["two_b"][:, -1], residual)[0, 1] > 0.8  # 100 runs: 0.93
    # k_r inherits it one to one: S_r(M) ~ S_a(M)
    ratio = np.mean(np.abs(mc["two_r"][:, -1])) / np.mean(np.abs(residual))
    assert 0.8 < ratio < 1.25
    # the uncalibrated errors are those of the nominal parameters, and step 1 leaves b alone
    np.testing.assert_allclose(mc["uncalibrated"][:, 0], mc["epsilon_a"][:, 0], atol=1e-15)
    np.testing.assert_allclose(mc["uncalibrated"][:, 2], mc["two_b"][:, 0], atol=1e-15)


def test_improvement_counts_from_the_given_initial_errors():
    errors = np.array([[0.01, 0.001], [-0.01, -0.001]])
    assert study.improvement(errors) == pytest.approx(10.0)
    assert study.improvement(errors, np.array([0.03, -0.01])) == pytest.approx(20.0)


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    for quantity in ("Fig 4.2 final |epsilon_a| 0.004 % inside our 5-95 % range of realizations",
                     "Fig 4.3 improvement of gamma_a, S(0)/S(M)",
                     "Fig 4.6 improvement of gamma_b, S(uncalibrated)/S(M)",
                     "Fig 4.5 noiseless fixes: convergence",
                     "One-step filter (Larsen 1998) against two-step: final S_r and S_b",
                     "Table 4.1 straight line", "Table 4.1 turning on the spot",
                     "Table 4.1 constant turning"):
        assert frame.loc[quantity, "holds"], quantity
    assert {"fig_4_2", "fig_4_3", "fig_4_5", "fig_4_6"} <= set(result.figures)
