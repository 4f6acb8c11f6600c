"""The AWBT design assistant against Table 2.6 (DETAILS.md 1.6) and its own invariants."""

from __future__ import annotations

import numpy as np
import pytest

from constrained_control.awbt.compare import MIN_ROW, NO_AWBT, compare, search_gain
from constrained_control.awbt.design import design_from_gain, hanus_gain, slowest_poles_gain
from constrained_control.awbt.statespace import TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.plant import LinearPlant, NonlinearPlant
from constrained_control.sim.scenario import Scenario

VALVE = Actuator(0.0, 1.0)
A_TANK = np.array([[-0.015, 0.0], [0.015, -0.015]])
B_TANK = np.array([[0.05], [0.0]])


def pid_controller() -> TwoDofController:
    """DETAILS.md 1.3."""
    return TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]], Gy=[[1], [-5 / 3]],
                            H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])


def double_tank() -> LinearPlant:
    return LinearPlant(A_TANK, B_TANK, [[0.0, 1.0]])


def reference_step() -> Scenario:
    """Table 2.6, "Reference" column: unit step from rest, window [0, 300)."""
    return Scenario(300.0, reference=1.0, name="Reference")


def full_experiment(scale: float = 1.0) -> Scenario:
    """DETAILS.md 1.6: step at 0, x2 += 0.5 at 300 s, load -0.65 after the valve at 600 s."""
    return Scenario(900.0 * scale, reference=1.0, impulses=[(300.0 * scale, [0.0, 0.5])],
                    loads=[(600.0 * scale, [-0.65])], name="full")


WINDOWS = {"Full": (0, 900), "Reference": (0, 300), "Impulse": (300, 600), "Load": (600, 900)}
# Table 2.6 as printed (thesis L1664-1740)
TABLE_2_6 = {
    "Ma": [1.11, 1.11, 1.11, 1.07],
    "Mk": [1.34, 1.50, 1.24, 1.04],
    "Mh": [1.17, 1.12, 1.21, 1.23],
    "Ms": [1.00, 1.00, 1.00, 1.00],
    NO_AWBT: [2.19, 2.44, 1.96, 1.93],
}
MIN_I = [0.0478, 0.0696, 0.0582, 0.0155]


def test_reference_column_ranking() -> None:
    result = compare(pid_controller(), double_tank(), VALVE, reference_step(),
                     astrom_poles=[-0.05, -0.05], sample_time=0.05)
    # Table 2.6 "Reference": Ms 1.00 < Ma 1.11 < Mh 1.12 < Mk 1.50 < no AWBT 2.44
    assert result.ranking == ["Ms", "Ma", "Mh", "Mk", NO_AWBT]
    assert result.best == "Ms"
    column = result.normed["Reference"]
    assert column.drop(MIN_ROW).min() == 1.0          # exactly: the minimum divided by itself
    for name, printed in TABLE_2_6.items():
        assert column[name] == pytest.approx(printed[1], abs=0.025), name
    assert column[MIN_ROW] == pytest.approx(0.0696, abs=5e-4)
    assert column[MIN_ROW] == result.indices["Reference"].min()
    # eigenvalues and verdicts, computed from each M
    table = result.table
    assert bool(table.loc["Ms", "stable"]) and not bool(table.loc[NO_AWBT, "stable"])
    assert "-0.02574" in table.loc["Ms", "eig(F - MH)"]
    np.testing.assert_allclose(result.designs["Mk"].eigenvalues, [-0.2549, -0.05695], atol=1e-4)
    assert result.skipped == {}


def test_windows_split_the_full_run() -> None:
    """Full = mean of the three equal windows (DETAILS.md 1.6), the index (2.190) by hand."""
    scale = 1 / 3
    windows = {k: (v[0] * scale, v[1] * scale) for k, v in WINDOWS.items()}
    result = compare(pid_controller(), double_tank(), VALVE, full_experiment(scale),
                     windows=windows, astrom_poles=[-0.05, -0.05], sample_time=0.1,
                     keep_trajectories=True)
    I = result.indices
    np.testing.assert_allclose(I["Full"], I[["Reference", "Impulse", "Load"]].mean(axis=1),
                               rtol=1e-12)
    run, twin = result.trajectories["Ms"]["full"], result.unconstrained["full"]
    mask = (run.t >= 100 - 1e-9) & (run.t < 200 - 1e-9)
    assert I.loc["Ms", "Impulse"] == pytest.approx(np.mean(np.abs(run.y[mask] - twin.y[mask])),
                                                   rel=1e-12)
    np.testing.assert_allclose(result.normed.drop(MIN_ROW).min(axis=0), 1.0, rtol=0, atol=0)


def test_given_designs_and_skipped_defaults() -> None:
    pid, plant = pid_controller(), double_tank()
    designs = {"slowest": slowest_poles_gain(pid, plant), "hanus": hanus_gain(pid).M,
               "none": None}
    result = compare(pid, plant, VALVE, [reference_step()], designs=designs, sample_time=0.1)
    assert list(result.indices.index) == ["slowest", "hanus", "none"]
    assert result.ranking == ["slowest", "hanus", "none"]
    # a controller with a delay from r to u: Hanus does not apply and is skipped
    delayed = TwoDofController(pid.F, pid.Gr, pid.Gy, pid.H, [[0.0]], pid.Jy)
    result = compare(delayed, plant, VALVE, reference_step(), sample_time=0.1)
    assert "Mh" in result.skipped and "Jr" in result.skipped["Mh"]
    assert set(result.designs) == {"Mk", "Ms", NO_AWBT}


def test_hold_applied_gives_the_same_table() -> None:
    a = compare(pid_controller(), double_tank(), VALVE, reference_step(), sample_time=0.1)
    b = compare(pid_controller(), double_tank(), VALVE, reference_step(), sample_time=0.1,
                hold="applied")
    np.testing.assert_allclose(a.normed.to_numpy(), b.normed.to_numpy(), rtol=2e-2)


def test_nonlinear_plant_uses_the_simulator() -> None:
    tank = NonlinearPlant(lambda t, x, u: A_TANK @ x + B_TANK @ u, lambda t, x: x[1:], 2, 1, 1,
                          substeps=4)
    pid = pid_controller()
    designs = {"Ms": slowest_poles_gain(pid, double_tank()), NO_AWBT: design_from_gain(pid, None)}
    short = Scenario(150.0, reference=1.0)
    nonlinear = compare(pid, tank, VALVE, short, designs=designs, sample_time=0.1)
    linear = compare(pid, double_tank(), VALVE, short, designs=designs, sample_time=0.1)
    np.testing.assert_allclose(nonlinear.indices.to_numpy(), linear.indices.to_numpy(), rtol=1e-6)


def test_search_never_worse_than_slowest_poles() -> None:
    found = search_gain(pid_controller(), double_tank(), VALVE, reference_step(),
                        sample_time=0.1, max_evaluations=12)
    assert found.index <= found.slowest_index
    assert found.design.stable
    assert found.improved == (found.index < found.slowest_index)
    assert sum(found.indices.values()) == pytest.approx(found.index, rel=1e-12)
    np.testing.assert_allclose(found.slowest.eigenvalues,
                               [-0.02574 - 0.0386j, -0.02574 + 0.0386j], atol=1e-4)


@pytest.mark.slow
def test_search_beats_slowest_poles_on_the_reference_step() -> None:
    found = search_gain(pid_controller(), double_tank(), VALVE, reference_step(),
                        sample_time=0.05, max_evaluations=40)
    assert found.improved
    assert found.index < 0.97 * found.slowest_index
    assert np.all(found.design.eigenvalues.real < 0)


@pytest.mark.slow
def test_table_2_6_full_experiment() -> None:
    result = compare(pid_controller(), double_tank(), VALVE, full_experiment(), windows=WINDOWS,
                     astrom_poles=[-0.05, -0.05], sample_time=0.01)
    for name, printed in TABLE_2_6.items():
        np.testing.assert_allclose(result.normed.loc[name, list(WINDOWS)].to_numpy(dtype=float),
                                   printed, atol=0.0101, err_msg=name)
    np.testing.assert_allclose(result.normed.loc[MIN_ROW, list(WINDOWS)].to_numpy(dtype=float),
                               MIN_I, atol=2e-4)
    assert result.ranking == ["Ms", "Ma", "Mh", "Mk", NO_AWBT]


def pole_placement_controller() -> TwoDofController:
    """DETAILS.md 1.7, (2.194)-(2.197), observable canonical realization of R u = T r - S y."""
    alpha, beta = 0.015, 0.05
    a1, a2 = 2 * 0.2549, 0.2549**2
    a3, a4 = 2 * 0.0257, 0.0257**2 + 0.0386**2
    ab = alpha * beta
    r1 = a1 + a3 - 2 * alpha                                                   # (2.194)
    s2 = a2 * a4 / ab                                                          # (2.195)
    s1 = (-alpha**2 * (a1 + a3) + 2 * alpha**3 + a2 * a3 + a1 * a4) / ab       # (2.196)
    s0 = (a1 * a3 - 2 * alpha * (a1 + a3) + 3 * alpha**2 + a2 + a4) / ab       # (2.197)
    t0, t1, t2 = a4 / ab, a4 / ab * a1, a4 / ab * a2
    return TwoDofController(F=[[-r1, 1.0], [0.0, 0.0]], H=[[1.0, 0.0]],
                            Gr=[[t1 - t0 * r1], [t2]], Gy=[[s1 - s0 * r1], [s2]],
                            Jr=[[t0]], Jy=[[s0]])


# Table 2.9 as printed; Mc is the DETAILS.md 1.7 reconstruction eig(F - MH) = -0.0687 +/- 0.0359i
TABLE_2_9 = {
    "Mk": [1.26, 1.01, 1.89, 1.31],
    "Ms": [1.12, 1.41, 1.00, 1.00],
    "Mc": [1.00, 1.00, 1.22, 1.22],
    NO_AWBT: [2.04, 3.06, 1.15, 2.08],
}
MIN_I_2_9 = [0.0551, 0.0841, 0.0617, 0.0048]


@pytest.mark.parametrize(
    ("sample_time", "tolerance", "min_tolerance"),
    [(0.05, 0.03, 0.05), pytest.param(0.01, 0.0151, 0.025, marks=pytest.mark.slow)],
)
def test_table_2_9_pole_placement(sample_time: float, tolerance: float,
                                  min_tolerance: float) -> None:
    from constrained_control.awbt.design import kapoor_gain, place_gain

    pp, plant = pole_placement_controller(), double_tank()
    designs = {
        "Mk": kapoor_gain(pp, plant),
        "Ms": slowest_poles_gain(pp, plant),
        "Mc": place_gain(pp, [-0.0687 + 0.0359j, -0.0687 - 0.0359j], method="compromise"),
        NO_AWBT: design_from_gain(pp, None, "none"),
    }
    scenario = Scenario(750.0, reference=1.0, impulses=[(250.0, [0.0, 0.5])],
                        loads=[(500.0, [-0.65])], name="pole placement")
    windows = {"Full": (0, 750), "Reference": (0, 250), "Impulse": (250, 500),
               "Load": (500, 750)}
    result = compare(pp, plant, VALVE, scenario, designs=designs, windows=windows,
                     sample_time=sample_time)
    for name, printed in TABLE_2_9.items():
        np.testing.assert_allclose(result.normed.loc[name, list(windows)].to_numpy(dtype=float),
                                   printed, atol=tolerance, err_msg=name)
    np.testing.assert_allclose(result.normed.loc[MIN_ROW, list(windows)].to_numpy(dtype=float),
                               MIN_I_2_9, rtol=min_tolerance)
    assert result.ranking[0] == "Mc" and result.ranking[-1] == NO_AWBT


@pytest.mark.slow
def test_search_finds_the_full_experiment_optimum_of_the_pole_placement_loop() -> None:
    """DETAILS.md 1.7: the M minimizing the full-experiment index has eig ~ -0.056 +/- 0.049i."""
    scenario = Scenario(750.0, reference=1.0, impulses=[(250.0, [0.0, 0.5])],
                        loads=[(500.0, [-0.65])])
    found = search_gain(pole_placement_controller(), double_tank(), VALVE, scenario,
                        sample_time=0.05, max_evaluations=80)
    assert found.improved
    np.testing.assert_allclose(found.design.eigenvalues, [-0.056 - 0.049j, -0.056 + 0.049j],
                               atol=3e-3)
