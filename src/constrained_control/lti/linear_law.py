"""Discrete-time linear control laws with the applied input fed back.

A :class:`LinearLaw` is the normal form every linear controller of the library reduces to::

    u(k)    = H x(k) + Dr r(k) + Dy y(k)                                   (output)
    x(k+1)  = Phi x(k) + Gamma_r r(k) + Gamma_y y(k) + Gamma_u u_hat(k)     (update)

where ``u_hat`` is the input that was really applied. Observer-based anti-windup (2.22)-(2.25),
back-calculation PID and Hanus conditioning are all of this form. The simulator's batch fast
path runs many such laws at once (:mod:`constrained_control.sim.batch`).

Examples
--------
>>> import numpy as np
>>> from constrained_control.lti.linear_law import LinearLaw, LinearLawController
>>> pi = LinearLaw(Phi=[[1.0]], Gamma_r=[[0.1]], Gamma_y=[[-0.1]], Gamma_u=[[0.0]],
...                H=[[1.0]], Dr=[[2.0]], Dy=[[-2.0]])
>>> ctrl = LinearLawController(pi, sample_time=0.1)
>>> s = ctrl.initial_state([1.0], [0.0])
>>> ctrl.output(s, [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.controller import Controller
from constrained_control.core.validation import FloatArray, as_matrix, as_positive


@dataclass(frozen=True, eq=False)
class LinearLaw:
    """Matrices of a discrete linear control law (see module docstring).

    Parameters
    ----------
    Phi : array_like, shape (n, n)
    Gamma_r : array_like, shape (n, n_r)
    Gamma_y : array_like, shape (n, n_y)
    Gamma_u : array_like, shape (n, n_u)
    H : array_like, shape (n_u, n)
    Dr : array_like, shape (n_u, n_r)
    Dy : array_like, shape (n_u, n_y)
    """

    Phi: Any
    Gamma_r: Any
    Gamma_y: Any
    Gamma_u: Any
    H: Any
    Dr: Any
    Dy: Any

    def __post_init__(self) -> None:
        Phi = as_matrix(self.Phi, "Phi")
        n = Phi.shape[0]
        H = as_matrix(self.H, "H", None, n)
        nu = H.shape[0]
        Dr = as_matrix(self.Dr, "Dr", nu, None)
        Dy = as_matrix(self.Dy, "Dy", nu, None)
        values = {
            "Phi": as_matrix(Phi, "Phi", n, n),
            "Gamma_r": as_matrix(self.Gamma_r, "Gamma_r", n, Dr.shape[1]),
            "Gamma_y": as_matrix(self.Gamma_y, "Gamma_y", n, Dy.shape[1]),
            "Gamma_u": as_matrix(self.Gamma_u, "Gamma_u", n, nu),
            "H": H,
            "Dr": Dr,
            "Dy": Dy,
        }
        for name, value in values.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return int(self.Phi.shape[0])

    @property
    def input_size(self) -> int:
        """Length of ``u``."""
        return int(self.H.shape[0])

    @property
    def reference_size(self) -> int:
        """Length of ``r``."""
        return int(self.Dr.shape[1])

    @property
    def measurement_size(self) -> int:
        """Length of ``y``."""
        return int(self.Dy.shape[1])


class LinearLawController(Controller):
    """A :class:`LinearLaw` run under the controller contract.

    The state is the controller state vector ``x``. With ``u0`` given, :meth:`initial_state`
    returns the minimum-norm ``x`` with ``H x = u0 - Dr r0 - Dy y0`` (exact when ``H`` has full
    row rank): a bumpless start.

    Parameters
    ----------
    law : LinearLaw
        The control law.
    sample_time : float
        Sample time, seconds.
    """

    def __init__(self, law: LinearLaw, sample_time: float) -> None:
        self.law = law
        self.sample_time = as_positive(sample_time, "sample_time")
        self.input_size = law.input_size
        self.reference_size = law.reference_size
        self.measurement_size = law.measurement_size

    def linear_law(self) -> LinearLaw:
        """The law, for the simulator's batch fast path."""
        return self.law

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> FloatArray:
        x = np.zeros(self.law.n_states)
        if u0 is None or self.law.n_states == 0:
            return x
        L = self.law
        target = self._input(u0, "u0") - L.Dr @ self._reference(r0) - L.Dy @ self._measurement(y0)
        solution, *_ = np.linalg.lstsq(L.H, target, rcond=None)
        return np.asarray(solution, dtype=float)

    def output(self, state: Any, r: Any, y: Any) -> FloatArray:
        L = self.law
        return L.H @ state + L.Dr @ self._reference(r) + L.Dy @ self._measurement(y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> FloatArray:
        L = self.law
        applied = self._input(u_applied)
        return (
            L.Phi @ state
            + L.Gamma_r @ self._reference(r)
            + L.Gamma_y @ self._measurement(y)
            + L.Gamma_u @ applied
        )
