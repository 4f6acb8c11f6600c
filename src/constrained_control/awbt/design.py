"""Choices of the anti-windup gain ``M`` (thesis section 2.2, (2.22)-(2.53), (2.189)).

Observer-based anti-windup feeds the mismatch between applied and commanded input back into
the controller state, ``xc' = F xc + Gr r - Gy y + M (u_hat - u)`` (2.22). While the input is
saturated, the controller runs with the dynamics ``F - M H`` (2.23), (2.189). Each function here
chooses ``M`` by one method of the thesis and returns an :class:`AwbtDesign` holding ``M``,
the eigenvalues of ``F - M H`` computed from it, and a stability verdict:

* :func:`place_gain` / :func:`astrom_gain`: place ``eig(F - M H)`` at given poles
  (Astrom and Rundqwist 1989), by pole placement on the dual pair ``(F^T, H^T)``;
* :func:`kapoor_gain`: Kapoor, Teel and Daoutidis (1998), (2.32)-(2.41), from an ordered real
  Schur form of the closed loop, ``M = -T2^-1 T1 B`` (sign as derived in DETAILS.md 1.4);
* :func:`hanus_gain`: Hanus conditioning, ``M = Gr Jr^-1`` (2.42)-(2.49);
* :func:`cautious_gain` / :func:`cautious_locus`: conditioning with cautiousness,
  ``M = Gr (Jr + gamma I)^-1`` (2.50)-(2.53);
* :func:`slowest_poles_gain`: the thesis's own rule, ``eig(F - M H)`` at the ``nc`` slowest
  poles of the unconstrained closed loop (L1624-1627).

Examples
--------
The 2-DoF PID of the double tank (DETAILS.md 1.3) and its Hanus gain (DETAILS.md 1.4):

>>> import numpy as np
>>> from constrained_control.awbt.statespace import TwoDofController
>>> from constrained_control.awbt.design import hanus_gain
>>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]], Gy=[[1], [-5 / 3]],
...                        H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
>>> design = hanus_gain(pid)
>>> np.round(design.M.ravel(), 5)
array([ 0.03774, -0.06289])
>>> np.round(design.eigenvalues, 4)
array([-0.0118-0.0379j, -0.0118+0.0379j])
>>> design.stable
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

from constrained_control.awbt.statespace import TwoDofController
from constrained_control.core.errors import (
    ArgumentTypeError,
    DesignError,
    DimensionError,
    InvalidArgumentError,
)
from constrained_control.core.timebase import Discrete, Timebase
from constrained_control.core.validation import FloatArray
from constrained_control.lti.statespace import StateSpace, as_statespace

__all__ = [
    "AwbtDesign",
    "astrom_gain",
    "cautious_gain",
    "cautious_locus",
    "design_from_gain",
    "hanus_gain",
    "is_stable",
    "kapoor_gain",
    "place_gain",
    "slowest_poles",
    "slowest_poles_gain",
]


@dataclass(frozen=True, eq=False)
class AwbtDesign:
    """An anti-windup gain with the saturated-mode dynamics it gives.

    Parameters
    ----------
    method : str
        Name of the design method (``"astrom"``, ``"kapoor"``, ``"hanus"``, ``"cautious"``,
        ``"slowest"``, ``"none"``, ...).
    M : numpy.ndarray, shape (nc, nu)
        The anti-windup gain of (2.22).
    eigenvalues : numpy.ndarray, complex, shape (nc,)
        ``eig(F - M H)`` computed from ``M``, sorted by real part then imaginary part.
    stable : bool
        ``F - M H`` is stable: all real parts < 0 (continuous design) or all moduli < 1
        (discrete design).
    note : str
        Free text (parameters of the method, warnings).

    Examples
    --------
    >>> import numpy as np
    >>> d = AwbtDesign("none", np.zeros((1, 1)), np.array([0j]), False)
    >>> d.stable
    False
    """

    method: str
    M: FloatArray
    eigenvalues: np.ndarray
    stable: bool
    note: str = ""


# -- helpers ---------------------------------------------------------------------------------
def _check_controller(controller: Any) -> TwoDofController:
    if not isinstance(controller, TwoDofController):
        raise ArgumentTypeError("controller", "a TwoDofController", controller)
    if controller.n_states == 0:
        raise DesignError("controller: a static controller (nc = 0) has no anti-windup gain M")
    return controller


def _plant_system(plant: Any) -> StateSpace:
    """A plant as :class:`StateSpace` (accepts LinearPlant through its ``system``)."""
    system = getattr(plant, "system", None)
    if isinstance(system, StateSpace):
        return system
    return as_statespace(plant)


def is_stable(eigenvalues: Any, timebase: Timebase) -> bool:
    """Stability verdict of a set of eigenvalues for a timebase.

    Parameters
    ----------
    eigenvalues : array_like
        Eigenvalues (complex).
    timebase : Continuous or Discrete
        Continuous: all real parts < 0. Discrete: all moduli < 1.

    Examples
    --------
    >>> from constrained_control.core.timebase import Continuous, Discrete
    >>> is_stable([-1.0, 0.0], Continuous()), is_stable([0.5j], Discrete(0.1))
    (False, True)
    """
    values = np.asarray(eigenvalues, dtype=complex)
    if isinstance(timebase, Discrete):
        return bool(np.all(np.abs(values) < 1.0))
    return bool(np.all(values.real < 0.0))


def _sorted(values: Any) -> np.ndarray:
    return np.sort_complex(np.asarray(values, dtype=complex))


def _clean(values: Any) -> np.ndarray:
    """Sorted eigenvalues with round-off imaginary parts (a split repeated root) set to zero."""
    result = np.asarray(values, dtype=complex).copy()
    scale = max(1.0, float(np.max(np.abs(result)))) if result.size else 1.0
    tiny = np.abs(result.imag) < 1e-7 * scale
    result[tiny] = result[tiny].real
    return _sorted(result)


def design_from_gain(
    controller: TwoDofController, M: Any, method: str = "user", note: str = ""
) -> AwbtDesign:
    """Wrap a given gain ``M`` as an :class:`AwbtDesign` (eigenvalues of ``F - M H`` computed).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    M : array_like, shape (nc, nu), or None
        The anti-windup gain; ``None`` is zero (no anti-windup).
    method : str
        Name to record.
    note : str
        Free text.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> design_from_gain(pi, None, "none").eigenvalues
    array([0.+0.j])
    """
    ctrl = _check_controller(controller)
    gain = ctrl.check_gain(M).copy()
    gain.setflags(write=False)
    eigenvalues = _clean(np.linalg.eigvals(ctrl.anti_windup_matrix(gain)))  # (2.23), (2.189)
    eigenvalues.setflags(write=False)
    return AwbtDesign(method, gain, eigenvalues, is_stable(eigenvalues, ctrl.timebase), note)


def _check_poles(poles: Any, count: int, name: str = "poles") -> np.ndarray:
    values = np.atleast_1d(np.asarray(poles, dtype=complex))
    if values.ndim != 1 or values.size != count:
        raise DimensionError(name, f"({count},)", values.shape)
    if not np.all(np.isfinite(values)):
        raise InvalidArgumentError(name, "finite poles")
    scale = max(1.0, float(np.max(np.abs(values))))
    if not np.allclose(_sorted(values), _sorted(values.conj()), rtol=0, atol=1e-9 * scale):
        raise InvalidArgumentError(name, "complex poles in conjugate pairs", poles)
    return values


def _real_polynomial(poles: np.ndarray) -> FloatArray:
    return np.real(np.poly(poles))


def _ackermann(A: FloatArray, b: FloatArray, poles: np.ndarray) -> FloatArray:
    """Single-input gain ``k`` with ``eig(A - b k) = poles`` (Ackermann's formula).

    ``k = e_n^T Wc^-1 p(A)`` with the controllability matrix ``Wc = [b, A b, ..., A^(n-1) b]``.
    Exact for repeated poles (where the eigenstructure methods of ``place_poles`` do not apply).
    """
    n = A.shape[0]
    columns = [b[:, 0]]
    for _ in range(n - 1):
        columns.append(A @ columns[-1])
    Wc = np.column_stack(columns)
    coefficients = _real_polynomial(poles)
    pA = np.zeros_like(A)
    for c in coefficients:                       # Horner: p(A) = (...(A + c1 I) A + ...) + cn I
        pA = pA @ A + c * np.eye(n)
    selector = np.zeros(n)
    selector[-1] = 1.0
    row = np.linalg.solve(Wc.T, selector)        # e_n^T Wc^-1
    return (row @ pA).reshape(1, n)


def _observability_rank(F: FloatArray, H: FloatArray) -> int:
    n = F.shape[0]
    blocks = [H]
    for _ in range(n - 1):
        blocks.append(blocks[-1] @ F)
    obs = np.vstack(blocks)
    scale = max(1.0, float(np.linalg.norm(obs)))
    return int(np.linalg.matrix_rank(obs, tol=1e-10 * scale))


# -- pole placement (Astrom and Rundqwist) ----------------------------------------------------
def place_gain(controller: TwoDofController, poles: Any, method: str = "astrom") -> AwbtDesign:
    """Choose ``M`` so that ``eig(F - M H)`` are the given poles (Astrom and Rundqwist 1989).

    Pole placement on the dual pair: ``eig(F - M H) = eig(F^T - H^T M^T)``, so ``M^T`` is the
    state-feedback gain that places ``(F^T, H^T)``. For one input the gain is unique and is
    computed by Ackermann's formula when a pole is repeated (for example ``(-0.05, -0.05)``),
    otherwise by :func:`scipy.signal.place_poles` (which also serves several inputs).

    Parameters
    ----------
    controller : TwoDofController
        The linear design ``(F, Gr, Gy, H, Jr, Jy)``.
    poles : array_like, shape (nc,)
        Wanted eigenvalues of ``F - M H`` (complex ones in conjugate pairs; z-plane values for
        a discrete design).
    method : str
        Name recorded in the result.

    Returns
    -------
    AwbtDesign
        ``M``, ``eig(F - M H)`` computed from it, stability verdict.

    Raises
    ------
    DesignError
        ``(F, H)`` is not observable (the poles cannot be placed), or a pole's multiplicity
        exceeds the number of inputs for a multi-input design.

    Examples
    --------
    The Astrom design of the double-tank PID (DETAILS.md 1.4, ``Ma``):

    >>> import numpy as np
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]],
    ...                        Gy=[[1], [-5 / 3]], H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
    >>> np.round(place_gain(pid, [-0.05, -0.05]).M.ravel(), 5)
    array([ 0.06   , -0.04817])
    """
    ctrl = _check_controller(controller)
    nc, nu = ctrl.n_states, ctrl.input_size
    targets = _check_poles(poles, nc)
    F, H = np.asarray(ctrl.F), np.asarray(ctrl.H)
    if _observability_rank(F, H) < nc:
        raise DesignError(
            "controller: (F, H) is not observable, so eig(F - M H) cannot be placed freely"
        )
    A_dual, B_dual = F.T, H.T                    # eig(F - M H) = eig(F^T - H^T M^T)
    scale = max(1.0, float(np.max(np.abs(targets))))
    multiplicity = max(
        int(np.sum(np.abs(targets - p) <= 1e-9 * scale)) for p in targets
    )
    if nu == 1 and (multiplicity > 1 or nc == 1):
        gain_T = _ackermann(A_dual, B_dual, targets)
    else:
        if multiplicity > np.linalg.matrix_rank(B_dual):
            raise DesignError(
                f"poles: a pole repeated {multiplicity} times cannot be placed with "
                f"rank(H) = {np.linalg.matrix_rank(B_dual)} inputs"
            )
        try:
            result = scipy.signal.place_poles(A_dual, B_dual, targets, method="YT")
        except ValueError as exc:
            raise DesignError(f"poles: pole placement failed ({exc})") from exc
        gain_T = np.asarray(result.gain_matrix, dtype=float)
    M = gain_T.T
    design = design_from_gain(ctrl, M, method, note=f"placed at {np.round(targets, 6).tolist()}")
    # Check through the characteristic polynomial: eigenvalues of a repeated root are only
    # computable to eps^(1/multiplicity), its polynomial coefficients to round-off.
    achieved = np.poly(ctrl.anti_windup_matrix(design.M))
    wanted = _real_polynomial(targets)
    size = np.abs(wanted) + scale ** np.arange(nc + 1)
    if not np.all(np.abs(achieved - wanted) <= 1e-6 * size):
        raise DesignError(
            f"poles: placement is ill-conditioned (wanted {_sorted(targets)}, "
            f"got {design.eigenvalues})"
        )
    return design


def astrom_gain(controller: TwoDofController, poles: Any) -> AwbtDesign:
    """Astrom and Rundqwist's (1989) design: ``eig(F - M H)`` at chosen poles.

    Same as :func:`place_gain` with ``method="astrom"``. The thesis uses ``(-0.05, -0.05)`` for
    the double-tank PID (L1615-1618).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    poles : array_like, shape (nc,)
        Wanted eigenvalues of ``F - M H``.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> astrom_gain(pi, [-1.0]).M
    array([[2.]])
    """
    return place_gain(controller, poles, method="astrom")


# -- closed-loop poles -------------------------------------------------------------------------
def _closed_loop_eigenvalues(controller: TwoDofController, plant: Any) -> np.ndarray:
    Acl, _, _ = controller.closed_loop(_plant_system(plant))
    return np.linalg.eigvals(Acl)


def _modulus_key(values: np.ndarray, timebase: Timebase) -> np.ndarray:
    # "Fast" = far from the stability boundary's origin: |s| in continuous time; for a
    # discrete design the equivalent is |log z| (a pole near z = 1 is slow).
    if isinstance(timebase, Discrete):
        with np.errstate(divide="ignore"):
            return np.abs(np.log(values.astype(complex)))
    return np.abs(values)


def _pick(
    values: np.ndarray, count: int, fastest: bool, timebase: Timebase, what: str
) -> np.ndarray:
    key = _modulus_key(values, timebase)
    order = np.lexsort((values.imag, values.real, -key if fastest else key))
    chosen = values[order[:count]]
    rest = values[order[count:]]
    scale = max(1.0, float(np.max(np.abs(values))))
    if chosen.size and rest.size:
        for value in chosen:
            if abs(value.imag) > 1e-9 * scale:
                partner = value.conjugate()
                if np.min(np.abs(chosen - partner)) > 1e-7 * scale:
                    raise DesignError(
                        f"plant: the {count} {what} closed-loop poles split the complex pair "
                        f"{value:.6g}, {partner:.6g}; give the poles explicitly"
                    )
    return chosen


def slowest_poles(controller: TwoDofController, plant: Any) -> np.ndarray:
    """The ``nc`` slowest poles (by modulus) of the unconstrained closed loop (2.32).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    plant : StateSpace, LinearPlant or python-control system
        The plant ``(A, B, C)``.

    Examples
    --------
    >>> import numpy as np
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]],
    ...                        Gy=[[1], [-5 / 3]], H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
    >>> plant = ([[-0.015, 0], [0.015, -0.015]], [[0.05], [0]], [[0, 1]])
    >>> np.round(slowest_poles(pid, plant), 4)
    array([-0.0257-0.0386j, -0.0257+0.0386j])
    """
    ctrl = _check_controller(controller)
    values = _closed_loop_eigenvalues(ctrl, plant)
    return _sorted(_pick(values, ctrl.n_states, False, ctrl.timebase, "slowest"))


def slowest_poles_gain(controller: TwoDofController, plant: Any) -> AwbtDesign:
    """The thesis's rule: ``eig(F - M H)`` at the ``nc`` slowest unconstrained closed-loop poles.

    The slowest poles (smallest modulus) of the closed loop (2.32) are placed as the
    saturated-mode controller dynamics (L1624-1627). For the double-tank PID this gives
    ``-0.02574 +/- 0.03860i`` and ``M = (0.05167, -0.05766)``; the thesis prints
    ``M = (0.05161, -0.05768)``, which is (2.189) at the rounded poles ``-0.0257 +/- 0.0386i``
    (DETAILS.md 1.4, ``Ms``).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    plant : StateSpace, LinearPlant or python-control system
        The plant ``(A, B, C)``.

    Examples
    --------
    >>> import numpy as np
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]],
    ...                        Gy=[[1], [-5 / 3]], H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
    >>> plant = ([[-0.015, 0], [0.015, -0.015]], [[0.05], [0]], [[0, 1]])
    >>> np.round(slowest_poles_gain(pid, plant).M.ravel(), 5)
    array([ 0.05167, -0.05766])
    """
    ctrl = _check_controller(controller)
    return place_gain(ctrl, slowest_poles(ctrl, plant), method="slowest")


# -- Kapoor, Teel and Daoutidis ---------------------------------------------------------------
def kapoor_gain(
    controller: TwoDofController, plant: Any, poles: Sequence[complex] | None = None
) -> AwbtDesign:
    """Kapoor, Teel and Daoutidis's (1998) gain from an ordered real Schur form, (2.32)-(2.41).

    The unconstrained closed loop ``z' = Acl z + Bcl r + Mcl (u_hat - u)``, ``Mcl = [B; M]``
    (2.32)-(2.33), is brought to real Schur form ``Acl = U S U^T`` with the ``nc`` chosen poles
    last on the diagonal. The rows ``T = [0 I] U^-1`` span a left invariant subspace,
    ``T Acl = S22 T``. Choosing ``M`` with ``T Mcl = T1 B + T2 M = 0``, i.e.

        ``M = -T2^-1 T1 B``                                                   (2.41)

    (sign as derived and verified in DETAILS.md 1.4; the sign is lost in the text), makes the
    modes ``w = T z`` blind to saturation: ``w' = S22 w + T Bcl r``. With ``u`` saturated the
    loop matrix is block triangular with blocks ``A`` and ``F - M H``, so ``eig(F - M H)``
    equals the chosen poles (when they are not poles of the plant).

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    plant : StateSpace, LinearPlant or python-control system
        The plant ``(A, B, C)`` (``D = 0``).
    poles : sequence of complex, optional
        The ``nc`` closed-loop poles to keep (each is matched to the nearest eigenvalue of
        ``Acl``; conjugate pairs together). Default: the ``nc`` fastest by modulus.

    Returns
    -------
    AwbtDesign

    Raises
    ------
    DesignError
        The chosen poles split a complex pair or cannot be separated from the other poles,
        or ``T2`` is singular.

    Examples
    --------
    >>> import numpy as np
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]],
    ...                        Gy=[[1], [-5 / 3]], H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
    >>> plant = ([[-0.015, 0], [0.015, -0.015]], [[0.05], [0]], [[0, 1]])
    >>> d = kapoor_gain(pid, plant)
    >>> np.round(d.eigenvalues.real, 4)
    array([-0.2549, -0.0569])
    >>> np.round(d.M.ravel(), 5)
    array([ 0.34837, -0.01301])

    The thesis prints ``M = (0.34809, -0.01301)``: (2.189) evaluated at the rounded poles
    ``(-0.2549, -0.0569)``; the exact poles give ``m1 = 0.34837``.
    """
    ctrl = _check_controller(controller)
    system = _plant_system(plant)
    Acl, _, _ = ctrl.closed_loop(system)                     # (2.32)
    B = np.asarray(system.B)
    n, nc = system.n_states, ctrl.n_states
    values = np.linalg.eigvals(Acl)
    scale = max(1.0, float(np.max(np.abs(values))))
    if poles is None:
        chosen = _pick(values, nc, True, ctrl.timebase, "fastest")
    else:
        wanted = _check_poles(poles, nc)
        available = list(values)
        picked = []
        for p in wanted:
            index = int(np.argmin(np.abs(np.asarray(available) - p)))
            if abs(available[index] - p) > 1e-3 * max(1.0, abs(p)):
                raise DesignError(
                    f"poles: {p:.6g} is not a closed-loop pole (nearest {available[index]:.6g})"
                )
            picked.append(available.pop(index))
        chosen = np.asarray(picked)
    others = np.asarray([v for v in values if np.min(np.abs(chosen - v)) > 0] if chosen.size
                        else values)
    if others.size != n:
        # Coincident values in both groups (a multiple pole split between them).
        raise DesignError(
            "poles: the chosen closed-loop poles coincide with other closed-loop poles; "
            "the Schur ordering cannot separate them"
        )

    def keep_first(re: float, im: float) -> bool:
        # Eigenvalues NOT chosen go to the leading block, so the chosen ones end last.
        value = complex(re, im)
        return bool(np.min(np.abs(others - value)) < np.min(np.abs(chosen - value)))

    S, U, sdim = scipy.linalg.schur(Acl, output="real", sort=keep_first)
    if sdim != n:
        raise DesignError(
            f"poles: the Schur reordering kept {sdim} leading eigenvalues, expected {n}"
        )
    S22 = S[n:, n:]
    kept = _sorted(np.linalg.eigvals(S22))
    if not np.allclose(kept, _sorted(chosen), rtol=0, atol=1e-6 * scale):
        raise DesignError(f"poles: the reordered Schur block has {kept}, expected {chosen}")
    T = U[:, n:].T                                  # T = [0 I] U^-1, U orthogonal
    T1, T2 = T[:, :n], T[:, n:]
    if np.linalg.cond(T2) > 1e12:
        raise DesignError("plant: T2 (last nc columns of T = [0 I] U^-1) is singular")
    M = -np.linalg.solve(T2, T1 @ B)                # (2.41) M = -T2^-1 T1 B
    note = f"closed-loop poles kept: {np.round(_sorted(chosen), 6).tolist()}"
    return design_from_gain(ctrl, M, "kapoor", note)


# -- Hanus conditioning and cautiousness ------------------------------------------------------
def _square_jr(ctrl: TwoDofController) -> FloatArray:
    Jr = np.asarray(ctrl.Jr)
    if Jr.shape[0] != Jr.shape[1]:
        raise DesignError(
            f"Jr: conditioning needs a square Jr (as many references as inputs), got shape "
            f"{Jr.shape}"
        )
    return Jr


def hanus_gain(controller: TwoDofController) -> AwbtDesign:
    """Hanus conditioning as observer-based anti-windup: ``M = Gr Jr^-1`` (2.42)-(2.49).

    Conditioning computes the realizable reference ``r_r = r + Jr^-1 (u_hat - u)`` (2.45);
    substituting it in the controller gives (2.23) with ``M = Gr Jr^-1`` (2.47).

    Parameters
    ----------
    controller : TwoDofController
        The linear design; ``Jr`` must be square and nonsingular (no delay from reference to
        output, Hanus and Peng 1992).

    Raises
    ------
    DesignError
        ``Jr`` is not square or is singular.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> hanus_gain(pi).M
    array([[0.5]])
    """
    ctrl = _check_controller(controller)
    Jr = _square_jr(ctrl)
    if np.linalg.matrix_rank(Jr) < Jr.shape[0] or np.linalg.cond(Jr) > 1e12:
        raise DesignError(
            "Jr: Hanus conditioning needs a nonsingular Jr (no time delay from reference to "
            "controller output); use cautious_gain(controller, gamma > 0) instead"
        )
    M = np.linalg.solve(Jr.T, np.asarray(ctrl.Gr).T).T        # (2.47) M = Gr Jr^-1
    return design_from_gain(ctrl, M, "hanus")


def cautious_gain(controller: TwoDofController, gamma: float) -> AwbtDesign:
    """Conditioning with cautiousness: ``M = Gr (Jr + gamma I)^-1`` (2.50)-(2.53).

    ``gamma = 0`` is Hanus conditioning; ``gamma -> inf`` removes the conditioning (``M -> 0``).

    Parameters
    ----------
    controller : TwoDofController
        The linear design; ``Jr`` must be square.
    gamma : float
        Cautiousness, ``>= 0`` (Walgama et al. 1992).

    Raises
    ------
    DesignError
        ``Jr`` is not square, or ``Jr + gamma I`` is singular.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> cautious_gain(pi, 2.0).M
    array([[0.25]])
    """
    ctrl = _check_controller(controller)
    Jr = _square_jr(ctrl)
    try:
        value = float(gamma)
    except (TypeError, ValueError) as exc:
        raise ArgumentTypeError("gamma", "a number >= 0", gamma) from exc
    if not np.isfinite(value) or value < 0:
        raise InvalidArgumentError("gamma", "a finite number >= 0", gamma)
    shifted = Jr + value * np.eye(Jr.shape[0])
    if np.linalg.matrix_rank(shifted) < Jr.shape[0] or np.linalg.cond(shifted) > 1e12:
        raise DesignError(f"Jr: Jr + gamma I is singular for gamma = {value}")
    M = np.linalg.solve(shifted.T, np.asarray(ctrl.Gr).T).T   # (2.51) M = Gr (Jr + gamma I)^-1
    return design_from_gain(ctrl, M, "cautious", note=f"gamma = {value:g}")


def cautious_locus(controller: TwoDofController, gammas: Any) -> np.ndarray:
    """Eigenvalues of ``F - Gr (Jr + gamma I)^-1 H`` along a list of cautiousness values.

    The root locus of Fig 2.24: for the double-tank PID it starts at the Hanus eigenvalues
    ``-0.0118 +/- 0.0379i`` (gamma = 0), meets the real axis near ``-0.036`` (gamma ~ 5) and
    ends at ``eig(F) = (0, -1/3)`` as gamma grows.

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    gammas : array_like, shape (k,)
        Cautiousness values, each ``>= 0``.

    Returns
    -------
    numpy.ndarray, complex, shape (k, nc)
        Row ``i``: the sorted eigenvalues for ``gammas[i]``.

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    >>> cautious_locus(pi, [0.0, 2.0]).real
    array([[-0.25 ],
           [-0.125]])
    """
    ctrl = _check_controller(controller)
    values = np.atleast_1d(np.asarray(gammas, dtype=float))
    if values.ndim != 1:
        raise DimensionError("gammas", "(k,)", values.shape)
    return np.array([cautious_gain(ctrl, g).eigenvalues for g in values]).reshape(
        values.size, ctrl.n_states
    )
