"""The constrained predictive control problem and its dense QP (2.118)-(2.131).

:class:`MPCProblem` is a pure description: a discrete-time model, the horizons ``N1``, ``N2``
and ``Nu``, the weights of the criterion and the constraints. At construction it builds the
dense QP of the moves ``V`` (``Delta u`` in the Delta-u form, ``u`` otherwise; plus one slack
per soft output constraint component)::

    minimize    1/2 V' H V + (f0 + Fp p)' V                                  (2.118), (2.121)
    subject to  lower - K p <= A V <= upper - K p,   v_lower <= V <= v_upper  (2.119), (2.130)

with everything that does not depend on the sample precomputed: only ``f`` and the row bounds
are recomputed from the parameter vector ``p = [xa; u(k-1); r(k); ...; r(k+N2)]`` at each
sample (two matrix-vector products). Rows that are plain bounds on single moves (the rate rows
in the Delta-u form, the magnitude rows in the positional form) become variable bounds, which
the active-set solver handles cheaply.

The criterion generalizes (2.87), (2.120) and (2.199)::

    J = sum_{j=N1}^{N2} |y(k+j) - r(k+j)|^2_Qy + |z(k+j)|^2_Qz
        + sum_{i=0}^{Nu} |Delta u(k+i)|^2_lambda + |u(k+i)|^2_W

where ``z`` is the integral state ``z(k+1) = z(k) + r(k) - y(k)`` (Section 2.6.3).

Examples
--------
>>> import numpy as np
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.core.timebase import Discrete
>>> from constrained_control.lti.statespace import StateSpace
>>> from constrained_control.mpc.problem import MPCProblem
>>> model = StateSpace([[0.9]], [[0.1]], [[1.0]], None, Discrete(1.0))
>>> problem = MPCProblem(model, horizon=10, control_horizon=2, move_weight=0.1,
...                      actuator=Actuator(-1.0, 1.0, rate_upper=0.5))
>>> problem.qp.H.shape
(3, 3)
>>> problem.qp.n_variable_bounds, problem.qp.A.shape[0]
(3, 3)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import ArgumentTypeError, DimensionError, InvalidArgumentError
from constrained_control.core.timebase import Discrete
from constrained_control.core.validation import FloatArray, as_matrix, as_positive
from constrained_control.lti.statespace import StateSpace, as_statespace, discretize
from constrained_control.mpc.constraints import (
    CombinedInputConstraint,
    HorizonMaps,
    InputLimits,
    OutputLimits,
    ReferenceShaping,
    Rows,
    SoftPenalty,
)
from constrained_control.mpc.prediction import (
    AugmentedModel,
    Prediction,
    augment_model,
    filtered_input_prediction,
    predict,
)

_CONSTRAINT_TYPES = (InputLimits, OutputLimits, ReferenceShaping, CombinedInputConstraint)


def _weight(value: Any, name: str, size: int) -> FloatArray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError(name, "a number, a vector or a matrix of weights", value) from exc
    if array.ndim == 0:
        array = np.eye(size) * float(array)
    elif array.ndim == 1:
        if array.size != size:
            raise DimensionError(name, f"({size},) or ({size}, {size})", array.shape)
        array = np.diag(array)
    array = as_matrix(array, name, size, size)
    if not np.allclose(array, array.T) or np.min(np.linalg.eigvalsh(array)) < -1e-12:
        raise InvalidArgumentError(name, "a symmetric positive semidefinite weight", array)
    return array


def _sample_time(sys: StateSpace) -> float:
    timebase = sys.timebase
    if not isinstance(timebase, Discrete):
        raise InvalidArgumentError("model", "a discrete-time model", timebase)
    return float(timebase.sample_time)


@dataclass(frozen=True, eq=False)
class DenseQP:
    """The condensed QP of one :class:`MPCProblem`, with its sample-dependent parts affine in ``p``.

    Attributes
    ----------
    H : numpy.ndarray
        Hessian, ``(nv, nv)``, positive definite on the moves.
    f_constant, f_parameter : numpy.ndarray
        ``f = f_constant + f_parameter @ p``.
    cost_parameter : numpy.ndarray
        ``p' cost_parameter p`` is the criterion's constant term (for reporting costs).
    A, K, lower, upper : numpy.ndarray
        General rows ``lower - K p <= A V <= upper - K p``.
    variable_lower, variable_upper : numpy.ndarray
        Bounds on ``V`` (``+-inf`` where free); they do not depend on ``p``.
    row_kind : numpy.ndarray of str
        ``"input"``, ``"combined"`` or ``"output"`` for each general row.
    row_shift, variable_shift : numpy.ndarray of int
        For warm starts: the index (row or variable) that held the same constraint one stage
        later at the previous sample, or ``-1``.
    n_moves, n_slack : int
        Sizes of the two parts of ``V`` (in the sparse form ``n_moves`` counts the moves and
        the predicted states).
    soft : bool
        Whether some rows are softened.
    n_predicted_states : int
        ``N2 * n_states`` in the sparse form (states are variables after the moves), else 0.
    """

    H: FloatArray
    f_constant: FloatArray
    f_parameter: FloatArray
    cost_parameter: FloatArray
    A: FloatArray
    K: FloatArray
    lower: FloatArray
    upper: FloatArray
    variable_lower: FloatArray
    variable_upper: FloatArray
    row_kind: np.ndarray
    row_shift: np.ndarray
    variable_shift: np.ndarray
    n_moves: int
    n_slack: int
    soft: bool
    n_predicted_states: int = 0

    @property
    def n_variables(self) -> int:
        """Length of ``V`` (moves and slacks)."""
        return int(self.H.shape[0])

    @cached_property
    def soft_rows(self) -> np.ndarray:
        """Boolean mask of the general rows that contain a slack (the softened rows)."""
        return np.any(self.A[:, self.n_variables - self.n_slack :] != 0, axis=1)

    @property
    def n_variable_bounds(self) -> int:
        """Number of variables with at least one finite bound."""
        return int(np.sum(np.isfinite(self.variable_lower) | np.isfinite(self.variable_upper)))

    def vectors(self, p: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(f, lower, upper)`` of the sample with parameter ``p``."""
        p = np.asarray(p, dtype=float)
        Kp = self.K @ p
        return self.f_constant + self.f_parameter @ p, self.lower - Kp, self.upper - Kp

    def objective(self, V: Any, p: Any) -> float:
        """The criterion ``J`` at moves ``V`` (including the constant term)."""
        V = np.asarray(V, dtype=float)
        p = np.asarray(p, dtype=float)
        f = self.f_constant + self.f_parameter @ p
        return float(0.5 * V @ self.H @ V + f @ V + p @ self.cost_parameter @ p)

    def violation(self, V: Any, p: Any) -> float:
        """Largest violation of the rows and bounds at ``V`` (``<= 0`` when feasible)."""
        V = np.asarray(V, dtype=float)
        _, lower, upper = self.vectors(p)
        AV = self.A @ V
        parts = [np.zeros(1), AV - upper, lower - AV, V - self.variable_upper,
                 self.variable_lower - V]
        return float(max(np.max(np.where(np.isfinite(x), x, -np.inf)) for x in parts))


class MPCProblem:
    """A constrained predictive control problem on a linear state-space model (Section 2.3).

    Parameters
    ----------
    model : StateSpace or python-control system
        Plant model. A continuous-time model is discretized (ZOH) at ``sample_time``.
    horizon : int
        Maximum costing (prediction) horizon ``N2``.
    control_horizon : int, optional
        ``Nu``: the free moves are ``k, ..., k+Nu`` (2.105); default ``N2 - 1``.
    first : int
        Minimum costing horizon ``N1``.
    sample_time : float, optional
        Needed for a continuous-time model; must match a discrete model's.
    output_weight : float or array_like
        ``Qy`` on ``y(k+j) - r(k+j)`` (scalar, diagonal or ``(p, p)``).
    move_weight : float or array_like
        ``lambda`` on ``Delta u(k+i)`` (2.87), (2.199).
    input_weight : float or array_like
        ``W`` on ``u(k+i)`` (2.86), (2.120).
    integral_weight : float or array_like
        ``Qz`` on the integral state (only with ``integral=True``).
    integral : bool
        Augment with the integral state ``z(k+1) = z(k) + r(k) - y(k)``.
    delta_input : bool
        Delta-u formulation (moves are ``Delta u``; ``u(k-1)`` becomes a state). Default True.
    actuator : Actuator, optional
        Hard magnitude and rate limits (the same object the simulator uses).
    constraints : sequence
        Further constraints: :class:`OutputLimits`, :class:`ReferenceShaping`,
        :class:`CombinedInputConstraint`.
    preview : bool
        Whether the controller receives the future references ``r(k), ..., r(k+N2)``.
    input_filter : StateSpace or python-control system, optional
        A discrete filter ``xu(k+1) = Au xu + Bu u``, ``uf = Cu xu + Du u`` of the input
        (2.112); the criterion then also weighs the filtered input over the horizon,
        ``sum_{i=0}^{N2-1} |uf(k+i)|^2_Wf``, predicted by (2.113). Its state ``xu(k)`` is the
        last part of the parameter vector.
    filtered_input_weight : float or array_like
        ``Wf`` (scalar, diagonal or square).

    Examples
    --------
    >>> from constrained_control.core.timebase import Discrete
    >>> from constrained_control.lti.statespace import StateSpace
    >>> p = MPCProblem(StateSpace([[0.5]], [[1.0]], [[1.0]], None, Discrete(1.0)), horizon=3)
    >>> p.n_parameters  # xa = [x, u(k-1)], u(k-1), r(k..k+3)
    7
    """

    def __init__(
        self,
        model: Any,
        horizon: int,
        control_horizon: int | None = None,
        first: int = 1,
        *,
        sample_time: float | None = None,
        output_weight: Any = 1.0,
        move_weight: Any = 0.0,
        input_weight: Any = 0.0,
        integral_weight: Any = 0.0,
        integral: bool = False,
        delta_input: bool = True,
        actuator: Actuator | None = None,
        constraints: Any = (),
        preview: bool = False,
        input_filter: Any = None,
        filtered_input_weight: Any = 1.0,
    ) -> None:
        for name, count in (("horizon", horizon), ("control_horizon", control_horizon),
                            ("first", first)):
            if count is None and name == "control_horizon":
                continue  # the default N2 - 1
            if (isinstance(count, bool) or not isinstance(count, numbers.Real)
                    or not math.isfinite(count) or int(count) != count):
                raise InvalidArgumentError(name, "an integer", count)
        if sample_time is not None:
            as_positive(sample_time, "sample_time")
        if isinstance(constraints, str | bytes) or not isinstance(constraints, Iterable):
            raise ArgumentTypeError("constraints", "a sequence of constraints", constraints)
        self._settings = {
            "model": model, "horizon": horizon, "control_horizon": control_horizon,
            "first": first, "sample_time": sample_time, "output_weight": output_weight,
            "move_weight": move_weight, "input_weight": input_weight,
            "integral_weight": integral_weight, "integral": integral, "delta_input": delta_input,
            "preview": preview, "input_filter": input_filter,
            "filtered_input_weight": filtered_input_weight,
        }
        try:
            sys = model if isinstance(model, StateSpace) else as_statespace(model)
        except ArgumentTypeError as exc:
            raise ArgumentTypeError("model", exc.expected, model) from exc
        if not sys.timebase.is_discrete:
            if sample_time is None:
                raise InvalidArgumentError("sample_time", "a sample time for a continuous model")
            sys = discretize(sys, sample_time)
        elif sample_time is not None:
            own = _sample_time(sys)
            if not np.isclose(own, sample_time):
                raise InvalidArgumentError("sample_time", f"{own} (the model's)", sample_time)
        self.model: StateSpace = sys
        self.sample_time: float = _sample_time(sys)
        if actuator is not None and not isinstance(actuator, Actuator):
            raise ArgumentTypeError("actuator", "an Actuator or None", actuator)
        if int(first) != first or first < 1:
            raise InvalidArgumentError("first", "an integer N1 >= 1", first)
        self.actuator = actuator
        self.augmented: AugmentedModel = augment_model(sys, integral, delta_input)
        self.prediction: Prediction = predict(self.augmented, horizon, control_horizon)
        self.horizon = self.prediction.horizon
        self.control_horizon = self.prediction.control_horizon
        if first > self.horizon:
            raise InvalidArgumentError("first", f"N1 <= N2 = {self.horizon}", first)
        self.first = int(first)
        self.integral = bool(integral)
        self.delta_input = bool(delta_input)
        self.preview = bool(preview)
        m, p_out = sys.n_inputs, sys.n_outputs
        self.output_weight = _weight(output_weight, "output_weight", p_out)
        self.move_weight = _weight(move_weight, "move_weight", m)
        self.input_weight = _weight(input_weight, "input_weight", m)
        self.integral_weight = _weight(integral_weight, "integral_weight", p_out)
        self.input_filter: StateSpace | None = None
        if input_filter is not None:
            filt = (input_filter if isinstance(input_filter, StateSpace)
                    else as_statespace(input_filter))
            if not filt.timebase.is_discrete or filt.n_inputs != m:
                raise InvalidArgumentError(
                    "input_filter", f"a discrete-time filter with {m} inputs", filt)
            self.input_filter = filt
            self.filtered_input_weight = _weight(filtered_input_weight, "filtered_input_weight",
                                                 filt.n_outputs)
        try:
            extra = tuple(constraints)
        except TypeError:
            raise ArgumentTypeError(
                "constraints", "a sequence of OutputLimits, ReferenceShaping or "
                "CombinedInputConstraint", constraints
            ) from None
        for item in extra:
            if not isinstance(item, _CONSTRAINT_TYPES):
                raise ArgumentTypeError(
                    "constraints", "OutputLimits, ReferenceShaping or CombinedInputConstraint", item
                )
        self.constraints = ((InputLimits(actuator),) if actuator is not None else ()) + extra
        self.maps = self._maps()
        self._sparse: DenseQP | None = None
        self._softened_sparse: DenseQP | None = None
        self.qp: DenseQP = self._build(soften_outputs=False)
        has_output = any(isinstance(c, OutputLimits | ReferenceShaping) for c in extra)
        self.has_output_constraints = has_output
        # The infeasibility fallback: every output row softened (docs/infeasibility.md).
        self.softened_qp: DenseQP | None = (
            self._build(soften_outputs=True) if has_output and not self.qp.soft else None
        )
        # Unconstrained optimum V* = -H^-1 f (the moves part), precomputed once.
        nv = self.qp.n_moves
        Hm = self.qp.H[:nv, :nv]
        self.unconstrained_gain: Any = -np.linalg.solve(Hm, self.qp.f_parameter[:nv])
        self.unconstrained_offset: Any = -np.linalg.solve(Hm, self.qp.f_constant[:nv])

    def unconstrained(self) -> MPCProblem:
        """The same problem without any constraint (the unconstrained twin's problem)."""
        return MPCProblem(**self._settings)

    # -- sizes and the parameter vector ----------------------------------------------------------
    @property
    def n_filter_states(self) -> int:
        """Number of states ``xu`` of the input filter (0 without one)."""
        return 0 if self.input_filter is None else self.input_filter.n_states

    @property
    def n_parameters(self) -> int:
        """Length of ``p = [xa; u(k-1); r(k..k+N2); xu]``."""
        aug = self.augmented
        return (aug.n_states + aug.n_inputs + (self.horizon + 1) * aug.n_outputs
                + self.n_filter_states)

    def parameters(
        self, x: Any, z: Any = None, u_prev: Any = None, references: Any = None,
        filter_state: Any = None,
    ) -> FloatArray:
        """The parameter vector of one sample.

        Parameters
        ----------
        x : array_like
            Plant state (estimate), shape ``(n,)``.
        z : array_like, optional
            Integral state, shape ``(p,)`` (default zero).
        u_prev : array_like, optional
            Input applied at the previous sample, shape ``(m,)`` (default zero).
        references : array_like, optional
            ``r(k)`` (shape ``(p,)``, held over the horizon) or ``r(k), ..., r(k+N2)``
            (shape ``(N2 + 1, p)``). Default zero.
        filter_state : array_like, optional
            State ``xu(k)`` of the input filter (default zero).
        """
        aug = self.augmented
        m, p_out = aug.n_inputs, aug.n_outputs
        u = np.zeros(m) if u_prev is None else np.asarray(u_prev, dtype=float).reshape(m)
        xa = aug.state(np.asarray(x, float).reshape(aug.n_plant), z, u)
        if references is None:
            R = np.zeros((self.horizon + 1, p_out))
        else:
            R = np.asarray(references, dtype=float)
            if R.ndim <= 1 and R.size == p_out:
                R = np.tile(R.reshape(1, p_out), (self.horizon + 1, 1))
            elif R.shape != (self.horizon + 1, p_out):
                raise DimensionError("references", f"({p_out},) or ({self.horizon + 1}, {p_out})",
                                     R.shape)
        nf = self.n_filter_states
        xu = np.zeros(nf) if filter_state is None else np.asarray(filter_state, float).reshape(nf)
        return np.concatenate([xa, u, R.ravel(), xu])

    def unconstrained_moves(self, p: Any) -> FloatArray:
        """The unconstrained optimum ``V* = -H^-1 f`` (moves only)."""
        return self.unconstrained_gain @ np.asarray(p, float) + self.unconstrained_offset

    def first_input(self, moves: Any, p: Any) -> FloatArray:
        """``u(k)`` implied by the moves ``V`` and parameter ``p`` (receding horizon)."""
        m = self.augmented.n_inputs
        V = np.asarray(moves, float)[: self.qp.n_moves]
        return self.maps.input_A[:m] @ V + self.maps.input_K[:m] @ np.asarray(p, float)

    def predicted_inputs(self, moves: Any, p: Any) -> FloatArray:
        """``u(k), ..., u(k+Nu)`` implied by the moves, shape ``(Nu + 1, m)``."""
        V = np.asarray(moves, float)[: self.qp.n_moves]
        U = self.maps.input_A @ V + self.maps.input_K @ np.asarray(p, float)
        return U.reshape(self.control_horizon + 1, self.augmented.n_inputs)

    def predicted_outputs(self, moves: Any, p: Any) -> FloatArray:
        """``y(k+1), ..., y(k+N2)`` implied by the moves, shape ``(N2, p)``."""
        V = np.asarray(moves, float)[: self.qp.n_moves]
        X = (self.maps.state_A @ V + self.maps.state_K @ np.asarray(p, float)).reshape(
            self.horizon, -1
        )
        return X @ self.maps.output_matrix.T

    def shift_moves(self, moves: Any) -> FloatArray:
        """The previous plan shifted one sample (the warm start and the fallback plan).

        Delta-u form: ``[Delta u(k+1), ..., Delta u(k+Nu), 0]``; positional form: the last move
        repeated. Slacks are kept.
        """
        m = self.augmented.n_inputs
        V = np.asarray(moves, float)
        nv = self.qp.n_moves
        last = np.zeros(m) if self.delta_input else V[nv - m : nv]
        return np.concatenate([V[m:nv], last, V[nv:]])

    # -- construction ----------------------------------------------------------------------------
    def _maps(self) -> HorizonMaps:
        aug, pred = self.augmented, self.prediction
        na, m, p_out, n = aug.n_states, aug.n_inputs, aug.n_outputs, aug.n_plant
        N2, Nu = self.horizon, self.control_horizon
        npar = self.n_parameters
        nv = pred.n_moves
        i_u = na  # u(k-1) slot of p
        i_r = na + m  # r(k) slot of p
        moves = Nu + 1
        input_A = np.asarray(pred.Uv[: moves * m])
        input_K = np.zeros((moves * m, npar))
        input_K[:, :na] = pred.Ux[: moves * m]
        # Delta u(k+i) = u(k+i) - u(k+i-1); u(k-1) is a state in the Delta-u form.  (2.126)-(2.127)
        rate_A = input_A.copy()
        rate_K = input_K.copy()
        rate_A[m:] -= input_A[:-m]
        rate_K[m:] -= input_K[:-m]
        if aug.delta_input:
            rate_K[:m, na - m : na] -= np.eye(m)
        else:
            rate_K[:m, i_u : i_u + m] -= np.eye(m)
        # Full augmented-state predictions, then the plant part.
        full_A = np.asarray(pred.Gv)
        full_K = np.zeros((N2 * na, npar))
        full_K[:, :na] = pred.Fx
        full_K[:, i_r : i_r + N2 * p_out] = pred.Gr  # r(k..k+N2-1) drive z
        plant_rows = (np.arange(N2)[:, None] * na + np.arange(n)[None, :]).ravel()
        reference_K = np.zeros((N2 * p_out, npar))
        reference_K[:, i_r + p_out : i_r + (N2 + 1) * p_out] = np.eye(N2 * p_out)
        current_reference_K = np.zeros((N2 * p_out, npar))
        current_reference_K[:, i_r : i_r + p_out] = np.tile(np.eye(p_out), (N2, 1))
        self._full_state = (full_A, full_K)
        C = np.asarray(self.model.C)
        for value in (input_A, input_K, rate_A, rate_K, reference_K, current_reference_K):
            value.setflags(write=False)
        return HorizonMaps(
            n_moves=nv, n_parameters=npar, n_inputs=m, n_outputs=p_out, n_plant=n,
            horizon=N2, control_horizon=Nu, sample_time=self.sample_time,
            input_A=input_A, input_K=input_K, rate_A=rate_A, rate_K=rate_K,
            state_A=full_A[plant_rows], state_K=full_K[plant_rows], output_matrix=C,
            reference_K=reference_K, current_reference_K=current_reference_K,
        )

    def _cost_terms(self, maps: HorizonMaps, full_state: tuple[Any, Any]
                    ) -> list[tuple[Any, Any, Any]]:
        """``(L, M, W)``: each term is ``|L V + M p|^2_W`` stacked over the horizon."""
        aug = self.augmented
        na, p_out, n = aug.n_states, aug.n_outputs, aug.n_plant
        N2, N1 = self.horizon, self.first
        full_A, full_K = full_state
        costed = np.arange(N1 - 1, N2)  # j = N1..N2
        count = costed.size
        terms = []
        # Tracking error y(k+j) - r(k+j)
        C = maps.output_matrix
        X_A = maps.state_A.reshape(N2, n, -1)[costed]
        X_K = maps.state_K.reshape(N2, n, -1)[costed]
        L = np.einsum("yn,jnv->jyv", C, X_A).reshape(count * p_out, -1)
        M = np.einsum("yn,jnp->jyp", C, X_K).reshape(count * p_out, -1)
        M -= maps.reference_K.reshape(N2, p_out, -1)[costed].reshape(count * p_out, -1)
        terms.append((L, M, np.kron(np.eye(count), self.output_weight)))
        if aug.n_integral and np.any(self.integral_weight):
            rows = (costed[:, None] * na + n + np.arange(p_out)[None, :]).ravel()
            terms.append((full_A[rows], full_K[rows], np.kron(np.eye(count), self.integral_weight)))
        moves = self.control_horizon + 1
        if np.any(self.move_weight):
            terms.append((maps.rate_A, maps.rate_K, np.kron(np.eye(moves), self.move_weight)))
        if np.any(self.input_weight):
            terms.append((maps.input_A, maps.input_K, np.kron(np.eye(moves), self.input_weight)))
        if self.input_filter is not None and np.any(self.filtered_input_weight):
            terms.append(self._filtered_input_term(maps))
        return terms

    def _filtered_input_term(self, maps: HorizonMaps) -> tuple[Any, Any, Any]:
        # (2.113): Uf = Fu xu(k) + Gf U with U = u(k..k+N2-1) = Ux xa + Uv V (2.105)
        filt = self.input_filter
        if filt is None:  # pragma: no cover - guarded by the caller
            raise InvalidArgumentError("input_filter", "a filter")
        N2, na = self.horizon, self.augmented.n_states
        Fu, Gf = filtered_input_prediction(filt.A, filt.B, filt.C, filt.D, N2)
        Uv = np.asarray(self.prediction.Uv)
        L = np.zeros((Gf.shape[0], maps.n_moves))
        L[:, : Uv.shape[1]] = Gf @ Uv
        M = np.zeros((Gf.shape[0], self.n_parameters))
        M[:, :na] = Gf @ np.asarray(self.prediction.Ux)
        M[:, self.n_parameters - self.n_filter_states :] = Fu
        return L, M, np.kron(np.eye(N2), self.filtered_input_weight)

    def _rows(self, soften_outputs: bool, maps: HorizonMaps) -> list[Rows]:
        rows: list[Rows] = []
        for constraint in self.constraints:
            for block in constraint.rows(maps):
                if soften_outputs and block.kind == "output" and block.soft is None:
                    block = Rows(block.name, block.A, block.K, block.lower, block.upper,
                                 block.stage, block.channel, SoftPenalty(), block.kind)
                rows.append(block)
        return rows

    def _build(self, soften_outputs: bool, sparse: bool = False) -> DenseQP:
        if sparse:
            maps, full_state, dynamics = self._sparse_maps()
        else:
            maps, full_state, dynamics = self.maps, self._full_state, None
        nv, npar = maps.n_moves, self.n_parameters
        H = np.zeros((nv, nv))
        Fp = np.zeros((nv, npar))
        Cp = np.zeros((npar, npar))
        for L, M, W in self._cost_terms(maps, full_state):
            # J = |L V + M p|^2_W = V' L'WL V + 2 p' M'WL V + p' M'WM p       (2.120)-(2.121)
            WL = W @ L
            H += 2.0 * L.T @ WL
            Fp += 2.0 * WL.T @ M
            Cp += M.T @ W @ M
        H = 0.5 * (H + H.T)
        if not sparse and np.min(np.linalg.eigvalsh(H)) <= 1e-12 * max(1.0, np.max(np.abs(H))):
            raise InvalidArgumentError(
                "move_weight/output_weight", "weights that make the QP Hessian positive definite"
            )
        blocks = self._rows(soften_outputs, maps)
        if dynamics is not None:
            blocks.append(dynamics)
        # Slack variables: one per (soft block, channel).
        slack_index: dict[tuple[int, int], int] = {}
        slack_penalty: list[SoftPenalty] = []
        for b, block in enumerate(blocks):
            if block.soft is not None:
                for c in np.unique(block.channel):
                    slack_index[(b, int(c))] = nv + len(slack_penalty)
                    slack_penalty.append(block.soft)
        ns = len(slack_penalty)
        nx = nv + ns
        var_lower = np.full(nx, -np.inf)
        var_upper = np.full(nx, np.inf)
        var_lower[nv:] = 0.0
        A_rows, K_rows, lo_rows, hi_rows, kinds, keys = [], [], [], [], [], []
        var_keys: dict[int, tuple[int, int, int]] = {}
        for b, block in enumerate(blocks):
            for r in range(block.A.shape[0]):
                a, k = block.A[r], block.K[r]
                lo, hi = float(block.lower[r]), float(block.upper[r])
                if not (np.isfinite(lo) or np.isfinite(hi)):
                    continue
                key = (b, int(block.stage[r]), int(block.channel[r]))
                nonzero = np.flatnonzero(a)
                simple = nonzero.size == 1 and a[nonzero[0]] == 1 and not np.any(k)
                if block.soft is None and simple:
                    j = int(nonzero[0])
                    var_lower[j] = max(var_lower[j], lo)
                    var_upper[j] = min(var_upper[j], hi)
                    var_keys[j] = key
                    continue
                row = np.zeros(nx)
                row[:nv] = a
                if block.soft is None:
                    A_rows.append(row)
                    K_rows.append(k)
                    lo_rows.append(lo)
                    hi_rows.append(hi)
                    kinds.append(block.kind)
                    keys.append(key)
                    continue
                s = slack_index[(b, int(block.channel[r]))]
                for side, bound in (("upper", hi), ("lower", lo)):
                    if not np.isfinite(bound):
                        continue
                    soft_row = row.copy()
                    soft_row[s] = -1.0 if side == "upper" else 1.0  # a -+ s within the bound
                    A_rows.append(soft_row)
                    K_rows.append(k)
                    lo_rows.append(-np.inf if side == "upper" else bound)
                    hi_rows.append(bound if side == "upper" else np.inf)
                    kinds.append(block.kind)
                    side_channel = int(block.channel[r]) * 2 + (side == "lower")
                    keys.append((b, int(block.stage[r]), side_channel))
        mc = len(A_rows)
        A = np.array(A_rows).reshape(mc, nx)
        K = np.array(K_rows).reshape(mc, npar)
        f_constant = np.zeros(nx)
        Hx = np.zeros((nx, nx))
        Hx[:nv, :nv] = H
        for i, penalty in enumerate(slack_penalty):
            Hx[nv + i, nv + i] = 2.0 * penalty.quadratic  # rho2 s^2
            f_constant[nv + i] = penalty.linear  # rho1 s (exact L1 penalty)
        Fpx = np.zeros((nx, npar))
        Fpx[:nv] = Fp
        # Warm-start shift maps: the same constraint one stage later at the previous sample.
        index = {key: i for i, key in enumerate(keys)}
        row_shift = np.array([index.get((b, s + 1, c), -1) for (b, s, c) in keys], dtype=int)
        var_index = {key: j for j, key in var_keys.items()}
        variable_shift = np.full(nx, -1, dtype=int)
        for j, (b, s, c) in var_keys.items():
            variable_shift[j] = var_index.get((b, s + 1, c), -1)
        arrays = (Hx, f_constant, Fpx, Cp, A, K, var_lower, var_upper)
        for value in arrays:
            value.setflags(write=False)
        if sparse:
            import scipy.sparse

            # sparse products on the sample path: f = f0 + Fp p, b = b0 - K p
            Fpx, K = scipy.sparse.csr_matrix(Fpx), scipy.sparse.csr_matrix(K)
        return DenseQP(
            H=Hx, f_constant=f_constant, f_parameter=Fpx, cost_parameter=Cp, A=A, K=K,
            lower=np.array(lo_rows, dtype=float), upper=np.array(hi_rows, dtype=float),
            variable_lower=var_lower, variable_upper=var_upper,
            row_kind=np.array(kinds, dtype=object), row_shift=row_shift,
            variable_shift=variable_shift, n_moves=nv, n_slack=ns, soft=ns > 0,
            n_predicted_states=(self.horizon * self.augmented.n_states) if sparse else 0,
        )

    def _sparse_maps(self) -> tuple[HorizonMaps, tuple[Any, Any], Rows]:
        """Maps of the sparse form: decision ``[V; xa(k+1); ...; xa(k+N2)]``, dynamics as rows."""
        aug, dense = self.augmented, self.maps
        na, m, p_out, n = aug.n_states, aug.n_inputs, aug.n_outputs, aug.n_plant
        N2, Nu, npar = self.horizon, self.control_horizon, self.n_parameters
        nv = dense.n_moves
        nw = nv + N2 * na
        i_r = na + m

        def pad(matrix: Any) -> Any:
            return np.hstack([matrix, np.zeros((matrix.shape[0], N2 * na))])

        full_A = np.hstack([np.zeros((N2 * na, nv)), np.eye(N2 * na)])
        full_K = np.zeros((N2 * na, npar))
        plant_rows = (np.arange(N2)[:, None] * na + np.arange(n)[None, :]).ravel()
        input_A, input_K = pad(dense.input_A), dense.input_K
        if aug.delta_input:
            # u(k+i) is the input-memory part of xa(k+i+1) (2.199): one entry per row, so the
            # magnitude rows become variable bounds on the states, instead of the condensed
            # form's dense cumulative sums of the moves (N2^2/2 entries that fill the KKT)
            moves = Nu + 1
            input_A = np.zeros((moves * m, nw))
            stage_rows = np.arange(moves * m)
            input_A[stage_rows, nv + (stage_rows // m) * na + (na - m) + stage_rows % m] = 1.0
            input_K = np.zeros((moves * m, npar))
        maps = HorizonMaps(
            n_moves=nw, n_parameters=npar, n_inputs=m, n_outputs=p_out, n_plant=n,
            horizon=N2, control_horizon=Nu, sample_time=self.sample_time,
            input_A=input_A, input_K=input_K,
            rate_A=pad(dense.rate_A), rate_K=dense.rate_K,
            state_A=full_A[plant_rows], state_K=full_K[plant_rows],
            output_matrix=dense.output_matrix, reference_K=dense.reference_K,
            current_reference_K=dense.current_reference_K,
        )
        # x(k+j) - A x(k+j-1) - B v(k+j-1) - E r(k+j-1) = 0, x(k) = xa (a parameter)
        A_rows = np.zeros((N2 * na, nw))
        K_rows = np.zeros((N2 * na, npar))
        for j in range(N2):
            rows = slice(j * na, (j + 1) * na)
            A_rows[rows, nv + j * na : nv + (j + 1) * na] = np.eye(na)
            if j == 0:
                K_rows[rows, :na] = -aug.A
            else:
                A_rows[rows, nv + (j - 1) * na : nv + j * na] = -aug.A
            move = min(j, Nu)
            if not (aug.delta_input and j > Nu):  # Delta-u form: zero moves after Nu (2.88)
                A_rows[rows, move * m : (move + 1) * m] = -aug.B
            K_rows[rows, i_r + j * p_out : i_r + (j + 1) * p_out] = -aug.E
        stage, channel = np.repeat(np.arange(N2), na), np.tile(np.arange(na), N2)
        zero = np.zeros(N2 * na)
        dynamics = Rows("dynamics", A_rows, K_rows, zero, zero, stage, channel, None, "dynamics")
        return maps, (full_A, full_K), dynamics

    @property
    def sparse_qp(self) -> DenseQP:
        """The sparse (non-condensed) QP: predicted states are variables, dynamics are rows.

        Its decision vector is ``[V; xa(k+1); ...; xa(k+N2); slacks]``; for OSQP on long
        horizons (``PredictiveController(problem, solver="osqp-sparse")``).
        """
        if self._sparse is None:
            self._sparse = self._build(soften_outputs=False, sparse=True)
        return self._sparse

    @property
    def softened_sparse_qp(self) -> DenseQP | None:
        """The sparse QP with every output constraint softened (None without output rows)."""
        if self.softened_qp is None:
            return None
        if self._softened_sparse is None:
            self._softened_sparse = self._build(soften_outputs=True, sparse=True)
        return self._softened_sparse

    def shift_solution(self, qp: DenseQP, solution: Any) -> FloatArray:
        """A solution of ``qp`` (condensed or sparse) shifted one sample (warm start, fallback)."""
        w = np.asarray(solution, float)
        if not qp.n_predicted_states:
            return self.shift_moves(w)
        nv = self.qp.n_moves
        moves = self.shift_moves(np.concatenate([w[:nv], w[qp.n_moves :]]))
        na = self.augmented.n_states
        states = w[nv : nv + qp.n_predicted_states]
        shifted_states = np.concatenate([states[na:], states[-na:]])
        return np.concatenate([moves[:nv], shifted_states, moves[nv:]])

    def __repr__(self) -> str:
        return (
            f"MPCProblem(N1={self.first}, N2={self.horizon}, Nu={self.control_horizon}, "
            f"integral={self.integral}, delta_input={self.delta_input}, "
            f"constraints={len(self.constraints)}, sample_time={self.sample_time})"
        )
