"""Bumpless transfer between controllers (Section 2.2.6, (2.70)-(2.83), Figs 2.8-2.9).

Bumpless transfer keeps the output of a latent (inactive) controller close to the input the
active controller applies, so that switching causes no transient. Three tools:

- **initial conditions**: at the switch, set the latent controller's state so that its recent
  outputs equal the applied ones: for the discrete PI (2.70)-(2.71)
  (:func:`pi_initial_condition`) and for an ``n_c``-order controller from ``n_c`` samples of
  data history (2.72)-(2.82) (:func:`bumpless_state`); :class:`FadingTransfer` is the
  first-order case added to any controller's output (the difference fades out after the
  switch);
- **dynamic transfer** (Graebe and Ahlén): a tracking loop makes the latent controller's
  output follow the active one, ``u_L = T_L C_L/(R_L + S_L C_L) u_A + R_L C_L/(R_L + S_L C_L) e``
  (2.83) (:class:`TrackingLoop`); a :class:`Switcher` of two tracking loops is the
  bidirectional scheme of Fig 2.9;
- **the contract's rule**: a :class:`Switcher` runs every latent controller with
  ``update(..., u_applied)``, the input the active controller really applied, so any latent
  controller with anti-windup (back-calculation, observer-based ``M``) tracks it by itself.

Examples
--------
>>> from constrained_control.awbt.bumpless import Switcher
>>> from constrained_control.awbt.pid import PID, BackCalculationPID
>>> slow = BackCalculationPID(PID(gain=1.0, integral_time=2.0, sample_time=0.1))
>>> fast = BackCalculationPID(PID(gain=3.0, integral_time=1.0, sample_time=0.1))
>>> switcher = Switcher([slow, fast], schedule=[(5.0, 1)])
>>> state = switcher.initial_state([1.0], [0.0])
>>> switcher.info(state)["active"]
0
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from constrained_control.core.controller import Controller
from constrained_control.core.errors import (
    ArgumentTypeError,
    DesignError,
    DimensionError,
    InvalidArgumentError,
)
from constrained_control.core.validation import FloatArray, as_matrix, as_positive

# -- initial conditions ---------------------------------------------------------------------


def pi_initial_condition(
    s0: float, s1: float, u_active: float, error: float, previous_error: float
) -> float:
    """``u_L(k-1)`` that makes the discrete PI (2.70) output ``u_A`` at the switch (2.71).

    The PI is ``u_L(k) = (s0 + s1 q^-1)/(1 - q^-1) e(k)``, i.e.
    ``u_L(k) = u_L(k-1) + s0 e(k) + s1 e(k-1)``; so ``u_L(k-1) = u_A - s0 e(k) - s1 e(k-1)``.
    (The errors are noisy; higher-order controllers are more sensitive.)

    Parameters
    ----------
    s0, s1 : float
        PI coefficients. For the PID of :mod:`~constrained_control.awbt.pid` with
        ``Td = 0, b = 1``: ``s0 = K`` and ``s1 = K T/Ti - K``.
    u_active : float
        The active controller's output ``u_A`` at the switch.
    error, previous_error : float
        ``e(k)`` and ``e(k-1)``.

    Returns
    -------
    float
        ``u_L(k-1)``.

    Examples
    --------
    >>> pi_initial_condition(2.0, -1.5, u_active=1.0, error=0.1, previous_error=0.2)
    1.1
    """
    return float(u_active) - float(s0) * float(error) - float(s1) * float(previous_error)


def history_matrices(F: Any, G: Any, H: Any, J: Any) -> tuple[FloatArray, FloatArray]:
    """The matrices of ``U = H_cal xc(k) + J_cal E`` (2.79)-(2.81).

    For the discrete controller ``xc(k+1) = F xc(k) + G e(k)``, ``u(k) = H xc(k) + J e(k)``
    (2.74)-(2.75) of order ``nc``, with ``U = [u(k); u(k-1); ...; u(k-nc+1)]`` and
    ``E = [e(k); ...; e(k-nc+1)]`` (most recent first, as the thesis stacks them)::

        H_cal = [H; H F^-1; ...; H F^-(nc-1)]                                      (2.80)
        J_cal[i, 0] = J (i = 0);  J_cal[i, i] = J - H F^-1 G (i >= 1);
        J_cal[i, m] = -H F^-(i-m+1) G (1 <= m < i);  0 above the diagonal        (2.81)

    from running the controller backwards, ``xc(k-1) = F^-1 (xc(k) - G e(k-1))`` (2.76)-(2.78).

    Parameters
    ----------
    F, G, H, J : array_like
        Discrete controller, shapes ``(nc, nc)``, ``(nc, ne)``, ``(nu, nc)``, ``(nu, ne)``.

    Returns
    -------
    (H_cal, J_cal) : tuple of numpy.ndarray
        Shapes ``(nc nu, nc)`` and ``(nc nu, nc ne)``.

    Raises
    ------
    DesignError
        When ``F`` is singular (the controller cannot be run backwards (2.76)).

    Examples
    --------
    >>> Hc, Jc = history_matrices([[0.5]], [[1.0]], [[1.0]], [[2.0]])
    >>> Hc, Jc
    (array([[1.]]), array([[2.]]))
    """
    F = as_matrix(F, "F")
    nc = F.shape[0]
    if F.shape != (nc, nc):
        raise DimensionError("F", "(nc, nc)", F.shape)
    G = as_matrix(G, "G", nc, None)
    H = as_matrix(H, "H", None, nc)
    J = as_matrix(J, "J", H.shape[0], G.shape[1])
    nu, ne = J.shape
    if np.linalg.matrix_rank(F) < nc:
        raise DesignError("F is singular: the controller cannot be run backwards (2.76)")
    Finv = np.linalg.inv(F)
    powers = [np.eye(nc)]
    for _ in range(nc):
        powers.append(powers[-1] @ Finv)                                        # F^-i
    H_cal = np.vstack([H @ powers[i] for i in range(nc)])                       # (2.80)
    J_cal = np.zeros((nc * nu, nc * ne))
    for i in range(nc):
        rows = slice(i * nu, (i + 1) * nu)
        J_cal[rows, i * ne:(i + 1) * ne] += J                                   # J e(k-i)
        for m in range(1, i + 1):                                               # (2.77)-(2.78)
            J_cal[rows, m * ne:(m + 1) * ne] -= H @ powers[i - m + 1] @ G       # (2.81)
    return H_cal, J_cal


def bumpless_state(
    F: Any, G: Any, H: Any, J: Any, applied_inputs: Any, errors: Any
) -> FloatArray:
    """The latent controller state whose last ``nc`` outputs equal the applied ones (2.82).

    Bumpless transfer by initial conditions: ``U_L = U_A`` (2.72)-(2.73), solved as
    ``xc(k) = H_cal^-1 (U_A - J_cal E)`` (2.82) with the matrices of :func:`history_matrices`.

    Parameters
    ----------
    F, G, H, J : array_like
        The latent discrete controller ``xc(k+1) = F xc + G e``, ``u = H xc + J e`` (2.74)-(2.75).
        For a 2-DoF controller use ``G = [Gr, -Gy]``, ``J = [Jr, -Jy]`` and ``e = [r; y]``.
    applied_inputs : array_like, shape (nc, nu)
        The active controller's outputs ``u_A(k-nc+1), ..., u_A(k)``, oldest first (time along
        axis 0; the last row is the switching sample).
    errors : array_like, shape (nc, ne)
        The latent controller's inputs ``e(k-nc+1), ..., e(k)``, oldest first.

    Returns
    -------
    numpy.ndarray
        ``xc(k)``, shape ``(nc,)``.

    Raises
    ------
    DesignError
        When ``H_cal`` does not have full column rank (the state is not determined by
        ``nc`` output samples: an unobservable controller) or ``F`` is singular.

    Examples
    --------
    >>> x = bumpless_state([[0.5]], [[1.0]], [[1.0]], [[2.0]], [[3.0]], [[1.0]])
    >>> x
    array([1.])
    """
    H_cal, J_cal = history_matrices(F, G, H, J)
    nc = H_cal.shape[1]
    nu = H_cal.shape[0] // nc
    ne = J_cal.shape[1] // nc
    U = as_matrix(applied_inputs, "applied_inputs", nc, nu)
    E = as_matrix(errors, "errors", nc, ne)
    if np.linalg.matrix_rank(H_cal) < nc:
        raise DesignError(
            "the stacked output matrix H_cal (2.80) is rank deficient: nc samples of output "
            "history do not determine the controller state (unobservable (F, H))"
        )
    U_A = U[::-1].reshape(-1)      # most recent first, as (2.72)
    E_stack = E[::-1].reshape(-1)
    solution, *_ = np.linalg.lstsq(H_cal, U_A - J_cal @ E_stack, rcond=None)     # (2.82)
    return np.asarray(solution, dtype=float)


@dataclass(frozen=True)
class FadingTransfer:
    """A fading transfer state that makes a new controller start at the applied input (2.82).

    The simplest use of bumpless transfer by initial conditions: a first-order transfer state
    ``d`` per input channel is added to the output ``u_L`` of the controller that takes over,
    ``u = u_L + d``, with ``d(k+1) = lambda d(k)``, ``lambda = exp(-T / transfer_time)``.
    In the form (2.74)-(2.75) it is the controller ``F = lambda, G = 0, H = 1, J = 1`` of
    order ``n_c = 1`` per channel whose "error" input is ``u_L``; at the switch its state is
    set by (2.82) so that its output equals the applied input: with ``H_cal = J_cal = 1``
    (:func:`history_matrices`) the solution of :func:`bumpless_state` is, in closed form,
    ``d = u_A - u_L`` (computed as such: cheap enough for every sample, and a non-finite
    sample gives a non-finite ``d`` instead of raising). Afterwards the difference between
    the two controllers fades out with the time constant ``transfer_time`` instead of
    jumping. It needs no access to the controllers' internals (any controller, linear or
    not, a plan, a posture law).

    Parameters
    ----------
    sample_time : float
        ``T`` [s].
    transfer_time : float
        Time constant of the fading [s].

    Examples
    --------
    >>> transfer = FadingTransfer(0.1, 1.0)
    >>> d = transfer.start(applied=[1.0, 0.5], latent_output=[0.2, 0.5])
    >>> d                                          # u_L + d equals u_A at the switch
    array([0.8, 0. ])
    >>> transfer.fade(d).round(4)                   # lambda = exp(-0.1)
    array([0.7239, 0.    ])
    """

    sample_time: float
    transfer_time: float

    def __post_init__(self) -> None:
        for name in ("sample_time", "transfer_time"):
            object.__setattr__(self, name, as_positive(getattr(self, name), name))

    @property
    def decay(self) -> float:
        """``lambda = exp(-T / transfer_time)``."""
        return math.exp(-self.sample_time / self.transfer_time)

    def start(self, applied: Any, latent_output: Any) -> FloatArray:
        """``d`` at the switch: (2.82) with ``n_c = 1`` per channel, ``d = u_A - u_L``.

        Parameters
        ----------
        applied : array_like, shape (nu,)
            ``u_A``: the input the active controller applied at the switching sample.
        latent_output : array_like, shape (nu,)
            ``u_L``: the output of the controller that takes over, at the same sample.
        """
        u_a = np.atleast_1d(np.asarray(applied, dtype=float))
        u_l = np.atleast_1d(np.asarray(latent_output, dtype=float))
        if u_a.ndim != 1 or u_l.shape != u_a.shape:
            raise DimensionError("latent_output", f"shape {u_a.shape} (that of applied)",
                                 u_l.shape)
        # (2.82) for F = lambda, G = 0, H = 1, J = 1, nc = 1: H_cal = 1, J_cal = 1 (2.80)-(2.81),
        # so xc = H_cal^-1 (u_A - J_cal e) = u_A - u_L in closed form (bumpless_state is the
        # general case; the tests check they agree). No SVD or solve in the loop, and nothing
        # raises on a non-finite sample: NaN passes through (the missing-sample contract of
        # core/controller.py; the controllers using it hold their state on a missing sample).
        return u_a - u_l

    def fade(self, offset: Any) -> FloatArray:
        """``d(k+1) = lambda d(k)`` (the transfer state's own dynamics, ``F = lambda``)."""
        return self.decay * np.asarray(offset, dtype=float)


# -- dynamic transfer -----------------------------------------------------------------------


@dataclass(frozen=True)
class TrackingState:
    """State of :class:`TrackingLoop`.

    Parameters
    ----------
    latent : object
        State of the wrapped controller.
    tracking : object
        State of the tracking controller.
    correction : numpy.ndarray
        ``v``, the tracking loop's signal added to the latent controller's reference.
    tracking_on : bool
        Whether the loop tracks (the controller is latent).
    """

    latent: Any
    tracking: Any
    correction: FloatArray
    tracking_on: bool


class TrackingLoop(Controller):
    """A controller whose output tracks the applied input while it is latent (Fig 2.8, (2.83)).

    The tracking controller ``C^T`` (reference ``u_A``, measurement ``u_L``) computes a
    correction ``v`` that is added to the wrapped controller's reference, i.e. to its error
    ``r - y`` for a 1-DoF controller, which gives (2.83)
    ``u_L = T_L C_L/(R_L + S_L C_L) u_A + R_L C_L/(R_L + S_L C_L) e``.
    In this sampled implementation ``v(k)`` is computed from ``u_A(k-1)`` and ``u_L(k-1)``
    (the active input of a sample is only known after every controller has computed its
    output), i.e. ``T_L`` and ``S_L`` carry a one-sample delay ``q^-1``. The wrapped controller
    needs no access to its internals: this is the point of the method. When the controller
    becomes active (:meth:`set_active`) the loop is opened and ``v = 0``.

    Parameters
    ----------
    latent : Controller
        The controller to keep in step (``C_L``).
    tracking : Controller
        The tracking controller, e.g. a PI; its reference and measurement have the size of
        ``latent``'s input, its output the size of ``latent``'s reference.
    active : bool
        Start as the active controller (loop open). Default latent.

    Examples
    --------
    >>> from constrained_control.awbt.pid import PID, PIDController
    >>> latent = PIDController(PID(gain=2.0, integral_time=1.0, sample_time=0.1))
    >>> tracker = PIDController(PID(gain=0.5, integral_time=0.5, sample_time=0.1))
    >>> loop = TrackingLoop(latent, tracker)
    >>> s = loop.update(loop.initial_state([0.0], [0.0]), [0.0], [0.0], [1.0])
    >>> s.correction
    array([0.5])
    """

    def __init__(self, latent: Controller, tracking: Controller, active: bool = False) -> None:
        for name, ctrl in (("latent", latent), ("tracking", tracking)):
            if not isinstance(ctrl, Controller):
                raise ArgumentTypeError(name, "a Controller", ctrl)
        if (tracking.reference_size != latent.input_size
                or tracking.measurement_size != latent.input_size):
            raise DimensionError("tracking", f"reference and measurement of size "
                                 f"{latent.input_size} (the latent input)",
                                 (tracking.reference_size, tracking.measurement_size))
        if tracking.input_size != latent.reference_size:
            raise DimensionError("tracking", f"{latent.reference_size} outputs (the latent "
                                 "reference size)", tracking.input_size)
        if not np.isclose(tracking.sample_time, latent.sample_time):
            raise InvalidArgumentError("tracking", f"sample time {latent.sample_time}",
                                       tracking.sample_time)
        self.latent = latent
        self.tracking = tracking
        self.active = bool(active)
        self.input_size = latent.input_size
        self.reference_size = latent.reference_size
        self.measurement_size = latent.measurement_size
        self.sample_time = latent.sample_time

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> TrackingState:
        latent = self.latent.initial_state(r0, y0, u0)
        u_latent = self.latent.output(latent, r0, y0)
        tracking = self.tracking.initial_state(u_latent if u0 is None else u0, u_latent)
        return TrackingState(latent, tracking, np.zeros(self.reference_size), not self.active)

    def set_active(self, state: TrackingState, active: bool) -> TrackingState:
        """Open (active) or close (latent) the tracking loop; opening it sets ``v = 0``."""
        if active:
            return replace(state, correction=np.zeros(self.reference_size), tracking_on=False)
        return replace(state, tracking_on=True)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        return self.latent.output(state.latent, self._reference(r) + state.correction, y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> TrackingState:
        shifted = self._reference(r) + state.correction
        u_latent = self.latent.output(state.latent, shifted, y)
        latent = self.latent.update(state.latent, shifted, y, u_applied)
        if not state.tracking_on:
            return replace(state, latent=latent)
        applied = self._input(u_applied)
        correction = np.asarray(self.tracking.output(state.tracking, applied, u_latent), float)
        tracking = self.tracking.update(state.tracking, applied, u_latent, correction)
        return TrackingState(latent, tracking, correction, True)

    def info(self, state: Any) -> dict[str, Any]:
        return {"correction": np.array(state.correction, copy=True),
                "tracking": state.tracking_on}


# -- switching ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SwitcherState:
    """State of :class:`Switcher`.

    Parameters
    ----------
    states : tuple
        One state per controller.
    active : int
        Index of the controller whose output is applied at the current sample.
    sample : int
        Index ``k`` of the current sample (for the schedule).
    """

    states: tuple[Any, ...]
    active: int
    sample: int


class Switcher(Controller):
    """Several controllers, one active; the latent ones run on the applied input.

    At every sample the active controller's output is the command. Every controller, active
    or latent, is updated with the same ``(r, y, u_applied)``: this is the contract's rule,
    and a latent controller with anti-windup (back-calculation, observer-based ``M``,
    :class:`TrackingLoop`) thereby tracks the applied input and takes over without a bump.
    A latent controller that ignores ``u_applied`` (no anti-windup) drifts and bumps.

    Switches happen at scheduled times (the first sample ``t_k >= time``, as for the scenario's
    events) or on command (:meth:`switch_to`). Controllers with a ``set_active(state, bool)``
    method (e.g. :class:`TrackingLoop`) are told their role, which opens or closes their
    tracking loop (the switches of Fig 2.9).

    Parameters
    ----------
    controllers : sequence of Controller
        Same sizes and sample time.
    schedule : sequence of (time, index), optional
        Switch to controller ``index`` at ``time`` seconds.
    initial : int
        The controller active at the start.

    Examples
    --------
    >>> from constrained_control.core.controller import StaticGain
    >>> sw = Switcher([StaticGain(1.0, 0.1), StaticGain(2.0, 0.1)])
    >>> s = sw.switch_to(sw.initial_state([1.0], [0.0]), 1)
    >>> sw.info(s)["active"], sw.output(s, [1.0], [0.0])  # started at the active output
    (1, array([1.]))
    """

    def __init__(
        self,
        controllers: Sequence[Controller],
        schedule: Sequence[tuple[float, int]] = (),
        initial: int = 0,
    ) -> None:
        items = list(controllers)
        if len(items) < 1:
            raise InvalidArgumentError("controllers", "at least one controller")
        for i, ctrl in enumerate(items):
            if not isinstance(ctrl, Controller):
                raise ArgumentTypeError(f"controllers[{i}]", "a Controller", ctrl)
        first = items[0]
        expected = (first.input_size, first.reference_size, first.measurement_size)
        for i, ctrl in enumerate(items[1:], start=1):
            sizes = (ctrl.input_size, ctrl.reference_size, ctrl.measurement_size)
            if sizes != expected:
                raise DimensionError(
                    f"controllers[{i}]", f"(input, reference, measurement) sizes {expected}", sizes
                )
            if not np.isclose(ctrl.sample_time, first.sample_time):
                raise InvalidArgumentError(f"controllers[{i}]", f"sample time {first.sample_time}",
                                           ctrl.sample_time)
            if ctrl.preview != first.preview:
                raise InvalidArgumentError(f"controllers[{i}]", f"preview {first.preview}",
                                           ctrl.preview)
        self.controllers = tuple(items)
        self.input_size = first.input_size
        self.reference_size = first.reference_size
        self.measurement_size = first.measurement_size
        self.sample_time = first.sample_time
        self.preview = first.preview
        self.initial = self._index(initial, "initial")
        events = []
        for j, event in enumerate(schedule):
            if len(event) != 2:
                raise InvalidArgumentError(f"schedule[{j}]", "a pair (time, index)", event)
            time, index = float(event[0]), self._index(event[1], f"schedule[{j}] index")
            if not np.isfinite(time) or time < 0:
                raise InvalidArgumentError(f"schedule[{j}] time", "a finite time >= 0", time)
            # First sample t_k >= time (same rule as the scenario's events).
            events.append((int(np.ceil(time / self.sample_time - 1e-9)), index))
        self.schedule = tuple(sorted(events, key=lambda e: e[0]))

    def _index(self, value: Any, name: str) -> int:
        index = int(value)
        if not 0 <= index < len(self.controllers):
            raise InvalidArgumentError(name, f"an index in [0, {len(self.controllers) - 1}]",
                                       value)
        return index

    def _roles(self, states: list[Any], old: int, new: int) -> list[Any]:
        for index, active in ((old, False), (new, True)):
            setter = getattr(self.controllers[index], "set_active", None)
            if callable(setter):
                states[index] = setter(states[index], active)
        return states

    def _scheduled(self, state: SwitcherState) -> SwitcherState:
        target = state.active
        for sample, index in self.schedule:
            if sample == state.sample:
                target = index
        return self.switch_to(state, target) if target != state.active else state

    def switch_to(self, state: SwitcherState, index: int) -> SwitcherState:
        """Make controller ``index`` active from the current sample on (pure).

        Parameters
        ----------
        state : SwitcherState
            The current state.
        index : int
            The controller to activate.
        """
        new = self._index(index, "index")
        if new == state.active:
            return state
        states = self._roles(list(state.states), state.active, new)
        return SwitcherState(tuple(states), new, state.sample)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> SwitcherState:
        """Start the active controller (bumplessly from ``u0`` if given) and start every latent
        one bumplessly from the active controller's first output."""
        active = self.controllers[self.initial]
        states: list[Any] = [None] * len(self.controllers)
        states[self.initial] = active.initial_state(r0, y0, u0)
        u_active = active.output(states[self.initial], r0, y0)
        for i, ctrl in enumerate(self.controllers):
            if i != self.initial:
                states[i] = ctrl.initial_state(r0, y0, u_active)
        for i, ctrl in enumerate(self.controllers):
            setter = getattr(ctrl, "set_active", None)
            if callable(setter):
                states[i] = setter(states[i], i == self.initial)
        state = SwitcherState(tuple(states), self.initial, 0)
        return self._scheduled(state)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        index = state.active
        return self.controllers[index].output(state.states[index], r, y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> SwitcherState:
        states = tuple(
            ctrl.update(s, r, y, u_applied)
            for ctrl, s in zip(self.controllers, state.states, strict=True)
        )
        return self._scheduled(SwitcherState(states, state.active, state.sample + 1))

    def info(self, state: Any) -> dict[str, Any]:
        """The active controller's diagnostics, plus ``"active"``: the index of the controller
        whose output :meth:`output` returns next."""
        index = state.active
        return {**self.controllers[index].info(state.states[index]), "active": index}
