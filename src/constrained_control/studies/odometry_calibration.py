"""Odometry auto-calibration on a realistic robot (thesis Section 4.2.5, Figs 4.2-4.6, Table 4.1).

The two-step procedure of the thesis, run on
:class:`~constrained_control.robot.realistic.RealisticRobot` (motor dynamics and loops,
Coulomb and viscous friction, stiction, 800 pulses/turn encoders, quantized camera fixes)
with Monte Carlo draws of the odometry parameters:

* Step 1 (Figs 4.2-4.3): a 20 s straight run at 0.2 m/s and the scaling EKF (4.11)-(4.14);
  factor of improvement of the average gain (thesis: 54).
* Table 4.1: condition numbers of the frozen observability matrix (straight, spot turn, arc).
* Step 2 (Figs 4.5-4.6): the 1 m x 1 m square driven counter-clockwise then clockwise (about
  52 s) with one camera fix per second and the augmented EKF (4.15)-(4.21); Fig 4.5 with
  noiseless fixes (exact convergence), Fig 4.6 Monte Carlo (thesis: factors 75 and 81).
* The one-step filter of Larsen et al. (1998) on the same square runs (thesis: poorer).

Reconstructions (DETAILS.md 5.2-5.3; the thesis lost these):

* Initial errors: each of ``k_r, k_l, b`` true = nominal times ``1 + U(-2 %, 2 %)``, independent.
* Step 1: the robot keeps to the line with the path controller (4.36) (``d_peak = 0.5 m``,
  ``zeta = 0.7``, (4.40)) on its odometry posture, reset to each camera fix ("as straight as
  possible"); one fix per second; ``y0`` is the mean of 10 fixes at rest. Without the line
  controller the robot drives an arc (the gains differ) and the chord-versus-arc bias alone
  limits the factor to about 15.
* Fig 4.2: the realization has both gains 2 % too large (``epsilon_a(0) = 2 %``, a straight
  true path) and the nominal wheel base; the Monte Carlo runs draw all three errors.
* Step 2 runs on the step-1 corrected gains of the same realization (the pipeline; the thesis:
  "step two determines the wheel base and the left (or right) encoder gain during which the
  average value is maintained"). Fig 4.5 instead assumes the exact average (``gamma_a = 1``,
  as the thesis's derivation does) and noiseless fixes.
* Square: straights at 0.2 m/s, 90 degree spot turns at 1 rad/s, open-loop commands.
* Camera: Gaussian noise 1 mm on x, y and 3 mrad on the heading (two LEDs about 0.47 m
  apart), quantized to 1 mm and 1 mrad. This is the one level tuned to the thesis: of the
  levels 0.5, 0.75, 1 and 2 mm it is the one whose step-1 factor is nearest 54 (DETAILS guessed
  1-5 mm); the factors scale roughly as 1 / noise (sensitivity table of the full run, which
  also varies the number of start fixes for ``y0`` and the fix interval).
  Filter ``R`` = noise plus quantization variance;
  encoder increment variance 1/12 pulse^2; initial factor standard deviation 2 %/sqrt(3).

Improvement factors ("in average the correction factors have improved with a factor of 75 and
81"): ``S(uncalibrated) / S(M)`` with ``S = E|epsilon|`` (4.23) over the runs, i.e. the mean
absolute error of the *nominal* (uncalibrated) parameter, the caption's "up to 2 percent
initial error on the physical parameters", over the mean absolute final error. For
``gamma_a`` and ``gamma_b`` this is the filter's own ``S(0) / S(M)``; for ``gamma_r`` it differs
from step 2's start, because step 1 has already moved ``k_r`` with the average. Why this
reading (the study's table shows both):

* Step 2 keeps the average gain, so it inherits the step-1 residual: the straights fit
  ``k_r - k_l`` and the spot turns ``k_a / b``, hence ``epsilon_r(M) ~ epsilon_b(M) ~
  epsilon_a(M)`` run by run (correlation 0.99 and 0.93 over the 100 runs). With the exact
  average instead, the step-2 factors are noise limited and far higher (20 runs: about 400-670
  for ``gamma_r`` and 270 for ``gamma_b`` at this camera noise, and ``gamma_r > gamma_b``, the
  opposite order to the thesis's 75 < 81), so the thesis's numbers are those of the pipeline.
* In the pipeline the factors are ratios of initial errors over one common final error: with
  errors up to 2 % on ``k_r``, ``k_l``, ``b``, ``S(uncalibrated)`` is 1 % for ``k_r`` and ``b``
  and 2/3 % for the average, so ``gamma_r ~ gamma_b ~ 1.5 gamma_a``: the thesis's 81 is
  exactly 1.5 x 54, and its 75 is close. Counted from step 2's start, ``S_r(0)`` is the error
  of ``(k_r - k_l) / 2``, also 2/3 %, which makes the factor about ``gamma_a`` (ours 40 against
  the thesis's 75): with these error draws the thesis is unlikely to have counted that way.

Fig 4.2 has two checks: the thesis's one realization (0.004 %) as one draw (inside the 5-95 %
range of our single realizations' final errors: holds), and against our median realization
(about 0.0105 %: fails). The final error is
noise limited and independent of the start, so a median realization ends at about 0.85
``S_a(M)``, and the thesis's own factor 54 implies about 0.010 %: the plotted realization is a
lucky one (about 1 in 5 of ours end at or below it): with any camera noise that keeps Fig 4.3's
factor, the median check fails.

Examples
--------
>>> from constrained_control.studies.odometry_calibration import SETUP, square_commands
>>> round(len(square_commands(SETUP)) * SETUP.sample_time, 2)   # seconds around the square twice
52.48
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.core.validation import as_count
from constrained_control.robot.calibration import (
    AugmentedCalibrationFilter,
    GaussianEstimate,
    OneStepCalibrationFilter,
    ScalingCalibrationFilter,
    straight_line_distance,
)
from constrained_control.robot.odometry import (
    OdometryParameters,
    odometry_step,
    relative_errors,
)
from constrained_control.robot.path_following import peak_distance_gains, straight_path_curvature
from constrained_control.robot.realistic import RealisticRobot, RobotParameters, RobotState
from constrained_control.robot.unicycle import wheels_from_body
from constrained_control.studies.base import StudyResult, Table


@dataclass(frozen=True)
class CalibrationSetup:
    """Settings of the calibration experiments (see the module docstring for their sources).

    Parameters
    ----------
    sample_time : float
        Odometry sample time [s] (0.04 s, thesis Section 4.3).
    spread : float
        Initial errors are uniform in ``[-spread, spread]`` (2 %, thesis).
    speed : float
        Forward speed on straights [m/s] (< 0.2 m/s, thesis Fig 4.4).
    straight_duration : float
        Step-1 run length [s] (about 20 s, Fig 4.2).
    fix_period : float
        Time between camera fixes [s] (1 s, Fig 4.4).
    start_fixes : int
        Fixes averaged at rest for the step-1 start position ``y0``.
    side : float
        Side of the square [m] (about 1 m, Fig 4.4).
    turn_rate : float
        Spot-turn rate [rad/s].
    peak_distance, damping : float
        Line-following controller of step 1 (4.40).
    camera_position_std, camera_heading_std : float
        Camera noise [m], [rad].
    camera_position_resolution, camera_heading_resolution : float
        Camera quantization [m], [rad].
    increment_variance : float
        Filter variance of each encoder increment [pulses^2].
    """

    sample_time: float = 0.04
    spread: float = 0.02
    speed: float = 0.2
    straight_duration: float = 20.0
    fix_period: float = 1.0
    start_fixes: int = 10
    side: float = 1.0
    turn_rate: float = 1.0
    peak_distance: float = 0.5
    damping: float = 0.7
    camera_position_std: float = 1e-3
    camera_heading_std: float = 3e-3
    camera_position_resolution: float = 1e-3
    camera_heading_resolution: float = 1e-3
    increment_variance: float = 1.0 / 12.0

    @property
    def fix_every(self) -> int:
        """Samples between camera fixes."""
        return round(self.fix_period / self.sample_time)

    @property
    def factor_std(self) -> float:
        """Prior standard deviation of a correction factor (of ``U(-spread, spread)``)."""
        return self.spread / math.sqrt(3.0)

    def robot(self, true: OdometryParameters, noiseless: bool = False) -> RealisticRobot:
        """The realistic robot with the true odometry ``true`` and this setup's camera."""
        params = RobotParameters(
            camera_position_std=0.0 if noiseless else self.camera_position_std,
            camera_heading_std=0.0 if noiseless else self.camera_heading_std,
            camera_position_resolution=0.0 if noiseless else self.camera_position_resolution,
            camera_heading_resolution=0.0 if noiseless else self.camera_heading_resolution,
        ).with_odometry(true)
        return RealisticRobot(params, self.sample_time)

    def measurement_variance(self) -> np.ndarray:
        """Variances the filters assume for a fix (non-zero also for noiseless fixes)."""
        return self.robot(NOMINAL).measurement_variance()


SETUP = CalibrationSetup()
NOMINAL = RealisticRobot().true_odometry  # 21.49 µm/pulse, b = 0.54 m: the nominal robot


def draw_parameters(
    rng: np.random.Generator, setup: CalibrationSetup = SETUP
) -> tuple[OdometryParameters, OdometryParameters]:
    """Nominal and true odometry parameters of one Monte Carlo realization.

    Examples
    --------
    >>> nominal, true = draw_parameters(np.random.default_rng(0))
    >>> abs(true.wheel_base / nominal.wheel_base - 1) <= 0.02
    True
    """
    e = rng.uniform(-setup.spread, setup.spread, 3)
    true = OdometryParameters(
        NOMINAL.right_gain * (1 + e[0]), NOMINAL.left_gain * (1 + e[1]),
        NOMINAL.wheel_base * (1 + e[2]),
    )
    return NOMINAL, true


def square_commands(setup: CalibrationSetup = SETUP) -> np.ndarray:
    """``(v, omega)`` per sample around the square, counter-clockwise then clockwise."""
    T = setup.sample_time
    straight = [[setup.speed, 0.0]] * round(setup.side / setup.speed / T)
    rows: list[list[float]] = []
    for direction in (1.0, -1.0):
        turn = [[0.0, direction * setup.turn_rate]] * round(math.pi / 2 / setup.turn_rate / T)
        for _ in range(4):
            rows += straight + turn
    return np.array(rows)


def straight_run(
    nominal: OdometryParameters,
    true: OdometryParameters,
    rng: np.random.Generator | None,
    setup: CalibrationSetup = SETUP,
) -> dict[str, Any]:
    """Step 1 on the realistic robot: the scaling EKF on a line-following straight run.

    Returns a mapping with ``epsilon_a`` (N + 1,), the distance estimation error
    ``s_hat - ||p - p0||`` [m] (N + 1,), the ``corrected`` parameters and the true ``path``.
    """
    robot = setup.robot(true, noiseless=rng is None)
    l1, l2 = peak_distance_gains(setup.peak_distance, setup.damping)
    n = round(setup.straight_duration / setup.sample_time)
    state = robot.initial_state([0.0, 0.0, 0.0])
    start = np.mean([robot.measure_posture(state, rng) for _ in range(setup.start_fixes)], axis=0)
    variance = setup.measurement_variance()[0]
    # (4.14) var(e) = r_01 + r_02: the current fix plus the mean of the start fixes
    ekf = ScalingCalibrationFilter(
        nominal, setup.increment_variance, variance * (1.0 + 1.0 / setup.start_fixes)
    )
    estimate = ekf.initial_estimate(setup.factor_std)
    posture = start.copy()  # the robot's own posture estimate: odometry reset at each fix
    eps = np.empty(n + 1)
    distance_error = np.empty(n + 1)
    path = np.empty((n + 1, 3))
    # (4.22) epsilon_a = (gamma_a k_a - k_a,true) / k_a,true
    scale = nominal.average_gain / true.average_gain
    eps[0] = estimate.mean[1] * scale - 1.0
    distance_error[0], path[0] = 0.0, state.posture
    for k in range(1, n + 1):
        omega = setup.speed * straight_path_curvature(posture[1], posture[2], l1, l2)  # (4.36)
        state, increments = robot.step(state, robot.pulse_rates([setup.speed, omega], nominal))
        posture = odometry_step(posture, increments, nominal)  # (4.3)
        estimate = ekf.predict(estimate, increments)
        if k % setup.fix_every == 0:
            fix = robot.measure_posture(state, rng)
            posture = fix.copy()
            estimate = ekf.update(estimate, float(straight_line_distance(fix, start)[0]))
        eps[k] = estimate.mean[1] * scale - 1.0  # (4.22)
        path[k] = state.posture
        distance_error[k] = estimate.mean[0] - math.hypot(*(state.posture[:2] - path[0, :2]))
    return {"epsilon_a": eps, "distance_error": distance_error,
            "corrected": ekf.corrected_parameters(estimate), "path": path}


def square_run(
    driving: OdometryParameters,
    true: OdometryParameters,
    rng: np.random.Generator | None,
    filters: dict[str, tuple[Any, OdometryParameters]],
    setup: CalibrationSetup = SETUP,
) -> dict[str, Any]:
    """Drive the square once and run every filter of ``filters`` on the same data.

    Parameters
    ----------
    driving : OdometryParameters
        The parameters the robot uses to turn commands into motor references.
    true : OdometryParameters
        The true robot.
    rng : numpy.random.Generator or None
        Camera noise; ``None`` for noiseless fixes.
    filters : dict
        ``name -> (filter class, nominal parameters of that filter)``.

    Returns
    -------
    dict
        ``"path"`` (true postures), and per filter name the arrays ``epsilon_r``,
        ``epsilon_b`` (N + 1,) and ``posture_error`` (N + 1, 3).
    """
    robot = setup.robot(true, noiseless=rng is None)
    run = robot.drive([0.0, 0.0, 0.0], square_commands(setup), driving)
    fixes = np.full_like(run.posture, np.nan)
    for k in range(0, run.posture.shape[0], setup.fix_every):
        fixes[k] = robot.measure_posture(RobotState(run.posture[k]), rng)
    R = setup.measurement_variance()
    out: dict[str, Any] = {"path": run.posture, "time": run.time}
    for name, (filter_class, nominal) in filters.items():
        ekf = filter_class(nominal, setup.increment_variance, 0.0, R)
        initial = ekf.initial_estimate(fixes[0], np.sqrt(R), setup.factor_std)
        means, _ = ekf.run(initial, run.increments, fixes)
        # (4.22): both filters estimate k_r = gamma_r k_r (state 4) and b = gamma_b b (last)
        out[name] = {
            "epsilon_r": means[:, 3] * nominal.right_gain / true.right_gain - 1.0,
            "epsilon_b": means[:, -1] * nominal.wheel_base / true.wheel_base - 1.0,
            "posture_error": means[:, :3] - run.posture,
        }
        final = relative_errors(
            ekf.estimated_parameters(GaussianEstimate(means[-1], np.eye(means.shape[1]))), true)
        if abs(final["right"] - out[name]["epsilon_r"][-1]) > 1e-12:
            raise RuntimeError("epsilon_r bookkeeping disagrees with estimated_parameters")
    return out


def realization(
    index: int, seed: int = 2000, setup: CalibrationSetup = SETUP, baseline: bool = True
) -> dict[str, Any]:
    """One seeded Monte Carlo realization: step 1, step 2 (pipeline) and the one-step filter.

    Realization ``index`` uses ``numpy.random.default_rng([seed, index])`` for its parameters and
    camera noise, so a realization does not depend on how many others run or where.
    ``baseline=False`` leaves out the one-step filter (the two-step procedure alone).

    Returns
    -------
    dict
        ``epsilon_a`` and ``distance_error`` of step 1 (N1 + 1,); ``two_r``, ``two_b`` (two-step)
        and, with ``baseline``, ``one_r``, ``one_b`` (one-step) of the square run (N2 + 1,);
        ``uncalibrated`` the
        relative errors (4.22) of the nominal parameters, ``(epsilon_a, epsilon_r, epsilon_b)``
        before any calibration.

    Examples
    --------
    >>> out = realization(0, setup=replace(SETUP, straight_duration=2.0, side=0.2))
    >>> bool(abs(out["uncalibrated"][2] - out["two_b"][0]) < 1e-12)  # step 1 leaves b alone
    True
    """
    rng = np.random.default_rng([seed, index])
    nominal, true = draw_parameters(rng, setup)
    step1 = straight_run(nominal, true, rng, setup)
    corrected = step1["corrected"]
    filters: dict[str, tuple[Any, OdometryParameters]] = {
        "two-step": (AugmentedCalibrationFilter, corrected)}
    if baseline:
        filters["one-step"] = (OneStepCalibrationFilter, nominal)
    square = square_run(corrected, true, rng, filters, setup)
    before = relative_errors(nominal, true)  # (4.22) of the uncalibrated robot
    out = {
        "epsilon_a": step1["epsilon_a"], "distance_error": step1["distance_error"],
        "two_r": square["two-step"]["epsilon_r"], "two_b": square["two-step"]["epsilon_b"],
        "uncalibrated": np.array([before["scaling"], before["right"], before["wheel_base"]]),
    }
    if baseline:
        out["one_r"] = square["one-step"]["epsilon_r"]
        out["one_b"] = square["one-step"]["epsilon_b"]
    return out


def _realization_task(task: tuple[int, int, CalibrationSetup, bool]) -> dict[str, Any]:
    return realization(*task)


def monte_carlo(
    runs: int,
    seed: int = 2000,
    setup: CalibrationSetup = SETUP,
    processes: int = 1,
    baseline: bool = True,
) -> dict[str, Any]:
    """The calibration Monte Carlo: ``runs`` seeded realizations (:func:`realization`).

    Parameters
    ----------
    runs : int
        Number of realizations (the thesis: 100).
    seed : int
        Realization ``i`` draws from ``numpy.random.default_rng([seed, i])``.
    setup : CalibrationSetup
        Experiment settings.
    processes : int
        Worker processes (1: in this process). The result does not depend on it.
    baseline : bool
        Also run the one-step filter (Larsen et al. 1998) on each square run (``one_r``,
        ``one_b``); False times the two-step procedure alone.

    Returns
    -------
    dict
        Arrays with one row per realization: ``epsilon_a``, ``distance_error`` (step 1),
        ``two_r``, ``two_b``, ``one_r``, ``one_b`` (square run; the last two with ``baseline``),
        ``uncalibrated`` (runs, 3) with the errors ``(epsilon_a, epsilon_r, epsilon_b)`` of the
        nominal parameters; and the time axes ``step1_time``, ``step2_time``.

    Examples
    --------
    >>> quick = replace(SETUP, straight_duration=2.0, side=0.2)
    >>> monte_carlo(2, setup=quick)["two_r"].shape
    (2, 513)
    """
    count = as_count(runs, "runs")
    workers = as_count(processes, "processes")
    tasks = [(i, int(seed), setup, bool(baseline)) for i in range(count)]
    if workers == 1 or count == 1:
        rows = [_realization_task(task) for task in tasks]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, count)) as pool:
            chunk = max(1, count // (4 * workers))
            rows = list(pool.map(_realization_task, tasks, chunksize=chunk))
    out: dict[str, Any] = {key: np.array([row[key] for row in rows]) for key in rows[0]}
    out["step1_time"] = setup.sample_time * np.arange(out["epsilon_a"].shape[1])
    out["step2_time"] = setup.sample_time * np.arange(out["two_r"].shape[1])
    return out


def improvement(errors: np.ndarray, initial: np.ndarray | None = None) -> float:
    """Average improvement ``S(0) / S(M)`` (4.23): mean initial over mean final absolute error.

    Parameters
    ----------
    errors : numpy.ndarray, shape (runs, N + 1)
        Relative errors ``epsilon(k)`` (4.22) of each run.
    initial : numpy.ndarray, shape (runs,), optional
        Initial errors to use instead of ``errors[:, 0]``: the errors of the uncalibrated
        nominal parameters, for the improvement over the whole two-step procedure.

    Examples
    --------
    >>> improvement(np.array([[0.02, 0.001], [-0.01, 0.0005]]))
    20.0
    >>> improvement(np.array([[0.01, 0.001], [-0.01, 0.0005]]), np.array([0.02, 0.01]))
    20.0
    """
    S = np.mean(np.abs(errors), axis=0)  # (4.23) S(k) = E|epsilon(k)|
    start = S[0] if initial is None else float(np.mean(np.abs(initial)))
    return float(start / S[-1])


def last_samples(errors: np.ndarray, count: int = 50) -> tuple[float, float]:
    """``m(i)`` and ``sigma(i)`` of (4.24) over the last ``count`` samples, averaged over runs."""
    tail = errors[:, -(count + 1):]
    m = tail.mean(axis=1)  # (4.24) m(i) = 1/(i+1) sum epsilon(k)
    sigma = np.sqrt(np.sum((tail - m[:, None]) ** 2, axis=1) / count)  # (4.24) sigma(i)
    return float(np.mean(np.abs(m))), float(np.mean(sigma))


def observability_table(setup: CalibrationSetup = SETUP) -> pd.DataFrame:
    """Table 4.1 reconstruction: frozen observability condition numbers (DETAILS 5.3)."""
    motions = {"straight line (v = 0.2, omega = 0)": (0.2, 0.0),
               "turning on the spot (v = 0, omega = 0.5)": (0.0, 0.5),
               "constant turning (v = 0.2, omega = 0.5)": (0.2, 0.5)}
    rows = []
    for label, (v, omega) in motions.items():
        increments = wheels_from_body([v, omega], NOMINAL.wheel_base) * setup.sample_time / (
            np.array([NOMINAL.right_gain, NOMINAL.left_gain]))
        two = AugmentedCalibrationFilter(NOMINAL, 1.0, 0.0, 1.0)
        one = OneStepCalibrationFilter(NOMINAL, 1.0, 0.0, 1.0)
        rows.append({"trajectory": label,
                     "two-step (gamma_r, gamma_b)": two.observability_condition_number(increments),
                     "one-step (gamma_r, gamma_l, gamma_b)":
                         one.observability_condition_number(increments)})
    return pd.DataFrame(rows).set_index("trajectory")


def _verdict_rank(value: float) -> str:
    return "rank deficient" if math.isinf(value) else "finite"


def run(quick: bool = False, processes: int | None = None) -> StudyResult:
    """Reproduce Figs 4.2-4.6 and Table 4.1 of the odometry auto-calibration.

    Parameters
    ----------
    quick : bool
        20 Monte Carlo runs instead of the thesis's 100, no sensitivity table.
    processes : int, optional
        Worker processes of the Monte Carlo runs; by default 2 (1 inside a daemon process,
        which may not start children). The numbers do not depend on it.
    """
    if processes is None:
        import multiprocessing

        processes = 1 if multiprocessing.current_process().daemon else 2
    runs = 20 if quick else 100
    ours: dict[str, float | str] = {}
    notes: list[str] = [f"Monte Carlo runs: {runs} (thesis: 100)."]

    # -- Fig 4.2: one realization of step 1 ---------------------------------------------------
    rng = np.random.default_rng([2000, 0])
    true42 = OdometryParameters(NOMINAL.right_gain / 1.02, NOMINAL.left_gain / 1.02,
                                NOMINAL.wheel_base)  # epsilon_a(0) = 2 % (Fig 4.2)
    fig42 = straight_run(NOMINAL, true42, rng)
    finals42 = [100 * abs(straight_run(NOMINAL, true42, np.random.default_rng([2042, i]))
                          ["epsilon_a"][-1]) for i in range(10 if quick else 20)]

    # -- Figs 4.3 and 4.6, one-step baseline: Monte Carlo --------------------------------------
    mc = monte_carlo(runs, processes=processes)
    ours["Fig 4.3 improvement of gamma_a, S(0)/S(M)"] = improvement(mc["epsilon_a"])
    final_a = 100 * np.abs(mc["epsilon_a"][:, -1])
    # one realization is compared as one draw: is the thesis's value inside our 5-95 % range?
    low, high = np.percentile(np.concatenate([final_a, finals42]), [5.0, 95.0])
    ours["Fig 4.2 final |epsilon_a| 0.004 % inside our 5-95 % range of realizations"] = (
        "yes" if low <= 0.004 <= high else "no")
    ours["Fig 4.2 final |epsilon_a| from 2 %, median realization [%]"] = float(
        np.median(finals42))
    notes.append(
        f"Fig 4.2: the plotted realization ends at {100 * abs(fig42['epsilon_a'][-1]):.4f} %; "
        f"over {len(finals42)} realizations from 2 % the final error ranges "
        f"{min(finals42):.4f}-{max(finals42):.4f} % (median {np.median(finals42):.4f} %). The "
        "final error is camera-noise limited and does not depend on the initial error: the "
        f"Monte Carlo runs end at S_a(M) = {np.mean(final_a):.4f} % (median "
        f"{np.median(final_a):.4f} %), and {np.mean(final_a <= 0.004):.0%} of them at or below "
        "the thesis's 0.004 %. The thesis's own factor 54 on S_a(0) = 2/3 % (errors up to 2 % "
        "on k_r and k_l) means S_a(M) = 0.0123 %, whose median single realization is about "
        "0.85 x 0.0123 = 0.010 % for a Gaussian final error: its plotted 0.004 % is a lucky "
        "draw (about 1 in 5). Two checks say so: as one draw it lies inside the 5-95 % range of "
        f"our final errors ({low:.4f}-{high:.4f} %, the Monte Carlo runs and the realizations "
        "from 2 %); the median realization is also compared with it, and that check fails "
        "(a deviation the thesis's own Fig 4.3 implies)."
    )
    uncalibrated = mc["uncalibrated"]  # (4.22) of the nominal parameters, before step 1
    ours["Fig 4.6 improvement of gamma_r, S(uncalibrated)/S(M)"] = improvement(
        mc["two_r"], uncalibrated[:, 1])
    ours["Fig 4.6 improvement of gamma_b, S(uncalibrated)/S(M)"] = improvement(
        mc["two_b"], uncalibrated[:, 2])
    final = {key: float(np.mean(np.abs(mc[key][:, -1]))) for key in ("two_r", "two_b", "one_r",
                                                                    "one_b")}
    ours["One-step filter (Larsen 1998) against two-step: final S_r and S_b"] = (
        "poorer" if final["one_r"] > final["two_r"] and final["one_b"] > final["two_b"]
        else "not poorer")

    # -- Fig 4.5: noiseless fixes, exact average gain -----------------------------------------
    rng = np.random.default_rng([2000, 1])
    _, true5 = draw_parameters(rng)
    exact_average = OdometryParameters(
        NOMINAL.right_gain * true5.average_gain / NOMINAL.average_gain,
        NOMINAL.left_gain * true5.average_gain / NOMINAL.average_gain, NOMINAL.wheel_base)
    fig45 = square_run(exact_average, true5, None,
                       {"two-step": (AugmentedCalibrationFilter, exact_average)})
    e45 = fig45["two-step"]
    half = len(e45["epsilon_r"]) // 2
    posture_tail = float(np.max(np.abs(e45["posture_error"][half:, :2])))
    exact = max(abs(e45["epsilon_r"][-1]), abs(e45["epsilon_b"][-1])) < 1e-4 and (
        posture_tail < 2.5e-4)
    at10 = round(10.0 / SETUP.sample_time)
    ours["Fig 4.5 noiseless fixes: convergence"] = "exact" if exact else "not exact"
    notes.append(
        f"Fig 4.5: |epsilon_r|, |epsilon_b| = {100 * abs(e45['epsilon_r'][at10]):.3f} %, "
        f"{100 * abs(e45['epsilon_b'][at10]):.3f} % after 10 s (from "
        f"{100 * abs(e45['epsilon_r'][0]):.2f} %, {100 * abs(e45['epsilon_b'][0]):.2f} %); "
        f"final |epsilon_r| = {100 * abs(e45['epsilon_r'][-1]):.2e} %, "
        f"|epsilon_b| = {100 * abs(e45['epsilon_b'][-1]):.2e} %; largest position error in the "
        f"second half (between fixes too) {1e3 * posture_tail:.3f} mm; encoder quantization "
        "(1 pulse = 21.5 µm) is the error left, so 'exact' means below 0.01 %."
    )

    # -- Table 4.1 ----------------------------------------------------------------------------
    table41 = observability_table()
    values = table41["two-step (gamma_r, gamma_b)"].to_numpy()
    ours["Table 4.1 straight line"] = _verdict_rank(float(values[0]))
    ours["Table 4.1 turning on the spot"] = float(values[1])
    ours["Table 4.1 constant turning"] = float(values[2])

    # -- tables ---------------------------------------------------------------------------
    m_a, s_a = last_samples(mc["epsilon_a"])
    rows = []
    for label, key, column, thesis in (
        ("gamma_a (step 1)", "epsilon_a", 0, 54.0),
        ("gamma_r (two-step)", "two_r", 1, 75.0),
        ("gamma_b (two-step)", "two_b", 2, 81.0),
        ("gamma_r (one-step)", "one_r", 1, math.nan),
        ("gamma_b (one-step)", "one_b", 2, math.nan),
    ):
        errors = mc[key]
        rows.append({
            "factor": label,
            "S(uncalibrated) [%]": 100 * np.mean(np.abs(uncalibrated[:, column])),
            "S(0) [%]": 100 * np.mean(np.abs(errors[:, 0])),
            "S(M) [%]": 100 * np.mean(np.abs(errors[:, -1])),
            "S(uncalibrated)/S(M)": improvement(errors, uncalibrated[:, column]),
            "S(0)/S(M)": improvement(errors),
            # another reading of "in average": the geometric mean of the per-run ratios
            "geometric mean of |eps(uncal.)/eps(M)|": float(np.exp(np.mean(np.log(
                np.abs(uncalibrated[:, column] / errors[:, -1]))))),
            "thesis": thesis,
        })
    summary = pd.DataFrame(rows).set_index("factor")
    residual = mc["epsilon_a"][:, -1]
    notes.append(
        "Step 2 inherits the step-1 residual: over the runs the final two-step errors correlate "
        f"with the final step-1 error epsilon_a(M) (r = "
        f"{np.corrcoef(mc['two_r'][:, -1], residual)[0, 1]:.3f} for epsilon_r, "
        f"{np.corrcoef(mc['two_b'][:, -1], residual)[0, 1]:.3f} for epsilon_b), because step 2 "
        "keeps the average gain: the straights then fit k_r - k_l and the spot turns k_a / b, "
        "so epsilon_r(M) ~ epsilon_b(M) ~ epsilon_a(M) and S_r(M) ~ S_b(M) ~ S_a(M). The "
        "factors are then ratios of initial errors: S(uncalibrated) is 1 % for k_r and b "
        "(U(-2 %, 2 %)) and 2/3 % for the average, so gamma_r ~ gamma_b ~ 1.5 gamma_a "
        "(thesis: 75, 81 = 1.5 x 54). At the hand-over to step 2, k_r carries the error of "
        "(k_r - k_l) / 2 (S_r(0) ~ 2/3 %), so S_r(0)/S_r(M) ~ gamma_a (column S(0)/S(M)); the "
        "thesis's 75 > 54 indicates that its factor is counted from the uncalibrated k_r."
    )
    notes.append(
        f"Step 1, last 50 samples (4.24): mean |m| = {100 * m_a:.4f} %, mean sigma = "
        f"{100 * s_a:.5f} % (the thesis's values were lost)."
    )
    convergence = pd.DataFrame(
        {f"S at {seconds:g} s [%]": {
            name: 100 * float(np.mean(np.abs(mc[key][:, min(round(seconds / SETUP.sample_time),
                                                            mc[key].shape[1] - 1)])))
            for name, key in (("S_r two-step", "two_r"), ("S_r one-step", "one_r"),
                              ("S_b two-step", "two_b"), ("S_b one-step", "one_b"))}
         for seconds in (5.0, 10.0, 25.0, float(mc["step2_time"][-1]))})
    tables = [Table("Monte Carlo improvement factors (4.23): from the uncalibrated parameters "
                    "and from each filter's start", summary.round(5)),
              Table("Convergence around the square: two-step against one-step (Larsen 1998)",
                    convergence.round(5)),
              Table("Table 4.1 (reconstruction): observability condition numbers", table41)]
    if not quick:
        tables.append(Table("Sensitivity of the factors to the guessed settings (20 runs per "
                            "variant, the same seeds)", sensitivity(runs=20, processes=processes)))

    result = StudyResult.from_reference(
        "odometry_calibration", ours, tables=tables,
        figures=_figures(fig42, mc, fig45), notes=notes,
    )
    result.data.update({"monte_carlo": mc, "fig42": fig42, "fig45": fig45})
    return result


def _camera(scale: float, setup: CalibrationSetup = SETUP) -> CalibrationSetup:
    """``setup`` with the camera noise and quantization scaled by ``scale``."""
    return replace(
        setup,
        camera_position_std=setup.camera_position_std * scale,
        camera_heading_std=setup.camera_heading_std * scale,
        camera_position_resolution=setup.camera_position_resolution * scale,
        camera_heading_resolution=setup.camera_heading_resolution * scale,
    )


SENSITIVITY_VARIANTS: dict[str, CalibrationSetup] = {
    "reconstruction (camera 1 mm / 3 mrad, 10 start fixes, 1 fix/s)": SETUP,
    "camera noise x 0.5": _camera(0.5),
    "camera noise x 2": _camera(2.0),
    "y0 from 1 fix (instead of 10)": replace(SETUP, start_fixes=1),
    "y0 from 50 fixes": replace(SETUP, start_fixes=50),
    "fixes every 0.5 s (steps 1 and 2)": replace(SETUP, fix_period=0.5),
}
"""The guessed settings varied by :func:`sensitivity` (DETAILS 5.2-5.3 lost them)."""


def sensitivity(
    runs: int = 20,
    variants: dict[str, CalibrationSetup] | None = None,
    seed: int = 3000,
    processes: int = 1,
) -> pd.DataFrame:
    """Improvement factors (4.23) for each variant of the guessed settings.

    Parameters
    ----------
    runs : int
        Monte Carlo runs per variant (the same seeds for every variant).
    variants : dict, optional
        ``label -> CalibrationSetup``; :data:`SENSITIVITY_VARIANTS` by default.
    seed : int
        Seed of the realizations.
    processes : int
        Worker processes of :func:`monte_carlo`.

    Returns
    -------
    pandas.DataFrame
        One row per variant: the factors of ``gamma_a``, ``gamma_r``, ``gamma_b`` counted from
        the uncalibrated parameters (thesis 54, 75, 81), ``gamma_r`` counted from the step-2
        start, the one-step filter's factors, and the median final step-1 error of the run.

    Examples
    --------
    One run of the study's setting (the study runs 20 per variant):

    >>> table = sensitivity(runs=1, variants={"reconstruction": SETUP})
    >>> table.index.tolist()
    ['reconstruction']
    >>> bool(table.loc["reconstruction", "gamma_a (54)"] > 10.0)   # step 1 calibrates
    True
    """
    rows = []
    for label, setup in (SENSITIVITY_VARIANTS if variants is None else variants).items():
        mc = monte_carlo(runs, seed=seed, setup=setup, processes=processes)
        start = mc["uncalibrated"]
        rows.append({"variant": label,
                     "gamma_a (54)": improvement(mc["epsilon_a"]),
                     "gamma_r (75)": improvement(mc["two_r"], start[:, 1]),
                     "gamma_b (81)": improvement(mc["two_b"], start[:, 2]),
                     "gamma_r from step-2 start": improvement(mc["two_r"]),
                     "gamma_r one-step": improvement(mc["one_r"], start[:, 1]),
                     "gamma_b one-step": improvement(mc["one_b"], start[:, 2]),
                     "median |epsilon_a(M)| [%]": 100 * float(
                         np.median(np.abs(mc["epsilon_a"][:, -1])))})
    return pd.DataFrame(rows).set_index("variant").round(4)


def _figures(fig42: dict[str, Any], mc: dict[str, Any], fig45: dict[str, Any]) -> dict[str, Any]:
    from matplotlib.figure import Figure

    figures: dict[str, Any] = {}
    t1 = mc["step1_time"]
    fig = Figure(figsize=(6, 3))
    ax = fig.subplots()
    ax.plot(t1, 100 * fig42["epsilon_a"])
    ax.set(xlabel="Time [s]", ylabel="epsilon_a(k) [%]", title="Fig 4.2: one realization, step 1")
    figures["fig_4_2"] = fig

    fig = Figure(figsize=(10, 5))
    axes = fig.subplots(2, 2)
    axes[0, 0].plot(t1, 1e3 * mc["distance_error"].mean(axis=0))
    axes[0, 0].set(ylabel="Dist. error [mm]", title="Fig 4.3a: averages over the runs")
    axes[1, 0].plot(t1, 100 * np.mean(np.abs(mc["epsilon_a"]), axis=0))
    axes[1, 0].set(xlabel="Time [s]", ylabel="S_a(k) [%]")
    runs = np.arange(mc["epsilon_a"].shape[0])
    axes[0, 1].plot(runs, np.log10(np.abs(mc["epsilon_a"][:, 0])), "x", label="initial")
    axes[0, 1].plot(runs, np.log10(np.abs(mc["epsilon_a"][:, -1])), "s", mfc="none",
                    label="final")
    axes[0, 1].set(xlabel="Simulations", ylabel="log10 |epsilon_a|", title="Fig 4.3b")
    axes[0, 1].legend()
    axes[1, 1].axis("off")
    fig.tight_layout()
    figures["fig_4_3"] = fig

    t2 = fig45["time"]
    e45 = fig45["two-step"]
    fig = Figure(figsize=(10, 5))
    axes = fig.subplots(2, 2)
    axes[0, 0].plot(t2, 100 * e45["epsilon_r"])
    axes[0, 0].set(ylabel="epsilon_r(k) [%]", title="Fig 4.5: noiseless fixes")
    axes[1, 0].plot(t2, 100 * e45["epsilon_b"])
    axes[1, 0].set(xlabel="Time [s]", ylabel="epsilon_b(k) [%]")
    axes[0, 1].plot(fig45["path"][:, 0], fig45["path"][:, 1])
    axes[0, 1].set(xlabel="x [m]", ylabel="y [m]", title="Fig 4.4: square path (true)")
    axes[0, 1].set_aspect("equal", adjustable="datalim")
    axes[1, 1].semilogy(t2, 1e3 * np.maximum(np.hypot(*e45["posture_error"][:, :2].T), 1e-9))
    axes[1, 1].set(xlabel="Time [s]", ylabel="position error [mm]")
    fig.tight_layout()
    figures["fig_4_5"] = fig

    t2 = mc["step2_time"]
    fig = Figure(figsize=(7, 5))
    axes = fig.subplots(2, 1, sharex=True)
    for key, label in (("two_r", "two-step"), ("one_r", "one-step (Larsen 1998)")):
        axes[0].plot(t2, 100 * np.mean(np.abs(mc[key]), axis=0), label=label)
    for key, label in (("two_b", "two-step"), ("one_b", "one-step (Larsen 1998)")):
        axes[1].plot(t2, 100 * np.mean(np.abs(mc[key]), axis=0), label=label)
    for ax, column in ((axes[0], 1), (axes[1], 2)):  # the start the factors are counted from
        ax.axhline(100 * np.mean(np.abs(mc["uncalibrated"][:, column])), color="gray", ls="--",
                   lw=0.8, label="uncalibrated")
    axes[0].set(ylabel="S_r(k) [%]", title="Fig 4.6: Monte Carlo averages", yscale="log")
    axes[1].set(xlabel="Time [s]", ylabel="S_b(k) [%]", yscale="log")
    axes[0].legend()
    figures["fig_4_6"] = fig
    return figures
