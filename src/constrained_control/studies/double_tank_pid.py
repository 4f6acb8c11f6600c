"""Section 2.6.2 with the PID: choosing the anti-windup gain M (Figs 2.21-2.24, Tables 2.6-2.8).

The double tank (2.180)-(2.181) under the Astrom-Rundqwist 2-DoF PID, with observer-based
anti-windup (2.22)-(2.25) for the gains Ma (Astrom: eig(F - M H) = -0.05, -0.05), Mk (Kapoor
(2.41)), Mh (Hanus, M = Gr Jr^-1), Ms (the slowest closed-loop poles, the thesis's proposal)
and none. Every M and every eigenvalue comes out of :mod:`constrained_control.awbt.design`;
the tables come from :func:`constrained_control.sim.experiment.index_table` on the batch fast
path.

Examples
--------
>>> from constrained_control.studies.double_tank_pid import designs
>>> sorted(designs())
['Ma', 'Mh', 'Mk', 'Ms', 'marginal', 'no AWBT']
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from constrained_control.awbt import design
from constrained_control.awbt.statespace import StateSpaceController
from constrained_control.core.actuator import Actuator
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.experiment import index_table, normed_table, rank_string, run_pairs
from constrained_control.sim.metrics import overshoot
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies import double_tank as tank
from constrained_control.studies.base import StudyResult, Table

TABLE_DESIGNS = ["Ma", "Mk", "Mh", "Ms", "no AWBT"]
STEPS = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
JUMPS = [0.1, 0.5, 1.0, 1.5, 2.0]


def designs() -> dict[str, design.AwbtDesign]:
    """The anti-windup designs of section 2.6.2, computed (not typed) from the PID and plant."""
    pid, plant = tank.pid(), tank.plant()
    return {
        "Ma": design.astrom_gain(pid, [-0.05, -0.05]),
        "Mk": design.kapoor_gain(pid, plant),
        "Mh": design.hanus_gain(pid),
        "Ms": design.slowest_poles_gain(pid, plant),
        # Fig 2.22: stable F - M H, yet the saturated loop only marginally stable
        "marginal": design.place_gain(pid, [-0.0020 + 0.0198j, -0.0020 - 0.0198j], "placed"),
        "no AWBT": design.design_from_gain(pid, None, "none"),
    }


def controllers(sample_time: float) -> dict[str, StateSpaceController]:
    """One :class:`StateSpaceController` per design, at ``sample_time``."""
    pid = tank.pid()
    return {
        name: StateSpaceController(pid, d.M, sample_time=sample_time)
        for name, d in designs().items()
    }


def tables(sample_time: float) -> dict[str, pd.DataFrame]:
    """Absolute indices of Tables 2.6, 2.7 and 2.8 (rows: designs; columns: experiments)."""
    ctrls = controllers(sample_time)
    chosen = {name: ctrls[name] for name in TABLE_DESIGNS}
    plant, pump, twin = tank.plant(), tank.pump(), ctrls["no AWBT"]
    full = tank.full_experiment()
    t26 = {name: (full, window) for name, window in tank.full_windows().items()}
    t27 = {f"r={s:g}": (tank.reference_experiment(s), None) for s in STEPS}
    t28 = {f"dx2={j:g}": (tank.impulse_experiment(j), (300.0, 900.0)) for j in JUMPS}
    return {
        "Table 2.6": index_table(plant, chosen, pump, t26, unconstrained=twin),
        "Table 2.7": index_table(plant, chosen, pump, t27, unconstrained=twin),
        "Table 2.8": index_table(plant, chosen, pump, t28, unconstrained=twin),
    }


def cautiousness(gammas: np.ndarray) -> dict[str, Any]:
    """Fig 2.24: where the cautious-Hanus locus meets the real axis, and its limit."""
    pid = tank.pid()
    locus = design.cautious_locus(pid, gammas)
    imag = np.max(np.abs(locus.imag), axis=1)
    first_real = int(np.argmax(imag < 1e-12))
    # refine the meeting point by bisection on gamma
    lo, hi = float(gammas[first_real - 1]), float(gammas[first_real])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        eig = design.cautious_gain(pid, mid).eigenvalues
        lo, hi = (mid, hi) if np.max(np.abs(eig.imag)) > 1e-12 else (lo, mid)
    meeting = float(np.mean(design.cautious_gain(pid, hi).eigenvalues.real))
    large = design.cautious_gain(pid, 1e9).eigenvalues
    ms = designs()["Ms"].eigenvalues
    ma = designs()["Ma"].eigenvalues
    # distance of the locus (both eigenvalues at once) to the Ma and Ms pairs
    ordered = np.sort_complex(locus)
    distance = min(
        float(np.min(np.max(np.abs(ordered - np.sort_complex(target)), axis=1)))
        for target in (ms, ma)
    )
    return {
        "gamma_real": hi,
        "meeting": meeting,
        "fast_limit": float(np.min(large.real)),
        "slow_limit": float(np.max(large.real)),
        "distance_to_Ma_Ms": distance,
        "locus": locus,
    }


def marginal_run(sample_time: float) -> Trajectory:
    """Fig 2.22: the marginal design under a unit step, 900 s."""
    ctrl = controllers(sample_time)["marginal"]
    return simulate_batch(tank.plant(), [ctrl], tank.pump(), Scenario(900.0, reference=1.0))[0]


def _figures(sample_time: float, cautious: dict[str, Any]) -> dict[str, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plant, pump = tank.plant(), tank.pump()
    ctrls = controllers(sample_time)
    shown = {n: ctrls[n] for n in ["no AWBT", "Ma", "Mk", "Mh", "Ms"]}
    full_runs, full_twins = run_pairs(
        plant, shown, pump, {"full": tank.full_experiment()}, unconstrained=ctrls["no AWBT"]
    )
    runs = {n: full_runs[(n, "full")] for n in shown}
    twin = full_twins[("no AWBT", "full")]
    figs: dict[str, Any] = {}

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(twin.t, twin.y[:, 0], label="unconstrained")
    ax.plot(runs["no AWBT"].t, runs["no AWBT"].y[:, 0], "--", label="constrained, no AWBT")
    ax.set(xlabel="time (s)", ylabel="output", title="Fig 2.21", xlim=(0, 900))
    ax.legend()
    fig.tight_layout()
    figs["fig_2_21"] = fig

    marginal = marginal_run(sample_time)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(marginal.t, marginal.y[:, 0], label="output")
    ax.plot(marginal.t, marginal.u_applied[:, 0], ":", label="input")
    ax.set(
        xlabel="time (s)",
        ylabel="output",
        title="Fig 2.22: eig(F - MH) = -0.0020 +/- 0.0198i",
        xlim=(0, 900),
    )
    ax.legend()
    fig.tight_layout()
    figs["fig_2_22"] = fig

    fig = tank.design_figure({n: runs[n] for n in ["Ma", "Mk", "Mh", "Ms"]},
                             dict.fromkeys(["Ma", "Mk", "Mh", "Ms"], twin), 900.0, "Fig 2.23")
    figs["fig_2_23"] = fig

    fig, ax = plt.subplots(figsize=(6, 3.5))
    locus = cautious["locus"]
    ax.plot(locus.real.ravel(), locus.imag.ravel(), ".", ms=2, label="eig(F - M(gamma) H)")
    for name, marker in (("Mh", "o"), ("Ma", "s"), ("Ms", "^")):
        eig = designs()[name].eigenvalues
        ax.plot(eig.real, eig.imag, marker, label=name)
    ax.set(
        xlabel="Real axis",
        ylabel="Imag axis",
        xlim=(-0.35, 0.01),
        ylim=(-0.045, 0.045),
        title="Fig 2.24: conditioning with cautiousness",
    )
    ax.legend(fontsize="small")
    fig.tight_layout()
    figs["fig_2_24"] = fig
    return figs


def run(quick: bool = False) -> StudyResult:
    """Reproduce section 2.6.2 with the PID.

    Parameters
    ----------
    quick : bool
        Run the loop at 0.02 s instead of 0.01 s (the tables move by less than 0.01).
    """
    sample_time = 0.02 if quick else 0.01
    ours: dict[str, float | str] = {}
    d = designs()
    pid, plant = tank.pid(), tank.plant()
    poles = np.linalg.eigvals(pid.closed_loop(plant)[0])
    real = np.sort(poles[np.abs(poles.imag) < 1e-9].real)
    pair = poles[poles.imag > 1e-9][0]
    ours["closed-loop pole 1 (real)"] = float(real[0])
    ours["closed-loop pole 2 (real)"] = float(real[1])
    ours["closed-loop poles 3,4 real part"] = float(pair.real)
    ours["closed-loop poles 3,4 imaginary part"] = float(pair.imag)
    for name in ("Ma", "Mk"):
        eig = np.sort(d[name].eigenvalues.real)
        ours[f"{name} eig(F-MH) 1"], ours[f"{name} eig(F-MH) 2"] = float(eig[0]), float(eig[1])
    for name in ("Mh", "Ms"):
        eig = d[name].eigenvalues
        ours[f"{name} eig(F-MH) real part"] = float(eig[0].real)
        ours[f"{name} eig(F-MH) imaginary part"] = float(np.max(eig.imag))

    ctrls = controllers(sample_time)
    twin = simulate_batch(
        plant, [ctrls["no AWBT"]], Actuator.unconstrained(), Scenario(600.0, reference=1.0)
    )[0]
    ours["unconstrained step overshoot (%)"] = 100 * overshoot(twin.y, final=1.0, initial=0.0)
    marginal = marginal_run(sample_time)
    late = marginal.y[marginal.t >= 300.0, 0]
    ours["Fig 2.22 marginal design: min y after 300 s"] = float(np.min(late))
    ours["Fig 2.22 marginal design: max y after 300 s"] = float(np.max(late))

    cautious = cautiousness(np.concatenate([np.linspace(0, 20, 401), np.geomspace(20, 1e6, 200)]))
    ours["Fig 2.24 cautiousness: gamma where eig(F-MH) become real"] = cautious["gamma_real"]
    ours["Fig 2.24 cautiousness: real-axis meeting point"] = cautious["meeting"]
    ours["Fig 2.24 cautiousness: eig(F-MH) as gamma -> inf (fast pole)"] = cautious["fast_limit"]
    ours["Fig 2.24 cautiousness reaches the Ma or Ms poles"] = (
        "yes" if cautious["distance_to_Ma_Ms"] < 1e-3 else "no"
    )

    result_tables = []
    for title, table in tables(sample_time).items():
        normed = normed_table(table)
        for column in table.columns:
            for name in TABLE_DESIGNS:
                ours[f"{title} {name} {column}"] = float(normed.loc[name, column])
            ours[f"{title} min(I) {column}"] = float(normed.loc["min(I)", column])
            ours[f"{title} ranking {column}"] = rank_string(normed.loc[TABLE_DESIGNS, column])
        result_tables.append(
            Table(f"{title}: normed errors (ours), last row min(I)", normed.round(4))
        )
    eig_table = tank.design_table(d)
    result_tables.insert(0, Table("Anti-windup designs (computed by awbt/design.py)", eig_table))
    result = StudyResult.from_reference(
        "double_tank_pid",
        ours,
        tables=result_tables,
        figures=_figures(sample_time, cautious),
        notes=[f"Sample time of this run: {sample_time} s."],
    )
    result.data["sample_time"] = sample_time
    return result
