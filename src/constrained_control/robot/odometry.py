"""Odometry from wheel-encoder pulses and its systematic error model (thesis Section 4.2.1).

The odometry model (4.3)-(4.4) propagates the posture ``z = (x, y, theta)`` [m, m, rad] with the
encoder increments ``delta_r, delta_l`` [pulses] since the previous sample::

    u1 = (k_r delta_r + k_l delta_l) / 2          translation                       (4.4)
    u2 = (k_r delta_r - k_l delta_l) / (2 b)      half the rotation
    x+ = x + u1 cos(theta + u2),  y+ = y + u1 sin(theta + u2),  theta+ = theta + 2 u2   (4.3)

with the encoder gains ``k = r / (h N)`` [m/pulse] (4.5) (wheel radius ``r`` [m], resolution ``h``
[pulses/rad], gear ratio ``N``) and the wheel base ``b`` [m].

Systematic errors (4.6)-(4.10): the true values (a bar in the thesis) are the nominal ones times
correction factors, ``b_true = gamma_b b``, ``k_r,true = gamma_r k_r``, ``k_a,true = gamma_a k_a``
with the average gain ``k_a = (k_r + k_l) / 2``; the left factor follows from the average,
``gamma_l = (2 k_a,true - gamma_r k_r) / k_l`` (4.9).

Examples
--------
>>> from constrained_control.robot.odometry import OdometryParameters, odometry_step
>>> nominal = OdometryParameters(right_gain=2e-5, left_gain=2e-5, wheel_base=0.5)
>>> odometry_step([0.0, 0.0, 0.0], [1000, 1000], nominal).round(12)
array([0.02, 0.  , 0.  ])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from constrained_control.core.errors import DimensionError
from constrained_control.core.validation import FloatArray, as_positive, as_vector


@dataclass(frozen=True)
class OdometryParameters:
    """The three physical parameters of the odometry model.

    Parameters
    ----------
    right_gain : float
        ``k_r``, right encoder gain [m/pulse] (4.5).
    left_gain : float
        ``k_l``, left encoder gain [m/pulse] (4.5).
    wheel_base : float
        ``b``, distance between the wheels [m].

    Examples
    --------
    >>> OdometryParameters(2.1e-5, 2.3e-5, 0.54).average_gain
    2.2e-05
    """

    right_gain: float
    left_gain: float
    wheel_base: float

    def __post_init__(self) -> None:
        for name in ("right_gain", "left_gain", "wheel_base"):
            object.__setattr__(self, name, as_positive(getattr(self, name), name))

    @property
    def average_gain(self) -> float:
        """``k_a = (k_r + k_l) / 2`` [m/pulse] (4.8)."""
        return 0.5 * (self.right_gain + self.left_gain)

    @classmethod
    def from_physical(
        cls,
        right_radius: float,
        left_radius: float,
        wheel_base: float,
        pulses_per_turn: float = 800.0,
        gear_ratio: float = 1.0,
    ) -> OdometryParameters:
        """Encoder gains from wheel radii, encoder resolution and gearing (4.5).

        Parameters
        ----------
        right_radius, left_radius : float
            Wheel radii ``r_r, r_l`` [m].
        wheel_base : float
            ``b`` [m].
        pulses_per_turn : float
            Encoder pulses per turn of the shaft it sits on (800 on the thesis robot).
        gear_ratio : float
            ``N``, motor-shaft turns per wheel turn (1 if the encoder sits on the wheel).

        Examples
        --------
        >>> p = OdometryParameters.from_physical(0.055, 0.055, 0.54, 800, 20.1)
        >>> round(p.right_gain * 1e6, 2)  # micrometres per pulse
        21.49
        """
        h = as_positive(pulses_per_turn, "pulses_per_turn") / (2.0 * np.pi)  # [pulses/rad]
        n = as_positive(gear_ratio, "gear_ratio")
        # (4.5) k = r / (h N)
        return cls(
            as_positive(right_radius, "right_radius") / (h * n),
            as_positive(left_radius, "left_radius") / (h * n),
            wheel_base,
        )


@dataclass(frozen=True)
class SystematicErrors:
    """Correction factors relating true and nominal odometry parameters (4.6)-(4.10).

    Parameters
    ----------
    scaling : float
        ``gamma_a``: true average gain over nominal average gain (4.10).
    right : float
        ``gamma_r``: true right gain over nominal right gain (4.7).
    wheel_base : float
        ``gamma_b``: true wheel base over nominal wheel base (4.6).

    Examples
    --------
    >>> nominal = OdometryParameters(2.0e-5, 2.0e-5, 0.5)
    >>> true = SystematicErrors(1.0, 1.01, 0.98).true_parameters(nominal)
    >>> round(true.left_gain / nominal.left_gain, 12)  # (4.9) gamma_l = 2 - gamma_r here
    0.99
    """

    scaling: float = 1.0
    right: float = 1.0
    wheel_base: float = 1.0

    def __post_init__(self) -> None:
        for name in ("scaling", "right", "wheel_base"):
            object.__setattr__(self, name, as_positive(getattr(self, name), name))

    def left(self, nominal: OdometryParameters) -> float:
        """``gamma_l = (2 gamma_a k_a - gamma_r k_r) / k_l`` (4.9)-(4.10)."""
        return (2.0 * self.scaling * nominal.average_gain - self.right * nominal.right_gain) / (
            nominal.left_gain
        )

    def true_parameters(self, nominal: OdometryParameters) -> OdometryParameters:
        """The true parameters the factors describe, given the nominal ones."""
        return OdometryParameters(
            self.right * nominal.right_gain,  # (4.7) k_r,true = gamma_r k_r
            self.left(nominal) * nominal.left_gain,  # (4.9)
            self.wheel_base * nominal.wheel_base,  # (4.6) b_true = gamma_b b
        )

    @classmethod
    def between(cls, nominal: OdometryParameters, true: OdometryParameters) -> SystematicErrors:
        """The factors that map ``nominal`` onto ``true``.

        Examples
        --------
        >>> nominal = OdometryParameters(2.0e-5, 2.0e-5, 0.5)
        >>> SystematicErrors.between(nominal, OdometryParameters(2.02e-5, 2.0e-5, 0.5)).scaling
        1.005
        """
        return cls(
            true.average_gain / nominal.average_gain,  # (4.10)
            true.right_gain / nominal.right_gain,  # (4.7)
            true.wheel_base / nominal.wheel_base,  # (4.6)
        )


def odometry_inputs(increments: Any, parameters: OdometryParameters) -> FloatArray:
    """Translation ``u1`` and half rotation ``u2`` from encoder increments (4.4).

    Parameters
    ----------
    increments : array_like, shape (2,) or (N, 2)
        ``(delta_r, delta_l)`` encoder pulses since the previous sample.
    parameters : OdometryParameters
        Gains and wheel base used to interpret the pulses.

    Returns
    -------
    numpy.ndarray
        ``(u1, u2)`` [m, rad], same leading shape as ``increments``.

    Examples
    --------
    >>> odometry_inputs([100, 50], OdometryParameters(1e-4, 1e-4, 0.5))
    array([0.0075, 0.005 ])
    """
    d = np.asarray(increments, dtype=float)
    if d.ndim not in (1, 2) or d.shape[-1] != 2:
        raise DimensionError("increments", "(2,) or (N, 2)", d.shape)
    right = parameters.right_gain * d[..., 0]
    left = parameters.left_gain * d[..., 1]
    # (4.4) u1 = (k_r d_r + k_l d_l)/2, u2 = (k_r d_r - k_l d_l)/(2 b)
    return np.stack([0.5 * (right + left), 0.5 * (right - left) / parameters.wheel_base], axis=-1)


def odometry_step(posture: Any, increments: Any, parameters: OdometryParameters) -> FloatArray:
    """One step of the odometry model (4.3).

    Parameters
    ----------
    posture : array_like, shape (3,)
        ``(x, y, theta)`` [m, m, rad].
    increments : array_like, shape (2,)
        ``(delta_r, delta_l)`` [pulses].
    parameters : OdometryParameters
        Gains and wheel base.

    Returns
    -------
    numpy.ndarray, shape (3,)
        The propagated posture.

    Examples
    --------
    A spot turn: equal and opposite pulses only change the heading.

    >>> odometry_step([1.0, 2.0, 0.0], [500, -500], OdometryParameters(1e-4, 1e-4, 0.5)).round(12)
    array([1. , 2. , 0.2])
    """
    z = as_vector(posture, "posture", 3)
    u1, u2 = odometry_inputs(as_vector(increments, "increments", 2), parameters)
    phi = z[2] + u2  # heading of the chord
    # (4.3) x+ = x + u1 cos(theta + u2), y+ = y + u1 sin(theta + u2), theta+ = theta + 2 u2
    return np.array([z[0] + u1 * np.cos(phi), z[1] + u1 * np.sin(phi), z[2] + 2.0 * u2])


def integrate_odometry(
    initial_posture: Any, increments: Any, parameters: OdometryParameters
) -> FloatArray:
    """Dead reckoning: the odometry model (4.3) applied to a sequence of increments.

    Parameters
    ----------
    initial_posture : array_like, shape (3,)
        Posture before the first increment.
    increments : array_like, shape (N, 2)
        Encoder increments per sample.
    parameters : OdometryParameters
        Gains and wheel base.

    Returns
    -------
    numpy.ndarray, shape (N + 1, 3)
        Postures, the first being ``initial_posture``.

    Examples
    --------
    >>> path = integrate_odometry([0, 0, 0], [[100, 100]] * 3, OdometryParameters(1e-3, 1e-3, 0.5))
    >>> path[:, 0].round(12)
    array([0. , 0.1, 0.2, 0.3])
    """
    z0 = as_vector(initial_posture, "initial_posture", 3)
    d = np.asarray(increments, dtype=float)
    if d.ndim != 2 or d.shape[1] != 2:
        raise DimensionError("increments", "(N, 2)", d.shape)
    u = odometry_inputs(d, parameters)
    # (4.3) theta(k) = theta(0) + sum 2 u2; the chord heading is theta(k) + u2(k)
    theta = z0[2] + np.concatenate([[0.0], np.cumsum(2.0 * u[:, 1])])
    phi = theta[:-1] + u[:, 1]
    x = z0[0] + np.concatenate([[0.0], np.cumsum(u[:, 0] * np.cos(phi))])
    y = z0[1] + np.concatenate([[0.0], np.cumsum(u[:, 0] * np.sin(phi))])
    return np.column_stack([x, y, theta])


def relative_errors(estimated: OdometryParameters, true: OdometryParameters) -> dict[str, float]:
    """Relative estimation errors ``epsilon_a, epsilon_r, epsilon_b`` (4.22).

    ``epsilon = (estimate - true) / true`` for the average gain, the right gain and the wheel base
    (the estimate being ``gamma_hat`` times the nominal value).

    Examples
    --------
    >>> true = OdometryParameters(2e-5, 2e-5, 0.5)
    >>> e = relative_errors(OdometryParameters(2.02e-5, 2.0e-5, 0.5), true)
    >>> round(e["right"], 12), round(e["scaling"], 12), e["wheel_base"]
    (0.01, 0.005, 0.0)
    """
    return {
        "scaling": (estimated.average_gain - true.average_gain) / true.average_gain,
        "right": (estimated.right_gain - true.right_gain) / true.right_gain,
        "wheel_base": (estimated.wheel_base - true.wheel_base) / true.wheel_base,
    }
