"""Linear state-space systems: a small data type, discretization, python-control interop.

Examples
--------
>>> import numpy as np
>>> from constrained_control.lti.statespace import StateSpace, discretize
>>> from constrained_control.core.timebase import Continuous
>>> integrator = StateSpace([[0.0]], [[1.0]], [[1.0]], [[0.0]], Continuous())
>>> discretize(integrator, 0.5).B
array([[0.5]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from constrained_control.core.errors import (
    ArgumentTypeError,
    InvalidArgumentError,
    TimebaseError,
)
from constrained_control.core.timebase import Continuous, Discrete, Timebase, check_timebase
from constrained_control.core.validation import FloatArray, as_matrix, as_positive


@dataclass(frozen=True, eq=False)
class StateSpace:
    """``x' = A x + B u, y = C x + D u`` (continuous) or ``x+ = A x + B u`` (discrete).

    Parameters
    ----------
    A, B, C, D : array_like
        System matrices, shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``. ``D`` may be
        ``None`` (zero).
    timebase : Continuous or Discrete
        Time domain of the system.

    Examples
    --------
    >>> sys = StateSpace([[-1.0]], [[1.0]], [[2.0]], None, Continuous())
    >>> sys.dc_gain()
    array([[2.]])
    """

    A: Any
    B: Any
    C: Any
    D: Any = None
    timebase: Timebase = Continuous()

    def __post_init__(self) -> None:
        A = as_matrix(self.A, "A")
        n = A.shape[0]
        if A.shape != (n, n):
            from constrained_control.core.errors import DimensionError

            raise DimensionError("A", "(n, n)", A.shape)
        B = as_matrix(self.B, "B", n, None) if n else np.zeros((0, np.shape(self.B)[-1]))
        C = as_matrix(self.C, "C", None, n)
        D = (
            np.zeros((C.shape[0], B.shape[1]))
            if self.D is None
            else as_matrix(self.D, "D", C.shape[0], B.shape[1])
        )
        for name, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "timebase", check_timebase(self.timebase))

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return int(self.C.shape[0])

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``."""
        return np.linalg.eigvals(self.A)

    def dc_gain(self) -> FloatArray:
        """Static gain ``D - C A^-1 B`` (continuous) or ``D + C (I - A)^-1 B`` (discrete)."""
        if self.timebase.is_discrete:
            return self.D + self.C @ np.linalg.solve(np.eye(self.n_states) - self.A, self.B)
        return self.D - self.C @ np.linalg.solve(self.A, self.B)


def as_statespace(system: Any, timebase: Timebase | None = None) -> StateSpace:
    """Convert a linear system to :class:`StateSpace`.

    Parameters
    ----------
    system : StateSpace, LinearPlant, control.StateSpace, control.TransferFunction or tuple
        A python-control system (its ``dt`` is read: 0 is continuous, a positive number a
        sample time) or a tuple ``(A, B, C, D)``.
    timebase : Continuous or Discrete, optional
        Timebase of a tuple (default continuous); when given for a python-control system
        it must agree with the system's ``dt``.

    Examples
    --------
    >>> import control
    >>> as_statespace(control.tf([1], [1, 1])).n_states
    1
    """
    if isinstance(system, StateSpace):
        if timebase is not None and timebase != system.timebase:
            raise TimebaseError("timebase", f"{system.timebase} (the system's)", timebase)
        return system
    inner = getattr(system, "system", None)  # a LinearPlant carries its StateSpace
    if isinstance(inner, StateSpace):
        return as_statespace(inner, timebase)
    if isinstance(system, tuple):
        if len(system) not in (3, 4):
            raise InvalidArgumentError("system", "a tuple (A, B, C) or (A, B, C, D)", len(system))
        A, B, C = system[:3]
        D = system[3] if len(system) == 4 else None
        return StateSpace(A, B, C, D, Continuous() if timebase is None else timebase)
    try:
        import control
    except ImportError as exc:  # pragma: no cover - control is a dependency
        raise ArgumentTypeError("system", "a StateSpace or a tuple (A, B, C, D)", system) from exc
    if isinstance(system, control.TransferFunction):
        system = control.tf2ss(system)
    if isinstance(system, control.StateSpace):
        dt = system.dt
        if dt in (None, 0, False):
            own: Timebase = Continuous()
        elif dt is True:
            raise TimebaseError("system.dt", "a numeric sample time, not True", dt)
        else:
            own = Discrete(float(dt))
        if timebase is not None and timebase != own:
            raise TimebaseError("timebase", f"{own} (the system's dt)", timebase)
        return StateSpace(system.A, system.B, system.C, system.D, own)
    raise ArgumentTypeError(
        "system", "a StateSpace, python-control StateSpace/TransferFunction or (A, B, C, D)", system
    )


def to_control(system: StateSpace) -> Any:
    """The system as a python-control ``StateSpace`` (``dt=0`` for continuous time).

    Examples
    --------
    >>> sys = StateSpace([[-1.0]], [[1.0]], [[1.0]])
    >>> to_control(sys).dt
    0
    """
    import control

    dt = system.timebase.sample_time if isinstance(system.timebase, Discrete) else 0
    return control.ss(system.A, system.B, system.C, system.D, dt)


def zoh_matrices(A: Any, B: Any, sample_time: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretization ``(Ad, Bd)`` of ``x' = A x + B u``.

    Uses the block matrix exponential ``expm([[A, B], [0, 0]] T)``.

    Examples
    --------
    >>> Ad, Bd = zoh_matrices([[0.0]], [[1.0]], 2.0)
    >>> float(Bd[0, 0])
    2.0
    """
    A = as_matrix(A, "A")
    B = as_matrix(B, "B", A.shape[0], None)
    T = as_positive(sample_time, "sample_time")
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * T
    block[:n, n:] = B * T
    exp = scipy.linalg.expm(block)
    return exp[:n, :n], exp[:n, n:]


def discretize(system: Any, sample_time: float, method: str = "zoh") -> StateSpace:
    """Discretize a continuous-time system at ``sample_time``.

    Parameters
    ----------
    system : StateSpace or python-control system
        Continuous-time system.
    sample_time : float
        Sample time, seconds.
    method : {"zoh", "tustin"}
        Zero-order hold (exact for piecewise-constant inputs) or the bilinear transform.

    Returns
    -------
    StateSpace
        Discrete-time system with ``Discrete(sample_time)``.

    Examples
    --------
    >>> sys = StateSpace([[-1.0]], [[1.0]], [[1.0]])
    >>> round(float(discretize(sys, 0.1).A[0, 0]), 6)
    0.904837
    >>> round(float(discretize(sys, 0.1, "tustin").A[0, 0]), 6)
    0.904762
    """
    sys = as_statespace(system)
    if sys.timebase.is_discrete:
        raise TimebaseError("system", "a continuous-time system", sys.timebase)
    T = as_positive(sample_time, "sample_time")
    if not isinstance(method, str):
        raise InvalidArgumentError("method", "'zoh' or 'tustin'", method)
    if method == "zoh":
        Ad, Bd = zoh_matrices(sys.A, sys.B, T)
        return StateSpace(Ad, Bd, sys.C, sys.D, Discrete(T))
    if method == "tustin":
        n = sys.n_states
        eye = np.eye(n)
        left = eye - sys.A * T / 2
        Ad = np.linalg.solve(left, eye + sys.A * T / 2)
        Bd = np.linalg.solve(left, sys.B) * T
        # Output equation of the bilinear transform (python-control / scipy convention).
        Cd = sys.C @ np.linalg.inv(left)
        Dd = sys.D + sys.C @ np.linalg.solve(left, sys.B) * T / 2
        return StateSpace(Ad, Bd, Cd, Dd, Discrete(T))
    raise InvalidArgumentError("method", "'zoh' or 'tustin'", method)
