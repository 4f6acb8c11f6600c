"""Section 2.6.3: constrained predictive control of the double tank (Figs 2.27-2.28).

The predictive controller of (2.199): ``N2 = 50``, ``N1 = 1``, ``Nu = 49``, ``lambda = 2.25``,
Delta-u formulation, the state augmented with the integral state
``z(k+1) = z(k) + r(k) - y(k)``, input in ``[0, 1]`` and a full ``0 -> 1`` change in at least
3 s. It is compared with the AWBT-compensated pole-placement controller of Section 2.6.2
(:mod:`~constrained_control.studies.double_tank_pole_placement`), both through the same
magnitude- and rate-limited actuator, on the 750 s experiment (unit step, ``x2 += 0.5`` at
250 s, load ``-0.65`` after the actuator at 500 s). Fig 2.28 adds the overshoot constraint
(2.132) with ``k1 = 1`` and reference preview.

Reconstructions (the thesis text lost them; DETAILS.md section 1.8):

* sample time ``Ts = 1 s`` (1.8a): the rate limit is ``1/3`` per second, i.e. ``|Delta u| <= 1/3``
  per sample;
* the integral state enters the criterion as ``q_z z^2`` with ``q_z = 1e-3`` (1.8b). We
  confirm the choice: on the unconstrained full experiment ``q_z = 1e-3`` minimizes the mean
  absolute difference to the unconstrained pole-placement loop over the grid
  ``{0, 2e-5, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4, 1e-3, 2e-3, 4e-3, 1e-2, 3e-2}`` ("similar
  performance to the pole placement controller", L1826-1828);
* the estimator is a current observer with both poles at ``exp(-0.2549 Ts)``, the observer
  poles of the pole-placement design (DETAILS 1.7);
* the actuator of Fig 2.27 is a rate limiter followed by the magnitude saturation (1.8c): the
  limiter's output may leave ``[0, 1]`` and must return at the limited rate before the plant
  input moves; the AWBT loop is fed back the magnitude-saturated command only ("AWBT feedback
  does not compensate for rate saturation", L1832). The other order (saturation, then rate
  limit, which is what :class:`~constrained_control.core.actuator.Actuator` models) is
  tabulated beside it: there the rate limit barely changes the AWBT loops. The AWBT design
  shown in Fig 2.27 is Mc (1.7 reconstruction); all designs are tabulated;
* Fig 2.28's reference is lost: we use ``r = 0.5`` from 0 s and ``r = 1`` from 250 s. A downward
  step is not used: the tank drains too slowly for ``y <= r`` to stay feasible inside the 50 s
  preview (the controller would then soften the constraint, see ``docs/infeasibility.md``).

An alternative reconstruction is tabulated beside it: the same criterion without ``z`` but
with an integrating input-disturbance state in the model (offset-free MPC); it is what makes
the thesis's qualitative claims hold in our runs (see the notes of the result).

Examples
--------
>>> from constrained_control.studies.double_tank_mpc import problem
>>> p = problem()
>>> p.horizon, p.control_horizon, p.first, p.sample_time
(50, 49, 1, 1.0)
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.awbt.saturation_model import ModelledSaturationFeedback
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import InvalidArgumentError
from constrained_control.core.plant import InputSaturatedPlant, Plant
from constrained_control.core.timebase import Discrete
from constrained_control.lti.statespace import StateSpace, discretize
from constrained_control.mpc.constraints import ReferenceShaping
from constrained_control.mpc.controller import PredictiveController
from constrained_control.mpc.problem import MPCProblem
from constrained_control.sim.metrics import overshoot, performance_index
from constrained_control.sim.scenario import Scenario, steps
from constrained_control.sim.simulator import simulate, simulate_unconstrained
from constrained_control.sim.trajectory import Trajectory
from constrained_control.studies import double_tank as tank
from constrained_control.studies import double_tank_pole_placement as pole_placement
from constrained_control.studies.base import StudyResult, Table

SAMPLE_TIME = 1.0  # DETAILS 1.8(a) reconstruction
HORIZON, FIRST, CONTROL_HORIZON = 50, 1, 49  # L1825-1826
MOVE_WEIGHT = 2.25  # lambda, L1825-1826
INTEGRAL_WEIGHT = 1e-3  # q_z, DETAILS 1.8(b) reconstruction (confirmed by the fit above)
FULL_CHANGE_TIME = 3.0  # "full speed change from 0 to 1 takes minimum 3 seconds" (L1836)
OBSERVER_POLE = -0.2549  # the pole-placement observer poles (DETAILS 1.7)
PERIOD = 250.0  # the 750 s experiment of Fig 2.27
AWBT_DESIGN = "Mc"  # the design drawn in Fig 2.27 (DETAILS 1.8c guess)
FIG_2_28_REFERENCE = [(0.0, 0.5), (250.0, 1.0)]  # reconstruction (the thesis's is lost)


def actuator(rate: bool = True) -> Actuator:
    """The pump ``u in [0, 1]``, with the rate limit ``|du/dt| <= 1/3`` per second if ``rate``."""
    if rate:
        return Actuator(0.0, 1.0, rate_lower=-1 / FULL_CHANGE_TIME, rate_upper=1 / FULL_CHANGE_TIME)
    return Actuator(0.0, 1.0)


def model() -> StateSpace:
    """The double tank (2.180)-(2.181) discretized (ZOH) at ``Ts``."""
    return discretize(tank.plant().system, SAMPLE_TIME)


def problem(
    limits: Actuator | None = None,
    preview: bool = False,
    constraints: Any = (),
    integral_weight: float = INTEGRAL_WEIGHT,
) -> MPCProblem:
    """The criterion (2.199) with the integral state, and the given limits."""
    return MPCProblem(
        model(), HORIZON, CONTROL_HORIZON, FIRST, output_weight=1.0, move_weight=MOVE_WEIGHT,
        integral=True, integral_weight=integral_weight, delta_input=True,
        actuator=actuator() if limits is None else limits, constraints=constraints,
        preview=preview,
    )


def controller(limits: Actuator | None = None, **kwargs: Any) -> PredictiveController:
    """The predictive controller of Fig 2.27 (or of Fig 2.28 with ``constraints``/``preview``)."""
    poles = np.exp(np.full(2, OBSERVER_POLE * SAMPLE_TIME))
    return PredictiveController(problem(limits, **kwargs), observer_poles=poles)


def disturbance_model_controller(limits: Actuator | None = None) -> PredictiveController:
    """The alternative reconstruction: no ``z``; an integrating input disturbance is estimated.

    Model ``x(k+1) = A x + B (u + d)``, ``d(k+1) = d(k)``, ``y = C x``; the observer places all
    three poles at ``exp(-0.2549 Ts)``.
    """
    base = model()
    A = np.block([[base.A, base.B], [np.zeros((1, 2)), np.eye(1)]])
    B = np.vstack([base.B, np.zeros((1, 1))])
    C = np.hstack([base.C, np.zeros((1, 1))])
    augmented = StateSpace(A, B, C, None, Discrete(SAMPLE_TIME))
    mpc = MPCProblem(augmented, HORIZON, CONTROL_HORIZON, FIRST, output_weight=1.0,
                     move_weight=MOVE_WEIGHT, actuator=actuator() if limits is None else limits)
    return PredictiveController(mpc, observer_poles=np.exp(np.full(3, OBSERVER_POLE * SAMPLE_TIME)))


def closed_loop_poles(integral_weight: float = INTEGRAL_WEIGHT) -> np.ndarray:
    """Continuous-equivalent poles ``log(eig)/Ts`` of the unconstrained MPC with exact state."""
    mpc = problem(integral_weight=integral_weight).unconstrained()
    aug = mpc.augmented
    gain = mpc.unconstrained_gain[: aug.n_inputs, : aug.n_states]
    eig = np.linalg.eigvals(aug.A + aug.B @ gain).astype(complex)
    return np.sort_complex(np.log(eig) / SAMPLE_TIME)


COMMON = "unconstrained pole placement"  # the loop of the second index column
MAGNITUDE, RATE_FIRST, SATURATION_FIRST = (
    "magnitude", "rate limiter, then saturation", "saturation, then rate limit")


def actuator_chain(
    label: str, experiment: Scenario
) -> tuple[Plant, Actuator, Scenario]:
    """Plant, simulator actuator and scenario for one actuator model of Fig 2.27.

    * ``"magnitude"``: ``u in [0, 1]`` only;
    * ``"saturation, then rate limit"``: :class:`Actuator` with both limits — the applied input
      never leaves ``[0, 1]``, so the rate limit delays a reversal by at most 3 s;
    * ``"rate limiter, then saturation"`` (our reading of Fig 2.27, DETAILS 1.8(c)): the rate
      limiter acts on the command and its output may leave ``[0, 1]``; the saturation follows
      (:class:`~constrained_control.core.plant.InputSaturatedPlant`), and the load of the
      experiment acts behind it, as in every other run.

    Examples
    --------
    >>> from constrained_control.studies import double_tank as tank
    >>> plant, limiter, scenario = actuator_chain(RATE_FIRST, tank.full_experiment(period=250.0))
    >>> limiter.u_max, limiter.du_max, scenario.loads  # the load moved behind the saturation
    (array([inf]), array([0.33333333]), [])
    >>> plant.step(np.zeros(2), np.array([5.0]), 1.0, 600.0).round(4)  # sat(5) - 0.65
    array([0.0174, 0.0001])
    """
    both = actuator(rate=True)
    if label == MAGNITUDE:
        return tank.plant(), actuator(rate=False), experiment
    if label == SATURATION_FIRST:
        return tank.plant(), both, experiment
    if label != RATE_FIRST:
        raise InvalidArgumentError(
            "label", f"one of {[MAGNITUDE, RATE_FIRST, SATURATION_FIRST]}", label)
    limiter = Actuator(-np.inf, np.inf, rate_lower=both.du_min, rate_upper=both.du_max)
    loads = experiment.loads
    if callable(loads):
        raise InvalidArgumentError("experiment", "a scenario with step loads", loads)
    behind = steps([(0.0, np.zeros(1)), *loads]) if loads else None
    plant = InputSaturatedPlant(tank.plant(), actuator(rate=False), load=behind)
    return plant, limiter, replace(experiment, loads=[])


def _metrics(run: Trajectory, twin: Trajectory, common: Trajectory) -> dict[str, float]:
    y = run.y[:, 0]
    reference = run.t < PERIOD
    own = performance_index(y, twin.y[:, 0], run.t)
    return {
        "overshoot (%)": 100 * overshoot(y[reference], final=1.0, initial=0.0),
        "index (2.190)": own,
        "index vs unconstrained pole placement": own if twin is common else performance_index(
            y, np.interp(run.t, common.t, common.y[:, 0]), run.t),
        "peak output": float(np.max(y[reference])),
    }


def _mpc_runs(
    name: str, build: Any, chains: tuple[str, ...], experiment: Scenario, common: Trajectory
) -> tuple[dict[tuple[str, str], dict[str, float]], dict[str, Trajectory], Trajectory]:
    """One predictive controller under each actuator model: rows, runs and its twin."""
    twin = simulate_unconstrained(tank.plant(), build(), experiment, record_info=False)
    rows, runs = {}, {}
    for label in chains:
        plant, limits, scenario = actuator_chain(label, experiment)
        ctrl = build(actuator(rate=False) if label == MAGNITUDE else actuator(rate=True))
        run = simulate(plant, ctrl, limits, scenario, record_info=False)
        rows[(name, label)] = _metrics(run, twin, common)
        runs[f"{name} {label}"] = run
    return rows, runs, twin


def _common_loop(unconstrained: Any, experiment: Scenario) -> Trajectory:
    """The unconstrained pole-placement loop every index can be taken against."""
    return simulate_unconstrained(tank.plant(), unconstrained, experiment, record_info=False)


def comparison(
    awbt_sample_time: float, chains: tuple[str, ...] = (MAGNITUDE, RATE_FIRST, SATURATION_FIRST),
) -> tuple[pd.DataFrame, dict[str, Trajectory]]:
    """Overshoot and indices for every controller under each actuator model of ``chains``.

    ``index (2.190)`` is against each controller's own unconstrained loop; ``index vs
    unconstrained pole placement`` against one common loop, the unconstrained pole-placement
    controller (a second reading of "performance similar to the best AWBT", L1829-1831).
    ``runs`` holds every run and, under ``COMMON``, that unconstrained loop.
    """
    experiment = tank.full_experiment(period=PERIOD)
    magnitude = actuator(rate=False)
    rows: dict[tuple[str, str], dict[str, float]] = {}
    awbt = pole_placement.controllers(awbt_sample_time)
    common = _common_loop(awbt["no AWBT"], experiment)
    runs: dict[str, Trajectory] = {COMMON: common}
    mpcs = {"MPC (integral state)": controller,
            "MPC (disturbance model)": disturbance_model_controller}
    for name, build in mpcs.items():
        more_rows, more_runs, _ = _mpc_runs(name, build, chains, experiment, common)
        rows.update(more_rows)
        runs.update(more_runs)
    for name, ctrl in awbt.items():
        for label in chains:
            plant, limits, scenario = actuator_chain(label, experiment)
            # the AW loop sees the magnitude saturation only (L1832, DETAILS 1.8(c))
            fed = ctrl if label == MAGNITUDE else ModelledSaturationFeedback(ctrl, magnitude)
            run = simulate(plant, fed, limits, scenario, record_info=False)
            rows[(f"AWBT {name}", label)] = _metrics(run, common, common)
            runs[f"AWBT {name} {label}"] = run
    frame = pd.DataFrame(rows).T
    frame.index.names = ["controller", "actuator"]
    return frame, runs


def integral_weight_sensitivity(
    awbt_sample_time: float, weights: tuple[float, ...] = (3e-5, 1e-4, 3e-4, 1e-3, 3e-3),
    common: Trajectory | None = None,
) -> pd.DataFrame:
    """How the guessed ``q_z`` (DETAILS 1.8(b)) moves the integral-state MPC's numbers.

    Per weight: the unconstrained step overshoot, the index (2.190) of the unconstrained loop
    against the unconstrained pole-placement loop over the full experiment (the fit criterion
    of ``q_z``), the output at the end of the load window (how much of the load is rejected),
    and under the Fig 2.27 actuator the overshoot and the magnitude-only index. ``common`` is
    the unconstrained pole-placement loop at ``awbt_sample_time`` if already simulated.

    Examples
    --------
    >>> table = integral_weight_sensitivity(0.5, weights=(1e-3,))
    >>> round(float(table.loc["0.001", "unconstrained overshoot (%)"]), 1)
    44.3
    """
    experiment = tank.full_experiment(period=PERIOD)
    if common is None:
        common = _common_loop(pole_placement.controllers(awbt_sample_time)["no AWBT"],
                              experiment)
    rows = {}
    for weight in weights:
        def build(limits: Actuator | None = None, weight: float = weight) -> Any:
            return controller(limits, integral_weight=weight)

        metrics, _, twin = _mpc_runs("MPC", build, (MAGNITUDE, RATE_FIRST), experiment, common)
        step = twin.t < PERIOD
        rows[f"{weight:g}"] = {
            "unconstrained overshoot (%)": 100 * overshoot(twin.y[step, 0], final=1.0,
                                                           initial=0.0),
            "unconstrained vs pole placement": performance_index(
                twin.y[:, 0], np.interp(twin.t, common.t, common.y[:, 0]), twin.t),
            "unconstrained y at 749 s": float(twin.y[-1, 0]),
            "overshoot, Fig 2.27 actuator (%)": metrics[("MPC", RATE_FIRST)]["overshoot (%)"],
            "index (2.190), magnitude": metrics[("MPC", MAGNITUDE)]["index (2.190)"],
        }
    out = pd.DataFrame(rows).T
    out.index.name = "q_z"
    return out


def fig_2_28_run(duration: float = 500.0) -> Trajectory:
    """The output-constrained controller with preview: ``y(k+j) <= r(k+j)`` (2.132), ``k1 = 1``."""
    ctrl = controller(preview=True, constraints=[ReferenceShaping(overshoot=1.0)])
    scenario = Scenario(duration, reference=steps(FIG_2_28_REFERENCE), name="Fig 2.28")
    return simulate(tank.plant(), ctrl, actuator(), scenario)


def _figures(runs: dict[str, Trajectory], constrained: Trajectory) -> dict[str, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs: dict[str, Any] = {}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    mpc = runs[f"MPC (integral state) {RATE_FIRST}"]
    awbt = runs[f"AWBT {AWBT_DESIGN} {RATE_FIRST}"]
    alt = runs[f"MPC (disturbance model) {RATE_FIRST}"]
    plant_input = actuator(rate=False).saturate  # behind the rate limiter (DETAILS 1.8(c))
    top.plot(mpc.t, mpc.y[:, 0], label="MPC (integral state)")
    top.plot(alt.t, alt.y[:, 0], "-.", label="MPC (disturbance model)")
    top.plot(awbt.t, awbt.y[:, 0], "--", label=f"AWBT pole placement ({AWBT_DESIGN})")
    top.set(ylabel="output", xlim=(0, 3 * PERIOD), ylim=(0, 1.6))
    top.legend(fontsize="small")
    for run, style in ((mpc, "-"), (alt, "-."), (awbt, "--")):
        bottom.plot(run.t, plant_input(run.u_applied)[:, 0], style)
    bottom.set(xlabel="time (s)", ylabel="plant input", ylim=(-0.05, 1.05))
    fig.suptitle("Fig 2.27: rate limiter, then magnitude saturation")
    fig.tight_layout()
    figs["fig_2_27"] = fig

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    top.plot(constrained.t, constrained.y[:, 0], label="output")
    top.plot(constrained.t, constrained.r[:, 0], "--", label="reference")
    top.set(ylabel="output", xlim=(0, constrained.t[-1]), ylim=(0, 1.1))
    top.legend(fontsize="small")
    bottom.plot(constrained.t, constrained.u_applied[:, 0])
    bottom.set(xlabel="time (s)", ylabel="input", ylim=(-0.05, 1.05))
    fig.suptitle("Fig 2.28: output constrained to y <= r, with preview")
    fig.tight_layout()
    figs["fig_2_28"] = fig
    return figs


def _verdict(flag: bool) -> str:
    return "yes" if flag else "no"


def run(quick: bool = False) -> StudyResult:
    """Reproduce Figs 2.27-2.28 and the claims of Section 2.6.3.

    Parameters
    ----------
    quick : bool
        Run the AWBT loops at 0.5 s instead of 0.1 s (the MPC runs at its own 1 s).
    """
    awbt_sample_time = 0.5 if quick else 0.1
    frame, runs = comparison(awbt_sample_time)
    constrained = fig_2_28_run()
    ours: dict[str, float | str] = {}

    def value(name: str, label: str, key: str) -> float:
        return float(frame.loc[(name, label), key])

    both, mag = RATE_FIRST, MAGNITUDE
    awbt_names = [f"AWBT {n}" for n in ("Mk", "Ms", "Mc")]
    best_awbt = min(value(n, mag, "index (2.190)") for n in awbt_names)
    common = "index vs unconstrained pole placement"
    best_awbt_common = min(value(n, mag, common) for n in awbt_names)
    for short, name in (("integral state", "MPC (integral state)"),
                        ("disturbance model", "MPC (disturbance model)")):
        ours[f"Fig 2.27 MPC ({short}) overshoots less than AWBT {AWBT_DESIGN}"] = _verdict(
            value(name, both, "overshoot (%)") < value(f"AWBT {AWBT_DESIGN}", both,
                                                        "overshoot (%)"))
        ours[f"magnitude only: index MPC ({short}) / best AWBT"] = (
            value(name, mag, "index (2.190)") / best_awbt)
        ours[f"magnitude only: error vs unconstrained pole placement, MPC ({short}) / best "
             "AWBT"] = value(name, mag, common) / best_awbt_common
    awbt_os = value(f"AWBT {AWBT_DESIGN}", both, "overshoot (%)")
    awbt_os_mag = value(f"AWBT {AWBT_DESIGN}", mag, "overshoot (%)")
    ours[f"AWBT {AWBT_DESIGN} overshoot grows by > 5 points under rate saturation"] = _verdict(
        awbt_os - awbt_os_mag > 5.0)
    mpc_run = runs[f"MPC (integral state) {RATE_FIRST}"]
    limits = actuator()
    within = all(
        limits.contains(mpc_run.u_cmd[k], mpc_run.u_applied[k - 1] if k else None,
                        SAMPLE_TIME, tol=1e-9)
        for k in range(len(mpc_run.t))
    )
    ours["MPC commands within magnitude and rate limits"] = _verdict(within)
    excess = constrained.y[:, 0] - constrained.r[:, 0]
    ours["Fig 2.28 max(y - r) over the run"] = float(max(0.0, np.max(excess)))
    ours["Fig 2.28 samples with softened constraints"] = float(
        np.sum(np.asarray(constrained.info["softened"])))
    poles = closed_loop_poles()
    real = np.sort(poles[np.abs(poles.imag) < 1e-9].real)
    ours["unconstrained MPC slowest real pole (q_z = 1e-3)"] = float(real[-1])
    ours["unconstrained MPC complex pole pair real part (q_z = 1e-3)"] = float(
        poles[np.abs(poles.imag) > 1e-9].real[0])
    ours["unconstrained MPC complex pole pair imaginary part (q_z = 1e-3)"] = float(
        np.max(poles.imag))
    ours["rate limit per sample"] = float(limits.du_max[0] * SAMPLE_TIME)
    tables = [
        Table(
            "Fig 2.27: overshoot of the reference step (%), index (2.190) against each "
            "controller's own unconstrained loop and against the unconstrained pole-placement "
            "loop, full 750 s experiment, for three actuator models",
            frame.round(4),
        ),
        Table(
            "Sensitivity of the integral-state MPC to the guessed q_z (DETAILS 1.8(b))",
            integral_weight_sensitivity(awbt_sample_time, common=runs[COMMON]).round(4),
        ),
        Table(
            "Unconstrained MPC closed-loop poles (continuous equivalent, 1/s)",
            pd.DataFrame({"pole": [f"{p:.4f}" for p in poles]}),
        ),
    ]
    mpc_os = value("MPC (integral state)", both, "overshoot (%)")
    ms_os = value("AWBT Ms", both, "overshoot (%)")
    notes = [
        f"AWBT loops at {awbt_sample_time} s; MPC at {SAMPLE_TIME} s.",
        "Fig 2.27's actuator is read as a rate limiter followed by the magnitude saturation "
        "(DETAILS 1.8(c)): the limiter's output leaves [0, 1] when the AWBT controller's "
        "command does, and must come back at 1/3 per second before the plant input moves; "
        "the AW loop, fed the magnitude saturation only, does not see it. With the other "
        "order (saturation, then rate limit: our Actuator) the limit delays a reversal by "
        "at most 3 s and barely changes the AWBT responses (the tank's time constants are "
        "about 67 s); both orders are tabulated.",
        "MPC (integral state) is the reconstruction of DETAILS 1.8(b): the integral state "
        "accumulates r - y during every rise, and q_z z^2 can only be paid back by an "
        "overshoot. With q_z fitted to the unconstrained pole-placement loop over the full "
        "experiment (1e-3), its unconstrained loop already overshoots about 44 %; the "
        "sensitivity table shows that a q_z small enough to avoid that (3e-5) leaves most of "
        "the load unrejected after 250 s: no q_z gives both.",
        "MPC (disturbance model) gets integral action from an estimated input disturbance "
        "instead; it overshoots less than the AWBT designs and rejects the load fully.",
        "Which AWBT design Fig 2.27 shows is not stated (DETAILS 1.8(c): Mc, or Ms). Against "
        "Ms, the slowest-poles design the summary recommends, the integral-state MPC does "
        f"overshoot less under the rate limiter ({mpc_os:.1f} % against {ms_os:.1f} %); the "
        "checks use Mc, the best design of Table 2.9.",
    ]
    result = StudyResult.from_reference(
        "double_tank_mpc", ours, tables=tables, figures=_figures(runs, constrained), notes=notes
    )
    result.data["comparison"] = frame
    result.data["fig_2_28_max_excess"] = float(np.max(excess))
    return result
