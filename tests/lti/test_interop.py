"""python-control interop: exported controllers close the loop in python-control exactly as
our simulator does; python-control systems run as our plants and controllers.

References are python-control's own simulations (``input_output_response`` of an
``interconnect`` with a saturation ``nlsys``, like benchmarks/bench_simulator.py, and
``forced_response`` of a ``feedback`` loop).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from constrained_control.awbt import design
from constrained_control.awbt.pid import PID, BackCalculationPID
from constrained_control.awbt.statespace import StateSpaceController
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.plant import LinearPlant
from constrained_control.lti.interop import from_control_system, to_control_system
from constrained_control.sim.scenario import Scenario, steps
from constrained_control.sim.simulator import simulate
from constrained_control.studies import double_tank as tank

DT = 0.1


def _closed_loop_python_control(plant, exported, lower, upper, r, load):
    """Loop of plant (exact ZOH), exported controller and saturation, in python-control."""
    Ad, Bd = plant.discrete_matrices(DT)
    plant_sys = control.ss(Ad, Bd, plant.C, 0, DT, inputs=["v"], outputs=["y"], name="plant")
    saturation = control.nlsys(
        None, lambda t, x, u, params: np.clip(u, lower, upper), inputs=["u"],
        outputs=["u_hat"], dt=DT, name="saturation")
    adder = control.summing_junction(["u_hat", "load"], "v", dt=DT, name="adder")
    loop = control.interconnect([plant_sys, exported, saturation, adder], inputs=["r", "load"],
                                outputs=["y", "u_hat", "u"], name="loop")
    times = np.arange(len(r)) * DT
    response = control.input_output_response(loop, times, [r, load], np.zeros(loop.nstates))
    return response.outputs


def test_exported_awbt_controller_reproduces_simulate_to_1e9():
    plant, pid, pump = tank.plant(), tank.pid(), tank.pump()
    gain = design.slowest_poles_gain(pid, plant).M  # Ms (DETAILS.md 1.4)
    ctrl = StateSpaceController(pid, anti_windup=gain, sample_time=DT)
    scenario = Scenario(400.0, reference=steps([(0.0, 1.0), (250.0, 0.6)]),
                        loads=[(150.0, [-0.3])])
    ours = simulate(plant, ctrl, pump, scenario)
    exported = to_control_system(ctrl)
    assert exported.input_labels == ["r", "y", "u_hat"] and exported.output_labels == ["u"]
    assert exported.dt == DT and exported.nstates == 2
    times = ours.t
    y, u_hat, u = _closed_loop_python_control(
        plant, exported, 0.0, 1.0, scenario.reference_array(times)[:, 0],
        scenario.load_array(times, 1)[:, 0])
    # the loop saturates (the kick Jr = 26.5 and the load) so the AWBT path is exercised
    assert np.mean(ours.u_cmd[:, 0] > 1.0 + 1e-9) > 0.05
    np.testing.assert_allclose(y, ours.y[:, 0], atol=1e-9, rtol=0)
    np.testing.assert_allclose(u_hat, ours.u_applied[:, 0], atol=1e-9, rtol=0)
    np.testing.assert_allclose(u, ours.u_cmd[:, 0], atol=1e-9, rtol=0)


def test_exported_back_calculation_pid_matches_too():
    plant = LinearPlant.from_system(control.tf([2.0], [5.0, 1.0]))
    ctrl = BackCalculationPID(PID(gain=3.0, integral_time=2.0, sample_time=DT))
    scenario = Scenario(20.0, reference=1.5)
    ours = simulate(plant, ctrl, Actuator(-1.0, 1.0), scenario)
    times = ours.t
    y, u_hat, _ = _closed_loop_python_control(
        plant, to_control_system(ctrl), -1.0, 1.0, np.full(len(times), 1.5),
        np.zeros(len(times)))
    np.testing.assert_allclose(y, ours.y[:, 0], atol=1e-9, rtol=0)
    np.testing.assert_allclose(u_hat, ours.u_applied[:, 0], atol=1e-9, rtol=0)


def test_round_trip_gives_the_same_law():
    ctrl = StateSpaceController(tank.pid(), design.hanus_gain(tank.pid()).M, sample_time=DT)
    back = from_control_system(to_control_system(ctrl))
    for name in ("Phi", "Gamma_r", "Gamma_y", "Gamma_u", "H", "Dr", "Dy"):
        np.testing.assert_array_equal(getattr(back.linear_law(), name),
                                      getattr(ctrl.linear_law(), name))
    assert back.sample_time == DT


def test_python_control_controller_and_plant_match_python_control_feedback():
    """An error-feedback PI C(z) and a transfer-function plant, both python-control objects,
    run in our simulator (no limits) and in python-control's own feedback loop."""
    plant_tf = control.tf([2.0], [5.0, 1.0])
    ki = 0.5
    pi_z = control.tf([1.0 + ki * DT, -1.0], [1.0, -1.0], DT)  # K + Ki T z/(z - 1)
    ctrl = from_control_system(pi_z, error_feedback=True)
    scenario = Scenario(15.0, reference=1.0)
    ours = simulate(plant_tf, ctrl, Actuator.unconstrained(1), scenario)
    plant_z = control.sample_system(plant_tf, DT, method="zoh")
    loop = control.feedback(pi_z * plant_z, 1)
    reference = control.forced_response(loop, ours.t, np.ones(len(ours.t)))
    np.testing.assert_allclose(ours.y[:, 0], reference.outputs, atol=1e-9, rtol=0)


def test_continuous_controller_is_discretized_at_the_sample_time():
    continuous = control.ss([[0.0]], [[1.0, -1.0]], [[0.5]], [[2.0, -2.0]],
                            inputs=["r", "y"], outputs=["u"])
    ctrl = from_control_system(continuous, sample_time=0.2)
    law = ctrl.linear_law()
    # exact ZOH of an integrator: Phi = 1, Gamma = 0.2 * [1, -1]
    np.testing.assert_allclose(law.Phi, [[1.0]])
    np.testing.assert_allclose(np.hstack([law.Gamma_r, law.Gamma_y]), [[0.2, -0.2]])
    np.testing.assert_array_equal(law.Gamma_u, [[0.0]])


def test_unlabelled_inputs_need_sizes_and_no_u_hat_feedthrough():
    system = control.ss([[0.5]], [[1.0, -1.0, 0.2]], [[1.0]], [[1.0, -1.0, 0.0]], DT)
    with pytest.raises(InvalidArgumentError, match="reference_size"):
        from_control_system(system)
    ctrl = from_control_system(system, reference_size=1, measurement_size=1)
    np.testing.assert_allclose(ctrl.linear_law().Gamma_u, [[0.2]])
    feedthrough = control.ss([[0.5]], [[1.0, -1.0, 0.2]], [[1.0]], [[1.0, -1.0, 0.3]], DT)
    with pytest.raises(InvalidArgumentError, match="feedthrough"):
        from_control_system(feedthrough, reference_size=1, measurement_size=1)
    with pytest.raises(InvalidArgumentError, match="sample_time"):
        from_control_system(system, 1, 1, sample_time=0.5)
