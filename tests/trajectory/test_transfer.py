"""The bumpless hand-over adapter (trajectory/transfer.py) on awbt/bumpless.py.

Invariants asserted: the library contract (with the bumpless start ``output == u0``); while
latent the transfer state is ``d = u_A - u_MS`` (2.82, ``n_c = 1`` per wheel), so the output at
the role call equals the applied input; once active ``d`` decays by ``exp(-T / transfer_time)``
per sample and the Morin-Samson command (4.72)/(4.71) remains; without a transfer ``d = 0``.
"""

import math

import numpy as np
import pytest

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.robot.posture import MorinSamsonController, velocity_from_chained
from constrained_control.robot.unicycle import body_from_wheels, wheels_from_body
from constrained_control.trajectory.execution import TrajectoryExecutor
from constrained_control.trajectory.transfer import (
    GoalPostureController,
    GoalSwitcher,
    goal_error,
)
from tests.conformance.battery import check_controller

T = 0.04
B = 0.54
MS = MorinSamsonController(k2=0.1, a=0.25, period=4.0)
TARGET = [1.0, 0.5, 0.3]
POSTURE = np.array([0.9, 0.45, 0.2])


def morin_samson(posture, tau=0.0, held=None):
    error = goal_error(TARGET, posture)
    u = MS.inputs(error if held is None else held, tau)
    return wheels_from_body(velocity_from_chained(error, u), B)


def test_goal_posture_controller_conforms_to_the_contract():
    check_controller(lambda: GoalPostureController(MS, TARGET, T, B), [0.0], POSTURE,
                     [0.05, -0.05], bumpless=True)


def test_goal_switcher_conforms_to_the_contract():
    from constrained_control.trajectory.generation import TaskCriteria, TrajectoryGenerator
    from tests.trajectory.test_execution import LIMITS, WAYPOINTS

    plan = TrajectoryGenerator(TaskCriteria(0.2, 0.05, 0.3), LIMITS).plan(WAYPOINTS)
    check_controller(lambda: GoalSwitcher(TrajectoryExecutor(plan, sample_time=T),
                                          GoalPostureController(MS, plan.target, T, B)),
                     [0.0], [0.0, 0.0, 0.0], [0.05, 0.0], bumpless=False)


def test_goal_error_is_the_target_frame_chained_form():
    # the posture 0.1 m behind and 0.05 m right of the target, heading error -0.1 rad
    c, s = math.cos(0.3), math.sin(0.3)
    error = goal_error(TARGET, POSTURE)
    np.testing.assert_allclose(error, [c * -0.1 + s * -0.05, -s * -0.1 + c * -0.05,
                                       math.tan(-0.1)], atol=1e-15)


def test_latent_tracks_the_applied_input_and_the_difference_fades():
    ctrl = GoalPostureController(MS, TARGET, T, B, transfer_time=0.5)
    applied = np.array([0.03, 0.02])
    state = ctrl.update(ctrl.initial_state([0.0], POSTURE), [0.0], POSTURE, applied)
    np.testing.assert_allclose(state.transfer, applied - morin_samson(POSTURE), atol=1e-15)
    state = ctrl.set_active(state, True)
    np.testing.assert_allclose(ctrl.output(state, [0.0], POSTURE), applied, atol=1e-15)
    d0 = state.transfer
    held = goal_error(TARGET, POSTURE)
    for k in range(1, 4):
        state = ctrl.update(state, [0.0], POSTURE, ctrl.output(state, [0.0], POSTURE))
        np.testing.assert_allclose(state.transfer, d0 * math.exp(-k * T / 0.5), atol=1e-15)
    np.testing.assert_allclose(ctrl.output(state, [0.0], POSTURE),
                               morin_samson(POSTURE, 3 * T, held) + state.transfer, atol=1e-15)


def test_without_transfer_the_posture_command_is_applied_as_it_is():
    ctrl = GoalPostureController(MS, TARGET, T, B, transfer_time=None)
    state = ctrl.update(ctrl.initial_state([0.0], POSTURE), [0.0], POSTURE, [0.03, 0.02])
    state = ctrl.set_active(state, True)
    np.testing.assert_array_equal(state.transfer, [0.0, 0.0])
    np.testing.assert_allclose(ctrl.output(state, [0.0], POSTURE), morin_samson(POSTURE),
                               atol=1e-15)


def test_validation():
    with pytest.raises(InvalidArgumentError, match="controller"):
        GoalPostureController(MorinSamsonController(0.1, 0.25, 1.01), TARGET, T, B)
    with pytest.raises(InvalidArgumentError, match="transfer_time"):
        GoalPostureController(MS, TARGET, T, B, transfer_time=-1.0)


def test_the_executors_hand_over_is_the_switcher_scheme():
    """A GoalSwitcher of a goal-less executor and the posture controller gives the same wheel
    commands as the executor with a goal controller, up to its "accomplished" stop."""
    from tests.trajectory.test_execution import LIMITS, events, handover_run, run

    ex, plan, _, traj, k = handover_run(0.5)
    path = TrajectoryExecutor(plan, "path_velocity", sample_time=T)
    switcher = GoalSwitcher(path, ex.posture_controller(plan))
    composed = run(switcher, 30.0, start=(0.0, 0.05, 0.1))
    end = events(traj)["accomplished"]
    assert LIMITS.contains(body_from_wheels(traj.u_cmd[k], B))
    np.testing.assert_allclose(composed.u_cmd[:end], traj.u_cmd[:end], atol=1e-12)
    active = np.asarray(composed.info["active"])  # recorded after each update: for k + 1
    assert active[k - 2] == 0 and active[k - 1] == 1  # posture active from sample k on
