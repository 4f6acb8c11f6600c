"""Odometry (4.3)-(4.5) and systematic error model (4.6)-(4.10)."""

import numpy as np
import pytest

from constrained_control.core.errors import DimensionError, InvalidArgumentError
from constrained_control.robot.odometry import (
    OdometryParameters,
    SystematicErrors,
    integrate_odometry,
    odometry_inputs,
    odometry_step,
    relative_errors,
)
from constrained_control.robot.unicycle import half_angle_sinc, unicycle_step

NOMINAL = OdometryParameters(21.5e-6, 21.7e-6, 0.54)


def test_encoder_gain_from_physics():
    # (4.5) k = r / (h N): 800 pulses/turn on the motor, gear 20 -> 2 pi r / (800 * 20) m/pulse
    p = OdometryParameters.from_physical(0.05, 0.051, 0.54, pulses_per_turn=800, gear_ratio=20)
    assert p.right_gain == pytest.approx(2 * np.pi * 0.05 / 16000)
    assert p.left_gain == pytest.approx(2 * np.pi * 0.051 / 16000)


def test_odometry_is_the_arc_model_without_the_sinc_factor():
    # the wheels roll along an arc: (4.2) moves along the chord, (4.3) moves the arc length u1
    z0 = np.array([0.1, 0.2, -0.4])
    d = np.array([900.0, 300.0])
    u1, u2 = odometry_inputs(d, NOMINAL)
    T = 0.04
    exact = unicycle_step(z0, [u1 / T, 2 * u2 / T], T)
    odo = odometry_step(z0, d, NOMINAL)
    assert odo[2] == pytest.approx(exact[2], abs=1e-15)
    np.testing.assert_allclose(
        (exact[:2] - z0[:2]) / float(half_angle_sinc(2 * u2)), odo[:2] - z0[:2], rtol=1e-12
    )


def test_integrate_equals_repeated_steps():
    rng = np.random.default_rng(3)
    d = rng.integers(-50, 400, size=(40, 2)).astype(float)
    path = integrate_odometry([0.0, 1.0, 0.2], d, NOMINAL)
    z = np.array([0.0, 1.0, 0.2])
    for k in range(40):
        z = odometry_step(z, d[k], NOMINAL)
        np.testing.assert_allclose(path[k + 1], z, atol=1e-13)


def test_systematic_error_model_keeps_the_average():
    e = SystematicErrors(scaling=1.004, right=1.012, wheel_base=0.985)
    true = e.true_parameters(NOMINAL)
    assert true.average_gain == pytest.approx(1.004 * NOMINAL.average_gain)  # (4.10)
    assert true.right_gain == pytest.approx(1.012 * NOMINAL.right_gain)  # (4.7)
    assert true.wheel_base == pytest.approx(0.985 * 0.54)  # (4.6)
    # (4.9) gamma_l = (2 k_a,true - gamma_r k_r) / k_l
    assert e.left(NOMINAL) * NOMINAL.left_gain == pytest.approx(
        2 * 1.004 * NOMINAL.average_gain - 1.012 * NOMINAL.right_gain
    )
    back = SystematicErrors.between(NOMINAL, true)
    assert (back.scaling, back.right, back.wheel_base) == pytest.approx((1.004, 1.012, 0.985))
    errs = relative_errors(NOMINAL, true)  # (4.22) for the uncorrected nominal values
    assert errs["wheel_base"] == pytest.approx(1 / 0.985 - 1)


def test_validation():
    with pytest.raises(InvalidArgumentError, match="wheel_base"):
        OdometryParameters(1e-5, 1e-5, 0.0)
    with pytest.raises(DimensionError, match="increments"):
        odometry_inputs([1.0, 2.0, 3.0], NOMINAL)
    with pytest.raises(DimensionError, match="increments"):
        integrate_odometry([0, 0, 0], [1.0, 2.0], NOMINAL)
