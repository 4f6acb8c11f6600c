"""Posture stabilization of the unicycle in chained form (thesis Section 4.4, Appendix B).

With ``x1 = x``, ``x2 = y``, ``x3 = tan(theta)``, ``u1 = v cos(theta)``,
``u2 = omega / cos(theta)^2`` the kinematics (4.1) become the chained system (4.70)::

    x1' = u1,   x2' = x3 u1,   x3' = u2          (valid for theta in ]-pi/2, pi/2[)

and ``v = u1 / cos(theta)``, ``omega = cos(theta)^2 u2`` (4.71).

The controller of Morin and Samson (1999) (4.72)-(4.73) applies, on ``[kT, (k+1)T[`` with the
sample ``y(k) = z(kT)`` (+ noise) and ``tau = t - kT``, ``omega = 2 pi / T``::

    u1 = ( -y1 + 2 pi a |y2|^(1/2) sin(omega tau) ) / T
    u2 = ( -y3 + 2 (k2 - 1) y2 / (a |y2|^(1/2)) cos(omega tau) ) / T,   |k2| < 1, a > 0

(the ``2 pi`` in ``u1`` was lost in the text extraction; DETAILS 5.5 restores it from (B.4) and
the 22 mm example). The state after one period is the map (4.75); within the period it is the
closed-form solution of Appendix B (B.4)-(B.6). Noise on ``y2`` only gives the peaks (4.83) and
the statistics of Table 4.3 (:func:`noise_statistics`).

Examples
--------
>>> import numpy as np
>>> from constrained_control.robot.posture import MorinSamsonController
>>> ctrl = MorinSamsonController(k2=0.1, a=0.25, period=10.0)
>>> z1 = ctrl.sample_map([-0.1, 0.5, np.tan(np.radians(10))])   # perfect measurements
>>> np.round(z1, 12)[[0, 2]]                                    # (4.76), (4.78)
array([0., 0.])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.validation import FloatArray, as_positive, as_vector


def to_chained(posture: Any) -> FloatArray:
    """Chained coordinates ``(x, y, tan(theta))`` of a posture (4.70).

    Examples
    --------
    >>> to_chained([1.0, 2.0, np.pi / 4]).round(12)
    array([1., 2., 1.])
    """
    p = as_vector(posture, "posture", 3)
    if abs(math.cos(p[2])) < 1e-12:
        raise InvalidArgumentError("posture", "a heading in ]-pi/2, pi/2[ (4.70)", p[2])
    return np.array([p[0], p[1], math.tan(p[2])])


def from_chained(state: Any) -> FloatArray:
    """Posture ``(x1, x2, arctan(x3))`` of a chained state.

    Examples
    --------
    >>> from_chained([1.0, 2.0, 1.0]).round(6)
    array([1.      , 2.      , 0.785398])
    """
    z = as_vector(state, "state", 3)
    return np.array([z[0], z[1], math.atan(z[2])])


def velocity_from_chained(state: Any, inputs: Any) -> FloatArray:
    """``(v, omega)`` from the chained inputs ``(u1, u2)`` (4.71).

    Examples
    --------
    >>> velocity_from_chained([0.0, 0.0, 0.0], [0.2, 0.5])
    array([0.2, 0.5])
    """
    z = as_vector(state, "state", 3)
    u = as_vector(inputs, "inputs", 2)
    cos_theta = 1.0 / math.sqrt(1.0 + z[2] ** 2)  # cos(arctan(x3))
    return np.array([u[0] / cos_theta, cos_theta**2 * u[1]])  # (4.71)


def chained_derivative(state: Any, inputs: Any) -> FloatArray:
    """Right-hand side of the chained system (4.70).

    Examples
    --------
    >>> chained_derivative([0.0, 0.0, 2.0], [1.0, 3.0])
    array([1., 2., 3.])
    """
    z = as_vector(state, "state", 3)
    u = as_vector(inputs, "inputs", 2)
    return np.array([u[0], z[2] * u[0], u[1]])  # (4.70)


class MorinSamsonController:
    """The periodically updated open-loop controller of Morin and Samson (1999) (4.72)-(4.73).

    Parameters
    ----------
    k2 : float
        Contraction of ``x2`` per period, ``|k2| < 1``.
    a : float
        Size of the oscillations in ``x1`` and ``x3``, ``a > 0``.
    period : float
        ``T = 2 pi / omega`` [s], also the sample time of the measurements.

    Examples
    --------
    >>> ctrl = MorinSamsonController(0.1, 0.25, 10.0)
    >>> ctrl.inputs([0.0, 0.01, 0.0], 0.0)        # tau = 0: sin = 0, cos = 1
    array([ 0.   , -0.072])
    """

    def __init__(self, k2: float, a: float, period: float) -> None:
        if not abs(float(k2)) < 1.0:
            raise InvalidArgumentError("k2", "|k2| < 1 (4.73)", k2)
        self.k2 = float(k2)
        self.a = as_positive(a, "a")
        self.period = as_positive(period, "period")
        self.frequency = 2.0 * math.pi / self.period  # (4.73) T = 2 pi / omega

    def inputs(self, measurement: Any, tau: Any) -> FloatArray:
        """``(u1, u2)`` at ``tau = t - kT`` in ``[0, T[`` for the sample ``y(k)`` (4.72).

        ``tau`` may be an array; the result then has shape ``(len(tau), 2)``.
        """
        y = as_vector(measurement, "measurement", 3)
        t = np.asarray(tau, dtype=float)
        T, a, k2, w = self.period, self.a, self.k2, self.frequency
        root = math.sqrt(abs(y[1]))  # |y2|^(1/2)
        signed_root = math.copysign(root, y[1])  # y2 / |y2|^(1/2), 0 at y2 = 0
        u1 = (-y[0] + 2.0 * math.pi * a * root * np.sin(w * t)) / T  # (4.72), 2 pi restored
        u2 = (-y[2] + 2.0 * (k2 - 1.0) / a * signed_root * np.cos(w * t)) / T  # (4.72)
        return np.stack([u1, u2], axis=-1)

    def sample_map(self, state: Any, measurement: Any = None) -> FloatArray:
        """The state one period later, ``z(k+1)``, given ``z(k)`` and the sample ``y(k)`` (4.75).

        ``measurement=None`` means perfect measurements, ``y(k) = z(k)`` ((4.76)-(4.78)).
        """
        z = as_vector(state, "state", 3)
        y = z if measurement is None else as_vector(measurement, "measurement", 3)
        a, k2 = self.a, self.k2
        root = math.sqrt(abs(y[1]))
        return np.array(
            [
                z[0] - y[0],  # (4.75) x1(k+1) = x1 - y1
                z[1] + 0.5 * y[0] * y[2] + a * y[2] * root + (k2 - 1.0) * y[1]
                - z[2] * y[0],  # (4.75) x2(k+1)
                z[2] - y[2],  # (4.75) x3(k+1) = x3 - y3
            ]
        )

    def intersample(self, state: Any, measurement: Any, tau: Any) -> FloatArray:
        """The state at ``kT + tau`` inside the period, Appendix B (B.4)-(B.6).

        Parameters
        ----------
        state : array_like, shape (3,)
            ``z(k)``.
        measurement : array_like, shape (3,) or None
            ``y(k)`` (None: ``y(k) = z(k)``).
        tau : float or array_like
            Times since ``kT``, in ``[0, T]``.

        Returns
        -------
        numpy.ndarray
            Shape ``(3,)`` or ``(len(tau), 3)``.
        """
        z = as_vector(state, "state", 3)
        y = z if measurement is None else as_vector(measurement, "measurement", 3)
        t = np.asarray(tau, dtype=float)
        T, a, k2, w = self.period, self.a, self.k2, self.frequency
        root = math.sqrt(abs(y[1]))
        signed_root = math.copysign(root, y[1])
        s, c = np.sin(w * t), np.cos(w * t)
        x1 = z[0] - y[0] * t / T + a * root * (1.0 - c)  # (B.4)
        x3 = z[2] - y[2] * t / T + (k2 - 1.0) / (math.pi * a) * signed_root * s  # (B.5)
        x2 = (
            z[1]
            + (k2 - 1.0) * y[1] / (2.0 * math.pi) * (w * t - s * c)  # (B.6)
            - z[2] * y[0] * t / T
            + y[0] * y[2] * t**2 / (2.0 * T**2)
            + (1.0 - k2) * y[0] * signed_root * (1.0 - c) / (2.0 * math.pi**2 * a)
            + a * root * z[2] * (1.0 - c)
            + a / (2.0 * math.pi) * root * y[2] * (w * t * c - s)
        )
        return np.stack([x1, x2, x3], axis=-1)

    def simulate(
        self, initial_state: Any, periods: int, noise: Any = None
    ) -> dict[str, FloatArray]:
        """Iterate the exact map (4.75) and record the peaks of (4.83).

        Parameters
        ----------
        initial_state : array_like, shape (3,)
            ``z(0)`` in chained coordinates.
        periods : int
            Number of periods.
        noise : array_like, shape (periods, 3), optional
            Measurement errors ``e(k)``, ``y(k) = z(k) + e(k)``.

        Returns
        -------
        dict
            ``"state"`` ``z(k)`` (periods + 1, 3), ``"measurement"`` (periods, 3),
            ``"x1_half"`` ``x1(k + 1/2)``, ``"x3_quarter"`` ``x3(k + 1/4)`` (periods,).
        """
        z = as_vector(initial_state, "initial_state", 3)
        e = np.zeros((periods, 3)) if noise is None else np.asarray(noise, dtype=float)
        states = np.empty((periods + 1, 3))
        ys = np.empty((periods, 3))
        half = np.empty(periods)
        quarter = np.empty(periods)
        states[0] = z
        for k in range(periods):
            y = states[k] + e[k]
            ys[k] = y
            mid = self.intersample(states[k], y, [0.25 * self.period, 0.5 * self.period])
            quarter[k], half[k] = mid[0, 2], mid[1, 0]
            states[k + 1] = self.sample_map(states[k], y)
        return {"state": states, "measurement": ys, "x1_half": half, "x3_quarter": quarter}


def noise_statistics(
    k2: float, a: float, bound: float | None = None, std: float | None = None
) -> dict[str, float]:
    """Closed forms of Table 4.3 for noise on ``y2`` only (steady state, perfect ``y1, y3``).

    Parameters
    ----------
    k2, a : float
        Controller parameters (4.72).
    bound : float, optional
        ``e_bar`` of bounded noise ``|e2| <= e_bar``: gives the suprema.
    std : float, optional
        ``sigma`` of white Gaussian noise ``e2 ~ N(0, sigma^2)``: gives means and variances.

    Returns
    -------
    dict
        ``sup_x1_half, sup_x2, sup_x3_quarter, sup_y2`` (bounded noise) and
        ``mean_x1_half, second_moment_x1_half, var_x2, var_x3_quarter, var_y2`` (Gaussian);
        the Gaussian means of ``x2, x3, y2`` are zero.

    Examples
    --------
    The thesis's example: ``a = 0.25``, ``k2 = 0.1``, 1 mm error gives 22 mm:

    >>> round(noise_statistics(0.1, 0.25, bound=1e-3)["sup_x1_half"] * 1e3, 1)
    22.4
    """
    if not abs(float(k2)) < 1.0:
        raise InvalidArgumentError("k2", "|k2| < 1 (4.73)", k2)
    a = as_positive(a, "a")
    out: dict[str, float] = {}
    if bound is not None:
        e_bar = as_positive(bound, "bound", allow_zero=True)
        sup_x2 = (1.0 - k2) / (1.0 - abs(k2)) * e_bar  # x2(k+1) = k2 x2 + (k2 - 1) e2 (4.81)
        sup_y2 = sup_x2 + e_bar
        out["sup_x2"] = sup_x2
        out["sup_y2"] = sup_y2
        out["sup_x1_half"] = 2.0 * a * math.sqrt(sup_y2)  # (4.83) x1(k+1/2) = 2a|y2|^(1/2)
        out["sup_x3_quarter"] = (1.0 - k2) / (math.pi * a) * math.sqrt(sup_y2)  # (4.83)
    if std is not None:
        sigma = as_positive(std, "std", allow_zero=True)
        var_y2 = 2.0 * sigma**2 / (1.0 + k2)  # s_y^2: var(x2) + var(e2)
        s_y = math.sqrt(var_y2)
        out["var_x2"] = (1.0 - k2) / (1.0 + k2) * sigma**2
        out["var_y2"] = var_y2
        # E|Y|^(1/2) = 2^(1/4) Gamma(3/4) / sqrt(pi) s^(1/2) and E|Y| = sqrt(2/pi) s, Y ~ N(0, s^2)
        out["mean_x1_half"] = 2.0 * a * 2.0**0.25 * math.gamma(0.75) / math.sqrt(math.pi) * (
            math.sqrt(s_y))
        out["second_moment_x1_half"] = 4.0 * a**2 * math.sqrt(2.0 / math.pi) * s_y
        out["var_x3_quarter"] = ((1.0 - k2) / (math.pi * a)) ** 2 * math.sqrt(2.0 / math.pi) * s_y
    if not out:
        raise InvalidArgumentError("bound, std", "at least one noise description", None)
    return out
