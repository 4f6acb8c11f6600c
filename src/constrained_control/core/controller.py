"""The controller contract shared by every controller of the library, from PID to MPC.

Every controller is a discrete-time object with an explicit state value::

    state = ctrl.initial_state(r0, y0, u0=None)  # u0 given: bumpless start, output(...) == u0
    u_cmd = ctrl.output(state, r, y)              # pure: no side effects, may be called twice
    state = ctrl.update(state, r, y, u_applied)   # always sees the input that was really applied

``u_applied`` may be saturated, rate limited, or come from another controller or an operator.
The controller learns the mismatch ``u_applied - u_cmd`` through ``update``: that single rule
carries anti-windup, bumpless transfer and warm starts. The state is a value (an array or a
small frozen dataclass), never hidden in the object, so one controller serves many runs.

Reference preview: a controller with ``preview = p > 0`` receives ``r`` as an array of shape
``(p + 1, reference_size)`` holding ``r(k), ..., r(k + p)``; otherwise ``r`` has shape
``(reference_size,)``.

Missing samples: a non-finite measurement ``y`` (a dropped or corrupted sensor sample) never
poisons a controller. Every controller of the library then returns an all-NaN command from
``output`` (the :class:`~constrained_control.core.actuator.Actuator` turns a NaN command into
the held previous input) and leaves its state unchanged in ``update``; ``update`` also ignores
a non-finite ``u_applied``. The base class enforces this for every subclass; a controller with
a policy of its own (the predictive controller holds and reports, docs/infeasibility.md) sets
``handles_missing_samples = True``.

Examples
--------
>>> import numpy as np
>>> from constrained_control.core.controller import ControllerRunner, StaticGain
>>> runner = ControllerRunner(StaticGain(gain=2.0))
>>> runner.reset(r0=[1.0], y0=[0.0])
>>> runner.step(r=[1.0], y=[0.25])
array([1.5])
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_positive, as_vector


class Controller(ABC):
    """Abstract base class of the discrete-time controller contract.

    Subclasses set ``input_size`` (length of ``u``), ``reference_size`` (length of ``r``),
    ``measurement_size`` (length of ``y``) and ``sample_time`` (seconds), and implement
    :meth:`initial_state`, :meth:`output` and :meth:`update`.
    """

    input_size: int = 1
    reference_size: int = 1
    measurement_size: int = 1
    sample_time: float = 1.0
    preview: int = 0
    handles_missing_samples: bool = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("handles_missing_samples", False):
            return
        if "output" in cls.__dict__:
            cls.output = _nan_when_missing(cls.__dict__["output"])  # type: ignore[method-assign]
        if "update" in cls.__dict__:
            cls.update = _hold_when_missing(cls.__dict__["update"])  # type: ignore[method-assign]

    @abstractmethod
    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        """Return the state at the first sample.

        Parameters
        ----------
        r0 : array_like
            Reference at the first sample (shape as for :meth:`output`).
        y0 : array_like
            Measurement at the first sample, shape ``(measurement_size,)``.
        u0 : array_like, optional
            Input being applied when the controller takes over. When given, the state is
            chosen so that ``output(state, r0, y0) == u0`` (bumpless start) wherever the
            controller's structure allows it.
        """

    @abstractmethod
    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        """Return the commanded input ``u_cmd``, shape ``(input_size,)``. Pure."""

    @abstractmethod
    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        """Return the state at the next sample, given the input that was really applied."""

    def info(self, state: Any) -> dict[str, Any]:
        """Diagnostics of the current state (saturation flags, solver status, lambda, ...)."""
        return {}

    # -- helpers for subclasses -------------------------------------------------------------
    def _reference(self, r: Any) -> FloatArray:
        if self.preview:
            values = np.asarray(r, dtype=float)
            if values.ndim == 1 and self.reference_size == 1 and values.size == self.preview + 1:
                values = values.reshape(-1, 1)
            if values.ndim == 1 and values.size == self.reference_size:
                values = np.tile(values, (self.preview + 1, 1))
            if values.shape != (self.preview + 1, self.reference_size):
                raise InvalidArgumentError(
                    "r", f"shape ({self.preview + 1}, {self.reference_size})", values.shape
                )
            return values
        return _vector(r, "r", self.reference_size)

    def _measurement(self, y: Any) -> FloatArray:
        return _vector(y, "y", self.measurement_size)

    def _input(self, u: Any, name: str = "u_applied") -> FloatArray:
        return _vector(u, name, self.input_size)


def is_missing(value: Any) -> bool:
    """True when a numeric sample holds NaN or infinity (a missing sample).

    Non-numeric values (structured references such as paths) are never missing.

    Examples
    --------
    >>> is_missing([0.1, float("nan")]), is_missing([0.1, 0.2])
    (True, False)
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return not bool(np.isfinite(array).all())


def _nan_when_missing(method: Any) -> Any:
    @functools.wraps(method)
    def output(self: Controller, state: Any, r: Any, y: Any) -> FloatArray:
        if is_missing(y):
            return np.full(self.input_size, np.nan)
        return np.asarray(method(self, state, r, y), dtype=float)

    return output


def _hold_when_missing(method: Any) -> Any:
    @functools.wraps(method)
    def update(self: Controller, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        if is_missing(y) or is_missing(u_applied):
            return state
        return method(self, state, r, y, u_applied)

    return update


def _vector(value: Any, name: str, size: int) -> FloatArray:
    # hot path of every controller step: accept a right-shaped array at once, else validate
    array = np.asarray(value, dtype=float)
    if array.shape == (size,):
        return array
    return as_vector(value, name, size, finite=False)


class StaticGain(Controller):
    """Proportional controller ``u = gain (r - y)``, the smallest controller of the contract.

    It has no state (the state is ``None``); with ``u0`` given it adds a constant offset so
    that the first output equals ``u0``.

    Parameters
    ----------
    gain : float
        Proportional gain.
    sample_time : float
        Sample time, seconds.

    Examples
    --------
    >>> ctrl = StaticGain(gain=0.5)
    >>> s = ctrl.initial_state([1.0], [0.0])
    >>> ctrl.output(s, [1.0], [0.0])
    array([0.5])
    """

    def __init__(self, gain: float, sample_time: float = 1.0) -> None:
        self.gain = float(gain)
        self.sample_time = as_positive(sample_time, "sample_time")

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FloatArray:
        if u0 is None:
            return np.zeros(1)
        e = self._reference(r0) - self._measurement(y0)
        return self._input(u0, "u0") - self.gain * e

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        return np.asarray(state) + self.gain * (self._reference(r) - self._measurement(y))

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        return state


class ControllerRunner:
    """Stateful wrapper of a controller for hardware loops and notebooks.

    Parameters
    ----------
    controller : Controller
        The controller to run.
    actuator : Actuator, optional
        When given, :meth:`step` applies it and feeds the applied input back; otherwise the
        command is assumed to be applied as is (call :meth:`step` with ``u_applied`` to override).

    Examples
    --------
    >>> from constrained_control.core.actuator import Actuator
    >>> runner = ControllerRunner(StaticGain(gain=10.0), actuator=Actuator(-1, 1))
    >>> runner.reset([1.0], [0.0])
    >>> runner.step([1.0], [0.0])
    array([1.])
    >>> runner.last_command
    array([10.])
    """

    def __init__(self, controller: Controller, actuator: Any = None) -> None:
        if not isinstance(controller, Controller):
            from constrained_control.core.errors import ArgumentTypeError

            raise ArgumentTypeError("controller", "a Controller", controller)
        self.controller = controller
        self.actuator = actuator
        self.state: Any = None
        self.last_command: FloatArray | None = None
        self.last_applied: FloatArray | None = None

    def reset(self, r0: Any, y0: Any, u0: Any = None) -> None:
        """Initialize the state (bumpless when ``u0`` is given)."""
        self.state = self.controller.initial_state(r0, y0, u0)
        self.last_applied = None if u0 is None else np.asarray(u0, dtype=float)

    def step(self, r: Any, y: Any, u_applied: Any = None) -> FloatArray:
        """Compute, limit and return the input for this sample, and advance the state.

        Parameters
        ----------
        r, y : array_like
            Reference and measurement at this sample.
        u_applied : array_like, optional
            The input that was really applied, when something other than this runner decides
            it (a manual operator, another controller). Overrides the actuator.

        Returns
        -------
        numpy.ndarray
            The input to apply.
        """
        if self.state is None:
            self.reset(r, y)
        command = self.controller.output(self.state, r, y)
        if u_applied is not None:
            applied = np.asarray(u_applied, dtype=float)
        elif self.actuator is not None:
            applied = self.actuator.apply(command, self.last_applied, self.controller.sample_time)
        else:
            applied = command
        self.state = self.controller.update(self.state, r, y, applied)
        self.last_command = command
        self.last_applied = applied
        return applied

    def info(self) -> dict[str, Any]:
        """Diagnostics of the current state."""
        return self.controller.info(self.state)
