"""Suboptimal constrained predictive control by interpolation (Section 2.3.6).

Kouvaritakis et al. (1998) and Poulsen et al. (1999) renounce the optimal QP solution for a
cheaper one: the interpolation between the unconstrained optimum ``V* = -H^-1 f`` and a
solution ``V_f`` known to be feasible::

    V(alpha) = V_f + alpha (V* - V_f),   alpha = max { a in [0, 1] : V(a) feasible }

The feasible set is convex, so ``V(alpha)`` is feasible for every ``alpha`` up to the largest
one, which a ratio test over the rows finds in closed form (no iterations). The cost is a convex
quadratic along the segment, decreasing up to ``V*``, so the largest feasible ``alpha`` is also
the best point of the segment. The known feasible solution is the previous plan shifted one
sample (the warm start the controller passes), or, failing that, zero moves (in the Delta-u
form: hold the input).

:class:`InterpolationSolver` is a QP backend, so the suboptimal controller is
``PredictiveController(problem, solver=InterpolationSolver.factory(report_gap=True))`` with
the whole infeasibility policy of the optimal one. With ``report_gap`` it also solves the
optimal QP (DAQP) and reports ``cost_gap = J(V(alpha)) - J(V_opt) >= 0`` in ``info``.

Examples
--------
>>> import numpy as np
>>> from constrained_control.mpc.solvers import QPData
>>> from constrained_control.mpc.suboptimal import InterpolationSolver
>>> qp = QPData(np.eye(1), np.zeros((0, 1)), np.full(1, -1.0), np.full(1, 1.0))
>>> solution = InterpolationSolver(qp).solve(np.array([-4.0]), np.zeros(0), np.zeros(0))
>>> solution.x, solution.extra["alpha"]
(array([1.]), 0.25)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from constrained_control.core.validation import FloatArray
from constrained_control.mpc.solvers import DaqpSolver, QPSolution, QPSolver, WarmStart


def largest_step(
    A: FloatArray, lower: FloatArray, upper: FloatArray, start: FloatArray, direction: FloatArray,
    tolerance: float = 1e-12,
) -> float:
    """Largest ``alpha`` in ``[0, 1]`` with ``lower <= A (start + alpha direction) <= upper``.

    ``start`` must be feasible; the ratio test of the interpolation.

    Examples
    --------
    >>> import numpy as np
    >>> largest_step(np.eye(1), np.array([-1.0]), np.array([1.0]), np.zeros(1), np.array([4.0]))
    0.25
    """
    if A.shape[0] == 0:
        return 1.0
    base = A @ start
    rate = A @ direction
    alpha = 1.0
    up = rate > tolerance
    if np.any(up):
        alpha = min(alpha, float(np.min((upper[up] - base[up]) / rate[up])))
    down = rate < -tolerance
    if np.any(down):
        alpha = min(alpha, float(np.min((lower[down] - base[down]) / rate[down])))
    return max(0.0, alpha)


class InterpolationSolver(QPSolver):
    """Interpolation between the unconstrained optimum and a feasible solution (2.3.6).

    Parameters
    ----------
    qp : QPData or DenseQP
        The constant QP data.
    report_gap : bool
        Also solve the optimal QP with DAQP and report the cost gap (costs one QP solve; for
        evaluation, not for the real-time loop).
    feasibility_tolerance : float
        Largest constraint violation accepted for the candidate feasible solutions.

    Examples
    --------
    >>> import numpy as np
    >>> from constrained_control.mpc.solvers import QPData
    >>> qp = QPData(np.eye(2), np.zeros((0, 2)), np.full(2, -1.0), np.full(2, 1.0))
    >>> s = InterpolationSolver(qp, report_gap=True).solve(np.array([-4.0, 0.0]), np.zeros(0),
    ...                                                    np.zeros(0))
    >>> round(s.extra["cost_gap"], 6)
    0.0
    """

    name = "interpolation"

    def __init__(self, qp: Any, report_gap: bool = False,
                 feasibility_tolerance: float = 1e-9) -> None:
        H = np.asarray(qp.H, dtype=float)
        self._H = H
        self._factor = np.linalg.cholesky(H)
        self._A = np.asarray(qp.A, dtype=float).reshape(-1, H.shape[0])
        self._vlo = np.asarray(qp.variable_lower, dtype=float)
        self._vhi = np.asarray(qp.variable_upper, dtype=float)
        self.n, self.m = H.shape[0], self._A.shape[0]
        self.tolerance = float(feasibility_tolerance)
        self._optimal = DaqpSolver(qp) if report_gap else None

    @classmethod
    def factory(cls, **options: Any) -> Callable[[Any], InterpolationSolver]:
        """A factory ``qp -> InterpolationSolver`` for ``PredictiveController(solver=...)``."""
        return lambda qp: cls(qp, **options)

    def _violation(self, V: FloatArray, lower: FloatArray, upper: FloatArray) -> float:
        AV = self._A @ V
        parts = [AV - upper, lower - AV, V - self._vhi, self._vlo - V]
        return max((float(np.max(x)) if x.size else -np.inf) for x in parts)

    def cost(self, V: FloatArray, f: FloatArray) -> float:
        """``1/2 V'HV + f'V``."""
        return float(0.5 * V @ self._H @ V + f @ V)

    def solve(
        self, f: FloatArray, lower: FloatArray, upper: FloatArray, warm: WarmStart | None = None
    ) -> QPSolution:
        f = np.asarray(f, dtype=float)
        # V* = -H^-1 f by the Cholesky factor computed once
        unconstrained = -np.linalg.solve(self._factor.T, np.linalg.solve(self._factor, f))
        candidates = []
        if warm is not None and warm.x is not None and np.all(np.isfinite(warm.x)):
            candidates.append(("shifted plan", np.asarray(warm.x, dtype=float)))
        candidates.append(("zero moves", np.zeros(self.n)))
        zeros = np.zeros(self.n, np.int8), np.zeros(self.m, np.int8)
        for label, feasible in candidates:
            if self._violation(feasible, lower, upper) > self.tolerance:
                continue
            direction = unconstrained - feasible
            rows = np.vstack([self._A, np.eye(self.n)])
            alpha = largest_step(rows, np.concatenate([lower, self._vlo]),
                                 np.concatenate([upper, self._vhi]), feasible, direction)
            V = feasible + alpha * direction
            extra: dict[str, Any] = {"alpha": alpha, "feasible_start": label}
            status = "optimal" if alpha >= 1.0 else "suboptimal"
            if self._optimal is not None:
                best = self._optimal.solve(f, lower, upper)
                if best.success:
                    extra["cost_gap"] = max(0.0, self.cost(V, f) - self.cost(best.x, f))
                    extra["optimal_first_move_difference"] = float(
                        np.max(np.abs(V[:1] - best.x[:1])))
            return QPSolution(V, status, 0, *zeros, self.name, extra)
        return QPSolution(np.full(self.n, np.nan), "infeasible", 0, *zeros, self.name,
                          {"alpha": float("nan"), "feasible_start": "none"})
