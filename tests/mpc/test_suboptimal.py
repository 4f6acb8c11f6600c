"""Interpolation MPC (2.3.6): always feasible, never cheaper than the optimum, gap reported."""

from __future__ import annotations

import numpy as np

from constrained_control.core.actuator import Actuator
from constrained_control.core.plant import LinearPlant
from constrained_control.lti.statespace import StateSpace, discretize
from constrained_control.mpc.constraints import OutputLimits
from constrained_control.mpc.controller import PredictiveController
from constrained_control.mpc.problem import MPCProblem
from constrained_control.mpc.solvers import DaqpSolver, WarmStart
from constrained_control.mpc.suboptimal import InterpolationSolver, largest_step
from constrained_control.sim.scenario import Scenario, steps
from constrained_control.sim.simulator import simulate

TANK = StateSpace([[-0.015, 0.0], [0.015, -0.015]], [[0.05], [0.0]], [[0.0, 1.0]])
VALVE = Actuator(0.0, 1.0, rate_lower=-1 / 3, rate_upper=1 / 3)


def _problem(**kwargs) -> MPCProblem:
    return MPCProblem(discretize(TANK, 1.0), 30, 29, move_weight=2.25, integral=True,
                      integral_weight=1e-3, actuator=VALVE, **kwargs)


def test_largest_step_is_the_boundary():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 3))
    lower, upper = -np.ones(6), np.ones(6)
    direction = rng.normal(size=3) * 5
    alpha = largest_step(A, lower, upper, np.zeros(3), direction)
    assert 0 < alpha < 1
    point = A @ (alpha * direction)
    assert np.isclose(np.max(np.abs(point)), 1.0)  # one row is exactly on its bound


def test_interpolation_is_feasible_and_never_beats_the_optimum_on_random_states():
    rng = np.random.default_rng(1)
    problem = _problem(constraints=[OutputLimits(upper=1.2)])
    qp = problem.qp
    sub = InterpolationSolver(qp, report_gap=True)
    optimal = DaqpSolver(qp)
    gaps, alphas = [], []
    for _ in range(40):
        x = rng.uniform(0.0, 1.0, size=2)
        u_prev = rng.uniform(0.0, 1.0, size=1)
        p = problem.parameters(x, rng.normal(size=1), u_prev, [rng.uniform(0.2, 1.0)])
        f, lower, upper = qp.vectors(p)
        best = optimal.solve(f, lower, upper)
        if not best.success:
            continue
        # a feasible start: the optimal plan of a nearby state would do; use zero moves here
        solution = sub.solve(f, lower, upper, WarmStart(x=np.zeros(qp.n_variables)))
        if solution.status == "infeasible":  # zero moves not feasible for this state
            continue
        assert qp.violation(solution.x, p) <= 1e-9
        j_sub, j_opt = qp.objective(solution.x, p), qp.objective(best.x, p)
        assert j_sub >= j_opt - 1e-9
        np.testing.assert_allclose(solution.extra["cost_gap"], j_sub - j_opt, atol=1e-7)
        gaps.append(j_sub - j_opt)
        alphas.append(solution.extra["alpha"])
    assert len(gaps) >= 10
    assert max(gaps) > 0  # some states really are suboptimal
    assert all(0.0 <= a <= 1.0 for a in alphas)


def test_alpha_one_when_the_unconstrained_optimum_is_feasible():
    problem = MPCProblem(discretize(TANK, 1.0), 20, 19, move_weight=2.25,
                         actuator=Actuator(-10.0, 10.0))
    qp = problem.qp
    p = problem.parameters([0.1, 0.1], None, [0.0], [0.12])
    solution = InterpolationSolver(qp, report_gap=True).solve(*qp.vectors(p))
    assert solution.status == "optimal" and solution.extra["alpha"] == 1.0
    np.testing.assert_allclose(solution.x, problem.unconstrained_moves(p), atol=1e-10)
    assert solution.extra["cost_gap"] < 1e-9


def test_interpolation_controller_in_closed_loop_is_feasible_and_reports_the_gap():
    plant = LinearPlant.from_system(TANK)
    ctrl = PredictiveController(_problem(), solver=InterpolationSolver.factory(report_gap=True))
    scenario = Scenario(200.0, reference=steps([(0.0, 1.0), (120.0, 0.5)]),
                        loads=[(80.0, [-0.2])])
    traj = simulate(plant, ctrl, VALVE, scenario)
    status = set(np.asarray(traj.info["status"]))
    assert status <= {"optimal", "suboptimal"}
    assert not np.any(np.asarray(traj.info["fallback"]))
    gaps = np.asarray(traj.info["cost_gap"], dtype=float)
    assert np.all(gaps >= 0) and np.max(gaps) > 0
    for k in range(1, len(traj.t)):
        assert VALVE.contains(traj.u_cmd[k], traj.u_applied[k - 1], 1.0, tol=1e-9)
