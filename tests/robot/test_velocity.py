"""Wheel-velocity polytope (4.29)-(4.32) and velocity scaling (4.42)-(4.45)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.robot.path_following import peak_distance_gains, straight_path_curvature
from constrained_control.robot.unicycle import wheels_from_body
from constrained_control.robot.velocity import (
    scaled_command,
    velocity_scaling,
    velocity_scalings,
    wheel_velocity_polytope,
)

B = 0.54
LIMITS = wheel_velocity_polytope(B, wheel_min=-0.25, wheel_max=0.25, angular_max=0.5,
                                 forward_min=0.0, forward_max=0.2)


def test_polytope_is_the_wheel_and_body_limits():
    # independent check of (4.31): membership equals the limits (4.29)-(4.30) checked directly
    rng = np.random.default_rng(1)
    for u in rng.uniform([-0.4, -1.5], [0.4, 1.5], size=(2000, 2)):
        wr, wl = wheels_from_body(u, B)
        direct = (abs(wr) <= 0.25 and abs(wl) <= 0.25 and abs(u[1]) <= 0.5
                  and 0.0 <= u[0] <= 0.2)
        assert LIMITS.contains(u, tol=0.0) == direct


@settings(max_examples=200, deadline=None)
@given(
    wheel_max=st.floats(0.01, 2.0), wheel_min=st.floats(-2.0, 0.0),
    angular=st.floats(0.01, 5.0), forward=st.floats(0.01, 2.0),
    base=st.floats(0.1, 1.5), v_des=st.floats(-3.0, 3.0), k=st.floats(-50.0, 50.0),
)
def test_scaled_command_is_always_inside_and_gamma_is_largest(
    wheel_max, wheel_min, angular, forward, base, v_des, k
):
    limits = wheel_velocity_polytope(base, wheel_min, wheel_max, angular_max=angular,
                                     forward_min=-forward, forward_max=forward)
    v, omega, gamma = scaled_command(limits, v_des, k)
    assert 0.0 <= gamma <= 1.0
    assert limits.contains([v, omega], tol=1e-12)
    assert omega == pytest.approx(v * k)  # the curvature, hence the path, is unchanged
    if gamma < 1.0:  # (4.45) picks the largest feasible gamma: a little more violates
        bigger = gamma + max(1e-9, 1e-6 * gamma)
        assert limits.violation([bigger * v_des, bigger * v_des * k]) > 0.0


def test_scaling_examples():
    # wheel limit: v_r = v + b omega / 2 = 0.2 (1 + 0.27 k); for k = 2 that is 0.308 > 0.25
    gamma = velocity_scaling(LIMITS, 0.2, 2.0)
    assert gamma == pytest.approx(0.25 / (0.2 * (1 + B / 2 * 2.0)))
    assert velocity_scaling(LIMITS, 0.1, 0.0) == 1.0
    assert velocity_scaling(LIMITS, -0.1, 0.0) == 0.0  # v_min = 0: no reversing


def test_zero_must_be_feasible():
    with pytest.raises(InvalidArgumentError, match="wheel_min"):
        wheel_velocity_polytope(B, 0.1, 0.3)
    with pytest.raises(InvalidArgumentError, match="forward_min"):
        wheel_velocity_polytope(B, -0.1, 0.3, forward_min=0.05)


def _follow(scaled, t_end):
    """Straight path y = 0 under (4.41) with or without velocity scaling; s = arc length."""
    l1, l2 = peak_distance_gains(1.0, 0.7)
    v_des = 0.2

    def rhs(t, z):
        k = straight_path_curvature(z[1], z[2], l1, l2, nonlinear=True)
        v = scaled_command(LIMITS, v_des, k)[0] if scaled else v_des
        return [v * math.cos(z[2]), v * math.sin(z[2]), v * k, abs(v)]

    sol = solve_ivp(rhs, (0, t_end), [0.0, 1.0, 0.0, 0.0], rtol=1e-10, atol=1e-12,
                    max_step=0.05)
    return sol


def test_scaled_path_equals_unconstrained_path_by_arc_length():
    free = _follow(False, 30.0)
    constrained = _follow(True, 60.0)
    s_free = free.y[3]
    s_con = constrained.y[3]
    s = np.linspace(0.0, min(s_free[-1], s_con[-1]), 400)
    xy_free = np.array([np.interp(s, s_free, free.y[i]) for i in (0, 1)])
    xy_con = np.array([np.interp(s, s_con, constrained.y[i]) for i in (0, 1)])
    assert np.max(np.hypot(*(xy_free - xy_con))) < 1e-4  # same path (interpolation error)
    # ... traversed more slowly: the constraints were active
    t_free = np.interp(4.0, s_free, free.t)
    t_con = np.interp(4.0, s_con, constrained.t)
    assert t_con > t_free + 1.0
    # and the scaled commands respect the polytope along the way
    l1, l2 = peak_distance_gains(1.0, 0.7)
    for z in constrained.y.T[::10]:
        k = straight_path_curvature(z[1], z[2], l1, l2, nonlinear=True)
        v, omega, _ = scaled_command(LIMITS, 0.2, k)
        assert LIMITS.contains([v, omega], tol=1e-12)


def test_vectorized_scalings_equal_the_scalar_rule():
    k = np.random.default_rng(3).uniform(-20, 20, 300)
    for v_des in (0.2, -0.15, 0.0):
        expected = [velocity_scaling(LIMITS, v_des, kk) for kk in k]
        np.testing.assert_allclose(velocity_scalings(LIMITS, v_des, k), expected, rtol=1e-15)
