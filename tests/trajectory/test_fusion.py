"""Fused execution: the realistic robot as a library plant, odometry/camera fusion wrapper."""

import numpy as np

from constrained_control.robot.calibration import AugmentedCalibrationFilter
from constrained_control.robot.realistic import RealisticRobot
from constrained_control.trajectory.execution import TrajectoryExecutor
from constrained_control.trajectory.fusion import (
    FusedExecutor,
    flatten_state,
    realistic_plant,
    unflatten_state,
)
from constrained_control.trajectory.generation import TaskCriteria, TrajectoryGenerator
from tests.conformance.battery import check_controller

ROBOT = RealisticRobot()


def test_plant_steps_exactly_as_the_robot():
    plant = realistic_plant(ROBOT)
    state = ROBOT.initial_state([0.1, -0.2, 0.3])
    rates = ROBOT.pulse_rates([0.2, 0.3], ROBOT.true_odometry)
    x = flatten_state(state)
    for _ in range(10):
        state, _ = ROBOT.step(state, rates)
        x = plant.step(x, rates, ROBOT.sample_time)
    np.testing.assert_array_equal(x, flatten_state(state))
    back = unflatten_state(x)
    np.testing.assert_array_equal(back.posture, state.posture)
    y = plant.measure(0.0, x, rates)
    np.testing.assert_array_equal(y[:2], state.counts)
    np.testing.assert_allclose(y[2:], ROBOT.measure_posture(state), atol=0)


def make_fused():
    plan = TrajectoryGenerator(TaskCriteria(0.2, 0.1, 0.3)).plan([[0, 0], [1, 0], [1, 1]])
    ekf = AugmentedCalibrationFilter(ROBOT.true_odometry, 1.0, 0.0, ROBOT.measurement_variance())
    return FusedExecutor(TrajectoryExecutor(plan, sample_time=ROBOT.sample_time), ekf, 25)


def test_fused_executor_conforms_to_the_contract():
    check_controller(make_fused, [0.0], [0.0, 0.0, 0.0, 0.0, 0.0], [1000.0, 900.0],
                     bumpless=False)


def test_commands_are_pulse_rates_of_the_executor_wheels():
    """With factors at 1 the pulse rates are the executor's wheel velocities divided by the
    nominal encoder gains (4.5)."""
    fused = make_fused()
    y = np.array([0.0, 0.0, 0.05, -0.02, 0.1])
    state = fused.initial_state([0.0], y)
    state = fused.update(state, [0.0], y, fused.output(state, [0.0], y))
    y2 = y + np.array([20.0, 30.0, 0.0, 0.0, 0.0])
    rates = fused.output(state, [0.0], y2)
    estimate = fused.fusion.predict(state.estimate, [20.0, 30.0])
    wheels = fused.executor.output(state.executor, [0.0], estimate.mean[:3])
    gains = np.array([ROBOT.true_odometry.right_gain, ROBOT.true_odometry.left_gain])
    np.testing.assert_allclose(rates * gains, wheels, rtol=1e-9)
