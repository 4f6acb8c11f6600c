"""Run a user's loop beside its unconstrained twin and measure it.

:func:`run_loop` simulates the loop of a scenario file with the actuator
(:func:`~constrained_control.sim.simulator.simulate`) and without it
(:func:`~constrained_control.sim.simulator.simulate_unconstrained`), and :func:`loop_metrics`
measures the pair: the index (2.190) ``I = 1/N sum |y(i) - y_u(i)|`` against the twin,
overshoot, 10-90 % rise time and 2 % settling time of each output's response to the first
reference step, over the time until the reference changes again
(:mod:`constrained_control.sim.metrics`), and the largest violation of the actuator's
magnitude and rate limits by the applied input (zero by construction: it is a check).
:func:`write_run` writes the trajectory (CSV and Parquet), the figure and the metrics JSON.

Examples
--------
>>> from constrained_control.config.build import build_loop
>>> from constrained_control.config.models import ScenarioFile
>>> doc = ScenarioFile.model_validate({
...     "plant": {"num": [1.0], "den": [1.0, 1.0]},
...     "actuator": {"lower": -1.0, "upper": 1.0},
...     "controller": {"type": "pid", "gain": 2.0, "integral_time": 1.0, "sample_time": 0.1},
...     "scenario": {"duration": 10.0, "reference": 0.8}})
>>> result = run_loop(build_loop(doc))
>>> result.metrics["max_limit_violation"]
0.0
>>> result.metrics["index"] > 0  # the input saturates, so the loops differ
True
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.config.build import Loop
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import InvalidArgumentError
from constrained_control.sim.experiment import run_pairs
from constrained_control.sim.metrics import overshoot, performance_index, rise_time, settling_time
from constrained_control.sim.trajectory import Trajectory

__all__ = ["LoopRun", "first_step", "limit_violation", "loop_metrics", "run_frame", "run_loop",
           "write_run"]


@dataclass(frozen=True, eq=False)
class LoopRun:
    """A constrained run, its unconstrained twin and the metrics of the pair."""

    trajectory: Trajectory
    unconstrained: Trajectory
    metrics: dict[str, Any]


def limit_violation(trajectory: Trajectory, actuator: Actuator,
                    initial_input: Any = None) -> dict[str, float]:
    """Largest excess of the applied input over the magnitude (1.2) and rate (1.3) limits.

    The rate bound of each sample comes from :meth:`Actuator.rate_bounds` on the previous
    applied input (from ``initial_input`` at the first sample, if given).

    Examples
    --------
    >>> import numpy as np
    >>> from constrained_control.sim.trajectory import Trajectory
    >>> u = np.array([[0.0], [2.0]])
    >>> run = Trajectory(np.arange(2.0), u, u, u, u, u, u)
    >>> limit_violation(run, Actuator(-1.0, 1.0))
    {'magnitude': 1.0, 'rate': 0.0}
    """
    u = np.asarray(trajectory.u_applied, dtype=float)
    magnitude = np.maximum(u - actuator.u_max, actuator.u_min - u)
    worst_magnitude = float(max(np.max(magnitude, initial=0.0), 0.0))
    worst_rate = 0.0
    if actuator.has_rate_limit and len(u):
        dt = trajectory.sample_time if len(u) > 1 else 1.0
        previous = [None if initial_input is None else np.asarray(initial_input, float)]
        previous += list(u[:-1])
        for k, u_prev in enumerate(previous):
            if u_prev is None:
                continue
            low, high = actuator.rate_bounds(u_prev, dt)
            excess = np.maximum(u[k] - high, low - u[k])
            worst_rate = max(worst_rate, float(np.max(excess)))
    return {"magnitude": worst_magnitude, "rate": worst_rate}


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _step_metrics(y: np.ndarray, t: np.ndarray, final: float) -> dict[str, float | None]:
    def guarded(function: Any, *args: Any) -> float | None:
        try:
            with np.errstate(divide="ignore", invalid="ignore"):
                return _finite_or_none(function(*args))
        except (InvalidArgumentError, ValueError, ZeroDivisionError):
            return None

    if np.isclose(final, y[0]):
        return {"overshoot": None, "rise_time": None, "settling_time": None}
    return {
        "overshoot": guarded(overshoot, y, final, float(y[0])),
        "rise_time": guarded(rise_time, y, t, final),
        "settling_time": guarded(settling_time, y, t, final),
    }


def first_step(reference: Any) -> tuple[int, int]:
    """Sample range ``[start, stop)`` of the first reference step: from the first sample where
    the reference is non-zero (or changes) to the next change.

    Examples
    --------
    >>> first_step([0.0, 1.0, 1.0, 0.5, 0.5])
    (1, 3)
    >>> first_step([2.0, 2.0])
    (0, 2)
    """
    r = np.asarray(reference, dtype=float)
    changes = np.flatnonzero(np.abs(np.diff(r)) > 1e-12) + 1
    start = 0 if r[0] != 0 or not len(changes) else int(changes[0])
    later = changes[changes > start]
    return start, int(later[0]) if len(later) else len(r)


def loop_metrics(run: Trajectory, twin: Trajectory, actuator: Actuator,
                 initial_input: Any = None) -> dict[str, Any]:
    """Metrics of a constrained run against its twin (see the module docstring).

    Returns
    -------
    dict
        ``index`` (2.190, summed over outputs), ``max_limit_violation`` (max of the two
        violations), ``magnitude_violation``, ``rate_violation``, and ``outputs``: per output
        name, ``overshoot``, ``rise_time``, ``settling_time`` of the run and of the twin
        (``None`` where undefined, e.g. no step or never settled).
    """
    violation = limit_violation(run, actuator, initial_input)
    names = run.names.get("y") or [f"y{i + 1}" for i in range(run.y.shape[1])]
    outputs: dict[str, Any] = {}
    for i, name in enumerate(names):
        start, stop = first_step(run.r[:, min(i, run.r.shape[1] - 1)])
        final = float(run.r[start, min(i, run.r.shape[1] - 1)])
        part = slice(start, stop)
        outputs[name] = {
            "step_reference": final,
            "step_window": [float(run.t[start]),
                            float(run.t[stop] if stop < len(run.t) else run.t[-1]
                                  + run.sample_time)],
            **_step_metrics(run.y[part, i], run.t[part], final),
            "unconstrained": _step_metrics(twin.y[part, i], twin.t[part], final),
        }
    return {
        "index": _finite_or_none(performance_index(run.y, twin.y, run.t)),
        "max_limit_violation": max(violation.values()),
        "magnitude_violation": violation["magnitude"],
        "rate_violation": violation["rate"],
        "samples": len(run.t),
        "sample_time": run.sample_time,
        "outputs": outputs,
    }


def run_loop(loop: Loop) -> LoopRun:
    """Simulate ``loop`` constrained and unconstrained and measure the pair."""
    # run_pairs takes the batch fast path for linear loops (same trajectories to 1e-9)
    runs, twins = run_pairs(loop.plant, {"loop": loop.controller}, loop.actuator,
                            {"scenario": loop.scenario})
    run, twin = runs[("loop", "scenario")], twins[("loop", "scenario")]
    metrics = loop_metrics(run, twin, loop.actuator, loop.scenario.initial_input)
    return LoopRun(run, twin, metrics)


def _scalar_series(value: Any, length: int) -> bool:
    try:
        array = np.asarray(value)
    except ValueError:  # ragged (vectors of different sizes per sample)
        return False
    return array.ndim == 1 and array.shape[0] == length and array.dtype != object


def run_frame(result: LoopRun) -> pd.DataFrame:
    """The constrained trajectory with the twin's outputs and inputs as ``*_unconstrained``."""
    run = result.trajectory
    # only per-sample scalar diagnostics become columns (an MPC's info also holds vectors)
    scalars = {key: value for key, value in run.info.items() if _scalar_series(value, len(run.t))}
    frame = replace(run, info=scalars).to_dataframe()
    twin = result.unconstrained
    names = result.trajectory.names
    for i, name in enumerate(names.get("y") or [f"y{i + 1}" for i in range(twin.y.shape[1])]):
        frame[f"{name}_unconstrained"] = twin.y[:, i]
    inputs = names.get("u") or [f"u{i + 1}" for i in range(twin.u_applied.shape[1])]
    for i, name in enumerate(inputs):
        frame[f"{name}_unconstrained"] = twin.u_applied[:, i]
    return frame


def _replace(path: Path, write: Any) -> None:
    temporary = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_run(result: LoopRun, folder: str | Path, title: str = "") -> dict[str, Path]:
    """Write ``trajectory.csv``, ``trajectory.parquet``, ``figure.png`` and ``metrics.json``.

    Each file is written to a temporary name and renamed, so a file is never half-written.

    Returns
    -------
    dict of str to Path
        The files written.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    frame = run_frame(result)
    files = {"trajectory_csv": out / "trajectory.csv",
             "trajectory_parquet": out / "trajectory.parquet",
             "figure": out / "figure.png", "metrics": out / "metrics.json"}
    _replace(files["trajectory_csv"], lambda p: frame.to_csv(p, index=False))
    _replace(files["trajectory_parquet"], lambda p: frame.to_parquet(p, index=False))
    figure = result.trajectory.plot(unconstrained=result.unconstrained)
    if title:
        figure.suptitle(title)
        figure.tight_layout()
    _replace(files["figure"], lambda p: figure.savefig(p, dpi=110, format="png"))
    import matplotlib.pyplot as plt

    plt.close(figure)
    text = json.dumps(result.metrics, indent=2, allow_nan=False) + "\n"
    _replace(files["metrics"], lambda p: p.write_text(text, encoding="utf-8"))
    return files
