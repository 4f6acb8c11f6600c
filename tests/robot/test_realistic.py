"""The realistic robot plant: encoders, motor loops, friction, camera."""

import math

import numpy as np
import pytest

from constrained_control.core.errors import DimensionError, InvalidArgumentError, NonFiniteError
from constrained_control.robot.odometry import OdometryParameters, integrate_odometry
from constrained_control.robot.realistic import RealisticRobot, RobotParameters, RobotState

ROBOT = RealisticRobot()
P = ROBOT.parameters
PULSES_PER_RAD = P.pulses_per_turn * P.gear_ratio / (2 * math.pi)


def _drive(robot, commands, nominal=None):
    return robot.drive([0.0, 0.0, 0.0], commands, nominal or robot.true_odometry)


def test_encoder_counts_are_quantized_wheel_angles():
    state = ROBOT.initial_state([0, 0, 0])
    total = np.zeros(2)
    for _ in range(60):
        state, inc = ROBOT.step(state, ROBOT.pulse_rates([0.15, 0.3], ROBOT.true_odometry))
        assert np.all(inc == np.round(inc))
        total += inc
    np.testing.assert_array_equal(total, np.floor(state.wheel_angle * PULSES_PER_RAD))


def test_motor_loop_tracks_the_pulse_rate_and_balances_friction():
    commands = np.tile([0.2, 0.0], (150, 1))
    state = ROBOT.initial_state([0, 0, 0])
    rate = ROBOT.pulse_rates(commands[0], ROBOT.true_odometry)
    increments = []
    for _ in range(150):
        state, inc = ROBOT.step(state, rate)
        increments.append(inc)
    # integral action: the mean pulse rate over the last 2 s equals the reference (1 pulse)
    mean_rate = np.mean(increments[-50:], axis=0) / ROBOT.sample_time
    np.testing.assert_allclose(mean_rate, rate, atol=1.0 / (50 * ROBOT.sample_time))
    # steady state: the integrator voltage balances back-EMF, viscous and Coulomb torque
    a = P.gear_ratio * P.torque_constant / P.resistance
    c = P.gear_ratio**2 * P.torque_constant**2 / P.resistance + P.viscous_friction
    omega = 0.2 / P.right_radius
    np.testing.assert_allclose(state.integrator, (c * omega + P.coulomb_friction) / a, rtol=2e-3)


def test_stiction_holds_a_wheel_at_rest():
    state = ROBOT.initial_state([0, 0, 0])
    # a tiny reference: the first periods' drive torque stays below the breakaway torque
    state, inc = ROBOT.step(state, [5.0, 5.0])
    np.testing.assert_array_equal(state.wheel_speed, [0.0, 0.0])
    np.testing.assert_array_equal(inc, [0.0, 0.0])
    # without stiction and Coulomb friction the same command moves the wheel at once
    free = RealisticRobot(RobotParameters(coulomb_friction=0.0, stiction=0.0))
    moved, _ = free.step(free.initial_state([0, 0, 0]), [5.0, 5.0])
    assert np.all(moved.wheel_speed > 0)


def test_true_path_agrees_with_odometry_of_the_true_parameters():
    # the plant's kinematics and encoders are consistent with (4.3)-(4.5)
    commands = np.vstack([np.tile([0.2, 0.0], (50, 1)), np.tile([0.1, 0.8], (60, 1)),
                          np.tile([0.0, -1.0], (40, 1))])
    run = _drive(ROBOT, commands)
    odo = integrate_odometry([0, 0, 0], run.increments, ROBOT.true_odometry)
    # one pulse is 21.5 um of wheel travel; the heading error stays within 2 pulses / b
    assert np.max(np.abs(odo[:, 2] - run.posture[:, 2])) < 2 * 21.5e-6 / 0.54 * 1.01
    assert np.max(np.hypot(*(odo[:, :2] - run.posture[:, :2]).T)) < 2e-4


def test_wrong_nominal_parameters_distort_the_path():
    # both wheel radii 2 % larger than the robot believes: it drives 2 % too far
    true = OdometryParameters(ROBOT.true_odometry.right_gain * 1.02,
                              ROBOT.true_odometry.left_gain * 1.02, 0.54)
    robot = RealisticRobot(P.with_odometry(true))
    run = robot.drive([0, 0, 0], np.tile([0.2, 0.0], (250, 1)), ROBOT.true_odometry)
    reference = _drive(ROBOT, np.tile([0.2, 0.0], (250, 1)))
    assert run.posture[-1, 0] / reference.posture[-1, 0] == pytest.approx(1.02, abs=2e-4)


def test_camera_noise_quantization_and_seed():
    state = RobotState(np.array([0.12345, -0.6789, 0.3]))
    exact = ROBOT.measure_posture(state, None)
    np.testing.assert_allclose(exact, [0.123, -0.679, 0.3], atol=1e-12)  # 1 mm, 1 mrad grid
    a = ROBOT.measure_posture(state, np.random.default_rng(5))
    b = ROBOT.measure_posture(state, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a[:2] / P.camera_position_resolution,
                               np.round(a[:2] / P.camera_position_resolution), atol=1e-9)
    expected = P.camera_position_std**2 + P.camera_position_resolution**2 / 12
    assert ROBOT.measurement_variance()[0] == pytest.approx(expected)


def test_validation():
    with pytest.raises(InvalidArgumentError, match="sample_time"):
        RealisticRobot(sample_time=0.041)
    with pytest.raises(InvalidArgumentError, match="stiction"):
        RobotParameters(coulomb_friction=0.3, stiction=0.2)


def test_pulse_rates_of_many_commands_equal_one_at_a_time():
    nominal = OdometryParameters(21.3e-6, 21.7e-6, 0.535)
    commands = np.array([[0.2, 0.0], [0.0, 1.0], [0.15, -0.4]])
    rates = RealisticRobot.pulse_rates(commands, nominal)
    for k in range(3):  # (4.28) then division by the gains, row by row
        np.testing.assert_array_equal(rates[k], RealisticRobot.pulse_rates(commands[k], nominal))
    with pytest.raises(DimensionError):
        RealisticRobot.pulse_rates(np.zeros((3, 3)), nominal)


def test_step_rejects_non_finite_references_on_the_fast_path():
    # a float array of the right shape takes the fast path; NaN or inf must still be named
    state = ROBOT.initial_state([0.0, 0.0, 0.0])
    for bad in (np.array([np.nan, 100.0]), np.array([100.0, np.inf])):
        with pytest.raises(NonFiniteError, match="pulse_rate_reference"):
            ROBOT.step(state, bad)
    with pytest.raises(NonFiniteError, match="velocity"):
        RealisticRobot.pulse_rates(np.array([[0.2, 0.0], [np.nan, 0.0]]), ROBOT.true_odometry)
