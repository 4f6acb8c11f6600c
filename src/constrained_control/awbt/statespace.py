"""The general 2-DoF state-space controller with observer-based anti-windup (2.20)-(2.25).

The controller is ``(F, Gr, Gy, H, Jr, Jy)``::

    xc' = F xc + Gr r - Gy y + M (u_hat - u)                    (2.20), (2.22)
        = (F - M H) xc + (Gr - M Jr) r - (Gy - M Jy) y + M u_hat (2.23)
    u   = H xc + Jr r - Jy y                                     (2.21), (2.24)
    u_hat = sat(u)                                               (2.25)

``M = 0`` is the controller without anti-windup. A continuous-time design (the thesis's AWBT
designs are) is discretized at the run's sample time: the state equation of the AWBT system
(2.23), with inputs ``(r, y, u_hat)`` held over each sample, by zero-order hold (default, exact
for held inputs) or by the bilinear (Tustin) map of its ``(A, B)``; the output equation (2.24)
is kept as it is, so ``u`` depends on the applied input only through the state.
The observer-based scheme (2.19) is the special case of an observer plus state feedback,
built by :func:`observer_controller`.

Examples
--------
>>> import numpy as np
>>> from constrained_control.awbt.statespace import TwoDofController, StateSpaceController
>>> pi = TwoDofController(F=[[0.0]], Gr=[[1.0]], Gy=[[1.0]], H=[[0.5]], Jr=[[2.0]], Jy=[[2.0]])
>>> ctrl = StateSpaceController(pi, anti_windup=[[0.25]], sample_time=0.01)
>>> ctrl.output(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.errors import DimensionError, InvalidArgumentError, TimebaseError
from constrained_control.core.timebase import Continuous, Discrete, Timebase, check_timebase
from constrained_control.core.validation import FloatArray, as_matrix, as_positive
from constrained_control.lti.linear_law import LinearLaw, LinearLawController
from constrained_control.lti.statespace import StateSpace, as_statespace, discretize


@dataclass(frozen=True, eq=False)
class TwoDofController:
    """The 2-DoF linear controller ``(F, Gr, Gy, H, Jr, Jy)`` of (2.20)-(2.21).

    Parameters
    ----------
    F : array_like, shape (nc, nc)
    Gr : array_like, shape (nc, n_r)
    Gy : array_like, shape (nc, n_y)
    H : array_like, shape (n_u, nc)
    Jr : array_like, shape (n_u, n_r)
    Jy : array_like, shape (n_u, n_y)
    timebase : Continuous or Discrete
        Time domain of the design. Default continuous.

    Examples
    --------
    >>> c = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[1.0]], [[2.0]], [[2.0]])
    >>> c.n_states, c.input_size
    (1, 1)
    """

    F: Any
    Gr: Any
    Gy: Any
    H: Any
    Jr: Any
    Jy: Any
    timebase: Timebase = Continuous()

    def __post_init__(self) -> None:
        F = as_matrix(self.F, "F")
        nc = F.shape[0]
        if F.shape != (nc, nc):
            raise DimensionError("F", "(nc, nc)", F.shape)
        H = as_matrix(self.H, "H", None, nc)
        nu = H.shape[0]
        Jr = as_matrix(self.Jr, "Jr", nu, None)
        Jy = as_matrix(self.Jy, "Jy", nu, None)
        Gr = as_matrix(self.Gr, "Gr", nc, Jr.shape[1]) if nc else np.zeros((0, Jr.shape[1]))
        Gy = as_matrix(self.Gy, "Gy", nc, Jy.shape[1]) if nc else np.zeros((0, Jy.shape[1]))
        for name, value in (("F", F), ("Gr", Gr), ("Gy", Gy), ("H", H), ("Jr", Jr), ("Jy", Jy)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "timebase", check_timebase(self.timebase))

    @property
    def n_states(self) -> int:
        """Controller order ``nc``."""
        return int(self.F.shape[0])

    @property
    def input_size(self) -> int:
        """Number of plant inputs ``u``."""
        return int(self.H.shape[0])

    @property
    def reference_size(self) -> int:
        """Length of ``r``."""
        return int(self.Jr.shape[1])

    @property
    def measurement_size(self) -> int:
        """Length of ``y``."""
        return int(self.Jy.shape[1])

    def check_gain(self, M: Any, name: str = "M") -> FloatArray:
        """Return ``M`` as an ``(nc, n_u)`` array (``None`` is zero: no anti-windup).

        ``name`` is the argument named in a validation error.
        """
        if M is None:
            return np.zeros((self.n_states, self.input_size))
        return as_matrix(M, name, self.n_states, self.input_size)

    def anti_windup_matrix(self, M: Any) -> FloatArray:
        """``F - M H``, the controller dynamics while saturated (2.23), (2.189)."""
        return self.F - self.check_gain(M) @ self.H

    def closed_loop(self, plant: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Unconstrained closed loop with a plant ``(A, B, C)``: ``(Acl, Bcl, Ccl)``.

        The state is ``z = (x, xc)`` as in (2.32)-(2.35) (D of the plant must be zero)::

            Acl = [[A - B Jy C, B H], [-Gy C, F]],  Bcl = [[B Jr], [Gr]],  Ccl = [C, 0]

        Parameters
        ----------
        plant : StateSpace or python-control system
            Plant with the same timebase as the controller.
        """
        sys = as_statespace(plant)
        if type(sys.timebase) is not type(self.timebase):
            raise TimebaseError("plant", f"the controller's timebase {self.timebase}", sys.timebase)
        if np.any(sys.D != 0):
            raise InvalidArgumentError("plant", "a strictly proper plant (D = 0)")
        A, B, C = sys.A, sys.B, sys.C
        if B.shape[1] != self.input_size or C.shape[0] != self.measurement_size:
            raise DimensionError(
                "plant",
                f"{self.input_size} inputs and {self.measurement_size} outputs",
                (B.shape[1], C.shape[0]),
            )
        Acl = np.block([[A - B @ self.Jy @ C, B @ self.H], [-self.Gy @ C, self.F]])
        Bcl = np.vstack([B @ self.Jr, self.Gr])
        Ccl = np.hstack([C, np.zeros((C.shape[0], self.n_states))])
        return Acl, Bcl, Ccl

    def law(
        self,
        M: Any = None,
        sample_time: float | None = None,
        method: str = "zoh",
        hold: str = "mismatch",
    ) -> LinearLaw:
        """The discrete :class:`LinearLaw` of the controller with anti-windup gain ``M``.

        Parameters
        ----------
        M : array_like, optional
            Anti-windup gain, shape ``(nc, n_u)``. ``None``: no anti-windup.
        sample_time : float, optional
            Required for a continuous design: the sample time to discretize at.
        method : {"zoh", "tustin"}
            Discretization of a continuous design.
        hold : {"mismatch", "applied"}
            What is held over a sample when a continuous design is discretized.
            ``"mismatch"`` (default): (2.22) with ``(r, y, u_hat - u)`` held, so that with
            inactive limits (``u_hat = u``) the law is exactly the controller without
            anti-windup, whatever ``M``. ``"applied"``: (2.23) with ``(r, y, u_hat)`` held;
            then ``u`` moves within the sample while ``u_hat`` does not, and ``M`` acts
            slightly (O(sample_time)) even when nothing saturates. Both converge to the
            continuous law; for a discrete design they are the same algebra.

        Examples
        --------
        >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
        >>> law = pi.law([[0.25]], 0.1)
        >>> round(float(law.Phi[0, 0]), 6), round(float(law.Gamma_u[0, 0]), 6)
        (0.9875, 0.025)
        """
        if not isinstance(hold, str) or hold not in ("mismatch", "applied"):
            raise InvalidArgumentError("hold", "'mismatch' or 'applied'", hold)
        gain = self.check_gain(M)
        nr, ny = self.reference_size, self.measurement_size
        discrete_design = isinstance(self.timebase, Discrete)
        if isinstance(self.timebase, Discrete):
            own = self.timebase.sample_time
            if sample_time is not None and not np.isclose(sample_time, own):
                raise TimebaseError("sample_time", f"the design's sample time {own}", sample_time)
            hold = "applied"  # the same algebra in discrete time
        elif sample_time is None:
            raise InvalidArgumentError(
                "sample_time", "a sample time to discretize the continuous design at"
            )
        if hold == "applied":
            # (2.23): xc' = (F - M H) xc + (Gr - M Jr) r - (Gy - M Jy) y + M u_hat
            F = self.F - gain @ self.H
            inputs = np.hstack([self.Gr - gain @ self.Jr, -(self.Gy - gain @ self.Jy), gain])
        else:
            # (2.22): xc' = F xc + Gr r - Gy y + M (u_hat - u)
            F = self.F
            inputs = np.hstack([self.Gr, -self.Gy, gain])
        if discrete_design or self.n_states == 0:
            Phi, Gamma = F, inputs
        else:
            system = StateSpace(F, inputs, np.eye(self.n_states), None, Continuous())
            discrete = discretize(system, as_positive(sample_time, "sample_time"), method)
            Phi, Gamma = discrete.A, discrete.B
        G_r, G_y, G_u = Gamma[:, :nr], Gamma[:, nr : nr + ny], Gamma[:, nr + ny :]
        if hold == "mismatch":
            # u_hat - u = u_hat - H xc - Jr r + Jy y, folded into the law
            Phi, G_r, G_y = Phi - G_u @ self.H, G_r - G_u @ self.Jr, G_y + G_u @ self.Jy
        return LinearLaw(Phi, G_r, G_y, G_u, self.H, self.Jr, -self.Jy)


class StateSpaceController(LinearLawController):
    """The 2-DoF controller with observer-based anti-windup, under the controller contract.

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    anti_windup : array_like, optional
        The gain ``M`` of (2.22), shape ``(nc, n_u)``; ``None`` means no anti-windup. Use the
        design functions of :mod:`constrained_control.awbt.design` to choose it.
    sample_time : float
        Sample time of the run, seconds (the design's own for a discrete design).
    method : {"zoh", "tustin"}
        How a continuous design is discretized.
    hold : {"mismatch", "applied"}
        What is held over a sample (see :meth:`TwoDofController.law`); the default makes the
        controller exactly the one without anti-windup while the limits are inactive.

    Examples
    --------
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> ctrl = StateSpaceController(pi, sample_time=0.1)
    >>> s = ctrl.initial_state([0.0], [0.0], u0=[1.0])
    >>> ctrl.output(s, [0.0], [0.0])
    array([1.])
    """

    def __init__(
        self,
        controller: TwoDofController,
        anti_windup: Any = None,
        sample_time: float | None = None,
        method: str = "zoh",
        hold: str = "mismatch",
    ) -> None:
        if not isinstance(controller, TwoDofController):
            from constrained_control.core.errors import ArgumentTypeError

            raise ArgumentTypeError("controller", "a TwoDofController", controller)
        if sample_time is None:
            if not isinstance(controller.timebase, Discrete):
                raise InvalidArgumentError("sample_time", "a sample time for a continuous design")
            sample_time = controller.timebase.sample_time
        self.design = controller
        self.M = controller.check_gain(anti_windup, "anti_windup")
        self.method = method
        self.hold = hold
        law = controller.law(self.M, as_positive(sample_time, "sample_time"), method, hold)
        super().__init__(law, sample_time)

    def info(self, state: Any) -> dict[str, Any]:
        return {"controller_state": np.array(state, copy=True)}


def observer_controller(
    plant: Any, feedback_gain: Any, observer_gain: Any, reference_gain: Any = None
) -> TwoDofController:
    """Observer plus state feedback (2.19) as a :class:`TwoDofController`.

    ``x_hat' = A x_hat + B u_hat + K (y - C x_hat)``, ``u = -L x_hat + Nr r``. Feeding the
    applied input ``u_hat`` to the observer is the anti-windup: it equals the 2-DoF form with
    ``M = B`` (use ``anti_windup=observer_anti_windup_gain(plant)``).

    Parameters
    ----------
    plant : StateSpace or python-control system
        Plant ``(A, B, C)``.
    feedback_gain : array_like
        ``L``, shape ``(m, n)``.
    observer_gain : array_like
        ``K``, shape ``(n, p)``.
    reference_gain : array_like, optional
        ``Nr``, shape ``(m, n_r)``; default zero with ``n_r = p``.

    Returns
    -------
    TwoDofController
        ``F = A - K C - B L``, ``Gr = B Nr``, ``Gy = -K``, ``H = -L``, ``Jr = Nr``, ``Jy = 0``.

    Examples
    --------
    >>> c = observer_controller(([[0.0]], [[1.0]], [[1.0]]), [[1.0]], [[2.0]])
    >>> c.F
    array([[-3.]])
    """
    sys = as_statespace(plant)
    A, B, C = sys.A, sys.B, sys.C
    L = as_matrix(feedback_gain, "feedback_gain", B.shape[1], A.shape[0])
    K = as_matrix(observer_gain, "observer_gain", A.shape[0], C.shape[0])
    Nr = (
        np.zeros((B.shape[1], C.shape[0]))
        if reference_gain is None
        else as_matrix(reference_gain, "reference_gain", B.shape[1], None)
    )
    return TwoDofController(
        F=A - K @ C - B @ L,
        Gr=B @ Nr,
        Gy=-K,
        H=-L,
        Jr=Nr,
        Jy=np.zeros((B.shape[1], C.shape[0])),
        timebase=sys.timebase,
    )


def observer_anti_windup_gain(plant: Any) -> FloatArray:
    """``M = B``: the gain that makes :func:`observer_controller` feed ``u_hat`` to its observer.

    Examples
    --------
    >>> observer_anti_windup_gain(([[0.0]], [[1.0]], [[1.0]]))
    array([[1.]])
    """
    return np.array(as_statespace(plant).B, dtype=float)


def pid_controller(
    gain: float,
    integral_time: float,
    derivative_time: float,
    filter_ratio: float,
    setpoint_weight: float = 1.0,
    derivative_weight: float = 1.0,
) -> TwoDofController:
    """The continuous 2-DoF PID with derivative filter as a :class:`TwoDofController`.

    ``u = K (b r - y) + (K/Ti) int(r - y) dt + K Td s / (1 + s Td/N) (c r - y)``
    (Astrom and Rundqwist 1989; the double-tank controller of section 2.6.2). The states are
    ``xc1 = int e dt`` and the derivative-filter state ``xc2``, which gives the matrices of
    DETAILS.md 1.3 and ``F - M H`` of (2.189)::

        F  = [[0, 0], [0, -N/Td]]      H  = [K/Ti, N]
        Gr = [1, -c K N/Td]            Gy = [1, -K N/Td]
        Jr = K (b + c N)               Jy = K (1 + N)

    Parameters
    ----------
    gain : float
        ``K``.
    integral_time : float
        ``Ti`` > 0, seconds.
    derivative_time : float
        ``Td`` > 0, seconds.
    filter_ratio : float
        ``N`` > 0: the derivative filter time constant is ``Td / N``.
    setpoint_weight : float
        ``b``, the reference weight of the proportional term.
    derivative_weight : float
        ``c``, the reference weight of the derivative term (1: derivative of the error).

    Examples
    --------
    >>> pid = pid_controller(5.0, 40.0, 15.0, 5.0, setpoint_weight=0.3)
    >>> float(pid.Jr[0, 0]), float(pid.Jy[0, 0])
    (26.5, 30.0)
    """
    K = float(gain)
    Ti = as_positive(integral_time, "integral_time")
    Td = as_positive(derivative_time, "derivative_time")
    N = as_positive(filter_ratio, "filter_ratio")
    b, c = float(setpoint_weight), float(derivative_weight)
    return TwoDofController(
        F=[[0.0, 0.0], [0.0, -N / Td]],
        Gr=[[1.0], [-c * K * N / Td]],
        Gy=[[1.0], [-K * N / Td]],
        H=[[K / Ti, N]],
        Jr=[[K * (b + c * N)]],
        Jy=[[K * (1.0 + N)]],
    )
