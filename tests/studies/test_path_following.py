"""Study path_following (thesis 4.3.6): the quick study against the thesis (slow)."""

import pytest

from constrained_control.studies import path_following as study


@pytest.mark.slow
def test_quick_study_against_the_thesis():
    result = study.run(quick=True)
    frame = result.compare().set_index("quantity")
    for quantity in ("Fig 4.13 time to x = 1, unconstrained [s]",
                     "Fig 4.13 time to x = 1, constrained [s]",
                     "Fig 4.13 same xy path with and without constraints",
                     "Fig 4.14 early break-off from (-0.5, 0.5, 0): switch within 0.2 s",
                     "Fig 4.15 scaled velocities inside the constraints"):
        assert frame.loc[quantity, "holds"], quantity
