"""Receding-horizon following along a polyline: corner hand-overs and the executor with it."""

import math

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.robot.velocity import wheel_velocity_polytope
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate
from constrained_control.trajectory.execution import Obstacle, TrajectoryExecutor
from constrained_control.trajectory.following import PolylineFollower
from constrained_control.trajectory.generation import Polyline, TaskCriteria, TrajectoryGenerator
from constrained_control.trajectory.tracking import wheel_unicycle_plant

T, B = 0.04, 0.54
LIMITS = wheel_velocity_polytope(B, -0.25, 0.25, angular_max=0.5)
WAYPOINTS = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.5], [0.5, 1.5], [0.5, 3.5]]


def test_one_follower_per_corner_plus_the_last_straight():
    path = Polyline(WAYPOINTS)
    follower = PolylineFollower(path, 0.2, LIMITS, T, horizon=50)
    assert len(follower.followers) == 4
    turns = [f.path.turn for f in follower.followers]
    np.testing.assert_allclose(turns, [math.pi / 2, math.pi / 2, -math.pi / 2, 0.0])
    np.testing.assert_allclose(follower.followers[1].path.corner, [2.0, 1.5])


def run_rh(execution, obstacles=()):
    plan = TrajectoryGenerator(TaskCriteria(0.2, 0.1, 0.3), LIMITS).plan(WAYPOINTS)
    ex = TrajectoryExecutor(plan, execution, motion="receding_horizon", obstacles=obstacles,
                            sample_time=T)
    scenario = Scenario(60.0, reference=0.0, initial_state=[0.0, 0.0, 0.0])
    return plan, ex, simulate(wheel_unicycle_plant(T, B), ex, Actuator(-0.25, 0.25, size=2),
                              scenario, record_info=True)


def test_receding_horizon_execution_with_an_obstacle():
    obstacle = Obstacle([2.0, 0.8], 0.1, appears=8.0, clears=16.0)
    plan, _, traj = run_rh("path_based", (obstacle,))
    e = [str(x) for x in traj.info["event"]]
    assert "obstacle" in e and "resume" in e and e[-1] == "" and "accomplished" in e
    # commands inside the polytope at every sample (velocity scaling (4.45))
    body = np.column_stack([traj.u_cmd.mean(axis=1), (traj.u_cmd[:, 0] - traj.u_cmd[:, 1]) / B])
    assert all(LIMITS.contains(u, tol=1e-9) for u in body)
    # the RH follower turns before the corner: it cuts it by less than 15 cm (Fig 4.14-like)
    assert max(plan.path.distance(p) for p in traj.x) < 0.15
    assert np.hypot(*(traj.x[-1, :2] - plan.target[:2])) < 0.02
    # the reference stays at the robot's progress (Tarn et al.)
    assert np.max(traj.info["lead"]) <= 0.2 * T + 1e-9


def test_corner_hand_over_is_bumpless():
    """At each hand-over from one corner follower to the next the commanded (v, omega) changes
    by less than 5 mm/s and 0.01 rad/s (the errors seen by both followers are the same)."""
    plan, ex, traj = run_rh("path_based")
    v = traj.u_cmd.mean(axis=1)
    omega = (traj.u_cmd[:, 0] - traj.u_cmd[:, 1]) / B
    # replay the follower chain to find the hand-over samples
    follower = ex.follower(plan)
    state = follower.initial_state(traj.x[0])
    switches = []
    for k in range(len(traj.t) - 1):
        new = follower.advance(state, traj.x[k], [v[k], omega[k]])
        if new.corner != state.corner:
            switches.append(k + 1)
        state = new
    assert len(switches) == 3
    for k in switches:  # measured: at most 1.0 mm/s and 3.5 mrad/s
        assert abs(v[k] - v[k - 1]) < 0.005 and abs(omega[k] - omega[k - 1]) < 0.01
