"""Dynamic rescaling (2.136)-(2.153): rho(x), the bounds, the adaptive level, order n."""

import math

import numpy as np
import pytest
import scipy.linalg

from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import DesignError
from constrained_control.core.plant import LinearPlant
from constrained_control.nonlinear.gain_scheduling import lower_companion, scaled_gain
from constrained_control.nonlinear.rescaling import (
    RescalingController,
    RescalingState,
    double_integrator_rescaling,
    lyapunov_matrix,
    lyapunov_value,
    rescaling_factor,
)
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate, simulate_unconstrained
from tests.conformance.battery import check_controller

L1, L2 = 0.5, 1.0  # the thesis's gains (Fig 2.12)
UNIT = Actuator(-1.0, 1.0)
L4 = np.array([1.0, 3 / math.sqrt(2), 3.0, 3 / math.sqrt(2)])
# the guessed "nasty" disturbance of Fig 2.12 (DETAILS 2.1)
IMPULSES = [(0.0, [10, 0]), (10.0, [-10, 5]), (20.0, [20, -5]), (30.0, [-20, 0]), (40.0, [10, 10])]


def states(rng, count, size, scale=30.0):
    return rng.standard_normal((count, size)) * np.exp(rng.uniform(-3, np.log(scale), (count, 1)))


def test_closed_form_2148_equals_the_general_root_and_solves_v_equal_level():
    rng = np.random.default_rng(0)
    P = np.diag([L1, 1.0])  # (2.141)
    for x in states(rng, 300, 2):
        for level in (0.3, 1.0, 2.0):
            rho = double_integrator_rescaling(x, level, L1)
            assert rho >= 1.0
            assert rescaling_factor(x, level, P) == pytest.approx(rho, rel=1e-10)
            if rho > 1.0:  # (2.148): V(rho, x) = level
                assert lyapunov_value(rho, x, P) == pytest.approx(level, rel=1e-10)
            else:  # (2.149): V(1, x) <= level
                assert lyapunov_value(1.0, x, P) <= level


def test_thesis_lyapunov_function_solves_the_lyapunov_equation():
    # A_cl' diag(l1, 1) + diag(l1, 1) A_cl = -diag(0, 2 l2): V' = -2 l2 x2^2 / rho^3 (DETAILS 2.1)
    P = lyapunov_matrix([L1, L2], weight=np.diag([0.0, 2 * L2]))
    np.testing.assert_allclose(P, np.diag([L1, 1.0]), atol=1e-12)
    # general order: the library's P against an independent Kronecker solve of the equation
    A, B = lower_companion(np.zeros(4))
    Acl = A - B @ L4.reshape(1, -1)
    P4 = lyapunov_matrix(L4)
    vec = np.linalg.solve(np.kron(np.eye(4), Acl.T) + np.kron(Acl.T, np.eye(4)),
                          -np.eye(4).reshape(-1))
    np.testing.assert_allclose(P4, vec.reshape(4, 4), atol=1e-10)
    np.testing.assert_allclose(P4, scipy.linalg.solve_continuous_lyapunov(Acl.T, -np.eye(4)),
                               atol=1e-12)


def test_bound_2151_2152_and_lower_level_2153():
    ctrl = RescalingController.double_integrator(L1, L2, UNIT)
    rng = np.random.default_rng(1)
    for level in (0.3431, 0.77, 2.0):
        bound = math.sqrt(level) * (math.sqrt(L1) + L2)  # (2.152)
        assert ctrl.input_bound(level) == pytest.approx(bound)
        # the attained bound sqrt(level (l1 + l2^2)) <= (2.152)
        assert ctrl.exact_input_bound(level) == pytest.approx(math.sqrt(level * (L1 + L2**2)))
        state = RescalingState(level)
        u = np.array([ctrl.output(state, [0.0], x)[0] for x in states(rng, 2000, 2, 1e3)])
        assert np.max(np.abs(u)) <= ctrl.exact_input_bound(level) + 1e-12
        assert np.max(np.abs(u)) >= 0.97 * ctrl.exact_input_bound(level)  # attained
    # (2.153): (u_bar / (sqrt(l1) + l2))^2 = 0.3431 for |u| <= 1
    assert ctrl.level_lower_bound() == pytest.approx((1 / (math.sqrt(0.5) + 1)) ** 2)
    assert ctrl.level_lower_bound() == pytest.approx(0.3431, abs=1e-4)
    asymmetric = RescalingController.double_integrator(L1, L2, Actuator(-0.5, 2.0))
    assert asymmetric.level_lower_bound() == pytest.approx(0.25 * 0.3431, abs=1e-4)


def test_fixed_rho_divides_poles_and_the_law_is_the_scaled_gain():
    ctrl = RescalingController(L4, UNIT)
    x = np.array([30.0, -4.0, 2.0, 1.0])
    state = RescalingState(1.0)
    rho = ctrl.factor(state, [0.0], x)
    assert rho > 1.0
    assert lyapunov_value(rho, x, ctrl.lyapunov) == pytest.approx(1.0, rel=1e-10)
    np.testing.assert_allclose(ctrl.output(state, [0.0], x), [-scaled_gain(L4, rho) @ x])


def test_fig_2_12_adaptation_keeps_invariants():
    A, B = lower_companion([0.0, 0.0])
    plant = LinearPlant(A, B, np.eye(2))
    ctrl = RescalingController.double_integrator(L1, L2, UNIT, initial_level=2.0,
                                                 adaptation_rate=0.5, sample_time=0.01)
    traj = simulate(plant, ctrl, UNIT, Scenario(50.0, impulses=IMPULSES))
    level = np.concatenate(([2.0], traj.info["level"]))  # level used at sample k is level[k]
    rho = traj.info["rho"]
    u = traj.u_cmd[:, 0]
    assert np.all(rho >= 1.0)
    assert np.all(np.diff(level) <= 0.0) and np.all(level > 0.0)
    # (2.151)-(2.152) at every sample with the level in use
    assert np.all(np.abs(u) <= np.sqrt(level[:-1]) * (math.sqrt(L1) + L2) + 1e-12)
    # saturation only above the attained level 1/(l1 + l2^2), so the level never falls far below
    # it, and never below the conservative (2.153)
    assert level.min() >= (1 / (L1 + L2**2)) * 0.99
    assert level.min() > ctrl.level_lower_bound()
    # DETAILS 2.1 reconstruction: level 2 -> ~0.77 within 50 s
    assert level[-1] == pytest.approx(0.77, abs=0.01)
    # the excess over the limit shrinks from the first saturated impulse to the last
    excess = [np.max(np.abs(u[(traj.t >= t0) & (traj.t < t0 + 10)])) - 1 for t0 in (10, 40)]
    assert excess[1] < 0.5 * excess[0]


def test_fourth_order_chain_is_stabilized_from_far_away():
    A, B = lower_companion(np.zeros(4))
    plant = LinearPlant(A, B, np.eye(4))
    ctrl = RescalingController(L4, UNIT, initial_level=4.0, adaptation_rate=0.5)
    scenario = Scenario(60.0, initial_state=[10.0, 1.0, 0.0, 0.0])
    traj = simulate(plant, ctrl, UNIT, scenario)
    level = np.concatenate(([4.0], traj.info["level"]))
    assert np.all(np.abs(traj.u_cmd[:, 0]) <= [ctrl.input_bound(g) + 1e-12 for g in level[:-1]])
    assert np.linalg.norm(traj.x[-1]) < 1e-2
    # its unconstrained twin is the nominal linear loop -L x
    twin = simulate_unconstrained(plant, ctrl, Scenario(1.0, initial_state=[10.0, 1.0, 0, 0]))
    assert twin.u_cmd[0, 0] == pytest.approx(-(L4 @ [10.0, 1.0, 0.0, 0.0]))


def test_companion_system_with_reference():
    a = np.array([-0.5, 0.2])  # an unstable companion plant, s^2 + 0.2 s - 0.5
    L = np.array([2.5, 2.8])  # closed loop s^2 + 3 s + 2
    ctrl = RescalingController(L, Actuator(-50.0, 50.0), coefficients=a, adaptation_rate=0.0)
    A, B = lower_companion(a)
    plant = LinearPlant(A, B, np.eye(2))
    traj = simulate(plant, ctrl, Actuator(-50.0, 50.0), Scenario(40.0, reference=2.0))
    np.testing.assert_allclose(traj.x[-1], [2.0, 0.0], atol=1e-4)
    assert traj.info["rho"].max() > 1.0  # the step error of 2 is outside V <= 1


def test_conformance():
    check_controller(lambda: RescalingController.double_integrator(L1, L2, UNIT),
                     [0.0], [10.0, 1.0], [-1.0], bumpless=False)


def test_design_errors():
    with pytest.raises(DesignError, match="not stable"):
        RescalingController([-1.0, 1.0], UNIT)
    with pytest.raises(DesignError, match="positive definite"):
        RescalingController([L1, L2], UNIT, lyapunov=np.diag([1.0, -1.0]))
    with pytest.raises(DesignError, match="negative semidefinite"):
        RescalingController([L1, L2], UNIT, lyapunov=np.diag([5.0, 1.0]))


def test_feedback_scaling_keeps_the_plant_dynamics_and_bounds_the_feedback():
    a = np.array([1.0, 1.5])  # open-loop stable companion plant
    L = np.array([1.0, 1.5])  # closed loop s^2 + 3 s + 2
    ctrl = RescalingController(L, UNIT, coefficients=a, scaling="feedback", adaptation_rate=0.0,
                               initial_level=0.5)
    rng = np.random.default_rng(7)
    state = RescalingState(0.5)
    for x in states(rng, 500, 2, 1e3):
        rho = ctrl.factor(state, [0.0], x)
        u = ctrl.output(state, [0.0], x)[0]
        # u = -L K(rho)^-1 x and |u| <= sqrt(level) sum |l_i| sqrt((P^-1)_ii)
        assert u == pytest.approx(-(L / rho ** np.array([2.0, 1.0])) @ x)
        assert abs(u) <= ctrl.input_bound(0.5) + 1e-12
    with pytest.raises(ValueError, match="scaling"):
        RescalingController(L, UNIT, scaling="quadratic")
