"""Following a straight path with the linear and nonlinear controllers of thesis Section 4.3.3.

On a straight path the signed distance ``d`` [m] (positive to the left) and the heading error
``theta_e = theta - theta_r`` [rad] obey ``d' = v sin(theta_e)``, ``theta_e' = omega`` (4.34).
The linear controller (4.36) and its nonlinear extension (4.41) (de Wit et al. 1996) are::

    omega = -l1 v d - l2 |v| theta_e                                 (4.36)
    omega = -l1 v sinc(theta_e) d - l2 |v| theta_e,  sinc(a) = sin(a)/a  (4.41)

Both are ``omega = v k(d, theta_e)`` with a curvature ``k`` independent of the speed, so
scaling ``v`` leaves the xy-path unchanged (:mod:`~constrained_control.robot.velocity`).
The gains follow from a peak distance and a damping ratio (4.38)-(4.40).

Examples
--------
>>> from constrained_control.robot.path_following import (
...     peak_distance_gains, straight_path_curvature)
>>> l1, l2 = peak_distance_gains(peak_distance=0.5, damping=0.7)
>>> round(l1, 2), round(l2, 2)
(37.11, 8.53)
>>> round(straight_path_curvature(0.1, 0.0, l1, l2), 3)  # 10 cm left of the path: turn right
-3.711
"""

from __future__ import annotations

import math

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.validation import as_positive


def peak_distance_gains(peak_distance: float, damping: float) -> tuple[float, float]:
    """Gains ``(l1, l2)`` of (4.36) from a peak distance and a damping ratio (4.38)-(4.40).

    As printed in the thesis: ``l1 = (exp(acos(zeta) / sqrt(1 - zeta^2)) / d_peak)^2`` and
    ``l2 = 2 zeta sqrt(l1)``. (The textbook peak time of the impulse response is
    ``acos(zeta) / (omega_n sqrt(1 - zeta^2))`` without the ``exp``; DETAILS 5.4 notes this.
    The thesis formula is reproduced as printed.)

    Parameters
    ----------
    peak_distance : float
        ``d_peak = |v| t_peak`` [m], the distance travelled to the peak of the response.
    damping : float
        ``zeta``, with ``0 < zeta < 1`` (4.39).

    Returns
    -------
    tuple of float
        ``(l1, l2)`` [1/m^2, 1/m].

    Examples
    --------
    >>> l1, l2 = peak_distance_gains(1.0, 0.5)
    >>> round(l2 / (2 * l1 ** 0.5), 12)   # (4.38) zeta = l2 / (2 sqrt(l1))
    0.5
    """
    d_peak = as_positive(peak_distance, "peak_distance")
    zeta = float(damping)
    if not 0.0 < zeta < 1.0:
        raise InvalidArgumentError("damping", "0 < damping < 1 (4.39)", damping)
    l1 = (math.exp(math.acos(zeta) / math.sqrt(1.0 - zeta**2)) / d_peak) ** 2  # (4.40)
    l2 = 2.0 * zeta * math.sqrt(l1)  # (4.40)
    return l1, l2


def straight_path_curvature(
    distance: float,
    heading_error: float,
    l1: float,
    l2: float,
    forward: bool = True,
    nonlinear: bool = False,
) -> float:
    """Curvature ``k(d, theta_e) = omega / v`` of the controllers (4.36) / (4.41).

    Parameters
    ----------
    distance : float
        Signed distance ``d`` to the path [m], positive to the left.
    heading_error : float
        ``theta_e = theta - theta_r`` [rad].
    l1, l2 : float
        Gains (4.40).
    forward : bool
        Sign of ``v`` (``sgn(v)`` in (4.43)); True for forward driving.
    nonlinear : bool
        Use the globally stabilizing extension (4.41) instead of the linear law (4.36).

    Returns
    -------
    float
        ``k`` [1/m], so that ``omega = v k``.

    Examples
    --------
    >>> straight_path_curvature(0.1, 0.0, 4.0, 2.0)
    -0.4
    """
    gain = l1
    if nonlinear and heading_error != 0.0:
        gain = l1 * math.sin(heading_error) / heading_error  # (4.41) sin(theta_e)/theta_e
    sign = 1.0 if forward else -1.0
    # (4.36) omega = -l1 v d - l2 |v| theta_e  ->  k = -l1 d - l2 sgn(v) theta_e
    return -gain * distance - l2 * sign * heading_error
