"""Input-output process models of Table 2.4 realized in state space (2.93)-(2.98).

The general linear structure of Hansen (1996)::

    A(q^-1) y(k) = q^-d B(q^-1)/F(q^-1) u(k) + C(q^-1)/D(q^-1) e(k)              (2.93)

with monic ``A, C, D, F`` (2.94), (2.96)-(2.98), ``B = b0 + b1 q^-1 + ...`` (2.95) and
``d >= 1``. The less general models of Table 2.4 fix some polynomials to 1:

========================  ===============================================
model                     polynomials
========================  ===============================================
FIR                       A = C = D = F = 1
ARX                       C = D = F = 1
ARMAX                     D = F = 1
ARIMAX (CARIMA, GPC)      D = Delta = 1 - q^-1, F = 1
output error (OE)         A = C = D = 1
Box-Jenkins (BJ)          A = 1
========================  ===============================================

Multiplying (2.93) by ``F D`` gives one ARMAX form ``Abar y = Bbar u + Cbar e`` with
``Abar = A F D``, ``Bbar = q^-d B D``, ``Cbar = C F``, realized in observable canonical
innovations form::

    x(k+1) = Phi x(k) + Gamma u(k) + K e(k),   y(k) = H x(k) + e(k)

so the same :class:`~constrained_control.mpc.controller.PredictiveController` serves GPC-style
use: ``K`` is the one-step predictor gain of the noise model (for ARIMAX the integrated noise
gives the controller its integral action, as in GPC, Clarke et al. 1987a).

Examples
--------
>>> from constrained_control.mpc.models import arx
>>> m = arx(A=[1.0, -0.9], B=[0.5], delay=1, sample_time=1.0)
>>> m.state_space().A
array([[0.9]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.errors import DesignError, InvalidArgumentError
from constrained_control.core.timebase import Discrete
from constrained_control.core.validation import FloatArray, as_positive, as_vector
from constrained_control.lti.statespace import StateSpace


def _monic(value: Any, name: str) -> FloatArray:
    poly = as_vector(value, name)
    if poly[0] != 1.0:
        raise InvalidArgumentError(name, "a monic polynomial in q^-1 (first coefficient 1)", poly)
    return poly


@dataclass(frozen=True, eq=False)
class InputOutputModel:
    """The general model (2.93) with polynomials in ``q^-1`` (coefficient lists, lag 0 first).

    Parameters
    ----------
    A, B, C, D, F : array_like
        Polynomial coefficients; ``A, C, D, F`` monic.
    delay : int
        ``d >= 1`` (the input cannot act within the sample).
    sample_time : float
        Seconds.
    name : str
        Model family (for display).
    """

    A: Any = (1.0,)
    B: Any = (1.0,)
    C: Any = (1.0,)
    D: Any = (1.0,)
    F: Any = (1.0,)
    delay: int = 1
    sample_time: float = 1.0
    name: str = "general"

    def __post_init__(self) -> None:
        for key in ("A", "C", "D", "F"):
            object.__setattr__(self, key, _monic(getattr(self, key), key))
        object.__setattr__(self, "B", as_vector(self.B, "B"))
        if int(self.delay) != self.delay or self.delay < 1:
            raise InvalidArgumentError("delay", "an integer d >= 1 (2.93)", self.delay)
        object.__setattr__(self, "sample_time", as_positive(self.sample_time, "sample_time"))

    def armax_form(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Abar, Bbar, Cbar)`` with ``Abar = A F D``, ``Bbar = q^-d B D``, ``Cbar = C F``."""
        Abar = np.convolve(np.convolve(self.A, self.F), self.D)
        Bbar = np.concatenate([np.zeros(int(self.delay)), np.convolve(self.B, self.D)])
        Cbar = np.convolve(self.C, self.F)
        return Abar, Bbar, Cbar

    def _realization(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        Abar, Bbar, Cbar = self.armax_form()
        n = max(len(Abar), len(Bbar), len(Cbar)) - 1
        a = np.zeros(n + 1)
        b = np.zeros(n + 1)
        c = np.zeros(n + 1)
        a[: len(Abar)], b[: len(Bbar)], c[: len(Cbar)] = Abar, Bbar, Cbar
        Phi = np.zeros((n, n))
        Phi[:, 0] = -a[1:]  # observable canonical form
        Phi[: n - 1, 1:] = np.eye(n - 1)
        Gamma = (b[1:] - a[1:] * b[0]).reshape(n, 1)
        K = (c[1:] - a[1:]).reshape(n, 1)
        H = np.zeros((1, n))
        H[0, 0] = 1.0
        return Phi, Gamma, K, H

    def state_space(self) -> StateSpace:
        """The input part ``x(k+1) = Phi x + Gamma u``, ``y = H x`` (noise omitted), discrete."""
        Phi, Gamma, _, H = self._realization()
        return StateSpace(Phi, Gamma, H, None, Discrete(self.sample_time))

    def noise_gain(self) -> FloatArray:
        """``K`` of the innovations form: the one-step predictor gain of the noise model."""
        return self._realization()[2]

    def observer_gain(self) -> FloatArray:
        """The current-estimator gain ``L = Phi^-1 K`` (``PredictiveController(observer_gain=L)``).

        ``x(k|k) = x(k|k-1) + L (y - H x(k|k-1))`` followed by ``x(k+1|k) = Phi x(k|k) +
        Gamma u`` is the predictor ``x(k+1|k) = Phi x + Gamma u + K (y - H x)``.
        """
        Phi, _, K, _ = self._realization()
        try:
            gain: Any = np.linalg.solve(Phi, K)
        except np.linalg.LinAlgError as exc:
            raise DesignError("Phi is singular (A F D has a root at 0): give the gain") from exc
        return gain

    def simulate(self, u: Any, e: Any) -> FloatArray:
        """Output of the innovations-form realization for input ``u`` and noise ``e``."""
        Phi, Gamma, K, H = self._realization()
        u = np.asarray(u, float).ravel()
        e = np.asarray(e, float).ravel()
        x = np.zeros(Phi.shape[0])
        y = np.zeros(u.size)
        for k in range(u.size):
            y[k] = H[0] @ x + e[k]
            x = Phi @ x + Gamma[:, 0] * u[k] + K[:, 0] * e[k]
        return y


DELTA = (1.0, -1.0)  # the differencing operator 1 - q^-1


def fir(B: Any, delay: int = 1, sample_time: float = 1.0) -> InputOutputModel:
    """FIR model ``y = q^-d B u + e``."""
    return InputOutputModel(B=B, delay=delay, sample_time=sample_time, name="FIR")


def arx(A: Any, B: Any, delay: int = 1, sample_time: float = 1.0) -> InputOutputModel:
    """ARX model ``A y = q^-d B u + e``."""
    return InputOutputModel(A=A, B=B, delay=delay, sample_time=sample_time, name="ARX")


def armax(A: Any, B: Any, C: Any, delay: int = 1, sample_time: float = 1.0) -> InputOutputModel:
    """ARMAX model ``A y = q^-d B u + C e``."""
    return InputOutputModel(A=A, B=B, C=C, delay=delay, sample_time=sample_time, name="ARMAX")


def arimax(A: Any, B: Any, C: Any = (1.0,), delay: int = 1,
           sample_time: float = 1.0) -> InputOutputModel:
    """ARIMAX (CARIMA) model ``A y = q^-d B u + C/Delta e``, the model of GPC.

    Examples
    --------
    >>> m = arimax([1.0, -0.9], [0.5])
    >>> sorted(np.round(np.linalg.eigvals(m.state_space().A).real, 6))
    [np.float64(0.9), np.float64(1.0)]
    """
    return InputOutputModel(A=A, B=B, C=C, D=DELTA, delay=delay, sample_time=sample_time,
                            name="ARIMAX")


def output_error(B: Any, F: Any, delay: int = 1, sample_time: float = 1.0) -> InputOutputModel:
    """Output-error model ``y = q^-d B/F u + e``."""
    return InputOutputModel(B=B, F=F, delay=delay, sample_time=sample_time, name="OE")


def box_jenkins(B: Any, F: Any, C: Any, D: Any, delay: int = 1,
                sample_time: float = 1.0) -> InputOutputModel:
    """Box-Jenkins model ``y = q^-d B/F u + C/D e``."""
    return InputOutputModel(B=B, C=C, D=D, F=F, delay=delay, sample_time=sample_time,
                            name="Box-Jenkins")
