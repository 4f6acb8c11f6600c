"""Table 2.4 models realized in state space, against the difference equation (scipy lfilter)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.plant import LinearPlant
from constrained_control.mpc import models
from constrained_control.mpc.controller import PredictiveController
from constrained_control.mpc.problem import MPCProblem
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate

A = [1.0, -1.5, 0.7]
B = [0.4, 0.2]
C = [1.0, 0.3]
D = [1.0, -0.5]
F = [1.0, -0.8]

CASES = {
    "FIR": models.fir(B, delay=2),
    "ARX": models.arx(A, B),
    "ARMAX": models.armax(A, B, C),
    "ARIMAX": models.arimax(A, B, C),
    "OE": models.output_error(B, F),
    "BJ": models.box_jenkins(B, F, C, D, delay=2),
}


def _difference_equation(m: models.InputOutputModel, u, e):
    # (2.93) directly: y = q^-d B/(A F) u + C/(A D) e
    num_u = np.concatenate([np.zeros(m.delay), m.B])
    y_u = lfilter(num_u, np.convolve(m.A, m.F), u)
    y_e = lfilter(m.C, np.convolve(m.A, m.D), e)
    return y_u + y_e


@pytest.mark.parametrize("name", list(CASES))
def test_realization_equals_the_difference_equation(name):
    rng = np.random.default_rng(7)
    u, e = rng.normal(size=200), rng.normal(size=200) * 0.1
    m = CASES[name]
    np.testing.assert_allclose(m.simulate(u, e), _difference_equation(m, u, e), atol=1e-9)
    sys = m.state_space()
    assert np.all(sys.D == 0)  # d >= 1: strictly proper, usable by the MPC


def test_arimax_gpc_rejects_a_constant_load_without_an_integral_state():
    # the integrated noise of ARIMAX gives GPC its integral action (Clarke et al. 1987a)
    m = models.arimax([1.0, -0.9], [0.1])
    plant = LinearPlant([[0.9]], [[0.1]], [[1.0]], timebase=m.state_space().timebase)
    problem = MPCProblem(m.state_space(), 15, 4, move_weight=0.5, actuator=Actuator(-5.0, 5.0))
    ctrl = PredictiveController(problem, observer_gain=m.observer_gain())
    traj = simulate(plant, ctrl, Actuator(-5.0, 5.0),
                    Scenario(120.0, reference=1.0, loads=[(40.0, [-0.5])]))
    assert abs(traj.y[-1, 0] - 1.0) < 1e-4


def test_validation():
    with pytest.raises(InvalidArgumentError, match="A"):
        models.arx([2.0, 1.0], [1.0])
    with pytest.raises(InvalidArgumentError, match="delay"):
        models.arx([1.0, -0.5], [1.0], delay=0)
