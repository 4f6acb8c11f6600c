"""The unified AWBT framework of Kothare et al. (1994), (2.62)-(2.68) and Table 2.2.

Every linear anti-windup and bumpless-transfer scheme of Table 2.2 feeds the mismatch between
applied and commanded input through a compensator ``R`` into the controller::

    u = C(s) [r; y] + R(s) (u_hat - u),      R = [[F, Lambda1], [H, Lambda2]]

that is, ``R(s) = H (sI - F)^-1 Lambda1 + Lambda2`` shares the controller's dynamics ``F``
and output map ``H``, and the scheme is fixed by the two constant matrices ``Lambda1``
(``nc x nu``) and ``Lambda2`` (``nu x nu``). In state-space form::

    xc' = F xc + Gr r - Gy y + Lambda1 (u_hat - u)
    u   = H xc + Jr r - Jy y + Lambda2 (u_hat - u)

The rows of Table 2.2 are (functions of this module):

========================================  ==============================  ==========
scheme                                    Lambda1                         Lambda2
========================================  ==============================  ==========
classical anti-windup, R = 1/(tau_t s)    v / (tau_t H v), F v = 0        0
Hanus conditioning                        Gr Jr^-1                        0
conditioning with cautiousness            Gr (Jr + gamma I)^-1            0
observer-based anti-windup                M                               0
Kothare et al. (1994), (K1, K2)           K1 K2^-1                        K2^-1 - I
========================================  ==============================  ==========

Kothare's own parameters: ``xc' = F xc + Gr r - Gy y + K1 (u_hat - u_c)``,
``u = K2 u_c + (I - K2) u_hat`` with ``u_c = H xc + Jr r - Jy y`` the unmodified output
(``K1 = Lambda1 (I + Lambda2)^-1``, ``K2 = (I + Lambda2)^-1``). The thesis's equations
(2.64)-(2.67) are lost in the text; this reconstruction reproduces every row of Table 2.2
(the last row reads ``[[F, K1 K2^-1], [H, K2^-1 - I]]``) and is tested against each scheme's
direct implementation.

**Sampling.** A continuous design is discretized at the run's sample time with one of two
holds (both exact zero-order holds of the continuous law; they agree as the sample time
shrinks):

* ``hold="applied"``: the saturated-mode
  form (2.23) with ``(r, y, u_hat)`` held; the saturated dynamics are the exact exponential
  of ``F - K1 H``, stable whenever ``F - K1 H`` is.
* ``hold="mismatch"`` (default, as
  :class:`~constrained_control.awbt.statespace.StateSpaceController`): the form (2.22) with
  ``(r, y, u_hat - u)`` held. With inactive limits
  the law is *exactly* the unconditioned controller, and Hanus/cautious conditioning equal
  their realizable-reference form (Fig 2.6) exactly; the saturated dynamics are
  ``Phi - Gamma_K1 H`` (needs ``sample_time`` small against ``F - K1 H``).

With ``Lambda2 != 0`` the output has an algebraic loop ``u = u_c + Lambda2 (sat(u) - u)``;
:class:`KothareController` solves it with the actuator's magnitude limits.

Examples
--------
Observer-based anti-windup in the Kothare form:

>>> import numpy as np
>>> from constrained_control.awbt.statespace import TwoDofController, StateSpaceController
>>> from constrained_control.awbt.framework import KothareController, observer_lambdas
>>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
>>> Lambda1, Lambda2 = observer_lambdas(pi, [[0.25]])
>>> kothare = KothareController(pi, Lambda1, Lambda2, sample_time=0.1)
>>> direct = StateSpaceController(pi, anti_windup=[[0.25]], sample_time=0.1)
>>> s = kothare.initial_state([1.0], [0.0])
>>> bool(np.allclose(kothare.update(s, [1.0], [0.0], [1.0]), direct.update(s, [1.0], [0.0], [1.0])))
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from constrained_control.awbt.design import cautious_gain, hanus_gain
from constrained_control.awbt.statespace import TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import (
    ArgumentTypeError,
    DesignError,
    InvalidArgumentError,
)
from constrained_control.core.timebase import Discrete
from constrained_control.core.validation import FloatArray, as_matrix, as_positive
from constrained_control.lti.linear_law import LinearLaw, LinearLawController
from constrained_control.lti.statespace import StateSpace

__all__ = [
    "HOLDS",
    "KothareController",
    "anti_windup_law",
    "cautious_lambdas",
    "classical_lambdas",
    "hanus_lambdas",
    "kothare_lambdas",
    "kothare_parameters",
    "observer_lambdas",
    "r_compensator",
]

HOLDS = ("applied", "mismatch")


def _check_controller(controller: Any) -> TwoDofController:
    if not isinstance(controller, TwoDofController):
        raise ArgumentTypeError("controller", "a TwoDofController", controller)
    return controller


def _lambdas(
    controller: TwoDofController, Lambda1: Any, Lambda2: Any
) -> tuple[FloatArray, FloatArray]:
    nc, nu = controller.n_states, controller.input_size
    L1 = np.zeros((nc, nu)) if Lambda1 is None else as_matrix(Lambda1, "Lambda1", nc, nu)
    L2 = np.zeros((nu, nu)) if Lambda2 is None else as_matrix(Lambda2, "Lambda2", nu, nu)
    return L1, L2


def kothare_parameters(
    controller: TwoDofController, Lambda1: Any, Lambda2: Any = None
) -> tuple[FloatArray, FloatArray]:
    """Kothare's ``(K1, K2)`` from the Lambdas: ``K2 = (I + Lambda2)^-1``, ``K1 = Lambda1 K2``.

    Raises
    ------
    DesignError
        ``I + Lambda2`` is singular (the algebraic loop has no unique solution).

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> kothare_parameters(pi, [[0.5]], [[1.0]])
    (array([[0.25]]), array([[0.5]]))
    """
    ctrl = _check_controller(controller)
    L1, L2 = _lambdas(ctrl, Lambda1, Lambda2)
    eye = np.eye(ctrl.input_size)
    if np.linalg.cond(eye + L2) > 1e12:
        raise DesignError("Lambda2: I + Lambda2 is singular")
    K2 = np.asarray(np.linalg.inv(eye + L2), dtype=float)
    return np.asarray(L1 @ K2, dtype=float), K2


# -- Table 2.2 ---------------------------------------------------------------------------------
def classical_lambdas(
    controller: TwoDofController, tracking_time: float
) -> tuple[FloatArray, FloatArray]:
    """Classical (back-calculation) anti-windup of a PI/PID: ``R = 1/(tau_t s)`` (2.13), Table 2.2.

    The mismatch, divided by the tracking time ``tau_t``, is integrated into the controller's
    integral action: ``Lambda1 = v / (tau_t H v)`` with ``v`` spanning the kernel of ``F``
    (the integrator), so that ``H (sI - F)^-1 Lambda1 = 1/(tau_t s)``; ``Lambda2 = 0``.

    Parameters
    ----------
    controller : TwoDofController
        A single-input controller with exactly one integrator (``F`` singular with a
        one-dimensional kernel), e.g. a PI or PID.
    tracking_time : float
        ``tau_t`` > 0, seconds.

    Raises
    ------
    DesignError
        The controller has no (or more than one) integrator, or the integrator does not reach
        the output, or it has several inputs.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> classical_lambdas(pi, 4.0)[0]
    array([[0.5]])
    """
    ctrl = _check_controller(controller)
    tau = as_positive(tracking_time, "tracking_time")
    if ctrl.input_size != 1:
        raise DesignError(
            "controller: classical anti-windup is for single-input PI/PID controllers"
        )
    F = np.asarray(ctrl.F)
    if ctrl.n_states == 0:
        raise DesignError("controller: classical anti-windup needs an integrator (nc = 0)")
    _, singular, vh = np.linalg.svd(F)
    scale = max(1.0, float(singular[0]))
    kernel = vh[singular <= 1e-10 * scale]
    if kernel.shape[0] != 1:
        raise DesignError(
            f"controller: classical anti-windup needs exactly one integrator (F has a "
            f"{kernel.shape[0]}-dimensional kernel)"
        )
    v = kernel[0]
    gain = float((ctrl.H @ v)[0])
    if abs(gain) < 1e-12 * max(1.0, float(np.linalg.norm(ctrl.H))):
        raise DesignError("controller: the integrator does not reach the output (H v = 0)")
    Lambda1 = (v / (tau * gain)).reshape(-1, 1)           # H (sI - F)^-1 Lambda1 = 1/(tau_t s)
    return Lambda1, np.zeros((1, 1))


def hanus_lambdas(controller: TwoDofController) -> tuple[FloatArray, FloatArray]:
    """Hanus conditioning: ``R = [[F, Gr Jr^-1], [H, 0]]`` (Table 2.2, (2.42)-(2.49)).

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> hanus_lambdas(pi)[0]
    array([[0.5]])
    """
    ctrl = _check_controller(controller)
    return np.array(hanus_gain(ctrl).M), np.zeros((ctrl.input_size, ctrl.input_size))


def cautious_lambdas(controller: TwoDofController, gamma: float) -> tuple[FloatArray, FloatArray]:
    """Conditioning with cautiousness: ``R = [[F, Gr (Jr + gamma I)^-1], [H, 0]]`` (Table 2.2).

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> cautious_lambdas(pi, 2.0)[0]
    array([[0.25]])
    """
    ctrl = _check_controller(controller)
    return np.array(cautious_gain(ctrl, gamma).M), np.zeros((ctrl.input_size, ctrl.input_size))


def observer_lambdas(controller: TwoDofController, M: Any) -> tuple[FloatArray, FloatArray]:
    """Observer-based anti-windup (2.22): ``R = [[F, M], [H, 0]]`` (Table 2.2).

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> observer_lambdas(pi, [[0.3]])[1]
    array([[0.]])
    """
    ctrl = _check_controller(controller)
    return np.array(ctrl.check_gain(M)), np.zeros((ctrl.input_size, ctrl.input_size))


def kothare_lambdas(
    controller: TwoDofController, K1: Any, K2: Any
) -> tuple[FloatArray, FloatArray]:
    """Kothare et al.'s ``(K1, K2)``: ``R = [[F, K1 K2^-1], [H, K2^-1 - I]]`` (Table 2.2).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    K1 : array_like, shape (nc, nu)
        Gain of ``u_hat - u_c`` into the state.
    K2 : array_like, shape (nu, nu)
        Output blend ``u = K2 u_c + (I - K2) u_hat``; nonsingular. ``K2 = I`` is observer-based
        anti-windup with ``M = K1``.

    Raises
    ------
    DesignError
        ``K2`` is singular.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> kothare_lambdas(pi, [[0.25]], [[0.5]])
    (array([[0.5]]), array([[1.]]))
    """
    ctrl = _check_controller(controller)
    nc, nu = ctrl.n_states, ctrl.input_size
    k1 = as_matrix(K1, "K1", nc, nu)
    k2 = as_matrix(K2, "K2", nu, nu)
    if np.linalg.cond(k2) > 1e12:
        raise DesignError("K2: Kothare's K2 must be nonsingular")
    inverse = np.linalg.inv(k2)
    return k1 @ inverse, inverse - np.eye(nu)


def r_compensator(controller: TwoDofController, Lambda1: Any, Lambda2: Any = None) -> StateSpace:
    """The AWBT compensator ``R = [[F, Lambda1], [H, Lambda2]]`` of Table 2.2 as a system.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> r_compensator(pi, *classical_lambdas(pi, 4.0)).B       # R = 1/(4 s)
    array([[0.5]])
    """
    ctrl = _check_controller(controller)
    L1, L2 = _lambdas(ctrl, Lambda1, Lambda2)
    return StateSpace(ctrl.F, L1, ctrl.H, L2, ctrl.timebase)


# -- the law -----------------------------------------------------------------------------------
def anti_windup_law(
    controller: TwoDofController,
    gain: Any,
    sample_time: float | None = None,
    method: str = "zoh",
    hold: str = "mismatch",
) -> LinearLaw:
    """Discrete law of ``xc' = F xc + Gr r - Gy y + gain (u_hat - u_c)``, ``u_c`` the output.

    ``u_c = H xc + Jr r - Jy y`` is the unmodified controller output. This is
    :meth:`TwoDofController.law <constrained_control.awbt.statespace.TwoDofController.law>`
    with ``gain`` as ``M``; see there for the two holds.

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    gain : array_like, shape (nc, nu)
        The gain of the mismatch between applied input and unmodified output (``M``, or
        Kothare's ``K1``).
    sample_time : float, optional
        Required for a continuous design.
    method : {"zoh", "tustin"}
        Discretization.
    hold : {"mismatch", "applied"}
        What is held over a sample (module docstring).

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> law = anti_windup_law(pi, [[0.25]], 0.1, hold="mismatch")
    >>> round(float(law.Phi[0, 0]), 6), round(float(law.Gamma_u[0, 0]), 6)
    (0.9875, 0.025)
    """
    ctrl = _check_controller(controller)
    if not isinstance(hold, str) or hold not in HOLDS:
        raise InvalidArgumentError("hold", "'applied' or 'mismatch'", hold)
    return ctrl.law(ctrl.check_gain(gain), sample_time, method, hold)


class KothareController(LinearLawController):
    """A 2-DoF controller with AWBT compensation in the Kothare et al. (1994) form (2.62)-(2.68).

    ``xc' = F xc + Gr r - Gy y + Lambda1 (u_hat - u)``, ``u = H xc + Jr r - Jy y +
    Lambda2 (u_hat - u)``: the compensator ``R = [[F, Lambda1], [H, Lambda2]]`` of Table 2.2.
    Get the Lambdas of a scheme from :func:`classical_lambdas`, :func:`hanus_lambdas`,
    :func:`cautious_lambdas`, :func:`observer_lambdas` or :func:`kothare_lambdas`.

    The state is the controller state vector. The state update is linear in
    ``(xc, r, y, u_hat)`` with gain ``K1 = Lambda1 (I + Lambda2)^-1`` (exposed through
    ``linear_law()`` for the simulator's batch fast path). With ``Lambda2 = 0`` the output is
    ``u_c = H xc + Jr r - Jy y``. With ``Lambda2 != 0`` the output is
    ``u = K2 u_c + (I - K2) sat(u)``, ``K2 = (I + Lambda2)^-1``, solved with the ``actuator``'s
    magnitude limits. The state update uses ``u_hat - u_c`` and is exact whatever the
    actuator did. For a diagonal ``0 < K2 <= I`` the command lies between ``u_c`` and the
    limit it exceeds, so the actuator applies the same input to it as to ``u_c`` (also with
    rate limits): the batch fast path, which applies the actuator to ``u_c``, gives the same
    plant response (only the recorded command differs).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    Lambda1 : array_like, shape (nc, nu), optional
        Default zero.
    Lambda2 : array_like, shape (nu, nu), optional
        Default zero.
    sample_time : float, optional
        Required for a continuous design.
    method : {"zoh", "tustin"}
        Discretization of a continuous design.
    hold : {"applied", "mismatch"}
        Hold of the discretization (module docstring).
    actuator : Actuator, optional
        Required when ``Lambda2 != 0``.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> from constrained_control.core.actuator import Actuator
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> L1, L2 = kothare_lambdas(pi, [[0.25]], [[0.5]])
    >>> c = KothareController(pi, L1, L2, sample_time=0.1, actuator=Actuator(-1, 1))
    >>> c.output(c.initial_state([2.0], [0.0]), [2.0], [0.0])      # 0.5 * 4 + 0.5 * 1
    array([2.5])
    """

    def __init__(
        self,
        controller: TwoDofController,
        Lambda1: Any = None,
        Lambda2: Any = None,
        sample_time: float | None = None,
        method: str = "zoh",
        hold: str = "mismatch",
        actuator: Actuator | None = None,
    ) -> None:
        ctrl = _check_controller(controller)
        if sample_time is None:
            if not isinstance(ctrl.timebase, Discrete):
                raise InvalidArgumentError("sample_time", "a sample time for a continuous design")
            sample_time = ctrl.timebase.sample_time
        L1, L2 = _lambdas(ctrl, Lambda1, Lambda2)
        K1, K2 = kothare_parameters(ctrl, L1, L2)
        self.design = ctrl
        self.Lambda1, self.Lambda2 = L1, L2
        self.K1, self.K2 = K1, K2
        self.hold = hold
        self.method = method
        self.has_feedthrough = bool(np.any(L2 != 0))
        if actuator is not None and not isinstance(actuator, Actuator):
            raise ArgumentTypeError("actuator", "an Actuator", actuator)
        if self.has_feedthrough:
            if actuator is None:
                raise InvalidArgumentError(
                    "actuator", "the Actuator (Lambda2 != 0 makes the output depend on sat(u))"
                )
            if actuator.size != ctrl.input_size:
                raise InvalidArgumentError("actuator", f"{ctrl.input_size} inputs", actuator.size)
        self.actuator = actuator
        law = anti_windup_law(ctrl, K1, as_positive(sample_time, "sample_time"), method, hold)
        super().__init__(law, sample_time)

    def _solve_output(self, unmodified: FloatArray) -> FloatArray:
        # u = K2 u_c + (I - K2) sat(u): fixed point on the active set of the saturation.
        if self.actuator is None:  # pragma: no cover - guarded in __init__
            raise InvalidArgumentError("actuator", "the Actuator")
        eye = np.eye(self.input_size)
        applied = self.actuator.saturate(unmodified)
        u = self.K2 @ unmodified + (eye - self.K2) @ applied
        for _ in range(4 * self.input_size + 4):
            new_applied = self.actuator.saturate(u)
            if np.array_equal(new_applied, applied):
                return u
            applied = new_applied
            u = self.K2 @ unmodified + (eye - self.K2) @ applied
        raise DesignError(
            "Lambda2: the algebraic loop u = K2 u_c + (I - K2) sat(u) did not converge"
        )

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        unmodified = super().output(state, r, y)
        if not self.has_feedthrough:
            return unmodified
        return self._solve_output(unmodified)

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FloatArray:
        # Bumpless start: with u_hat = u0 the output is u0 iff u_c = u0.
        return super().initial_state(r0, y0, u0)

    def info(self, state: Any) -> dict[str, Any]:
        return {"controller_state": np.array(state, copy=True)}
