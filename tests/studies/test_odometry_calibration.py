"""Study odometry_calibration (thesis 4.2.5): quick pieces by default, the study under slow."""

import math

import numpy as np
import pytest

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
    assert thesis["Fig 4.6 improvement of gamma_r, S(0)/S(M)"] == 75.0
    assert thesis["Fig 4.6 improvement of gamma_b, S(0)/S(M)"] == 81.0


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    for quantity in ("Fig 4.3 improvement of gamma_a, S(0)/S(M)",
                     "Fig 4.5 noiseless fixes: convergence",
                     "One-step filter (Larsen 1998) against two-step: final S_r and S_b",
                     "Table 4.1 straight line", "Table 4.1 turning on the spot",
                     "Table 4.1 constant turning"):
        assert frame.loc[quantity, "holds"], quantity
    assert {"fig_4_2", "fig_4_3", "fig_4_5", "fig_4_6"} <= set(result.figures)
