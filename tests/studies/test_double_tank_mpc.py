"""Study 2.6.3 (Figs 2.27-2.28): the constrained predictive controller on the double tank."""

from __future__ import annotations

import numpy as np
import pytest

from constrained_control.studies import double_tank_mpc as study
from constrained_control.studies.registry import STUDIES


@pytest.fixture(scope="module")
def result():
    return study.run(quick=True)


def test_registered():
    assert STUDIES["double_tank_mpc"].module == study.__name__


def test_fig_2_28_output_never_exceeds_the_reference(result):
    # (2.132) with k1 = 1 and preview: y <= r along the whole run, to the solver tolerance
    assert result.data["fig_2_28_max_excess"] <= 1e-6
    checks = {c.quantity: c for c in result.checks}
    assert checks["Fig 2.28 max(y - r) over the run"].holds
    assert checks["Fig 2.28 samples with softened constraints"].holds


def test_fig_2_28_uses_the_preview():
    run = study.fig_2_28_run(300.0)
    u = run.u_applied[:, 0]
    # the input reaches its limit before the reference step at 250 s is applied
    assert np.max(u[230:250]) == pytest.approx(1.0)
    assert np.all(run.y[:250, 0] <= 0.5 + 1e-6)


def test_mpc_commands_respect_magnitude_and_rate_limits(result):
    checks = {c.quantity: c for c in result.checks}
    assert checks["MPC commands within magnitude and rate limits"].holds
    assert checks["rate limit per sample"].ours == pytest.approx(1 / 3)


def test_unconstrained_poles_reproduce_details_1_8b(result):
    # DETAILS 1.8(b): q_z = 1e-3 gives poles -0.080, -0.034 +- 0.069i, -0.021
    poles = study.closed_loop_poles()
    np.testing.assert_allclose(np.sort(poles.real), [-0.0796, -0.0335, -0.0335, -0.0214],
                               atol=5e-4)
    # q_z = 0: {-0.081, -0.036 +- 0.067i, 0}; q_z = 1e-2: {-0.076 +- 0.022i, -0.032 +- 0.082i}
    np.testing.assert_allclose(np.sort(study.closed_loop_poles(0.0).real),
                               [-0.0813, -0.0362, -0.0362, 0.0], atol=5e-4)
    np.testing.assert_allclose(np.sort(np.abs(study.closed_loop_poles(1e-2).imag))[::2],
                               [0.0223, 0.0822], atol=5e-4)


def test_comparison_table_is_complete_and_consistent(result):
    frame = result.data["comparison"]
    assert len(frame) == 12
    assert np.all(np.isfinite(frame.to_numpy()))
    # without anti-windup the pole-placement loop overshoots about 50 % (Fig 2.26 (d))
    assert frame.loc[("AWBT no AWBT", "magnitude"), "overshoot (%)"] > 40
    # the alternative reconstruction makes the thesis's overshoot claim hold
    checks = {c.quantity: c for c in result.checks}
    assert checks["Fig 2.27 MPC (disturbance model) overshoots less than AWBT Mc"].holds
    assert set(result.figures) == {"fig_2_27", "fig_2_28"}
