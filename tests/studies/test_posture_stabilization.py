"""Study posture_stabilization (thesis 4.4): pieces by default, the quick study under slow."""

import numpy as np
import pytest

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


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    for quantity in ("Fig 4.20 max x [m]",
                     "Appendix B and (4.75) agree with the integrated unicycle",
                     "Table 4.3 closed forms agree with Monte Carlo",
                     "sup x1(k+1/2) no filtering [mm]", "sup x1(k+1/2) constant gains [mm]",
                     "Fig 4.22 constant gains vs no filtering (median factor)"):
        assert frame.loc[quantity, "holds"], quantity
