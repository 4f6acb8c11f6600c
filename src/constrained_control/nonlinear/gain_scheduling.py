"""Gain scheduling of a state feedback by a scaling factor lambda (thesis 2.4.2, (2.157)-(2.169)).

The plant is a chain of integrators (2.157) or, more generally, a single-input system in lower
companion form (2.136)-(2.137)::

    x_i' = x_{i+1},  i = 1..n-1,      x_n' = -a_1 x_1 - ... - a_n x_n + u_hat,   u_hat = sat(u)

stabilized by a linear state feedback ``u = -L x`` (2.158). During saturation the closed-loop
poles are moved towards the origin by a factor ``lambda >= 1``:

* **nonlinear scaling** (the thesis's choice, Fig 2.13 left): every pole is divided by lambda,
  ``p_i(lambda) = p_i / lambda`` (2.160)-(2.161), so the damping stays constant. For the chain
  this is ``u = -L K(lambda)^-1 x`` with ``K(lambda) = diag(lambda^n, ..., lambda)``
  (2.162)-(2.164); for the companion form the gains are (2.168)-(2.169)
  ``l_i(lambda) = ((1 - lambda^(n-i+1)) a_i + l_i) / lambda^(n-i+1)``;
* **linear scaling** (Fig 2.13 right, for comparison): ``u = -(1/lambda) L x``. It is stable
  for every lambda only for n <= 2.

The scaling factor follows the law (2.165) (signs and the 1/N restored, thesis DETAILS.md 2.2)::

    lambda' =  gamma |u_hat - u|     if u > u_max + delta or u < u_min - delta
    lambda' =  0                     if |u_max - u| <= delta or |u_min - u| <= delta
    lambda' = -(lambda - 1) / N      otherwise,          lambda(0) = 1,  lambda >= 1

:class:`GainSchedulingController` integrates it at its sample time with ``u`` held over the
sample (zero-order hold): the first case is then exact as a forward step, the third as
``lambda+ = 1 + (lambda - 1) exp(-h/N)``.

Examples
--------
>>> import numpy as np
>>> from constrained_control.nonlinear.gain_scheduling import scaled_gain
>>> np.round(scaled_gain([1.0, 2.0], 2.0), 3)  # (2.162)-(2.164): l_i / lambda^(n-i+1)
array([0.25, 1.  ])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.optimize

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_positive, as_vector

Scaling = Literal["nonlinear", "linear"]
_SCALINGS = ("nonlinear", "linear")


def _check_scaling(scaling: Any) -> Scaling:
    if not isinstance(scaling, str) or scaling not in _SCALINGS:
        raise InvalidArgumentError("scaling", f"one of {_SCALINGS}", scaling)
    return "nonlinear" if scaling == "nonlinear" else "linear"


def _coefficients(coefficients: Any, size: int) -> FloatArray:
    if coefficients is None:
        return np.zeros(size)
    return as_vector(coefficients, "coefficients", size)


def lower_companion(coefficients: Any) -> tuple[FloatArray, FloatArray]:
    """Matrices ``(A, B)`` of the lower companion form (2.137).

    Parameters
    ----------
    coefficients : array_like, shape (n,)
        ``a_1, ..., a_n``: the last row of ``A`` is ``-[a_1, ..., a_n]`` and the open-loop
        characteristic polynomial is ``s^n + a_n s^(n-1) + ... + a_1``. Zeros give the chain of
        integrators (2.157).

    Returns
    -------
    A : numpy.ndarray, shape (n, n)
    B : numpy.ndarray, shape (n, 1)

    Examples
    --------
    >>> A, B = lower_companion([0.0, 0.0])  # double integrator (2.138)
    >>> A
    array([[0., 1.],
           [0., 0.]])
    >>> B.ravel()
    array([0., 1.])
    """
    a = as_vector(coefficients, "coefficients")
    n = a.size
    if n < 1:
        raise InvalidArgumentError("coefficients", "at least one coefficient", a)
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = 0.0 - a  # (2.137) last row -a_1 ... -a_n (0.0 - avoids printing -0.)
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    return A, B


def scaling_exponents(size: int) -> FloatArray:
    """Exponents ``n, n-1, ..., 1`` of ``K(lambda) = diag(lambda^n, ..., lambda)`` (2.164).

    Examples
    --------
    >>> scaling_exponents(4)
    array([4., 3., 2., 1.])
    """
    return np.arange(size, 0, -1, dtype=float)


def scaled_gain(
    gain: Any, factor: float, coefficients: Any = None, scaling: Scaling = "nonlinear"
) -> FloatArray:
    """State-feedback gain ``L(lambda)`` of the scheduled law ``u = -L(lambda) x``.

    Parameters
    ----------
    gain : array_like, shape (n,)
        Nominal gain ``L = [l_1, ..., l_n]`` (2.158), ``u = -L x``.
    factor : float
        Scaling factor ``lambda >= 1`` (``lambda = 1``: the nominal gain).
    coefficients : array_like, shape (n,), optional
        Companion coefficients ``a_1..a_n`` of the plant (2.137); omitted: chain of integrators.
    scaling : {"nonlinear", "linear"}
        ``"nonlinear"``: poles divided by lambda, (2.164) and (2.169);
        ``"linear"``: ``L / lambda``.

    Returns
    -------
    numpy.ndarray, shape (n,)

    Examples
    --------
    >>> scaled_gain([1.0, 2.0], 2.0, coefficients=[1.0, 0.0])  # (2.169)
    array([-0.5,  1. ])
    >>> scaled_gain([1.0, 2.0], 2.0, scaling="linear")
    array([0.5, 1. ])
    """
    L = as_vector(gain, "gain")
    lam = float(factor)
    if not np.isfinite(lam) or lam <= 0:
        raise InvalidArgumentError("factor", "a finite scaling factor > 0", factor)
    a = _coefficients(coefficients, L.size)
    return _scaled(L, a, lam, _check_scaling(scaling), scaling_exponents(L.size))


def _scaled(L: FloatArray, a: FloatArray, lam: float, scaling: str, exponents: FloatArray
            ) -> FloatArray:
    """:func:`scaled_gain` without validation (the controller's per-sample path)."""
    if scaling == "linear":
        return L / lam
    power = lam**exponents
    # (2.169) l_i(lambda) = ((1 - lambda^(n-i+1)) a_i + l_i) / lambda^(n-i+1); a = 0 gives (2.164)
    return ((1.0 - power) * a + L) / power


def closed_loop_poles(
    gain: Any, factors: Any, coefficients: Any = None, scaling: Scaling = "nonlinear"
) -> np.ndarray:
    """Closed-loop poles of the scheduled loop for each scaling factor (root loci of Fig 2.13).

    Parameters
    ----------
    gain : array_like, shape (n,)
        Nominal gain ``L``.
    factors : array_like, shape (m,)
        Values of lambda.
    coefficients : array_like, shape (n,), optional
        Companion coefficients of the plant; omitted: chain of integrators.
    scaling : {"nonlinear", "linear"}
        The scaling of :func:`scaled_gain`.

    Returns
    -------
    numpy.ndarray, complex, shape (m, n)
        Eigenvalues of ``A - B L(lambda)``, i.e. roots of
        ``s^n + sum_i (a_i + l_i(lambda)) s^(i-1)``, sorted by real part.

    Examples
    --------
    >>> p = closed_loop_poles([1.0, 2.0], [1.0, 2.0])  # (s + 1)^2, then poles / 2
    >>> np.round(p.real, 6)
    array([[-1. , -1. ],
           [-0.5, -0.5]])
    """
    L = as_vector(gain, "gain")
    n = L.size
    a = _coefficients(coefficients, n)
    lambdas = as_vector(factors, "factors")
    if np.any(lambdas <= 0):
        raise InvalidArgumentError("factors", "scaling factors > 0", lambdas)
    kind = _check_scaling(scaling)
    if kind == "linear":
        gains = L[None, :] / lambdas[:, None]
    else:
        power = lambdas[:, None] ** scaling_exponents(n)[None, :]
        gains = ((1.0 - power) * a[None, :] + L[None, :]) / power  # (2.169)
    # stacked closed-loop companion matrices A - B L(lambda): last row -(a + L(lambda))
    stack = np.zeros((lambdas.size, n, n))
    stack[:, :-1, 1:] = np.eye(n - 1)
    stack[:, -1, :] = -(a[None, :] + gains)
    poles = np.linalg.eigvals(stack).astype(complex)
    order = np.argsort(poles.real, axis=1, kind="stable")
    return np.take_along_axis(poles, order, axis=1)


def linear_scaling_stability_limit(
    gain: Any, coefficients: Any = None, largest_factor: float = 1e6
) -> float:
    """Smallest lambda >= 1 at which linear scaling ``u = -(1/lambda) L x`` loses stability.

    The search scans ``[1, largest_factor]`` on a geometric grid and refines the first crossing
    of the imaginary axis with Brent's method.

    Parameters
    ----------
    gain : array_like, shape (n,)
        Nominal stabilizing gain.
    coefficients : array_like, shape (n,), optional
        Companion coefficients; omitted: chain of integrators.
    largest_factor : float
        Upper end of the search.

    Returns
    -------
    float
        The limit, or ``inf`` when the loop is stable on the whole range (chains with n <= 2).

    Examples
    --------
    >>> import math
    >>> L4 = [1, 3 / math.sqrt(2), 3, 3 / math.sqrt(2)]  # (2.171)
    >>> round(linear_scaling_stability_limit(L4), 6)  # Routh: lambda > 2 is unstable
    2.0
    >>> linear_scaling_stability_limit([1.0, 1.0])
    inf
    """
    L = as_vector(gain, "gain")
    a = _coefficients(coefficients, L.size)
    top = as_positive(largest_factor, "largest_factor")

    def abscissa(lam: float) -> float:
        return float(np.max(closed_loop_poles(L, [lam], a, "linear").real))

    if abscissa(1.0) >= 0:
        raise InvalidArgumentError("gain", "a gain that stabilizes the plant (lambda = 1)", L)
    grid = np.geomspace(1.0, max(top, 1.0 + 1e-9), 4001)
    values = closed_loop_poles(L, grid, a, "linear").real.max(axis=1)
    crossing = np.flatnonzero(values >= 0)
    if crossing.size == 0:
        return float("inf")
    k = int(crossing[0])
    return float(scipy.optimize.brentq(abscissa, grid[k - 1], grid[k], xtol=1e-12))


def scaling_rate(
    command: float,
    applied: float,
    factor: float,
    lower: float,
    upper: float,
    scheduling_gain: float,
    recovery_time: float,
    deadband: float,
) -> float:
    """Right-hand side of the lambda law (2.165) (Fig 2.14).

    Parameters
    ----------
    command : float
        Controller output ``u``.
    applied : float
        Applied input ``u_hat`` (``sat(u)``, or whatever the actuator really applied). The first
        case also applies when ``|u_hat - u| > delta`` for another reason (a rate limit).
    factor : float
        Current lambda.
    lower, upper : float
        Magnitude limits ``u_min``, ``u_max``.
    scheduling_gain : float
        ``gamma >= 0``: growth rate of lambda during saturation.
    recovery_time : float
        ``N > 0``: time constant of the return of lambda to 1.
    deadband : float
        ``delta >= 0``: dead band around the limits in which lambda is frozen.

    Returns
    -------
    float
        ``d lambda / dt``.

    Examples
    --------
    >>> scaling_rate(3.0, 1.0, 1.0, -1.0, 1.0, 1.0, 10.0, 0.1)  # saturated: gamma |u_hat - u|
    2.0
    >>> scaling_rate(1.05, 1.0, 1.5, -1.0, 1.0, 1.0, 10.0, 0.1)  # dead band
    0.0
    >>> scaling_rate(0.0, 0.0, 1.5, -1.0, 1.0, 1.0, 10.0, 0.1)  # recovery: -(lambda - 1)/N
    -0.05
    """
    mismatch = abs(applied - command)
    if command > upper + deadband or command < lower - deadband or mismatch > deadband:
        # the last test extends (2.165) to rate limits and overrides; with magnitude
        # saturation only (applied = sat(command)) it is the same as the first two
        return scheduling_gain * mismatch
    if abs(upper - command) <= deadband or abs(lower - command) <= deadband:
        return 0.0
    return -(factor - 1.0) / recovery_time


class GainSchedulingController(Controller):
    """State feedback with the scaling factor lambda scheduled by the saturation (2.157)-(2.169).

    The controller measures the full state (``y = x``) and regulates ``x`` to the set point
    ``x_ref = (r, 0, ..., 0)``: ``u = a_1 r - L(lambda) (x - x_ref)``, with ``L(lambda)`` of
    :func:`scaled_gain`. The feed-forward ``a_1 r`` keeps the set point an equilibrium of the
    companion form (it is zero for a chain of integrators). The state is ``array([lambda])``,
    starting at ``lambda(0) = 1``; :meth:`update` advances it by (2.165) over one sample, using
    the limits of ``actuator`` and the applied input. With limits that are never reached lambda
    stays 1 and the controller is the linear ``u = -L x``.

    Parameters
    ----------
    gain : array_like, shape (n,)
        Nominal stabilizing gain ``L`` (2.158).
    actuator : Actuator
        The input limits (only the magnitude limits enter (2.165)).
    coefficients : array_like, shape (n,), optional
        Companion coefficients ``a_1..a_n`` of the plant (2.137); omitted: chain of integrators.
    scaling : {"nonlinear", "linear"}
        Pole scaling at constant damping (2.164)/(2.169), or ``L / lambda``.
    scheduling_gain : float
        ``gamma >= 0`` of (2.165); 0 disables the scheduling.
    recovery_time : float
        ``N > 0`` of (2.165), seconds: larger is a slower return of lambda to 1.
    deadband : float
        ``delta >= 0`` of (2.165), in input units.
    sample_time : float
        Sample time of the controller, seconds; the continuous law is integrated at it.

    Examples
    --------
    >>> import math
    >>> from constrained_control.core.actuator import Actuator
    >>> L = [1, 3 / math.sqrt(2), 3, 3 / math.sqrt(2)]              # (2.171)
    >>> ctrl = GainSchedulingController(L, Actuator(-1.0, 1.0), sample_time=0.01)
    >>> s = ctrl.initial_state([0.0], [10.0, 1.0, 0.0, 0.0])
    >>> ctrl.output(s, [0.0], [10.0, 1.0, 0.0, 0.0]).round(4)          # -L x, lambda = 1
    array([-12.1213])
    >>> s = ctrl.update(s, [0.0], [10.0, 1.0, 0.0, 0.0], [-1.0])      # saturated: lambda grows
    >>> round(ctrl.info(s)["lambda"], 6)                               # 1 + 0.01 * 1 * 11.1213
    1.111213
    """

    def __init__(
        self,
        gain: Any,
        actuator: Actuator,
        coefficients: Any = None,
        scaling: Scaling = "nonlinear",
        scheduling_gain: float = 1.0,
        recovery_time: float = 10.0,
        deadband: float = 0.1,
        sample_time: float = 0.01,
    ) -> None:
        if not isinstance(actuator, Actuator):
            raise ArgumentTypeError("actuator", "an Actuator", actuator)
        if actuator.size != 1:
            raise InvalidArgumentError("actuator", "a single-input Actuator", actuator.size)
        self.gain = as_vector(gain, "gain")
        if self.gain.size < 1:
            raise InvalidArgumentError("gain", "a gain with at least one entry", self.gain)
        self.coefficients = _coefficients(coefficients, self.gain.size)
        self.actuator = actuator
        self.scaling: Scaling = _check_scaling(scaling)
        self.scheduling_gain = as_positive(scheduling_gain, "scheduling_gain", allow_zero=True)
        self.recovery_time = as_positive(recovery_time, "recovery_time")
        self.deadband = as_positive(deadband, "deadband", allow_zero=True)
        self.sample_time = as_positive(sample_time, "sample_time")
        self.input_size = 1
        self.reference_size = 1
        self.measurement_size = self.gain.size
        self._exponents = scaling_exponents(self.gain.size)
        nominal = closed_loop_poles(self.gain, [1.0], self.coefficients)[0]
        if np.max(nominal.real) >= 0:
            raise InvalidArgumentError(
                "gain", "a gain that stabilizes the companion plant (poles in Re s < 0)", nominal
            )

    def scheduled_gain(self, factor: float) -> FloatArray:
        """``L(lambda)`` for this controller's plant and scaling (see :func:`scaled_gain`)."""
        return scaled_gain(self.gain, factor, self.coefficients, self.scaling)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FloatArray:
        """``array([1.0])``: lambda(0) = 1 (2.165). A bumpless ``u0`` cannot be matched by
        lambda >= 1 in general and is ignored."""
        self._reference(r0)
        self._measurement(y0)
        return np.ones(1)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        reference = float(self._reference(r)[0])
        error = self._measurement(y).copy()
        error[0] -= reference
        lam = float(np.asarray(state, dtype=float)[0])
        gain = _scaled(self.gain, self.coefficients, lam, self.scaling, self._exponents)
        # u = a_1 r - L(lambda) (x - x_ref), (2.164)/(2.169)
        return np.array([self.coefficients[0] * reference - gain @ error])

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> FloatArray:
        lam = float(np.asarray(state, dtype=float)[0])
        command = float(self.output(state, r, y)[0])
        applied = float(self._input(u_applied)[0])
        lower, upper = float(self.actuator.u_min[0]), float(self.actuator.u_max[0])
        rate = scaling_rate(
            command, applied, lam, lower, upper,
            self.scheduling_gain, self.recovery_time, self.deadband,
        )
        h = self.sample_time
        if rate < 0:
            # third case of (2.165), exact over the sample: lambda+ = 1 + (lambda - 1) e^(-h/N)
            lam = 1.0 + (lam - 1.0) * np.exp(-h / self.recovery_time)
        else:
            lam = lam + h * rate  # u and u_hat are held over the sample
        return np.array([max(lam, 1.0)])

    def unconstrained(self) -> GainSchedulingController:
        """The unconstrained twin: the same law with no limits, so lambda stays 1 (``u = -L x``)."""
        return GainSchedulingController(
            self.gain,
            Actuator.unconstrained(1),
            self.coefficients,
            self.scaling,
            self.scheduling_gain,
            self.recovery_time,
            self.deadband,
            self.sample_time,
        )

    def info(self, state: Any) -> dict[str, Any]:
        """``{"lambda": lambda}``: the scaling factor of the state (after the update, as the
        simulator records it: the value used at the next sample)."""
        return {"lambda": float(np.asarray(state, dtype=float)[0])}


@dataclass(frozen=True)
class StabilityVerdict:
    """Stability of a scaled loop on a grid of lambda values (Fig 2.13).

    Attributes
    ----------
    scaling : str
        ``"nonlinear"`` or ``"linear"``.
    factors : numpy.ndarray
        The lambda grid.
    abscissa : numpy.ndarray
        Largest real part of the closed-loop poles at each lambda.
    stable : bool
        True when every abscissa is negative.
    """

    scaling: str
    factors: FloatArray
    abscissa: FloatArray
    stable: bool


def stability_on_grid(
    gain: Any, factors: Any, coefficients: Any = None, scaling: Scaling = "nonlinear"
) -> StabilityVerdict:
    """Check the scheduled loop's stability at every lambda of a grid.

    Examples
    --------
    >>> import math
    >>> L4 = [1, 3 / math.sqrt(2), 3, 3 / math.sqrt(2)]
    >>> grid = np.linspace(1.0, 10.0, 91)
    >>> stability_on_grid(L4, grid).stable, stability_on_grid(L4, grid, scaling="linear").stable
    (True, False)
    """
    lambdas = as_vector(factors, "factors")
    poles = closed_loop_poles(gain, lambdas, coefficients, scaling)
    abscissa = poles.real.max(axis=1)
    return StabilityVerdict(_check_scaling(scaling), lambdas, abscissa, bool(np.all(abscissa < 0)))
