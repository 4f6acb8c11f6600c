"""Study posture_stabilization (thesis 4.4): pieces by default, the quick study under slow."""

import math

import numpy as np
import pandas as pd
import pytest

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.studies import posture_stabilization as study


def test_fig_4_20_matches_the_thesis_figure():
    fig = study.fig_4_20(duration=20.0, points_per_period=100)
    assert fig["closed_form_error"] < 1e-7 and fig["map_error"] < 1e-7
    assert np.max(fig["posture"][:, 0]) == pytest.approx(0.30, abs=0.01)  # x reaches 0.3 m


def test_table_4_3_quick():
    table = study.table_4_3(periods=3000)
    gauss = table[table["noise"] == "gaussian"]
    assert np.all(np.abs(gauss["ratio"] - 1) < 0.1)
    uniform = table[table["noise"] == "uniform"]
    assert np.all((uniform["ratio"] <= 1 + 1e-12) & (uniform["ratio"] > 0.8))


def test_sensitivity_rows_obey_the_scaling_of_the_printed_norm():
    # ||y||^2 = a_j sum |y_j| (4.96): halving a_j gives the gains of halved noise, so the
    # factors agree (the loop is linear to first order at rest) and the x1 peaks, which go
    # with the square root of the noise, differ by sqrt(2)
    frame = study.sensitivity(seeds=1, steady=(200, 300))
    half_noise = frame.loc["as printed, noise 0.5 mm"]
    half_weight = frame.loc["as printed, a_j = 9"]
    for column in ("none / time-varying (median)", "constant / time-varying (median)"):
        assert half_noise[column] == pytest.approx(half_weight[column], rel=0.02)
    assert (half_weight["sup x1 time-varying [mm]"] / half_noise["sup x1 time-varying [mm]"]
            == pytest.approx(math.sqrt(2), rel=0.02))
    # with noise on y2 alone the printed law's gains are tiny (about 6e-4): far smaller errors
    assert frame.loc["as printed, noise on y2 only", "sup x1 time-varying [mm]"] < 0.6


def test_sensitivity_reuses_the_study_runs_without_changing_the_table():
    # the study's setting (rng [4022, seed], +-1 mm on y1-y3) is the same simulation in
    # filtering() and in the sensitivity table: read from filtering()'s rows, the table is equal
    steady = (200, 300)
    rows = study.filtering(2, steady)["rows"]
    simulated = study.sensitivity(seeds=2, steady=steady)
    reused = study.sensitivity(seeds=2, steady=steady, study_rows=rows)
    pd.testing.assert_frame_equal(reused, simulated, check_exact=True)
    with pytest.raises(InvalidArgumentError, match="study_rows"):
        study.sensitivity(seeds=3, steady=steady, study_rows=rows)  # seed 2 is missing


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    for quantity in ("Fig 4.20 max x [m]",
                     "Appendix B and (4.75) agree with the integrated unicycle",
                     "Table 4.3 closed forms agree with Monte Carlo",
                     "sup x1(k+1/2) no filtering [mm]", "sup x1(k+1/2) constant gains [mm]",
                     "sup x1(k+1/2) time-varying gains [mm]",
                     "Fig 4.22 time-varying gains vs no filtering (median factor)",
                     "Fig 4.22 time-varying vs constant gains (median factor)",
                     "Fig 4.22 constant gains vs no filtering (median factor)"):
        assert frame.loc[quantity, "holds"], quantity
