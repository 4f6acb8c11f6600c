"""Receding-horizon path following under wheel-velocity limits (thesis 4.3.6, Figs 4.12-4.17).

The linear receding-horizon follower
(:class:`~constrained_control.robot.path_following.RecedingHorizonPathFollower`) with velocity
scaling drives the kinematic unicycle (exact discretization (4.2)) through the library
simulator. Thesis settings: ``T = 0.04 s``, ``N = 100``, ``v_des = 0.2 m/s`` (the printed weights
``lambda = 0.0001``, ``rho = 0.02`` are replaced by calibrated effective ones, below).

Reconstructions (DETAILS 5.4; the thesis lost them):

* velocity limits ``|v_r|, |v_l| <= 0.25 m/s``, ``0 <= v <= 0.2 m/s``, ``|omega| <= 0.5 rad/s``,
  ``b = 0.54 m`` (the figure axes of Figs 4.13 and 4.15);
* the criterion ``sum (z - r)^T Q (z - r) + lambda sum phi^2`` with effective weights
  ``lambda = 0.003``, ``rho = 0.08`` (the thesis prints 0.0001 and 0.02 for a criterion that is
  lost; the printed values make the robot loop, 9.8 s instead of 7.6 s). They are calibrated to
  the thesis's three statements: 7.6 s and 9.56 s in Fig 4.13 and "hardly any overshooting" in
  Fig 4.16. DETAILS 5.4's ``lambda = 0.0075``, ``rho = 0.02`` gives 7.58 s and 9.21 s but an
  underdamped heading (7.7 cm overshoot at 150 degrees; 10.5 cm with the corner timed by the
  scaled velocities); it is kept in the Fig 4.16 table as the sensitivity to the guess. The
  distance feedback is scheduled by ``sin(theta_e)/theta_e``;
* the corner estimate (4.69) as the first predicted crossing of the interior bisector, with the
  previous sample's plan predicted at ``v_des`` like the gain's predictor (4.54)
  (``corner_timing="arc_length"``); predicting it with the scaled velocities
  (``corner_timing="time"``) turns the reference too late when the robot slows down in the
  turn, which is the other half of the 150 degree overshoot (table); no low-pass filter on
  ``n_hat`` (a table shows a filter with pole 0.8 against none on the Fig 4.15 run);
* "overshoot" of a turn: the largest excursion beyond the outgoing line after the switch.

The nonlinear receding-horizon controller (4.46)-(4.51)
(:class:`~constrained_control.robot.path_following.NonlinearRecedingHorizonPathFollower`,
CasADi/IPOPT, same criterion and weights, warm started, the error switch (4.48) as a parameter
found from the plan) runs on the same turns for comparison; the thesis gives no numbers for
it, only that on-line minimization was too slow for real time.

Examples
--------
>>> from constrained_control.studies.path_following import LIMITS
>>> LIMITS.contains([0.2, 0.0]), LIMITS.contains([0.2, 0.5])
(True, False)
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.core.actuator import Actuator
from constrained_control.report.figures import draw_headings
from constrained_control.robot.path_following import (
    CornerPath,
    NonlinearRecedingHorizonPathFollower,
    RecedingHorizonPathFollower,
)
from constrained_control.robot.unicycle import unicycle_plant, wheels_from_body
from constrained_control.robot.velocity import wheel_velocity_polytope
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies.base import StudyResult, Table

SAMPLE_TIME = 0.04
WHEEL_BASE = 0.54
DESIRED_VELOCITY = 0.2
LIMITS = wheel_velocity_polytope(WHEEL_BASE, -0.25, 0.25, angular_max=0.5, forward_min=0.0,
                                 forward_max=0.2)
STARTS_90 = ((-1.0, 0.0, 0.0), (-1.0, 0.25, 0.0), (-1.0, -0.25, 0.0), (-0.5, 0.5, 0.0),
             (-0.5, -0.5, 0.0), (-1.0, 0.0, math.pi / 4))
TURNS = (30, 60, 90, 120, 150)


def follow(path: CornerPath, start: Any, duration: float, constrained: bool = True,
           nonlinear: bool = False, **settings: Any) -> Trajectory:
    """Simulate a follower on the kinematic unicycle from ``start`` for ``duration`` s.

    ``nonlinear`` selects the CasADi receding-horizon follower instead of the linear one.
    """
    kind = NonlinearRecedingHorizonPathFollower if nonlinear else RecedingHorizonPathFollower
    follower = kind(path, DESIRED_VELOCITY, LIMITS if constrained else None, SAMPLE_TIME,
                    **settings)
    scenario = Scenario(duration, reference=0.0, initial_state=list(start))
    return simulate(unicycle_plant(SAMPLE_TIME), follower, Actuator.unconstrained(2), scenario)


def time_to_reach_x(traj: Trajectory, x: float) -> float:
    """First time (linear interpolation between samples) at which the robot reaches ``x``."""
    xs = traj.x[:, 0]
    if not np.any(xs >= x):
        return math.inf
    i = int(np.argmax(xs >= x))
    return float(traj.t[i - 1] + (x - xs[i - 1]) / (xs[i] - xs[i - 1]) * (traj.t[1] - traj.t[0]))


def path_deviation_by_arc_length(a: Trajectory, b: Trajectory) -> float:
    """Largest distance between two xy paths compared at equal arc length [m]."""
    def arc(traj: Trajectory) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(traj.x[:, :2], axis=0).T))])

    s_a, s_b = arc(a), arc(b)
    s = np.linspace(0.0, min(s_a[-1], s_b[-1]), 500)
    xy_a = np.column_stack([np.interp(s, s_a, a.x[:, i]) for i in (0, 1)])
    xy_b = np.column_stack([np.interp(s, s_b, b.x[:, i]) for i in (0, 1)])
    return float(np.max(np.hypot(*(xy_a - xy_b).T)))


def turn_metrics(path: CornerPath, traj: Trajectory) -> dict[str, float]:
    """Switch time, overshoot beyond the outgoing line and final distance of a corner run."""
    section = np.asarray(traj.info["section"])
    switched = np.any(section == 1)
    k = int(np.argmax(section == 1)) if switched else len(section)
    d_out = np.array([path.frame_errors(x, 1)[1] for x in traj.x])
    side = 1.0 if path.turn > 0 else -1.0  # a left turn approaches from the left of section 2
    overshoot = max(0.0, float(np.max(-side * d_out[k:]))) if switched else math.nan
    return {"switch time [s]": float(traj.t[k]) if switched else math.inf,
            "overshoot [m]": overshoot, "final |d| [m]": float(abs(d_out[-1]))}


def run(quick: bool = False) -> StudyResult:
    """Reproduce Figs 4.12-4.17 (linear receding horizon).

    Parameters
    ----------
    quick : bool
        Fewer starts and turns (Fig 4.14: three starts; Fig 4.16: 30, 90, 150 degrees).
    """
    ours: dict[str, float | str] = {}
    notes: list[str] = []
    straight = CornerPath([0.0, 0.0], 0.0)

    # -- Figs 4.12-4.13: straight path from (0, 1 m, 0) -----------------------------------
    free = follow(straight, (0.0, 1.0, 0.0), 16.0, constrained=False)
    limited = follow(straight, (0.0, 1.0, 0.0), 16.0, constrained=True)
    ours["Fig 4.13 time to x = 1, unconstrained [s]"] = time_to_reach_x(free, 1.0)
    ours["Fig 4.13 time to x = 1, constrained [s]"] = time_to_reach_x(limited, 1.0)
    deviation = path_deviation_by_arc_length(free, limited)
    ours["Fig 4.13 same xy path with and without constraints"] = (
        "yes" if deviation < 5e-3 else "no")
    notes.append(f"Fig 4.13: largest xy deviation at equal arc length {1e3 * deviation:.2f} mm "
                 "(discrete steps of different length; the continuous paths coincide, see "
                 "tests/robot/test_velocity.py).")
    # Fig 4.12: with the printed weights and no scheduling the robot loops back (x < 0)
    printed: dict[str, Any] = {"input_weight": 1e-4, "heading_weight": 0.02}  # as printed
    runs412 = {
        "calibrated (lambda 0.003, rho 0.08), scheduled": free,
        "calibrated, not scheduled": follow(straight, (0.0, 1.0, 0.0), 16.0, constrained=False,
                                            scheduling=False),
        "printed (lambda 1e-4, rho 0.02), not scheduled": follow(
            straight, (0.0, 1.0, 0.0), 16.0, constrained=False, scheduling=False, **printed),
        "printed, scheduled": follow(straight, (0.0, 1.0, 0.0), 16.0, constrained=False,
                                     **printed),
    }
    fig412 = pd.DataFrame([
        {"run": name, "time to x = 1 [s]": time_to_reach_x(t, 1.0), "min x [m]": t.x[:, 0].min(),
         "max |omega| [rad/s]": np.abs(t.u_applied[:, 1]).max()}
        for name, t in runs412.items()]).set_index("run")
    unscheduled = runs412["printed (lambda 1e-4, rho 0.02), not scheduled"]
    notes.append(
        "Fig 4.12: with the printed weights and no scheduling the robot loops back to "
        f"x = {unscheduled.x[:, 0].min():.2f} m (the figure's x axis reaches -1); "
        "with the scheduling it does not.")

    # -- Figs 4.14-4.15: 90 degree turn ---------------------------------------------------
    p90 = CornerPath([0.0, 0.0], 0.0, math.pi / 2)
    starts = STARTS_90[:1] + STARTS_90[3:5] if quick else STARTS_90
    runs90 = {start: follow(p90, start, 15.0) for start in starts}
    rows90 = [{"start": str(start), **turn_metrics(p90, t)} for start, t in runs90.items()]
    table90 = pd.DataFrame(rows90).set_index("start")
    ours["Fig 4.14 early break-off from (-0.5, 0.5, 0): switch within 0.2 s"] = (
        "yes" if table90.loc[str((-0.5, 0.5, 0.0)), "switch time [s]"] <= 0.2 else "no")
    ours["Fig 4.14 every start ends on the outgoing section (|d| < 1 cm)"] = (
        "yes" if float(table90["final |d| [m]"].max()) < 0.01 else "no")
    fig415 = runs90[(-1.0, 0.0, 0.0)]
    inside = all(LIMITS.contains(u, tol=1e-9) for t in runs90.values() for u in t.u_applied)
    # the thesis: the on-line estimate of n_hat induces a small fluctuation, which "could be
    # reduced by low-pass filtering the estimate"
    rows415 = []
    for pole in (0.0, 0.8):
        traj = fig415 if pole == 0.0 else follow(p90, (-1.0, 0.0, 0.0), 15.0, corner_filter=pole)
        estimate = np.asarray(traj.info["corner_estimate"], dtype=float)
        in_view = estimate < 100
        rows415.append({
            "corner filter pole": pole,
            "jumps of n_hat by more than 1 sample": int(
                (np.abs(np.diff(estimate[in_view])) > 1.5).sum()),
            "total variation of omega [rad/s]": float(np.abs(np.diff(traj.u_applied[:, 1])).sum()),
            "overshoot [m]": turn_metrics(p90, traj)["overshoot [m]"]})
    table415 = pd.DataFrame(rows415).set_index("corner filter pole")
    ours["Fig 4.15 scaled velocities inside the constraints"] = "yes" if inside else "no"

    # -- Fig 4.16: turns of 30 to 150 degrees ---------------------------------------------
    turns = (30, 90, 150) if quick else TURNS  # the nonlinear comparison needs 90
    runs_turn = {}
    rows_turn = []
    for degrees in turns:
        path = CornerPath([0.0, 0.0], 0.0, math.radians(degrees))
        runs_turn[degrees] = (path, follow(path, (-1.0, 0.0, 0.0), 18.0))
        rows_turn.append({"turn [deg]": degrees, **turn_metrics(path, runs_turn[degrees][1])})
    table_turn = pd.DataFrame(rows_turn).set_index("turn [deg]")
    # sensitivity: DETAILS 5.4's weights, and the corner timed with the scaled velocities
    for label, settings in (("overshoot, DETAILS weights [m]",
                             {"input_weight": 0.0075, "heading_weight": 0.02}),
                            ("overshoot, DETAILS weights, time-indexed corner [m]",
                             {"input_weight": 0.0075, "heading_weight": 0.02,
                              "corner_timing": "time"}),
                            ("overshoot, time-indexed corner [m]", {"corner_timing": "time"})):
        table_turn[label] = [
            turn_metrics(runs_turn[deg][0],
                         follow(runs_turn[deg][0], (-1.0, 0.0, 0.0), 18.0, **settings))[
                "overshoot [m]"]
            for deg in turns]
    ours["Fig 4.16 largest overshoot over the turns [m]"] = float(table_turn["overshoot [m]"].max())

    # -- Fig 4.17: parameter variation ----------------------------------------------------
    rows17 = []
    runs17 = {}
    # small, medium (the calibrated value) and large values of each weight, a decade apart
    variations: dict[str, dict[str, Any]] = {"lambda 0.0003": {"input_weight": 0.0003},
                                             "lambda 0.003": {"input_weight": 0.003},
                                             "lambda 0.03": {"input_weight": 0.03},
                                             "rho 0.008": {"heading_weight": 0.008},
                                             "rho 0.8": {"heading_weight": 0.8}}
    for name, settings in variations.items():
        if quick and name in ("lambda 0.0003", "rho 0.008"):
            continue
        traj = follow(p90, (-1.0, 0.0, 0.0), 15.0, **settings)
        runs17[name] = traj
        rows17.append({"setting": name, **turn_metrics(p90, traj),
                       "min v [m/s]": float(traj.u_applied[40:, 0].min())})
    table17 = pd.DataFrame(rows17).set_index("setting")

    # -- the nonlinear receding-horizon controller on the same turns ------------------------
    rows_nl = []
    runs_nl = {}
    for degrees in ((90, 150) if quick else TURNS):
        path = CornerPath([0.0, 0.0], 0.0, math.radians(degrees))
        started = time.perf_counter()
        traj = follow(path, (-1.0, 0.0, 0.0), 15.0, nonlinear=True)
        per_step = (time.perf_counter() - started) / len(traj.t)
        runs_nl[degrees] = (path, traj)
        linear = turn_metrics(path, runs_turn[degrees][1])
        statuses = pd.Series(traj.info["status"])
        rows_nl.append({"turn [deg]": degrees, **turn_metrics(path, traj),
                        "linear RH overshoot [m]": linear["overshoot [m]"],
                        "mean time per sample [ms]": 1e3 * per_step,
                        "solves not converged": int((statuses != "Solve_Succeeded").sum()),
                        "inside the constraints": all(LIMITS.contains(u, tol=1e-9)
                                                      for u in traj.u_applied)})
    table_nl = pd.DataFrame(rows_nl).set_index("turn [deg]")
    notes.append(
        "Nonlinear RH (CasADi/IPOPT, N = 100, warm start, built once): mean time per sample, "
        f"simulation included, {table_nl['mean time per sample [ms]'].mean():.1f} ms on this "
        "machine against the 40 ms sample time; per-solve times against peers are in "
        "benchmarks/README.md.")

    result = StudyResult.from_reference(
        "path_following", ours,
        tables=[Table("Figs 4.12-4.13: straight path from (0, 1 m, 0)", fig412.round(3)),
                Table("Fig 4.14: 90 degree turn from several starts", table90.round(4)),
                Table("Fig 4.15: the corner estimate with and without a low-pass filter",
                      table415.round(4)),
                Table("Fig 4.16: turns from (-1, 0, 0), one parameter set", table_turn.round(4)),
                Table("Fig 4.17: parameter variation on the 90 degree turn", table17.round(4)),
                Table("Nonlinear receding horizon (4.46)-(4.51) on the turns from (-1, 0, 0)",
                      table_nl.round(4))],
        figures=_figures(free, limited, unscheduled, runs90, fig415, runs_turn, runs17,
                         runs_nl),
        notes=notes,
    )
    return result


def _figures(free: Trajectory, limited: Trajectory, unscheduled: Trajectory,
             runs90: dict[Any, Trajectory], fig415: Trajectory,
             runs_turn: dict[int, tuple[CornerPath, Trajectory]],
             runs17: dict[str, Trajectory],
             runs_nl: dict[int, tuple[CornerPath, Trajectory]]) -> dict[str, Any]:
    from matplotlib.figure import Figure

    figures: dict[str, Any] = {}
    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 2)
    axes[0].plot(free.x[:, 0], free.x[:, 1], label="scheduled")
    axes[0].plot(unscheduled.x[:, 0], unscheduled.x[:, 1], "--",
                 label="not scheduled (printed weights)")
    axes[0].set(xlabel="x [m]", ylabel="y [m]", title="Fig 4.12")
    axes[0].legend()
    axes[1].plot(free.t, free.x[:, 0], label="unconstrained")
    axes[1].plot(limited.t, limited.x[:, 0], "--", label="constrained")
    axes[1].axhline(1.0, color="gray", lw=0.5)
    axes[1].set(xlabel="Time [s]", ylabel="x [m]", title="Fig 4.13: same path, slower")
    axes[1].legend()
    fig.tight_layout()
    figures["fig_4_12_13"] = fig

    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for start, traj in runs90.items():
        ax.plot(traj.x[:, 0], traj.x[:, 1], label=str(start))
        draw_headings(ax, traj.x[:, 0], traj.x[:, 1], traj.x[:, 2], count=8)
    ax.plot([-1.2, 0, 0], [0, 0, 1.5], "k:", lw=0.8)
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Fig 4.14: 90 degree turn")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    figures["fig_4_14"] = fig

    fig = Figure(figsize=(7, 5))
    axes = fig.subplots(2, 1, sharex=True)
    axes[0].plot(fig415.t, fig415.u_applied[:, 0], label="v")
    axes[0].plot(fig415.t, fig415.u_applied[:, 1], "--", label="omega")
    axes[0].legend()
    wheels = wheels_from_body(fig415.u_applied, WHEEL_BASE)
    axes[1].plot(fig415.t, wheels[:, 1], label="v_l")
    axes[1].plot(fig415.t, wheels[:, 0], "--", label="v_r")
    for level in (-0.25, 0.25):
        axes[1].axhline(level, color="gray", ls=":")
    axes[1].set(xlabel="Time [s]", ylabel="wheel velocities [m/s]")
    axes[0].set(title="Fig 4.15: scaled velocities from (-1, 0, 0)")
    axes[1].legend()
    figures["fig_4_15"] = fig

    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for degrees, (path, traj) in runs_turn.items():
        ax.plot(traj.x[:, 0], traj.x[:, 1], label=f"{degrees} deg")
        direction = path.heading(1)
        ax.plot([0, 1.5 * math.cos(direction)], [0, 1.5 * math.sin(direction)], "k:", lw=0.6)
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Fig 4.16: turns, one parameter set")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    figures["fig_4_16"] = fig

    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for name, traj in runs17.items():
        ax.plot(traj.x[:, 0], traj.x[:, 1], label=name)
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Fig 4.17: parameter variation")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    figures["fig_4_17"] = fig

    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    for degrees, (_path, traj) in runs_nl.items():
        ax.plot(traj.x[:, 0], traj.x[:, 1], label=f"nonlinear RH, {degrees} deg")
        if degrees in runs_turn:
            linear = runs_turn[degrees][1]
            ax.plot(linear.x[:, 0], linear.x[:, 1], "--", label=f"linear RH, {degrees} deg")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Nonlinear vs linear receding horizon")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    figures["nonlinear_rh"] = fig
    return figures
