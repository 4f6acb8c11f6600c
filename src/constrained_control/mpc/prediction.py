"""Predictions of a discrete-time state-space model over a receding horizon (2.100)-(2.113).

For ``x(k+1) = A x(k) + B u(k)`` the stacked state predictions
``X = [x(k+N1); ...; x(k+N2)]`` are affine in the current state and the future inputs
``U = [u(k); ...; u(k+N2-1)]``::

    X = F x(k) + G U                                                    (2.100)-(2.104)

With a control horizon ``Nu`` the free moves are ``Uu = [u(k); ...; u(k+Nu)]`` (2.105) and the
input is held afterwards, ``u(k+i) = u(k+Nu)`` for ``i >= Nu``; then ``X = F x(k) + Gu Uu``
(2.106) with the last block column of ``Gu`` summing ``A^i B`` (2.107). In the Delta-u form
(the input of the augmented model is ``Delta u``) the moves are zero after ``Nu`` instead (2.88):
``blocking="zero"`` keeps the first ``Nu + 1`` block columns of ``G``.

:func:`augment_model` builds the model the thesis's predictive controller of Section 2.6.3 uses:
the plant state with an integral state ``z(k+1) = z(k) + r(k) - y(k)`` and, for the Delta-u
formulation (2.199), the previous input ``u(k-1)`` as extra states and ``Delta u(k)`` as input.
The reference enters the integral state as a known exogenous input, so the predictions are also
affine in the (previewed) reference sequence.

The filtered control signal (2.112)-(2.113) is predicted by :func:`filtered_input_prediction`.

Examples
--------
>>> import numpy as np
>>> from constrained_control.mpc.prediction import prediction_matrices
>>> F, G = prediction_matrices([[1.0]], [[1.0]], horizon=3)
>>> F.ravel()
array([1., 1., 1.])
>>> G
array([[1., 0., 0.],
       [1., 1., 0.],
       [1., 1., 1.]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.errors import InvalidArgumentError, TimebaseError
from constrained_control.core.validation import FloatArray, as_matrix
from constrained_control.lti.statespace import StateSpace, as_statespace


def _check_horizons(horizon: int, first: int, control: int | None) -> tuple[int, int, int]:
    if int(horizon) != horizon or horizon < 1:
        raise InvalidArgumentError("horizon", "an integer N2 >= 1", horizon)
    if int(first) != first or not 1 <= first <= horizon:
        raise InvalidArgumentError("first", f"an integer 1 <= N1 <= N2 = {horizon}", first)
    nu = horizon - 1 if control is None else control
    if int(nu) != nu or not 0 <= nu <= horizon - 1:
        raise InvalidArgumentError(
            "control_horizon", f"an integer 0 <= Nu <= N2 - 1 = {horizon - 1}", control
        )
    return int(horizon), int(first), int(nu)


def _powers(A: FloatArray, count: int) -> list[FloatArray]:
    powers = [np.eye(A.shape[0])]
    for _ in range(count):
        powers.append(A @ powers[-1])
    return powers


def prediction_matrices(
    A: Any, B: Any, horizon: int, first: int = 1
) -> tuple[FloatArray, FloatArray]:
    """State prediction matrices ``F`` and ``G`` of (2.100)-(2.104).

    Parameters
    ----------
    A, B : array_like
        Discrete-time model, shapes ``(n, n)`` and ``(n, m)``.
    horizon : int
        Maximum costing horizon ``N2``.
    first : int
        Minimum costing horizon ``N1``; the predictions start at ``x(k+N1)``.

    Returns
    -------
    F : numpy.ndarray
        Shape ``((N2 - N1 + 1) n, n)``, block row ``j`` is ``A^(N1+j)``.
    G : numpy.ndarray
        Shape ``((N2 - N1 + 1) n, N2 m)``, block ``(j, i)`` is ``A^(j-1-i) B`` for ``i < j``.

    Examples
    --------
    >>> F, G = prediction_matrices([[0.5]], [[1.0]], horizon=2)
    >>> G
    array([[1. , 0. ],
           [0.5, 1. ]])
    """
    A = as_matrix(A, "A")
    n = A.shape[0]
    B = as_matrix(B, "B", n, None)
    N2, N1, _ = _check_horizons(horizon, first, None)
    m = B.shape[1]
    powers = _powers(A, N2)
    rows = N2 - N1 + 1
    F = np.zeros((rows * n, n))
    G = np.zeros((rows * n, N2 * m))
    for row, j in enumerate(range(N1, N2 + 1)):
        F[row * n : (row + 1) * n] = powers[j]  # (2.101) x(k+j) = A^j x(k) + ...
        for i in range(j):
            G[row * n : (row + 1) * n, i * m : (i + 1) * m] = powers[j - 1 - i] @ B  # (2.101)
    return F, G


def control_horizon_matrices(
    A: Any,
    B: Any,
    horizon: int,
    control_horizon: int,
    first: int = 1,
    blocking: str = "hold",
) -> tuple[FloatArray, FloatArray]:
    """Prediction matrices ``F`` and ``Gu`` with a control horizon ``Nu`` (2.105)-(2.107).

    Parameters
    ----------
    A, B : array_like
        Discrete-time model.
    horizon : int
        ``N2``.
    control_horizon : int
        ``Nu``: the free moves are ``u(k), ..., u(k+Nu)`` (2.105), ``0 <= Nu <= N2 - 1``.
    first : int
        ``N1``.
    blocking : {"hold", "zero"}
        ``"hold"``: ``u(k+i) = u(k+Nu)`` for ``i > Nu`` (2.105)-(2.107).
        ``"zero"``: the input is zero after ``Nu`` (the Delta-u form, (2.88)).

    Returns
    -------
    F, Gu : numpy.ndarray
        ``X = F x(k) + Gu Uu``; ``Gu`` has ``(Nu + 1) m`` columns.

    Examples
    --------
    >>> F, Gu = control_horizon_matrices([[1.0]], [[1.0]], horizon=3, control_horizon=0)
    >>> Gu.ravel()
    array([1., 2., 3.])
    """
    F, G = prediction_matrices(A, B, horizon, first)
    _, _, Nu = _check_horizons(horizon, first, control_horizon)
    m = np.shape(as_matrix(B, "B", np.shape(F)[1], None))[1]
    Gu = G[:, : (Nu + 1) * m].copy()
    if blocking == "hold":
        # (2.107): the last free move is held to the end of the horizon, so its block column
        # collects the columns of every later input.
        for i in range(Nu + 1, horizon):
            Gu[:, Nu * m : (Nu + 1) * m] += G[:, i * m : (i + 1) * m]
    elif blocking != "zero":
        raise InvalidArgumentError("blocking", "'hold' or 'zero'", blocking)
    return F, Gu


def filtered_input_prediction(
    Au: Any, Bu: Any, Cu: Any, Du: Any, horizon: int
) -> tuple[FloatArray, FloatArray]:
    """Predictions of a filtered control signal ``uf`` (2.112)-(2.113).

    ``xu(k+1) = Au xu(k) + Bu u(k)``, ``uf(k) = Cu xu(k) + Du u(k)``; the stacked
    ``Uf = [uf(k); ...; uf(k+N-1)] = Fu xu(k) + Gf U`` with ``U = [u(k); ...; u(k+N-1)]``.

    Parameters
    ----------
    Au, Bu, Cu, Du : array_like
        The filter in state space.
    horizon : int
        Number of predicted samples ``N``.

    Returns
    -------
    Fu, Gf : numpy.ndarray
        Block row ``j`` of ``Fu`` is ``Cu Au^j``; of ``Gf`` it is
        ``[Cu Au^(j-1) Bu, ..., Cu Bu, Du, 0, ...]`` (2.113).

    Examples
    --------
    >>> Fu, Gf = filtered_input_prediction([[0.5]], [[0.5]], [[1.0]], [[0.0]], 3)
    >>> Gf
    array([[0.  , 0.  , 0.  ],
           [0.5 , 0.  , 0.  ],
           [0.25, 0.5 , 0.  ]])
    """
    Au = as_matrix(Au, "Au")
    n = Au.shape[0]
    Bu = as_matrix(Bu, "Bu", n, None)
    Cu = as_matrix(Cu, "Cu", None, n)
    Du = as_matrix(Du, "Du", Cu.shape[0], Bu.shape[1])
    if int(horizon) != horizon or horizon < 1:
        raise InvalidArgumentError("horizon", "an integer >= 1", horizon)
    p, m = Du.shape
    powers = _powers(Au, horizon)
    Fu = np.zeros((horizon * p, n))
    Gf = np.zeros((horizon * p, horizon * m))
    for j in range(horizon):
        Fu[j * p : (j + 1) * p] = Cu @ powers[j]  # (2.113) Cu Au^j xu(k)
        Gf[j * p : (j + 1) * p, j * m : (j + 1) * m] = Du
        for i in range(j):
            Gf[j * p : (j + 1) * p, i * m : (i + 1) * m] = Cu @ powers[j - 1 - i] @ Bu
    return Fu, Gf


@dataclass(frozen=True, eq=False)
class AugmentedModel:
    """The prediction model of the predictive controller, with its optional augmentations.

    ``xa(k+1) = A xa(k) + B v(k) + E r(k)``, ``y(k) = C xa(k)``, where ``xa`` stacks the
    plant state ``x`` (``n_plant`` entries), the integral state ``z`` (``n_integral`` entries,
    ``z(k+1) = z(k) + r(k) - y(k)``) and, in the Delta-u form, ``u(k-1)`` (``n_input_memory``
    entries); ``v`` is ``Delta u`` in the Delta-u form and ``u`` otherwise.

    Attributes
    ----------
    A, B, E, C : numpy.ndarray
        Augmented matrices.
    n_plant, n_integral, n_input_memory : int
        Sizes of the three parts of ``xa``.
    delta_input : bool
        Whether ``v = Delta u``.
    """

    A: FloatArray
    B: FloatArray
    E: FloatArray
    C: FloatArray
    n_plant: int
    n_integral: int
    n_input_memory: int
    delta_input: bool

    @property
    def n_states(self) -> int:
        """Length of ``xa``."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of plant inputs ``m``."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``p``."""
        return int(self.C.shape[0])

    def state(self, x: Any, z: Any = None, u_prev: Any = None) -> FloatArray:
        """Stack ``[x; z; u(k-1)]`` (parts absent from the model are ignored)."""
        parts = [np.asarray(x, dtype=float).ravel()]
        if self.n_integral:
            parts.append(np.zeros(self.n_integral) if z is None else np.asarray(z, float).ravel())
        if self.n_input_memory:
            memory = np.zeros(self.n_input_memory) if u_prev is None else u_prev
            parts.append(np.asarray(memory, float).ravel())
        return np.concatenate(parts)


def augment_model(model: Any, integral: bool = False, delta_input: bool = False) -> AugmentedModel:
    """Augment a discrete-time model with an integral state and/or the previous input.

    Parameters
    ----------
    model : StateSpace or python-control system
        Discrete-time plant model ``x(k+1) = A x + B u``, ``y = C x`` (``D`` must be zero:
        the input cannot act on the output in the same sample).
    integral : bool
        Add ``z(k+1) = z(k) + r(k) - y(k)`` (Section 2.6.3), one per output.
    delta_input : bool
        Add ``u(k-1)`` as states and take ``Delta u(k) = u(k) - u(k-1)`` as the input (2.199).

    Returns
    -------
    AugmentedModel

    Examples
    --------
    >>> from constrained_control.lti.statespace import StateSpace
    >>> from constrained_control.core.timebase import Discrete
    >>> plant = StateSpace([[0.9]], [[1.0]], [[1.0]], None, Discrete(1.0))
    >>> aug = augment_model(plant, integral=True, delta_input=True)
    >>> aug.A
    array([[ 0.9,  0. ,  1. ],
           [-1. ,  1. ,  0. ],
           [ 0. ,  0. ,  1. ]])
    >>> aug.B.ravel(), aug.E.ravel()
    (array([1., 0., 1.]), array([0., 1., 0.]))
    """
    sys = model if isinstance(model, StateSpace) else as_statespace(model)
    if not sys.timebase.is_discrete:
        raise TimebaseError("model", "a discrete-time model (discretize it first)", sys.timebase)
    if np.any(sys.D != 0):
        raise InvalidArgumentError("model", "a strictly proper model (D = 0)", "D != 0")
    n, m, p = sys.n_states, sys.n_inputs, sys.n_outputs
    nz = p if integral else 0
    nm = m if delta_input else 0
    na = n + nz + nm
    A = np.zeros((na, na))
    B = np.zeros((na, m))
    E = np.zeros((na, p))
    C = np.zeros((p, na))
    A[:n, :n] = sys.A
    C[:, :n] = sys.C
    if integral:
        A[n : n + nz, :n] = -sys.C  # z(k+1) = z(k) + r(k) - C x(k)
        A[n : n + nz, n : n + nz] = np.eye(p)
        E[n : n + nz] = np.eye(p)
    if delta_input:
        # x(k+1) = A x + B u(k-1) + B Delta u(k);  u(k) = u(k-1) + Delta u(k)    (2.199)
        A[:n, n + nz :] = sys.B
        A[n + nz :, n + nz :] = np.eye(m)
        B[:n] = sys.B
        B[n + nz :] = np.eye(m)
    else:
        B[:n] = sys.B
    for value in (A, B, E, C):
        value.setflags(write=False)
    return AugmentedModel(A, B, E, C, n, nz, nm, bool(delta_input))


@dataclass(frozen=True, eq=False)
class Prediction:
    """Affine predictions of the augmented model over the horizon.

    For ``j = 1..N2`` the stacked ``X = [xa(k+1); ...; xa(k+N2)]`` and the plant inputs
    ``U = [u(k); ...; u(k+N2-1)]`` are::

        X = Fx xa(k) + Gv V + Gr R
        U = Ux xa(k) + Uv V

    where ``V`` holds the ``Nu + 1`` free moves (``Delta u`` or ``u``) and ``R = [r(k); ...;
    r(k+N2-1)]`` the references driving the integral state.

    Attributes
    ----------
    model : AugmentedModel
    horizon, control_horizon : int
        ``N2`` and ``Nu``.
    Fx, Gv, Gr : numpy.ndarray
        State predictions (2.106) with the reference term.
    Ux, Uv : numpy.ndarray
        Plant-input sequence.
    """

    model: AugmentedModel
    horizon: int
    control_horizon: int
    Fx: FloatArray
    Gv: FloatArray
    Gr: FloatArray
    Ux: FloatArray
    Uv: FloatArray

    @property
    def n_moves(self) -> int:
        """Number of decision variables ``(Nu + 1) m``."""
        return int(self.Gv.shape[1])

    def states(self, xa: Any, moves: Any, references: Any) -> FloatArray:
        """Predicted ``xa(k+1..k+N2)`` as an ``(N2, n_states)`` array."""
        R = np.asarray(references, float).reshape(-1)
        X = self.Fx @ np.asarray(xa, float) + self.Gv @ np.asarray(moves, float) + self.Gr @ R
        return X.reshape(self.horizon, self.model.n_states)

    def inputs(self, xa: Any, moves: Any) -> FloatArray:
        """Predicted ``u(k..k+N2-1)`` as an ``(N2, m)`` array."""
        U = self.Ux @ np.asarray(xa, float) + self.Uv @ np.asarray(moves, float)
        return U.reshape(self.horizon, self.model.n_inputs)


def predict(model: AugmentedModel, horizon: int, control_horizon: int | None = None) -> Prediction:
    """Build the affine predictions of an augmented model (2.100)-(2.107).

    Parameters
    ----------
    model : AugmentedModel
        From :func:`augment_model`.
    horizon : int
        ``N2``.
    control_horizon : int, optional
        ``Nu`` (default ``N2 - 1``: every move free).

    Returns
    -------
    Prediction

    Examples
    --------
    >>> from constrained_control.lti.statespace import StateSpace
    >>> from constrained_control.core.timebase import Discrete
    >>> aug = augment_model(StateSpace([[1.0]], [[1.0]], [[1.0]], None, Discrete(1.0)))
    >>> pred = predict(aug, horizon=3, control_horizon=0)
    >>> pred.states([0.0], [1.0], [0.0, 0.0, 0.0]).ravel()
    array([1., 2., 3.])
    """
    N2, _, Nu = _check_horizons(horizon, 1, control_horizon)
    na, m = model.n_states, model.n_inputs
    blocking = "zero" if model.delta_input else "hold"
    Fx, Gv = control_horizon_matrices(model.A, model.B, N2, Nu, 1, blocking)  # (2.106)-(2.107)
    _, Gr = prediction_matrices(model.A, model.E, N2, 1)  # reference into the integral state
    nv = (Nu + 1) * m
    Ux = np.zeros((N2 * m, na))
    Uv = np.zeros((N2 * m, nv))
    eye = np.eye(m)
    for i in range(N2):
        rows = slice(i * m, (i + 1) * m)
        if model.delta_input:
            # u(k+i) = u(k-1) + sum_{l <= min(i, Nu)} Delta u(k+l); u(k-1) is a state.
            Ux[rows, na - m :] = eye
            for move in range(min(i, Nu) + 1):
                Uv[rows, move * m : (move + 1) * m] = eye
        else:
            move = min(i, Nu)  # (2.105) u(k+i) = u(k+Nu) for i >= Nu
            Uv[rows, move * m : (move + 1) * m] = eye
    for value in (Fx, Gv, Gr, Ux, Uv):
        value.setflags(write=False)
    return Prediction(model, N2, Nu, Fx, Gv, Gr, Ux, Uv)
