"""The conditioning technique and its generalization to a filtered reference, (2.42)-(2.61).

Hanus conditioning (2.42)-(2.49) replaces the reference by the *realizable reference*, the one
that would have made the controller output equal the applied input::

    r_r = r + Jr^-1 (u_hat - u)                                     (2.45)
    r_r = r + (Jr + gamma I)^-1 (u_hat - u)     (with cautiousness) (2.50)

The Generalized Conditioning Technique (Walgama et al. 1992, in the state-space form of
Kothare et al. 1994) conditions a reference *filter* instead. The controller is::

    xc' = F xc - Gy y                                               (2.54)
    xf' = Ff xf + Gf r                                              (2.55)
    u   = H xc + Hf xf + Jf r - Jy y                                (2.56)

(the signs are lost in the text; they are those of (2.20)-(2.21)), and the filter is driven by
the realizable filtered reference ``r_r = r + Jf^-1 (u_hat - u)``
(2.57), which gives (2.58)-(2.61)::

    xf' = (Ff - Gf Jf^-1 Hf) xf - Gf Jf^-1 H xc + Gf Jf^-1 u_hat + Gf Jf^-1 Jy y   (2.59)

This is observer-based anti-windup (2.23) of the stacked controller with states ``(xc, xf)``
and ``M = [0; Gf Jf^-1]``, i.e. Hanus conditioning of the stacked controller (its
``Gr = [0; Gf]``, ``Jr = Jf``). :class:`GeneralizedConditioningController` runs it under the
controller contract, discretized with the mismatch held (hold ``"mismatch"``, the default,
as :class:`~constrained_control.awbt.statespace.StateSpaceController`; see
:mod:`constrained_control.awbt.framework`) or with ``u_hat`` held (``"applied"``). The first
equals driving the plain filter with the
held realizable reference: with inactive limits the controller is then exactly the
unconditioned one.

Examples
--------
A PI ``u = K (b r - y) + K/Ti int(r - y)`` in the form (2.54)-(2.56):

>>> import numpy as np
>>> from constrained_control.awbt.conditioning import (
...     ReferenceFilterController, GeneralizedConditioningController)
>>> K, Ti, b = 2.0, 1.0, 1.0
>>> pi = ReferenceFilterController(F=[[0.0]], Gy=[[-1.0]], H=[[-K / Ti]], Jy=[[K]],
...                                Ff=[[0.0]], Gf=[[1.0]], Hf=[[K / Ti]], Jf=[[K * b]])
>>> pi.conditioning_gain()
array([[0. ],
       [0.5]])
>>> ctrl = GeneralizedConditioningController(pi, sample_time=0.01)
>>> ctrl.output(ctrl.initial_state([1.0], [0.0]), [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from constrained_control.awbt.framework import anti_windup_law
from constrained_control.awbt.statespace import TwoDofController
from constrained_control.core.errors import (
    ArgumentTypeError,
    DesignError,
    DimensionError,
    InvalidArgumentError,
)
from constrained_control.core.timebase import Continuous, Discrete, Timebase, check_timebase
from constrained_control.core.validation import FloatArray, as_matrix, as_positive, as_vector
from constrained_control.lti.linear_law import LinearLawController

__all__ = [
    "GeneralizedConditioningController",
    "ReferenceFilterController",
    "realizable_reference",
]


def realizable_reference(
    Jr: Any, r: Any, u: Any, u_applied: Any, gamma: float = 0.0
) -> FloatArray:
    """The realizable reference ``r + (Jr + gamma I)^-1 (u_hat - u)`` (2.45), (2.50), (2.57).

    Parameters
    ----------
    Jr : array_like, shape (nu, nu)
        Direct gain from the (filtered) reference to the controller output (``Jr`` or ``Jf``).
    r : array_like, shape (nu,)
        The reference.
    u : array_like, shape (nu,)
        The controller output.
    u_applied : array_like, shape (nu,)
        The input that was applied.
    gamma : float
        Cautiousness ``>= 0`` (2.50); 0 is Hanus conditioning.

    Raises
    ------
    DesignError
        ``Jr + gamma I`` is not square or is singular.

    Examples
    --------
    >>> realizable_reference([[2.0]], [1.0], [2.0], [1.0])
    array([0.5])
    """
    J = as_matrix(Jr, "Jr")
    if J.shape[0] != J.shape[1]:
        raise DesignError(f"Jr: conditioning needs a square Jr, got shape {J.shape}")
    n = J.shape[0]
    value = float(gamma)
    if not np.isfinite(value) or value < 0:
        raise InvalidArgumentError("gamma", "a finite number >= 0", gamma)
    shifted = J + value * np.eye(n)
    if np.linalg.cond(shifted) > 1e12:
        raise DesignError("Jr: Jr + gamma I is singular")
    mismatch = as_vector(u_applied, "u_applied", n) - as_vector(u, "u", n)
    return as_vector(r, "r", n) + np.linalg.solve(shifted, mismatch)


@dataclass(frozen=True, eq=False)
class ReferenceFilterController:
    """The 2-DoF controller with a reference filter, (2.54)-(2.56).

    Parameters
    ----------
    F : array_like, shape (nc, nc)
    Gy : array_like, shape (nc, ny)
    H : array_like, shape (nu, nc)
    Jy : array_like, shape (nu, ny)
        Feedback part: ``xc' = F xc - Gy y``, contributing ``H xc - Jy y`` to ``u``.
    Ff : array_like, shape (nf, nf)
    Gf : array_like, shape (nf, nr)
    Hf : array_like, shape (nu, nf)
    Jf : array_like, shape (nu, nr)
        Reference filter: ``xf' = Ff xf + Gf r``, contributing ``Hf xf + Jf r`` to ``u``.
    timebase : Continuous or Discrete
        Time domain of the design (default continuous).

    Examples
    --------
    >>> c = ReferenceFilterController([[-1.0]], [[-1.0]], [[-1.0]], [[1.0]],
    ...                               [[-0.5]], [[0.5]], [[2.0]], [[1.0]])
    >>> c.two_dof().n_states
    2
    """

    F: Any
    Gy: Any
    H: Any
    Jy: Any
    Ff: Any
    Gf: Any
    Hf: Any
    Jf: Any
    timebase: Timebase = field(default_factory=Continuous)

    def __post_init__(self) -> None:
        F = as_matrix(self.F, "F") if np.size(self.F) else np.zeros((0, 0))
        nc = F.shape[0]
        if F.shape != (nc, nc):
            raise DimensionError("F", "(nc, nc)", F.shape)
        Ff = as_matrix(self.Ff, "Ff") if np.size(self.Ff) else np.zeros((0, 0))
        nf = Ff.shape[0]
        if Ff.shape != (nf, nf):
            raise DimensionError("Ff", "(nf, nf)", Ff.shape)
        Jf = as_matrix(self.Jf, "Jf")
        nu, nr = Jf.shape
        Jy = as_matrix(self.Jy, "Jy", nu, None)
        ny = Jy.shape[1]
        if nc:
            Gy = as_matrix(self.Gy, "Gy", nc, ny)
            H = as_matrix(self.H, "H", nu, nc)
        else:
            Gy, H = np.zeros((0, ny)), np.zeros((nu, 0))
        if nf:
            Gf = as_matrix(self.Gf, "Gf", nf, nr)
            Hf = as_matrix(self.Hf, "Hf", nu, nf)
        else:
            Gf, Hf = np.zeros((0, nr)), np.zeros((nu, 0))
        for name, value in (("F", F), ("Gy", Gy), ("H", H), ("Jy", Jy), ("Ff", Ff), ("Gf", Gf),
                            ("Hf", Hf), ("Jf", Jf)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "timebase", check_timebase(self.timebase))

    @property
    def input_size(self) -> int:
        """Number of plant inputs."""
        return int(self.Jf.shape[0])

    def two_dof(self) -> TwoDofController:
        """The stacked controller, states ``(xc, xf)``, as a :class:`TwoDofController`.

        ``F = diag(F, Ff)``, ``Gr = [0; Gf]``, ``Gy = [Gy; 0]``, ``H = [H, Hf]``, ``Jr = Jf``.
        """
        nc, nf = self.F.shape[0], self.Ff.shape[0]
        nr, ny = self.Jf.shape[1], self.Jy.shape[1]
        return TwoDofController(
            F=scipy.linalg.block_diag(self.F, self.Ff),
            Gr=np.vstack([np.zeros((nc, nr)), self.Gf]),
            Gy=np.vstack([self.Gy, np.zeros((nf, ny))]),
            H=np.hstack([self.H, self.Hf]),
            Jr=self.Jf,
            Jy=self.Jy,
            timebase=self.timebase,
        )

    def conditioning_gain(self) -> FloatArray:
        """``M = [0; Gf Jf^-1]``: the gain that turns (2.54)-(2.56) into (2.58)-(2.60).

        Raises
        ------
        DesignError
            ``Jf`` is not square or is singular (the filtered reference is not realizable).
        """
        Jf = self.Jf
        if Jf.shape[0] != Jf.shape[1]:
            raise DesignError(
                f"Jf: the generalized conditioning technique needs a square Jf (as many "
                f"references as inputs), got shape {Jf.shape}"
            )
        if np.linalg.matrix_rank(Jf) < Jf.shape[0] or np.linalg.cond(Jf) > 1e12:
            raise DesignError(
                "Jf: the generalized conditioning technique needs a nonsingular Jf (the direct "
                "gain of the reference filter); the realizable reference r + Jf^-1 (u_hat - u) "
                "does not exist"
            )
        nc = self.F.shape[0]
        filter_gain = np.linalg.solve(Jf.T, self.Gf.T).T                 # (2.59) Gf Jf^-1
        return np.vstack([np.zeros((nc, Jf.shape[0])), filter_gain])


class GeneralizedConditioningController(LinearLawController):
    """The Generalized Conditioning Technique (2.58)-(2.61) under the controller contract.

    Parameters
    ----------
    controller : ReferenceFilterController
        The design (2.54)-(2.56).
    sample_time : float, optional
        Sample time of the run (the design's own for a discrete design).
    method : {"zoh", "tustin"}
        Discretization of a continuous design.
    hold : {"mismatch", "applied"}
        ``"mismatch"`` (default, as
        :class:`~constrained_control.awbt.statespace.StateSpaceController`): the filter driven
        by the held realizable reference (2.57); with inactive limits this is exactly the
        unconditioned controller. ``"applied"``: zero-order hold of (2.58)-(2.60) with
        ``u_hat`` held.

    Raises
    ------
    DesignError
        ``Jf`` is singular or not square.

    Examples
    --------
    >>> c = ReferenceFilterController([[-1.0]], [[-1.0]], [[-1.0]], [[1.0]],
    ...                               [[-0.5]], [[0.5]], [[2.0]], [[1.0]])
    >>> ctrl = GeneralizedConditioningController(c, sample_time=0.1)
    >>> ctrl.M
    array([[0. ],
           [0.5]])
    """

    def __init__(
        self,
        controller: ReferenceFilterController,
        sample_time: float | None = None,
        method: str = "zoh",
        hold: str = "mismatch",
    ) -> None:
        if not isinstance(controller, ReferenceFilterController):
            raise ArgumentTypeError("controller", "a ReferenceFilterController", controller)
        if sample_time is None:
            if not isinstance(controller.timebase, Discrete):
                raise InvalidArgumentError("sample_time", "a sample time for a continuous design")
            sample_time = controller.timebase.sample_time
        self.design = controller
        self.stacked = controller.two_dof()
        self.M = controller.conditioning_gain()
        self.hold = hold
        law = anti_windup_law(
            self.stacked, self.M, as_positive(sample_time, "sample_time"), method, hold
        )
        super().__init__(law, sample_time)

    def info(self, state: Any) -> dict[str, Any]:
        nc = self.design.F.shape[0]
        values = np.asarray(state, dtype=float)
        return {"controller_state": values[:nc].copy(), "filter_state": values[nc:].copy()}
