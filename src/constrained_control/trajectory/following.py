"""Receding-horizon path following along a multi-segment polyline (thesis 4.3.5-4.3.6, Fig 3.5).

The linear receding-horizon follower of the robot package
(:class:`~constrained_control.robot.path_following.RecedingHorizonPathFollower`, (4.52)-(4.69))
handles one corner: two straight sections and the bisector between them (Fig 4.9). A path of
several corners is a chain of such followers, one per corner; the follower of corner ``i``
runs from the start of segment ``i`` until the robot crosses the bisector of the corner
(step 7 of Algorithm 4.3.1), and the follower of corner ``i + 1`` takes over. The last
segment is a straight :class:`~constrained_control.robot.path_following.CornerPath`.

The hand-over is bumpless: the new follower's first section is the old follower's second, so
the distance and heading errors it sees are the same. Its state is seeded with the old
follower's predicted curvature and scaling plans ``Phi``, ``Gamma`` (which the corner
prediction (4.68) uses) instead of a cold start; this matters only when the next corner is
already within the prediction horizon at the hand-over (on segments longer than the
look-ahead ``N T v_des`` seeded and cold starts give the same commands).

The command is ``(v, omega) = gamma (v_des, v_des phi)`` with velocity scaling (4.45); the path
velocity profile of the plan scales it further, ``v = min(gamma, v_n(s)/v_des) v_des`` with
``omega = v phi``: the same xy path, traversed at the planned speed (slow at the start, coming
to rest at the target).

Examples
--------
>>> from constrained_control.trajectory.generation import Polyline
>>> from constrained_control.trajectory.following import PolylineFollower
>>> follower = PolylineFollower(Polyline([[0, 0], [1, 0], [1, 1], [0, 1]]), 0.2, horizon=40)
>>> len(follower.followers), follower.followers[0].path.turn > 0
(3, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.polytope import Polytope
from constrained_control.core.validation import FloatArray, as_positive
from constrained_control.robot.path_following import (
    CornerPath,
    FollowerState,
    RecedingHorizonPathFollower,
)
from constrained_control.trajectory.generation import Polyline


@dataclass(frozen=True)
class PolylineFollowerState:
    """State of :class:`PolylineFollower`: the active corner and that follower's state."""

    corner: int
    follower: FollowerState


class PolylineFollower:
    """A chain of receding-horizon corner followers along a :class:`Polyline`.

    Parameters
    ----------
    path : Polyline
        The path; its corners must turn by less than pi.
    desired_velocity : float
        ``v_des`` [m/s] of the followers' predictions (4.54).
    polytope : Polytope, optional
        Velocity constraints in ``(v, omega)`` for the scaling (4.63); None: unconstrained.
    sample_time : float
        ``T`` [s].
    **settings
        ``horizon``, ``input_weight``, ``heading_weight``, ``scheduling`` of
        :class:`~constrained_control.robot.path_following.RecedingHorizonPathFollower`.
    """

    def __init__(self, path: Polyline, desired_velocity: float, polytope: Polytope | None = None,
                 sample_time: float = 0.04, **settings: Any) -> None:
        self.path = path
        self.desired_velocity = as_positive(desired_velocity, "desired_velocity")
        self.sample_time = as_positive(sample_time, "sample_time")
        headings = [float(h) for h in path.headings]
        corners: list[CornerPath] = [
            CornerPath(path.waypoints[i + 1], headings[i], headings[i + 1])
            for i in range(path.segments - 1)
        ]
        corners.append(CornerPath(path.waypoints[-1], headings[-1]))
        self.followers = [
            RecedingHorizonPathFollower(c, self.desired_velocity, polytope, self.sample_time,
                                        **settings)
            for c in corners
        ]

    def initial_state(self, posture: Any) -> PolylineFollowerState:
        """Start with the follower of the first corner."""
        return PolylineFollowerState(0, self.followers[0].initial_state([0.0], posture))

    def command(self, state: PolylineFollowerState, posture: Any) -> tuple[FloatArray, float]:
        """``(v, omega)`` of the active follower and its scaling ``gamma(0)`` (pure)."""
        follower = self.followers[state.corner]
        u = np.asarray(follower.output(state.follower, [0.0], posture), dtype=float)
        return u, float(u[0]) / self.desired_velocity

    def advance(self, state: PolylineFollowerState, posture: Any,
                applied: Any) -> PolylineFollowerState:
        """Update the active follower; hand over to the next corner when it has switched."""
        follower = self.followers[state.corner]
        inner = follower.update(state.follower, [0.0], posture, applied)
        if inner.section == 1 and state.corner + 1 < len(self.followers):
            # bumpless hand-over: seed the next follower with the current plans (4.68)
            seeded = FollowerState(0, inner.curvature_plan, inner.scaling_plan)
            return PolylineFollowerState(state.corner + 1, seeded)
        return PolylineFollowerState(state.corner, inner)
