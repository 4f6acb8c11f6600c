"""Scenarios: what happens to a loop during a run.

A :class:`Scenario` holds the reference, load disturbances on the inputs, state impulses,
measurement noise (with an explicit seed) and the duration. It is independent of the sample
time: the simulator samples it on the controller's grid ``t_k = k dt``.

Timing (see ``docs/timing.md``): a reference or load step at time ``t_s`` is seen from the
first sample ``t_k >= t_s``; an impulse at time ``t_s > 0`` is added to the state at the first
sample ``t_k >= t_s``, after the integration over ``[t_{k-1}, t_k)`` and before ``y(k)`` is
measured; an impulse at ``t_s = 0`` is added to the initial state.

Examples
--------
>>> import numpy as np
>>> from constrained_control.sim.scenario import Scenario, steps
>>> s = Scenario(duration=3.0, reference=steps([(0.0, 1.0), (2.0, 0.5)]),
...              loads=[(1.0, [-0.5])], impulses=[(2.0, [0.0, 0.5])])
>>> s.reference_array(np.arange(4.0))
array([[1. ],
       [1. ],
       [0.5],
       [0.5]])
>>> s.load_array(np.arange(3.0), 1)[:, 0]
array([ 0. , -0.5, -0.5])
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from constrained_control.core.errors import ArgumentTypeError, DimensionError, InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_matrix, as_positive, as_vector

_EPS = 1e-9


class Reference(ABC):
    """A reference signal ``r(t)`` with ``size`` components."""

    size: int

    @abstractmethod
    def sample(self, times: FloatArray) -> FloatArray:
        """Values at ``times``, shape ``(len(times), size)``."""

    def __call__(self, t: float) -> FloatArray:
        """Value at one time, shape ``(size,)``."""
        return self.sample(np.array([float(t)]))[0]


class Steps(Reference):
    """Piecewise-constant reference: ``value_i`` from ``time_i`` on (0 before the first time).

    Parameters
    ----------
    changes : sequence of (time, value)
        Times in increasing order and the value the reference takes from then on.

    Examples
    --------
    >>> r = Steps([(0.0, 1.0), (250.0, 0.5)])
    >>> float(r(100.0)[0]), float(r(250.0)[0])
    (1.0, 0.5)
    """

    def __init__(self, changes: Sequence[tuple[float, Any]]) -> None:
        check_events(changes, "changes")
        if len(changes) == 0:
            raise InvalidArgumentError("changes", "at least one (time, value) pair")
        times = np.array([float(c[0]) for c in changes])
        if np.any(np.diff(times) < 0) or not np.all(np.isfinite(times)):
            raise InvalidArgumentError("changes", "finite times in increasing order", times)
        values = [as_vector(c[1], f"changes[{i}] value") for i, c in enumerate(changes)]
        size = values[0].size
        for i, v in enumerate(values):
            if v.size != size:
                raise DimensionError(f"changes[{i}] value", f"({size},)", v.shape)
        self.times = times
        self.values = np.vstack(values)
        self.size = int(size)

    def sample(self, times: FloatArray) -> FloatArray:
        index = np.searchsorted(self.times, np.asarray(times) + _EPS, side="right") - 1
        out = np.zeros((len(index), self.size))
        active = index >= 0
        out[active] = self.values[index[active]]
        return out


class FunctionReference(Reference):
    """A reference given by a function ``t -> value``.

    Examples
    --------
    >>> FunctionReference(lambda t: [t, 2 * t], size=2)(1.5)
    array([1.5, 3. ])
    """

    def __init__(self, function: Callable[[float], Any], size: int | None = None) -> None:
        if not callable(function):
            raise ArgumentTypeError("function", "a callable t -> value", function)
        self.function = function
        self.size = int(size) if size is not None else as_vector(function(0.0), "reference(0)").size

    def sample(self, times: FloatArray) -> FloatArray:
        return (
            np.vstack(
                [as_vector(self.function(float(t)), "reference(t)", self.size) for t in times]
            )
            if len(times)
            else np.zeros((0, self.size))
        )


class SequenceReference(Reference):
    """A sampled reference sequence (preview-able): ``values[k]`` holds on ``[k T, (k+1) T)``.

    After the last sample the last value holds.

    Examples
    --------
    >>> SequenceReference([0.0, 1.0, 2.0], sample_time=0.5)(0.7)
    array([1.])
    """

    def __init__(self, values: Any, sample_time: float) -> None:
        array = np.asarray(values, dtype=float)
        if array.ndim == 1:
            array = array.reshape(-1, 1)
        self.values = as_matrix(array, "values")
        self.sample_time = as_positive(sample_time, "sample_time")
        self.size = int(self.values.shape[1])

    def sample(self, times: FloatArray) -> FloatArray:
        index = np.floor(np.asarray(times) / self.sample_time + _EPS).astype(int)
        return self.values[np.clip(index, 0, len(self.values) - 1)]


def check_events(events: Any, name: str) -> None:
    """Check that ``events`` is a sequence of ``(time, value)`` pairs with finite real times.

    Examples
    --------
    >>> check_events([(0.0, 1.0), (2.0, [1.0, 2.0])], "loads")
    >>> try:
    ...     check_events([(0.0,)], "loads")
    ... except ValueError as err:
    ...     print(err)
    loads[0]: expected a pair (time, value), got (0.0,)
    """
    if (isinstance(events, str | bytes | dict) or not isinstance(events, Sequence | np.ndarray)
            or (isinstance(events, np.ndarray) and events.ndim == 0)):
        raise ArgumentTypeError(name, "a sequence of (time, value) pairs", events)
    for i, event in enumerate(events):
        if (isinstance(event, str | bytes) or not isinstance(event, Sequence | np.ndarray)
                or (isinstance(event, np.ndarray) and event.ndim != 1) or len(event) != 2):
            raise InvalidArgumentError(f"{name}[{i}]", "a pair (time, value)", event)
        try:
            time = float(event[0])
        except (TypeError, ValueError) as exc:
            raise ArgumentTypeError(f"{name}[{i}] time", "a real number", event[0]) from exc
        if not np.isfinite(time):
            raise InvalidArgumentError(f"{name}[{i}] time", "a finite number", time)
        as_vector(event[1], f"{name}[{i}] value")


def steps(changes: Sequence[tuple[float, Any]]) -> Steps:
    """Piecewise-constant reference, see :class:`Steps`.

    Examples
    --------
    >>> steps([(0, 1.0)]).size
    1
    """
    return Steps(changes)


def as_reference(value: Any) -> Reference:
    """Turn a constant, a callable or a :class:`Reference` into a :class:`Reference`.

    Examples
    --------
    >>> as_reference(2.0)(10.0)
    array([2.])
    """
    if isinstance(value, Reference):
        return value
    if callable(value):
        return FunctionReference(value)
    return Steps([(0.0, value)])


@dataclass(frozen=True)
class GaussianNoise:
    """White Gaussian measurement noise ``N(0, std^2)`` per output, drawn from ``seed``.

    Examples
    --------
    >>> GaussianNoise(0.1, seed=1).draw(2, 1).shape
    (2, 1)
    """

    std: Any
    seed: int | np.random.Generator = 0

    def draw(self, samples: int, size: int) -> FloatArray:
        """Noise for ``samples`` samples of ``size`` outputs (reproducible from the seed)."""
        std = as_vector(self.std, "std", size)
        rng = np.random.default_rng(self.seed)
        return rng.standard_normal((samples, size)) * std


@dataclass(frozen=True)
class UniformNoise:
    """Uniform measurement noise on ``[-bound, bound]`` per output, drawn from ``seed``.

    Examples
    --------
    >>> bool(np.all(np.abs(UniformNoise(1e-3, seed=2).draw(100, 1)) <= 1e-3))
    True
    """

    bound: Any
    seed: int | np.random.Generator = 0

    def draw(self, samples: int, size: int) -> FloatArray:
        """Noise for ``samples`` samples of ``size`` outputs (reproducible from the seed)."""
        bound = as_vector(self.bound, "bound", size)
        rng = np.random.default_rng(self.seed)
        return rng.uniform(-1.0, 1.0, (samples, size)) * bound


@dataclass(frozen=True)
class Scenario:
    """The events of one run.

    Parameters
    ----------
    duration : float
        Length of the run, seconds; the run has ``round(duration / dt)`` samples.
    reference : float, array_like, callable or Reference
        The reference ``r(t)``. Default 0.
    loads : sequence of (time, value) or callable, optional
        Load disturbances on the plant input, added after the actuator: a list of steps (the
        load at ``t`` is the sum of the values whose time is ``<= t``), or a function ``t -> load``.
    impulses : sequence of (time, delta_x), optional
        State jumps ``x += delta_x``.
    noise : GaussianNoise or UniformNoise, optional
        Measurement noise.
    initial_state : array_like, optional
        Plant state at ``t = 0`` (default zero).
    initial_input : array_like, optional
        The input applied before the run (``u(-1)``). When given, the controller starts
        bumplessly from it and the actuator's rate limit applies from the first sample.
    name : str
        Label.

    Examples
    --------
    >>> Scenario(duration=10.0, reference=1.0).samples(0.5)
    20
    """

    duration: float
    reference: Any = 0.0
    loads: Any = ()
    impulses: Sequence[tuple[float, Any]] = ()
    noise: GaussianNoise | UniformNoise | None = None
    initial_state: Any = None
    initial_input: Any = None
    name: str = ""
    _reference: Reference = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration", as_positive(self.duration, "duration"))
        if not (callable(self.reference) or isinstance(self.reference, Reference)):
            as_vector(self.reference, "reference")  # a constant: name it in any error
        if not callable(self.loads):
            check_events(self.loads, "loads")
        check_events(self.impulses, "impulses")
        object.__setattr__(self, "_reference", as_reference(self.reference))
        if self.noise is not None and not isinstance(self.noise, GaussianNoise | UniformNoise):
            raise ArgumentTypeError("noise", "GaussianNoise, UniformNoise or None", self.noise)
        for i, impulse in enumerate(self.impulses):
            if len(impulse) != 2:
                raise InvalidArgumentError(f"impulses[{i}]", "a pair (time, delta_x)", impulse)

    @property
    def reference_signal(self) -> Reference:
        """The reference as a :class:`Reference`."""
        return self._reference

    def samples(self, dt: float) -> int:
        """Number of samples at sample time ``dt``."""
        return round(self.duration / as_positive(dt, "dt"))

    def reference_array(self, times: FloatArray) -> FloatArray:
        """Reference at ``times``, shape ``(len(times), n_r)``."""
        return self._reference.sample(np.asarray(times, dtype=float))

    def load_array(self, times: FloatArray, n_inputs: int) -> FloatArray:
        """Load on the inputs at ``times``, shape ``(len(times), n_inputs)``."""
        times = np.asarray(times, dtype=float)
        out = np.zeros((len(times), n_inputs))
        if callable(self.loads):
            for k, t in enumerate(times):
                out[k] = as_vector(self.loads(float(t)), "loads(t)", n_inputs)
            return out
        for i, (time, value) in enumerate(self.loads):
            out[times + _EPS >= float(time)] += as_vector(value, f"loads[{i}] value", n_inputs)
        return out

    def impulse_array(self, samples: int, dt: float, n_states: int) -> FloatArray:
        """State jumps per sample, shape ``(samples + 1, n_states)``; row k is added at t_k."""
        out = np.zeros((samples + 1, n_states))
        for i, (time, delta) in enumerate(self.impulses):
            k = int(np.ceil(float(time) / dt - _EPS))
            if 0 <= k <= samples:
                out[k] += as_vector(delta, f"impulses[{i}] delta_x", n_states)
        return out

    def noise_array(self, samples: int, n_outputs: int) -> FloatArray:
        """Measurement noise per sample, shape ``(samples, n_outputs)``."""
        if self.noise is None:
            return np.zeros((samples, n_outputs))
        return self.noise.draw(samples, n_outputs)

    def initial_state_vector(self, n_states: int) -> FloatArray:
        """The initial plant state, shape ``(n_states,)``."""
        if self.initial_state is None:
            return np.zeros(n_states)
        return as_vector(self.initial_state, "initial_state", n_states)
