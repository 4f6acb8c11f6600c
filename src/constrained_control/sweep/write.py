"""Write the summary of a finished sweep: tables (CSV, JSON) and plots (PNG)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from constrained_control.config.sweep import SweepFile
from constrained_control.sweep.runner import SweepOutcome
from constrained_control.sweep.summary import band_figure, metric_figure, summary_table, task_table

__all__ = ["write_summary"]


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):
        return _clean(value.item())
    return value


def _replace(path: Path, write: Any) -> None:
    temporary = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_summary(outcome: SweepOutcome, sweep: SweepFile) -> dict[str, Path]:
    """Write ``tasks.csv``, ``summary.csv``, ``summary.json``, ``metrics.png`` and (with
    trajectories kept) ``bands.png`` into the sweep's folder; return the paths."""
    folder = outcome.folder
    tasks = task_table(outcome.results)
    parameters = list(sweep.grid)
    summary = summary_table(tasks, parameters)
    files = {"tasks": folder / "tasks.csv", "summary_csv": folder / "summary.csv",
             "summary_json": folder / "summary.json", "metrics_figure": folder / "metrics.png"}
    _replace(files["tasks"], lambda p: tasks.to_csv(p, index=False))
    _replace(files["summary_csv"], lambda p: summary.to_csv(p, index=False))
    document = {
        "name": sweep.name, "seed": sweep.seed, "tasks": len(outcome.tasks),
        "grid": {k: list(v) for k, v in sweep.grid.items()}, "draws": sweep.draws,
        "summary": [{k: _clean(v) for k, v in row.items()}
                    for row in summary.to_dict(orient="records")],
    }
    text = json.dumps(document, indent=2, allow_nan=False, default=str) + "\n"
    _replace(files["summary_json"], lambda p: p.write_text(text, encoding="utf-8"))
    figure = metric_figure(summary)
    _replace(files["metrics_figure"], lambda p: figure.savefig(p, dpi=100, format="png"))
    if sweep.options.keep_trajectories:
        bands = band_figure(outcome.results, tasks, sweep.name)
        files["bands"] = folder / "bands.png"
        _replace(files["bands"], lambda p: bands.savefig(p, dpi=100, format="png"))
    return files
