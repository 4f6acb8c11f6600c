"""Dynamic rescaling of a linear state feedback by a Lyapunov level (thesis 2.4.1, (2.136)-(2.153)).

A stabilizing linear feedback ``u = -L x`` of a chain of integrators (or of a lower companion
system (2.136)-(2.137)) is rescaled by a factor ``rho(x) >= 1`` with the homogeneous dilation of
weights ``(n, n-1, ..., 1)``::

    z = K(rho)^-1 x,   K(rho) = diag(rho^n, ..., rho)       (the dilation of (2.140)-(2.141))
    u = -L(rho) x                                  (2.140), (2.143); (2.169) with lambda = rho
    V(rho, x) = z' P z                                     (2.141)
    rho(x) = 1 if V(1, x) <= level, else the solution of V(rho, x) = level     (2.142), (2.149)

For the double integrator (2.138) with ``P = diag(l1, 1)`` this is the thesis's example:
``u = -(l1/rho^2) x1 - (l2/rho) x2`` (2.140), ``V = l1 x1^2/rho^4 + x2^2/rho^2`` (2.141), the
closed form (2.148) for rho, and the bound ``max|u| <= sqrt(level) (sqrt(l1) + l2)``
(2.151)-(2.152). For order n the library takes ``P`` from the Lyapunov equation
``A_cl' P + P A_cl = -Q`` of the nominal closed loop (``scipy.linalg.solve_continuous_lyapunov``),
which makes the method an add-on to any stabilizing state feedback. With rho frozen,
``z' = (1/rho) A_cl z``, so ``V`` decreases; while rho > 1 it keeps ``V = level`` and decreases
(``dV/drho = -(1/rho) z'(DP + PD) z < 0`` with ``D = diag(n, ..., 1)``, checked at design).

The level adapts to the actuator (2.150). The law is lost in the text; the reconstruction of
thesis DETAILS.md 2.1 is ``level' = -eta level |u - u_hat|`` with ``u_hat = sat(u)``: it only
decreases, only while the input saturates, and stays positive. With ``u`` held over a sample it
integrates exactly to ``level+ = level exp(-eta h |u - u_hat|)``. The lower bound (2.153)
``level >= (u_bar / (sqrt(l1) + l2))^2``, ``u_bar = min(u_max, |u_min|)``, is the level below which
the (conservative) bound already guarantees an unsaturated input.

Examples
--------
>>> import numpy as np
>>> from constrained_control.nonlinear.rescaling import double_integrator_rescaling
>>> round(double_integrator_rescaling([10.0, 0.0], level=1.0, l1=0.5), 6)  # (2.148)
2.659148
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, DesignError, InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_matrix, as_positive, as_vector
from constrained_control.nonlinear.gain_scheduling import (
    GainSchedulingController,
    closed_loop_poles,
    lower_companion,
    scaled_gain,
    scaling_exponents,
)


def double_integrator_rescaling(x: Any, level: float, l1: float) -> float:
    """Rescaling factor rho(x) of the double integrator, closed form (2.148)-(2.149).

    Parameters
    ----------
    x : array_like, shape (2,)
        State ``(x1, x2)``.
    level : float
        Lyapunov level (the right-hand side of ``V(rho, x) = level``), > 0.
    l1 : float
        Position gain of ``u = -l1 x1 - l2 x2``; ``V = l1 x1^2/rho^4 + x2^2/rho^2`` (2.141).

    Returns
    -------
    float
        1 when ``V(1, x) <= level``, else
        ``sqrt((x2^2/level + sqrt(x2^4/level^2 + 4 l1 x1^2/level)) / 2)``.

    Examples
    --------
    >>> double_integrator_rescaling([0.1, 0.1], level=1.0, l1=0.5)
    1.0
    """
    x1, x2 = as_vector(x, "x", 2)
    g = as_positive(level, "level")
    k1 = as_positive(l1, "l1")
    if k1 * x1**2 + x2**2 <= g:  # (2.149) V(1, x) <= level
        return 1.0
    # (2.148) rho^2 = (x2^2/level + sqrt(x2^4/level^2 + 4 l1 x1^2/level)) / 2
    return float(np.sqrt((x2**2 / g + np.sqrt(x2**4 / g**2 + 4.0 * k1 * x1**2 / g)) / 2.0))


def lyapunov_value(factor: float, x: Any, lyapunov_matrix: Any) -> float:
    """``V(rho, x) = z' P z`` with ``z = K(rho)^-1 x`` (2.141).

    Examples
    --------
    >>> lyapunov_value(2.0, [4.0, 2.0], np.diag([0.5, 1.0]))  # 0.5*16/16 + 4/4
    1.5
    """
    P = as_matrix(lyapunov_matrix, "lyapunov_matrix")
    state = as_vector(x, "x", P.shape[0])
    z = state / float(factor) ** scaling_exponents(state.size)
    return float(z @ P @ z)


def rescaling_factor(x: Any, level: float, lyapunov_matrix: Any) -> float:
    """Rescaling factor rho(x) >= 1 solving ``V(rho, x) = level`` (2.142), (2.149).

    ``V`` decreases strictly in rho when ``DP + PD > 0`` (``D = diag(n, ..., 1)``), so the root is
    unique; it is bracketed by ``[1, sqrt(lambda_max(P) |x|^2 / level)]`` and found by Brent's
    method on ``log rho``.

    Parameters
    ----------
    x : array_like, shape (n,)
        State (or state error).
    level : float
        Lyapunov level, > 0.
    lyapunov_matrix : array_like, shape (n, n)
        Symmetric positive definite ``P``.

    Returns
    -------
    float

    Examples
    --------
    >>> rho = rescaling_factor([10.0, 0.0], 1.0, np.diag([0.5, 1.0]))
    >>> round(rho, 6)  # the same as the closed form (2.148)
    2.659148
    """
    P = as_matrix(lyapunov_matrix, "lyapunov_matrix")
    state = as_vector(x, "x", P.shape[0])
    g = as_positive(level, "level")
    return _solve_factor(state, g, P, scaling_exponents(state.size),
                         float(np.linalg.eigvalsh(P).max()))


def _solve_factor(state: FloatArray, g: float, P: FloatArray, exponents: FloatArray,
                  largest_eigenvalue: float) -> float:
    """:func:`rescaling_factor` without validation (the controller's per-sample path)."""
    if float(state @ P @ state) <= g:
        return 1.0

    def excess(log_rho: float) -> float:
        z = state * np.exp(-exponents * log_rho)
        return float(np.log(z @ P @ z) - np.log(g))

    top = np.sqrt(max(largest_eigenvalue * float(state @ state) / g, 1.0))
    top_log = float(np.log(top)) + 1e-12
    if excess(top_log) > 0:  # numerical guard: widen until bracketed
        while excess(top_log) > 0:
            top_log = 2.0 * top_log + 1.0
    return float(np.exp(scipy.optimize.brentq(excess, 0.0, top_log, xtol=1e-14, rtol=1e-12)))


def lyapunov_matrix(gain: Any, coefficients: Any = None, weight: Any = None) -> FloatArray:
    """``P`` solving ``A_cl' P + P A_cl = -Q`` for the nominal loop ``A_cl = A - B L``.

    Parameters
    ----------
    gain : array_like, shape (n,)
        Stabilizing gain ``L``.
    coefficients : array_like, shape (n,), optional
        Companion coefficients of the plant (2.137); omitted: chain of integrators.
    weight : array_like, shape (n, n), optional
        ``Q``, symmetric positive (semi)definite; default the identity.

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Examples
    --------
    >>> P = lyapunov_matrix([0.5, 1.0], weight=np.diag([0.0, 2.0]))
    >>> np.round(P, 12)  # the thesis's V (2.141): P = diag(l1, 1)
    array([[0.5, 0. ],
           [0. , 1. ]])
    """
    L = as_vector(gain, "gain")
    n = L.size
    A, B = lower_companion(np.zeros(n) if coefficients is None else coefficients)
    if A.shape[0] != n:
        raise InvalidArgumentError(
            "coefficients", f"{n} coefficients (the length of gain)", A.shape[0]
        )
    Q = np.eye(n) if weight is None else as_matrix(weight, "weight", n, n)
    Acl = A - B @ L.reshape(1, -1)
    if np.max(np.linalg.eigvals(Acl).real) >= 0:
        raise DesignError("gain: the nominal closed loop A - B L is not stable")
    P = scipy.linalg.solve_continuous_lyapunov(Acl.T, -Q)
    return np.asarray((P + P.T) / 2.0, dtype=float)


@dataclass(frozen=True)
class RescalingState:
    """State of :class:`RescalingController`.

    Attributes
    ----------
    level : float
        The adaptive Lyapunov level (2.150), > 0.
    factor : float
        rho of the command computed at the most recent :meth:`~RescalingController.update`
        (1.0 before the first update).
    """

    level: float
    factor: float = 1.0


class RescalingController(Controller):
    """Rescaled state feedback with an adaptive Lyapunov level (2.140)-(2.153).

    The controller measures the full state (``y = x``) and regulates the error
    ``e = x - (r, 0, ..., 0)``: ``u = a_1 r - L(rho) e`` with ``rho = rho(e)`` of
    :func:`rescaling_factor` and ``L(rho)`` the pole scaling at constant damping (2.169) (for a
    chain of integrators ``L(rho) = L K(rho)^-1``, (2.140)). The level adapts by the
    reconstructed (2.150) at the controller's sample time. For a chain of integrators
    ``|u| <= sqrt(level) sum_i |l_i| sqrt((P^-1)_ii)`` ((2.151)-(2.152); for the double
    integrator with the thesis's ``P`` this is ``sqrt(level)(sqrt(l1) + l2)``); for a companion
    system with ``a != 0`` the term ``a' e`` adds to it.

    Parameters
    ----------
    gain : array_like, shape (n,)
        Nominal stabilizing gain ``L``, ``u = -L x``.
    actuator : Actuator
        Single-input actuator; its limits drive the adaptation and (2.153).
    coefficients : array_like, shape (n,), optional
        Companion coefficients (2.137); omitted: chain of integrators.
    lyapunov : array_like, shape (n, n), optional
        ``P`` of ``V = z' P z``; default :func:`lyapunov_matrix` with ``Q = I``. It must satisfy
        ``A_cl' P + P A_cl <= 0`` and ``DP + PD > 0``.
    scaling : {"poles", "feedback"}
        ``"poles"`` (default): ``L(rho)`` of (2.169), every closed-loop pole divided by rho (the
        term ``a' e`` that cancels the plant's own dynamics is not bounded);
        ``"feedback"``: ``u = a_1 r - L K(rho)^-1 e``, only the feedback is dilated, the plant
        keeps its own dynamics (for the open-loop stable family (2.136) of the thesis) and
        ``|u - a_1 r| <= sqrt(level) sum_i |l_i| sqrt((P^-1)_ii)``; its stability for rho > 1 is
        not covered by ``P`` (check it by simulation). The same for a chain (``a = 0``).
    initial_level : float
        ``level(0)`` (thesis: 2); choose it large, the law only lowers it.
    adaptation_rate : float
        ``eta >= 0`` of (2.150) (thesis: 0.5); 0 keeps the level fixed ((2.142) with level 1).
    sample_time : float
        Sample time, seconds.

    Examples
    --------
    >>> from constrained_control.core.actuator import Actuator
    >>> ctrl = RescalingController.double_integrator(0.5, 1.0, Actuator(-1.0, 1.0))
    >>> s = ctrl.initial_state([0.0], [10.0, 0.0])
    >>> ctrl.output(s, [0.0], [10.0, 0.0]).round(4)  # x2 = 0: -(l1/rho^2) x1 = -sqrt(l1 level)
    array([-1.])
    >>> round(ctrl.input_bound(2.0), 4)              # (2.152) sqrt(2) (sqrt(0.5) + 1)
    2.4142
    >>> round(ctrl.level_lower_bound(), 4)           # (2.153)
    0.3431
    """

    def __init__(
        self,
        gain: Any,
        actuator: Actuator,
        coefficients: Any = None,
        lyapunov: Any = None,
        scaling: str = "poles",
        initial_level: float = 2.0,
        adaptation_rate: float = 0.5,
        sample_time: float = 0.01,
    ) -> None:
        if not isinstance(actuator, Actuator):
            raise ArgumentTypeError("actuator", "an Actuator", actuator)
        if actuator.size != 1:
            raise InvalidArgumentError("actuator", "a single-input Actuator", actuator.size)
        self.gain = as_vector(gain, "gain")
        n = self.gain.size
        if n < 2:
            raise InvalidArgumentError("gain", "a gain of a system of order n >= 2", self.gain)
        self.coefficients = np.zeros(n) if coefficients is None else as_vector(
            coefficients, "coefficients", n
        )
        if lyapunov is None:
            P = lyapunov_matrix(self.gain, self.coefficients)
        else:
            P = as_matrix(lyapunov, "lyapunov", n, n)
            P = (P + P.T) / 2.0
        if scaling not in ("poles", "feedback"):
            raise InvalidArgumentError("scaling", "'poles' or 'feedback'", scaling)
        self.scaling = scaling
        self._check_lyapunov(P)
        self.lyapunov = P
        self._exponents = scaling_exponents(n)
        self._largest = float(np.linalg.eigvalsh(P).max())
        # one-entry cache of the last command: update() recomputes what output() just did
        self._memo: tuple[Any, tuple[float, float]] | None = None
        self.actuator = actuator
        self.initial_level = as_positive(initial_level, "initial_level")
        self.adaptation_rate = as_positive(adaptation_rate, "adaptation_rate", allow_zero=True)
        self.sample_time = as_positive(sample_time, "sample_time")
        self.input_size = 1
        self.reference_size = 1
        self.measurement_size = n

    @classmethod
    def double_integrator(
        cls, l1: float, l2: float, actuator: Actuator, **options: Any
    ) -> RescalingController:
        """The thesis's example (2.138)-(2.153): ``P = diag(l1, 1)``, ``V`` of (2.141).

        Parameters
        ----------
        l1, l2 : float
            Gains of ``u = -l1 x1 - l2 x2``, both > 0.
        actuator : Actuator
            The input limits.
        **options
            ``initial_level``, ``adaptation_rate``, ``sample_time`` of the constructor.
        """
        k1 = as_positive(l1, "l1")
        k2 = as_positive(l2, "l2")
        return cls([k1, k2], actuator, lyapunov=np.diag([k1, 1.0]), **options)

    def _check_lyapunov(self, P: FloatArray) -> None:
        if np.min(np.linalg.eigvalsh(P)) <= 0:
            raise DesignError("lyapunov: P must be positive definite")
        A, B = lower_companion(self.coefficients)
        Acl = A - B @ self.gain.reshape(1, -1)
        if np.max(np.linalg.eigvals(Acl).real) >= 0:
            raise DesignError("gain: the nominal closed loop A - B L is not stable")
        decay = Acl.T @ P + P @ Acl
        if np.max(np.linalg.eigvalsh((decay + decay.T) / 2)) > 1e-9 * np.abs(P).max():
            raise DesignError("lyapunov: A_cl' P + P A_cl must be negative semidefinite")
        D = np.diag(scaling_exponents(P.shape[0]))
        if np.min(np.linalg.eigvalsh(D @ P + P @ D)) <= 0:
            raise DesignError(
                "lyapunov: DP + PD must be positive definite (D = diag(n, ..., 1)) so that "
                "V(rho, x) decreases in rho; choose another weight Q"
            )

    # -- bounds (2.151)-(2.153) -----------------------------------------------------------------
    def _closed_loop_coefficients(self) -> FloatArray:
        if self.scaling == "feedback":
            return self.gain  # u - a_1 r = -L z
        return self.coefficients + self.gain  # u = a'e - c'z with c = a + L

    def input_bound(self, level: float) -> float:
        """The conservative bound (2.151)-(2.152): ``sqrt(level) sum_i |c_i| sqrt((P^-1)_ii)``,
        ``c = a + L``; for the thesis's double integrator ``sqrt(level)(sqrt(l1) + l2)``."""
        g = as_positive(level, "level")
        c = self._closed_loop_coefficients()
        spread = np.sqrt(np.diag(np.linalg.inv(self.lyapunov)))
        return float(np.sqrt(g) * np.sum(np.abs(c) * spread))

    def exact_input_bound(self, level: float) -> float:
        """The attained maximum ``max |c' z|`` over ``z' P z <= level``:
        ``sqrt(level c' P^-1 c)`` (Cauchy-Schwarz), never above :meth:`input_bound`."""
        g = as_positive(level, "level")
        c = self._closed_loop_coefficients()
        return float(np.sqrt(g * c @ np.linalg.solve(self.lyapunov, c)))

    def level_lower_bound(self) -> float:
        """(2.153): ``(u_bar / (input_bound(1)))^2`` with ``u_bar = min(u_max, |u_min|)``."""
        u_bar = min(float(self.actuator.u_max[0]), abs(float(self.actuator.u_min[0])))
        return float((u_bar / self.input_bound(1.0)) ** 2)

    # -- the law ----------------------------------------------------------------------------
    def _error(self, r: Any, y: Any) -> tuple[float, FloatArray]:
        reference = float(self._reference(r)[0])
        error = self._measurement(y).copy()
        error[0] -= reference
        return reference, error

    def factor(self, state: RescalingState, r: Any, y: Any) -> float:
        """rho of the command at ``(r, y)`` for the state's level (2.142), (2.149)."""
        _, error = self._error(r, y)
        return rescaling_factor(error, state.level, self.lyapunov)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> RescalingState:
        """``RescalingState(initial_level)``; a bumpless ``u0`` is not matched (static law)."""
        self._reference(r0)
        self._measurement(y0)
        return RescalingState(self.initial_level, 1.0)

    def _command(self, state: RescalingState, r: Any, y: Any) -> tuple[float, float]:
        if not isinstance(state, RescalingState):
            raise ArgumentTypeError("state", "a RescalingState", state)
        reference, error = self._error(r, y)
        key = (state.level, reference, error.tobytes())
        if self._memo is not None and self._memo[0] == key:  # update() after output()
            return self._memo[1]
        rho = _solve_factor(error, state.level, self.lyapunov, self._exponents, self._largest)
        # (2.143) u = -L(rho) e (+ a_1 r keeps the set point an equilibrium); L(rho) of (2.169)
        if self.scaling == "feedback":
            gain = scaled_gain(self.gain, rho)  # L K(rho)^-1 (2.140), plant dynamics kept
        else:
            gain = scaled_gain(self.gain, rho, self.coefficients)
        result = (float(self.coefficients[0] * reference - gain @ error), rho)
        self._memo = (key, result)
        return result

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        return np.array([self._command(state, r, y)[0]])

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> RescalingState:
        command, rho = self._command(state, r, y)
        applied = float(self._input(u_applied)[0])
        # (2.150), reconstruction DETAILS.md 2.1: level' = -eta level |u - u_hat|, exact under ZOH
        decay = self.adaptation_rate * self.sample_time * abs(command - applied)
        level = state.level * np.exp(-decay)
        return RescalingState(float(level), rho)

    def info(self, state: Any) -> dict[str, Any]:
        """``{"level": level, "rho": rho of the most recent update}``."""
        return {"level": float(state.level), "rho": float(state.factor)}

    def unconstrained(self) -> GainSchedulingController:
        """The unconstrained twin: the nominal linear law ``u = a_1 r - L e`` without rescaling
        (the response the thesis compares constrained ones with)."""
        return GainSchedulingController(
            self.gain,
            Actuator.unconstrained(1),
            self.coefficients,
            scheduling_gain=0.0,
            sample_time=self.sample_time,
        )

    def nominal_poles(self) -> np.ndarray:
        """Closed-loop poles at rho = 1."""
        return closed_loop_poles(self.gain, [1.0], self.coefficients)[0]
