"""Unicycle kinematics of the differential-drive mobile robot (thesis Section 4.1).

The posture ``z = (x, y, theta)`` (metres, metres, radians) moves with the forward velocity
``v`` [m/s] and the angular velocity ``omega`` [rad/s]::

    dx/dt = v cos(theta),  dy/dt = v sin(theta),  dtheta/dt = omega                (4.1)

With ``v`` and ``omega`` held constant over a sample ``T`` the motion is an arc and the
sampled model is exact::

    x(k+1) = x(k) + T sinc(T omega / 2) v cos(theta + T omega / 2)                  (4.2)
    y(k+1) = y(k) + T sinc(T omega / 2) v sin(theta + T omega / 2)
    theta(k+1) = theta(k) + T omega

where ``sinc(a) = sin(a) / a`` and ``sinc(0) = 1`` (the straight-line limit, computed without a
division by zero). The wheel velocities ``(v_r, v_l)`` [m/s] map to ``(v, omega)`` through the
wheel base ``b`` [m] (4.28).

Examples
--------
>>> import numpy as np
>>> from constrained_control.robot.unicycle import unicycle_step
>>> z = unicycle_step([0.0, 0.0, 0.0], [0.2, 0.0], 1.0)
>>> np.round(z, 12)
array([0.2, 0. , 0. ])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from constrained_control.core.errors import DimensionError, NonFiniteError
from constrained_control.core.plant import NonlinearPlant
from constrained_control.core.timebase import Continuous, Discrete
from constrained_control.core.validation import FloatArray, as_positive, as_vector


def half_angle_sinc(angle: Any) -> FloatArray:
    """``sin(a/2) / (a/2)``, the arc-versus-chord factor of (4.2); equal to 1 at ``a = 0``.

    Parameters
    ----------
    angle : array_like
        Turned angle ``T omega`` over the sample [rad].

    Returns
    -------
    numpy.ndarray
        Same shape as ``angle``. Accurate for tiny angles (no cancellation, no division by zero).

    Examples
    --------
    >>> float(half_angle_sinc(0.0))
    1.0
    >>> round(float(half_angle_sinc(np.pi)), 12)  # sin(pi/2) / (pi/2)
    0.636619772368
    """
    a = np.asarray(angle, dtype=float)
    # numpy's sinc(t) = sin(pi t)/(pi t) with sinc(0) = 1, so sin(a/2)/(a/2) = sinc(a / (2 pi))
    return np.asarray(np.sinc(a / (2.0 * np.pi)))


def unicycle_derivative(posture: Any, velocity: Any) -> FloatArray:
    """Time derivative of the posture, the kinematics (4.1).

    Parameters
    ----------
    posture : array_like, shape (3,)
        ``(x, y, theta)`` [m, m, rad].
    velocity : array_like, shape (2,)
        ``(v, omega)`` [m/s, rad/s].

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``(dx/dt, dy/dt, dtheta/dt)``.

    Examples
    --------
    >>> unicycle_derivative([0, 0, np.pi / 2], [1.0, 0.5]).round(12)
    array([0. , 1. , 0.5])
    """
    z = as_vector(posture, "posture", 3)
    v, omega = as_vector(velocity, "velocity", 2)
    # (4.1) x' = v cos(theta), y' = v sin(theta), theta' = omega
    return np.array([v * np.cos(z[2]), v * np.sin(z[2]), omega])


def unicycle_step(posture: Any, velocity: Any, sample_time: float) -> FloatArray:
    """Posture after one sample with constant ``(v, omega)``: the exact discretization (4.2).

    Parameters
    ----------
    posture : array_like, shape (3,)
        ``(x, y, theta)`` at ``t_k`` [m, m, rad].
    velocity : array_like, shape (2,)
        ``(v, omega)`` held over ``[t_k, t_k + T)`` [m/s, rad/s].
    sample_time : float
        ``T`` [s].

    Returns
    -------
    numpy.ndarray, shape (3,)
        Posture at ``t_k + T``. The heading is not wrapped.

    Examples
    --------
    A quarter circle of radius 1 m:

    >>> z = unicycle_step([0, 0, 0], [np.pi / 2, np.pi / 2], 1.0)
    >>> z.round(12)
    array([1.        , 1.        , 1.57079633])
    """
    z = as_vector(posture, "posture", 3)
    v, omega = as_vector(velocity, "velocity", 2)
    T = as_positive(sample_time, "sample_time")
    dx, dy, dtheta = arc_increment(float(z[2]), float(v), float(omega), T)
    return np.array([z[0] + dx, z[1] + dy, z[2] + dtheta])


def arc_increment(
    heading: float, velocity: float, angular_velocity: float, sample_time: float
) -> tuple[float, float, float]:
    """Posture change of (4.2) in plain floats (the fast path of :func:`unicycle_step`).

    No validation; for inner loops of simulators.

    Examples
    --------
    >>> arc_increment(0.0, 1.0, 0.0, 0.5)
    (0.5, 0.0, 0.0)
    """
    turn = sample_time * angular_velocity
    half = 0.5 * turn
    # sin(a/2)/(a/2), with its Taylor series near 0 (no division by zero)
    sinc = math.sin(half) / half if abs(half) > 1e-4 else 1.0 - half * half / 6.0
    chord = sample_time * velocity * sinc  # (4.2) T sinc(T omega / 2) v
    mid = heading + half  # (4.2) heading of the chord, theta + T omega / 2
    return chord * math.cos(mid), chord * math.sin(mid), turn


def body_from_wheels(wheel_velocities: Any, wheel_base: float) -> FloatArray:
    """``(v, omega)`` from the wheel velocities ``(v_r, v_l)``: ``u = F_w u_w`` (4.28).

    Parameters
    ----------
    wheel_velocities : array_like, shape (2,) or (N, 2)
        Right and left wheel velocities [m/s].
    wheel_base : float
        Distance ``b`` between the wheels [m].

    Returns
    -------
    numpy.ndarray
        ``(v, omega)`` [m/s, rad/s], same leading shape as the input.

    Examples
    --------
    >>> body_from_wheels([0.3, 0.1], 0.5)
    array([0.2, 0.4])
    """
    w = np.asarray(wheel_velocities, dtype=float)
    _check_pairs(w, "wheel_velocities")
    b = as_positive(wheel_base, "wheel_base")
    # (4.28) F_w = [1/2 1/2; 1/b -1/b]
    return np.stack([0.5 * (w[..., 0] + w[..., 1]), (w[..., 0] - w[..., 1]) / b], axis=-1)


def wheels_from_body(velocity: Any, wheel_base: float) -> FloatArray:
    """Wheel velocities ``(v_r, v_l)`` from ``(v, omega)``: ``u_w = F_w^-1 u`` (4.28).

    Parameters
    ----------
    velocity : array_like, shape (2,) or (N, 2)
        ``(v, omega)`` [m/s, rad/s].
    wheel_base : float
        Distance ``b`` between the wheels [m].

    Returns
    -------
    numpy.ndarray
        ``(v_r, v_l)`` [m/s], same leading shape as the input.

    Examples
    --------
    >>> wheels_from_body([0.2, 0.4], 0.5)
    array([0.3, 0.1])
    """
    u = np.asarray(velocity, dtype=float)
    _check_pairs(u, "velocity")
    b = as_positive(wheel_base, "wheel_base")
    # (4.28) F_w^-1 = [1 b/2; 1 -b/2]
    return np.stack([u[..., 0] + 0.5 * b * u[..., 1], u[..., 0] - 0.5 * b * u[..., 1]], axis=-1)


def wheel_map(wheel_base: float) -> FloatArray:
    """The matrix ``F_w`` of (4.28), ``(v, omega) = F_w (v_r, v_l)``.

    Examples
    --------
    >>> wheel_map(0.5)
    array([[ 0.5,  0.5],
           [ 2. , -2. ]])
    """
    b = as_positive(wheel_base, "wheel_base")
    return np.array([[0.5, 0.5], [1.0 / b, -1.0 / b]])  # (4.28)


def _check_pairs(array: FloatArray, name: str) -> None:
    if array.ndim not in (1, 2) or array.shape[-1] != 2:
        raise DimensionError(name, "(2,) or (N, 2)", array.shape)
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(name)


def unicycle_plant(sample_time: float | None = None) -> NonlinearPlant:
    """The unicycle as a :class:`~constrained_control.core.plant.NonlinearPlant`.

    State and output are the posture ``(x, y, theta)``, the input is ``(v, omega)``.

    Parameters
    ----------
    sample_time : float, optional
        Given: a discrete plant stepping with the exact discretization (4.2) (inputs held over
        the sample, as the simulator does). None: the continuous kinematics (4.1), integrated
        by the simulator's RK4.

    Examples
    --------
    >>> plant = unicycle_plant(0.5)
    >>> plant.step(np.zeros(3), np.array([0.2, 0.0]), 0.5).round(12)
    array([0.1, 0. , 0. ])
    """
    posture_names = ["x", "y", "theta"]
    if sample_time is None:
        return NonlinearPlant(lambda t, x, u: unicycle_derivative(x, u), lambda t, x: x,
                              3, 2, 3, Continuous(), state_names=posture_names,
                              input_names=["v", "omega"], output_names=posture_names)
    T = as_positive(sample_time, "sample_time")
    return NonlinearPlant(lambda t, x, u: unicycle_step(x, u, T), lambda t, x: x,
                          3, 2, 3, Discrete(T), state_names=posture_names,
                          input_names=["v", "omega"], output_names=posture_names)
