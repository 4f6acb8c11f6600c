"""The RST controller ``R u = T r - S y`` with the Walgama-Sternby anti-windup, and pole placement.

Polynomials are coefficient arrays, highest power first (numpy's ``polyval`` order), in ``s``
for a continuous design and in the forward shift ``q`` for a discrete one.

Anti-windup (Walgama and Sternby 1990, the "similar result" of Section 2.2.2 for an
input-output RST structure; the displayed formula is lost in the text). With an observer
polynomial ``A_o`` (monic, ``deg A_o = deg R``) the controller is run as::

    A_o u = T r - S y + (A_o - R) u_hat,    u_hat = sat(u)

which is ``R u = T r - S y`` while ``u_hat = u``. While saturated, the controller's own
dynamics are those of ``A_o`` instead of ``R`` (the unstable/integrating roots of ``R`` are
no longer excited). In the observable canonical realization of :func:`rst_to_state_space`
this is exactly the observer-based form (2.22)-(2.25) with ``M = a_o - r`` (coefficient-wise),
so ``F - M H`` has the characteristic polynomial ``A_o``. Choosing ``A_o`` as the observer
polynomial of a pole-placement design with ``T = t0 A_o`` gives Hanus's ``M = Gr Jr^-1``.

The continuous pole-placement design for the double tank (2.191)-(2.197) solves the
Diophantine equation ``A R + B S = A_o A_c`` with ``R = s R1`` (integral action) and
``T = A_c(0)/B(0) A_o``, which gives ``y = A_c(0)/A_c r`` (2.192) (DETAILS.md 1.7: the factor
``1/(alpha beta)`` of ``T`` is lost in the text).

Examples
--------
>>> import numpy as np
>>> from constrained_control.awbt.rst import double_tank_pole_placement
>>> design = double_tank_pole_placement(0.015, 0.05, [-0.2549, -0.2549],
...                                     [-0.0257 + 0.0386j, -0.0257 - 0.0386j])
>>> np.round(design.S, 4)
array([102.8896,   5.7553,   0.1863])
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.errors import DesignError, DimensionError, InvalidArgumentError
from constrained_control.core.timebase import Continuous, Discrete, Timebase, check_timebase
from constrained_control.core.validation import FloatArray, as_vector


class RSTDesign(NamedTuple):
    """The three polynomials of ``R u = T r - S y`` (highest power first)."""

    R: FloatArray
    S: FloatArray
    T: FloatArray


def _polynomial(value: Any, name: str) -> FloatArray:
    coefficients = np.trim_zeros(as_vector(value, name), "f")
    if coefficients.size == 0:
        raise InvalidArgumentError(name, "a non-zero polynomial (coefficients, highest first)")
    return coefficients


def _padded(polynomial: FloatArray, degree: int, name: str) -> FloatArray:
    if polynomial.size - 1 > degree:
        raise InvalidArgumentError(
            name, f"degree <= deg R = {degree} (a proper controller)", polynomial.size - 1
        )
    return np.concatenate([np.zeros(degree + 1 - polynomial.size), polynomial])


def _real_polynomial(roots: Any, name: str) -> FloatArray:
    values = np.atleast_1d(np.asarray(roots, dtype=complex))
    if values.ndim != 1 or values.size == 0:
        raise DimensionError(name, "(n,) with n >= 1 roots", values.shape)
    coefficients = np.poly(values)
    if np.max(np.abs(coefficients.imag)) > 1e-9 * max(1.0, np.max(np.abs(coefficients.real))):
        raise InvalidArgumentError(name, "roots closed under complex conjugation", roots)
    return np.asarray(coefficients.real, dtype=float)


def rst_to_state_space(
    R: Any, S: Any, T: Any, timebase: Timebase | None = None
) -> TwoDofController:
    """Observable canonical realization of ``R u = T r - S y`` as a :class:`TwoDofController`.

    With ``R = s^n + r1 s^(n-1) + ... + rn`` (made monic by dividing all three polynomials by
    its leading coefficient), ``S = s0 s^n + ... + sn`` and ``T = t0 s^n + ... + tn``::

        F  = [[-r1, 1, 0, ...], [-r2, 0, 1, ...], ..., [-rn, 0, ..., 0]],   H = [1, 0, ..., 0]
        Gr = [t_i - t0 r_i],  Gy = [s_i - s0 r_i],  Jr = t0,  Jy = s0

    so that ``xc' = F xc + Gr r - Gy y`` and ``u = H xc + Jr r - Jy y`` (2.20)-(2.21)
    (for ``R = s(s + r1)``: ``F = [-r1 1; 0 0]``, ``Gr = [t1 - t0 r1; t2]``, DETAILS.md 1.7).

    Parameters
    ----------
    R, S, T : array_like
        Polynomial coefficients, highest power first; ``deg S, deg T <= deg R``.
    timebase : Continuous or Discrete, optional
        Time domain of the polynomials (``s`` or the shift ``q``). Default continuous.

    Returns
    -------
    TwoDofController

    Examples
    --------
    >>> c = rst_to_state_space([1.0, 0.5, 0.0], [2.0, 1.0, 0.5], [1.0, 1.0, 0.5])
    >>> c.F
    array([[-0.5,  1. ],
           [ 0. ,  0. ]])
    >>> c.Gy[:, 0], c.Jy[0, 0]
    (array([0. , 0.5]), np.float64(2.0))
    """
    base = check_timebase(Continuous() if timebase is None else timebase)
    r_poly = _polynomial(R, "R")
    lead = r_poly[0]
    n = r_poly.size - 1
    if n == 0:
        raise InvalidArgumentError("R", "degree >= 1 (a dynamic controller)", r_poly)
    r = r_poly / lead
    s = _padded(_polynomial(S, "S"), n, "S") / lead
    t = _padded(_polynomial(T, "T"), n, "T") / lead
    F = np.zeros((n, n))
    F[:, 0] = 0.0 - r[1:]  # 0.0 - x avoids printing -0.0
    F[: n - 1, 1:] = np.eye(n - 1)
    H = np.zeros((1, n))
    H[0, 0] = 1.0
    Gr = (t[1:] - t[0] * r[1:]).reshape(n, 1)
    Gy = (s[1:] - s[0] * r[1:]).reshape(n, 1)
    return TwoDofController(F, Gr, Gy, H, [[t[0]]], [[s[0]]], base)


def rst_anti_windup_gain(R: Any, observer: Any) -> FloatArray:
    """The gain ``M`` of the Walgama-Sternby form ``A_o u = T r - S y + (A_o - R) u_hat``.

    For the realization of :func:`rst_to_state_space`, ``M = a_o - r`` coefficient-wise, so
    that ``F - M H`` has the characteristic polynomial ``A_o``.

    Parameters
    ----------
    R : array_like
        The controller denominator (made monic).
    observer : array_like
        ``A_o``, the observer polynomial, monic-normalized, of the same degree as ``R``.

    Returns
    -------
    numpy.ndarray
        ``M``, shape ``(deg R, 1)``.

    Examples
    --------
    >>> rst_anti_windup_gain([1.0, 0.5, 0.0], [1.0, 0.5098, 0.06497])
    array([[0.0098 ],
           [0.06497]])
    """
    r = _polynomial(R, "R")
    r = r / r[0]
    a = _polynomial(observer, "observer")
    a = a / a[0]
    if a.size != r.size:
        raise InvalidArgumentError("observer", f"a polynomial of degree deg R = {r.size - 1}",
                                   a.size - 1)
    return (a[1:] - r[1:]).reshape(-1, 1)


class RSTController(StateSpaceController):
    """``R u = T r - S y`` under the controller contract, with Walgama-Sternby anti-windup.

    Runs ``A_o u = T r - S y + (A_o - R) u_hat`` (see the module docstring): the realization
    of :func:`rst_to_state_space` with ``M`` from :func:`rst_anti_windup_gain`. Without an
    observer polynomial it is the plain RST controller (no anti-windup). A continuous design
    is discretized at ``sample_time`` (ZOH by default, see
    :class:`~constrained_control.awbt.statespace.StateSpaceController`); a discrete one runs
    as its difference equation. It is a linear law (``linear_law()``).

    Parameters
    ----------
    R, S, T : array_like
        Polynomials, highest power first.
    observer : array_like, optional
        ``A_o``, same degree as ``R``, stable roots. ``None``: no anti-windup.
    timebase : Continuous or Discrete
        Time domain of the polynomials. Default continuous.
    sample_time : float, optional
        Run's sample time (required for a continuous design).
    method : {"zoh", "tustin"}
        Discretization of a continuous design.

    Examples
    --------
    >>> from constrained_control.core.timebase import Discrete
    >>> ctrl = RSTController([1.0, -1.0], [0.5, -0.3], [0.2, 0.0], observer=[1.0, -0.5],
    ...                      timebase=Discrete(1.0))
    >>> s = ctrl.initial_state([1.0], [0.0])
    >>> ctrl.output(s, [1.0], [0.0])
    array([0.2])
    """

    def __init__(
        self,
        R: Any,
        S: Any,
        T: Any,
        observer: Any = None,
        timebase: Timebase | None = None,
        sample_time: float | None = None,
        method: str = "zoh",
    ) -> None:
        design = rst_to_state_space(R, S, T, timebase)
        gain = None if observer is None else rst_anti_windup_gain(R, observer)
        self.polynomials = RSTDesign(_polynomial(R, "R"), _polynomial(S, "S"), _polynomial(T, "T"))
        self.observer = None if observer is None else _polynomial(observer, "observer")
        super().__init__(design, anti_windup=gain, sample_time=sample_time, method=method)


def _integral_factor(timebase: Timebase) -> FloatArray:
    # Integral action: a root at s = 0 (continuous) or q = 1 (discrete).
    return np.array([1.0, -1.0]) if isinstance(timebase, Discrete) else np.array([1.0, 0.0])


def pole_placement_rst(
    numerator: Any,
    denominator: Any,
    observer: Any,
    control: Any,
    integral_action: bool = True,
    timebase: Timebase | None = None,
) -> RSTDesign:
    """Pole placement ``A R + B S = A_o A_c`` with ``T = A_c(1)/B(1) A_o`` ((2.191)-(2.193)).

    ``R`` is monic; with integral action ``R = s R1`` (or ``(q - 1) R1`` in discrete time).
    The degrees are the minimal ones that make the equation square: ``deg S = deg A - 1``
    (``deg A`` with integral action) and ``deg R = deg(A_o A_c) - deg A``.

    Parameters
    ----------
    numerator, denominator : array_like
        Plant ``B/A`` (``A`` is made monic), highest power first, ``deg B < deg A``.
    observer, control : array_like
        ``A_o`` and ``A_c`` as polynomials (use :func:`numpy.poly` on roots).
    integral_action : bool
        Force an integrator into ``R``.
    timebase : Continuous or Discrete, optional
        Default continuous. Sets the integrator root and the DC point (``s = 0`` or ``q = 1``).

    Returns
    -------
    RSTDesign

    Raises
    ------
    DesignError
        When ``A`` (times the integrator) and ``B`` have a common root (the Sylvester matrix
        is singular), or the requested closed-loop degree is too low for a proper controller.

    Examples
    --------
    >>> d = pole_placement_rst([1.0], [1.0, 0.0], [1.0], [1.0, 2.0], integral_action=False)
    >>> d.R, d.S, d.T
    (array([1.]), array([2.]), array([2.]))
    """
    base = check_timebase(Continuous() if timebase is None else timebase)
    B = _polynomial(numerator, "numerator")
    A = _polynomial(denominator, "denominator")
    B, A = B / A[0], A / A[0]
    n = A.size - 1
    if B.size - 1 >= n:
        raise InvalidArgumentError("numerator", f"degree < deg A = {n} (strictly proper)",
                                   B.size - 1)
    Ao = _polynomial(observer, "observer")
    Ac = _polynomial(control, "control")
    Ao, Ac = Ao / Ao[0], Ac / Ac[0]
    Acl = np.polymul(Ao, Ac)
    d = Acl.size - 1
    Ae = np.polymul(A, _integral_factor(base)) if integral_action else A
    ne = Ae.size - 1
    deg_s = ne - 1
    deg_r1 = d - ne
    deg_r = deg_r1 + (1 if integral_action else 0)
    if deg_r1 < 0 or deg_s > deg_r:
        raise DesignError(
            f"deg(A_o A_c) = {d} is too low: a proper controller needs deg(A_o A_c) >= "
            f"{2 * ne - 1}"
        )
    # Unknowns: rho_1..rho_m (R1 = q^m + rho_1 q^(m-1) + ...) and sigma_0..sigma_degS.
    columns = []
    for j in range(1, deg_r1 + 1):
        columns.append(np.polymul(Ae, np.eye(deg_r1 + 1)[j]))
    for j in range(deg_s + 1):
        columns.append(np.polymul(B, np.eye(deg_s + 1)[j]))
    matrix = np.column_stack([_padded(np.asarray(c, dtype=float), d, "column") for c in columns])
    rhs = Acl - _padded(np.polymul(Ae, np.eye(deg_r1 + 1)[0]), d, "Ae")
    system, target = matrix[1:], rhs[1:]  # the leading (monic) coefficient matches by itself
    if np.linalg.matrix_rank(system) < system.shape[1]:
        raise DesignError("A and B have a common root: the Diophantine equation has no solution")
    solution = np.linalg.solve(system, target)
    R1 = np.concatenate([[1.0], solution[:deg_r1]])
    R = np.polymul(R1, _integral_factor(base)) if integral_action else R1
    S = solution[deg_r1:]
    point = 1.0 if isinstance(base, Discrete) else 0.0
    b_dc = np.polyval(B, point)
    if b_dc == 0:
        raise DesignError("B has a root at the DC point: no unit-gain T exists")
    T = np.polyval(Ac, point) / b_dc * Ao                                    # (2.192)
    return RSTDesign(np.asarray(R, dtype=float), np.asarray(S, dtype=float),
                     np.asarray(T, dtype=float))


def double_tank_pole_placement(
    alpha: float, beta: float, observer_poles: Any, control_poles: Any
) -> RSTDesign:
    """The continuous pole-placement controller of the double tank (2.191)-(2.197).

    Plant ``G = alpha beta/(s + alpha)^2`` (2.180)-(2.181); ``R = s(s + r1)``,
    ``S = s0 s^2 + s1 s + s2``, ``T = a4/(alpha beta) A_o`` with ``A_o = s^2 + a1 s + a2``
    (observer poles) and ``A_c = s^2 + a3 s + a4`` (control poles). The Diophantine equation
    is solved numerically; it reproduces the closed forms (2.194)-(2.197).

    Parameters
    ----------
    alpha, beta : float
        Tank parameters (the thesis: 0.015 and 0.05).
    observer_poles, control_poles : array_like
        Two roots each (conjugate pairs for complex roots).

    Returns
    -------
    RSTDesign

    Examples
    --------
    >>> d = double_tank_pole_placement(0.015, 0.05, [-0.2549, -0.2549],
    ...                                [-0.0257 + 0.0386j, -0.0257 - 0.0386j])
    >>> round(float(d.R[1]), 4), np.round(d.T, 5)
    (0.5312, array([2.86727, 1.46173, 0.1863 ]))
    """
    a = float(alpha)
    b = float(beta)
    if not (np.isfinite(a) and np.isfinite(b)) or a <= 0 or b == 0:
        raise InvalidArgumentError("alpha/beta", "alpha > 0 and beta != 0", (alpha, beta))
    observer = _real_polynomial(observer_poles, "observer_poles")
    control = _real_polynomial(control_poles, "control_poles")
    if observer.size != 3 or control.size != 3:
        raise InvalidArgumentError("observer_poles/control_poles", "two roots each")
    return pole_placement_rst([a * b], np.polymul([1.0, a], [1.0, a]), observer, control)
