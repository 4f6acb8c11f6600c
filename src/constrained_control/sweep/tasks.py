"""The tasks of a sweep: planning them from a sweep file, and running one.

:func:`plan` expands a sweep file into :class:`SweepTask` values: one per grid point and
Monte Carlo draw, each with the scenario document it runs (the base scenario file with the
task's values set), validated up front so a bad value is reported before anything runs.
:func:`run_task` runs one task (constrained run and unconstrained twin,
:func:`~constrained_control.config.run.run_loop`) and writes its result as one Parquet file,
atomically (a temporary file, then ``os.replace``): a result file exists only when complete.

Each task file is named ``task-<index>-<digest>.parquet``; the digest is a hash of what the
task computes (its scenario document and seed), so a finished task is recognized on a rerun,
and a task whose inputs changed is not mistaken for a finished one.

Examples
--------
>>> import pathlib, tempfile
>>> from constrained_control.config.sweep import SweepFile
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "loop.toml").write_text('''
... [plant]
... num = [1.0]
... den = [1.0, 1.0]
... [actuator]
... lower = -1.0
... upper = 1.0
... [controller]
... type = "pid"
... gain = 2.0
... integral_time = 1.0
... sample_time = 0.1
... [scenario]
... duration = 5.0
... reference = 0.5
... ''')
>>> sweep = SweepFile.model_validate({"base": "loop.toml", "grid": {"controller.gain": [1, 4]}})
>>> tasks = plan(sweep, folder / "sweep.toml")
>>> [task.parameters for task in tasks]
[{'controller.gain': 1}, {'controller.gain': 4}]
>>> path = run_task(tasks[1], folder / "results")
>>> read_result(path)["metrics"]["max_limit_violation"]
0.0
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from constrained_control.config.build import build_loop
from constrained_control.config.errors import ConfigError
from constrained_control.config.loader import apply_overrides, read_toml, validate_scenario
from constrained_control.config.run import run_frame, run_loop
from constrained_control.config.sweep import SweepFile

__all__ = ["ATTEMPTS", "METADATA_KEY", "SweepTask", "plan", "read_result", "run_task"]

METADATA_KEY = b"constrained_control.sweep_task"
ATTEMPTS = "attempts"  # sibling folder of the results: one marker file per task attempt
NOISE_SEED = "scenario.noise.seed"


@dataclass(frozen=True)
class SweepTask:
    """One run of a sweep.

    Parameters
    ----------
    index : int
        Position in the sweep (grid point major, draw minor).
    grid_index, draw : int
        The grid point and the Monte Carlo draw.
    parameters : dict
        The values this task sets, by key path (grid and drawn values, and the noise seed).
    document : dict
        The full scenario document the task runs.
    base_file : str
        The base scenario file (for error messages).
    seed_entropy : list of int
        ``SeedSequence(...).spawn(n)[index]`` as ``(entropy, spawn_key)``, for the record.
    digest : str
        Hash of ``document`` (what is computed).
    keep_trajectory : bool
        Write the trajectory rows into the result (needed for the Monte Carlo bands).
    """

    index: int
    grid_index: int
    draw: int
    parameters: dict[str, Any]
    document: dict[str, Any]
    base_file: str
    seed_entropy: tuple[int, tuple[int, ...]]
    digest: str
    keep_trajectory: bool = True

    @property
    def key(self) -> str:
        """``task-<index>-<digest>``: the result's file name without extension."""
        return f"task-{self.index:05d}-{self.digest}"


def _digest(document: dict[str, Any]) -> str:
    text = json.dumps(document, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def plan(sweep: SweepFile, sweep_file: str | Path) -> list[SweepTask]:
    """All tasks of ``sweep``, with their documents validated.

    Parameters
    ----------
    sweep : SweepFile
        The validated sweep file.
    sweep_file : str or Path
        Its path (``base`` is relative to its folder).

    Raises
    ------
    ConfigError
        The base file is unusable, a key path does not exist in it, or a task's values are
        refused (the message names the sweep key and the task).
    """
    sweep_path = Path(sweep_file)
    base_path = (sweep_path.parent / sweep.base).resolve() if not Path(sweep.base).is_absolute() \
        else Path(sweep.base)
    if not base_path.is_file():
        raise ConfigError(sweep_path, "base", "an existing scenario file (relative to the sweep "
                          "file)", str(base_path))
    base = read_toml(base_path)
    base_file = str(base_path)
    validate_scenario(base, base_file)
    has_noise = isinstance(base.get("scenario"), dict) and "noise" in base["scenario"]
    names = list(sweep.grid)
    points = list(itertools.product(*(sweep.grid[name] for name in names))) if names else [()]
    random = sweep.monte_carlo.parameters if sweep.monte_carlo is not None else {}
    draws = sweep.draws
    children = np.random.SeedSequence(sweep.seed).spawn(len(points) * draws)
    tasks: list[SweepTask] = []
    for index, child in enumerate(children):
        grid_index, draw = divmod(index, draws)
        rng = np.random.default_rng(child)
        parameters: dict[str, Any] = dict(zip(names, points[grid_index], strict=True))
        for name, distribution in random.items():
            parameters[name] = distribution.draw(rng)
        if has_noise and NOISE_SEED not in parameters:
            parameters[NOISE_SEED] = int(child.generate_state(1, np.uint32)[0])
        grid_values = {k: v for k, v in parameters.items() if k in sweep.grid}
        other_values = {k: v for k, v in parameters.items() if k not in sweep.grid}
        document = apply_overrides(base, grid_values, sweep_path, "grid")
        document = apply_overrides(document, other_values, sweep_path, "monte_carlo.parameters")
        where = ", ".join(f"{k} = {v!r}" for k, v in parameters.items() if k != NOISE_SEED)
        try:
            build_loop(validate_scenario(document, base_file), base_file)
        except ConfigError as error:
            culprit = next((k for k in parameters
                            if error.key.startswith(k.split("[")[0]) or k.startswith(error.key)),
                           None)
            key = (f'{"grid" if culprit in sweep.grid else "monte_carlo.parameters"}'
                   f'["{culprit}"]' if culprit else f"task {index}")
            raise ConfigError(
                sweep_path, key, f"values the base scenario accepts (task {index}: "
                f"{where or 'no values'}; {error})") from None
        tasks.append(SweepTask(
            index=index, grid_index=grid_index, draw=draw, parameters=parameters,
            document=document, base_file=base_file,
            seed_entropy=(int(child.entropy), tuple(child.spawn_key)),  # type: ignore[arg-type]
            digest=_digest({"document": document, "parameters": parameters}),
            keep_trajectory=sweep.options.keep_trajectories,
        ))
    return tasks


def _atomic_parquet(table: pa.Table, path: Path) -> None:
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        pq.write_table(table, temporary)
        os.replace(temporary, path)  # the result appears complete, or not at all
    finally:
        temporary.unlink(missing_ok=True)


def mark_attempt(task: SweepTask, results: Path) -> Path:
    """Write the marker of one attempt at ``task`` (``attempts/<key>.<pid>.<uuid>``)."""
    folder = results.parent / ATTEMPTS
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / f"{task.key}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    marker.touch()
    return marker


def run_task(task: SweepTask, results: str | Path) -> str:
    """Run one task and write ``results/<task.key>.parquet``; return that path.

    The file holds the trajectory (when ``keep_trajectory``: the constrained run with the
    twin's ``*_unconstrained`` columns) and, in its schema metadata, the task's index,
    parameters and metrics as JSON (read with :func:`read_result`). A marker of the attempt
    is written to the sibling folder ``attempts/`` first (how often each task ran).
    """
    folder = Path(results)
    folder.mkdir(parents=True, exist_ok=True)
    mark_attempt(task, folder)
    loop = build_loop(validate_scenario(task.document, task.base_file), task.base_file)
    result = run_loop(loop)
    frame = run_frame(result) if task.keep_trajectory else run_frame(result).iloc[:0]
    record = {"index": task.index, "grid_index": task.grid_index, "draw": task.draw,
              "key": task.key, "parameters": task.parameters, "metrics": result.metrics,
              "seed": {"entropy": str(task.seed_entropy[0]),
                       "spawn_key": list(task.seed_entropy[1])}}
    table = pa.Table.from_pandas(frame, preserve_index=False)
    metadata = dict(table.schema.metadata or {})
    metadata[METADATA_KEY] = json.dumps(record, allow_nan=False, default=str).encode("utf-8")
    table = table.replace_schema_metadata(metadata)
    path = folder / f"{task.key}.parquet"
    _atomic_parquet(table, path)
    return str(path)


def read_result(path: str | Path, trajectory: bool = False) -> dict[str, Any]:
    """The record of a task result file (``index``, ``parameters``, ``metrics``, ...);
    with ``trajectory=True`` also its rows under ``"trajectory"`` (a DataFrame)."""
    schema = pq.read_schema(path)
    record: dict[str, Any] = json.loads((schema.metadata or {})[METADATA_KEY])
    if trajectory:
        record["trajectory"] = pq.read_table(path).to_pandas()
    return record
