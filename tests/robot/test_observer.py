"""Observer (4.84)-(4.93) with constant and time-varying gains (4.94)-(4.97)."""

import math

import numpy as np
import pytest

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.robot.observer import (
    PostureObserver,
    closed_loop,
    constant_gains,
    literal_measurement_norm,
    measurement_norm,
    time_varying_gains,
)
from constrained_control.robot.posture import MorinSamsonController, to_chained

CTRL = MorinSamsonController(k2=0.1, a=0.25, period=10.0)


def test_model_of_4_85_is_the_period_map():
    rng = np.random.default_rng(0)
    obs = PostureObserver(CTRL, constant_gains(0.5))
    for _ in range(20):
        z = rng.normal(scale=0.1, size=3)
        u = rng.normal(scale=0.1, size=3)
        np.testing.assert_allclose(obs.predict(z, u), CTRL.sample_map(z, u), atol=1e-15)


def test_estimation_error_is_the_linear_system_4_93():
    # z_tilde(k+1) = diag(1 - kappa) z_tilde(k) + K(k) e(k+1), whatever the state and input
    rng = np.random.default_rng(1)
    kappa = np.array([0.3, 0.7, 1.5])
    obs = PostureObserver(CTRL, constant_gains(kappa))
    for _ in range(20):
        z = rng.normal(scale=0.2, size=3)
        z_hat = z + rng.normal(scale=0.01, size=3)
        u = rng.normal(scale=0.2, size=3)  # any controller input
        e = rng.normal(scale=1e-3, size=3)
        z_next = CTRL.sample_map(z, u)
        z_hat_next = obs.step(z_hat, u, z_next + e)
        K = obs.gain_matrix(kappa, u)
        expected = (1 - kappa) * (z_hat - z) + K @ e
        np.testing.assert_allclose(z_hat_next - z_next, expected, atol=1e-14)


def test_gain_laws():
    # (4.95)-(4.96) as printed (the default): kappa = kappa0 exp(-1/||y||),
    # ||y|| = (sum a_j |y_j|^p)^(1/q) = sqrt(18 sum |y_j|) for p = 1, q = 2, a_j = 18
    tv = time_varying_gains()
    assert np.all(tv(np.zeros(3)) == 0.0)  # (4.97) kappa -> 0 as ||y|| -> 0
    y = np.array([1e-3, -2e-3, 5e-4])
    assert literal_measurement_norm(y) == pytest.approx(math.sqrt(18 * 3.5e-3), rel=1e-14)
    np.testing.assert_allclose(tv(y), math.exp(-1 / math.sqrt(18 * 3.5e-3)), rtol=1e-14)
    assert tv(np.array([0.0, 1e-3, 0.0]))[0] == pytest.approx(math.exp(-1 / math.sqrt(18e-3)))
    assert tv(np.array([1e8, 0.0, 0.0]))[0] == pytest.approx(1.0, abs=1e-4)  # -> kappa0
    half = time_varying_gains(kappa0=[0.5, 1.0, 1.5])(y)
    np.testing.assert_allclose(half / half[1], [0.5, 1.0, 1.5], rtol=1e-14)
    # monotone in ||y||, and inside the stability bounds 0 <= kappa < kappa0 < 2 (4.93)
    gains = [tv(np.array([0.0, s, 0.0]))[0] for s in np.logspace(-6, 3, 50)]
    assert np.all(np.diff(gains) > 0) and 0.0 < gains[0] and gains[-1] < 1.0
    # DETAILS 5.5's reconstruction kappa0 (1 - exp(-||y||)), ||y|| = (sum a_j |y_j|^q)^(p/q)
    rec = time_varying_gains(form="reconstruction")
    assert np.all(rec(np.zeros(3)) == 0.0)
    assert np.allclose(rec(np.array([1.0, 1.0, 1.0])), 1 - math.exp(-math.sqrt(54)))
    small = rec(np.array([0.0, 1e-3, 0.0]))
    assert small[0] == pytest.approx(1 - math.exp(-math.sqrt(18) * 1e-3))
    norms = [measurement_norm([0.0, s, 0.0]) for s in (1e-4, 1e-3, 1e-2)]
    assert norms == sorted(norms)  # monotone
    with pytest.raises(InvalidArgumentError, match="kappa"):
        constant_gains(2.0)
    with pytest.raises(InvalidArgumentError, match="kappa0"):
        time_varying_gains(kappa0=0.0)
    with pytest.raises(InvalidArgumentError, match="weights"):
        time_varying_gains(weights=[18.0, 0.0, 18.0])
    with pytest.raises(InvalidArgumentError, match="form"):
        time_varying_gains(form="other")


def test_filtering_reduces_the_x1_peaks():
    # thesis 4.4.3: 22 mm without filtering, 8.4 mm with constant gains 0.2
    rng = np.random.default_rng(2)
    e = np.zeros((401, 3))
    e[:, 1] = rng.uniform(-1e-3, 1e-3, 401)
    none = closed_loop(CTRL, np.zeros(3), e)
    const = closed_loop(CTRL, np.zeros(3), e, PostureObserver(CTRL, constant_gains(0.2)),
                        np.zeros(3))
    tv = closed_loop(CTRL, np.zeros(3), e, PostureObserver(CTRL, time_varying_gains()),
                     np.zeros(3))
    peak = {name: np.max(np.abs(r["x1_half"][100:])) for name, r in
            (("none", none), ("const", const), ("tv", tv))}
    assert 0.019 < peak["none"] <= 0.02237
    assert 0.006 < peak["const"] < 0.0095
    assert peak["tv"] < 0.3 * peak["const"]


def test_observer_converges_from_a_wrong_estimate_without_noise():
    z0 = to_chained([-0.1, 0.5, math.radians(10)])
    e = np.zeros((41, 3))
    run = closed_loop(CTRL, z0, e, PostureObserver(CTRL, constant_gains(0.5)), np.zeros(3))
    # the error halves every sample: (4.93) with kappa = 0.5 and e = 0
    np.testing.assert_allclose(np.linalg.norm(run["error"][1:11], axis=1)
                               / np.linalg.norm(run["error"][:10], axis=1), 0.5, rtol=1e-9)


def test_time_varying_gains_reproduce_the_thesis_with_noise_on_all_measurements():
    # thesis 4.4.3: sup x1(k+1/2) 1.6 mm with time-varying gains, 8.4 mm with constant gains;
    # mean ||estimation error|| at steady state 28 times below no filtering, 9 below constant
    # gains. Printed law (4.95)-(4.96), uniform +-1 mm on y1, y2, y3, from rest; 4 seeds,
    # medians, the study's 50 % bands for the factors and +-0.5 mm for the peak.
    window = slice(1000, 1100)
    none_tv, const_tv, peaks = [], [], []
    for seed in range(4):
        e = np.random.default_rng([4022, seed]).uniform(-1e-3, 1e-3, (1101, 3))
        runs = [closed_loop(CTRL, np.zeros(3), e)] + [
            closed_loop(CTRL, np.zeros(3), e, PostureObserver(CTRL, law), np.zeros(3))
            for law in (constant_gains(0.2), time_varying_gains())]
        err = [np.mean(np.linalg.norm(r["error"][window], axis=1)) for r in runs]
        none_tv.append(err[0] / err[2])
        const_tv.append(err[1] / err[2])
        peaks.append(np.max(np.abs(runs[2]["x1_half"][window])))
    assert 14.0 < np.median(none_tv) < 42.0
    assert 4.5 < np.median(const_tv) < 13.5
    assert 1.1e-3 < max(peaks) < 2.1e-3


def test_gains_may_be_evaluated_on_the_previous_measurement():
    # (4.93) holds for any gain sequence; with gains_from_previous the gain K(k) is the law
    # evaluated on y(k), known before y(k+1) arrives
    law = time_varying_gains()
    rng = np.random.default_rng(3)
    e = rng.uniform(-1e-3, 1e-3, (31, 3))
    z0 = np.array([0.02, -0.01, 0.05])
    obs = PostureObserver(CTRL, law)
    run = closed_loop(CTRL, z0, e, obs, np.zeros(3), gains_from_previous=True)
    z, z_hat = run["state"], run["estimate"]
    for k in range(30):
        kappa = law(z[k] + e[k])
        K = obs.gain_matrix(kappa, z_hat[k])
        expected = (1 - kappa) * (z_hat[k] - z[k]) + K @ e[k + 1]
        np.testing.assert_allclose(z_hat[k + 1] - z[k + 1], expected, atol=1e-15)
    # the default evaluates the law on the measurement being incorporated, y(k+1)
    y1 = z[1] + e[1]
    step = obs.step(z_hat[0], z_hat[0], y1)
    assert np.array_equal(step, obs.step(z_hat[0], z_hat[0], y1, gain_measurement=y1))
    assert not np.allclose(step, z_hat[1])
