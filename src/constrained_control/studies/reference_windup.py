"""Reference windup: open-loop, time-based vs closed-loop trajectory execution (thesis Ch. 3).

Section 3.3 argues that the traditional scheme (Fig 3.3), whose execution module "at some
predefined rate picks the next reference in the trajectory table", cannot see the controller's
saturation: "the trajectory executor continues to supply new references ahead of the robot's
actual position which could keep the actuator in saturation and cause the tracking error to
grow" -- windup in the reference. The remedy is a feedback from the controller to the execution
(the path velocity controller of Fig 3.2, the scheme of Fig 3.4), or a path-based trajectory
that follows the robot's progress (Tarn et al.), which lets the robot wait for an obstacle
"without having to catch up with a reference far ahead of it".

This study drives the kinematic unicycle (exact sampled model (4.2), ``T = 0.04 s``,
``b = 0.54 m``) with wheel velocities limited to ``|v_r|, |v_l| <= 0.25 m/s`` (the
reconstruction of DETAILS 5.4) along a path of four straights with three 90 degree corners,
with the execution modes of :mod:`~constrained_control.trajectory.execution`:

* ``time``: the time-based table (Fig 3.3), the actuator clips the wheels;
* ``time + scaling``: the same table, the command scaled into the polytope (4.45) -- the
  robot keeps its direction but the reference still runs away;
* ``path velocity``: the path velocity controller (Fig 3.2) with the saturation ratio and the
  lead over the robot's projection fed back: the second-order law of Dahl and Nielsen (the
  path acceleration within the plan's, 0.3 m/s^2); ``path velocity, first order`` is the
  former first-order law (the path speed cut to the saturation ratio in one sample), shown
  beside it in scenario A;
* ``path based``: the reference at the robot's projection (Tarn et al.).

Two scenarios: (A) *saturation*: the plan asks 0.3 m/s on the straights, more than the wheels
can give (the planned motion is not "sufficiently nice"); (B) *obstacle*: a plan inside the
limits (0.2 m/s), and an obstacle on the first straight for 6 s.

Chapter 3 has no numeric tables. The checks are the chapter's claims as verdicts, plus two
analytic numbers (the lead grows at the planned speed minus the wheel limit; the closed-loop
path speed settles at the wheel limit) and this library's own measurements as informational
regression values with tolerances.

Examples
--------
>>> from constrained_control.studies.reference_windup import run_mode, saturation_plan
>>> run = run_mode(saturation_plan(), "path_velocity", duration=5.0)
>>> sorted(run)[:3]
['completion', 'deviation', 'errors']
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.core.actuator import Actuator
from constrained_control.robot.velocity import wheel_velocity_polytope
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies.base import StudyResult, Table
from constrained_control.trajectory.execution import Obstacle, TrajectoryExecutor
from constrained_control.trajectory.generation import Plan, TaskCriteria, TrajectoryGenerator
from constrained_control.trajectory.metrics import (
    completion_time,
    path_deviation,
    tracking_errors,
)
from constrained_control.trajectory.tracking import wheel_unicycle_plant

SAMPLE_TIME = 0.04
WHEEL_BASE = 0.54
WHEEL_LIMIT = 0.25
LIMITS = wheel_velocity_polytope(WHEEL_BASE, -WHEEL_LIMIT, WHEEL_LIMIT)
WAYPOINTS = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.5), (0.5, 1.5), (0.5, 3.5))
MAXIMUM_LEAD = 0.1
TARGET_TOLERANCE = 0.05
OBSTACLE = Obstacle([1.2, 0.0], 0.1, appears=2.0, clears=10.0)
RUNS = {"time": ("time", False, "second_order"), "time + scaling": ("time", True, "second_order"),
        "path velocity": ("path_velocity", True, "second_order"),
        "path based": ("path_based", True, "second_order"),
        "path velocity, first order": ("path_velocity", True, "first_order")}
"""Execution modes of scenario A: ``name -> (execution, scaling, path_speed_law)``."""


def saturation_plan() -> Plan:
    """Scenario A: 0.3 m/s on the straights, 0.1 m/s at the corners, 0.3 m/s^2."""
    return TrajectoryGenerator(TaskCriteria(0.3, 0.1, 0.3), LIMITS).plan(WAYPOINTS)


def obstacle_plan() -> Plan:
    """Scenario B: 0.2 m/s on the straights (inside the limits), 0.1 m/s at the corners."""
    return TrajectoryGenerator(TaskCriteria(0.2, 0.1, 0.3), LIMITS).plan(WAYPOINTS)


def run_mode(plan: Plan, execution: str, scaling: bool = True, duration: float = 60.0,
             obstacles: tuple[Obstacle, ...] = (),
             path_speed_law: str = "second_order") -> dict[str, Any]:
    """Simulate one execution mode and measure it.

    Returns
    -------
    dict
        ``trajectory`` (the simulator's), ``errors`` (tracking error per sample [m]),
        ``lead`` (reference minus the robot's projection [m]), ``deviation`` (largest
        distance to the path [m]), ``completion`` (first time within 5 cm of the target [s]).
    """
    executor = TrajectoryExecutor(plan, execution, scaling=scaling, maximum_lead=MAXIMUM_LEAD,
                                  obstacles=obstacles, sample_time=SAMPLE_TIME,
                                  handover_distance=TARGET_TOLERANCE,
                                  path_speed_law=path_speed_law)
    scenario = Scenario(duration, reference=0.0, initial_state=[0.0, 0.0, 0.0])
    traj = simulate(wheel_unicycle_plant(SAMPLE_TIME, WHEEL_BASE), executor,
                    Actuator(-WHEEL_LIMIT, WHEEL_LIMIT, size=2), scenario)
    reference = np.column_stack([traj.info["reference_x"], traj.info["reference_y"]])
    return {
        "trajectory": traj,
        "errors": tracking_errors(traj.x, reference),
        "lead": np.asarray(traj.info["lead"], dtype=float),
        "deviation": path_deviation(plan.path, traj.x),
        "completion": completion_time(traj.t, traj.x, plan.target, TARGET_TOLERANCE),
        "final distance": float(np.hypot(*(traj.x[-1, :2] - plan.target[:2]))),
    }


def _growth_rate(run: dict[str, Any], start: float, stop: float) -> float:
    """Least-squares slope of the lead over ``[start, stop]`` [m/s]."""
    t = run["trajectory"].t
    window = (t >= start) & (t <= stop)
    return float(np.polyfit(t[window], run["lead"][window], 1)[0])


def _first_straight_speed(run: dict[str, Any], start: float, stop: float) -> float:
    """Mean path speed of the reference over ``[start, stop]`` [m/s]."""
    traj = run["trajectory"]
    window = (traj.t >= start) & (traj.t <= stop)
    return float(np.mean(np.asarray(traj.info["speed"])[window]))


def _largest_speed_step(run: dict[str, Any]) -> float:
    """Largest change of the path speed ``sdot`` between samples while following [m/s]."""
    traj = run["trajectory"]
    mode = np.array([str(m) for m in traj.info["mode"]])
    speed = np.asarray(traj.info["speed"], dtype=float)
    following = (mode[1:] == "follow") & (mode[:-1] == "follow")
    return float(np.abs(np.diff(speed))[following].max())


def _verdict(condition: bool) -> str:
    return "yes" if condition else "no"


def measure(quick: bool = False) -> tuple[dict[str, float | str], dict[str, Any]]:
    """The study's numbers (``quantity -> value``) and its runs (plans and measured runs)."""
    duration = 60.0  # the runs are cheap (about 2 s for all): quick mode is the full study
    plan_a, plan_b = saturation_plan(), obstacle_plan()
    runs_a = {name: run_mode(plan_a, e, s, duration, path_speed_law=law)
              for name, (e, s, law) in RUNS.items()}
    runs_b = {name: run_mode(plan_b, RUNS[name][0], RUNS[name][1], duration, (OBSTACLE,))
              for name in ("time", "path velocity")}

    ours: dict[str, float | str] = {}
    open_a, pvc_a, tarn_a = runs_a["time"], runs_a["path velocity"], runs_a["path based"]
    # the first straight: 2 m; at the wheel limit the robot is at cruise between ~1.5 s and ~6 s
    growth = _growth_rate(open_a, 2.0, 6.0)
    ours["time-based execution: the reference winds up ahead of the robot (lead > 0.5 m)"] = (
        _verdict(open_a["lead"].max() > 0.5))
    ours["time-based execution: the tracking error grows while the wheels saturate"] = (
        _verdict(growth > 0.0 and open_a["errors"][:int(8.0 / SAMPLE_TIME)].argmax() > 0))
    ours["closed-loop execution has a smaller max tracking error"] = _verdict(
        max(pvc_a["errors"].max(), tarn_a["errors"].max()) < open_a["errors"].max())
    ours["closed-loop execution has a smaller path deviation"] = _verdict(
        max(pvc_a["deviation"], tarn_a["deviation"]) < open_a["deviation"])
    ours["closed-loop execution: the reference waits for the robot (lead <= maximum lead)"] = (
        _verdict(max(pvc_a["lead"].max(), tarn_a["lead"].max())
                 <= MAXIMUM_LEAD + 0.3 * SAMPLE_TIME))
    ours["closed-loop execution reaches the target, time-based execution does not"] = _verdict(
        math.isfinite(pvc_a["completion"]) and math.isfinite(tarn_a["completion"])
        and not math.isfinite(open_a["completion"]))
    pvc_b, open_b = runs_b["path velocity"], runs_b["time"]
    traj_b = pvc_b["trajectory"]
    events_b = [str(e) for e in traj_b.info["event"]]
    resume = events_b.index("resume") if "resume" in events_b else len(events_b) - 1
    pause = events_b.index("obstacle") if "obstacle" in events_b else 0
    s_b = np.asarray(traj_b.info["position"])
    same_plan = set(np.asarray(traj_b.info["revision"]).tolist()) == {0}
    ours["obstacle: the closed-loop executor resumes the same plan at the same path parameter"] = (
        _verdict(same_plan and s_b[resume - 1] == s_b[pause]))
    after_open = open_b["errors"][resume:].max()
    after_pvc = pvc_b["errors"][resume:].max()
    ours["obstacle: no catching up with a reference far ahead after the resume"] = _verdict(
        after_pvc < 0.05 < after_open)

    ours["B: time-based execution arrives sooner but leaves the path further (speed vs path)"] = (
        _verdict(open_b["completion"] < pvc_b["completion"]
                 and open_b["deviation"] > pvc_b["deviation"]))

    # analytic numbers and informational measurements
    ours["time-based lead growth rate on the first straight [m/s]"] = growth
    ours["path velocity controller: path speed on the first straight [m/s]"] = (
        _first_straight_speed(pvc_a, 3.0, 6.0))
    # the second-order law (Dahl and Nielsen): the path acceleration stays within the plan's
    steps = {name: _largest_speed_step(runs_a[name])
             for name in ("path velocity", "path based", "path velocity, first order")}
    acceleration_step = plan_a.profile.criteria.acceleration * SAMPLE_TIME
    ours["second-order path velocity controller: the path speed changes by at most a T per "
         "sample"] = _verdict(max(steps["path velocity"], steps["path based"])
                              <= acceleration_step + 1e-12)
    for name, step in steps.items():
        ours[f"A {name}: largest path-speed change per sample [m/s]"] = step
    for name, r in runs_a.items():
        ours[f"A {name}: max tracking error [m]"] = float(r["errors"].max())
        ours[f"A {name}: path deviation [m]"] = float(r["deviation"])
        if math.isfinite(r["completion"]):
            ours[f"A {name}: completion time [s]"] = float(r["completion"])
        ours[f"A {name}: final distance to the target [m]"] = r["final distance"]
    for name, r in runs_b.items():
        ours[f"B {name}: max tracking error after the resume [m]"] = float(
            r["errors"][resume:].max())
        ours[f"B {name}: completion time [s]"] = float(r["completion"])
        ours[f"B {name}: path deviation [m]"] = float(r["deviation"])
    ours["A nominal duration of the plan [s]"] = plan_a.nominal_duration
    return ours, {"plan_a": plan_a, "plan_b": plan_b, "runs_a": runs_a, "runs_b": runs_b}


def run(quick: bool = False) -> StudyResult:
    """Run both scenarios with every execution mode (``quick`` changes nothing: the whole
    study takes about 2 s)."""
    ours, pieces = measure(quick)
    plan_a, plan_b = pieces["plan_a"], pieces["plan_b"]
    runs_a, runs_b = pieces["runs_a"], pieces["runs_b"]
    rows = []
    for scenario, runs in (("A saturation", runs_a), ("B obstacle", runs_b)):
        for name, r in runs.items():
            rows.append({"scenario": scenario, "execution": name,
                         "max tracking error [m]": r["errors"].max(),
                         "max lead [m]": r["lead"].max(), "path deviation [m]": r["deviation"],
                         "completion time [s]": r["completion"],
                         "final distance [m]": r["final distance"]})
    table = pd.DataFrame(rows).set_index(["scenario", "execution"])
    result = StudyResult.from_reference(
        "reference_windup", ours,
        tables=[Table("Open-loop (time-based) vs closed-loop execution", table.round(3))],
        figures=_figures(plan_a, runs_a, plan_b, runs_b),
        notes=[f"Scenario A nominal duration {plan_a.nominal_duration:.2f} s; scenario B "
               f"{plan_b.nominal_duration:.2f} s plus the obstacle."],
        data={"table": table, "runs_a": runs_a},
    )
    return result


def _figures(plan_a: Plan, runs_a: dict[str, Any], plan_b: Plan,
             runs_b: dict[str, Any]) -> dict[str, Any]:
    from matplotlib.figure import Figure

    figures: dict[str, Any] = {}
    fig = Figure(figsize=(10, 5))
    axes = fig.subplots(1, 2)
    for ax, plan, runs, title in ((axes[0], plan_a, runs_a, "A: plan faster than the wheels"),
                                  (axes[1], plan_b, runs_b, "B: obstacle on the first straight")):
        ax.plot(*plan.path.waypoints.T, "k:", lw=1, label="path")
        for name, r in runs.items():
            ax.plot(r["trajectory"].x[:, 0], r["trajectory"].x[:, 1], label=name)
        ax.set(xlabel="x [m]", ylabel="y [m]", title=title)
        ax.set_aspect("equal", adjustable="datalim")
    circle = OBSTACLE.position
    axes[1].add_patch(_circle(circle, OBSTACLE.radius))
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    figures["paths"] = fig

    fig = Figure(figsize=(9, 6))
    axes = fig.subplots(2, 1, sharex=True)
    for name, r in runs_a.items():
        axes[0].plot(r["trajectory"].t, r["errors"], label=name)
        axes[1].plot(r["trajectory"].t, r["lead"], label=name)
    axes[0].set(ylabel="tracking error [m]", title="A: reference windup and its removal")
    axes[1].axhline(MAXIMUM_LEAD, color="gray", ls=":", lw=0.8)
    axes[1].set(xlabel="Time [s]", ylabel="reference lead over the robot [m]")
    axes[0].legend(fontsize=7)
    figures["tracking_error"] = fig

    fig = Figure(figsize=(9, 6))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, name in zip(axes, ("time", "path velocity"), strict=True):
        traj: Trajectory = runs_a[name]["trajectory"]
        ax.plot(traj.t, traj.u_applied[:, 0], label="v_r applied")
        ax.plot(traj.t, traj.u_applied[:, 1], label="v_l applied")
        ax.plot(traj.t, traj.u_cmd[:, 0], ":", lw=0.8, label="v_r commanded")
        for level in (-WHEEL_LIMIT, WHEEL_LIMIT):
            ax.axhline(level, color="gray", ls="--", lw=0.8)
        ax.set(ylabel="wheel velocity [m/s]", title=f"A: {name}")
        ax.legend(fontsize=7, loc="lower right")
    axes[1].set(xlabel="Time [s]")
    figures["wheel_velocities"] = fig

    fig = Figure(figsize=(9, 4))
    ax = fig.subplots()
    t = runs_a["time"]["trajectory"].t
    ax.plot(t, [plan_a.nominal_position(x) for x in t], "k:", label="s_n(t), the table")
    for name, r in runs_a.items():
        traj = r["trajectory"]
        ax.plot(traj.t, traj.info["projection"], label=f"robot's progress, {name}")
    ax.plot(t, runs_a["path velocity"]["trajectory"].info["position"], "--",
            label="s, path velocity controller")
    ax.set(xlabel="Time [s]", ylabel="path parameter [m]", title="A: path parameter")
    ax.legend(fontsize=7)
    figures["path_parameter"] = fig

    fig = Figure(figsize=(10, 4))
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    for ax, window in ((axes[0], (0.0, 60.0)), (axes[1], (2.0, 8.0))):
        for name, style in (("path velocity", "-"), ("path velocity, first order", ":")):
            traj = runs_a[name]["trajectory"]
            ax.plot(traj.t, traj.info["speed"], style, label=f"sdot, {name}")
        traj = runs_a["path velocity"]["trajectory"]
        ax.plot(traj.t, plan_a.profile.speeds(traj.info["position"]), "k--", lw=0.8,
                label="v_n(s), the plan's profile at s")
        ax.axhline(WHEEL_LIMIT, color="gray", ls=":", lw=0.8)
        ax.set(xlabel="Time [s]", xlim=window)
    axes[0].set(ylabel="path speed [m/s]", title="A: path velocity controller, second order "
                "(Dahl and Nielsen) vs first order")
    axes[1].set(ylim=(0.23, 0.27), title="first straight, at the wheel limit")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    figures["path_speed"] = fig

    fig = Figure(figsize=(9, 4))
    ax = fig.subplots()
    for name, r in runs_b.items():
        ax.plot(r["trajectory"].t, r["errors"], label=name)
    ax.axvspan(OBSTACLE.appears, OBSTACLE.clears, color="0.9", label="obstacle present")
    ax.set(xlabel="Time [s]", ylabel="tracking error [m]",
           title="B: pause for an obstacle and resume")
    ax.legend(fontsize=7)
    figures["obstacle"] = fig
    return figures


def _circle(center: Any, radius: float) -> Any:
    from matplotlib.patches import Circle

    return Circle(tuple(center), radius, color="tab:red", alpha=0.5)

