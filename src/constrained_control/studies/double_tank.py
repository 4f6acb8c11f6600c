"""The double-tank case study of section 2.6.2: plant, controllers and experiment schedules.

Shared by the PID study (Tables 2.6-2.8), the pole-placement study (Table 2.9), the MPC study
(section 2.6.3) and the benchmarks. Every number comes from DETAILS.md section 1
(all "certain", reproduced): the plant (2.180)-(2.181) with alpha = 0.015, beta = 0.05,
u in [0, 1]; the Astrom-Rundqwist PID K = 5, Ti = 40, Td = 15, N = 5, b = 0.3; the experiments.

Examples
--------
>>> from constrained_control.studies.double_tank import plant, full_experiment
>>> plant().n_states
2
>>> full_experiment().duration
900.0
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from constrained_control.awbt.statespace import TwoDofController, pid_controller
from constrained_control.core.actuator import Actuator
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.scenario import Scenario

ALPHA = 0.015  # (2.180) outflow coefficient, 1/s
BETA = 0.05  # (2.180) pump gain
PID_SETTINGS = {
    "gain": 5.0,
    "integral_time": 40.0,
    "derivative_time": 15.0,
    "filter_ratio": 5.0,
    "setpoint_weight": 0.3,
}
IMPULSE = 0.5  # x2 jump of the full experiment
LOAD = -0.65  # load added after the saturation


def plant(alpha: float = ALPHA, beta: float = BETA) -> LinearPlant:
    """The linearized double tank (2.180)-(2.181).

    ``x' = [[-a, 0], [a, -a]] x + [b, 0] u``, ``y = x2``.
    """
    return LinearPlant(
        [[-alpha, 0.0], [alpha, -alpha]],
        [[beta], [0.0]],
        [[0.0, 1.0]],
        state_names=["upper level", "lower level"],
        input_names=["pump"],
        output_names=["lower level"],
    )


def pump() -> Actuator:
    """The pump: ``u_hat = sat(u)`` in ``[0, 1]``."""
    return Actuator(lower=0.0, upper=1.0)


def pid() -> TwoDofController:
    """The 2-DoF PID of Astrom and Rundqwist (1989) (DETAILS 1.2-1.3)."""
    return pid_controller(**PID_SETTINGS)


def full_experiment(
    start: float = 0.0,
    period: float = 300.0,
    reference: float = 1.0,
    impulse: float = IMPULSE,
    load: float = LOAD,
) -> Scenario:
    """The full experiment of Table 2.6 (``period = 300``) or Table 2.9 (``period = 250``).

    Unit step at ``start``; ``x2 += impulse`` at ``start + period``; ``load`` added after the
    saturation from ``start + 2 period``.

    ``period = 300`` is the PID experiment (900 s, Table 2.6); ``period = 250`` the
    pole-placement one (750 s, Table 2.9).
    """
    return Scenario(
        duration=start + 3 * period,
        reference=reference,
        impulses=[(start + period, [0.0, impulse])] if impulse else [],
        loads=[(start + 2 * period, [load])] if load else [],
        name="full experiment",
    )


def full_windows(period: float = 300.0) -> dict[str, tuple[float, float]]:
    """The windows of Table 2.6 / 2.9: Full, Reference, Impulse, Load."""
    return {
        "Full": (0.0, 3 * period),
        "Reference": (0.0, period),
        "Impulse": (period, 2 * period),
        "Load": (2 * period, 3 * period),
    }


def reference_experiment(step: float) -> Scenario:
    """Table 2.7: a reference step of size ``step`` from rest, 600 s, no disturbances."""
    return Scenario(duration=600.0, reference=step, name=f"r = {step:g}")


def impulse_experiment(jump: float) -> Scenario:
    """Table 2.8: unit step at 0, ``x2 += jump`` at 300 s, 900 s; window [300, 900)."""
    return Scenario(
        duration=900.0, reference=1.0, impulses=[(300.0, [0.0, jump])], name=f"dx2 = {jump:g}"
    )


def pole_placement_polynomials() -> tuple[np.ndarray, np.ndarray]:
    """``(Ao, Ac)`` of (2.191)-(2.197).

    ``Ao = (s + 0.2549)^2``, ``Ac`` with roots ``-0.0257 +/- 0.0386i``.

    The poles are the PID loop's: Ac at its two slowest poles, both observer poles at its
    fastest real pole (L1762-1765).
    """
    return np.poly([-0.2549, -0.2549]), np.real(np.poly([-0.0257 + 0.0386j, -0.0257 - 0.0386j]))


def design_table(designs: dict[str, Any]) -> pd.DataFrame:
    """M, eig(F - M H) and the stability verdict of each anti-windup design, one row each."""
    return pd.DataFrame(
        {
            "M": [np.array2string(v.M.ravel(), precision=5) for v in designs.values()],
            "eig(F - M H)": [np.array2string(v.eigenvalues, precision=4) for v in designs.values()],
            "stable F - M H": [v.stable for v in designs.values()],
        },
        index=list(designs),
    )


def design_figure(runs: dict[str, Any], twins: dict[str, Any], end: float, title: str) -> Any:
    """Figs 2.23 / 2.26: constrained (solid), unconstrained (dashed) and input (dotted), 2x2."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9, 5.5), sharex=True, sharey=True)
    for ax, name, label in zip(axes.ravel(), runs, "abcd", strict=False):
        run, twin = runs[name], twins[name]
        ax.plot(twin.t, twin.y[:, 0], "--", color="grey", label="unconstrained")
        ax.plot(run.t, run.y[:, 0], label="constrained")
        ax.plot(run.t, run.u_applied[:, 0], ":", label="input")
        ax.set_title(f"({label}) {name}")
        ax.set_xlim(0, end)
        ax.set_ylim(-0.1, 1.6)
    axes[0, 0].legend(fontsize="small")
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
