"""Study path_following (thesis 4.3.6): the quick study against the thesis (slow)."""

import pytest

from constrained_control.studies import path_following as study


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    # every check of the reference holds (Fig 4.16 since the corner estimate counts the
    # predictor's samples and the weights were recalibrated)
    assert frame["holds"].all(), frame.loc[~frame["holds"].astype(bool), "ours"].to_dict()
    assert frame.loc["Fig 4.16 largest overshoot over the turns [m]", "ours"] < 0.05
    # the nonlinear RH controller takes the 90 and 150 degree turns: every solve converged,
    # the commands inside the limits, the overshoot within "hardly any" as well
    nonlinear = next(t.frame for t in result.tables if t.caption.startswith("Nonlinear"))
    assert (nonlinear["solves not converged"] == 0).all()
    assert nonlinear["inside the constraints"].all()
    assert (nonlinear["overshoot [m]"] < 0.05).all()
