"""Event-based trajectory generation (thesis Section 3.3, Fig 3.4, the first task description).

The generation module of Fig 3.4 is sampled on events only: at the start of a mission and when
re-planning is needed. From the task criteria and the initial and target positions it outputs

* a **path**: a multi-segment polyline with sharp corners (:class:`Polyline`), parameterized by
  its arc length ``s`` [m];
* a **velocity profile**: the nominal path speed ``ds/dt = v_n(s)`` [m/s]
  (:class:`VelocityProfile`), limited by a cruise speed, a speed at every corner and an
  acceleration, and starting from a given speed (non-zero on re-planning, so the transfer
  needs no stop, Section 3.3.1);
* a **target**: the goal posture ``(x, y, theta)`` at the end of the path;
* the **constraints** the plan assumes: the wheel-velocity polytope ``P u <= q`` of (4.31).

Together these are a :class:`Plan`. The traditional, time-based scheme (Fig 3.3) turns the plan
into a time history of references, ``s_n(t)`` (:meth:`Plan.nominal_position`); the closed-loop
executor (:mod:`~constrained_control.trajectory.execution`) uses the path and the profile and
decides the timing on line.

Examples
--------
>>> from constrained_control.trajectory.generation import TaskCriteria, TrajectoryGenerator
>>> generator = TrajectoryGenerator(TaskCriteria(cruise_speed=0.2, corner_speed=0.05,
...                                              acceleration=0.2))
>>> plan = generator.plan([[0, 0], [1, 0], [1, 1]])
>>> plan.path.length, [round(c, 3) for c in plan.path.corner_positions]
(2.0, [1.0])
>>> round(plan.profile.speed(0.5), 3), round(plan.profile.speed(1.0), 3)
(0.2, 0.05)
>>> round(plan.nominal_duration, 2)                 # seconds, the time-based schedule
11.53
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from constrained_control.core.errors import DimensionError, InvalidArgumentError
from constrained_control.core.polytope import Polytope
from constrained_control.core.validation import FloatArray, as_matrix, as_positive, as_vector


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to ``[-pi, pi)``.

    Examples
    --------
    >>> round(wrap_angle(3 * math.pi / 2), 6)
    -1.570796
    """
    return (float(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Polyline:
    """A path of straight segments between waypoints, parameterized by arc length ``s`` [m].

    Parameters
    ----------
    waypoints : array_like, shape (M, 2)
        ``M >= 2`` points ``(x, y)`` [m]; consecutive points must differ.

    Examples
    --------
    >>> path = Polyline([[0, 0], [1, 0], [1, 1]])
    >>> path.point(1.5), round(path.heading(1.5), 6)
    (array([1. , 0.5]), 1.570796)
    >>> path.project([0.4, 0.1])                       # closest arc length
    0.4
    """

    waypoints: Any
    lengths: FloatArray = field(init=False, repr=False)
    starts: FloatArray = field(init=False, repr=False)
    headings: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        points = as_matrix(self.waypoints, "waypoints", None, 2)
        if points.shape[0] < 2:
            raise DimensionError("waypoints", "(M, 2) with M >= 2", points.shape)
        delta = np.diff(points, axis=0)
        lengths = np.hypot(delta[:, 0], delta[:, 1])
        if np.any(lengths <= 1e-12):
            raise InvalidArgumentError("waypoints", "consecutive points that differ", points)
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "starts", np.concatenate([[0.0], np.cumsum(lengths)]))
        object.__setattr__(self, "headings", np.arctan2(delta[:, 1], delta[:, 0]))

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.starts[-1])

    @property
    def segments(self) -> int:
        """Number of straight segments."""
        return int(self.lengths.size)

    @property
    def corner_positions(self) -> list[float]:
        """Arc lengths of the interior waypoints (the corners) [m]."""
        return [float(s) for s in self.starts[1:-1]]

    @property
    def turns(self) -> FloatArray:
        """Heading change at each corner, wrapped to ``[-pi, pi)`` [rad]."""
        return np.array([wrap_angle(b - a) for a, b in zip(self.headings[:-1], self.headings[1:],
                                                           strict=True)])

    def segment(self, s: float) -> int:
        """Index of the segment that contains arc length ``s`` (clamped to the path)."""
        index = int(np.searchsorted(self.starts, float(s), side="right")) - 1
        return min(max(index, 0), self.segments - 1)

    def point(self, s: float) -> FloatArray:
        """Position ``(x, y)`` at arc length ``s`` (clamped to ``[0, length]``)."""
        s = min(max(float(s), 0.0), self.length)
        i = self.segment(s)
        a = (s - self.starts[i]) / self.lengths[i]
        return np.asarray(self.waypoints[i] + a * (self.waypoints[i + 1] - self.waypoints[i]))

    def heading(self, s: float) -> float:
        """Direction of the segment at ``s`` [rad] (the outgoing one at a corner)."""
        return float(self.headings[self.segment(s)])

    def project(self, position: Any, near: float | None = None,
                window: float | None = None) -> float:
        """Arc length of the point of the path closest to ``position``.

        Parameters
        ----------
        position : array_like, shape (2,) or (3,)
            ``(x, y)`` or a posture (the heading is ignored) [m].
        near, window : float, optional
            Search only arc lengths in ``[near - window, near + window]``: the local projection
            that follows the robot's progress and never jumps to a distant part of a path that
            comes back close to itself (Tarn et al.'s path-based parameter).

        Returns
        -------
        float
            ``s`` in ``[0, length]``.
        """
        p = as_vector(position, "position")[:2]
        lo, hi = 0.0, self.length
        if near is not None and window is not None:
            lo, hi = max(0.0, float(near) - float(window)), min(self.length, float(near) + window)
        a = self.waypoints[:-1]
        direction = (self.waypoints[1:] - a) / self.lengths[:, None]
        along = np.clip(((p - a) * direction).sum(axis=1), 0.0, self.lengths)
        s = np.clip(self.starts[:-1] + along, lo, hi)
        # clip the candidate into [lo, hi] and re-evaluate its distance on its own segment
        along = np.clip(s - self.starts[:-1], 0.0, self.lengths)
        closest = a + along[:, None] * direction
        distance = np.hypot(*(closest - p).T)
        return float(s[int(np.argmin(distance))])

    def distance(self, position: Any) -> float:
        """Euclidean distance from ``position`` to the path [m]."""
        p = as_vector(position, "position")[:2]
        return float(np.hypot(*(self.point(self.project(p)) - p)))

    def lateral_error(self, posture: Any, s: float) -> tuple[float, float]:
        """Signed distance (positive to the left) and heading error at arc length ``s``."""
        z = as_vector(posture, "posture", 3)
        phi = self.heading(s)
        dx, dy = z[:2] - self.point(s)
        return float(-math.sin(phi) * dx + math.cos(phi) * dy), wrap_angle(z[2] - phi)


@dataclass(frozen=True)
class TaskCriteria:
    """Task criteria that initialize the generation module (Section 3.3).

    Parameters
    ----------
    cruise_speed : float
        Path speed on the straights [m/s].
    corner_speed : float
        Path speed at a corner [m/s] (0 allowed: stop and turn on the spot).
    acceleration : float
        Largest path acceleration and deceleration [m/s^2].
    creep_speed : float
        Smallest nominal speed before the end of the path [m/s] (keeps the time-based schedule
        finite where the profile is zero: at the start, at a full-stop corner).
    goal_tolerance : float
        Distance to the target at which the mission counts as accomplished [m].

    Examples
    --------
    >>> TaskCriteria(0.2, 0.05, 0.2).creep_speed
    0.01
    """

    cruise_speed: float
    corner_speed: float
    acceleration: float
    creep_speed: float = 0.01
    goal_tolerance: float = 0.02

    def __post_init__(self) -> None:
        as_positive(self.cruise_speed, "cruise_speed")
        as_positive(self.corner_speed, "corner_speed", allow_zero=True)
        as_positive(self.acceleration, "acceleration")
        as_positive(self.creep_speed, "creep_speed")
        as_positive(self.goal_tolerance, "goal_tolerance")
        if self.corner_speed > self.cruise_speed:
            raise InvalidArgumentError("corner_speed", "<= cruise_speed", self.corner_speed)


@dataclass(frozen=True)
class VelocityProfile:
    """Nominal path speed ``v_n(s)`` [m/s] along a path: cruise, corners, acceleration, end.

    ``v_n(s) = max(creep, min(cruise, sqrt(v_0^2 + 2 a s), sqrt(v_c^2 + 2 a |s - s_c|) for every
    corner c, sqrt(2 a (L - s))))`` for ``s < L`` and 0 at ``s = L``: constant acceleration
    ``a`` from the start speed ``v_0``, down to the corner speed ``v_c`` at each corner, and to
    rest at the end ``L``.

    Parameters
    ----------
    length : float
        ``L`` [m].
    corner_positions : sequence of float
        Arc lengths of the corners [m].
    criteria : TaskCriteria
        Cruise and corner speeds, acceleration, creep speed.
    start_speed : float
        ``v_0`` [m/s], the speed at ``s = 0`` (0 at a mission start, the current speed on
        re-planning).

    Examples
    --------
    >>> profile = VelocityProfile(1.0, [], TaskCriteria(0.2, 0.0, 0.1))
    >>> round(profile.speed(0.5), 3), round(profile.speed(0.9), 4), profile.speed(1.0)
    (0.2, 0.1414, 0.0)
    """

    length: float
    corner_positions: tuple[float, ...]
    criteria: TaskCriteria
    start_speed: float = 0.0

    def __post_init__(self) -> None:
        as_positive(self.length, "length")
        as_positive(self.start_speed, "start_speed", allow_zero=True)
        object.__setattr__(self, "corner_positions", tuple(float(c) for c in self.corner_positions))

    def speed(self, s: float) -> float:
        """``v_n(s)`` [m/s]."""
        s = float(s)
        if s >= self.length:
            return 0.0
        c = self.criteria
        a = c.acceleration
        v = min(c.cruise_speed, math.sqrt(self.start_speed**2 + 2.0 * a * max(s, 0.0)),
                math.sqrt(2.0 * a * (self.length - s)))
        for corner in self.corner_positions:
            v = min(v, math.sqrt(c.corner_speed**2 + 2.0 * a * abs(s - corner)))
        return max(v, min(c.creep_speed, math.sqrt(2.0 * a * (self.length - s))))

    def landing_speed(self, start: float, step: float, scale: float = 1.0) -> float:
        """The speed ``x >= 0`` that lands on the profile: ``x = scale v_n(start + step x)``.

        Closed form from the pieces of the profile: every piece has ``v^2`` linear in ``s``
        (``v_0^2 + 2 a s``, ``v_c^2 + 2 a |s - s_c|``, ``2 a (L - s)``) or constant (cruise,
        creep), so on each piece ``x^2 = scale^2 (alpha + beta (start + step x))`` is a
        quadratic with one admissible root; the mins and maxes of ``v_n`` combine the roots
        by the same mins and maxes. Exact: ``x > scale v_n(start + step x)`` holds exactly
        for the ``x`` above the returned value, below it ``x <= scale v_n(...)``.

        Parameters
        ----------
        start : float
            Arc length at ``x = 0`` [m], ``>= 0``.
        step : float
            Arc length travelled per unit of ``x`` [s], ``>= 0``; for a sample ``T`` with
            constant acceleration from ``sdot`` to ``x``, ``start = s + T sdot / 2`` and
            ``step = T / 2``.
        scale : float
            ``>= 0``, a factor on the profile (the lead factor ``phi`` of the executor).

        Returns
        -------
        float
            ``x`` [m/s].

        Examples
        --------
        >>> profile = VelocityProfile(1.0, [], TaskCriteria(0.2, 0.0, 0.1))
        >>> x = profile.landing_speed(0.01, 0.02)     # on the acceleration piece
        >>> round(x, 6), round(x - profile.speed(0.01 + 0.02 * x), 15)
        (0.046766, 0.0)
        """
        s0, h, phi = float(start), float(step), float(scale)
        c = self.criteria
        a = c.acceleration
        q = phi * phi

        def root(alpha: float, beta: float) -> float:
            # x >= 0 with x^2 = phi^2 (alpha + beta (s0 + h x)): x^2 - B x - C = 0
            # the larger root (a rising piece reached only beyond a kink may have C < 0: the
            # kink lies between the roots); none >= 0 on a falling piece past its end
            B, C = q * beta * h, q * (alpha + beta * s0)
            if B < 0.0:
                if C <= 0.0:
                    return 0.0
                return C / (math.sqrt(0.25 * B * B + C) - 0.5 * B)  # no cancellation
            return 0.5 * B + math.sqrt(max(0.25 * B * B + C, 0.0))

        end = root(2.0 * a * self.length, -2.0 * a)                  # sqrt(2 a (L - s))
        lowest = min(phi * c.cruise_speed, end,
                     root(self.start_speed**2, 2.0 * a))             # sqrt(v_0^2 + 2 a s)
        for corner in self.corner_positions:
            vc2 = c.corner_speed**2
            # before the corner (v^2 falls with s) while x still reaches ahead of the corner
            before = s0 < corner and (h == 0.0 or (corner - s0) / h > phi * c.corner_speed)
            lowest = min(lowest, root(vc2 + 2.0 * a * corner, -2.0 * a) if before
                         else root(vc2 - 2.0 * a * corner, 2.0 * a))
        return max(lowest, min(phi * c.creep_speed, end))  # the creep floor before the end

    def speeds(self, positions: Any) -> FloatArray:
        """``v_n`` at several arc lengths."""
        return np.array([self.speed(s) for s in np.asarray(positions, dtype=float).ravel()])


@dataclass(frozen=True)
class Plan:
    """One output of the generation module: path, velocity profile, target and constraints.

    Parameters
    ----------
    path : Polyline
        The geometric path.
    profile : VelocityProfile
        Nominal path speed.
    target : numpy.ndarray, shape (3,)
        Goal posture ``(x, y, theta)`` at the end of the path.
    constraints : Polytope or None
        The velocity constraints in ``(v, omega)`` that the plan assumes (4.31).
    revision : int
        0 for the first plan of a mission, incremented at each re-planning.
    """

    path: Polyline
    profile: VelocityProfile
    target: Any
    constraints: Polytope | None = None
    revision: int = 0
    _schedule: tuple[FloatArray, FloatArray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "target", as_vector(self.target, "target", 3))
        # the time-based schedule t(s) = integral ds / v_n(s) on a 1 mm grid; per cell
        # dt = 2 ds / (v0 + v1), exact where v^2 is linear in s (constant acceleration) or v
        # is constant, i.e. on every piece of the profile (v_n > 0 inside the path)
        grid = np.linspace(0.0, self.path.length, max(int(self.path.length / 1e-3), 2) + 1)
        v = self.profile.speeds(grid)
        dt = 2.0 * np.diff(grid) / (v[:-1] + v[1:])
        object.__setattr__(self, "_schedule", (np.concatenate([[0.0], np.cumsum(dt)]), grid))

    @property
    def nominal_duration(self) -> float:
        """Time the nominal profile takes from ``s = 0`` to the end [s]."""
        return float(self._schedule[0][-1])

    def nominal_position(self, elapsed: float) -> float:
        """``s_n(t)``: the arc length the time-based schedule prescribes ``elapsed`` s after the
        plan started (the "history of references" of the traditional scheme, Fig 3.3)."""
        times, grid = self._schedule
        return float(np.interp(float(elapsed), times, grid))


class TrajectoryGenerator:
    """The event-based generation module of Fig 3.4.

    It is called at the start of a mission (:meth:`plan`) and when re-planning is needed
    (:meth:`replan`), never at the controller rate.

    Parameters
    ----------
    criteria : TaskCriteria
        The task criteria (initialization of the module).
    constraints : Polytope, optional
        Velocity constraints in ``(v, omega)`` handed on with every plan.

    Examples
    --------
    >>> gen = TrajectoryGenerator(TaskCriteria(0.2, 0.05, 0.2))
    >>> old = gen.plan([[0, 0], [2, 0]])
    >>> new = gen.replan(old, 0.5, 0.2, [[1, 1]])   # at s = 0.5 m, 0.2 m/s
    >>> new.revision, new.path.waypoints[:2].round(4).tolist(), new.profile.start_speed
    (1, [[0.5, 0.0], [0.5938, 0.0]], 0.2)
    """

    def __init__(self, criteria: TaskCriteria, constraints: Polytope | None = None) -> None:
        if not isinstance(criteria, TaskCriteria):
            raise InvalidArgumentError("criteria", "a TaskCriteria", criteria)
        self.criteria = criteria
        self.constraints = constraints

    def plan(self, waypoints: Any, final_heading: float | None = None,
             start_speed: float = 0.0, revision: int = 0) -> Plan:
        """A plan through ``waypoints``, ending at rest with the heading ``final_heading``.

        Parameters
        ----------
        waypoints : array_like, shape (M, 2)
            Start, corners and target position [m].
        final_heading : float, optional
            Heading of the target posture [rad]; default the direction of the last segment.
        start_speed : float
            Path speed at the start [m/s].
        revision : int
            Plan counter.
        """
        path = Polyline(waypoints)
        profile = VelocityProfile(path.length, tuple(path.corner_positions), self.criteria,
                                  start_speed=float(start_speed))
        heading = float(path.headings[-1]) if final_heading is None else float(final_heading)
        target = np.array([*path.waypoints[-1], heading])
        return Plan(path, profile, target, self.constraints, int(revision))

    def replan(self, old: Plan, position: float, path_speed: float, waypoints: Any,
               final_heading: float | None = None) -> Plan:
        """A new plan that starts where the old reference is, at its current speed and heading.

        The new path begins at the old reference point ``old.path.point(position)`` and runs
        straight on in the old direction for the braking distance from ``path_speed`` down to
        the corner speed, ``(v^2 - v_c^2) / (2 a)``, before it turns to the new waypoints; the
        profile starts at ``path_speed``. The executor can therefore switch from the old plan
        to the new one without stopping the robot and without a jump in the reference position,
        heading or speed (bumpless transfer between trajectories, 3.3.1).

        Parameters
        ----------
        old : Plan
            The plan being executed.
        position : float
            The executor's current path parameter on ``old`` [m].
        path_speed : float
            Current path speed ``ds/dt`` [m/s].
        waypoints : array_like, shape (M, 2)
            The remaining waypoints of the new route, the last one the new target.
        final_heading : float, optional
            Heading at the new target.
        """
        start = old.path.point(position)
        heading = old.path.heading(min(float(position), old.path.length))
        rest = as_matrix(waypoints, "waypoints", None, 2)
        speed = max(float(path_speed), 0.0)
        c = self.criteria
        lead_in = max(speed**2 - c.corner_speed**2, 0.0) / (2.0 * c.acceleration)
        points = [start]
        if lead_in > 1e-6:
            points.append(start + lead_in * np.array([math.cos(heading), math.sin(heading)]))
        return self.plan(np.vstack([*points, rest]), final_heading, speed, old.revision + 1)
