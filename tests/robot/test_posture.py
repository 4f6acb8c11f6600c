"""Chained form (4.70)-(4.71), Morin-Samson controller (4.72)-(4.78), Appendix B, Table 4.3."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.robot.posture import (
    MorinSamsonController,
    chained_derivative,
    from_chained,
    noise_statistics,
    to_chained,
    velocity_from_chained,
)
from constrained_control.robot.unicycle import unicycle_derivative

CTRL = MorinSamsonController(k2=0.1, a=0.25, period=10.0)


def test_chained_form_is_the_unicycle():
    # d/dt (x, y, tan theta) under (v, omega) from (4.71) equals the chained field (4.70)
    p = np.array([0.3, -0.2, 0.4])
    z = to_chained(p)
    u = np.array([0.07, -0.3])
    vel = velocity_from_chained(z, u)
    dp = unicycle_derivative(p, vel)
    dz = np.array([dp[0], dp[1], dp[2] / math.cos(p[2]) ** 2])
    np.testing.assert_allclose(dz, chained_derivative(z, u), atol=1e-14)
    np.testing.assert_allclose(from_chained(z), p, atol=1e-15)


@pytest.mark.parametrize("noise", [np.zeros(3), np.array([0.01, -0.02, 0.03])])
def test_appendix_b_and_period_map_match_integration(noise):
    z0 = to_chained([-0.1, 0.5, math.radians(10)])
    y = z0 + noise
    sol = solve_ivp(lambda t, z: chained_derivative(z, CTRL.inputs(y, t)), (0, 10), z0,
                    rtol=1e-12, atol=1e-13, dense_output=True)
    tau = np.linspace(0, 10, 41)
    # (B.4)-(B.6)
    np.testing.assert_allclose(CTRL.intersample(z0, y, tau), sol.sol(tau).T, atol=1e-9)
    np.testing.assert_allclose(CTRL.sample_map(z0, y), sol.y[:, -1], atol=1e-9)  # (4.75)


def test_perfect_measurements_contract_x2_by_k2():
    z = to_chained([-0.1, 0.5, math.radians(10)])
    z1 = CTRL.sample_map(z)
    # (4.76)-(4.78): x1 = x3 = 0 after one period, x2 = k2 x2 + x3 (a |x2|^(1/2) - x1 / 2)
    assert z1[0] == 0.0 and z1[2] == 0.0
    assert z1[1] == pytest.approx(0.1 * z[1] + z[2] * (0.25 * math.sqrt(z[1]) - 0.5 * z[0]))
    z2 = CTRL.sample_map(z1)
    assert z2[1] == pytest.approx(0.1 * z1[1])  # then exactly k2 per period


def test_closed_form_sums_4_77_and_4_81():
    # (4.77) perfect measurements: x2(k+1) = k2^(k+1) x20 + k2^k x30 (a |x20|^(1/2) - x10 / 2)
    z0 = to_chained([-0.1, 0.5, math.radians(10)])
    run = CTRL.simulate(z0, 8)
    k = np.arange(8)
    expected = 0.1 ** (k + 1) * z0[1] + 0.1**k * z0[2] * (0.25 * math.sqrt(z0[1]) - 0.5 * z0[0])
    np.testing.assert_allclose(run["state"][1:, 1], expected, rtol=1e-12, atol=1e-15)
    # (4.80)-(4.82) noise on y2 only: x1 = x3 = 0 and
    # x2(k+1) = k2^(k+1) x20 + (k2 - 1) sum_i k2^(k-i) e2(i)
    rng = np.random.default_rng(6)
    e = np.zeros((12, 3))
    e[:, 1] = rng.uniform(-1e-3, 1e-3, 12)
    run = CTRL.simulate([0.0, 0.02, 0.0], 12, noise=e)
    assert np.all(run["state"][:, [0, 2]] == 0.0)
    for n in range(12):
        i = np.arange(n + 1)
        x2 = 0.1 ** (n + 1) * 0.02 + (0.1 - 1) * np.sum(0.1 ** (n - i) * e[i, 1])
        assert run["state"][n + 1, 1] == pytest.approx(x2, rel=1e-12, abs=1e-17)


def test_peaks_of_4_83():
    y = np.array([0.0, 4e-4, 0.0])
    tau = np.linspace(0, 10, 4001)
    traj = CTRL.intersample(np.zeros(3), y, tau)
    # x1 peaks at T/2 with 2 a |y2|^(1/2); x3 at T/4 with (k2 - 1)/(pi a) y2/|y2|^(1/2)
    assert np.max(np.abs(traj[:, 0])) == pytest.approx(2 * 0.25 * 0.02, rel=1e-9)
    assert tau[np.argmax(np.abs(traj[:, 0]))] == pytest.approx(5.0)
    assert traj[1000, 2] == pytest.approx((0.1 - 1) / (math.pi * 0.25) * 0.02, rel=1e-9)


def test_table_4_3_gaussian_moments_against_monte_carlo():
    rng = np.random.default_rng(4)
    n = 20000
    e = np.zeros((n, 3))
    e[:, 1] = 1e-3 * rng.standard_normal(n)
    run = CTRL.simulate(np.zeros(3), n, noise=e)
    closed = noise_statistics(0.1, 0.25, std=1e-3)
    x1 = run["x1_half"][20:]
    assert np.mean(x1) == pytest.approx(closed["mean_x1_half"], rel=0.02)
    assert np.mean(x1**2) == pytest.approx(closed["second_moment_x1_half"], rel=0.03)
    assert np.var(run["state"][20:, 1]) == pytest.approx(closed["var_x2"], rel=0.04)
    assert np.var(run["x3_quarter"][20:]) == pytest.approx(closed["var_x3_quarter"], rel=0.03)
    assert np.var(run["measurement"][20:, 1]) == pytest.approx(closed["var_y2"], rel=0.04)
    # the Gaussian expectations of x2, x3, y2 in Table 4.3 are zero (5 standard errors)
    for values in (run["state"][20:, 1], run["x3_quarter"][20:], run["measurement"][20:, 1]):
        assert abs(np.mean(values)) < 5 * np.std(values) / math.sqrt(values.size)


def test_table_4_3_suprema_bound_the_bounded_noise_response():
    rng = np.random.default_rng(5)
    n = 20000
    e = np.zeros((n, 3))
    e[:, 1] = rng.uniform(-1e-3, 1e-3, n)
    run = CTRL.simulate(np.zeros(3), n, noise=e)
    closed = noise_statistics(0.1, 0.25, bound=1e-3)
    assert closed["sup_x1_half"] == pytest.approx(0.02236, rel=1e-3)  # the thesis's 22 mm
    for key, values in (("sup_x1_half", run["x1_half"]), ("sup_x2", run["state"][:, 1]),
                        ("sup_x3_quarter", run["x3_quarter"]),
                        ("sup_y2", run["measurement"][:, 1])):
        peak = np.max(np.abs(values))
        assert 0.9 * closed[key] < peak <= closed[key] * (1 + 1e-12), key
    # the worst case is attained by a worst-case noise sequence: -e_bar, ..., -e_bar, +e_bar
    worst = np.zeros((30, 3))
    worst[:, 1] = -1e-3
    worst[-1, 1] = 1e-3
    peak = CTRL.simulate(np.zeros(3), 30, noise=worst)["x1_half"][-1]
    assert peak == pytest.approx(closed["sup_x1_half"], rel=1e-9)


def test_validation():
    with pytest.raises(InvalidArgumentError, match="k2"):
        MorinSamsonController(1.0, 0.25, 10.0)
    with pytest.raises(InvalidArgumentError, match="posture"):
        to_chained([0.0, 0.0, math.pi / 2])
    with pytest.raises(InvalidArgumentError, match="bound"):
        noise_statistics(0.1, 0.25)
