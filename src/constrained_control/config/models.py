"""The schema of scenario files: pydantic models of a user's loop (plant, limits, controller).

A scenario file is TOML with the tables ``[plant]``, ``[actuator]``, ``[controller]``,
``[scenario]`` and, for the design assistant, ``[awbt]`` (see ``docs/scenarios.md``). These
models only check the *shape* of the file (keys, types, which options go together); every
number is then handed to the library objects themselves (:mod:`constrained_control.config.build`),
which check the rest (dimensions, stability, limits). Unknown keys are errors, so a typo such
as ``intergral_time`` is reported, never silently ignored.

Examples
--------
>>> from constrained_control.config.models import ScenarioFile
>>> doc = ScenarioFile.model_validate({
...     "plant": {"num": [1.0], "den": [1.0, 1.0]},
...     "actuator": {"lower": -1.0, "upper": 1.0},
...     "controller": {"type": "pid", "gain": 2.0, "integral_time": 1.0, "sample_time": 0.1},
...     "scenario": {"duration": 5.0, "reference": 1.0}})
>>> doc.controller.type, doc.scenario.reference[0].value
('pid', 1.0)
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "ActuatorModel",
    "AwbtModel",
    "ControllerModel",
    "GainSchedulingModel",
    "ImpulseModel",
    "MPCModel",
    "NoiseModel",
    "PIDModel",
    "PIDSettingsModel",
    "PlantModel",
    "ScenarioFile",
    "ScenarioModel",
    "StateSpaceModel",
    "StepModel",
    "TwoDofMatricesModel",
]

Matrix = list[list[float]]
Vector = list[float]
Number = float
NumberOrVector = float | list[float]
PositiveTime = Annotated[float, Field(gt=0)]


class _Strict(BaseModel):
    """Base of every table: unknown keys are errors; no coercion (``"1.0"`` is not a number,
    ``"true"`` not a boolean), except that integers serve as floats."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


# -- plant ---------------------------------------------------------------------------------------
class PlantModel(_Strict):
    """``[plant]``: state space ``A, B, C[, D]`` or transfer function ``num, den``.

    ``sample_time`` given: a discrete plant (``x+ = A x + B u``) with that sample time;
    omitted: continuous (integrated exactly between samples).
    """

    A: Matrix | None = None
    B: Matrix | None = None
    C: Matrix | None = None
    D: Matrix | None = None
    num: Vector | None = None
    den: Vector | None = None
    sample_time: PositiveTime | None = None
    state_names: list[str] | None = None
    input_names: list[str] | None = None
    output_names: list[str] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> PlantModel:
        space = [k for k in ("A", "B", "C") if getattr(self, k) is not None]
        transfer = [k for k in ("num", "den") if getattr(self, k) is not None]
        if space and transfer:
            raise ValueError("either A, B, C[, D] (state space) or num, den (transfer function), "
                             "not both")
        if transfer:
            if len(transfer) != 2:
                raise ValueError("both num and den for a transfer function")
            if self.D is not None:
                raise ValueError("D only with A, B, C (a transfer function has no D key)")
            return self
        if len(space) != 3:
            missing = [k for k in ("A", "B", "C") if k not in space]
            raise ValueError(f"A, B and C (missing: {', '.join(missing)}), or num and den")
        return self


# -- actuator ------------------------------------------------------------------------------------
class ActuatorModel(_Strict):
    """``[actuator]``: magnitude limits (1.2) and optional rate limits (1.3), units per second."""

    lower: NumberOrVector = -math.inf
    upper: NumberOrVector = math.inf
    rate_lower: NumberOrVector | None = None
    rate_upper: NumberOrVector | None = None


# -- controllers ---------------------------------------------------------------------------------
class PIDModel(_Strict):
    """``type = "pid"``: the discrete PID (2.14)-(2.18) with one anti-windup variant."""

    type: Literal["pid"]
    variant: Literal[
        "none", "back_calculation", "stop_integration", "conditional_integration", "incremental"
    ] = "back_calculation"
    gain: float
    integral_time: float = math.inf
    derivative_time: float = 0.0
    derivative_filter: float = 10.0
    setpoint_weight: float = 1.0
    derivative_weight: float = 0.0
    sample_time: PositiveTime
    tracking_time: float | None = None
    sign_logic: bool = True
    hysteresis: float = 0.0

    @model_validator(mode="after")
    def _variant_options(self) -> PIDModel:
        if self.tracking_time is not None and self.variant != "back_calculation":
            raise ValueError('tracking_time only with variant = "back_calculation"')
        if self.hysteresis != 0.0 and self.variant != "conditional_integration":
            raise ValueError('hysteresis only with variant = "conditional_integration"')
        if not self.sign_logic and self.variant != "stop_integration":
            raise ValueError('sign_logic only with variant = "stop_integration"')
        return self


class PIDSettingsModel(_Strict):
    """``[controller.pid]``: the continuous 2-DoF PID of ``awbt.statespace.pid_controller``."""

    gain: float
    integral_time: PositiveTime
    derivative_time: PositiveTime
    filter_ratio: PositiveTime
    setpoint_weight: float = 1.0
    derivative_weight: float = 1.0


class TwoDofMatricesModel(_Strict):
    """``[controller.matrices]``: ``F, Gr, Gy, H, Jr, Jy`` of (2.20)-(2.21)."""

    F: Matrix
    Gr: Matrix
    Gy: Matrix
    H: Matrix
    Jr: Matrix
    Jy: Matrix
    sample_time: PositiveTime | None = None  # given: a discrete design at that sample time


def _complex_list(value: Any) -> Any:
    """Poles as numbers or ``[re, im]`` pairs (TOML has no complex numbers)."""
    if not isinstance(value, list):
        return value
    out: list[Any] = []
    for item in value:
        if isinstance(item, list) and len(item) == 2 and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in item
        ):
            out.append(complex(item[0], item[1]))
        elif isinstance(item, int | float) and not isinstance(item, bool):
            out.append(complex(item))
        else:
            out.append(item)
    return out


AntiWindup = Literal["astrom", "kapoor", "hanus", "cautious", "slowest", "none"]


class StateSpaceModel(_Strict):
    """``type = "statespace"``: a 2-DoF controller with observer-based AWBT (2.22)-(2.25).

    The design is ``[controller.pid]`` (a continuous PID), ``[controller.matrices]``, or
    ``observer = {feedback_gain, observer_gain, reference_gain}`` (2.19). The gain ``M`` is
    chosen by ``anti_windup`` through :mod:`constrained_control.awbt.design`.
    """

    type: Literal["statespace"]
    sample_time: PositiveTime
    pid: PIDSettingsModel | None = None
    matrices: TwoDofMatricesModel | None = None
    observer: ObserverModel | None = None
    anti_windup: AntiWindup = "slowest"
    poles: list[complex] | None = None
    gamma: float | None = None
    method: Literal["zoh", "tustin"] = "zoh"
    hold: Literal["mismatch", "applied"] = "mismatch"

    @field_validator("poles", mode="before")
    @classmethod
    def _complex_poles(cls, value: Any) -> Any:
        return _complex_list(value)

    @model_validator(mode="after")
    def _one_design(self) -> StateSpaceModel:
        given = [k for k in ("pid", "matrices", "observer") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("exactly one of the tables pid, matrices or observer "
                             f"(given: {', '.join(given) or 'none'})")
        if self.anti_windup == "astrom" and self.poles is None:
            raise ValueError('poles (the eigenvalues of F - M H) for anti_windup = "astrom"')
        if self.anti_windup == "cautious" and self.gamma is None:
            raise ValueError('gamma (the cautiousness, >= 0) for anti_windup = "cautious"')
        if self.poles is not None and self.anti_windup not in ("astrom", "kapoor"):
            raise ValueError('poles only with anti_windup = "astrom" or "kapoor"')
        if self.gamma is not None and self.anti_windup != "cautious":
            raise ValueError('gamma only with anti_windup = "cautious"')
        return self


class ObserverModel(_Strict):
    """``[controller.observer]``: observer plus state feedback (2.19) on the plant."""

    feedback_gain: Matrix
    observer_gain: Matrix
    reference_gain: Matrix | None = None


class OutputLimitsModel(_Strict):
    """``[controller.output_limits]``: output constraints (2.128) of the MPC."""

    lower: NumberOrVector | None = None
    upper: NumberOrVector | None = None
    soft: bool = False


class MPCModel(_Strict):
    """``type = "mpc"``: ``MPCProblem`` on the plant + ``PredictiveController`` (Section 2.3)."""

    type: Literal["mpc"]
    sample_time: PositiveTime
    horizon: Annotated[int, Field(ge=1)]
    control_horizon: Annotated[int, Field(ge=1)] | None = None
    first: Annotated[int, Field(ge=1)] = 1
    output_weight: NumberOrVector = 1.0
    move_weight: NumberOrVector = 0.0
    input_weight: NumberOrVector = 0.0
    integral_weight: NumberOrVector = 0.0
    integral: bool = False
    delta_input: bool = True
    solver: Literal["daqp", "osqp"] = "daqp"
    observer_poles: Vector | None = None
    output_limits: OutputLimitsModel | None = None


class GainSchedulingModel(_Strict):
    """``type = "gain_scheduling"``: state feedback with scheduled lambda (2.157)-(2.169)."""

    type: Literal["gain_scheduling"]
    sample_time: PositiveTime
    gain: Vector
    coefficients: Vector | None = None
    scaling: Literal["nonlinear", "linear"] = "nonlinear"
    scheduling_gain: float = 1.0
    recovery_time: PositiveTime = 10.0
    deadband: float = 0.1


ControllerModel = Annotated[
    PIDModel | StateSpaceModel | MPCModel | GainSchedulingModel, Field(discriminator="type")
]
CONTROLLER_TYPES = ("pid", "statespace", "mpc", "gain_scheduling")


# -- scenario ------------------------------------------------------------------------------------
class StepModel(_Strict):
    """One step: from ``time`` on the signal is ``value`` (reference) or adds ``value`` (load)."""

    time: Annotated[float, Field(ge=0)]
    value: NumberOrVector


class ImpulseModel(_Strict):
    """A state jump ``x += delta`` at ``time``."""

    time: Annotated[float, Field(ge=0)]
    delta: Vector


class NoiseModel(_Strict):
    """Measurement noise: ``kind = "gaussian"`` (``std``) or ``"uniform"`` (``bound``), seeded."""

    kind: Literal["gaussian", "uniform"] = "gaussian"
    std: NumberOrVector | None = None
    bound: NumberOrVector | None = None
    seed: Annotated[int, Field(ge=0)] = 0

    @model_validator(mode="after")
    def _size(self) -> NoiseModel:
        if self.kind == "gaussian" and (self.std is None or self.bound is not None):
            raise ValueError('std (and no bound) for kind = "gaussian"')
        if self.kind == "uniform" and (self.bound is None or self.std is not None):
            raise ValueError('bound (and no std) for kind = "uniform"')
        return self


def _as_steps(value: Any) -> Any:
    """A number or a list of numbers is a constant: one step at t = 0."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return [{"time": 0.0, "value": value}]
    if isinstance(value, list) and value and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        return [{"time": 0.0, "value": value}]
    return value


class ScenarioModel(_Strict):
    """``[scenario]``: duration, reference steps, load steps, impulses, noise, initial state."""

    duration: PositiveTime
    reference: list[StepModel] = Field(default_factory=lambda: [StepModel(time=0.0, value=0.0)])
    loads: list[StepModel] = Field(default_factory=list)
    impulses: list[ImpulseModel] = Field(default_factory=list)
    noise: NoiseModel | None = None
    initial_state: Vector | None = None
    initial_input: Vector | None = None
    sample_time: PositiveTime | None = None  # must equal the controller's when given
    name: str = ""

    @field_validator("reference", mode="before")
    @classmethod
    def _constant(cls, value: Any) -> Any:
        return _as_steps(value)

    @field_validator("reference")
    @classmethod
    def _increasing(cls, value: list[StepModel]) -> list[StepModel]:
        if not value:
            raise ValueError("at least one reference step")
        times = [step.time for step in value]
        if times != sorted(times):
            raise ValueError("reference steps in increasing order of time")
        return value


class AwbtModel(_Strict):
    """``[awbt]``: options of the design assistant ``constrained-control awbt``.

    ``windows``: named index windows ``[t0, t1)`` (Tables 2.6-2.9); ``astrom_poles``: poles of
    the Astrom design ``Ma`` (default: the controller's ``poles`` when it uses Astrom);
    ``max_evaluations``: budget of ``--search``.
    """

    windows: dict[str, tuple[float, float]] | None = None
    astrom_poles: list[complex] | None = None
    max_evaluations: Annotated[int, Field(ge=1)] = 60
    sample_time: PositiveTime | None = None

    @field_validator("windows", mode="before")
    @classmethod
    def _pairs(cls, value: Any) -> Any:
        """TOML arrays as tuples (strict mode takes no list for a tuple)."""
        if isinstance(value, dict):
            return {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
        return value

    @field_validator("astrom_poles", mode="before")
    @classmethod
    def _complex_poles(cls, value: Any) -> Any:
        return _complex_list(value)


class ScenarioFile(_Strict):
    """A whole scenario file."""

    plant: PlantModel
    actuator: ActuatorModel = Field(default_factory=ActuatorModel)
    controller: ControllerModel
    scenario: ScenarioModel
    awbt: AwbtModel = Field(default_factory=AwbtModel)
    title: str = ""


StateSpaceModel.model_rebuild()
