"""Reliability checks: invariants over random plants and limits, and fuzzing of the constructors.

:func:`run_reliability` runs every check with Hypothesis and returns the counts a user can
trust: how many random examples each invariant was tried on, how many malformed inputs were
fed to the public constructors, how many faults were injected, and how many results were lost
(samples where a loop received no finite command; must be 0). ``docs/reliability.md`` explains
each invariant. The random plants come from a seeded strategy (:func:`plant_cases`): a seed
and the flags stable/unstable, SISO/MIMO, well/ill conditioned, from which the matrices are
drawn with a :class:`numpy.random.Generator`, so every example is reproducible from its seed.

Invariants (names of the ``invariants`` entry of the result):

* ``mpc_limits``: the command of a :class:`~constrained_control.mpc.controller.PredictiveController`
  respects the actuator's magnitude and rate limits, also with infeasible output constraints,
  an iteration-capped solver, a solver that raises, returns garbage or fails intermittently,
  a start outside the limits and non-finite measurements (``docs/infeasibility.md``);
* ``no_exception``: ``output``/``update`` of every controller raise nothing for finite inputs
  and return finite commands; non-finite measurements give the documented behaviour (only the
  predictive controller documents one; the others' observed behaviour is listed in
  ``nonfinite_behaviour``);
* ``actuator``: the rate limiter (1.2)-(1.3): within the bounds, idempotent, monotone,
  identity inside the limits, a NaN command holds the previous input;
* ``velocity_scaling``: (4.45) against the polytope (4.31): ``0 <= gamma <= 1``, the scaled
  command lies in the polytope and ``gamma`` is the largest such;
* ``gain_scheduling``: lambda of (2.165) stays ``>= 1``, grows only in saturation, and returns
  to 1 as ``1 + (lambda - 1) exp(-t/N)`` once the saturation ends;
* ``awbt_inactive``: with limits that never bind, every AWBT scheme (M from each method of
  ``awbt/design.py``, each Table 2.2 scheme in the Kothare form, generalized conditioning,
  the PID variants) gives the unconstrained controller's run to 1e-9;
* ``kothare_forms``: with active limits every Table 2.2 scheme equals its Kothare form;
* ``conformance``: every controller passes the conformance battery (the battery function is
  passed in by the caller; it lives in ``tests/conformance/battery.py``).

Examples
--------
>>> from constrained_control.reliability import run_reliability
>>> counts = run_reliability(examples=2, seed=1, only=("actuator", "velocity_scaling"))
>>> counts["invariants"]["actuator"]["examples"], counts["invariants"]["actuator"]["failures"]
(2, [])
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from constrained_control.awbt.conditioning import (
    GeneralizedConditioningController,
    ReferenceFilterController,
)
from constrained_control.awbt.design import (
    cautious_gain,
    hanus_gain,
    kapoor_gain,
    place_gain,
    slowest_poles_gain,
)
from constrained_control.awbt.framework import (
    KothareController,
    cautious_lambdas,
    classical_lambdas,
    hanus_lambdas,
    kothare_lambdas,
    observer_lambdas,
)
from constrained_control.awbt.pid import (
    PID,
    BackCalculationPID,
    ConditionalIntegrationPID,
    IncrementalPID,
    PIDController,
    StopIntegrationPID,
)
from constrained_control.awbt.statespace import (
    StateSpaceController,
    TwoDofController,
    observer_controller,
    pid_controller,
)
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller, StaticGain
from constrained_control.core.errors import ConstrainedControlError, DesignError
from constrained_control.core.plant import LinearPlant
from constrained_control.core.polytope import Polytope
from constrained_control.core.timebase import Discrete
from constrained_control.lti.linear_law import LinearLaw, LinearLawController
from constrained_control.lti.statespace import StateSpace, discretize
from constrained_control.mpc.constraints import OutputLimits
from constrained_control.mpc.controller import PredictiveController
from constrained_control.mpc.problem import MPCProblem
from constrained_control.mpc.solvers import DaqpSolver, OsqpSolver, QPSolution, QPSolver
from constrained_control.nonlinear.gain_scheduling import GainSchedulingController, lower_companion
from constrained_control.nonlinear.rescaling import RescalingController
from constrained_control.robot.velocity import (
    scaled_command,
    velocity_scaling,
    velocity_scalings,
    wheel_velocity_polytope,
)
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import simulate, simulate_unconstrained

__all__ = [
    "INVARIANTS",
    "NOT_VECTOR_REFERENCE",
    "PlantCase",
    "Tally",
    "controller_kinds",
    "fuzz_config_files",
    "fuzz_constructors",
    "make_controller",
    "plant_cases",
    "random_plant",
    "run_invariant",
    "run_reliability",
    "to_toml",
]

INVARIANTS = (
    "mpc_limits",
    "no_exception",
    "actuator",
    "velocity_scaling",
    "gain_scheduling",
    "awbt_inactive",
    "kothare_forms",
    "conformance",
)

#: Controllers whose reference is a path or a plan (they run the battery in their own tests).
NOT_VECTOR_REFERENCE = ("RecedingHorizonPathFollower", "NonlinearRecedingHorizonPathFollower",
                        "TrajectoryExecutor", "FusedExecutor", "GoalPostureController",
                        "GoalSwitcher")

#: Relative tolerance of the "identical" comparisons (the issue's 1e-9).
TOLERANCE = 1e-9


# -- random plants ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PlantCase:
    """A random continuous-time plant ``(A, B, C)`` with the flags it was drawn with."""

    seed: int
    unstable: bool
    ill_conditioned: bool
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n_states(self) -> int:
        """Order ``n``."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """Inputs ``m``."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Outputs ``p``."""
        return int(self.C.shape[0])

    def system(self) -> StateSpace:
        """The continuous plant as a :class:`StateSpace`."""
        return StateSpace(self.A, self.B, self.C)

    def plant(self) -> LinearPlant:
        """The continuous plant as a :class:`LinearPlant`."""
        return LinearPlant(self.A, self.B, self.C)

    def discrete(self, sample_time: float) -> StateSpace:
        """The ZOH-sampled plant."""
        return discretize(self.system(), sample_time)

    def label(self) -> str:
        """Short description for failure messages."""
        return (f"plant(seed={self.seed}, n={self.n_states}, m={self.n_inputs}, "
                f"p={self.n_outputs}, unstable={self.unstable}, ill={self.ill_conditioned})")


def random_plant(seed: int, n: int, m: int, p: int, unstable: bool = False,
                 ill_conditioned: bool = False) -> PlantCase:
    """Draw a plant ``A = V diag(eig) V^-1`` with random ``B``, ``C`` from ``seed``.

    Stable plants have eigenvalues in ``[-2, -0.2]``; an unstable one has one eigenvalue in
    ``[0.05, 0.5]``. Ill-conditioned plants have an eigenvector matrix of condition number
    about 1e3 and input and output directions scaled over three decades.

    Examples
    --------
    >>> case = random_plant(3, n=2, m=1, p=1, unstable=True)
    >>> bool(np.max(np.linalg.eigvals(case.A).real) > 0)
    True
    """
    rng = np.random.default_rng(seed)
    eig = -rng.uniform(0.2, 2.0, n)
    if unstable:
        eig[0] = rng.uniform(0.05, 0.5)
    Q1, _ = np.linalg.qr(rng.standard_normal((n, n)))
    if ill_conditioned and n > 1:
        Q2, _ = np.linalg.qr(rng.standard_normal((n, n)))
        V = Q1 @ np.diag(np.logspace(0.0, -3.0, n)) @ Q2
    else:
        V = Q1
    A = V @ np.diag(eig) @ np.linalg.inv(V)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    if ill_conditioned:
        B = B * np.logspace(0.0, -3.0, m)
        C = C * np.logspace(0.0, -3.0, p)[:, None]
    return PlantCase(int(seed), bool(unstable), bool(ill_conditioned), A, B, C)


def plant_cases(max_states: int = 4, max_inputs: int = 2, max_outputs: int = 2,
                square: bool = False) -> Any:
    """Hypothesis strategy of :class:`PlantCase` (stable and unstable, SISO and MIMO, well and
    ill conditioned), each drawn from a seed.

    Parameters
    ----------
    max_states, max_inputs, max_outputs : int
        Largest dimensions.
    square : bool
        As many outputs as inputs (needed by Hanus conditioning and integral control).
    """
    from hypothesis import strategies as st

    def build(args: tuple[int, int, int, int, bool, bool]) -> PlantCase:
        seed, n, m, p, unstable, ill = args
        return random_plant(seed, n, m, m if square else p, unstable, ill)

    return st.tuples(
        st.integers(0, 2**32 - 1), st.integers(1, max_states), st.integers(1, max_inputs),
        st.integers(1, max_outputs), st.booleans(), st.booleans(),
    ).map(build)


# -- bookkeeping -----------------------------------------------------------------------------
@dataclass
class Tally:
    """Counts of one invariant: examples tried, failures (messages), named sub-counts."""

    examples: int = 0
    failures: list[str] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)

    def add(self, key: str, amount: int = 1) -> None:
        """Increase the sub-count ``key``."""
        self.counts[key] = self.counts.get(key, 0) + amount

    def as_dict(self) -> dict[str, Any]:
        """Plain-dict form for JSON."""
        return {"examples": self.examples, "failures": list(self.failures),
                "counts": dict(sorted(self.counts.items()))}


def _run_property(check: Callable[[Any, Tally], None], strategy: Any, examples: int, seed: int,
                  tally: Tally) -> None:
    # Hypothesis with a fixed seed, no example database and no shrinking (bounded run time);
    # the first failing example is reported with its repr.
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed

    @fixed_seed(seed)
    @settings(max_examples=examples, database=None, deadline=None, derandomize=False,
              phases=(Phase.generate,), suppress_health_check=list(HealthCheck),
              report_multiple_bugs=False, print_blob=False)
    @given(strategy)
    def prop(case: Any) -> None:
        tally.examples += 1
        try:
            check(case, tally)
        except AssertionError as exc:
            raise AssertionError(f"{exc} | example: {_describe(case)}") from exc
        except Exception as exc:
            raise AssertionError(
                f"{type(exc).__name__}: {exc} | example: {_describe(case)}"
            ) from exc

    try:
        prop()
    except Exception as exc:  # the property failed: record it, keep running the others
        tally.failures.append(str(exc)[:2000])


def _describe(case: Any) -> str:
    if isinstance(case, PlantCase):
        return case.label()
    if isinstance(case, tuple | list):
        return "(" + ", ".join(_describe(c) for c in case) + ")"
    if isinstance(case, dict):
        return "{" + ", ".join(f"{k}: {_describe(v)}" for k, v in case.items()) + "}"
    return repr(case)[:300]


def _close(a: Any, b: Any, what: str, tolerance: float = TOLERANCE) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 1.0)
    error = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert error <= tolerance * scale, f"{what}: max difference {error:.3e} (scale {scale:.3e})"


# -- injected solvers ------------------------------------------------------------------------
class _Counted(QPSolver):
    """Base of the injected solvers: counts the faults it injects."""

    name = "injected"

    def __init__(self, qp: Any, tally: Tally, seed: int) -> None:
        self.n = int(np.asarray(qp.H).shape[0])
        self.m = int(np.asarray(qp.A).reshape(-1, self.n).shape[0])
        self.tally = tally
        self.rng = np.random.default_rng(seed)
        self.calls = 0
        self.inner = DaqpSolver(qp)

    def solve(self, f: Any, lower: Any, upper: Any, warm: Any = None) -> QPSolution:
        self.calls += 1
        return self.inner.solve(f, lower, upper, warm)


class _RaisingSolver(_Counted):
    name = "raising"

    def solve(self, f: Any, lower: Any, upper: Any, warm: Any = None) -> QPSolution:
        self.tally.add("fault: solver raised")
        raise RuntimeError("injected solver failure")


class _FlakySolver(_Counted):
    name = "flaky"

    def solve(self, f: Any, lower: Any, upper: Any, warm: Any = None) -> QPSolution:
        self.calls += 1
        if self.calls % 2 == 0:
            self.tally.add("fault: solver raised")
            raise RuntimeError("injected intermittent failure")
        return self.inner.solve(f, lower, upper, warm)


class _GarbageSolver(_Counted):
    """Claims "optimal" and returns huge, infinite or NaN moves (right shapes)."""

    name = "garbage"

    def solve(self, f: Any, lower: Any, upper: Any, warm: Any = None) -> QPSolution:
        self.tally.add("fault: solver garbage")
        x = self.rng.standard_normal(self.n) * 10.0 ** self.rng.uniform(0, 12)
        kind = self.rng.integers(3)
        if kind == 1:
            x[self.rng.integers(self.n)] = np.inf
        elif kind == 2:
            x[:] = np.nan
        flags = self.rng.integers(-1, 2, self.n + self.m).astype(np.int8)
        return QPSolution(x, "optimal", 1, flags[: self.n], flags[self.n :], self.name)


class _WrongShapeSolver(_Counted):
    """Claims "optimal" with a solution vector of the wrong length."""

    name = "wrong_shape"

    def solve(self, f: Any, lower: Any, upper: Any, warm: Any = None) -> QPSolution:
        self.tally.add("fault: solver wrong shape")
        size = self.n + 1 + int(self.rng.integers(3))
        return QPSolution(np.zeros(size), "optimal", 1, np.zeros(size, np.int8),
                          np.zeros(self.m + 1, np.int8), self.name)


def _capped_daqp(qp: Any, tally: Tally, seed: int) -> QPSolver:
    tally.add("fault: iteration cap 1")
    return DaqpSolver(qp, iteration_limit=1)


def _capped_osqp(qp: Any, tally: Tally, seed: int) -> QPSolver:
    tally.add("fault: iteration cap 1")
    return OsqpSolver(qp, iteration_limit=1)


_SOLVERS: dict[str, Any] = {
    "daqp": None,
    "osqp": None,
    "raising": _RaisingSolver,
    "flaky": _FlakySolver,
    "garbage": _GarbageSolver,
    "wrong_shape": _WrongShapeSolver,
    "capped_daqp": _capped_daqp,
    "capped_osqp": _capped_osqp,
}


class _NonFiniteMeasurement(Controller):
    """Wraps a controller and replaces the measurement by NaN/inf at given samples."""

    def __init__(self, inner: Controller, samples: set[int], tally: Tally) -> None:
        self.inner = inner
        self.samples = samples
        self.tally = tally
        for key in ("input_size", "reference_size", "measurement_size", "sample_time",
                    "preview"):
            setattr(self, key, getattr(inner, key))

    def _y(self, k: int, y: Any) -> Any:
        if k in self.samples:
            bad = np.array(y, dtype=float)
            bad[0] = np.nan if k % 2 else np.inf
            return bad
        return y

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        return (0, self.inner.initial_state(r0, y0, u0))

    def output(self, state: Any, r: Any, y: Any) -> Any:
        k, inner = state
        return self.inner.output(inner, r, self._y(k, y))

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        k, inner = state
        if k in self.samples:
            self.tally.add("fault: non-finite measurement")
        return (k + 1, self.inner.update(inner, r, self._y(k, y), u_applied))

    def info(self, state: Any) -> dict[str, Any]:
        return self.inner.info(state[1])


# -- invariant: predictive control within the actuator limits --------------------------------
def _mpc_cases(solvers: Sequence[str] | None = None,
               delta_inputs: Sequence[bool] = (True, False)) -> Any:
    from hypothesis import strategies as st

    return st.fixed_dictionaries({
        "plant": plant_cases(max_states=3),
        "seed": st.integers(0, 2**32 - 1),
        "solver": st.sampled_from(sorted(_SOLVERS) if solvers is None else list(solvers)),
        "outputs": st.sampled_from(["none", "feasible", "infeasible", "soft"]),
        "rate": st.booleans(),
        "integral": st.booleans(),
        "delta_input": st.sampled_from(list(delta_inputs)),
        "horizon": st.integers(2, 8),
        "start_outside": st.booleans(),
        "non_finite": st.booleans(),
    })


def _random_actuator(rng: np.random.Generator, size: int, rate: bool) -> Actuator:
    lower = -rng.uniform(0.05, 2.0, size)
    upper = rng.uniform(0.05, 2.0, size)
    shifted = rng.random(size) < 0.25  # some limits exclude zero
    lower = np.where(shifted, upper * rng.uniform(0.1, 0.9, size), lower)
    if not rate:
        return Actuator(lower, upper)
    return Actuator(lower, upper, rate_lower=-rng.uniform(0.1, 5.0, size),
                    rate_upper=rng.uniform(0.1, 5.0, size))


def _mpc_controller(case: dict[str, Any], tally: Tally, sample_time: float = 0.1
                    ) -> tuple[PredictiveController, Actuator, StateSpace]:
    rng = np.random.default_rng(case["seed"])
    plant: PlantCase = case["plant"]
    model = plant.discrete(sample_time)
    actuator = _random_actuator(rng, plant.n_inputs, case["rate"])
    constraints: list[Any] = []
    p = plant.n_outputs
    if case["outputs"] == "feasible":
        constraints.append(OutputLimits(lower=-rng.uniform(1, 10, p), upper=rng.uniform(1, 10, p)))
    elif case["outputs"] == "infeasible":
        level = rng.uniform(1e3, 1e4, p)  # far beyond what the limited inputs reach
        constraints.append(OutputLimits(lower=level, upper=level * (1 + 1e-6)))
        tally.add("fault: infeasible output constraint")
    elif case["outputs"] == "soft":
        constraints.append(OutputLimits(lower=-rng.uniform(0.01, 1, p),
                                        upper=rng.uniform(0.01, 1, p), soft=True))
    horizon = int(case["horizon"])
    problem = MPCProblem(
        model, horizon, control_horizon=int(rng.integers(0, horizon)),
        output_weight=rng.uniform(0.1, 10.0), move_weight=10 ** rng.uniform(-3, 0),
        input_weight=10 ** rng.uniform(-4, -1), integral=bool(case["integral"]),
        integral_weight=10 ** rng.uniform(-4, -1), delta_input=bool(case["delta_input"]),
        actuator=actuator, constraints=constraints,
    )
    kind = _SOLVERS[case["solver"]]
    solver: Any = case["solver"] if kind is None else (
        lambda qp: kind(qp, tally, case["seed"]))
    return PredictiveController(problem, solver=solver), actuator, model


def _check_mpc_limits(case: dict[str, Any], tally: Tally) -> None:
    rng = np.random.default_rng(case["seed"] + 1)
    controller, actuator, model = _mpc_controller(case, tally)
    dt = controller.sample_time
    m = model.n_inputs
    initial_input = None
    if case["start_outside"]:
        initial_input = np.where(rng.random(m) < 0.5, actuator.u_max + rng.uniform(0.1, 3, m),
                                 actuator.u_min - rng.uniform(0.1, 3, m))
        tally.add("fault: start outside the limits")
    samples = 25
    bad = set(int(k) for k in rng.integers(1, samples, 3)) if case["non_finite"] else set()
    loop: Controller = (_NonFiniteMeasurement(controller, bad, tally) if bad else controller)
    scenario = Scenario(
        samples * dt, reference=rng.uniform(-3, 3, model.n_outputs),
        loads=[(dt * int(rng.integers(1, samples)), rng.uniform(-1, 1, m))],
        initial_state=rng.uniform(-1, 1, model.n_states), initial_input=initial_input,
    )
    run = simulate(LinearPlant.from_system(model), loop, actuator, scenario)
    statuses = run.info.get("status", [])
    for k in range(len(run.t)):
        command = run.u_cmd[k]
        if not np.all(np.isfinite(command)):
            tally.add("results lost")
            raise AssertionError(f"sample {k}: non-finite command {command}")
        u_prev = initial_input if k == 0 else run.u_applied[k - 1]
        scale = 1.0 + float(np.max(np.abs(command)))
        assert actuator.contains(command, u_prev, dt, tol=1e-9 * scale), (
            f"sample {k}: command {command} outside the limits "
            f"{actuator.rate_bounds(u_prev, dt)} (u_prev {u_prev}, solver {case['solver']})"
        )
        if k in bad:
            assert statuses[k] == "held", f"sample {k}: non-finite y gave status {statuses[k]}"
            held = actuator.rate_bounds(run.u_applied[k - 1], dt)
            expected = np.clip(run.u_applied[k - 1], *held)
            _close(command, expected, f"sample {k}: held command")
    if case["outputs"] == "infeasible" and case["solver"] in ("daqp", "osqp"):
        # clause 2: the hard output constraint cannot hold, the softened QP is solved instead
        softened = np.asarray(run.info.get("softened", []), dtype=bool)
        assert np.any(softened), "infeasible output constraints were never softened"
        tally.add("softened runs")
    tally.add("samples", len(run.t))


# -- invariant: no exception escapes, non-finite measurements -------------------------------
def _stable_poles(rng: np.random.Generator, count: int, low: float = 0.3,
                  high: float = 3.0) -> np.ndarray:
    return -rng.uniform(low, high, count)


def _gain_for_poles(poles: np.ndarray, coefficients: np.ndarray | None = None) -> np.ndarray:
    # chain/companion form: closed-loop polynomial s^n + (a_n + l_n) s^(n-1) + ... + (a_1 + l_1)
    c = np.real(np.poly(poles))[1:][::-1]
    return c if coefficients is None else c - coefficients


def _lqr_controller(plant: PlantCase, rng: np.random.Generator,
                    reference: bool = True) -> TwoDofController:
    A, B, C = plant.A, plant.B, plant.C
    n, m, p = plant.n_states, plant.n_inputs, plant.n_outputs
    try:
        X = scipy.linalg.solve_continuous_are(A, B, np.eye(n), np.eye(m))
        L = np.linalg.solve(np.eye(m), B.T @ X)
        Y = scipy.linalg.solve_continuous_are(A.T, C.T, np.eye(n), np.eye(p))
        K = Y @ C.T
    except (np.linalg.LinAlgError, ValueError):
        L = rng.standard_normal((m, n))
        K = rng.standard_normal((n, p))
    Nr: np.ndarray | None = None
    if reference:
        Nr = rng.standard_normal((m, p))
        if m == p:
            Nr = Nr + 2 * np.eye(m)  # keep Jr comfortably nonsingular (Hanus needs Jr^-1)
    return observer_controller(plant.system(), L, K, Nr)


def _pid_settings(rng: np.random.Generator, sample_time: float) -> PID:
    return PID(gain=float(rng.choice([-1, 1]) * rng.uniform(0.2, 5.0)),
               integral_time=float(rng.uniform(0.5, 20.0)),
               derivative_time=float(rng.choice([0.0, rng.uniform(0.05, 2.0)])),
               derivative_filter=float(rng.uniform(2.0, 20.0)),
               setpoint_weight=float(rng.uniform(0, 1)),
               derivative_weight=float(rng.choice([0.0, 1.0])), sample_time=sample_time)


@dataclass(frozen=True, eq=False)
class BuiltController:
    """A random controller, the actuator it runs with, and whether it allows a bumpless start."""

    controller: Controller
    actuator: Actuator
    bumpless: bool = True


def _siso_pid_family(rng: np.random.Generator, name: str, dt: float) -> BuiltController:
    settings = _pid_settings(rng, dt)
    actuator = _random_actuator(rng, 1, bool(rng.integers(2)))
    ctrl: Controller = {
        "PIDController": lambda: PIDController(settings),
        "BackCalculationPID": lambda: BackCalculationPID(
            settings, float(rng.uniform(1.0, 5.0)) * settings.integral_time),
        "StopIntegrationPID": lambda: StopIntegrationPID(settings, actuator,
                                                         bool(rng.integers(2))),
        "ConditionalIntegrationPID": lambda: ConditionalIntegrationPID(
            settings, actuator, float(rng.uniform(0, 0.2))),
        "IncrementalPID": lambda: IncrementalPID(settings),
    }[name]()
    return BuiltController(ctrl, actuator)


def make_controller(kind: str, plant: PlantCase, seed: int, sample_time: float = 0.05, *,
                    delta_input: bool | None = None) -> BuiltController:
    """A random controller of class ``kind`` (see :func:`controller_kinds`) for ``plant``.

    Controllers with a fixed plant structure (the SISO PIDs, gain scheduling and rescaling
    on a companion plant) ignore ``plant`` and draw their own. ``delta_input`` fixes the
    formulation of a predictive controller (``None``: drawn at random).
    """
    rng = np.random.default_rng(seed)
    dt = sample_time
    m, p = plant.n_inputs, plant.n_outputs
    if kind == "StaticGain":
        return BuiltController(StaticGain(float(rng.uniform(-5, 5)), dt),
                               _random_actuator(rng, 1, True))
    if kind == "LinearLawController":
        n = int(rng.integers(1, 4))
        Phi = rng.standard_normal((n, n))
        Phi = 0.9 * Phi / max(1.0, float(np.max(np.abs(np.linalg.eigvals(Phi)))))
        law = LinearLaw(Phi, rng.standard_normal((n, p)), rng.standard_normal((n, p)),
                        rng.standard_normal((n, m)), rng.standard_normal((m, n)),
                        rng.standard_normal((m, p)), rng.standard_normal((m, p)))
        # a bumpless start needs H of full row rank (n >= m)
        return BuiltController(LinearLawController(law, dt), _random_actuator(rng, m, True),
                               bumpless=n >= m)
    if kind == "StateSpaceController":
        design = _lqr_controller(plant, rng)
        M = rng.standard_normal((design.n_states, m))
        return BuiltController(StateSpaceController(design, M, dt, hold=str(
            rng.choice(["mismatch", "applied"]))), _random_actuator(rng, m, True),
            bumpless=design.n_states >= m)
    if kind == "KothareController":
        design = _lqr_controller(plant, rng)
        actuator = _random_actuator(rng, m, True)
        K1 = rng.standard_normal((design.n_states, m))
        K2 = np.diag(rng.uniform(0.1, 1.0, m))
        return BuiltController(KothareController(design, *kothare_lambdas(design, K1, K2),
                                                 sample_time=dt, actuator=actuator), actuator,
                               bumpless=design.n_states >= m)
    if kind == "GeneralizedConditioningController":
        return BuiltController(GeneralizedConditioningController(
            _reference_filter_controller(plant, rng), dt), _random_actuator(rng, m, True))
    if kind in ("PIDController", "BackCalculationPID", "StopIntegrationPID",
                "ConditionalIntegrationPID", "IncrementalPID"):
        return _siso_pid_family(rng, kind, dt)
    if kind == "GainSchedulingController":
        n = int(rng.integers(1, 5))
        a = rng.uniform(-1, 1, n) if rng.integers(2) else None
        gain = _gain_for_poles(_stable_poles(rng, n), a)
        actuator = Actuator(-rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0))
        return BuiltController(GainSchedulingController(
            gain, actuator, a, scaling="linear" if rng.integers(2) else "nonlinear",
            scheduling_gain=float(rng.uniform(0, 5)), recovery_time=float(rng.uniform(0.2, 5)),
            deadband=float(rng.uniform(0, 0.1)), sample_time=dt), actuator, bumpless=False)
    if kind == "RescalingController":
        actuator = Actuator(-rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0))
        n = int(rng.integers(2, 5))
        try:
            ctrl: Controller = RescalingController(
                _gain_for_poles(_stable_poles(rng, n)), actuator, sample_time=dt)
        except DesignError:
            ctrl = RescalingController.double_integrator(0.5, 1.0, actuator)
        return BuiltController(ctrl, actuator, bumpless=False)
    if kind == "PredictiveController":
        case = {"plant": plant, "seed": seed, "solver": "daqp", "outputs": "feasible",
                "rate": bool(rng.integers(2)), "integral": bool(rng.integers(2)),
                "delta_input": bool(rng.integers(2)) if delta_input is None else delta_input,
                "horizon": int(rng.integers(2, 8))}
        ctrl_mpc, actuator, _ = _mpc_controller(case, Tally(), sample_time=dt)
        return BuiltController(ctrl_mpc, actuator, bumpless=False)
    if kind == "RSTController":
        from constrained_control.awbt.rst import RSTController

        R = np.poly(rng.uniform(-0.5, 0.9, 1)) if rng.integers(2) else np.array([1.0, -1.0])
        S = rng.standard_normal(2)
        T = rng.standard_normal(2)
        observer = np.poly(rng.uniform(-0.5, 0.8, 1))
        return BuiltController(RSTController(R, S, T, observer=observer, timebase=Discrete(dt)),
                               _random_actuator(rng, 1, True))
    if kind in ("TrackingLoop", "Switcher"):
        from constrained_control.awbt.bumpless import Switcher, TrackingLoop

        first = PIDController(_pid_settings(rng, dt))
        tracker = PIDController(PID(gain=float(rng.uniform(0.5, 3)),
                                    integral_time=float(rng.uniform(0.1, 2)), sample_time=dt))
        loop = TrackingLoop(first, tracker, active=bool(rng.integers(2)))
        if kind == "TrackingLoop":
            return BuiltController(loop, _random_actuator(rng, 1, True))
        other = BackCalculationPID(_pid_settings(rng, dt))
        switcher = Switcher([loop, other], schedule=[(dt * int(rng.integers(1, 10)), 1)])
        return BuiltController(switcher, _random_actuator(rng, 1, True))
    if kind == "ModelledSaturationFeedback":
        from constrained_control.awbt.saturation_model import ModelledSaturationFeedback

        inner_kind = ("StateSpaceController", "PIDController",
                      "PredictiveController")[int(rng.integers(3))]
        inner = make_controller(inner_kind, plant, seed, sample_time, delta_input=delta_input)
        return BuiltController(ModelledSaturationFeedback(inner.controller, inner.actuator),
                               inner.actuator, bumpless=inner.bumpless)
    raise ValueError(f"unknown controller kind {kind!r}")


def controller_kinds() -> tuple[str, ...]:
    """The controller classes :func:`make_controller` builds: every library controller but
    those whose reference is a path or a plan, not a vector (:data:`NOT_VECTOR_REFERENCE`)."""
    return ("StaticGain", "LinearLawController", "StateSpaceController", "KothareController",
            "GeneralizedConditioningController", "PIDController", "BackCalculationPID",
            "StopIntegrationPID", "ConditionalIntegrationPID", "IncrementalPID",
            "GainSchedulingController", "RescalingController", "PredictiveController",
            "RSTController", "TrackingLoop", "Switcher", "ModelledSaturationFeedback")


def _reference_filter_controller(plant: PlantCase, rng: np.random.Generator
                                 ) -> ReferenceFilterController:
    design = _lqr_controller(plant, rng, reference=False)
    m = plant.n_inputs
    nf = m
    Ff = np.diag(-rng.uniform(0.5, 3.0, nf))
    Gf = rng.standard_normal((nf, m))
    Hf = rng.standard_normal((m, nf))
    Jf = rng.standard_normal((m, m)) + 2 * np.eye(m)
    return ReferenceFilterController(design.F, design.Gy, design.H, design.Jy, Ff, Gf, Hf, Jf)


def _signal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal(shape) * 10.0 ** rng.uniform(-3, 4)


def _reference_shape(ctrl: Controller) -> tuple[int, ...]:
    if ctrl.preview:
        return (ctrl.preview + 1, ctrl.reference_size)
    return (ctrl.reference_size,)


def _controller_cases(kinds: Sequence[str] | None = None,
                      delta_input: bool | None = None) -> Any:
    from hypothesis import strategies as st

    return st.tuples(st.sampled_from(list(controller_kinds() if kinds is None else kinds)),
                     plant_cases(max_states=3), st.integers(0, 2**32 - 1), st.just(delta_input))


def _check_no_exception(case: tuple[str, PlantCase, int, bool | None], tally: Tally) -> None:
    kind, plant, seed, delta_input = case
    built = make_controller(kind, plant, seed, delta_input=delta_input)
    ctrl = built.controller
    rng = np.random.default_rng(seed + 7)
    r_shape, y_shape = _reference_shape(ctrl), (ctrl.measurement_size,)
    state = ctrl.initial_state(_signal(rng, r_shape), _signal(rng, y_shape))
    for k in range(12):
        r, y = _signal(rng, r_shape), _signal(rng, y_shape)
        u = ctrl.output(state, r, y)
        assert np.shape(u) == (ctrl.input_size,), f"{kind}: output shape {np.shape(u)}"
        assert np.all(np.isfinite(u)), f"{kind}: non-finite output {u} at sample {k}"
        applied = u if k % 3 else _signal(rng, (ctrl.input_size,))
        state = ctrl.update(state, r, y, applied)
        ctrl.info(state)
    tally.add(f"controller: {kind}")
    # a non-finite measurement: the documented behaviour, or the observed one recorded
    r, y = _signal(rng, r_shape), _signal(rng, y_shape)
    y[0] = np.nan
    try:
        u = ctrl.output(state, r, y)
        ctrl.update(state, r, y, np.zeros(ctrl.input_size))
        behaviour = "finite command" if np.all(np.isfinite(u)) else "non-finite command"
    except ConstrainedControlError as exc:
        behaviour = f"raises {type(exc).__name__}"
    except Exception as exc:  # an undocumented failure mode, reported
        behaviour = f"raises {type(exc).__name__} (not a library error)"
    tally.add(f"nonfinite: {kind}: {behaviour}")
    if not getattr(ctrl, "handles_missing_samples", False):
        # core/controller.py: a missing sample gives an all-NaN command (the actuator holds
        # the previous input) and leaves the state unchanged, so the next sample is unharmed
        u = ctrl.output(state, r, y)
        inner = getattr(ctrl, "controller", None)
        if not getattr(inner, "handles_missing_samples", False):
            assert np.all(np.isnan(u)), f"{kind}: missing sample gave {u}, not NaN"
        after = ctrl.update(state, r, y, np.zeros(ctrl.input_size))
        y_ok = _signal(rng, y_shape)
        _close(ctrl.output(after, r, y_ok), ctrl.output(state, r, y_ok),
               f"{kind}: state changed by a missing sample")
    if isinstance(ctrl, PredictiveController):
        # docs/infeasibility.md clause 6: hold the last applied input, status "held"
        u_prev = np.asarray(state.u_prev)
        held = ctrl.output(state, r, y)
        expected = np.clip(u_prev, *built.actuator.rate_bounds(u_prev, ctrl.sample_time))
        _close(held, expected, "predictive controller: held command")
        after = ctrl.update(state, r, y, held)
        assert ctrl.info(after)["status"] == "held", ctrl.info(after)
        assert ctrl.info(after)["measurement_finite"] is False


# -- invariant: the actuator -----------------------------------------------------------------
def _actuator_cases() -> Any:
    from hypothesis import strategies as st

    finite = st.floats(-1e6, 1e6, allow_nan=False)
    return st.tuples(st.integers(1, 3), st.integers(0, 2**32 - 1), st.booleans(),
                     st.sampled_from(["none", "inside", "outside"]),
                     st.floats(1e-4, 10.0), st.lists(finite, min_size=3, max_size=3),
                     st.booleans())


def _check_actuator(case: tuple[Any, ...], tally: Tally) -> None:
    size, seed, rate, start, dt, raw, with_nan = case
    rng = np.random.default_rng(seed)
    lower = np.where(rng.random(size) < 0.1, -np.inf, -rng.uniform(0, 5, size))
    upper = np.where(rng.random(size) < 0.1, np.inf, rng.uniform(0, 5, size))
    act = Actuator(lower, upper, rate_lower=-rng.uniform(0, 3, size) if rate else None,
                   rate_upper=rng.uniform(0, 3, size) if rate else None)
    command = np.array(raw[:size], dtype=float)
    if with_nan:
        command[rng.integers(size)] = np.nan
    box_lo = np.where(np.isfinite(lower), lower, -10.0)
    box_hi = np.where(np.isfinite(upper), upper, 10.0)
    u_prev: np.ndarray | None = None
    if start == "inside":
        u_prev = rng.uniform(box_lo, box_hi)
    elif start == "outside":
        u_prev = np.where(rng.random(size) < 0.5, box_hi + rng.uniform(0.1, 5, size),
                          box_lo - rng.uniform(0.1, 5, size))
    out = act.apply(command, u_prev, dt)
    lo, hi = act.rate_bounds(u_prev, dt)
    tol = 1e-9 * (1.0 + np.abs(out))
    assert out.shape == (size,) and np.all(np.isfinite(out) | ~np.isfinite(command)), out
    assert np.all(out >= lo - tol) and np.all(out <= hi + tol), (out, lo, hi)
    assert act.contains(out, u_prev, dt, tol=float(np.max(tol))), (out, lo, hi)
    np.testing.assert_array_equal(act.apply(out, u_prev, dt), out)  # idempotent
    inside = np.isfinite(command) & (command >= lo) & (command <= hi)
    np.testing.assert_array_equal(out[inside], command[inside])  # identity inside the limits
    if u_prev is not None and act.has_rate_limit:
        step = np.abs(out - u_prev)
        limit = np.maximum(-act.du_min, act.du_max) * dt
        assert np.all(step <= limit * (1 + 1e-12) + tol), (step, limit)  # (1.3)
        distance_before = np.maximum(0, np.maximum(act.u_min - u_prev, u_prev - act.u_max))
        distance_after = np.maximum(0, np.maximum(act.u_min - out, out - act.u_max))
        assert np.all(distance_after <= distance_before + tol), "moved away from the limits"
    if u_prev is not None and start == "inside":
        assert np.all(out >= act.u_min - tol) and np.all(out <= act.u_max + tol)
    if with_nan:
        # a NaN command holds the previous input (0 at the first sample), within the bounds
        held = np.clip(np.zeros(size) if u_prev is None else u_prev, lo, hi)
        nan = np.isnan(command)
        np.testing.assert_allclose(out[nan], held[nan], rtol=0, atol=1e-12)
    bigger = np.where(np.isfinite(command), command + np.abs(rng.standard_normal(size)), command)
    assert np.all(act.apply(bigger, u_prev, dt) >= out - tol), "not monotone"
    tally.add("rate limited" if act.has_rate_limit else "magnitude only")


# -- invariant: velocity scaling against the polytope (4.31) ---------------------------------
def _velocity_cases() -> Any:
    from hypothesis import strategies as st

    return st.tuples(st.integers(0, 2**32 - 1), st.floats(-5, 5),
                     st.one_of(st.floats(-1e3, 1e3), st.sampled_from([0.0, 1e-12, -1e9])),
                     st.booleans())


def _check_velocity(case: tuple[int, float, float, bool], tally: Tally) -> None:
    seed, v_des, curvature, angular = case
    rng = np.random.default_rng(seed)
    polytope = wheel_velocity_polytope(
        float(rng.uniform(0.1, 1.0)), -float(rng.uniform(0, 1)), float(rng.uniform(0, 1)),
        angular_max=float(rng.uniform(0, 3)) if angular else None,
        forward_min=-float(rng.uniform(0, 2)), forward_max=float(rng.uniform(0, 2)))
    gamma = velocity_scaling(polytope, v_des, curvature)
    assert 0.0 <= gamma <= 1.0, gamma
    direction = np.array([v_des, v_des * curvature])
    point = gamma * direction
    scale = 1.0 + float(np.max(np.abs(point)))
    assert polytope.contains(point, tol=1e-9 * scale), (gamma, polytope.violation(point))
    if gamma < 1.0 and np.any(direction != 0):
        # maximal: a slightly larger factor leaves the polytope (some row is active)
        ratio = polytope.P @ direction
        active = (ratio > 0) & np.isclose(gamma * ratio, polytope.q, rtol=1e-9, atol=1e-12)
        assert np.any(active), (gamma, polytope.P @ point - polytope.q)
    v, omega, g = scaled_command(polytope, v_des, curvature)
    assert g == gamma and v == gamma * v_des and omega == v * curvature
    many = velocity_scalings(polytope, v_des, [curvature, 0.0, curvature])
    np.testing.assert_allclose(many, [gamma, velocity_scaling(polytope, v_des, 0.0), gamma],
                               rtol=1e-12, atol=0)
    # a random polytope around zero: largest_scaling is the largest factor inside
    P = rng.standard_normal((4, 2))
    general = Polytope(P, rng.uniform(0.1, 2.0, 4))
    d = rng.standard_normal(2)
    largest = general.largest_scaling(d)
    if math.isfinite(largest):
        assert general.contains(largest * d, tol=1e-9 * (1 + largest))
        assert not general.contains(largest * d * (1 + 1e-6), tol=0.0)
    tally.add("scaled" if gamma < 1 else "unscaled")


# -- invariant: the gain scheduler (2.165) ---------------------------------------------------
def _scheduling_cases() -> Any:
    from hypothesis import strategies as st

    return st.tuples(st.integers(0, 2**32 - 1), st.integers(1, 4), st.booleans(),
                     st.sampled_from(["nonlinear", "linear"]))


def _check_scheduling(case: tuple[int, int, bool, Any], tally: Tally) -> None:
    seed, n, companion, scaling = case
    rng = np.random.default_rng(seed)
    a = rng.uniform(-0.5, 1.0, n) if companion else np.zeros(n)
    gain = _gain_for_poles(_stable_poles(rng, n, 0.5, 2.0), a)
    actuator = Actuator(-rng.uniform(0.3, 2.0), rng.uniform(0.3, 2.0))
    N = float(rng.uniform(0.1, 2.0))
    delta = float(rng.uniform(0.0, 0.1))
    dt = 0.05
    ctrl = GainSchedulingController(gain, actuator, a, scaling=scaling,
                                    scheduling_gain=float(rng.uniform(0.1, 5.0)),
                                    recovery_time=N, deadband=delta, sample_time=dt)
    A, B = lower_companion(a)
    plant = LinearPlant(A, B, np.eye(n))
    x0 = rng.standard_normal(n) * 10 ** rng.uniform(-1, 1)
    run = simulate(plant, ctrl, actuator, Scenario(8.0, reference=float(rng.uniform(-1, 1)),
                                                   initial_state=x0))
    lam = np.asarray(run.info["lambda"], dtype=float)
    before = np.concatenate([[1.0], lam[:-1]])
    assert np.all(lam >= 1.0), f"lambda < 1: {lam.min()}"
    u, applied = run.u_cmd[:, 0], run.u_applied[:, 0]
    lo, hi = float(actuator.u_min[0]), float(actuator.u_max[0])
    saturated = (u > hi + delta) | (u < lo - delta) | (np.abs(applied - u) > delta)
    frozen = ~saturated & ((np.abs(hi - u) <= delta) | (np.abs(lo - u) <= delta))
    free = ~saturated & ~frozen
    # lambda leaves 1 only through saturation
    first = int(np.argmax(saturated)) if np.any(saturated) else len(lam)
    np.testing.assert_array_equal(lam[:first], 1.0)
    assert np.all(lam[saturated] >= before[saturated] - 1e-12), "lambda fell while saturated"
    np.testing.assert_allclose(lam[frozen], before[frozen], rtol=0, atol=1e-12)
    # saturation over: back to 1 exactly as 1 + (lambda - 1) exp(-h/N)
    expected = 1.0 + (before[free] - 1.0) * np.exp(-dt / N)
    np.testing.assert_allclose(lam[free], expected, rtol=0, atol=1e-12)
    if np.any(saturated):
        last = int(np.flatnonzero(saturated | frozen)[-1])
        tail = lam[last + 1:]
        bound = 1.0 + (lam[last] - 1.0) * np.exp(-dt * np.arange(1, tail.size + 1) / N)
        assert np.all(tail <= bound + 1e-12), "lambda did not return toward 1"
        tally.add("saturated runs")
        if tail.size * dt > 25 * N:
            assert tail[-1] - 1.0 <= 1e-9 * max(1.0, lam[last]), tail[-1]
            tally.add("returned to 1")


# -- invariant: inactive limits give the unconstrained controller ----------------------------
def _wide_actuator(run_u: np.ndarray, dt: float) -> Actuator:
    size = run_u.shape[1]
    bound = 10.0 * float(np.max(np.abs(run_u))) + 1.0
    rate = 10.0 * float(np.max(np.abs(np.diff(run_u, axis=0)))) / dt + 1.0
    return Actuator(np.full(size, -bound), np.full(size, bound), rate_upper=np.full(size, rate))


def _awbt_cases() -> Any:
    from hypothesis import strategies as st

    return st.tuples(plant_cases(max_states=3), st.integers(0, 2**32 - 1), st.booleans())


def _awbt_schemes(design: TwoDofController, plant: PlantCase, rng: np.random.Generator,
                  tally: Tally) -> dict[str, Callable[[Actuator, float], Controller]]:
    """Every AWBT scheme applicable to ``design``: name -> (actuator, dt) -> controller."""
    system = plant.system()
    nc = design.n_states
    gains: dict[str, Callable[[], Any]] = {
        "astrom": lambda: place_gain(design, _stable_poles(rng, nc, 0.05, 2.0)).M,
        "kapoor": lambda: kapoor_gain(design, system).M,
        "hanus": lambda: hanus_gain(design).M,
        "cautious": lambda: cautious_gain(design, float(rng.uniform(0.1, 10))).M,
        "slowest": lambda: slowest_poles_gain(design, system).M,
    }
    lambdas: dict[str, Callable[[], tuple[Any, Any]]] = {
        "classical": lambda: classical_lambdas(design, float(rng.uniform(0.5, 20))),
        "hanus": lambda: hanus_lambdas(design),
        "cautious": lambda: cautious_lambdas(design, float(rng.uniform(0.1, 10))),
        "observer": lambda: observer_lambdas(design, rng.standard_normal((nc, design.input_size))),
        "kothare": lambda: kothare_lambdas(design, rng.standard_normal((nc, design.input_size)),
                                           np.diag(rng.uniform(0.1, 1.0, design.input_size))),
    }
    schemes: dict[str, Callable[[Actuator, float], Controller]] = {}
    for name, make in gains.items():
        try:
            M = make()
        except (DesignError, ValueError) as exc:
            tally.add(f"not applicable: M {name} ({str(exc)[:60]})")
            continue
        schemes[f"M {name}"] = partial(_observer_scheme, design, M)
    for name, make_l in lambdas.items():
        try:
            L1, L2 = make_l()
        except (DesignError, ValueError) as exc:
            tally.add(f"not applicable: Kothare {name} ({str(exc)[:60]})")
            continue
        schemes[f"Kothare {name}"] = partial(_kothare_scheme, design, L1, L2)
    return schemes


def _observer_scheme(design: TwoDofController, M: Any, actuator: Actuator,
                     dt: float) -> Controller:
    return StateSpaceController(design, M, dt)


def _kothare_scheme(design: TwoDofController, L1: Any, L2: Any, actuator: Actuator,
                    dt: float) -> Controller:
    return KothareController(design, L1, L2, sample_time=dt, actuator=actuator)


def _check_awbt_inactive(case: tuple[PlantCase, int, bool], tally: Tally) -> None:
    plant, seed, use_pid = case
    rng = np.random.default_rng(seed)
    dt = 0.05
    if use_pid:  # a SISO plant for the PID family and the classical scheme
        plant = random_plant(plant.seed, plant.n_states, 1, 1, plant.unstable,
                             plant.ill_conditioned)
    scenario = Scenario(40 * dt, reference=rng.uniform(-2, 2, plant.n_outputs),
                        initial_state=rng.uniform(-1, 1, plant.n_states),
                        loads=[(10 * dt, rng.uniform(-1, 1, plant.n_inputs))])
    linear = plant.plant()
    if use_pid:
        settings = _pid_settings(rng, dt)
        design = pid_controller(abs(settings.gain) * float(rng.choice([-1, 1])),
                                settings.integral_time, max(settings.derivative_time, 0.05),
                                settings.derivative_filter, settings.setpoint_weight,
                                settings.derivative_weight)
        # the discrete PID variants against the plain discrete PID
        base = simulate_unconstrained(linear, PIDController(settings), scenario)
        wide = _wide_actuator(base.u_cmd, dt)
        variants: dict[str, Controller] = {
            "BackCalculationPID": BackCalculationPID(settings),
            "StopIntegrationPID": StopIntegrationPID(settings, wide),
            "ConditionalIntegrationPID": ConditionalIntegrationPID(settings, wide, 0.1),
            "IncrementalPID": IncrementalPID(settings),
        }
        for name, ctrl in variants.items():
            run = simulate(linear, ctrl, wide, scenario)
            _close(run.u_cmd, base.u_cmd, f"{name} vs PIDController, u")
            _close(run.y, base.y, f"{name} vs PIDController, y")
            tally.add(f"scheme: {name}")
    else:
        design = _lqr_controller(plant, rng)
    reference = simulate_unconstrained(linear, StateSpaceController(design, None, dt), scenario)
    wide = _wide_actuator(reference.u_cmd, dt)
    for name, make in _awbt_schemes(design, plant, rng, tally).items():
        run = simulate(linear, make(wide, dt), wide, scenario)
        assert np.array_equal(run.u_applied, run.u_cmd), f"{name}: the limits were active"
        _close(run.u_cmd, reference.u_cmd, f"{name}: u")
        _close(run.y, reference.y, f"{name}: y")
        tally.add(f"scheme: {name}")
    # generalized conditioning (2.58)-(2.61) vs its unconditioned stacked controller
    filtered = _reference_filter_controller(plant, rng)  # as many references as inputs
    scenario = Scenario(40 * dt, reference=rng.uniform(-2, 2, plant.n_inputs),
                        initial_state=rng.uniform(-1, 1, plant.n_states))
    plain = simulate_unconstrained(linear, StateSpaceController(filtered.two_dof(), None, dt),
                                   scenario)
    wide = _wide_actuator(plain.u_cmd, dt)
    run = simulate(linear, GeneralizedConditioningController(filtered, dt), wide, scenario)
    _close(run.u_cmd, plain.u_cmd, "generalized conditioning: u")
    _close(run.y, plain.y, "generalized conditioning: y")
    tally.add("scheme: generalized conditioning")


# -- invariant: Table 2.2 schemes equal their Kothare form (limits active) -------------------
class _RealizableReference(Controller):
    """Fig 2.6 direct form: the plain controller driven by ``r + (Jr + gamma I)^-1 (u_hat - u)``."""

    def __init__(self, design: TwoDofController, gamma: float, dt: float) -> None:
        self.plain = StateSpaceController(design, None, dt)
        self.inverse = np.linalg.inv(design.Jr + gamma * np.eye(design.input_size))
        for key in ("input_size", "reference_size", "measurement_size", "sample_time"):
            setattr(self, key, getattr(self.plain, key))

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        return self.plain.initial_state(r0, y0, u0)

    def output(self, state: Any, r: Any, y: Any) -> Any:
        return self.plain.output(state, r, y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        u = self.plain.output(state, r, y)
        realizable = np.asarray(r) + self.inverse @ (np.asarray(u_applied) - u)  # (2.45)
        return self.plain.update(state, realizable, y, u_applied)


class _KothareDirect(Controller):
    """Kothare et al.'s direct form: ``xc' = ... + K1 (u_hat - u_c)``,
    ``u = K2 u_c + (I - K2) sat(u)`` solved componentwise for a diagonal ``0 < K2 <= I``."""

    def __init__(self, design: TwoDofController, K1: Any, K2: Any, actuator: Actuator,
                 dt: float) -> None:
        self.law = StateSpaceController(design, K1, dt)
        self.k2 = np.diag(np.asarray(K2, dtype=float))
        self.actuator = actuator
        for key in ("input_size", "reference_size", "measurement_size", "sample_time"):
            setattr(self, key, getattr(self.law, key))

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        return self.law.initial_state(r0, y0, u0)

    def output(self, state: Any, r: Any, y: Any) -> Any:
        u_c = self.law.output(state, r, y)
        hi, lo = self.actuator.u_max, self.actuator.u_min
        # above the limit: u > u_max too, so sat(u) = u_max; likewise below
        return np.where(u_c > hi, self.k2 * u_c + (1 - self.k2) * hi,
                        np.where(u_c < lo, self.k2 * u_c + (1 - self.k2) * lo, u_c))

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        return self.law.update(state, r, y, u_applied)


def _check_kothare_forms(case: tuple[PlantCase, int, bool], tally: Tally) -> None:
    plant, seed, _ = case
    rng = np.random.default_rng(seed)
    dt = 0.05
    design = _lqr_controller(plant, rng)
    linear = plant.plant()
    m, nc = plant.n_inputs, design.n_states
    scenario = Scenario(40 * dt, reference=rng.uniform(-3, 3, plant.n_outputs),
                        initial_state=rng.uniform(-2, 2, plant.n_states))
    free = simulate_unconstrained(linear, StateSpaceController(design, None, dt), scenario)
    peak = np.max(np.abs(free.u_cmd), axis=0) + 1e-3
    actuator = Actuator(-peak * rng.uniform(0.05, 0.5, m), peak * rng.uniform(0.05, 0.5, m))
    pairs: list[tuple[str, Controller, Controller]] = []
    M = rng.standard_normal((nc, m))
    for hold in ("mismatch", "applied"):
        pairs.append((f"observer ({hold})",
                      KothareController(design, *observer_lambdas(design, M), sample_time=dt,
                                        hold=hold),
                      StateSpaceController(design, M, dt, hold=hold)))
    if m == plant.n_outputs:
        gamma = float(rng.uniform(0.1, 5.0))
        pairs.append(("Hanus (mismatch) vs realizable reference",
                      KothareController(design, *hanus_lambdas(design), sample_time=dt),
                      _RealizableReference(design, 0.0, dt)))
        pairs.append(("cautious (mismatch) vs realizable reference",
                      KothareController(design, *cautious_lambdas(design, gamma), sample_time=dt),
                      _RealizableReference(design, gamma, dt)))
        pairs.append(("Hanus (applied) vs M = hanus_gain",
                      KothareController(design, *hanus_lambdas(design), sample_time=dt,
                                        hold="applied"),
                      StateSpaceController(design, hanus_gain(design).M, dt, hold="applied")))
        pairs.append(("cautious (applied) vs M = cautious_gain",
                      KothareController(design, *cautious_lambdas(design, gamma),
                                        sample_time=dt, hold="applied"),
                      StateSpaceController(design, cautious_gain(design, gamma).M, dt,
                                           hold="applied")))
    K1 = rng.standard_normal((nc, m))
    K2 = np.diag(rng.uniform(0.1, 1.0, m))
    pairs.append(("general (K1, K2)",
                  KothareController(design, *kothare_lambdas(design, K1, K2), sample_time=dt,
                                    actuator=actuator),
                  _KothareDirect(design, K1, K2, actuator, dt)))
    saturated = False
    for name, kothare, direct in pairs:
        a = simulate(linear, kothare, actuator, scenario)
        b = simulate(linear, direct, actuator, scenario)
        _close(a.u_cmd, b.u_cmd, f"{name}: u")
        _close(a.u_applied, b.u_applied, f"{name}: applied u")
        _close(a.y, b.y, f"{name}: y")
        saturated = saturated or bool(np.any(b.u_applied != b.u_cmd))
        tally.add(f"scheme: {name}")
    tally.add("saturated runs" if saturated else "unsaturated runs")


# -- invariant: the conformance battery ------------------------------------------------------
def _check_conformance(case: tuple[str, PlantCase, int, bool | None], tally: Tally,
                       battery: Callable[..., None]) -> None:
    kind, plant, seed, delta_input = case
    built = make_controller(kind, plant, seed, delta_input=delta_input)
    ctrl = built.controller
    rng = np.random.default_rng(seed + 3)
    r = rng.uniform(-2, 2, _reference_shape(ctrl))
    y = rng.uniform(-2, 2, ctrl.measurement_size)
    u_far = rng.uniform(built.actuator.u_min, built.actuator.u_max) if np.all(
        np.isfinite(built.actuator.u_min)) else rng.uniform(-1, 1, ctrl.input_size)
    battery(lambda: make_controller(kind, plant, seed, delta_input=delta_input).controller,
            r, y, u_far, steps=10,
            bumpless=built.bumpless, seed=seed % 1000)
    tally.add(f"controller: {kind}")


# -- bad input -------------------------------------------------------------------------------
class _Hang(Exception):
    """A call ran past its deadline."""


@contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    """Interrupt the enclosed call after ``seconds`` (main thread only; elsewhere no limit)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
            signal, "setitimer"):
        yield
        return

    def alarm(signum: int, frame: Any) -> None:
        raise _Hang(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class _Opaque:
    """An object of no expected type."""

    def __repr__(self) -> str:
        return "<object>"


_NAN = float("nan")
_INFINITY = float("inf")
# Malformed values per kind of argument: none of them is a valid value of that kind.
_BAD: dict[str, list[Any]] = {
    "matrix": ["abc", _Opaque(), {"a": 1}, [[1.0, 2.0], [3.0]], [[_NAN]], [[_INFINITY]],
               np.zeros((2, 2, 2)), [[1j]], [["a"]], [[None]]],
    "required": [None],
    "limit": ["abc", _Opaque(), {"a": 1}, [[1.0, 2.0], [3.0, 4.0]], [_NAN], _NAN,
              np.zeros((2, 2, 2)), [1j], ["a"]],
    "vector": ["abc", _Opaque(), {"a": 1}, [[1.0, 2.0], [3.0, 4.0]], [_NAN], [_INFINITY],
               np.zeros((2, 2, 2)), [1j], ["a"], [1.0, 2.0, 3.0, 4.0, 5.0]],
    "positive": [0.0, -1.0, -1e-300, _NAN, _INFINITY, -_INFINITY, "abc", [1.0, 2.0],
                 _Opaque(), 1j],
    "nonnegative": [-1.0, -1e-300, _NAN, _INFINITY, "abc", [1.0, 2.0], _Opaque(), 1j],
    "positive_or_inf": [0.0, -1.0, _NAN, -_INFINITY, "abc", [1.0, 2.0], _Opaque(), 1j],
    "finite": [_NAN, _INFINITY, -_INFINITY, "abc", [1.0, 2.0], _Opaque(), 1j],
    "real": [_NAN, "abc", [1.0, 2.0], _Opaque(), 1j],
    "integer": [-1, 1.5, "3", _NAN, _INFINITY, [2], _Opaque(), 1j],
    "callable": [1, "f", [], _Opaque()],
    "timebase": ["continuous", 0.1, _Opaque(), 1],
    "choice": ["sometimes", 3, _Opaque(), ""],
    "pairs": [5, "abc", [(1.0,)], [(0.0, 1.0), (1.0, [1.0, 2.0, 3.0])], [("a", 1.0)],
              [(_NAN, 1.0)], [(_INFINITY, 1.0)], [(0.0, "x")], [(0.0, None)],
              [(0.0, 1.0, 2.0)], _Opaque(), [5]],
    "object": ["abc", 1.0, _Opaque(), [1]],
    "names": [5, ["a", "b", "c", "d"], _Opaque()],
    "weight": [-1.0, _NAN, "abc", [[1.0, 2.0, 3.0]], np.zeros((2, 2, 2)), _Opaque(), 1j],
}


@dataclass(frozen=True, eq=False)
class _ConstructorSpec:
    """How to call a public constructor with valid arguments, and the kind of each argument."""

    name: str
    build: Callable[..., Any]
    valid: Callable[[], dict[str, Any]]
    kinds: dict[str, tuple[str, ...]]
    extra: dict[str, list[Any]] = field(default_factory=dict)
    exercise: Callable[[Any], None] | None = None
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)


def _exercise_scenario(scenario: Any) -> None:
    # what the simulator does with a scenario: every lazily validated part is evaluated
    times = np.arange(5) * 0.1
    scenario.reference_array(times)
    scenario.load_array(times, 1)
    scenario.impulse_array(20, 0.1, 2)
    scenario.noise_array(5, 1)
    scenario.initial_state_vector(2)
    if scenario.initial_input is not None:
        from constrained_control.core.validation import as_vector

        as_vector(scenario.initial_input, "scenario.initial_input", 1)


def _mpc_model() -> StateSpace:
    return StateSpace([[0.9]], [[0.1]], [[1.0]], None, Discrete(1.0))


def _constructor_specs() -> list[_ConstructorSpec]:
    from constrained_control.awbt.rst import RSTController
    from constrained_control.core.plant import NonlinearPlant
    from constrained_control.core.timebase import Continuous
    from constrained_control.sim.scenario import steps

    two_dof = {"F": [[0.0, 0.0], [0.0, -1.0]], "Gr": [[1.0], [-1.0]], "Gy": [[1.0], [-1.0]],
               "H": [[0.5, 1.0]], "Jr": [[2.0]], "Jy": [[3.0]], "timebase": Continuous()}
    pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
    settings = PID(gain=1.0, integral_time=2.0, sample_time=0.1)
    matrix, required = ("matrix",), ("matrix", "required")
    return [
        _ConstructorSpec(
            "Actuator", Actuator,
            lambda: {"lower": -1.0, "upper": 1.0, "rate_lower": None, "rate_upper": 2.0},
            {"lower": ("limit", "required"), "upper": ("limit", "required"),
             "rate_lower": ("limit",), "rate_upper": ("limit",), "size": ("integer",)},
            {"upper": [-5.0, [-5.0]], "rate_upper": [-1.0], "rate_lower": [1.0],
             "size": [0, -3, "two"], "lower": [2.0]}),
        _ConstructorSpec(
            "Polytope", Polytope, lambda: {"P": [[1.0, 0.0], [0.0, 1.0]], "q": [1.0, 1.0]},
            {"P": required, "q": ("limit", "required")}, {"q": [[1.0, 1.0, 1.0]]}),
        _ConstructorSpec(
            "StateSpace", StateSpace,
            lambda: {"A": [[-1.0, 0.0], [0.0, -2.0]], "B": [[1.0], [0.0]], "C": [[1.0, 1.0]],
                     "D": None, "timebase": Continuous()},
            {"A": required, "B": required, "C": required, "D": matrix,
             "timebase": ("timebase",)},
            {"A": [[[1.0, 2.0, 3.0]]], "B": [[[1.0], [0.0], [2.0]]], "C": [[[1.0, 1.0, 1.0]]],
             "D": [[[1.0, 2.0]]]}),
        _ConstructorSpec(
            "LinearPlant", LinearPlant,
            lambda: {"A": [[-1.0, 0.0], [0.0, -2.0]], "B": [[1.0], [0.0]], "C": [[1.0, 1.0]]},
            {"A": required, "B": required, "C": required, "D": matrix,
             "timebase": ("timebase",), "state_names": ("names",),
             "input_names": ("names",), "output_names": ("names",)},
            {"A": [[[1.0, 2.0, 3.0]]], "B": [[[1.0], [0.0], [2.0]]], "C": [[[1.0, 1.0, 1.0]]]}),
        _ConstructorSpec(
            "NonlinearPlant", NonlinearPlant,
            lambda: {"f": lambda t, x, u: -x + u, "h": lambda t, x: x, "n_states": 1,
                     "n_inputs": 1, "n_outputs": 1},
            {"f": ("callable", "required"), "h": ("callable", "required"),
             "n_states": ("integer", "required"), "n_inputs": ("integer", "required"),
             "n_outputs": ("integer", "required"), "timebase": ("timebase",),
             "substeps": ("integer",), "state_names": ("names",)},
            {"substeps": [0]}),
        _ConstructorSpec("Discrete", Discrete, lambda: {"sample_time": 0.1},
                         {"sample_time": ("positive", "required")}),
        _ConstructorSpec(
            "TwoDofController", TwoDofController, lambda: dict(two_dof),
            {key: required for key in ("F", "Gr", "Gy", "H", "Jr", "Jy")}
            | {"timebase": ("timebase",)},
            {"F": [[[0.0, 1.0, 2.0]]], "H": [[[1.0, 2.0, 3.0]]], "Gr": [[[1.0], [2.0], [3.0]]]}),
        _ConstructorSpec(
            "StateSpaceController", StateSpaceController,
            lambda: {"controller": pi, "anti_windup": [[0.25]], "sample_time": 0.1},
            {"controller": ("object", "required"), "anti_windup": matrix,
             "sample_time": ("positive", "required"), "method": ("choice",),
             "hold": ("choice",)},
            {"anti_windup": [[[1.0, 2.0]]]}),
        _ConstructorSpec(
            "KothareController", KothareController,
            lambda: {"controller": pi, "Lambda1": [[0.25]], "Lambda2": [[0.5]],
                     "sample_time": 0.1, "actuator": Actuator(-1.0, 1.0)},
            {"controller": ("object", "required"), "Lambda1": matrix, "Lambda2": matrix,
             "sample_time": ("positive", "required"), "method": ("choice",),
             "hold": ("choice",), "actuator": ("object", "required")},
            {"Lambda2": [[[-1.0]]], "actuator": [Actuator([-1.0, -1.0], [1.0, 1.0])]}),
        _ConstructorSpec(
            "Scenario", Scenario,
            lambda: {"duration": 1.0, "reference": 1.0, "loads": [(0.5, [0.1])],
                     "impulses": [(0.5, [0.0, 0.1])], "initial_state": [0.0, 0.0]},
            {"duration": ("positive", "required"), "reference": ("limit",),
             "loads": ("pairs",), "impulses": ("pairs",), "noise": ("object",),
             "initial_state": ("vector",), "initial_input": ("vector",)},
            {"reference": [lambda t: "x", [[1.0, 2.0], [3.0]]],
             "impulses": [[(0.5, [0.0, 0.1, 0.2])]], "loads": [[(0.5, [0.1, 0.2])]]},
            _exercise_scenario),
        _ConstructorSpec("steps", steps, lambda: {"changes": [(0.0, 1.0), (1.0, 2.0)]},
                         {"changes": ("pairs", "required")},
                         {"changes": [[], [(1.0, 1.0), (0.0, 1.0)]]}),
        _ConstructorSpec(
            "PID", PID, lambda: {"gain": 1.0, "integral_time": 2.0, "sample_time": 0.1},
            {"gain": ("finite", "required"), "integral_time": ("positive_or_inf",),
             "derivative_time": ("nonnegative",), "derivative_filter": ("positive_or_inf",),
             "setpoint_weight": ("finite",), "derivative_weight": ("finite",),
             "sample_time": ("positive", "required")},
            {"gain": [0.0]}),
        _ConstructorSpec(
            "BackCalculationPID", BackCalculationPID,
            lambda: {"settings": settings, "tracking_time": 1.0},
            {"settings": ("object", "required"), "tracking_time": ("positive_or_inf",)},
            {"tracking_time": [0.01]}),
        _ConstructorSpec(
            "StopIntegrationPID", StopIntegrationPID,
            lambda: {"settings": settings, "actuator": Actuator(-1.0, 1.0)},
            {"settings": ("object", "required"), "actuator": ("object", "required")},
            {"actuator": [Actuator([-1.0, -1.0], [1.0, 1.0])]}),
        _ConstructorSpec(
            "ConditionalIntegrationPID", ConditionalIntegrationPID,
            lambda: {"settings": settings, "actuator": Actuator(-1.0, 1.0), "hysteresis": 0.1},
            {"settings": ("object", "required"), "actuator": ("object", "required"),
             "hysteresis": ("nonnegative",)}),
        _ConstructorSpec(
            "MPCProblem", MPCProblem,
            lambda: {"model": _mpc_model(), "horizon": 5, "move_weight": 0.1,
                     "actuator": Actuator(-1.0, 1.0, rate_upper=0.5)},
            {"model": ("object", "required"), "horizon": ("integer", "required"),
             "control_horizon": ("integer",), "first": ("integer",),
             "sample_time": ("positive",), "output_weight": ("weight",),
             "move_weight": ("weight",), "input_weight": ("weight",),
             "integral_weight": ("weight",), "actuator": ("object",),
             "constraints": ("object",)},
            {"horizon": [0], "control_horizon": [9], "first": [0, 9], "sample_time": [0.5],
             "actuator": [Actuator([-1.0, -1.0], [1.0, 1.0])],
             "constraints": [[OutputLimits(lower=[_NAN])], [OutputLimits(matrix=[[1.0, 2.0]])],
                             [OutputLimits(lower=[1.0, 2.0])], [5]],
             "model": [StateSpace([[-1.0]], [[1.0]], [[1.0]])]},
            aliases={"constraints": ("lower", "matrix")}),
        _ConstructorSpec(
            "PredictiveController", PredictiveController,
            lambda: {"problem": MPCProblem(_mpc_model(), 5, move_weight=0.1,
                                           actuator=Actuator(-1.0, 1.0))},
            {"problem": ("object", "required"), "solver": ("choice",),
             "observer_gain": ("matrix",), "observer_poles": ("vector",),
             "process_noise": ("weight",), "measurement_noise": ("weight",)},
            {"solver": [lambda qp: 1], "observer_gain": [[[1.0, 2.0]]],
             "observer_poles": [[0.1, 0.2]]}),
        _ConstructorSpec(
            "GainSchedulingController", GainSchedulingController,
            lambda: {"gain": [1.0, 1.5], "actuator": Actuator(-1.0, 1.0)},
            {"gain": ("vector", "required"), "actuator": ("object", "required"),
             "coefficients": ("vector",), "scaling": ("choice",),
             "scheduling_gain": ("nonnegative",), "recovery_time": ("positive",),
             "deadband": ("nonnegative",), "sample_time": ("positive",)},
            {"gain": [[-1.0, 1.0], []], "actuator": [Actuator([-1.0, -1.0], [1.0, 1.0])]}),
        _ConstructorSpec(
            "wheel_velocity_polytope", wheel_velocity_polytope,
            lambda: {"wheel_base": 0.5, "wheel_min": -0.2, "wheel_max": 0.3},
            {"wheel_base": ("positive", "required"), "wheel_min": ("real", "required"),
             "wheel_max": ("real", "required"), "angular_max": ("real",),
             "forward_max": ("real",)},
            {"wheel_min": [0.1], "wheel_max": [-0.1], "angular_max": [-1.0]}),
        _ConstructorSpec(
            "RSTController", RSTController,
            lambda: {"R": [1.0, -1.0], "S": [0.5, -0.3], "T": [0.2, 0.0],
                     "observer": [1.0, -0.5], "timebase": Discrete(1.0)},
            {"R": ("vector", "required"), "S": ("vector", "required"),
             "T": ("vector", "required"), "observer": ("vector",), "timebase": ("timebase",)},
            {"R": [[0.0, 1.0]], "observer": [[1.0, -0.5, 0.1, 0.2]]}),
    ]


def _bad_values(spec: _ConstructorSpec, argument: str) -> list[Any]:
    values: list[Any] = []
    for kind in spec.kinds[argument]:
        values.extend(_BAD[kind])
    values.extend(spec.extra.get(argument, []))
    return values


def _junk() -> Any:
    from hypothesis import strategies as st

    leaves = (st.none() | st.booleans() | st.integers(-100, 100) | st.floats()
              | st.complex_numbers(max_magnitude=1e3) | st.text(max_size=4))
    arrays = st.builds(lambda shape, value: np.full(shape, value),
                       st.lists(st.integers(0, 3), min_size=0, max_size=3).map(tuple),
                       st.floats())
    return st.recursive(leaves | arrays, lambda children: (
        st.lists(children, max_size=4) | st.tuples(children, children)
        | st.dictionaries(st.text(max_size=2), children, max_size=2)), max_leaves=8)


def _malformed_cases(specs: list[_ConstructorSpec]) -> Any:
    from hypothesis import strategies as st

    table = [("malformed", spec.name, argument, i) for spec in specs for argument in spec.kinds
             for i in range(len(_bad_values(spec, argument)))]
    arguments = [(spec.name, argument) for spec in specs for argument in spec.kinds]
    random_values = st.tuples(st.just("random"), st.sampled_from(arguments), _junk()).map(
        lambda c: (c[0], c[1][0], c[1][1], c[2]))
    return st.one_of(st.sampled_from(table), random_values)


def _site(exc: BaseException) -> str:
    """``module.py:line`` of the deepest library frame that raised ``exc``."""
    import traceback

    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if "constrained_control" in f.filename and not f.filename.endswith("reliability.py")]
    if not frames:
        return "outside the library"
    frame = frames[-1]
    return f"{frame.filename.split('constrained_control/')[-1]}:{frame.lineno}"


def _label(name: str, argument: str, value: Any) -> str:
    text = " ".join(repr(value).split())
    return f"{name}({argument}={text[:120]})"


def _names_argument(message: str, argument: str, aliases: tuple[str, ...] = ()) -> bool:
    # the argument, or the field of a nested argument (an OutputLimits inside constraints)
    return any(name in message for name in (argument, *aliases))


def fuzz_constructors(examples: int, seed: int, deadline: float = 5.0) -> dict[str, Any]:
    """Feed malformed and random arguments to the public constructors; classify every outcome.

    Half of the examples (in expectation) replace one argument of a valid call by a value that
    is malformed for its kind (a string for a matrix, NaN for a sample time, a ragged list, an
    unstable gain, ...): the call must end in a library error (``ValueError``/``TypeError``
    subclass of :mod:`constrained_control.core.errors`) whose message names the argument.
    The other half put a random value (nested lists, dicts, NaN, complex numbers, strings,
    arrays of any shape) there: it may be valid, but if it is not, the error must again be a
    library error. Every call runs under a ``deadline`` (seconds).

    Returns
    -------
    dict
        ``tried`` (malformed inputs), ``clear`` (library error naming the argument),
        ``names_other`` (library error naming another argument: list), ``accepted`` (no error:
        list), ``failures`` (another exception type or a hang: list), ``per_constructor``,
        ``distinct`` and ``combinations`` (malformed values known), and ``random``: the same
        counts for the random values (``tried``, ``rejected``, ``accepted``, ``failures``).
    """
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed

    specs = _constructor_specs()
    by_name = {spec.name: spec for spec in specs}
    outcome: dict[str, Any] = {"tried": 0, "clear": 0, "names_other": [], "accepted": [],
                               "failures": [], "per_constructor": {},
                               "random": {"tried": 0, "rejected": 0, "accepted": 0,
                                          "failures": []}}
    seen: set[tuple[str, str, int]] = set()
    sites: dict[str, int] = {}

    def attempt(spec: _ConstructorSpec, argument: str, bad: Any) -> tuple[str, str]:
        verdict, message, site = _attempt(spec, argument, bad)
        if verdict == "failure":
            key = f"{spec.name}: {site}"
            sites[key] = sites.get(key, 0) + 1
        return verdict, message

    def _attempt(spec: _ConstructorSpec, argument: str, bad: Any) -> tuple[str, str, str]:
        kwargs = spec.valid()
        kwargs[argument] = bad
        try:
            with _deadline(deadline):
                built = spec.build(**kwargs)
                if spec.exercise is not None:
                    spec.exercise(built)
        except _Hang:
            return "failure", f"hang (> {deadline} s)", "hang"
        except ConstrainedControlError as exc:
            named = isinstance(exc, ValueError | TypeError) and _names_argument(
                str(exc), argument, spec.aliases.get(argument, ()))
            return ("clear" if named else "names_other"), f"{type(exc).__name__}: {exc}", ""
        except Exception as exc:
            site = _site(exc)
            return "failure", f"{type(exc).__name__} at {site}: {exc}", site
        return "accepted", "", ""

    @fixed_seed(seed)
    @settings(max_examples=examples, database=None, deadline=None, phases=(Phase.generate,),
              suppress_health_check=list(HealthCheck))
    @given(_malformed_cases(specs))
    def prop(case: tuple[str, str, str, Any]) -> None:
        source, name, argument, value = case
        spec = by_name[name]
        bad = _bad_values(spec, argument)[value] if source == "malformed" else value
        label = _label(name, argument, bad)
        verdict, message = attempt(spec, argument, bad)
        if source == "random":
            entry = outcome["random"]
            entry["tried"] += 1
            if verdict == "failure":
                note = f"{label} -> {message}"[:400]
                if note not in entry["failures"]:
                    entry["failures"].append(note)
            else:
                entry["rejected" if verdict != "accepted" else "accepted"] += 1
            return
        outcome["tried"] += 1
        seen.add((name, argument, value))
        counts = outcome["per_constructor"].setdefault(name, {"tried": 0, "clear": 0})
        counts["tried"] += 1
        if verdict == "clear":
            outcome["clear"] += 1
            counts["clear"] += 1
            return
        key = {"names_other": "names_other", "accepted": "accepted"}.get(verdict, "failures")
        note = label if verdict == "accepted" else f"{label} -> {message}"[:400]
        if note not in outcome[key]:
            outcome[key].append(note)

    prop()
    outcome["failure_sites"] = dict(sorted(sites.items()))  # failing calls per raising line
    outcome["distinct"] = len(seen)
    outcome["combinations"] = sum(len(_bad_values(spec, a)) for spec in specs for a in spec.kinds)
    return outcome


# -- bad input: scenario and sweep files --------------------------------------------------------
def _toml_string(text: str) -> str:
    import json

    # JSON escapes are TOML basic-string escapes; DEL is not allowed raw in TOML
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value: Any) -> str:
    import datetime

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_string(str(k))} = {_toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def to_toml(document: dict[str, Any]) -> str:
    """A TOML text of ``document`` (every table inline), read back equal by ``tomllib``.

    Examples
    --------
    >>> import tomllib
    >>> doc = {"plant": {"num": [1.0], "den": [1.0, 2.0]}, "title": "x"}
    >>> tomllib.loads(to_toml(doc)) == doc
    True
    """
    return "".join(f"{_toml_string(str(k))} = {_toml_value(v)}\n" for k, v in document.items())


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


def _mutate(document: dict[str, Any], path: tuple[Any, ...], action: str, value: Any
            ) -> dict[str, Any]:
    import copy

    doc = copy.deepcopy(document)
    parent: Any = doc
    for key in path[:-1]:
        parent = parent[key]
    last = path[-1] if path else None
    if action == "delete" and path:
        del parent[last]
    elif action == "replace" and path:
        parent[last] = value
    else:  # "add": an unknown key next to the target
        target = parent[last] if path and isinstance(parent[last], dict) else (
            parent if isinstance(parent, dict) else doc)
        target["unexpected_key"] = value
    return doc


def _toml_junk() -> Any:
    import datetime

    from hypothesis import strategies as st

    leaves = (st.booleans() | st.integers(-10**18, 10**18) | st.floats()
              | st.text(max_size=6) | st.just(datetime.date(2000, 1, 1))
              | st.sampled_from([0, -1, 0.0, -1.0, 1e300, "", "pid", "mpc", "gaussian"]))
    return st.recursive(leaves, lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(st.text(max_size=4), children, max_size=3)), max_leaves=6)


def fuzz_config_files(examples: int, seed: int, scenario_files: Sequence[str | Path],
                      sweep_files: Sequence[str | Path] = (), deadline: float = 10.0
                      ) -> dict[str, Any]:
    """Mutate scenario and sweep files; every bad file must give one clear ``ConfigError``.

    Each example takes one of the given files (TOML), and deletes a key, replaces a value by
    a random TOML value (strings, huge integers, NaN, inf, dates, nested arrays and tables),
    adds an unknown key, truncates the text or inserts random bytes. The file is then read the
    way the command line reads it (``load_scenario``; ``load_sweep`` and ``plan`` for a sweep
    file, with the sweep's base file next to it). The outcome must be a loop (the mutation
    was valid) or a :class:`~constrained_control.config.errors.ConfigError` whose message is
    one line ``FILE: KEY: expected ...`` (what ``constrained-control`` prints before exiting
    with status 2); any other exception, a multi-line message or a call longer than
    ``deadline`` seconds is a failure.

    Returns
    -------
    dict
        ``tried``, ``valid`` (mutations that were still a valid file), ``clear`` (one-line
        ConfigError naming the file), ``unclear`` (ConfigError, but not in that form: list),
        ``failures`` (another exception or a hang: list), ``per_file`` counts.
    """
    import shutil
    import tempfile
    import tomllib

    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed
    from hypothesis import strategies as st

    from constrained_control.config import ConfigError, load_scenario
    from constrained_control.sweep import load_sweep, plan

    files = [(Path(f), "scenario") for f in scenario_files] + [
        (Path(f), "sweep") for f in sweep_files]
    documents = [tomllib.loads(path.read_text(encoding="utf-8")) for path, _ in files]
    outcome: dict[str, Any] = {"tried": 0, "valid": 0, "clear": 0, "unclear": [],
                               "failures": [], "per_file": {}}
    folder = Path(tempfile.mkdtemp(prefix="cc-config-fuzz-"))

    def read(target: Path, kind: str) -> None:
        if kind == "scenario":
            load_scenario(target)
        else:
            plan(load_sweep(target), target)

    @fixed_seed(seed)
    @settings(max_examples=examples, database=None, deadline=None, phases=(Phase.generate,),
              suppress_health_check=list(HealthCheck))
    @given(st.integers(0, len(files) - 1), st.sampled_from(
        ["delete", "replace", "replace", "add", "truncate", "garbage"]),
        st.integers(0, 10**6), _toml_junk(), st.binary(min_size=1, max_size=8))
    def prop(index: int, action: str, where: int, value: Any, noise: bytes) -> None:
        source, kind = files[index]
        document = documents[index]
        case = folder / f"case{outcome['tried']}"
        case.mkdir()
        for sibling in source.parent.glob("*.toml"):  # a sweep's base file next to it
            shutil.copy(sibling, case / sibling.name)
        target = case / source.name
        paths = _paths(document)
        path = paths[where % len(paths)] if paths else ()
        if action in ("truncate", "garbage"):
            data = to_toml(document).encode("utf-8")
            cut = where % max(1, len(data))
            data = data[:cut] if action == "truncate" else data[:cut] + noise + data[cut:]
            target.write_bytes(data)
            label = f"{source.name}: {action} at byte {cut}"
        else:
            target.write_text(to_toml(_mutate(document, path, action, value)),
                              encoding="utf-8")
            key = ".".join(str(p) for p in path)
            label = f"{source.name}: {action} {key}" + (
                f" = {' '.join(repr(value).split())[:80]}" if action != "delete" else "")
        outcome["tried"] += 1
        counts = outcome["per_file"].setdefault(source.name, {"tried": 0, "clear": 0,
                                                              "valid": 0})
        counts["tried"] += 1
        try:
            with _deadline(deadline):
                read(target, kind)
        except _Hang:
            outcome["failures"].append(f"{label} -> hang (> {deadline} s)")
            return
        except ConfigError as exc:
            message = str(exc)
            if "\n" not in message and message.startswith(f"{target}: ") and (
                    "expected" in message):
                outcome["clear"] += 1
                counts["clear"] += 1
            else:
                outcome["unclear"].append(f"{label} -> {message[:300]!r}")
            return
        except Exception as exc:
            outcome["failures"].append(
                f"{label} -> {type(exc).__name__} at {_site(exc)}: {str(exc)[:200]}")
            return
        finally:
            shutil.rmtree(case, ignore_errors=True)
        outcome["valid"] += 1
        counts["valid"] += 1

    try:
        prop()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return outcome


def _plan(battery: Callable[..., None] | None
          ) -> dict[str, tuple[Callable[[Any, Tally], None], Callable[..., Any]]]:
    plan: dict[str, tuple[Callable[[Any, Tally], None], Callable[..., Any]]] = {
        "mpc_limits": (_check_mpc_limits, _mpc_cases),
        "no_exception": (_check_no_exception, _controller_cases),
        "actuator": (_check_actuator, _actuator_cases),
        "velocity_scaling": (_check_velocity, _velocity_cases),
        "gain_scheduling": (_check_scheduling, _scheduling_cases),
        "awbt_inactive": (_check_awbt_inactive, _awbt_cases),
        "kothare_forms": (_check_kothare_forms, _awbt_cases),
    }
    if battery is not None:
        chosen = battery
        plan["conformance"] = (
            lambda case, tally: _check_conformance(case, tally, chosen), _controller_cases)
    return plan


def run_invariant(name: str, examples: int, seed: int, *,
                  battery: Callable[..., None] | None = None, **options: Any) -> Tally:
    """Run one invariant of :data:`INVARIANTS` on ``examples`` Hypothesis examples.

    Parameters
    ----------
    name : str
        The invariant.
    examples : int
        Hypothesis ``max_examples``.
    seed : int
        Hypothesis seed.
    battery : callable, optional
        The conformance battery (required for ``"conformance"``).
    **options
        Narrow the strategy: ``solvers``, ``delta_inputs`` (``mpc_limits``); ``kinds``,
        ``delta_input`` (``no_exception``, ``conformance``).

    Returns
    -------
    Tally
        Examples tried, failures and sub-counts.

    Examples
    --------
    >>> run_invariant("actuator", 3, seed=0).examples
    3
    """
    plan = _plan(battery)
    if name not in plan:
        raise ValueError(f"name: expected one of {sorted(plan)} (conformance needs battery)")
    check, strategy = plan[name]
    tally = Tally()
    with np.errstate(all="ignore"):
        _run_property(check, strategy(**options), examples, seed, tally)
    return tally


def _parts(name: str) -> list[dict[str, Any]]:
    """How an invariant is split so that each solver or controller class gets examples.

    The predictive controller's positional form (``delta_input=False``) is its own part: a
    failure there must not hide the other parts' examples.
    """
    if name == "mpc_limits":
        return [{"solvers": [solver], "delta_inputs": [delta]}
                for solver in sorted(_SOLVERS) for delta in (True, False)]
    if name in ("no_exception", "conformance"):
        parts: list[dict[str, Any]] = [{"kinds": [kind], "delta_input": True}
                                       for kind in controller_kinds()]
        return [*parts, {"kinds": ["PredictiveController"], "delta_input": False}]
    return [{}]


def _merge(total: Tally, part: Tally, options: dict[str, Any]) -> None:
    total.examples += part.examples
    label = ", ".join(f"{k}={v[0] if isinstance(v, list) else v}" for k, v in options.items())
    total.failures.extend(f"[{label}] {failure}" for failure in part.failures)
    for key, value in part.counts.items():
        total.add(key, value)


def run_reliability(examples: int = 50, seed: int = 0, *,
                    battery: Callable[..., None] | None = None,
                    only: Sequence[str] | None = None,
                    malformed: int | None = None,
                    config_files: tuple[Sequence[str | Path], Sequence[str | Path]] | None = None,
                    ) -> dict[str, Any]:
    """Run the invariant checks and the constructor fuzzing; return the counts.

    Parameters
    ----------
    examples : int
        Hypothesis examples per invariant.
    seed : int
        Seed of every Hypothesis run (the whole result is reproducible from it).
    battery : callable, optional
        The conformance battery ``check_controller(make, r, y, u_far, steps, bumpless, seed)``
        (``tests/conformance/battery.py``); without it the ``conformance`` invariant is not run.
    only : sequence of str, optional
        Run these invariants only (names of :data:`INVARIANTS`, plus ``"malformed"``).
    malformed : int, optional
        Constructor calls to try (malformed and random values); default ``50 * examples``.
    config_files : (scenario files, sweep files), optional
        Valid files to mutate for :func:`fuzz_config_files` (``10 * examples`` mutations);
        without them the file parsers are not fuzzed.

    Returns
    -------
    dict
        ``invariants``: per invariant ``examples``, ``failures`` (messages) and ``counts``;
        ``malformed_inputs``: ``tried``, ``clear``, ``accepted``, ``failures``, per constructor;
        ``faults_injected``: per kind and ``total``; ``results_lost``; ``seed``; ``examples``;
        ``not_covered``: what this run does not exercise.
    """
    everything = {*INVARIANTS, "malformed", "config_files"}
    selected = everything if only is None else set(only)
    unknown = selected - everything
    if unknown:
        raise ValueError(f"only: unknown invariants {sorted(unknown)}")
    tallies: dict[str, Tally] = {}
    for name in _plan(battery):
        if name in selected:
            tallies[name] = Tally()
            for options in _parts(name):
                # the per-part count keeps every solver / controller class in the run
                count = examples if not options else max(2, examples // 4)
                part = run_invariant(name, count, seed, battery=battery, **options)
                _merge(tallies[name], part, options)
    faults: dict[str, int] = {}
    lost = 0
    nonfinite: dict[str, int] = {}
    for tally in tallies.values():
        for key, value in tally.counts.items():
            if key.startswith("fault: "):
                faults[key[7:]] = faults.get(key[7:], 0) + value
            if key == "results lost":
                lost += value
            if key.startswith("nonfinite: "):
                nonfinite[key[11:]] = nonfinite.get(key[11:], 0) + value
    not_covered = [
        "Dask worker kills, sweep resumption and atomic reports (tested by the sweep "
        "package's own tests)",
        f"{', '.join(NOT_VECTOR_REFERENCE)} (their references are paths and plans; they run "
        "the battery in their own tests)",
    ]
    if battery is None and "conformance" in selected:
        not_covered.append("conformance: no battery given")
    result: dict[str, Any] = {
        "seed": seed,
        "examples": examples,
        "invariants": {name: tally.as_dict() for name, tally in tallies.items()},
        "faults_injected": {**dict(sorted(faults.items())), "total": sum(faults.values())},
        "results_lost": lost,
        "nonfinite_behaviour": dict(sorted(nonfinite.items())),
        "not_covered": not_covered,
    }
    if "malformed" in selected:
        with np.errstate(all="ignore"):
            result["malformed_inputs"] = fuzz_constructors(
                50 * examples if malformed is None else malformed, seed)
    if "config_files" in selected:
        if config_files is None:
            not_covered.append("scenario and sweep file parsers: no files given")
        else:
            with np.errstate(all="ignore"):
                result["config_files"] = fuzz_config_files(
                    10 * examples, seed, config_files[0], config_files[1])
    return result
