"""Table 2.5, generated: AWBT, predictive control, rescaling and gain scheduling side by side.

The thesis's Table 2.5 is lost in the text; its surrounding prose survives (sections 2.4-2.5,
p. 50 and p. 63-64) and names the properties compared: whether the controller output stays
within the limits, the computational burden, the number of design parameters, and the
performance of the constrained response. This study measures them on two benchmarks, each
strategy built from the library (never re-implemented):

* **chain**: the fourth-order integrator chain (2.170)-(2.171), ``x(0) = (10, 1, 0, 0)``,
  ``|u| <= 1``, 40 s. AWBT: observer-based state feedback measuring ``y = x1`` with the observer
  driven by the applied input (``M = B``, Astrom-Rundqwist). MPC: ``PredictiveController`` at
  0.1 s, ``N2 = 80``, ``Nu = 20``, move weight 1 (a tuning choice of this study). Rescaling:
  order-n rescaling with ``P`` from the Lyapunov equation, adaptive from level 4, and the fixed
  level of the conservative bound (2.151) (the guaranteed variant). Gain scheduling:
  ``gamma = 1, N = 10, delta = 0.1``.
* **tank**: the double tank (2.180)-(2.181), ``u in [0, 1]``, a unit reference step and the
  ``x2 += 0.5`` impulse at 300 s (600 s; the load part of the full experiment is left out because
  the state feedbacks have no integral action). AWBT: the 2-DoF PID with ``Ms`` (Table 2.6's
  best) and without AWBT. MPC: the section 2.6.3 criterion (DETAILS 1.8 reconstruction: Ts = 1 s,
  N2 = 50, Nu = 49, lambda = 2.25) without the integral state (there is no load here; with the
  integral weight 1e-3 of DETAILS the unconstrained MPC itself overshoots by 44 %). Rescaling
  and gain scheduling: state feedback in lower companion coordinates with the pole-placement poles
  ``-0.0257 +/- 0.0386i`` (DETAILS 1.7); rescaling with ``scaling="feedback"`` (only the feedback
  dilated: the pole scaling (2.169) asks for ``u = a'x``, which is the lower limit ``u = 0``
  here, and its level collapses) from the level at which the bound is twice the largest input;
  gain scheduling with ``gamma = 0.05``, ``N = 100 s``, ``delta = 0.02`` (the tank is some 20
  times slower than the chain).

Measured per run: worst violation of the input limits by the controller output
(``max(u_cmd - u_max, u_min - u_cmd, 0)``), the index (2.190) against the run's own
unconstrained twin, the 2 % settling time, whether the loop converges, the computation per
step (a replay of ``output`` + ``update`` over the recorded signals; Python-level, so it
mostly measures interpreter overhead and is not asserted), and the design parameters beyond
the plant model.

Examples
--------
>>> from constrained_control.studies.strategy_comparison import violation
>>> import numpy as np
>>> violation(np.array([[0.5], [1.5], [-2.0]]), -1.0, 1.0)
1.0
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import scipy.signal

from constrained_control.awbt.statespace import (
    StateSpaceController,
    observer_anti_windup_gain,
    observer_controller,
)
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.plant import LinearPlant
from constrained_control.core.timebase import Continuous
from constrained_control.lti.statespace import StateSpace
from constrained_control.mpc.controller import PredictiveController
from constrained_control.mpc.problem import MPCProblem
from constrained_control.nonlinear.gain_scheduling import (
    GainSchedulingController,
    closed_loop_poles,
    lower_companion,
)
from constrained_control.nonlinear.rescaling import RescalingController
from constrained_control.sim.metrics import performance_index, settling_time
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate, simulate_unconstrained
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies import double_tank as tank
from constrained_control.studies import gain_scheduling as chain
from constrained_control.studies.base import StudyResult, Table
from constrained_control.studies.double_tank_pid import designs as pid_designs

TANK_POLES = (-0.0257 + 0.0386j, -0.0257 - 0.0386j)  # Ac of the pole-placement design (DETAILS 1.7)


@dataclass
class Entry:
    """One strategy on one benchmark.

    Attributes
    ----------
    strategy : str
        Table row label.
    controller : Controller
        The controller.
    plant : LinearPlant
        The plant as this controller sees it (measurement matrix).
    output_scale : float
        Factor from the first measured signal to the benchmark's output.
    parameters : list of str
        Design parameters beyond the plant model, with their sizes.
    """

    strategy: str
    controller: Controller
    plant: LinearPlant
    output_scale: float
    parameters: list[str]


def violation(u_cmd: np.ndarray, lower: float, upper: float) -> float:
    """Worst violation of ``[lower, upper]`` by the controller output (0 when within)."""
    u = np.asarray(u_cmd, dtype=float)[:, 0]
    return float(max(np.max(u - upper), np.max(lower - u), 0.0))


def per_step_seconds(controller: Controller, traj: Trajectory, repeats: int = 1,
                     samples: int = 2000) -> float:
    """Mean wall-clock seconds of ``output`` + ``update`` replayed over the first ``samples``
    samples of a recorded run (best of ``repeats``)."""
    r, y, u = traj.r, traj.y_measured, traj.u_applied
    count = min(samples, len(traj.t))
    best = math.inf
    for _ in range(repeats):
        state = controller.initial_state(r[0], y[0])
        start = time.perf_counter()
        for k in range(count):
            controller.output(state, r[k], y[k])
            state = controller.update(state, r[k], y[k], u[k])
        best = min(best, (time.perf_counter() - start) / count)
    return best


def _count(parameters: list[str]) -> int:
    total = 0
    for item in parameters:
        size = item.rsplit("(", 1)[-1].rstrip(")") if item.endswith(")") else "1"
        total += int(size) if size.isdigit() else 1
    return total


# -- benchmark 1: the fourth-order chain ---------------------------------------------------------
def chain_entries(quick: bool) -> list[Entry]:
    """The strategies on the fourth-order chain."""
    A, B = lower_companion(np.zeros(4))
    C1 = np.array([[1.0, 0.0, 0.0, 0.0]])
    full = chain.chain_plant()
    measured = LinearPlant(A, B, C1)
    limits = chain.actuator()
    observer_poles = 2.0 * closed_loop_poles(chain.GAIN, [1.0])[0]
    K = scipy.signal.place_poles(A.T, C1.T, observer_poles).gain_matrix.T
    design = observer_controller((A, B, C1), chain.GAIN.reshape(1, 4), K)
    mpc = PredictiveController(
        MPCProblem(StateSpace(A, B, C1, None, Continuous()), horizon=80, control_horizon=20,
                   sample_time=0.1, output_weight=1.0, move_weight=1.0, actuator=limits),
        observer_poles=[0.5, 0.5, 0.5, 0.5])
    adaptive = RescalingController(chain.GAIN, limits, initial_level=4.0, adaptation_rate=0.5)
    guaranteed_level = (1.0 / adaptive.input_bound(1.0)) ** 2  # (2.153) generalized
    fixed = RescalingController(chain.GAIN, limits, initial_level=guaranteed_level,
                                adaptation_rate=0.0)
    return [
        Entry("no compensation (saturated -L x)", chain.linear_feedback(0.01), full, 1.0,
              ["L (4)"]),
        Entry("AWBT (observer, M = B)", StateSpaceController(design, observer_anti_windup_gain(
            (A, B, C1)), sample_time=0.01), measured, 1.0, ["L (4)", "observer poles (4)"]),
        Entry("predictive control", mpc, measured, 1.0,
              ["sample time", "N2", "Nu", "output weight", "move weight",
               "observer poles (4)"]),
        Entry("rescaling, adaptive level", adaptive, full, 1.0,
              ["L (4)", "Q (10)", "level(0)", "eta"]),
        Entry("rescaling, level of (2.153)", fixed, full, 1.0, ["L (4)", "Q (10)", "level"]),
        Entry("gain scheduling", chain.scheduled(1.0, 10.0, 0.01), full, 1.0,
              ["L (4)", "gamma", "N", "delta"]),
    ]


# -- benchmark 2: the double tank ---------------------------------------------------------------
def tank_companion_plant() -> tuple[LinearPlant, np.ndarray, float]:
    """The double tank measured in lower companion coordinates ``xi = T x``.

    ``xi1 = x2 / (alpha beta)``, ``xi2 = (x1 - x2) / beta``: ``xi1' = xi2``,
    ``xi2' = -alpha^2 xi1 - 2 alpha xi2 + u`` (2.137) with ``a = (alpha^2, 2 alpha)``.
    Returns the plant (``y = xi``), the coefficients ``a`` and ``alpha beta``
    (``x2 = alpha beta xi1``).
    """
    a, b = tank.ALPHA, tank.BETA
    physical = tank.plant()
    T = np.array([[0.0, 1.0 / (a * b)], [1.0 / b, -1.0 / b]])
    return LinearPlant(physical.A, physical.B, T), np.array([a * a, 2 * a]), a * b


def tank_entries(quick: bool) -> list[Entry]:
    """The strategies on the double tank."""
    sample_time = 0.1 if quick else 0.01
    pump = tank.pump()
    physical = tank.plant()
    companion, coefficients, scale = tank_companion_plant()
    closed = np.real(np.poly(TANK_POLES))  # s^2 + c2 s + c1
    gain = np.array([closed[2], closed[1]]) - coefficients  # a + L = c
    d = pid_designs()
    pid = tank.pid()
    mpc = PredictiveController(
        MPCProblem(physical.system, horizon=50, control_horizon=49, sample_time=1.0,
                   output_weight=1.0, move_weight=2.25, actuator=pump))
    # "feedback" scaling: the plant keeps its own (stable) dynamics; the (2.169) pole scaling
    # would need u = a'x, i.e. u = 0 at the lower limit, and the level collapses
    probe = RescalingController(gain, pump, coefficients=coefficients, scaling="feedback")
    rescaled = RescalingController(gain, pump, coefficients=coefficients, scaling="feedback",
                                   initial_level=(2.0 / probe.input_bound(1.0)) ** 2,
                                   adaptation_rate=0.5, sample_time=sample_time)
    pid_parameters = ["K", "Ti", "Td", "N", "b"]
    return [
        Entry("PID, no AWBT", StateSpaceController(pid, d["no AWBT"].M, sample_time=sample_time),
              physical, 1.0, pid_parameters),
        Entry("AWBT (PID with Ms)", StateSpaceController(pid, d["Ms"].M, sample_time=sample_time),
              physical, 1.0, [*pid_parameters, "M poles (2)"]),
        Entry("predictive control", mpc, physical, 1.0,
              ["sample time", "N1", "N2", "Nu", "lambda"]),
        Entry("rescaling, adaptive level", rescaled, companion, scale,
              ["L (2)", "Q (3)", "level(0)", "eta"]),
        Entry("gain scheduling", GainSchedulingController(
            gain, pump, coefficients=coefficients, scheduling_gain=0.05,
            recovery_time=100.0, deadband=0.02, sample_time=sample_time), companion, scale,
              ["L (2)", "gamma", "N", "delta"]),
    ]


def tank_scenario(companion_scale: float | None = None) -> Scenario:
    """Unit step at 0 s, ``x2 += 0.5`` at 300 s, 600 s; the reference in the controller's units
    (``1 / (alpha beta)`` for the companion coordinates)."""
    reference = 1.0 if companion_scale is None else 1.0 / companion_scale
    return Scenario(600.0, reference=reference, impulses=[(300.0, [0.0, tank.IMPULSE])],
                    name="step and impulse")


def _evaluate(entry: Entry, actuator: Actuator, scenario: Scenario, final: float,
              repeats: int, peak: tuple[str, Callable[[np.ndarray, np.ndarray], float]]
              ) -> tuple[dict[str, Any], Trajectory, Trajectory]:
    run = simulate(entry.plant, entry.controller, actuator, scenario)
    twin = simulate_unconstrained(entry.plant, entry.controller, scenario)
    y = run.y[:, 0] * entry.output_scale
    y_twin = twin.y[:, 0] * entry.output_scale
    lower, upper = float(actuator.u_min[0]), float(actuator.u_max[0])
    converged = bool(np.all(np.isfinite(y)) and abs(y[-1] - final) < 1e-2 * max(1.0, abs(y[0])))
    row = {
        "strategy": entry.strategy,
        "worst violation by u_cmd": violation(run.u_cmd, lower, upper),
        "index (2.190) vs own unconstrained twin": performance_index(y, y_twin, run.t)
        if converged else math.inf,
        "settling time 2 % (s)": settling_time(y, run.t, final=final) if converged else math.inf,
        "converges": converged,
        peak[0]: peak[1](y, run.t),
        "computation per step (us)": 1e6 * per_step_seconds(entry.controller, run, repeats),
        "design parameters": _count(entry.parameters),
        "parameter list": ", ".join(entry.parameters),
        "sample time (s)": entry.controller.sample_time,
    }
    return row, run, twin


def _figures(runs: dict[str, dict[str, tuple[Trajectory, float]]]) -> dict[str, Any]:
    from matplotlib.figure import Figure

    figs: dict[str, Any] = {}
    for key, title, xlim, ylim in (("chain", "Fourth-order chain, x(0) = (10, 1, 0, 0)", 40,
                                    (-5, 12)),
                                   ("tank", "Double tank, step and impulse", 600, (-0.1, 1.8))):
        fig = Figure(figsize=(8, 6))
        axes = fig.subplots(2, 1, sharex=True)
        for label, (traj, scale) in runs[key].items():
            axes[0].plot(traj.t, traj.y[:, 0] * scale, label=label)
            axes[1].plot(traj.t, traj.u_cmd[:, 0], label=label)
        axes[0].set(ylabel="output", ylim=ylim)
        axes[0].legend(fontsize="x-small")
        axes[1].set(ylabel="controller output u_cmd", xlabel="time (s)", xlim=(0, xlim),
                    ylim=(-3, 3))
        fig.suptitle(f"Table 2.5 benchmark: {title}")
        fig.tight_layout()
        figs[f"benchmark_{key}"] = fig
    return figs


Builder = Callable[[bool], list[Entry]]


def run(quick: bool = False) -> StudyResult:
    """Generate Table 2.5 on the two benchmarks.

    Parameters
    ----------
    quick : bool
        The double tank's continuous-time controllers at 0.1 s instead of 0.01 s, and a
        single timing replay instead of the best of three.
    """
    repeats = 1 if quick else 3
    tables: dict[str, pd.DataFrame] = {}
    runs: dict[str, dict[str, tuple[Trajectory, float]]] = {"chain": {}, "tank": {}}
    chain_actuator = chain.actuator()
    rows = []
    for entry in chain_entries(quick):
        row, traj, _ = _evaluate(entry, chain_actuator, chain.start(10.0, duration=40.0), 0.0,
                                 repeats, ("undershoot", lambda y, t: float(np.min(y))))
        rows.append(row)
        runs["chain"][entry.strategy] = (traj, entry.output_scale)
    tables["chain"] = pd.DataFrame(rows).set_index("strategy")
    rows = []
    for entry in tank_entries(quick):
        scenario = tank_scenario(entry.output_scale if entry.output_scale != 1.0 else None)
        row, traj, _ = _evaluate(entry, tank.pump(), scenario, 1.0, repeats,
                                 ("step peak (t < 300 s)", lambda y, t: float(np.max(y[t < 300]))))
        rows.append(row)
        runs["tank"][entry.strategy] = (traj, entry.output_scale)
    tables["tank"] = pd.DataFrame(rows).set_index("strategy")

    c, t = tables["chain"], tables["tank"]
    ours: dict[str, float | str] = {}
    yes = {True: "yes", False: "no"}
    ours["Predictive control: worst violation of the limits by u_cmd (chain)"] = float(
        c.loc["predictive control", "worst violation by u_cmd"])
    ours["Predictive control: worst violation of the limits by u_cmd (tank)"] = float(
        t.loc["predictive control", "worst violation by u_cmd"])
    ours["Rescaling at the (2.153) level: worst violation by u_cmd (chain)"] = float(
        c.loc["rescaling, level of (2.153)", "worst violation by u_cmd"])
    ours["AWBT output exceeds the limits (not activated until a limit is hit)"] = yes[bool(
        c.loc["AWBT (observer, M = B)", "worst violation by u_cmd"] > 0
        and t.loc["AWBT (PID with Ms)", "worst violation by u_cmd"] > 0)]
    ours["Gain scheduling output exceeds the limits (scheduler acts on saturation)"] = yes[bool(
        c.loc["gain scheduling", "worst violation by u_cmd"] > 0
        and t.loc["gain scheduling", "worst violation by u_cmd"] > 0)]
    ours["Chain x1(0) = 10: uncompensated saturated loop converges"] = yes[bool(
        c.loc["no compensation (saturated -L x)", "converges"])]
    ours["Chain x1(0) = 10: AWBT loop converges"] = yes[bool(
        c.loc["AWBT (observer, M = B)", "converges"])]
    ours["Chain x1(0) = 10: gain scheduling, rescaling and MPC converge"] = yes[bool(
        c.loc[["gain scheduling", "rescaling, adaptive level", "rescaling, level of (2.153)",
               "predictive control"], "converges"].all())]
    ours["Tank: every strategy converges"] = yes[bool(t["converges"].all())]
    ours["Tank: AWBT (Ms) index below no AWBT"] = yes[bool(
        t.loc["AWBT (PID with Ms)", "index (2.190) vs own unconstrained twin"]
        < t.loc["PID, no AWBT", "index (2.190) vs own unconstrained twin"])]

    common = ["worst violation by u_cmd", "index (2.190) vs own unconstrained twin",
              "settling time 2 % (s)", "converges"]
    tail = ["computation per step (us)", "design parameters", "sample time (s)"]
    result = StudyResult.from_reference(
        "strategy_comparison", ours,
        tables=[Table("Table 2.5 (generated), benchmark 1: fourth-order chain, "
                      "x(0) = (10, 1, 0, 0)",
                      c[[*common, "undershoot", *tail]].round(4)),
                Table("Table 2.5 (generated), benchmark 2: double tank, step + impulse",
                      t[[*common, "step peak (t < 300 s)", *tail]].round(4)),
                Table("Design parameters beyond the plant model",
                      pd.concat([c[["parameter list"]], t[["parameter list"]]],
                                keys=["chain", "tank"]))],
        figures=_figures(runs),
        notes=["Computation per step is a Python-level replay of output + update; it is "
               "reported, not checked (it mostly measures interpreter overhead; the QP of the "
               "predictive controller is the only per-step optimization)."],
    )
    result.data["tables"] = tables
    return result
