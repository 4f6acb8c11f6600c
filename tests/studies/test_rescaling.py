"""The rescaling study (Fig 2.12, (2.148)-(2.153)): every thesis check holds in quick mode."""

import numpy as np
import pytest

from constrained_control.studies import rescaling as study


@pytest.fixture(scope="module")
def quick():
    return study.run(quick=True)


def test_every_check_holds(quick):
    assert [c.quantity for c in quick.checks if not c.holds] == []


def test_numbers(quick):
    values = {c.quantity: c.ours for c in quick.checks}
    assert values["(2.153) lower bound of the level"] == pytest.approx(0.3431, abs=1e-4)
    # DETAILS 2.1: level 2 -> ~0.77 within 50 s with the guessed disturbance
    assert values["Fig 2.12 level after 50 s"] == pytest.approx(0.77, abs=0.01)
    # with the disturbance repeated, the level approaches 1/(l1 + l2^2) = 2/3 from above
    assert 2 / 3 * 0.99 <= quick.data["repeated_final_level"] < 0.72
    assert np.all(np.diff(quick.data["repeated_excess"]) < 0)


def test_fourth_order_rescaling_reduces_the_undershoot(quick):
    table = quick.tables[2].frame
    assert table.loc["rescaling (Q = I)", "max |u_cmd|"] < table.loc["unconstrained linear",
                                                                        "max |u_cmd|"]
    assert table.loc["rescaling (Q = I)", "undershoot"] > table.loc["unconstrained linear",
                                                                     "undershoot"]
    assert {"fig_2_12", "fig_2_12_repeated", "chain_rescaling"} <= set(quick.figures)


@pytest.mark.slow
def test_full_mode_holds():
    result = study.run(quick=False)
    assert [c.quantity for c in result.checks if not c.holds] == []
