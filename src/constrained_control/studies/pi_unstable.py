"""PI control of an unstable first-order plant with and without saturation (thesis 1.1, Fig 1.1).

The thesis shows (Fig 1.1, axes: output 0-2, input within +-4, 5 s) that a PI loop around an
unstable plant which is fine without limits diverges when the actuator saturates. The plant,
gains and limit are not stated. **Reconstruction:** ``G = 1/(s - a)`` with ``a = 1``, the PI
``u = K (e + 1/Ti int e)`` with ``K = 4`` (the unsaturated input starts at ``K r = 4``, the
figure's axis) and ``Ti = 0.5 s`` (closed loop ``s^2 + 3 s + 8``: 40 % overshoot, settled in
2.7 s, inside the 5 s window), and ``|u| <= 1.5``. With the limit the unit step diverges.

Analytic fact checked by simulation: with ``|u| <= u_max`` the state of ``x' = a x + u`` can be
brought back only from ``|x| < u_max/a`` (beyond it ``x' >= a |x| - u_max > 0`` whatever the
controller does), so no step above ``u_max/a`` can be held, and a loop whose overshoot crosses
``u_max/a`` is lost. The largest step the saturated PI survives is found by bisection (batch
runs of the linear laws); the loop is homogeneous, so it scales with ``u_max``.

Examples
--------
>>> from constrained_control.studies.pi_unstable import LIMIT, POLE, recoverable_bound
>>> recoverable_bound(LIMIT, POLE)
1.5
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import control
import numpy as np
import pandas as pd

from constrained_control.awbt.pid import PID, BackCalculationPID, PIDController
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.metrics import overshoot, settling_time
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate, simulate_unconstrained
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies.base import StudyResult, Table

POLE = 1.0            # a in G = 1/(s - a)  (reconstruction)
GAIN = 4.0            # K                    (reconstruction)
INTEGRAL_TIME = 0.5   # Ti, seconds          (reconstruction)
LIMIT = 1.5           # |u| <= u_max         (reconstruction)
DURATION = 5.0        # Fig 1.1 time axis
SAMPLE_TIME = 0.01


def plant(pole: float = POLE) -> LinearPlant:
    """``G = 1/(s - a)``: ``x' = a x + u``, ``y = x``."""
    return LinearPlant([[pole]], [[1.0]], [[1.0]], state_names=["x"])


def actuator(limit: float = LIMIT) -> Actuator:
    """``|u| <= limit``."""
    return Actuator(-limit, limit)


def settings(sample_time: float = SAMPLE_TIME) -> PID:
    """The PI ``K (1 + 1/(Ti s))``."""
    return PID(gain=GAIN, integral_time=INTEGRAL_TIME, sample_time=sample_time)


def recoverable_bound(limit: float, pole: float) -> float:
    """``u_max/a``: the edge of the region from which ``x' = a x + u, |u| <= u_max`` returns.

    Examples
    --------
    >>> recoverable_bound(2.0, 0.5)
    4.0
    """
    return float(limit) / float(pole)


def _largest_bounded(
    make_scenario: Callable[[float], Scenario],
    controller: Controller,
    limit: float,
    upper: float,
    points: int,
    rounds: int,
) -> float:
    """Largest size (step or initial state) for which the saturated loop stays below u_max/a.

    Grid search refined ``rounds`` times, each round one batch of ``points`` runs. A run is
    lost as soon as ``|y|`` exceeds ``u_max/a`` (on either side: near the critical size the
    wound-up integrator may throw the output out below), so a run survives when
    ``max |y| < u_max/a`` and it has settled (``|y - r| < 0.01 u_max/a`` at the end).
    """
    bound = recoverable_bound(limit, POLE)
    low, high = 0.0, float(upper)
    model, act = plant(), actuator(limit)
    for _ in range(rounds):
        sizes = np.linspace(low, high, points)
        runs = simulate_batch(model, [controller] * points, act, [make_scenario(s) for s in sizes])
        ok = np.array([np.max(np.abs(run.y[:, 0])) < bound
                       and abs(run.y[-1, 0] - run.r[-1, 0]) < 0.01 * bound for run in runs])
        if ok.all():
            return float(high)
        first_bad = int(np.argmax(~ok))
        if first_bad == 0:
            return 0.0
        low, high = float(sizes[first_bad - 1]), float(sizes[first_bad])
    return low


def critical_step(controller: Controller, limit: float = LIMIT, horizon: float = 20.0,
                  points: int = 41, rounds: int = 3) -> float:
    """Largest reference step (from rest) the saturated loop survives (bisection by grids)."""
    return _largest_bounded(lambda r: Scenario(horizon, reference=r), controller, limit,
                            recoverable_bound(limit, POLE), points, rounds)


def recoverable_state(limit: float = LIMIT, horizon: float = 20.0, points: int = 41,
                      rounds: int = 3, sample_time: float = SAMPLE_TIME) -> float:
    """Largest initial state from which a high-gain saturated P loop returns to 0 (r = 0).

    With ``u = -K x`` saturated this is the recoverable region of the plant itself: its
    edge is ``u_max/a``.
    """
    proportional = PIDController(PID(gain=GAIN, sample_time=sample_time))
    return _largest_bounded(lambda x0: Scenario(horizon, initial_state=[x0]), proportional,
                            limit, 2.0 * recoverable_bound(limit, POLE), points, rounds)


def _figure(saturated: Trajectory, free: Trajectory, tracked: Trajectory) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5))
    axes = fig.subplots(2, 2, sharex=True)
    for column, (traj, title) in enumerate(((saturated, "with saturation |u| <= 1.5"),
                                            (free, "without saturation"))):
        top, bottom = axes[0, column], axes[1, column]
        top.plot(traj.t, traj.y[:, 0], label="output")
        top.plot(traj.t, traj.r[:, 0], ":", color="grey", label="reference")
        if column == 0:
            top.plot(tracked.t, tracked.y[:, 0], "--", label="back-calculation AWBT")
            top.plot(free.t, free.y[:, 0], color="grey", lw=0.8, alpha=0.6,
                     label="unconstrained")
        top.set(ylim=(0, 2), title=title, ylabel="output")
        top.legend(fontsize="small", loc="upper right")
        bottom.plot(traj.t, traj.u_cmd[:, 0], ":", label="commanded")
        bottom.plot(traj.t, traj.u_applied[:, 0], label="applied")
        if column == 0:
            for value in (-LIMIT, LIMIT):
                bottom.axhline(value, color="red", lw=0.8, ls="--")
        bottom.set(ylim=(-4, 4), xlim=(0, DURATION), xlabel="time (s)", ylabel="input")
        bottom.legend(fontsize="small", loc="lower right")
    fig.suptitle("Fig 1.1: PI control of G = 1/(s - 1), unit reference step")
    fig.tight_layout()
    return fig


def run(quick: bool = False) -> StudyResult:
    """Reproduce Fig 1.1 and check the loss of stability under saturation.

    Parameters
    ----------
    quick : bool
        Coarser bisection grids (resolution about 1e-3 instead of 3e-5).
    """
    points, rounds = (21, 3) if quick else (41, 4)
    pi = PIDController(settings())
    scenario = Scenario(DURATION, reference=1.0)
    free = simulate_unconstrained(plant(), pi, scenario)
    # The overshoot check runs ten times finer: the sampled loop is O(T) from the continuous
    # one (41.5 % at T = 0.01 s against 40.3 %).
    fine = simulate_unconstrained(plant(), PIDController(settings(SAMPLE_TIME / 10)), scenario)
    saturated = simulate(plant(), pi, actuator(), scenario)
    tracked = simulate(plant(), BackCalculationPID(settings()), actuator(), scenario)

    ours: dict[str, float | str] = {}
    ours["Unsaturated loop: overshoot of the unit step (%)"] = 100 * overshoot(fine.y, 1.0, 0.0)
    loop = control.feedback(control.tf([GAIN * INTEGRAL_TIME, GAIN],
                                       [INTEGRAL_TIME, 0.0]) * control.tf([1.0], [1.0, -POLE]))
    reference_overshoot = float(control.step_info(loop)["Overshoot"])
    ours["Unsaturated loop settles within 5 s (2 % band)"] = (
        "yes" if settling_time(free.y, free.t, final=1.0) < DURATION else "no")
    ours["Unsaturated input within the figure's +-4 and output within 0-2"] = (
        "yes" if np.max(np.abs(free.u_cmd)) <= 4.0 and 0 <= np.min(free.y)
        and np.max(free.y) <= 2.0 else "no")
    bound = recoverable_bound(LIMIT, POLE)
    escape = int(np.argmax(saturated.y[:, 0] > bound)) if np.any(saturated.y > bound) else -1
    diverges = escape >= 0 and bool(np.all(np.diff(saturated.y[escape:, 0]) > 0))
    ours["Saturated loop diverges for the unit step (y leaves u_max/a and grows)"] = (
        "yes" if diverges else "no")
    ours["Recoverable region edge u_max/a (saturated P loop, bisection on x(0))"] = (
        recoverable_state(points=points, rounds=rounds))

    critical = {
        "PI, no anti-windup": critical_step(pi, points=points, rounds=rounds),
        "PI, back-calculation tau_t = Ti": critical_step(BackCalculationPID(settings()),
                                                         points=points, rounds=rounds),
        "PI, back-calculation tau_t = T": critical_step(
            BackCalculationPID(settings(), tracking_time=SAMPLE_TIME), points=points,
            rounds=rounds),
    }
    doubled = critical_step(pi, limit=2 * LIMIT, points=points, rounds=rounds)
    ours["Critical step of the saturated PI below u_max/a"] = (
        "yes" if all(v < bound for v in critical.values()) else "no")
    ours["Critical step / u_max independent of u_max (homogeneous loop)"] = (
        "yes" if abs(critical["PI, no anti-windup"] / LIMIT - doubled / (2 * LIMIT))
        <= 2 * (bound / (points - 1) ** rounds) / LIMIT + 1e-9 else "no")
    ours["Back-calculation keeps the unit step of Fig 1.1 stable"] = (
        "yes" if np.max(tracked.y) < bound and abs(tracked.y[-1, 0] - 1.0) < 0.05 else "no")

    table = pd.DataFrame(
        {"largest step survived": list(critical.values()),
         "as a fraction of u_max/a": [v / bound for v in critical.values()]},
        index=list(critical),
    )
    table.loc["analytic bound u_max/a"] = [bound, 1.0]
    summary = pd.DataFrame({
        "overshoot (%)": [100 * overshoot(free.y, 1.0, 0.0), float("nan"),
                          100 * overshoot(tracked.y, 1.0, 0.0)],
        "y at 5 s": [free.y[-1, 0], saturated.y[-1, 0], tracked.y[-1, 0]],
        "max |u_cmd|": [np.max(np.abs(run.u_cmd)) for run in (free, saturated, tracked)],
    }, index=["without saturation", "saturated, no AWBT", "saturated, back-calculation"])
    result = StudyResult.from_reference(
        "pi_unstable", ours,
        figures={"fig_1_1": _figure(saturated, free, tracked)},
        tables=[Table("Fig 1.1 runs (unit step, 5 s)", summary.round(4)),
                Table("Largest reference step the saturated loop survives (|u| <= 1.5)",
                      table.round(4))],
        notes=[f"Reference overshoot from python-control step_info on the continuous loop: "
               f"{reference_overshoot:.2f} %; the figure's loop runs sampled at {SAMPLE_TIME} s "
               f"({100 * overshoot(free.y, 1.0, 0.0):.2f} %), the overshoot check at "
               f"{SAMPLE_TIME / 10} s.",
               f"Bisection: {rounds} rounds of {points}-point batch grids."],
    )
    result.data.update({"critical": critical, "free": free, "saturated": saturated,
                        "tracked": tracked, "reference_overshoot": reference_overshoot})
    return result
