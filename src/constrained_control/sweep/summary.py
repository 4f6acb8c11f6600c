"""Summary of a finished sweep: per-task metrics, per-parameter statistics, plots.

:func:`task_table` reads the metrics of every task result (one row per task: its parameters,
the index (2.190) against the unconstrained twin, the largest limit violation, and the step
metrics of the first output). :func:`summary_table` gives, for each swept parameter and each
of its values, the mean and standard deviation of the metrics over the tasks with that value
(over everything when nothing is gridded). :func:`band_figure` draws the Monte Carlo bands:
per grid point, the mean output over the draws with the band mean +/- one standard
deviation and the min-max envelope, beside the mean unconstrained output.

Examples
--------
>>> import pandas as pd
>>> tasks = pd.DataFrame({"controller.gain": [1.0, 1.0, 2.0], "index": [0.1, 0.3, 0.2]})
>>> table = summary_table(tasks, ["controller.gain"], ["index"])
>>> table[["value", "tasks", "index_mean"]].to_dict("list")
{'value': [1.0, 2.0], 'tasks': [2, 1], 'index_mean': [0.2, 0.2]}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.sweep.tasks import NOISE_SEED, read_result

__all__ = ["METRICS", "band_figure", "metric_figure", "summary_table", "task_table"]

METRICS = ["index", "max_limit_violation", "overshoot", "rise_time", "settling_time"]


def task_table(results: Mapping[int, Path]) -> pd.DataFrame:
    """One row per task: ``task``, ``grid_index``, ``draw``, parameters, metrics."""
    rows = []
    for index in sorted(results):
        record = read_result(results[index])
        metrics = record["metrics"]
        first: dict[str, Any] = next(iter(metrics.get("outputs", {}).values()), {})
        row: dict[str, Any] = {"task": record["index"], "grid_index": record["grid_index"],
                               "draw": record["draw"]}
        row.update(record["parameters"])
        row["index"] = metrics.get("index")
        row["max_limit_violation"] = metrics.get("max_limit_violation")
        for name in ("overshoot", "rise_time", "settling_time"):
            row[name] = first.get(name)
        rows.append(row)
    frame = pd.DataFrame(rows)
    for name in METRICS:
        if name in frame:
            frame[name] = pd.to_numeric(frame[name], errors="coerce")
    return frame


def summary_table(tasks: pd.DataFrame, parameters: Sequence[str],
                  metrics: Sequence[str] = tuple(METRICS)) -> pd.DataFrame:
    """Mean and standard deviation (``ddof=1``; NaN for one task) of each metric per value of
    each parameter; one row ``parameter="all"`` when ``parameters`` is empty."""
    columns = [m for m in metrics if m in tasks]
    rows = []
    groups: list[tuple[str, Any, pd.DataFrame]] = []
    if parameters:
        for name in parameters:
            for value, part in tasks.groupby(name, sort=True):
                groups.append((name, value, part))
    else:
        groups.append(("all", "", tasks))
    for name, value, part in groups:
        row: dict[str, Any] = {"parameter": name, "value": value, "tasks": len(part)}
        for metric in columns:
            series = part[metric].astype(float)
            row[f"{metric}_mean"] = float(series.mean())
            row[f"{metric}_std"] = float(series.std(ddof=1)) if len(series) > 1 else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def band_figure(results: Mapping[int, Path], tasks: pd.DataFrame, title: str = "") -> Any:
    """Monte Carlo bands of the first output, one panel per grid point (at most 6)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    grid_points = sorted(tasks["grid_index"].unique())[:6]
    figure = Figure(figsize=(7, 2.4 * len(grid_points)))
    axes = figure.subplots(len(grid_points), 1, squeeze=False)[:, 0]
    parameter_columns = [c for c in tasks.columns if "." in c and c != NOISE_SEED]
    for axis, grid_index in zip(axes, grid_points, strict=False):
        members = tasks[tasks["grid_index"] == grid_index]["task"]
        frames = [read_result(results[int(i)], trajectory=True)["trajectory"] for i in members]
        frames = [f for f in frames if len(f)]
        if not frames:
            continue
        output = next(c for c in frames[0].columns if c.endswith("_measured"))
        output = output.removesuffix("_measured")
        t = frames[0]["t"].to_numpy()
        length = min(len(f) for f in frames)
        y = np.vstack([f[output].to_numpy()[:length] for f in frames])
        twin = np.vstack([f[f"{output}_unconstrained"].to_numpy()[:length] for f in frames])
        t = t[:length]
        mean, std = y.mean(axis=0), y.std(axis=0)
        axis.fill_between(t, y.min(axis=0), y.max(axis=0), alpha=0.2, color="C0",
                          label="min-max")
        axis.fill_between(t, mean - std, mean + std, alpha=0.4, color="C0", label="mean ± std")
        axis.plot(t, mean, color="C0", label=f"{output} (mean of {len(frames)})")
        axis.plot(t, twin.mean(axis=0), "--", color="C1", label="unconstrained (mean)")
        first = tasks[tasks["grid_index"] == grid_index].iloc[0]
        grid_text = ", ".join(f"{c} = {first[c]:.4g}" if isinstance(first[c], float)
                              else f"{c} = {first[c]}" for c in parameter_columns
                              if tasks.groupby("grid_index")[c].nunique().max() <= 1)
        axis.set_title(grid_text or f"grid point {grid_index}", fontsize="small")
        axis.set_ylabel(output)
        axis.legend(loc="best", fontsize="x-small")
    axes[-1].set_xlabel("time (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


def metric_figure(summary: pd.DataFrame, metric: str = "index") -> Any:
    """Mean +/- std of ``metric`` against each swept parameter."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    names = list(dict.fromkeys(summary["parameter"]))
    figure = Figure(figsize=(4 * len(names), 3))
    axes = figure.subplots(1, len(names), squeeze=False)[0]
    for axis, name in zip(axes, names, strict=True):
        part = summary[summary["parameter"] == name]
        x = np.arange(len(part)) if name == "all" else pd.to_numeric(part["value"],
                                                                     errors="coerce")
        axis.errorbar(x, part[f"{metric}_mean"], yerr=part[f"{metric}_std"].fillna(0.0),
                      marker="o", capsize=3)
        axis.set_xlabel(name)
        axis.set_ylabel(f"{metric} (mean ± std)")
    figure.tight_layout()
    return figure
