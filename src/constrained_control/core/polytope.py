"""Convex polytopes ``{u : P u <= q}``, the shape of coupled input limits.

The wheel-velocity limits of the mobile robot are such a set (4.31)-(4.32); velocity scaling
and the predictive controllers use it as they use the
:class:`~constrained_control.core.actuator.Actuator` for box limits.

Examples
--------
>>> import numpy as np
>>> from constrained_control.core.polytope import Polytope
>>> box = Polytope.from_box([-1, -1], [1, 1])
>>> box.contains([0.5, -0.5])
True
>>> box.contains([2.0, 0.0])
False
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.validation import as_matrix, as_vector


@dataclass(frozen=True, eq=False)
class Polytope:
    """The set ``{u : P u <= q}``.

    Parameters
    ----------
    P : array_like
        Constraint matrix, shape ``(m, n)``.
    q : array_like
        Right-hand side, shape ``(m,)``; ``inf`` entries are allowed (no constraint).

    Examples
    --------
    >>> Polytope([[1.0, 0.0]], [2.0]).dimension
    2
    """

    P: Any
    q: Any

    def __post_init__(self) -> None:
        matrix = as_matrix(self.P, "P")
        rhs = as_vector(self.q, "q", matrix.shape[0], finite=False)
        if np.any(np.isnan(rhs)):
            raise InvalidArgumentError("q", "numbers or +inf, not NaN")
        matrix.setflags(write=False)
        rhs.setflags(write=False)
        object.__setattr__(self, "P", matrix)
        object.__setattr__(self, "q", rhs)

    @property
    def dimension(self) -> int:
        """Dimension ``n`` of the space the polytope lives in."""
        return int(self.P.shape[1])

    def contains(self, u: Any, tol: float = 1e-9) -> bool:
        """True when ``P u <= q + tol``.

        Parameters
        ----------
        u : array_like
            Point, shape ``(n,)``.
        tol : float
            Allowed violation.
        """
        point = as_vector(u, "u", self.dimension)
        return bool(np.all(self.P @ point <= self.q + tol))

    def violation(self, u: Any) -> float:
        """Largest violation ``max(P u - q)`` (<= 0 inside).

        Examples
        --------
        >>> Polytope.from_box([0], [1]).violation([1.5])
        0.5
        """
        point = as_vector(u, "u", self.dimension)
        return float(np.max(self.P @ point - self.q))

    def largest_scaling(self, direction: Any) -> float:
        """Largest ``gamma >= 0`` with ``gamma * direction`` inside (assumes 0 is inside).

        This is the velocity scaling (4.45) when ``direction`` is the desired command.

        Examples
        --------
        >>> Polytope.from_box([-1], [1]).largest_scaling([4.0])
        0.25
        """
        d = self.P @ as_vector(direction, "direction", self.dimension)
        positive = d > 0
        if not np.any(positive):
            return float(np.inf)
        return float(np.min(self.q[positive] / d[positive]))

    @classmethod
    def from_box(cls, lower: Any, upper: Any) -> Polytope:
        """The box ``lower <= u <= upper`` as a polytope.

        Examples
        --------
        >>> Polytope.from_box([0, 0], [1, 2]).q
        array([1., 2., 0., 0.])
        """
        lo = as_vector(lower, "lower", finite=False)
        hi = as_vector(upper, "upper", lo.size, finite=False)
        eye = np.eye(lo.size)
        return cls(np.vstack([eye, -eye]), np.concatenate([hi, -lo]) + 0.0)
