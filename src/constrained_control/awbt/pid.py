"""PID controllers with the classical anti-windup schemes of Section 2.2.1-2.2.2.

All variants share one discretization, the one of (2.14)-(2.18) with sample time ``T``::

    P(k)   = K (b r(k) - y(k))                                              (2.14)
    D(k)   = Td/(Td + N T) D(k-1) + K Td N/(Td + N T) (1 - q^-1)(c r(k) - y(k))   (2.15)
    I(k+1) = I(k) + K T/Ti e(k) [+ T/tau_t (u_hat(k) - u(k))],  e = r - y   (2.16)
    u(k)   = P(k) + I(k) + D(k)                                             (2.17)
    u_hat(k) = sat(u(k))                                                    (2.18)

Reading of the damaged text of (2.15)-(2.16) (the Greek letters and ``N`` were lost in the
extraction, leaving ``d/(d + T)`` and ``K d/(d + T)``): ``(2.15)`` is the backward-difference
discretization of the filtered derivative ``K Td s/(1 + s Td/N)`` of (2.11)-(2.13), whose
coefficients are ``Td/(Td + N T)`` and ``K Td N/(Td + N T)``; ``(2.16)`` is the forward-Euler
integral ``K T/Ti e(k)`` plus the tracking term ``T/tau_t (u_hat - u)`` of (2.8) (Åström and
Wittenmark's standard form). The thesis's derivative acts on ``-y`` only; the weight ``c`` on
the reference (``c = 0`` gives (2.15) literally) is the 2-DoF generalization that the double
tank study needs (DETAILS.md 1.2: ``c = 1``).

The variants differ only in how the integral is updated:

- :class:`PIDController`: no anti-windup (``I(k+1) = I(k) + K T/Ti e(k)``);
- :class:`BackCalculationPID`: tracking (2.8)-(2.10) with time constant ``tau_t`` (default
  ``tau_t = Ti``, which gives (2.10)); this is the 2-DoF PID (2.11)-(2.18);
- :class:`StopIntegrationPID`: stop integrating at saturation with the sign logic of Table 2.1;
- :class:`ConditionalIntegrationPID`: integrate only inside the proportional band, with
  hysteresis;
- :class:`IncrementalPID`: the velocity algorithm, ``u(k) = u_hat(k-1) + Delta u(k)``.

With limits that never bind, every variant gives the same input as :class:`PIDController`.
Without ``u0`` every variant starts from rest (all internal signals zero before the first
sample, as in the continuous loop: a reference step at ``t = 0`` gives the derivative kick
``K c N Td/(Td + N T)``); with ``u0`` it starts bumplessly with no derivative kick.

Examples
--------
>>> from constrained_control.awbt.pid import PID, BackCalculationPID
>>> settings = PID(gain=2.0, integral_time=1.0, sample_time=0.1)
>>> ctrl = BackCalculationPID(settings)
>>> s = ctrl.initial_state([1.0], [0.0])
>>> ctrl.output(s, [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_positive
from constrained_control.lti.linear_law import LinearLaw, LinearLawController


def _finite(value: Any, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, "a real number", value) from exc
    if not math.isfinite(number):
        raise InvalidArgumentError(name, "a finite number", value)
    return number


def _positive_or_inf(value: Any, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, "a real number", value) from exc
    if number == math.inf:
        return number
    return as_positive(number, name)


@dataclass(frozen=True)
class PID:
    """Settings of a 2-DoF PID with filtered derivative, (2.11)-(2.15).

    Parameters
    ----------
    gain : float
        Proportional gain ``K`` (non-zero; negative for a reverse-acting loop).
    integral_time : float
        Integral time ``Ti``, seconds; ``inf`` (default) means no integral action.
    derivative_time : float
        Derivative time ``Td``, seconds; 0 (default) means no derivative action.
    derivative_filter : float
        ``N``: the derivative is ``K Td s/(1 + s Td/N)``; ``inf`` means no filter.
    setpoint_weight : float
        ``b``, weight of the reference in the proportional term (2.14).
    derivative_weight : float
        ``c``, weight of the reference in the derivative term; 0 (default) differentiates
        ``-y`` only, as (2.13) and (2.15).
    sample_time : float
        Sample time ``T``, seconds (keyword only).

    Examples
    --------
    >>> p = PID(gain=5.0, integral_time=40.0, derivative_time=15.0, derivative_filter=5.0,
    ...         setpoint_weight=0.3, derivative_weight=1.0, sample_time=0.01)
    >>> round(p.derivative_pole, 6), round(p.derivative_gain, 4)
    (0.996678, 24.9169)
    """

    gain: float
    integral_time: float = math.inf
    derivative_time: float = 0.0
    derivative_filter: float = 10.0
    setpoint_weight: float = 1.0
    derivative_weight: float = 0.0
    sample_time: float = field(kw_only=True)

    def __post_init__(self) -> None:
        gain = _finite(self.gain, "gain")
        if gain == 0:
            raise InvalidArgumentError("gain", "a non-zero proportional gain", gain)
        object.__setattr__(self, "gain", gain)
        object.__setattr__(
            self, "integral_time", _positive_or_inf(self.integral_time, "integral_time")
        )
        object.__setattr__(
            self,
            "derivative_time",
            as_positive(_finite(self.derivative_time, "derivative_time"), "derivative_time",
                        allow_zero=True),
        )
        object.__setattr__(
            self, "derivative_filter", _positive_or_inf(self.derivative_filter, "derivative_filter")
        )
        object.__setattr__(
            self, "setpoint_weight", _finite(self.setpoint_weight, "setpoint_weight")
        )
        object.__setattr__(
            self, "derivative_weight", _finite(self.derivative_weight, "derivative_weight")
        )
        object.__setattr__(self, "sample_time", as_positive(self.sample_time, "sample_time"))

    # -- coefficients of (2.14)-(2.16) ------------------------------------------------------
    @property
    def integral_gain(self) -> float:
        """``K T/Ti``, the integral increment per unit error (2.16); 0 without integral action."""
        if self.integral_time == math.inf:
            return 0.0
        return self.gain * self.sample_time / self.integral_time

    @property
    def derivative_pole(self) -> float:
        """``Td/(Td + N T)``, the pole of the discrete derivative filter (2.15)."""
        Td, N, T = self.derivative_time, self.derivative_filter, self.sample_time
        if Td == 0 or N == math.inf:
            return 0.0
        return Td / (Td + N * T)

    @property
    def derivative_gain(self) -> float:
        """``K Td N/(Td + N T)``, the gain of the differenced input in (2.15)."""
        K, Td, N, T = self.gain, self.derivative_time, self.derivative_filter, self.sample_time
        if Td == 0:
            return 0.0
        if N == math.inf:
            return K * Td / T
        return K * Td * N / (Td + N * T)

    def proportional(self, r: float, y: float) -> float:
        """``P(k) = K (b r - y)`` (2.14)."""
        return self.gain * (self.setpoint_weight * r - y)

    def derivative_input(self, r: float, y: float) -> float:
        """``c r - y``, the signal the derivative term differentiates."""
        return self.derivative_weight * r - y

    def derivative(self, previous: float, previous_input: float, r: float, y: float) -> float:
        """``D(k)`` from ``D(k-1)`` and ``c r(k-1) - y(k-1)`` (2.15)."""
        return self.derivative_pole * previous + self.derivative_gain * (
            self.derivative_input(r, y) - previous_input
        )


@dataclass(frozen=True)
class PIDState:
    """State of the nonlinear PID variants.

    Parameters
    ----------
    integral : float
        ``I(k)``.
    derivative : float
        ``D(k-1)``.
    derivative_input : float
        ``c r(k-1) - y(k-1)``.
    integrating : bool
        Conditional integration only: whether the integrator runs (hysteresis memory).
    """

    integral: float = 0.0
    derivative: float = 0.0
    derivative_input: float = 0.0
    integrating: bool = True


def _check_settings(settings: Any) -> PID:
    if not isinstance(settings, PID):
        raise ArgumentTypeError("settings", "a PID settings object", settings)
    return settings


def _check_actuator(actuator: Any) -> Actuator:
    if not isinstance(actuator, Actuator):
        raise ArgumentTypeError("actuator", "an Actuator", actuator)
    if actuator.size != 1:
        raise InvalidArgumentError("actuator", "a single-input actuator (the PID is SISO)",
                                   actuator.size)
    return actuator


class _PIDBase(Controller):
    """Shared signal handling of the SISO PID variants."""

    def __init__(self, settings: PID) -> None:
        self.settings = _check_settings(settings)
        self.sample_time = self.settings.sample_time

    def _signals(self, r: Any, y: Any) -> tuple[float, float]:
        return float(self._reference(r)[0]), float(self._measurement(y)[0])

    def _start(self, r0: Any, y0: Any, u0: Any) -> tuple[float, float]:
        """``(I(0), c r0 - y0)`` of a bumpless start from ``u0`` (no derivative kick)."""
        r, y = self._signals(r0, y0)
        u = float(self._input(u0, "u0")[0])
        return u - self.settings.proportional(r, y), self.settings.derivative_input(r, y)


class PIDController(LinearLawController):
    """The discrete PID (2.14)-(2.17) without anti-windup, a linear law.

    The state is ``[I(k), D(k-1), c r(k-1) - y(k-1)]``.

    Parameters
    ----------
    settings : PID
        Gains and sample time.

    Examples
    --------
    >>> ctrl = PIDController(PID(gain=1.0, integral_time=2.0, sample_time=0.5))
    >>> s = ctrl.update(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0], [0.3])
    >>> ctrl.output(s, [1.0], [0.0])
    array([1.25])
    """

    tracking_time: float = math.inf

    def __init__(self, settings: PID) -> None:
        self.settings = _check_settings(settings)
        super().__init__(self._build_law(), self.settings.sample_time)

    def _build_law(self) -> LinearLaw:
        p = self.settings
        K, b, c = p.gain, p.setpoint_weight, p.derivative_weight
        Ki, ad, bd = p.integral_gain, p.derivative_pole, p.derivative_gain
        g = 0.0 if self.tracking_time == math.inf else p.sample_time / self.tracking_time
        # Output (2.14)-(2.17): u = I + ad D(k-1) - bd ed(k-1) + (K b + bd c) r - (K + bd) y.
        H = np.array([[1.0, ad, -bd]])
        Dr = np.array([[K * b + bd * c]])
        Dy = np.array([[-(K + bd)]])
        # Update (2.16): I+ = I + Ki (r - y) + g (u_hat - u), u = H x + Dr r + Dy y;
        # (2.15): D(k) = ad D(k-1) + bd (c r - y - ed(k-1)); ed+ = c r - y.
        Phi = np.array([[1.0, 0.0, 0.0], [0.0, ad, -bd], [0.0, 0.0, 0.0]]) - g * np.array(
            [[1.0, ad, -bd], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        )
        Gamma_r = np.array([[Ki - g * Dr[0, 0]], [bd * c], [c]])
        Gamma_y = np.array([[-Ki - g * Dy[0, 0]], [-bd], [-1.0]])
        Gamma_u = np.array([[g], [0.0], [0.0]])
        return LinearLaw(Phi, Gamma_r, Gamma_y, Gamma_u, H, Dr, Dy)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FloatArray:
        """Zero state (rest), or the bumpless state ``I = u0 - P(0)`` without derivative kick."""
        if u0 is None:
            return np.zeros(3)
        r = float(self._reference(r0)[0])
        y = float(self._measurement(y0)[0])
        u = float(self._input(u0, "u0")[0])
        return np.array([u - self.settings.proportional(r, y), 0.0,
                         self.settings.derivative_input(r, y)])

    def info(self, state: Any) -> dict[str, Any]:
        return {"integral": float(np.asarray(state)[0])}


class BackCalculationPID(PIDController):
    """PID with back-calculation (tracking) anti-windup (2.8)-(2.10), discretized as (2.16).

    ``I(k+1) = I(k) + K T/Ti e(k) + T/tau_t (u_hat(k) - u(k))``: the integrator is pulled
    toward the value that makes the command equal the applied input. This is the 2-DoF PID
    with derivative filter and AWBT of (2.11)-(2.18). It is linear between saturation events
    (``u_hat`` enters linearly), so :meth:`linear_law` serves the batch fast path.

    Parameters
    ----------
    settings : PID
        Gains and sample time.
    tracking_time : float, optional
        ``tau_t``, seconds. Default ``Ti`` (2.10). It must be at least the sample time: the
        discrete reset ``I - T/tau_t (u - u_hat)`` overshoots for ``T/tau_t > 1`` (and
        diverges for ``T/tau_t > 2``); ``tau_t = T`` resets in one sample (the incremental
        algorithm). ``inf`` switches the tracking off.

    Examples
    --------
    >>> ctrl = BackCalculationPID(PID(gain=1.0, integral_time=2.0, sample_time=0.5))
    >>> s = ctrl.update(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0], [0.3])
    >>> ctrl.output(s, [1.0], [0.0])
    array([1.075])
    """

    def __init__(self, settings: PID, tracking_time: float | None = None) -> None:
        settings = _check_settings(settings)
        tau = settings.integral_time if tracking_time is None else tracking_time
        self.tracking_time = _positive_or_inf(tau, "tracking_time")
        if self.tracking_time < settings.sample_time * (1 - 1e-12):
            raise InvalidArgumentError(
                "tracking_time", f"tau_t >= the sample time {settings.sample_time}", tau
            )
        super().__init__(settings)


def integration_allowed(command: float, increment: float, actuator: Actuator,
                        sign_logic: bool = True) -> bool:
    """Table 2.1: may the integrator take ``increment`` while the command is ``command``?

    With ``sign_logic`` (Table 2.1) integration stops only when it would drive the command
    further into saturation: ``command > u_max`` with a positive increment, or
    ``command < u_min`` with a negative one. (For ``K > 0`` the increment has the sign of the
    error ``e``: stop when ``u > u_max, e > 0`` or ``u < u_min, e < 0``.) Without it,
    integration stops whenever the command is saturated.

    Parameters
    ----------
    command : float
        The commanded input ``u(k)``.
    increment : float
        The integral increment ``K T/Ti e(k)``.
    actuator : Actuator
        The limits.
    sign_logic : bool
        Use Table 2.1's sign logic.

    Examples
    --------
    >>> valve = Actuator(-1.0, 1.0)
    >>> integration_allowed(2.0, 0.1, valve), integration_allowed(2.0, -0.1, valve)
    (False, True)
    """
    u_min, u_max = float(actuator.u_min[0]), float(actuator.u_max[0])
    above, below = command > u_max, command < u_min
    if not sign_logic:
        return not (above or below)
    return not ((above and increment > 0) or (below and increment < 0))


class StopIntegrationPID(_PIDBase):
    """PID that stops integrating at saturation, with the sign logic of Table 2.1.

    The state is a :class:`PIDState`.

    Parameters
    ----------
    settings : PID
        Gains and sample time.
    actuator : Actuator
        The limits (the same object the loop uses).
    sign_logic : bool
        Table 2.1 (default): integrate whenever that drives the command out of saturation.
        ``False`` freezes the integrator whenever the command is saturated (the naive version,
        which may lock in saturation).

    Examples
    --------
    >>> ctrl = StopIntegrationPID(PID(gain=4.0, integral_time=1.0, sample_time=0.1),
    ...                           Actuator(-1.0, 1.0))
    >>> s = ctrl.update(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0], [1.0])
    >>> s.integral
    0.0
    """

    def __init__(self, settings: PID, actuator: Actuator, sign_logic: bool = True) -> None:
        super().__init__(settings)
        self.actuator = _check_actuator(actuator)
        self.sign_logic = bool(sign_logic)

    def unconstrained(self) -> StopIntegrationPID:
        """The twin without limits (for the unconstrained run)."""
        return StopIntegrationPID(self.settings, Actuator.unconstrained(1), self.sign_logic)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> PIDState:
        if u0 is None:
            return PIDState()
        integral, ed = self._start(r0, y0, u0)
        return PIDState(integral, 0.0, ed)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        rk, yk = self._signals(r, y)
        p = self.settings
        D = p.derivative(state.derivative, state.derivative_input, rk, yk)
        return np.array([p.proportional(rk, yk) + state.integral + D])          # (2.17)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> PIDState:
        rk, yk = self._signals(r, y)
        p = self.settings
        D = p.derivative(state.derivative, state.derivative_input, rk, yk)      # (2.15)
        u = p.proportional(rk, yk) + state.integral + D                         # (2.17)
        increment = p.integral_gain * (rk - yk)                                 # (2.16)
        allowed = integration_allowed(u, increment, self.actuator, self.sign_logic)
        return PIDState(
            state.integral + (increment if allowed else 0.0), D, p.derivative_input(rk, yk),
            allowed,
        )

    def info(self, state: Any) -> dict[str, Any]:
        return {"integral": state.integral, "integrating": state.integrating}


class ConditionalIntegrationPID(_PIDBase):
    """PID that integrates only inside the proportional band, with hysteresis.

    The proportional band is the set of errors for which the command ``u = P + I + D`` stays
    inside the actuator limits, given the current other terms: measured in error units, the
    command lies ``(u - u_max)/|K|`` above the band or ``(u_min - u)/|K|`` below it
    (Åström and Rundqwist 1989). Without hysteresis the integrator runs exactly when the
    error is inside the band. With hysteresis ``h`` (error units) a running integrator stops
    only when the error leaves the band by more than ``h``, and a stopped one restarts only
    when the error is back inside by more than ``h``: noise near a band edge no longer makes
    the integrator chatter.

    Parameters
    ----------
    settings : PID
        Gains and sample time.
    actuator : Actuator
        The limits (the same object the loop uses).
    hysteresis : float
        ``h >= 0`` in units of the error.

    Examples
    --------
    >>> ctrl = ConditionalIntegrationPID(PID(gain=4.0, integral_time=1.0, sample_time=0.1),
    ...                                  Actuator(-1.0, 1.0), hysteresis=0.05)
    >>> ctrl.update(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0], [1.0]).integrating
    False
    """

    def __init__(self, settings: PID, actuator: Actuator, hysteresis: float = 0.0) -> None:
        super().__init__(settings)
        self.actuator = _check_actuator(actuator)
        self.hysteresis = as_positive(hysteresis, "hysteresis", allow_zero=True)

    def unconstrained(self) -> ConditionalIntegrationPID:
        """The twin without limits (it always integrates)."""
        return ConditionalIntegrationPID(self.settings, Actuator.unconstrained(1), self.hysteresis)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> PIDState:
        if u0 is None:
            return PIDState()
        integral, ed = self._start(r0, y0, u0)
        return PIDState(integral, 0.0, ed)

    def band_distance(self, command: float) -> float:
        """Signed distance, in error units, of the command outside the proportional band.

        Positive: outside (saturating) by that much error; negative: inside by that much.

        Examples
        --------
        >>> ctrl = ConditionalIntegrationPID(PID(gain=2.0, sample_time=1.0), Actuator(-1, 1))
        >>> ctrl.band_distance(3.0), ctrl.band_distance(0.0)
        (1.0, -0.5)
        """
        u_min, u_max = float(self.actuator.u_min[0]), float(self.actuator.u_max[0])
        excess = max(command - u_max, u_min - command)
        return excess / abs(self.settings.gain)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        rk, yk = self._signals(r, y)
        p = self.settings
        D = p.derivative(state.derivative, state.derivative_input, rk, yk)
        return np.array([p.proportional(rk, yk) + state.integral + D])          # (2.17)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> PIDState:
        rk, yk = self._signals(r, y)
        p = self.settings
        D = p.derivative(state.derivative, state.derivative_input, rk, yk)      # (2.15)
        distance = self.band_distance(p.proportional(rk, yk) + state.integral + D)
        if state.integrating:
            integrating = distance <= self.hysteresis
        else:
            integrating = distance <= -self.hysteresis
        increment = p.integral_gain * (rk - yk) if integrating else 0.0          # (2.16)
        return PIDState(state.integral + increment, D, p.derivative_input(rk, yk), integrating)

    def info(self, state: Any) -> dict[str, Any]:
        return {"integral": state.integral, "integrating": state.integrating}


@dataclass(frozen=True)
class IncrementalState:
    """State of :class:`IncrementalPID`.

    Parameters
    ----------
    previous_input : float
        The input really applied at the previous sample, ``u_hat(k-1)``.
    previous_proportional : float
        ``P(k-1)``.
    previous_derivative : float
        ``D(k-1)``.
    previous_error : float
        ``e(k-1)``; its integral increment ``K T/Ti e(k-1)`` enters ``Delta u(k)``.
    derivative_input : float
        ``c r(k-1) - y(k-1)``.
    """

    previous_input: float = 0.0
    previous_proportional: float = 0.0
    previous_derivative: float = 0.0
    previous_error: float = 0.0
    derivative_input: float = 0.0


class IncrementalPID(_PIDBase):
    """The incremental (velocity) PID: ``u(k) = u_hat(k-1) + Delta u(k)``.

    ``Delta u(k) = P(k) - P(k-1) + D(k) - D(k-1) + K T/Ti e(k-1)`` with the terms of
    (2.14)-(2.16). The increment is added to the input that was really applied, so the
    integrator sits outside the controller (in the actuator's memory) and cannot wind up: the
    command exceeds a limit by at most one increment. It coincides with
    :class:`BackCalculationPID` for ``tau_t = T``.

    Parameters
    ----------
    settings : PID
        Gains and sample time.

    Examples
    --------
    >>> ctrl = IncrementalPID(PID(gain=1.0, integral_time=2.0, sample_time=0.5))
    >>> s = ctrl.update(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0], [0.3])
    >>> ctrl.output(s, [1.0], [0.0])
    array([0.55])
    """

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> IncrementalState:
        if u0 is None:
            return IncrementalState()
        rk, yk = self._signals(r0, y0)
        p = self.settings
        return IncrementalState(float(self._input(u0, "u0")[0]), p.proportional(rk, yk), 0.0,
                                0.0, p.derivative_input(rk, yk))

    def _increment(
        self, state: IncrementalState, rk: float, yk: float
    ) -> tuple[float, float, float]:
        p = self.settings
        P = p.proportional(rk, yk)                                              # (2.14)
        D = p.derivative(state.previous_derivative, state.derivative_input, rk, yk)  # (2.15)
        delta = (P - state.previous_proportional) + (D - state.previous_derivative) + (
            p.integral_gain * state.previous_error                              # (2.16)
        )
        return delta, P, D

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        rk, yk = self._signals(r, y)
        delta, _, _ = self._increment(state, rk, yk)
        return np.array([state.previous_input + delta])

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> IncrementalState:
        rk, yk = self._signals(r, y)
        _, P, D = self._increment(state, rk, yk)
        applied = float(self._input(u_applied)[0])
        return IncrementalState(applied, P, D, rk - yk, self.settings.derivative_input(rk, yk))

    def info(self, state: Any) -> dict[str, Any]:
        return {"previous_input": state.previous_input}


def with_sample_time(settings: PID, sample_time: float) -> PID:
    """The same PID settings at another sample time.

    Examples
    --------
    >>> with_sample_time(PID(gain=1.0, sample_time=1.0), 0.1).sample_time
    0.1
    """
    return replace(_check_settings(settings), sample_time=sample_time)
