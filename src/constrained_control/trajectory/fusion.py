"""Execution on fused measurements: odometry fused with camera fixes (thesis Fig 3.5, 4.2).

In the layout of Fig 3.5 the execution module gets the robot's posture from a sensor-fusion
and data-processing module: dead reckoning from the wheel encoders, corrected by absolute
fixes (camera, guide marks). The augmented calibration filter of Section 4.2.4
(:class:`~constrained_control.robot.calibration.AugmentedCalibrationFilter`, (4.15)-(4.21))
does both at once: it propagates the posture with the encoder increments (4.3) while it
estimates the correction factors ``gamma_r, gamma_b`` of the odometry, and it updates with a
camera fix whenever one arrives. :class:`FusedExecutor` wraps a
:class:`~constrained_control.trajectory.execution.TrajectoryExecutor` with that filter, and
converts the executor's wheel-velocity commands to encoder pulse rates with the *calibrated*
gains, which is what the motor controllers of a real robot take (Fig 3.5, "motor
controllers"). :func:`realistic_plant` makes the realistic robot of
:mod:`~constrained_control.robot.realistic` a library plant, so the whole mission runs in the
core simulator.

Measurements (the plant's outputs): the encoder counts ``(c_r, c_l)`` [pulses] and a camera
fix ``(x, y, theta)`` (quantized; the scenario adds the camera noise). The fix is used every
``camera_period`` samples (1 Hz at ``T = 0.04 s`` with 25).

Examples
--------
>>> import numpy as np
>>> from constrained_control.robot.realistic import RealisticRobot
>>> from constrained_control.trajectory.fusion import realistic_plant
>>> plant = realistic_plant(RealisticRobot())
>>> plant.n_states, plant.n_inputs, plant.n_outputs
(14, 2, 5)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, InvalidArgumentError
from constrained_control.core.plant import NonlinearPlant
from constrained_control.core.timebase import Discrete
from constrained_control.core.validation import FloatArray, as_vector
from constrained_control.robot.calibration import AugmentedCalibrationFilter, GaussianEstimate
from constrained_control.robot.realistic import RealisticRobot, RobotState
from constrained_control.trajectory.execution import ExecutorState, TrajectoryExecutor

STATE_NAMES = ["x", "y", "theta", "angle_r", "angle_l", "speed_r", "speed_l", "integrator_r",
               "integrator_l", "counts_r", "counts_l", "previous_r", "previous_l", "time"]
"""The flattened :class:`~constrained_control.robot.realistic.RobotState`."""


def flatten_state(state: RobotState) -> FloatArray:
    """The robot state as one vector in the order of :data:`STATE_NAMES`."""
    return np.concatenate([state.posture, state.wheel_angle, state.wheel_speed,
                           state.integrator, state.counts, state.previous_counts,
                           [state.time]])


def unflatten_state(vector: Any) -> RobotState:
    """The inverse of :func:`flatten_state`."""
    x = as_vector(vector, "vector", len(STATE_NAMES), finite=False)
    return RobotState(posture=x[0:3].copy(), wheel_angle=x[3:5].copy(),
                      wheel_speed=x[5:7].copy(), integrator=x[7:9].copy(),
                      counts=x[9:11].copy(), previous_counts=x[11:13].copy(), time=float(x[13]))


def realistic_plant(robot: RealisticRobot) -> NonlinearPlant:
    """The realistic robot as a discrete plant of the core simulator.

    Input: the motor-loop references, encoder pulse rates ``(right, left)`` [pulses/s]. State:
    :data:`STATE_NAMES`. Output: encoder counts and the noiseless (quantized) camera fix.
    """
    if not isinstance(robot, RealisticRobot):
        raise ArgumentTypeError("robot", "a RealisticRobot", robot)

    def step(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        new, _ = robot.step(unflatten_state(x), u)
        return flatten_state(new)

    def measure(t: float, x: FloatArray) -> FloatArray:
        state = unflatten_state(x)
        return np.concatenate([state.counts, robot.measure_posture(state, rng=None)])

    return NonlinearPlant(step, measure, len(STATE_NAMES), 2, 5, Discrete(robot.sample_time),
                          state_names=STATE_NAMES, input_names=["rate_r", "rate_l"],
                          output_names=["counts_r", "counts_l", "camera_x", "camera_y",
                                        "camera_theta"])


@dataclass(frozen=True)
class FusedState:
    """State of :class:`FusedExecutor`: the executor's, the filter's estimate, the counts."""

    executor: ExecutorState
    estimate: GaussianEstimate
    counts: FloatArray
    sample: int


class FusedExecutor(Controller):
    """A trajectory executor on the posture fused from odometry and camera fixes.

    Parameters
    ----------
    executor : TrajectoryExecutor
        Commands wheel velocities [m/s] from a posture.
    fusion : AugmentedCalibrationFilter
        The odometry/camera filter (4.15)-(4.21); its ``nominal`` parameters are the robot's
        belief before calibration.
    camera_period : int
        Use the camera fix every ``camera_period`` samples (and at the first sample).
    posture_std : float
        Standard deviation of the initial posture estimate (from the first fix).
    factor_std : float
        Standard deviation of the initial correction factors (0.02: 2 %).

    Examples
    --------
    >>> from constrained_control.robot.odometry import OdometryParameters
    >>> from constrained_control.trajectory.generation import TaskCriteria, TrajectoryGenerator
    >>> plan = TrajectoryGenerator(TaskCriteria(0.2, 0.1, 0.3)).plan([[0, 0], [1, 0]])
    >>> nominal = OdometryParameters(2.15e-5, 2.15e-5, 0.54)
    >>> ekf = AugmentedCalibrationFilter(nominal, 1.0, 0.0, [1e-6, 1e-6, 1e-5])
    >>> fused = FusedExecutor(TrajectoryExecutor(plan), ekf, camera_period=25)
    >>> state = fused.initial_state([0.0], [0, 0, 0.0, 0.0, 0.0])
    >>> fused.output(state, [0.0], [0, 0, 0.0, 0.0, 0.0])        # at rest: zero pulse rates
    array([0., 0.])
    """

    input_size = 2
    reference_size = 1
    measurement_size = 5

    def __init__(self, executor: TrajectoryExecutor, fusion: AugmentedCalibrationFilter,
                 camera_period: int = 25, posture_std: float = 0.005,
                 factor_std: float = 0.02) -> None:
        if not isinstance(executor, TrajectoryExecutor):
            raise ArgumentTypeError("executor", "a TrajectoryExecutor", executor)
        if not isinstance(fusion, AugmentedCalibrationFilter):
            raise ArgumentTypeError("fusion", "an AugmentedCalibrationFilter", fusion)
        if int(camera_period) != camera_period or camera_period < 1:
            raise InvalidArgumentError("camera_period", "an integer >= 1", camera_period)
        self.executor = executor
        self.fusion = fusion
        self.camera_period = int(camera_period)
        self.posture_std = float(posture_std)
        self.factor_std = float(factor_std)
        self.sample_time = executor.sample_time

    def _gains(self, estimate: GaussianEstimate) -> FloatArray:
        parameters = self.fusion.estimated_parameters(estimate)
        return np.array([parameters.right_gain, parameters.left_gain])

    def _estimate(self, state: FusedState, y: FloatArray) -> GaussianEstimate:
        """Predict with the increments since the last sample (4.16)-(4.19); update with the
        camera fix on camera samples (4.20)-(4.21)."""
        estimate = self.fusion.predict(state.estimate, y[:2] - state.counts)
        if (state.sample + 1) % self.camera_period == 0:
            estimate = self.fusion.update(estimate, y[2:5])
        return estimate

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FusedState:
        y = self._measurement(y0)
        estimate = self.fusion.initial_estimate(y[2:5], self.posture_std, self.factor_std)
        executor = self.executor.initial_state(r0, estimate.mean[:3])
        # sample -1: the first call of _estimate is the sample-0 fix (no increments yet)
        return FusedState(executor, estimate, y[:2].copy(), -1)

    def posture_estimate(self, state: FusedState) -> FloatArray:
        """The fused posture ``(x, y, theta)`` of the last sample."""
        return np.asarray(state.estimate.mean[:3])

    def output(self, state: FusedState, r: Any, y: Any) -> FloatArray:
        y = self._measurement(y)
        estimate = self._estimate(state, y)
        wheels = self.executor.output(state.executor, r, estimate.mean[:3])
        return np.asarray(wheels / self._gains(estimate))  # pulse rates with calibrated gains

    def update(self, state: FusedState, r: Any, y: Any, u_applied: Any) -> FusedState:
        y = self._measurement(y)
        estimate = self._estimate(state, y)
        wheels = self._input(u_applied) * self._gains(estimate)
        executor = self.executor.update(state.executor, r, estimate.mean[:3], wheels)
        return FusedState(executor, estimate, y[:2].copy(), state.sample + 1)

    def info(self, state: FusedState) -> dict[str, Any]:
        mean, std = state.estimate.mean, state.estimate.std
        return {**self.executor.info(state.executor),
                "estimate_x": float(mean[0]), "estimate_y": float(mean[1]),
                "estimate_theta": float(mean[2]), "gamma_r": float(mean[3]),
                "gamma_b": float(mean[4]), "gamma_b_std": float(std[4])}
