"""The batch fast path gives the trajectories of the general loop."""

import numpy as np
import pytest

from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.scenario import GaussianNoise, Scenario, steps
from constrained_control.sim.simulator import simulate

A_TANK = [[-0.015, 0.0], [0.015, -0.015]]


def pid():
    K, Ti, Td, N, b = 5.0, 40.0, 15.0, 5.0, 0.3
    return TwoDofController(
        [[0, 0], [0, -N / Td]],
        [[1], [-K * N / Td]],
        [[1], [-K * N / Td]],
        [[K / Ti, N]],
        [[K * (b + N)]],
        [[K * (1 + N)]],
    )


@pytest.mark.parametrize("copies", [1, 4], ids=["block-diagonal path", "stacked path"])
def test_batch_equals_general_loop_to_1e9(copies):
    plant = LinearPlant(A_TANK, [[0.05], [0.0]], [[0.0, 1.0]])
    gains = [None, [[0.05161], [-0.05768]], [[0.34809], [-0.01301]]]
    controllers = [StateSpaceController(pid(), M, sample_time=0.05) for M in gains]
    actuators = [Actuator(0, 1), Actuator(0, 1, rate_upper=0.2), Actuator.unconstrained()]
    scenarios = [
        Scenario(200.0, reference=1.0, impulses=[(60.0, [0, 0.5])], loads=[(120.0, [-0.65])]),
        Scenario(
            150.0,
            reference=steps([(0, 0.5), (50, 2.0)]),
            noise=GaussianNoise(0.01, 4),
            initial_input=[0.3],
            initial_state=[0.1, 0.2],
        ),
        Scenario(100.0, reference=1.5),
    ]
    batch = simulate_batch(plant, controllers * copies, actuators * copies, scenarios * copies)
    assert len(batch) == 3 * copies
    for c, a, s, fast in zip(controllers * copies, actuators * copies, scenarios * copies, batch,
                             strict=True):
        slow = simulate(plant, c, a, s)
        assert fast.y.shape == slow.y.shape
        for name in ("y", "x", "u_cmd", "u_applied", "y_measured", "r"):
            np.testing.assert_allclose(
                getattr(fast, name), getattr(slow, name), atol=1e-9, rtol=0, err_msg=name
            )
    # and the saturation was really active in the first two runs
    assert np.max(np.abs(batch[0].u_cmd - batch[0].u_applied)) > 1.0
    assert np.max(np.abs(batch[1].u_cmd - batch[1].u_applied)) > 1.0


def test_batch_rejects_nonlinear_controllers_clearly():
    from constrained_control.core.controller import StaticGain

    plant = LinearPlant([[0.0]], [[1.0]], [[1.0]])
    with pytest.raises(TypeError, match="controllers\\[0\\]"):
        simulate_batch(plant, [StaticGain(1.0)], Actuator(-1, 1), Scenario(1.0))


def test_batch_equals_general_loop_with_feedthrough():
    # y = C x + D u(k-1): the fast path must handle the held-input term like the general loop
    plant = LinearPlant([[-0.5, 0.2], [0.0, -1.0]], [[1.0], [0.5]], [[1.0, 0.0]], [[0.3]])
    pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.8]], [[1.5]], [[1.5]])
    ctrl = StateSpaceController(pi, [[0.4]], sample_time=0.1)
    act = Actuator(-0.5, 0.5, rate_upper=2.0)
    scenario = Scenario(30.0, reference=steps([(0, 1.0), (10, -1.0)]), loads=[(5.0, [0.2])],
                        initial_input=[0.1], noise=GaussianNoise(0.02, 7))
    fast = simulate_batch(plant, [ctrl, ctrl], act, [scenario, scenario])[1]
    slow = simulate(plant, ctrl, act, scenario)
    for name in ("y", "x", "u_cmd", "u_applied", "y_measured"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), atol=1e-9, rtol=0)
    assert np.max(np.abs(fast.u_cmd - fast.u_applied)) > 0.1
