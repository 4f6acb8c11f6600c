"""The sampled-data simulation loop shared by every study.

Timing at each sample ``t_k = k dt`` (``dt`` is the controller's sample time; see
``docs/timing.md``, pinned by ``tests/sim/test_timing.py``):

1. measure ``y(k) = h(x(k))`` (``C x(k) + D u(k-1)`` for a linear plant) and add the noise;
2. ``u_cmd(k) = controller.output(state, r(k), y_meas(k))``;
3. ``u_applied(k) = actuator.apply(u_cmd(k), u_applied(k-1), dt)``;
4. ``state = controller.update(state, r(k), y_meas(k), u_applied(k))``;
5. integrate the plant over ``[t_k, t_k+1)`` with ``u_applied(k) + load(t_k)`` held;
6. add the state impulses scheduled at ``t_k+1``.

Examples
--------
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.core.controller import StaticGain
>>> from constrained_control.core.plant import LinearPlant
>>> from constrained_control.sim.scenario import Scenario
>>> plant = LinearPlant([[0.0]], [[1.0]], [[1.0]])
>>> traj = simulate(plant, StaticGain(2.0, sample_time=0.1), Actuator(-1, 1),
...                 Scenario(duration=1.0, reference=1.0))
>>> traj.u_applied[0, 0], traj.u_cmd[0, 0]
(np.float64(1.0), np.float64(2.0))
"""

from __future__ import annotations

from typing import Any

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, DimensionError
from constrained_control.core.plant import LinearPlant, Plant
from constrained_control.core.validation import FloatArray, as_vector
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.trajectory import Trajectory


def as_plant(plant: Any) -> Plant:
    """Accept a :class:`Plant`, a python-control system, a StateSpace or an ``(A, B, C, D)`` tuple.

    Examples
    --------
    >>> import control
    >>> as_plant(control.tf([1], [1, 1])).n_states
    1
    """
    if isinstance(plant, Plant):
        return plant
    try:
        return LinearPlant.from_system(plant)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(
            "plant", "a Plant, python-control system, StateSpace or (A, B, C, D)", plant
        ) from exc


def check_loop(plant: Plant, controller: Controller, actuator: Actuator) -> None:
    """Check that plant, controller and actuator dimensions agree (clear errors otherwise)."""
    if not isinstance(controller, Controller):
        raise ArgumentTypeError("controller", "a Controller", controller)
    if not isinstance(actuator, Actuator):
        raise ArgumentTypeError("actuator", "an Actuator", actuator)
    if controller.input_size != plant.n_inputs:
        raise DimensionError(
            "controller", f"{plant.n_inputs} inputs (the plant's)", controller.input_size
        )
    if actuator.size != plant.n_inputs:
        raise DimensionError("actuator", f"{plant.n_inputs} inputs (the plant's)", actuator.size)
    if controller.measurement_size != plant.n_outputs:
        raise DimensionError(
            "controller",
            f"{plant.n_outputs} measurements (the plant's outputs)",
            controller.measurement_size,
        )


def reference_window(scenario: Scenario, times: FloatArray, preview: int, dt: float) -> FloatArray:
    """Reference at ``times`` and ``preview`` samples beyond, shape ``(N + preview, n_r)``."""
    if preview:
        extra = times[-1] + dt * np.arange(1, preview + 1) if len(times) else np.zeros(0)
        return scenario.reference_array(np.concatenate([times, extra]))
    return scenario.reference_array(times)


def _collect_info(records: list[dict[str, Any]]) -> dict[str, Any]:
    if not records:
        return {}
    keys: list[str] = []
    for record in records:
        keys.extend(key for key in record if key not in keys)
    out: dict[str, Any] = {}
    for key in keys:
        values = [record.get(key) for record in records]
        try:
            array = np.asarray(values)
        except (ValueError, TypeError):
            array = np.empty(len(values), dtype=object)
            array[:] = values
        out[key] = array if array.dtype != object else list(values)
    return out


def simulate(
    plant: Any,
    controller: Controller,
    actuator: Actuator,
    scenario: Scenario,
    *,
    record_info: bool = True,
) -> Trajectory:
    """Run ``controller`` on ``plant`` through ``actuator`` for one ``scenario``.

    Parameters
    ----------
    plant : Plant or python-control system
        The plant (continuous plants are integrated between samples).
    controller : Controller
        Any controller of the library; its ``sample_time`` is the loop's.
    actuator : Actuator
        Magnitude and rate limits applied to the command.
    scenario : Scenario
        Reference, disturbances, noise and duration.
    record_info : bool
        Record ``controller.info(state)`` at every sample (after the update).

    Returns
    -------
    Trajectory
    """
    model = as_plant(plant)
    check_loop(model, controller, actuator)
    dt = model.check_sample_time(controller.sample_time)
    samples = scenario.samples(dt)
    times: FloatArray = np.arange(samples, dtype=float) * dt
    preview = int(getattr(controller, "preview", 0))
    reference = reference_window(scenario, times, preview, dt)
    if reference.shape[1] != controller.reference_size:
        raise DimensionError(
            "scenario.reference", f"{controller.reference_size} components", reference.shape[1]
        )
    loads = scenario.load_array(times, model.n_inputs)
    impulses = scenario.impulse_array(samples, dt, model.n_states)
    noise = scenario.noise_array(samples, model.n_outputs)

    nx, nu, ny = model.n_states, model.n_inputs, model.n_outputs
    X = np.zeros((samples, nx))
    Y = np.zeros((samples, ny))
    Ym = np.zeros((samples, ny))
    Uc = np.zeros((samples, nu))
    Ua = np.zeros((samples, nu))
    records: list[dict[str, Any]] = []

    x = scenario.initial_state_vector(nx) + impulses[0]
    u_prev = (
        None
        if scenario.initial_input is None
        else as_vector(scenario.initial_input, "scenario.initial_input", nu)
    )
    u_hold = np.zeros(nu) if u_prev is None else u_prev
    state: Any = None
    for k in range(samples):
        t = float(times[k])
        y = model.measure(t, x, u_hold)
        y_meas = y + noise[k]
        r_k = reference[k : k + preview + 1] if preview else reference[k]
        if k == 0:
            state = controller.initial_state(r_k, y_meas, u_prev)
        u_cmd = np.asarray(controller.output(state, r_k, y_meas), dtype=float)
        u_app = actuator.apply(u_cmd, u_prev, dt)
        state = controller.update(state, r_k, y_meas, u_app)
        if record_info:
            records.append(controller.info(state))
        X[k], Y[k], Ym[k], Uc[k], Ua[k] = x, y, y_meas, u_cmd, u_app
        u_hold = u_app + loads[k]
        x = model.step(x, u_hold, dt, t) + impulses[k + 1]
        u_prev = u_app

    return Trajectory(
        t=times,
        r=reference[:samples],
        y=Y,
        y_measured=Ym,
        x=X,
        u_cmd=Uc,
        u_applied=Ua,
        info=_collect_info(records),
        u_min=np.array(actuator.u_min),
        u_max=np.array(actuator.u_max),
        names={"x": model.state_names, "u": model.input_names, "y": model.output_names},
    )


def unconstrained_controller(controller: Controller) -> Controller:
    """The controller of the unconstrained twin.

    A controller that uses the limits itself (MPC, gain scheduling, conditional integration)
    provides ``unconstrained()`` returning its twin without limits; any other controller is
    its own twin.
    """
    twin = getattr(controller, "unconstrained", None)
    return twin() if callable(twin) else controller


def simulate_unconstrained(
    plant: Any, controller: Controller, scenario: Scenario, *, record_info: bool = True
) -> Trajectory:
    """The unconstrained twin: the same loop and scenario with the actuator removed.

    The thesis measures everything as the error between constrained and unconstrained
    responses (index (2.190)); this is the unconstrained one.

    Examples
    --------
    >>> from constrained_control.core.controller import StaticGain
    >>> from constrained_control.core.plant import LinearPlant
    >>> from constrained_control.sim.scenario import Scenario
    >>> twin = simulate_unconstrained(LinearPlant([[0.0]], [[1.0]], [[1.0]]),
    ...                               StaticGain(2.0, 0.1), Scenario(1.0, reference=1.0))
    >>> float(twin.u_applied[0, 0])
    2.0
    """
    model = as_plant(plant)
    return simulate(
        model,
        unconstrained_controller(controller),
        Actuator.unconstrained(model.n_inputs),
        scenario,
        record_info=record_info,
    )
