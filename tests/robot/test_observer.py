"""Observer (4.84)-(4.93) with constant and time-varying gains (4.94)-(4.97)."""

import math

import numpy as np
import pytest

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.robot.observer import (
    PostureObserver,
    closed_loop,
    constant_gains,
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
    tv = time_varying_gains()
    assert np.all(tv(np.zeros(3)) == 0.0)  # (4.97) kappa -> 0 as ||y|| -> 0
    assert np.allclose(tv(np.array([1.0, 1.0, 1.0])), 1 - math.exp(-math.sqrt(54)))
    small = tv(np.array([0.0, 1e-3, 0.0]))
    assert small[0] == pytest.approx(1 - math.exp(-math.sqrt(18) * 1e-3))
    norms = [measurement_norm([0.0, s, 0.0]) for s in (1e-4, 1e-3, 1e-2)]
    assert norms == sorted(norms)  # monotone
    literal = time_varying_gains(form="literal")
    assert literal(np.array([0.0, 1e-3, 0.0]))[0] == pytest.approx(
        math.exp(-1 / math.sqrt(18e-3)))
    with pytest.raises(InvalidArgumentError, match="kappa"):
        constant_gains(2.0)
    with pytest.raises(InvalidArgumentError, match="kappa0"):
        time_varying_gains(kappa0=0.0)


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
