"""Unicycle kinematics (4.1), exact discretization (4.2) and wheel map (4.28)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from constrained_control.core.errors import DimensionError, InvalidArgumentError
from constrained_control.robot.unicycle import (
    body_from_wheels,
    half_angle_sinc,
    unicycle_derivative,
    unicycle_step,
    wheel_map,
    wheels_from_body,
)


@pytest.mark.parametrize(
    ("v", "omega"), [(0.2, 0.0), (0.2, 0.5), (-0.3, 1.7), (0.0, -2.0), (0.5, 1e-9), (1.0, 6.0)]
)
def test_exact_discretization_matches_scipy_integration(v, omega):
    # independent reference: integrate (4.1) with constant inputs by SciPy to 1e-12
    z0 = np.array([0.3, -0.2, 0.7])
    T = 0.8
    sol = solve_ivp(
        lambda t, z: unicycle_derivative(z, [v, omega]), (0, T), z0, rtol=1e-12, atol=1e-13
    )
    np.testing.assert_allclose(unicycle_step(z0, [v, omega], T), sol.y[:, -1], atol=1e-10)


def test_small_angle_limit_is_continuous_and_finite():
    z0 = [0.0, 0.0, 0.3]
    straight = unicycle_step(z0, [0.2, 0.0], 0.04)
    for omega in (1e-6, 1e-12, 1e-300, -1e-300):
        z = unicycle_step(z0, [0.2, omega], 0.04)
        assert np.all(np.isfinite(z))
        np.testing.assert_allclose(z[:2], straight[:2], atol=1e-9)
    # the sinc factor: exactly 1 at zero, Taylor 1 - a^2/24 for small a
    assert half_angle_sinc(0.0) == 1.0
    a = 1e-4
    assert abs(float(half_angle_sinc(a)) - (1 - a**2 / 24)) <= 2.3e-16


def test_wheel_map_round_trip_and_matrix():
    b = 0.54
    Fw = wheel_map(b)
    wheels = np.array([[0.25, 0.1], [-0.2, 0.2], [0.0, 0.0]])
    body = body_from_wheels(wheels, b)
    np.testing.assert_allclose(body, wheels @ Fw.T)
    np.testing.assert_allclose(wheels_from_body(body, b), wheels)
    # (4.28) inverse: F_w^-1 = [1 b/2; 1 -b/2]
    np.testing.assert_allclose(np.linalg.inv(Fw), [[1, b / 2], [1, -b / 2]])


def test_validation_names_the_argument():
    with pytest.raises(DimensionError, match="velocity"):
        unicycle_step([0, 0, 0], [1.0], 0.1)
    with pytest.raises(InvalidArgumentError, match="sample_time"):
        unicycle_step([0, 0, 0], [1.0, 0.0], 0.0)
    with pytest.raises(InvalidArgumentError, match="wheel_base"):
        wheels_from_body([0.1, 0.1], -1.0)
    with pytest.raises(DimensionError, match="wheel_velocities"):
        body_from_wheels([0.1, 0.2, 0.3], 0.5)
