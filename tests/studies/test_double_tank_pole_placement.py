"""Section 2.6.2 (pole placement): (2.194)-(2.197), the 12 % overshoot and Table 2.9."""

import numpy as np

from constrained_control.studies import double_tank_pole_placement as study


def test_every_check_holds():
    result = study.run(quick=True)
    assert [(c.quantity, c.thesis, c.ours) for c in result.checks if not c.holds] == []
    assert set(result.figures) == {"fig_2_25", "fig_2_26"}
    # Mc is labelled as the reconstruction it is
    assert any("Mc" in note and "reconstruction" in note.lower() for note in result.notes)


def test_closed_loop_poles_are_ao_times_ac():
    acl, _, _ = study.controller().closed_loop(study.tank.plant())
    poles = np.sort_complex(np.linalg.eigvals(acl))
    expected = np.sort_complex(np.array([-0.2549, -0.2549, -0.0257 + 0.0386j, -0.0257 - 0.0386j]))
    np.testing.assert_allclose(poles, expected, atol=2e-4)  # a double root splits ~sqrt(eps)
