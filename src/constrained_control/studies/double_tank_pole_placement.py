"""Section 2.6.2 with pole placement: M for another controller (Figs 2.25-2.26, Table 2.9).

The PID is replaced by the pole-placement controller (2.191)-(2.197) with the PID's two slowest
poles and both observer poles at -0.2549, realized in observable canonical form
(:func:`~constrained_control.awbt.rst.rst_to_state_space`). The anti-windup designs are Mk
(Kapoor (2.41)), Ms (slowest closed-loop poles), Mc (a reconstruction: the thesis's definition
is lost) and none; the experiment is the full experiment compressed to 750 s.

Examples
--------
>>> from constrained_control.studies.double_tank_pole_placement import controller
>>> round(float(controller().Jy[0, 0]), 3)
102.89
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from constrained_control.awbt import design
from constrained_control.awbt.rst import double_tank_pole_placement, rst_to_state_space
from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.experiment import index_table, normed_table, rank_string, run_pairs
from constrained_control.sim.metrics import overshoot
from constrained_control.sim.scenario import Scenario
from constrained_control.studies import double_tank as tank
from constrained_control.studies.base import StudyResult, Table

ROWS = ["Mk", "Ms", "Mc", "no AWBT"]
PERIOD = 250.0
# DETAILS 1.7: least-squares fit of Table 2.9 (Mc's definition is lost in the text)
MC_RECONSTRUCTED = [-0.0687 + 0.0359j, -0.0687 - 0.0359j]


def polynomials() -> Any:
    """The RST polynomials (2.194)-(2.197) of the pole-placement design."""
    observer = [-0.2549, -0.2549]
    control = [-0.0257 + 0.0386j, -0.0257 - 0.0386j]
    return double_tank_pole_placement(tank.ALPHA, tank.BETA, observer, control)


def controller() -> TwoDofController:
    """The pole-placement controller as a 2-DoF state-space controller (DETAILS 1.7)."""
    rst = polynomials()
    return rst_to_state_space(rst.R, rst.S, rst.T)


def designs() -> dict[str, design.AwbtDesign]:
    """Mk, Ms, Mc (reconstructed) and no AWBT, computed by awbt/design.py."""
    ctrl, plant = controller(), tank.plant()
    return {
        "Mk": design.kapoor_gain(ctrl, plant),
        "Ms": design.slowest_poles_gain(ctrl, plant),
        "Mc": design.place_gain(ctrl, MC_RECONSTRUCTED, "Mc (reconstructed)"),
        "no AWBT": design.design_from_gain(ctrl, None, "none"),
    }


def controllers(sample_time: float) -> dict[str, StateSpaceController]:
    """One controller per design at ``sample_time``."""
    ctrl = controller()
    return {
        n: StateSpaceController(ctrl, d.M, sample_time=sample_time) for n, d in designs().items()
    }


def table(sample_time: float) -> pd.DataFrame:
    """Absolute indices of Table 2.9."""
    ctrls = controllers(sample_time)
    experiment = tank.full_experiment(period=PERIOD)
    columns = {n: (experiment, w) for n, w in tank.full_windows(PERIOD).items()}
    return index_table(tank.plant(), ctrls, tank.pump(), columns, unconstrained=ctrls["no AWBT"])


def _figures(sample_time: float) -> dict[str, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from constrained_control.studies.double_tank_pid import controllers as pid_controllers

    plant = tank.plant()
    free = Actuator.unconstrained()
    experiment = tank.full_experiment(period=PERIOD)
    pp_twin, pid_twin = simulate_batch(
        plant,
        [controllers(sample_time)["no AWBT"], pid_controllers(sample_time)["no AWBT"]],
        free,
        experiment,
    )
    figs: dict[str, Any] = {}
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(pp_twin.t, pp_twin.y[:, 0], label="pole placement")
    ax.plot(pid_twin.t, pid_twin.y[:, 0], "--", label="PID")
    ax.set(
        xlabel="time (s)", ylabel="output", xlim=(0, 750), title="Fig 2.25: unconstrained responses"
    )
    ax.legend()
    fig.tight_layout()
    figs["fig_2_25"] = fig

    ctrls = controllers(sample_time)
    runs, twins = run_pairs(
        plant, ctrls, tank.pump(), {"full": experiment}, unconstrained=ctrls["no AWBT"]
    )
    fig = tank.design_figure({n: runs[(n, "full")] for n in ROWS},
                             {n: twins[(n, "full")] for n in ROWS}, 750.0, "Fig 2.26")
    figs["fig_2_26"] = fig
    return figs


def run(quick: bool = False) -> StudyResult:
    """Reproduce Table 2.9 and Figs 2.25-2.26.

    Parameters
    ----------
    quick : bool
        Accepted for the registry; the study is cheap (five runs), so both modes run the loop
        at 0.005 s. The smallest index, min(I) of the Load column (thesis 0.0048), converges
        as O(dt): 0.004746 at 0.01 s, 0.004760 at 0.005 s, 0.004770 at 0.0025 s.
    """
    sample_time = 0.005
    rst = polynomials()
    ours: dict[str, float | str] = {
        "r1 (2.194)": float(rst.R[1] / rst.R[0]),
        "s0 (2.197)": float(rst.S[0] / rst.R[0]),
        "s1 (2.196)": float(rst.S[1] / rst.R[0]),
        "s2 (2.195)": float(rst.S[2] / rst.R[0]),
    }
    d = designs()
    mk = np.sort(d["Mk"].eigenvalues.real)
    ours["Mk eig(F-MH) 1"], ours["Mk eig(F-MH) 2"] = float(mk[0]), float(mk[1])
    ours["Ms eig(F-MH) real part"] = float(d["Ms"].eigenvalues[0].real)
    ours["Ms eig(F-MH) imaginary part"] = float(np.max(d["Ms"].eigenvalues.imag))
    twin = simulate_batch(
        tank.plant(),
        [controllers(sample_time)["no AWBT"]],
        Actuator.unconstrained(),
        Scenario(750.0, reference=1.0),
    )[0]
    ours["unconstrained step overshoot (%)"] = 100 * overshoot(twin.y, final=1.0, initial=0.0)

    normed = normed_table(table(sample_time))
    for column in normed.columns:
        for name in ROWS:
            ours[f"Table 2.9 {name} {column}"] = float(normed.loc[name, column])
        ours[f"Table 2.9 min(I) {column}"] = float(normed.loc["min(I)", column])
        ours[f"Table 2.9 ranking {column}"] = rank_string(normed.loc[ROWS, column])
    eig_table = tank.design_table(d)
    tables = [
        Table("Anti-windup designs of the pole-placement controller", eig_table),
        Table("Table 2.9: normed errors (ours), last row min(I)", normed.round(4)),
    ]
    result = StudyResult.from_reference(
        "double_tank_pole_placement",
        ours,
        tables=tables,
        figures=_figures(sample_time),
        notes=[f"Sample time of this run: {sample_time} s."],
    )
    result.data["sample_time"] = sample_time
    return result
