"""Section 2.6.2 (PID): every thesis number of Tables 2.6-2.8 and the quoted eigenvalues."""

import numpy as np
import pytest

from constrained_control.sim.experiment import normed_table
from constrained_control.studies import double_tank_pid as study


@pytest.fixture(scope="module")
def quick():
    return study.run(quick=True)


def test_quick_mode_every_check_holds(quick):
    failed = [(c.quantity, c.thesis, c.ours) for c in quick.checks if not c.holds]
    assert failed == []
    # the reference file covers every table cell: 5 designs x (4 + 6 + 5) columns + minima
    table_cells = [c for c in quick.checks if c.quantity.startswith("Table")]
    assert len(table_cells) == (5 + 1 + 1) * (4 + 6 + 5)


def test_quick_mode_figures_and_tables(quick):
    assert set(quick.figures) == {"fig_2_21", "fig_2_22", "fig_2_23", "fig_2_24"}
    normed = quick.tables[1].frame
    np.testing.assert_allclose(normed.drop(index="min(I)").min(axis=0).to_numpy(), 1.0)


def test_eigenvalues_come_from_design_functions():
    d = study.designs()
    # the thesis quotes these eigenvalues (L1604-1627); the functions must produce them
    np.testing.assert_allclose(np.sort(d["Mk"].eigenvalues.real), [-0.2549, -0.0569], atol=5e-5)
    np.testing.assert_allclose(d["Ms"].M.ravel(), [0.05161, -0.05768], atol=1e-4)
    np.testing.assert_allclose(d["Mh"].M.ravel(), [0.03774, -0.06289], atol=1e-5)
    assert all(v.stable for k, v in d.items() if k != "no AWBT")


@pytest.mark.slow
def test_full_mode_every_check_holds():
    result = study.run(quick=False)
    assert [c.quantity for c in result.checks if not c.holds] == []


@pytest.mark.slow
def test_tables_do_not_depend_on_sample_time():
    # DESIGN.md: the continuous-time loop reproduces for a sample time small against the
    # dynamics; halving it moves no normed entry of Tables 2.6-2.8 by 0.01 or more.
    fine, coarse = study.tables(0.01), study.tables(0.02)
    for name in fine:
        diff = (normed_table(fine[name]) - normed_table(coarse[name])).abs()
        assert float(diff.drop(index="min(I)").to_numpy().max()) < 0.01, name
