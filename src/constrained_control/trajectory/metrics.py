"""Measures of a trajectory-execution run: tracking error, path deviation, completion time.

Chapter 3 of the thesis judges trajectory execution qualitatively: the reference "winds up"
and the tracking error grows under saturation (Section 3.3); a welding robot needs path
accuracy, an AGV the time to the target (Section 3.2). These functions put numbers on the
three: the distance between the robot and its reference point, the distance between the
robot and the path, and the time at which the robot reaches the target.

Examples
--------
>>> import numpy as np
>>> from constrained_control.trajectory.generation import Polyline
>>> from constrained_control.trajectory.metrics import path_deviation, tracking_errors
>>> robot = np.array([[0.0, 0.1], [1.0, -0.2]])
>>> tracking_errors(robot, [[0.0, 0.0], [1.0, 0.0]]).round(3)
array([0.1, 0.2])
>>> round(path_deviation(Polyline([[0, 0], [2, 0]]), robot), 3)
0.2
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from constrained_control.core.errors import DimensionError
from constrained_control.core.validation import FloatArray
from constrained_control.trajectory.generation import Polyline


def _xy(values: Any, name: str) -> FloatArray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] < 2:
        raise DimensionError(name, "(N, 2) or (N, 3)", array.shape)
    return array[:, :2]


def tracking_errors(positions: Any, references: Any) -> FloatArray:
    """Distance between the robot and its reference point at every sample [m].

    Parameters
    ----------
    positions : array_like, shape (N, 2) or (N, 3)
        Robot positions (or postures).
    references : array_like, shape (N, 2)
        Reference points.
    """
    p, r = _xy(positions, "positions"), _xy(references, "references")
    if p.shape != r.shape:
        raise DimensionError("references", p.shape, r.shape)
    return np.asarray(np.hypot(*(p - r).T))


def path_deviation(path: Polyline, positions: Any) -> float:
    """Largest distance between the robot and the path over the run [m]."""
    return max(path.distance(p) for p in _xy(positions, "positions"))


def completion_time(times: Any, positions: Any, target: Any, tolerance: float) -> float:
    """First time at which the robot is within ``tolerance`` of ``target`` [s]; ``inf`` if never.

    Examples
    --------
    >>> completion_time([0.0, 1.0, 2.0], [[0, 0], [0.5, 0], [0.99, 0]], [1.0, 0.0], 0.02)
    2.0
    """
    t = np.asarray(times, dtype=float)
    p = _xy(positions, "positions")
    goal = np.asarray(target, dtype=float)[:2]
    inside = np.hypot(*(p - goal).T) <= tolerance
    return float(t[int(np.argmax(inside))]) if np.any(inside) else math.inf
