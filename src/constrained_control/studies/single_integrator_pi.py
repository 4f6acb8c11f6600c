"""PI design for a single integrator under input limits (thesis 2.6.1, (2.172)-(2.179)).

``G = 1/s``, ``C = k (1 + tau_i s)/(tau_i s)`` (2.172). From the reference to the controller
output (DETAILS.md 3)::

    u(s)/r(s) = k s (s + 1/tau_i)/(s^2 + k s + k/tau_i),  wn^2 = k/tau_i,  2 zeta wn = k
    unit step:  u(t) = 2 zeta wn e^(-zeta wn t) [cos wd t + c sin wd t],
                c = (1 - 2 zeta^2)/(2 zeta sqrt(1 - zeta^2)),  wd = wn sqrt(1 - zeta^2)
    t_max = (1/wd) arctan( sqrt(1 - zeta^2)(1 - 4 zeta^2) / (zeta (3 - 4 zeta^2)) )        (2.178)

For ``0.5 <= zeta <= 1``, ``t_max <= 0`` and the largest input is ``u(0) = 2 zeta wn = k``; no
unit step saturates if ``k <= min(|u_min|, u_max)`` (2.179). For ``zeta < 0.5`` the maximum is
``u(t_max) > k``: solve ``u(t_max) = min(|u_min|, u_max)`` for ``wn``, then ``k`` and ``tau_i``.
The study checks (2.178) against the argmax of the simulated unconstrained input and the
design rule against constrained runs. The thesis has no numeric example; the limits
``-0.8 <= u <= 1`` (so ``min(|u_min|, u_max) = 0.8``) are a choice of this study.

Examples
--------
>>> from constrained_control.studies.single_integrator_pi import peak_input_time
>>> round(peak_input_time(0.3, 1.0), 4)
0.6884
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.awbt.pid import PID, PIDController
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.plant import LinearPlant
from constrained_control.core.validation import as_positive
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies.base import StudyResult, Table

U_MIN, U_MAX = -0.8, 1.0          # limits of this study (no numeric example in the thesis)
SMALL_DAMPING = (0.1, 0.2, 0.3, 0.4)
LARGE_DAMPING = (0.5, 0.7, 1.0)


def _check_damping(zeta: float) -> float:
    value = as_positive(zeta, "zeta")
    if value > 1.0:
        raise InvalidArgumentError("zeta", "0 < zeta <= 1 (complex or double poles)", zeta)
    return value


def input_response(t: Any, zeta: float, natural_frequency: float) -> np.ndarray:
    """``u(t)`` of the unconstrained loop for a unit reference step (DETAILS.md 3).

    Parameters
    ----------
    t : array_like
        Times, seconds (``t >= 0``).
    zeta : float
        Damping ratio, ``0 < zeta <= 1`` (``zeta = 1`` is the double-pole limit).
    natural_frequency : float
        ``wn``, rad/s.

    Examples
    --------
    >>> float(input_response(0.0, 0.7, 1.0)[0])
    1.4
    """
    z = _check_damping(zeta)
    wn = as_positive(natural_frequency, "natural_frequency")
    time = np.atleast_1d(np.asarray(t, dtype=float))
    decay = 2 * z * wn * np.exp(-z * wn * time)
    if z == 1.0:
        return decay * (1.0 - wn * time / 2)      # limit of sin(wd t)/sqrt(1 - zeta^2) = wn t
    root = math.sqrt(1 - z * z)
    wd = wn * root
    return decay * (np.cos(wd * time) + (1 - 2 * z * z) / (2 * z * root) * np.sin(wd * time))


def peak_input_time(zeta: float, natural_frequency: float) -> float:
    """``t_max`` of (2.178); ``<= 0`` for ``zeta >= 0.5`` (the maximum is then at ``t = 0``).

    The arctangent of (2.178) is read on the branch of ``atan2(numerator, denominator)``.
    The principal value would give ``t_max > 0`` for ``zeta > sqrt(3)/2`` (where
    ``3 - 4 zeta^2 < 0``): that stationary point is the minimum (undershoot) of ``u(t)``, not
    its maximum. With ``atan2`` the root is the maximum's for every ``zeta``, and
    ``t_max <= 0`` on all of ``0.5 <= zeta <= 1`` as the thesis states. At ``zeta = 1`` the
    maximum's stationary point has gone to ``-inf``.

    Examples
    --------
    >>> peak_input_time(0.5, 2.0)
    0.0
    >>> peak_input_time(0.9, 1.0) < 0
    True
    """
    z = _check_damping(zeta)
    wn = as_positive(natural_frequency, "natural_frequency")
    if z == 1.0:
        return -math.inf
    root = math.sqrt(1 - z * z)
    return math.atan2(root * (1 - 4 * z * z), z * (3 - 4 * z * z)) / (wn * root)  # (2.178)


def design(zeta: float, input_bound: float) -> tuple[float, float]:
    """PI gains ``(k, tau_i)`` whose unit-step input peaks exactly at ``input_bound``.

    ``zeta >= 0.5``: ``k = input_bound`` (2.179). ``zeta < 0.5``: ``u(t_max) = input_bound``
    solved for ``wn`` (``u`` scales with ``wn``). Then ``wn = k/(2 zeta)``,
    ``tau_i = k/wn^2``.

    Parameters
    ----------
    zeta : float
        Damping ratio, ``0 < zeta <= 1``.
    input_bound : float
        ``min(|u_min|, u_max)``.

    Examples
    --------
    >>> k, tau_i = design(0.7, 1.0)
    >>> k, round(tau_i, 4)
    (1.0, 1.96)
    """
    z = _check_damping(zeta)
    bound = as_positive(input_bound, "input_bound")
    if z >= 0.5:
        k = bound                                                           # (2.179)
        wn = k / (2 * z)
    else:
        peak = float(input_response(peak_input_time(z, 1.0), z, 1.0)[0])    # u(t_max) at wn = 1
        wn = bound / peak
        k = 2 * z * wn
    return k, k / wn**2


def plant() -> LinearPlant:
    """The single integrator ``G = 1/s`` (2.172)."""
    return LinearPlant([[0.0]], [[1.0]], [[1.0]])


def controller(k: float, tau_i: float, sample_time: float) -> PIDController:
    """The PI ``k (1 + tau_i s)/(tau_i s)`` (2.172), sampled."""
    return PIDController(PID(gain=k, integral_time=tau_i, sample_time=sample_time))


def _gains(zeta: float, wn: float) -> tuple[float, float]:
    return 2 * zeta * wn, 2 * zeta / wn          # k = 2 zeta wn, tau_i = k/wn^2


def _figures(responses: dict[float, Trajectory], runs: dict[str, tuple[Trajectory, Trajectory]],
             bound: float) -> dict[str, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for zeta, traj in responses.items():
        line, = ax.plot(traj.t, traj.u_cmd[:, 0], label=f"zeta = {zeta}")
        t_peak = max(peak_input_time(zeta, 1.0), 0.0)
        ax.plot([t_peak], input_response(t_peak, zeta, 1.0), "o", color=line.get_color())
    ax.set(xlabel="time (s)", ylabel="u(t)", xlim=(0, 8),
           title="Controller output for a unit step, wn = 1 (dots: t_max of (2.178))")
    ax.legend(fontsize="small")
    fig.tight_layout()
    figures = {"input_responses": fig}

    fig = Figure(figsize=(11, 5))
    axes = fig.subplots(2, len(runs), sharex=True, squeeze=False)
    for column, (title, (constrained, free)) in enumerate(runs.items()):
        top, bottom = axes[0, column], axes[1, column]
        top.plot(constrained.t, constrained.y[:, 0], label="constrained")
        top.plot(free.t, free.y[:, 0], "--", label="unconstrained")
        top.plot(free.t, free.r[:, 0], ":", color="grey", label="reference")
        top.set_title(title, fontsize="small")
        top.set(ylabel="output")
        top.legend(fontsize="small")
        bottom.plot(constrained.t, constrained.u_cmd[:, 0], ":", label="commanded")
        bottom.plot(constrained.t, constrained.u_applied[:, 0], label="applied")
        bottom.plot(free.t, free.u_cmd[:, 0], "--", lw=0.8, label="unconstrained")
        for value in (U_MIN, U_MAX, bound):
            bottom.axhline(value, color="red", lw=0.8, ls="--" if value != bound else ":")
        bottom.set(xlabel="time (s)", ylabel="input")
        bottom.legend(fontsize="small")
    fig.suptitle(f"Unit step, {U_MIN} <= u <= {U_MAX} (limits dashed, bound 0.8 dotted)")
    fig.tight_layout()
    figures["design_rule"] = fig
    return figures


def run(quick: bool = False) -> StudyResult:
    """Check (2.178) and the design rule (2.179) by simulation.

    Parameters
    ----------
    quick : bool
        Sample the loop at 2 ms instead of 1 ms.
    """
    dt = 2e-3 if quick else 1e-3
    ours: dict[str, float | str] = {}
    dampings = SMALL_DAMPING + LARGE_DAMPING
    free = Actuator.unconstrained()
    runs = simulate_batch(plant(), [controller(*_gains(z, 1.0), dt) for z in dampings], free,
                          Scenario(10.0, reference=1.0))
    responses = dict(zip(dampings, runs, strict=True))
    rows = []
    for zeta, traj in responses.items():
        k, tau_i = _gains(zeta, 1.0)
        u = traj.u_cmd[:, 0]
        argmax = float(traj.t[int(np.argmax(u))])
        t_max = peak_input_time(zeta, 1.0)
        rows.append({"zeta": zeta, "k": k, "tau_i": tau_i, "t_max (2.178)": t_max,
                     "argmax u (simulated)": argmax, "max u (simulated)": float(u.max()),
                     "u(max(t_max, 0)) analytic": float(input_response(max(t_max, 0.0), zeta,
                                                                       1.0)[0])})
        if zeta < 0.5:
            ours[f"t_max zeta = {zeta}: argmax of the simulated u(t) (s)"] = argmax
        else:
            ours[f"u(0) = k for zeta = {zeta}"] = float(u[0])
    ours["0.5 <= zeta <= 1: the simulated maximum of u(t) is at t = 0"] = (
        "yes" if all(int(np.argmax(responses[z].u_cmd[:, 0])) == 0 for z in LARGE_DAMPING)
        else "no")
    grid = np.linspace(0.5, 1.0, 51)
    ours["(2.178) t_max <= 0 on a grid of 0.5 <= zeta <= 1"] = (
        "yes" if all(peak_input_time(z, 1.0) <= 1e-15 for z in grid) else "no")

    # Three designs against -0.8 <= u <= 1, each for a unit step up and a unit step down:
    # (2.179) k = min(|u_min|, u_max) with zeta = 0.7; the same k with zeta = 0.3 (saturates);
    # zeta = 0.3 designed from u(t_max) = min(|u_min|, u_max).
    actuator = Actuator(U_MIN, U_MAX)
    bound = min(abs(U_MIN), U_MAX)
    gains = {"zeta = 0.7, k = 0.8 (2.179)": design(0.7, bound),
             "zeta = 0.3, k = 0.8 (rule misapplied)": _gains(0.3, bound / (2 * 0.3)),
             "zeta = 0.3 from u(t_max) = 0.8": design(0.3, bound)}
    cases = [(name, sign, limits) for name in gains for sign in (1.0, -1.0)
             for limits in (actuator, free)]
    batch = simulate_batch(plant(), [controller(*gains[name], dt) for name, _, _ in cases],
                           [limits for _, _, limits in cases],
                           [Scenario(30.0, reference=sign) for _, sign, _ in cases])
    result_of = {(name, sign, limits is free): traj
                 for (name, sign, limits), traj in zip(cases, batch, strict=True)}
    designs = []
    for name, (k, tau_i) in gains.items():
        constrained = [result_of[(name, sign, False)] for sign in (1.0, -1.0)]
        unconstrained = [result_of[(name, sign, True)] for sign in (1.0, -1.0)]
        designs.append({
            "design": name, "k": k, "tau_i": tau_i,
            "max u_cmd (step up)": float(np.max(unconstrained[0].u_cmd)),
            "min u_cmd (step down)": float(np.min(unconstrained[1].u_cmd)),
            "max |y - y_u|": max(float(np.max(np.abs(c.y - u.y)))
                                 for c, u in zip(constrained, unconstrained, strict=True)),
            "within limits": bool(all(np.all(t.u_cmd[:, 0] <= U_MAX)
                                      and np.all(t.u_cmd[:, 0] >= U_MIN) for t in constrained)),
        })
    table_designs = pd.DataFrame(designs).set_index("design")
    rule = table_designs.loc["zeta = 0.7, k = 0.8 (2.179)"]
    ours["(2.179) zeta = 0.7, k = min(|u_min|, u_max): command never beyond the limits"] = (
        "yes" if rule["within limits"] else "no")
    ours["(2.179) zeta = 0.7: max |y - y_unconstrained|"] = float(rule["max |y - y_u|"])
    bad = table_designs.loc["zeta = 0.3, k = 0.8 (rule misapplied)"]
    ours["zeta = 0.3 with k = min(|u_min|, u_max): peak input / k"] = float(
        bad["max u_cmd (step up)"] / bad["k"])
    good = table_designs.loc["zeta = 0.3 from u(t_max) = 0.8"]
    ours["zeta = 0.3 designed from u(t_max) = min(|u_min|, u_max): peak |u| / bound"] = float(
        max(good["max u_cmd (step up)"], -good["min u_cmd (step down)"]) / bound)

    table = pd.DataFrame(rows).set_index("zeta")
    result = StudyResult.from_reference(
        "single_integrator_pi", ours,
        figures=_figures(responses, {name: (result_of[(name, 1.0, False)],
                                            result_of[(name, 1.0, True)]) for name in gains},
                         bound),
        tables=[Table("t_max (2.178) against the simulated unconstrained input, wn = 1",
                      table.round(5)),
                Table(f"Designs against the limits {U_MIN} <= u <= {U_MAX}, unit steps up and "
                      "down", table_designs.round(5))],
        notes=[f"Loop sampled at {dt} s (exact ZOH plant, forward-Euler PI (2.16)): the "
               "argmax of u lags t_max by about one sample."],
    )
    result.data.update({"responses": responses, "designs": table_designs})
    return result
