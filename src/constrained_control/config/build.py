"""Scenario files into library objects: plant, actuator, controller, scenario.

Nothing is re-implemented here: each table is handed to the library's own constructor
(``LinearPlant``, ``Actuator``, the PID variants of :mod:`constrained_control.awbt.pid`,
``StateSpaceController`` with ``M`` from :mod:`constrained_control.awbt.design`,
``MPCProblem`` + ``PredictiveController``, ``GainSchedulingController``, ``Scenario``), and
any error it raises comes back as a one-line
:class:`~constrained_control.config.errors.ConfigError` naming the key.

Examples
--------
>>> from constrained_control.config.build import build_loop
>>> from constrained_control.config.models import ScenarioFile
>>> doc = ScenarioFile.model_validate({
...     "plant": {"num": [1.0], "den": [1.0, 1.0]},
...     "actuator": {"lower": -1.0, "upper": 1.0},
...     "controller": {"type": "pid", "gain": 2.0, "integral_time": 1.0, "sample_time": 0.1},
...     "scenario": {"duration": 5.0, "reference": 1.0}})
>>> loop = build_loop(doc, "loop.toml")
>>> type(loop.controller).__name__, loop.scenario.samples(loop.sample_time)
('BackCalculationPID', 50)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from constrained_control.awbt import design as awbt_design
from constrained_control.awbt.pid import (
    PID,
    BackCalculationPID,
    ConditionalIntegrationPID,
    IncrementalPID,
    PIDController,
    StopIntegrationPID,
)
from constrained_control.awbt.statespace import (
    StateSpaceController,
    TwoDofController,
    observer_controller,
    pid_controller,
)
from constrained_control.config.errors import ConfigError, from_library_error
from constrained_control.config.models import (
    GainSchedulingModel,
    MPCModel,
    PIDModel,
    PlantModel,
    ScenarioFile,
    ScenarioModel,
    StateSpaceModel,
)
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ConstrainedControlError
from constrained_control.core.plant import LinearPlant
from constrained_control.core.timebase import Continuous, Discrete
from constrained_control.sim.scenario import GaussianNoise, Scenario, UniformNoise, steps
from constrained_control.sim.simulator import check_loop

__all__ = ["Loop", "build_loop"]

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class Loop:
    """A user's loop as library objects.

    Parameters
    ----------
    plant : LinearPlant
    actuator : Actuator
    controller : Controller
    scenario : Scenario
    sample_time : float
        The controller's (the loop's) sample time.
    two_dof : TwoDofController or None
        The linear design of a ``statespace`` controller (what ``awbt`` compares on).
    anti_windup : AwbtDesign or None
        The chosen ``M`` of a ``statespace`` controller, with ``eig(F - M H)``.
    document : ScenarioFile
        The validated file.
    """

    plant: LinearPlant
    actuator: Actuator
    controller: Controller
    scenario: Scenario
    sample_time: float
    two_dof: TwoDofController | None
    anti_windup: awbt_design.AwbtDesign | None
    document: ScenarioFile


def _guard(file: str, section: str, keys: Any, make: Callable[[], T]) -> T:
    try:
        return make()
    except ConfigError:
        raise
    except (ConstrainedControlError, ValueError, TypeError, np.linalg.LinAlgError) as error:
        raise from_library_error(file, section, error, list(keys)) from None


def _plant(model: PlantModel, file: str) -> LinearPlant:
    names = {"state_names": model.state_names, "input_names": model.input_names,
             "output_names": model.output_names}
    timebase = Continuous() if model.sample_time is None else Discrete(model.sample_time)
    keys = PlantModel.model_fields
    if model.num is not None:
        import control

        num, den = model.num, model.den or []

        def make() -> LinearPlant:
            if not den or den[0] == 0:
                raise ConfigError(file, "plant.den", "a denominator with a non-zero first "
                                  "coefficient", den)
            if len(num) > len(den):
                raise ConfigError(file, "plant.num", f"a proper transfer function (at most "
                                  f"{len(den)} coefficients, like den)", num)
            system = control.tf(num, den, 0 if model.sample_time is None else model.sample_time)
            return LinearPlant.from_system(system, **names)

        return _guard(file, "plant", keys, make)
    return _guard(file, "plant", keys, lambda: LinearPlant(
        model.A, model.B, model.C, model.D, timebase, **names))


def _pid(model: PIDModel, actuator: Actuator) -> Controller:
    settings = PID(gain=model.gain, integral_time=model.integral_time,
                   derivative_time=model.derivative_time,
                   derivative_filter=model.derivative_filter,
                   setpoint_weight=model.setpoint_weight,
                   derivative_weight=model.derivative_weight, sample_time=model.sample_time)
    if model.variant == "none":
        return PIDController(settings)
    if model.variant == "back_calculation":
        return BackCalculationPID(settings, model.tracking_time)
    if model.variant == "stop_integration":
        return StopIntegrationPID(settings, actuator, model.sign_logic)
    if model.variant == "conditional_integration":
        return ConditionalIntegrationPID(settings, actuator, model.hysteresis)
    return IncrementalPID(settings)


def two_dof_design(model: StateSpaceModel, plant: LinearPlant, file: str) -> TwoDofController:
    """The linear 2-DoF design of a ``statespace`` controller table."""
    if model.pid is not None:
        pid = model.pid
        return _guard(file, "controller.pid", type(pid).model_fields,
                      lambda: pid_controller(**pid.model_dump()))
    if model.matrices is not None:
        m = model.matrices
        timebase = Continuous() if m.sample_time is None else Discrete(m.sample_time)
        return _guard(file, "controller.matrices", type(m).model_fields,
                      lambda: TwoDofController(m.F, m.Gr, m.Gy, m.H, m.Jr, m.Jy, timebase))
    observer = model.observer
    if observer is None:  # the schema requires one design; kept for type checkers
        raise ConfigError(file, "controller", "one of the tables pid, matrices or observer")
    return _guard(file, "controller.observer", type(observer).model_fields,
                  lambda: observer_controller(plant.system, observer.feedback_gain,
                                              observer.observer_gain, observer.reference_gain))


def anti_windup_design(model: StateSpaceModel, design: TwoDofController,
                       plant: LinearPlant) -> awbt_design.AwbtDesign:
    """``M`` by the method named in ``anti_windup`` (:mod:`constrained_control.awbt.design`)."""
    method = model.anti_windup
    if method == "astrom":
        return awbt_design.astrom_gain(design, model.poles)
    if method == "kapoor":
        return awbt_design.kapoor_gain(design, plant.system, model.poles)
    if method == "hanus":
        return awbt_design.hanus_gain(design)
    if method == "cautious":
        return awbt_design.cautious_gain(design, float(model.gamma or 0.0))
    if method == "slowest":
        return awbt_design.slowest_poles_gain(design, plant.system)
    return awbt_design.design_from_gain(design, None, "none")


def _mpc(model: MPCModel, plant: LinearPlant, actuator: Actuator) -> Controller:
    from constrained_control.mpc.constraints import OutputLimits
    from constrained_control.mpc.controller import PredictiveController
    from constrained_control.mpc.problem import MPCProblem

    constraints = []
    if model.output_limits is not None:
        limits = model.output_limits
        constraints.append(OutputLimits(lower=limits.lower, upper=limits.upper, soft=limits.soft))
    sample_time = None if isinstance(plant.timebase, Discrete) else model.sample_time
    if isinstance(plant.timebase, Discrete) and not np.isclose(
        plant.timebase.sample_time, model.sample_time
    ):
        raise ValueError(f"sample_time: expected the discrete plant's {plant.timebase.sample_time}")
    problem = MPCProblem(
        plant.system, model.horizon, model.control_horizon, model.first,
        sample_time=sample_time, output_weight=model.output_weight,
        move_weight=model.move_weight, input_weight=model.input_weight,
        integral_weight=model.integral_weight, integral=model.integral,
        delta_input=model.delta_input, actuator=actuator, constraints=constraints,
    )
    return PredictiveController(problem, model.solver, observer_poles=model.observer_poles)


def _gain_scheduling(model: GainSchedulingModel, actuator: Actuator) -> Controller:
    from constrained_control.nonlinear.gain_scheduling import GainSchedulingController

    return GainSchedulingController(
        model.gain, actuator, model.coefficients, model.scaling, model.scheduling_gain,
        model.recovery_time, model.deadband, model.sample_time,
    )


def _scenario(model: ScenarioModel, file: str, sample_time: float) -> Scenario:
    if model.sample_time is not None and not np.isclose(model.sample_time, sample_time):
        raise ConfigError(file, "scenario.sample_time",
                          f"the controller's sample time {sample_time} (or no key)",
                          model.sample_time)
    noise: GaussianNoise | UniformNoise | None = None
    if model.noise is not None:
        n = model.noise
        noise = (GaussianNoise(n.std, n.seed) if n.kind == "gaussian"
                 else UniformNoise(n.bound, n.seed))

    def make() -> Scenario:
        return Scenario(
            duration=model.duration,
            reference=steps([(s.time, s.value) for s in model.reference]),
            loads=[(s.time, s.value) for s in model.loads],
            impulses=[(i.time, i.delta) for i in model.impulses],
            noise=noise, initial_state=model.initial_state, initial_input=model.initial_input,
            name=model.name,
        )

    return _guard(file, "scenario", ScenarioModel.model_fields, make)


def _check_sizes(loop: Loop, file: str) -> None:
    """Dimensions of the scenario against the loop, reported with the scenario's keys."""
    plant, scenario = loop.plant, loop.scenario
    keys = ScenarioModel.model_fields
    times = np.zeros(1)
    reference = _guard(file, "scenario", keys, lambda: scenario.reference_array(times))
    size = loop.controller.reference_size
    if reference.shape[1] != size:
        raise ConfigError(file, "scenario.reference[0].value",
                          f"{size} component{'s' if size > 1 else ''} (the controller's "
                          f"references)", loop.document.scenario.reference[0].value)
    _guard(file, "scenario", keys, lambda: scenario.load_array(times, plant.n_inputs))
    dt = loop.sample_time
    _guard(file, "scenario", keys,
           lambda: scenario.impulse_array(scenario.samples(dt), dt, plant.n_states))
    _guard(file, "scenario", keys, lambda: scenario.initial_state_vector(plant.n_states))
    _guard(file, "scenario", keys, lambda: scenario.noise_array(1, plant.n_outputs))
    if scenario.initial_input is not None:
        initial = loop.document.scenario.initial_input
        if len(initial or []) != plant.n_inputs:
            raise ConfigError(file, "scenario.initial_input", f"{plant.n_inputs} values "
                              "(the plant's inputs)", initial)


def build_loop(document: ScenarioFile, file: str | Path = "<scenario>") -> Loop:
    """Turn a validated scenario file into library objects.

    Parameters
    ----------
    document : ScenarioFile
        The validated file.
    file : str or Path
        Its name, for error messages.

    Returns
    -------
    Loop

    Raises
    ------
    ConfigError
        A value the library refuses, with the key path.
    """
    file = str(file)
    plant = _plant(document.plant, file)
    a = document.actuator
    actuator = _guard(file, "actuator", type(a).model_fields, lambda: Actuator(
        a.lower, a.upper, a.rate_lower, a.rate_upper, size=plant.n_inputs))
    spec = document.controller
    keys = type(spec).model_fields
    two_dof: TwoDofController | None = None
    anti_windup: awbt_design.AwbtDesign | None = None
    controller: Controller
    if isinstance(spec, PIDModel):
        controller = _guard(file, "controller", keys, lambda: _pid(spec, actuator))
    elif isinstance(spec, StateSpaceModel):
        design = two_dof_design(spec, plant, file)
        chosen = _guard(file, "controller", keys, lambda: anti_windup_design(spec, design, plant))
        two_dof, anti_windup = design, chosen
        controller = _guard(file, "controller", keys, lambda: StateSpaceController(
            design, chosen.M, spec.sample_time, spec.method, spec.hold))
    elif isinstance(spec, MPCModel):
        controller = _guard(file, "controller", keys, lambda: _mpc(spec, plant, actuator))
    else:
        controller = _guard(file, "controller", keys,
                            lambda: _gain_scheduling(spec, actuator))
    sample_time = float(controller.sample_time)
    _guard(file, "controller", keys, lambda: plant.check_sample_time(sample_time))
    _guard(file, "controller", keys, lambda: check_loop(plant, controller, actuator))
    scenario = _scenario(document.scenario, file, sample_time)
    loop = Loop(plant, actuator, controller, scenario, sample_time, two_dof, anti_windup,
                document)
    _check_sizes(loop, file)
    return loop
