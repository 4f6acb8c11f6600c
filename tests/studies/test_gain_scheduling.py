"""The gain-scheduling study (Figs 2.13-2.19): every thesis check holds in quick mode."""

import math

import numpy as np
import pytest

from constrained_control.studies import gain_scheduling as study


@pytest.fixture(scope="module")
def quick():
    return study.run(quick=True)


def test_every_check_holds(quick):
    failed = [c.quantity for c in quick.checks if not c.holds]
    assert failed == []
    assert len(quick.checks) >= 20


def test_threshold_numbers(quick):
    values = {c.quantity: c.ours for c in quick.checks}
    # thesis 1.25 to the 0.05 grid: stable at 1.20, unstable at 1.25
    assert values["Threshold x1(0), x2(0) = 1: first divergent point of the 0.05 grid"] == 1.25
    continuous = values["Threshold x1(0), x2(0) = 1, bisection, continuous-time extrapolation"]
    assert 1.20 < continuous <= 1.25
    # the two sample times straddle it with first-order convergence
    coarse, finer = sorted(quick.data["thresholds"].values())
    assert coarse < finer < continuous


def test_bisection_brackets_the_grid_verdicts():
    threshold = study.divergence_threshold(1.0, low=1.0, high=1.5, sample_time=0.01,
                                           tolerance=1e-3, points=8)
    flags = study.diverges([threshold - 2e-3, threshold + 2e-3], 1.0, sample_time=0.01)
    assert list(flags) == [False, True]
    assert study.divergence_threshold(2.0, sample_time=0.01) == 0.0


def test_figures_and_tables(quick):
    assert {"fig_2_13", "fig_2_14", "fig_2_16", "fig_2_17", "fig_2_18", "fig_2_19"} <= set(
        quick.figures)
    locus = quick.tables[0].frame.set_index("order n")
    assert locus.loc[4, "linear scaling unstable above lambda"] == pytest.approx(2.0)
    assert math.isinf(locus.loc[2, "linear scaling unstable above lambda"])
    assert np.isfinite(locus.loc[3, "linear scaling unstable above lambda"])


@pytest.mark.slow
def test_full_mode_holds():
    result = study.run(quick=False)
    assert [c.quantity for c in result.checks if not c.holds] == []
