"""Pin the sample-and-hold timing of docs/timing.md with a loop whose every number is known."""

import numpy as np
import pytest

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.scenario import Scenario, steps
from constrained_control.sim.simulator import simulate


class Recorder(Controller):
    """u_cmd = 10 * r - y + state; records what it saw; state counts updates."""

    sample_time = 1.0

    def __init__(self):
        self.seen = []

    def initial_state(self, r0, y0, u0=None):
        return 0.0

    def output(self, state, r, y):
        return np.array([10.0 * r[0] - y[0]])

    def update(self, state, r, y, u_applied):
        self.seen.append((float(r[0]), float(y[0]), float(u_applied[0])))
        return state + 1

    def info(self, state):
        return {"updates": state}


def test_timing_of_one_sample_pinned():
    # An integrator sampled at 1 s: every value can be written by hand.
    plant = LinearPlant([[0.0]], [[1.0]], [[1.0]])  # continuous integrator: exact ZOH, x+ = x + u
    ctrl = Recorder()
    scenario = Scenario(
        duration=4.0,
        reference=steps([(0.0, 0.0), (2.0, 0.1)]),
        loads=[(1.0, [0.5])],
        impulses=[(3.0, [100.0])],
    )
    traj = simulate(plant, ctrl, Actuator(-0.25, 0.75), scenario)
    # k=0: y=0, r=0, u_cmd=0 -> x(1) = 0 + 0
    # k=1: y=0, r=0, u_cmd=0, load 0.5 from t=1 -> x(2) = 0.5
    # k=2: r=0.1 seen from t=2: u_cmd = 1 - 0.5 = 0.5 -> x(3) = 0.5 + 0.5 + 0.5 + impulse 100
    # k=3: y = 101.5 measured after the impulse; u_cmd = 1 - 101.5 -> saturated at -0.25
    np.testing.assert_allclose(traj.t, [0, 1, 2, 3])
    np.testing.assert_allclose(traj.y[:, 0], [0.0, 0.0, 0.5, 101.5])
    np.testing.assert_allclose(traj.u_cmd[:, 0], [0.0, 0.0, 0.5, -100.5])
    np.testing.assert_allclose(traj.u_applied[:, 0], [0.0, 0.0, 0.5, -0.25])
    # update always sees the applied input and the same r, y as output
    assert ctrl.seen == [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.1, 0.5, 0.5), (0.1, 101.5, -0.25)]
    np.testing.assert_array_equal(traj.info["updates"], [1, 2, 3, 4])


def test_rate_limit_applies_from_initial_input():
    plant = LinearPlant([[0.0]], [[1.0]], [[1.0]])
    ctrl = Recorder()
    act = Actuator(-10, 10, rate_upper=0.5)
    free = simulate(plant, ctrl, act, Scenario(2.0, reference=1.0))
    held = simulate(plant, Recorder(), act, Scenario(2.0, reference=1.0, initial_input=[0.0]))
    # without u(-1) the first sample is not rate limited; with it, it is
    assert free.u_applied[0, 0] == 10.0
    assert held.u_applied[0, 0] == 0.5
    assert held.u_applied[1, 0] == 1.0


def test_noise_reaches_controller_not_plant_output():
    from constrained_control.sim.scenario import GaussianNoise

    plant = LinearPlant([[-1.0]], [[1.0]], [[1.0]])
    traj = simulate(
        plant,
        Recorder(),
        Actuator.unconstrained(),
        Scenario(3.0, reference=0.0, noise=GaussianNoise(0.1, seed=3)),
    )
    expected = np.random.default_rng(3).standard_normal((3, 1)) * 0.1
    np.testing.assert_allclose(traj.y_measured - traj.y, expected)


@pytest.mark.parametrize("dt", [0.1, 0.25])
def test_exact_zoh_against_matrix_exponential(dt):
    import scipy.linalg

    A = np.array([[-0.015, 0.0], [0.015, -0.015]])
    B = np.array([[0.05], [0.0]])
    plant = LinearPlant(A, B, [[0.0, 1.0]])
    x = plant.step(np.zeros(2), np.ones(1), dt)
    # x(dt) = int_0^dt expm(A s) ds B, by quadrature of scipy's expm
    s = np.linspace(0.0, dt, 2001)
    vals = np.array([scipy.linalg.expm(A * si) @ B[:, 0] for si in s])
    np.testing.assert_allclose(x, np.trapezoid(vals, s, axis=0), rtol=1e-7, atol=1e-12)
