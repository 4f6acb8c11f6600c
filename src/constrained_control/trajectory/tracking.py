"""The motion controller below the executor: reference-point tracking, and the wheel-driven robot.

The executor (:mod:`~constrained_control.trajectory.execution`) hands the motion controller a
reference posture ``z_r = (x_r, y_r, theta_r)`` and feed-forward velocities ``(v_r, omega_r)``.
The tracking law is the one of Kanayama et al. (1990), with the heading term not scaled by
``v_r`` so that the robot still turns into a new segment at a sharp corner where the path
speed is low. With the error in the robot frame
``e = R(theta)^T (p_r - p)``, ``e_theta = theta_r - theta``::

    v     = v_r cos(e_theta) + k_x e_x
    omega = omega_r + k_y v_r e_y + k_theta sin(e_theta)

(Chapter 3 does not give a motion-control law; this is a standard one, stated here as the
library's choice.) The commands are wheel velocities ``(v_r, v_l) = F_w^-1 (v, omega)`` (4.28),
which is what the wheel-velocity limits (4.29) act on: :func:`wheel_unicycle_plant` is the
unicycle (4.1)-(4.2) driven by wheel velocities, so that a core
:class:`~constrained_control.core.actuator.Actuator` box on the wheels is the actuator
saturation of Fig 3.2/3.4.

Examples
--------
>>> import numpy as np
>>> from constrained_control.trajectory.tracking import TrackingGains, tracking_command
>>> tracking_command([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 0.2, 0.0, TrackingGains())
array([0.4, 0. ])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.plant import NonlinearPlant
from constrained_control.core.timebase import Discrete
from constrained_control.core.validation import FloatArray, as_positive, as_vector
from constrained_control.robot.unicycle import arc_increment, body_from_wheels


@dataclass(frozen=True)
class TrackingGains:
    """Gains of the reference-point tracking law.

    Parameters
    ----------
    along : float
        ``k_x`` [1/s].
    lateral : float
        ``k_y`` [1/m^2].
    heading : float
        ``k_theta`` [1/s].
    """

    along: float = 2.0
    lateral: float = 20.0
    heading: float = 3.0

    def __post_init__(self) -> None:
        for name in ("along", "lateral", "heading"):
            as_positive(getattr(self, name), name, allow_zero=True)


def tracking_command(posture: Any, reference: Any, velocity: float, angular_velocity: float,
                     gains: TrackingGains) -> FloatArray:
    """``(v, omega)`` that drives ``posture`` onto the moving reference posture.

    Parameters
    ----------
    posture : array_like, shape (3,)
        Robot posture ``(x, y, theta)`` [m, m, rad].
    reference : array_like, shape (3,)
        Reference posture ``(x_r, y_r, theta_r)``.
    velocity, angular_velocity : float
        Feed-forward ``v_r`` [m/s] and ``omega_r`` [rad/s].
    gains : TrackingGains
        ``k_x, k_y, k_theta``.

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``(v, omega)``.

    Examples
    --------
    >>> g = TrackingGains(1.0, 10.0, 2.0)
    >>> tracking_command([0, 0, 0], [0, 0, np.pi / 2], 0.0, 0.0, g)   # turn on the spot
    array([0., 2.])
    """
    z = as_vector(posture, "posture", 3)
    ref = as_vector(reference, "reference", 3)
    c, s = math.cos(z[2]), math.sin(z[2])
    dx, dy = ref[0] - z[0], ref[1] - z[1]
    e_x, e_y = c * dx + s * dy, -s * dx + c * dy  # e = R(theta)^T (p_r - p)
    e_theta = (ref[2] - z[2] + math.pi) % (2.0 * math.pi) - math.pi
    v = velocity * math.cos(e_theta) + gains.along * e_x
    omega = angular_velocity + gains.lateral * velocity * e_y + gains.heading * math.sin(e_theta)
    return np.array([v, omega])


def wheel_unicycle_plant(sample_time: float, wheel_base: float) -> NonlinearPlant:
    """The unicycle with wheel-velocity inputs ``(v_r, v_l)`` and the exact sampled model (4.2).

    Parameters
    ----------
    sample_time : float
        ``T`` [s]; the wheel velocities are held over the sample.
    wheel_base : float
        ``b`` [m] of (4.28).

    Returns
    -------
    NonlinearPlant
        Discrete; state and output the posture ``(x, y, theta)``.

    Examples
    --------
    >>> plant = wheel_unicycle_plant(0.5, 0.5)
    >>> plant.step(np.zeros(3), np.array([0.2, 0.2]), 0.5).round(12)
    array([0.1, 0. , 0. ])
    """
    T = as_positive(sample_time, "sample_time")
    b = as_positive(wheel_base, "wheel_base")

    def step(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        v, omega = body_from_wheels(u, b)  # (4.28)
        dx, dy, dtheta = arc_increment(float(x[2]), float(v), float(omega), T)  # (4.2)
        return np.array([x[0] + dx, x[1] + dy, x[2] + dtheta])

    names = ["x", "y", "theta"]
    return NonlinearPlant(step, lambda t, x: x, 3, 2, 3, Discrete(T), state_names=names,
                          input_names=["v_right", "v_left"], output_names=names)
