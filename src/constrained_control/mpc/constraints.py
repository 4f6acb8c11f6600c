"""Constraints of the predictive controller as linear rows of the QP (2.122)-(2.134).

Every constraint is a pure description that turns into rows ``lower <= A V + K p <= upper``
once the problem knows its predictions: ``V`` is the vector of free moves and ``p`` the
parameter vector of the current sample (state, previous input, reference preview; see
:class:`HorizonMaps`). The rows reproduce the thesis's matrices:

* magnitude (2.123)-(2.124): ``u_min <= u(k+i) <= u_max``, ``i = 0..Nu``;
* rate (2.125)-(2.127): ``du_min Ts <= u(k+i) - u(k+i-1) <= du_max Ts``, the first row using
  ``u(k-1)``; the limits of the :class:`~constrained_control.core.actuator.Actuator` are per
  second and are multiplied by the sample time here, nowhere else;
* output/state (2.128)-(2.129): ``z_min <= Cz x(k+j) <= z_max``, ``j = 1..N2``;
* combined ``P U <= q`` (2.130)-(2.131), per stage (a
  :class:`~constrained_control.core.polytope.Polytope` on each ``u(k+i)``) or on the stacked moves;
* overshoot and undershoot shaping (2.132)-(2.134): ``Cz x(k+j) <= k1 r``, ``Cz x(k+j) >= k2 r``.

Output constraints may be soft: a slack ``s >= 0`` per constrained component (shared along the
horizon, so it measures the largest violation) relaxes the rows, and the cost gains
``rho1 s + rho2 s^2`` (an exact L1 penalty plus a quadratic one). Input constraints are always
hard: they are the actuator's physical limits.

Examples
--------
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.mpc.constraints import InputLimits, OutputLimits
>>> InputLimits(Actuator(0.0, 1.0, rate_upper=1 / 3)).actuator.du_max
array([0.33333333])
>>> OutputLimits(upper=1.0, soft=True).soft
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import ArgumentTypeError, DimensionError, InvalidArgumentError
from constrained_control.core.polytope import Polytope
from constrained_control.core.validation import FloatArray, as_matrix, as_positive


@dataclass(frozen=True, eq=False)
class HorizonMaps:
    """Affine maps ``signal = A V + K p`` of the predicted signals, built by the problem.

    Attributes
    ----------
    n_moves, n_parameters : int
        Lengths of ``V`` and ``p``.
    n_inputs, n_outputs, n_plant : int
        Plant sizes ``m``, ``p`` and ``n``.
    horizon, control_horizon : int
        ``N2`` and ``Nu``.
    sample_time : float
        ``Ts``, seconds.
    input_A, input_K : numpy.ndarray
        ``u(k+i)``, ``i = 0..Nu``, stacked, ``(Nu + 1) m`` rows.
    rate_A, rate_K : numpy.ndarray
        ``Delta u(k+i) = u(k+i) - u(k+i-1)``, ``i = 0..Nu``.
    state_A, state_K : numpy.ndarray
        Plant states ``x(k+j)``, ``j = 1..N2``, ``N2 n`` rows.
    output_matrix : numpy.ndarray
        ``C`` of the plant model, ``(p, n)``.
    reference_K : numpy.ndarray
        ``r(k+j)``, ``j = 1..N2`` (``A`` is zero), ``N2 p`` rows.
    current_reference_K : numpy.ndarray
        ``r(k)`` repeated ``N2`` times, ``N2 p`` rows.
    """

    n_moves: int
    n_parameters: int
    n_inputs: int
    n_outputs: int
    n_plant: int
    horizon: int
    control_horizon: int
    sample_time: float
    input_A: FloatArray
    input_K: FloatArray
    rate_A: FloatArray
    rate_K: FloatArray
    state_A: FloatArray
    state_K: FloatArray
    output_matrix: FloatArray
    reference_K: FloatArray
    current_reference_K: FloatArray


@dataclass(frozen=True, eq=False)
class Rows:
    """A block of constraint rows ``lower <= A V + K p <= upper``.

    Attributes
    ----------
    name : str
        Which constraint produced them (``"magnitude"``, ``"rate"``, ``"output"``, ...).
    A, K : numpy.ndarray
        Shapes ``(r, n_moves)`` and ``(r, n_parameters)``.
    lower, upper : numpy.ndarray
        Shape ``(r,)``; ``-inf`` / ``inf`` where one side is free.
    stage : numpy.ndarray
        Horizon stage of each row (used to shift a warm-start active set).
    channel : numpy.ndarray
        Constrained component of each row; rows of one soft channel share a slack.
    soft : SoftPenalty or None
        Penalty of the slack when the rows are soft.
    kind : str
        ``"input"`` (hard, the actuator's), ``"output"`` (may be softened) or ``"combined"``.
    """

    name: str
    A: FloatArray
    K: FloatArray
    lower: FloatArray
    upper: FloatArray
    stage: np.ndarray
    channel: np.ndarray
    soft: SoftPenalty | None = None
    kind: str = "input"


@dataclass(frozen=True)
class SoftPenalty:
    """Penalty ``linear * s + quadratic * s^2`` on the slack ``s >= 0`` of a soft constraint.

    Parameters
    ----------
    linear : float
        ``rho1``: the exact-penalty weight; the soft problem has the hard solution whenever the
        hard problem is feasible and ``rho1`` exceeds the sum of the constraint's multipliers.
    quadratic : float
        ``rho2 > 0`` keeps the QP strictly convex in the slack.

    Examples
    --------
    >>> SoftPenalty().linear
    100000.0
    """

    linear: float = 1e5
    quadratic: float = 1.0

    def __post_init__(self) -> None:
        as_positive(self.linear, "linear", allow_zero=True)
        as_positive(self.quadratic, "quadratic")


def _bounds(value: Any, name: str, size: int, default: float) -> FloatArray:
    if value is None:
        return np.full(size, default)
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,):
        raise DimensionError(name, f"({size},)", array.shape)
    if np.any(np.isnan(array)):
        raise InvalidArgumentError(name, "numbers or +-inf, not NaN")
    return array


def _stage_rows(count: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    stage = np.repeat(np.arange(count), width)
    channel = np.tile(np.arange(width), count)
    return stage, channel


@dataclass(frozen=True, eq=False)
class InputLimits:
    """Magnitude (2.123)-(2.124) and rate (2.125)-(2.127) limits from an :class:`Actuator`.

    Parameters
    ----------
    actuator : Actuator
        The actuator the loop runs through; its rate limits are per second.

    Examples
    --------
    >>> from constrained_control.core.actuator import Actuator
    >>> limits = InputLimits(Actuator(0.0, 1.0, rate_upper=1 / 3))
    >>> limits.rate_per_sample(3.0)
    (array([-1.]), array([1.]))
    """

    actuator: Actuator

    def __post_init__(self) -> None:
        if not isinstance(self.actuator, Actuator):
            raise ArgumentTypeError("actuator", "an Actuator", self.actuator)

    def rate_per_sample(self, sample_time: float) -> tuple[FloatArray, FloatArray]:
        """Rate limits on ``Delta u`` per sample: the per-second limits times ``sample_time``."""
        return self.actuator.du_min * sample_time, self.actuator.du_max * sample_time

    def rows(self, maps: HorizonMaps) -> list[Rows]:
        """The magnitude and rate rows over the control horizon."""
        if self.actuator.size != maps.n_inputs:
            raise DimensionError("actuator", f"{maps.n_inputs} inputs", self.actuator.size)
        moves = maps.control_horizon + 1
        stage, channel = _stage_rows(moves, maps.n_inputs)
        out = []
        if self.actuator.has_magnitude_limit:
            out.append(
                Rows(
                    "magnitude",
                    maps.input_A,
                    maps.input_K,
                    np.tile(self.actuator.u_min, moves),  # (2.124) q_m
                    np.tile(self.actuator.u_max, moves),
                    stage,
                    channel,
                )
            )
        if self.actuator.has_rate_limit:
            low, high = self.rate_per_sample(maps.sample_time)
            out.append(
                Rows(
                    "rate",
                    maps.rate_A,  # (2.126) lower bidiagonal P_r', u(k-1) in K
                    maps.rate_K,
                    np.tile(low, moves),
                    np.tile(high, moves),
                    stage,
                    channel,
                )
            )
        return out


def _state_selection(matrix: Any, maps: HorizonMaps) -> FloatArray:
    Cz = maps.output_matrix if matrix is None else as_matrix(matrix, "matrix", None, maps.n_plant)
    return np.asarray(Cz)


def _stack_state(Cz: FloatArray, maps: HorizonMaps) -> tuple[FloatArray, FloatArray]:
    # (2.129) I Cz Gu and I Cz F: Cz applied to every predicted plant state
    n, N2 = maps.n_plant, maps.horizon
    A = maps.state_A.reshape(N2, n, -1)
    K = maps.state_K.reshape(N2, n, -1)
    rows = Cz.shape[0]
    return (
        np.einsum("zn,jnv->jzv", Cz, A).reshape(N2 * rows, -1),
        np.einsum("zn,jnp->jzp", Cz, K).reshape(N2 * rows, -1),
    )


@dataclass(frozen=True, eq=False)
class OutputLimits:
    """Output or state limits ``lower <= z(k+j) = Cz x(k+j) <= upper``, ``j = 1..N2`` (2.128).

    Parameters
    ----------
    lower, upper : array_like, optional
        Limits on ``z`` (scalars broadcast); ``None`` leaves that side free.
    matrix : array_like, optional
        ``Cz``, shape ``(nz, n)`` on the plant state; default the model's ``C`` (the outputs).
    soft : bool
        Soften the rows with one slack per component of ``z`` (exact L1 plus quadratic penalty).
    penalty : SoftPenalty
        Slack weights.

    Examples
    --------
    >>> OutputLimits(lower=0.0, upper=2.0).soft
    False
    """

    lower: Any = None
    upper: Any = None
    matrix: Any = None
    soft: bool = False
    penalty: SoftPenalty = field(default_factory=SoftPenalty)

    def rows(self, maps: HorizonMaps) -> list[Rows]:
        """The output rows over ``j = 1..N2``."""
        Cz = _state_selection(self.matrix, maps)
        nz = Cz.shape[0]
        A, K = _stack_state(Cz, maps)
        lower = np.tile(_bounds(self.lower, "lower", nz, -np.inf), maps.horizon)
        upper = np.tile(_bounds(self.upper, "upper", nz, np.inf), maps.horizon)
        stage, channel = _stage_rows(maps.horizon, nz)
        penalty = self.penalty if self.soft else None
        return [Rows("output", A, K, lower, upper, stage, channel, penalty, "output")]


@dataclass(frozen=True, eq=False)
class ReferenceShaping:
    """Overshoot (2.132)-(2.133) and undershoot (2.134) constraints relative to the reference.

    ``Cz x(k+j) <= k1 r`` and ``Cz x(k+j) >= k2 r`` for ``j = 1..N2``, with ``k1 >= 1`` and
    ``k2 <= 1``.

    Parameters
    ----------
    overshoot : float, optional
        ``k1``; ``1`` forbids any overshoot. ``None``: no upper constraint.
    undershoot : float, optional
        ``k2``; ``None``: no lower constraint.
    matrix : array_like, optional
        ``Cz`` (one row per reference component); default the model's ``C``.
    reference : {"previewed", "current"}
        ``"current"`` compares with ``r(k)`` as (2.132) is written; ``"previewed"`` with
        ``r(k+j)``, the reference known ahead (identical without preview). Default previewed.
    soft : bool
        Soften with one slack per component.
    penalty : SoftPenalty
        Slack weights.

    Examples
    --------
    >>> ReferenceShaping(overshoot=1.0).overshoot
    1.0
    """

    overshoot: float | None = None
    undershoot: float | None = None
    matrix: Any = None
    reference: str = "previewed"
    soft: bool = False
    penalty: SoftPenalty = field(default_factory=SoftPenalty)

    def __post_init__(self) -> None:
        if self.overshoot is None and self.undershoot is None:
            raise InvalidArgumentError("overshoot/undershoot", "at least one of k1, k2")
        if self.overshoot is not None and self.overshoot < 1:
            raise InvalidArgumentError("overshoot", "k1 >= 1 (2.132)", self.overshoot)
        if self.undershoot is not None and self.undershoot > 1:
            raise InvalidArgumentError("undershoot", "k2 <= 1 (2.134)", self.undershoot)
        if self.reference not in ("previewed", "current"):
            raise InvalidArgumentError("reference", "'previewed' or 'current'", self.reference)

    def rows(self, maps: HorizonMaps) -> list[Rows]:
        """Rows ``Cz x - k1 r <= 0`` and ``Cz x - k2 r >= 0``."""
        Cz = _state_selection(self.matrix, maps)
        if Cz.shape[0] != maps.n_outputs:
            raise DimensionError("matrix", f"({maps.n_outputs}, {maps.n_plant})", Cz.shape)
        A, K = _stack_state(Cz, maps)
        R = maps.reference_K if self.reference == "previewed" else maps.current_reference_K
        stage, channel = _stage_rows(maps.horizon, maps.n_outputs)
        size = A.shape[0]
        penalty = self.penalty if self.soft else None
        out = []
        if self.overshoot is not None:
            # (2.133) Cz x(k+j) - k1 r <= 0
            out.append(Rows("overshoot", A, K - self.overshoot * R, np.full(size, -np.inf),
                            np.zeros(size), stage, channel, penalty, "output"))
        if self.undershoot is not None:
            # (2.134) Cz x(k+j) - k2 r >= 0
            out.append(Rows("undershoot", A, K - self.undershoot * R, np.zeros(size),
                            np.full(size, np.inf), stage, channel, penalty, "output"))
        return out


@dataclass(frozen=True, eq=False)
class CombinedInputConstraint:
    """A combined input constraint ``P U <= q`` (2.130)-(2.131).

    Parameters
    ----------
    polytope : Polytope
        With ``per_stage=True`` a set ``{u : P u <= q}`` imposed on every ``u(k+i)``,
        ``i = 0..Nu`` (e.g. the robot's wheel-velocity polytope (4.31)); otherwise ``P`` acts
        on the stacked moves ``Uu = [u(k); ...; u(k+Nu)]``.
    per_stage : bool
        See above.

    Examples
    --------
    >>> from constrained_control.core.polytope import Polytope
    >>> CombinedInputConstraint(Polytope.from_box([-1], [1])).per_stage
    True
    """

    polytope: Polytope
    per_stage: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.polytope, Polytope):
            raise ArgumentTypeError("polytope", "a Polytope", self.polytope)

    def rows(self, maps: HorizonMaps) -> list[Rows]:
        """Rows ``P U <= q``."""
        P, q = np.asarray(self.polytope.P), np.asarray(self.polytope.q)
        moves = maps.control_horizon + 1
        if self.per_stage:
            if P.shape[1] != maps.n_inputs:
                raise DimensionError("polytope.P", f"(c, {maps.n_inputs})", P.shape)
            P = np.kron(np.eye(moves), P)
            q = np.tile(q, moves)
            stage, channel = _stage_rows(moves, self.polytope.P.shape[0])
        else:
            if P.shape[1] != moves * maps.n_inputs:
                raise DimensionError("polytope.P", f"(c, {moves * maps.n_inputs})", P.shape)
            stage = np.zeros(P.shape[0], dtype=int)
            channel = np.arange(P.shape[0])
        return [Rows("combined", P @ maps.input_A, P @ maps.input_K, np.full(q.size, -np.inf),
                     q, stage, channel, None, "combined")]


Constraint = InputLimits | OutputLimits | ReferenceShaping | CombinedInputConstraint
