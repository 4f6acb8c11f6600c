"""Run a sweep on Dask: resumable, one Parquet file per finished task.

:func:`run_sweep` plans the tasks (:func:`~constrained_control.sweep.tasks.plan`), skips every
task whose result file already exists, and submits the others to a ``dask.distributed``
cluster: an existing one when given a ``Client`` or a scheduler address, otherwise a
``LocalCluster`` of 2 worker processes with 1 thread each, started and closed here. Each task
writes its own result as it finishes (atomically), so

* an interrupted sweep resumes where it stopped: the rerun computes only the missing tasks;
* a finished sweep is never recomputed: the rerun submits nothing;
* a worker that dies mid-task (killed, out of memory) loses only that attempt: Dask
  reschedules the task on another worker, and a task that raises is retried ``retries``
  times (``client.submit(..., retries=...)``); a task still failing is reported, the others
  finish, and a rerun retries it.

The results folder ``OUT/results/`` holds ``task-<index>-<digest>.parquet``; ``OUT/attempts/``
holds one marker per attempt (how often each task actually ran). The summary (per-parameter
mean and standard deviation of the metrics) and the plots come from
:mod:`constrained_control.sweep.summary` once every task has a result.

Examples
--------
See ``docs/sweeps.md``; :func:`run_sweep` needs a cluster, so its examples live in the tests.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from constrained_control.config.errors import ConfigError, from_validation_error
from constrained_control.config.loader import read_toml
from constrained_control.config.sweep import SweepFile
from constrained_control.sweep.tasks import SweepTask, plan, run_task

__all__ = ["SweepOutcome", "connect", "load_sweep", "pending_tasks", "run_sweep"]

RESULTS = "results"


def load_sweep(path: str | Path) -> SweepFile:
    """Read and validate a sweep file (errors: one-line :class:`ConfigError`)."""
    document = read_toml(path)
    try:
        return SweepFile.model_validate(document)
    except ValidationError as error:
        raise from_validation_error(path, error, SweepFile) from None


@dataclass
class SweepOutcome:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    tasks : list of SweepTask
        Every task of the sweep.
    skipped : list of int
        Tasks whose result existed already (not recomputed).
    computed : list of int
        Tasks run by this call.
    failed : dict of int to str
        Tasks that failed after their retries, with the error.
    results : dict of int to Path
        The result file of every task that has one.
    folder : Path
        The output folder.
    """

    tasks: list[SweepTask]
    skipped: list[int] = field(default_factory=list)
    computed: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    results: dict[int, Path] = field(default_factory=dict)
    folder: Path = Path()

    @property
    def complete(self) -> bool:
        """Every task has a result."""
        return len(self.results) == len(self.tasks)


def pending_tasks(tasks: list[SweepTask], results: Path) -> tuple[list[SweepTask], list[int]]:
    """Tasks without a result file, and the indices of those that have one."""
    pending: list[SweepTask] = []
    done: list[int] = []
    for task in tasks:
        if (results / f"{task.key}.parquet").is_file():
            done.append(task.index)
        else:
            pending.append(task)
    return pending, done


def _write_plan(sweep_file: Path, tasks: list[SweepTask], folder: Path) -> None:
    document = {"sweep_file": str(sweep_file), "tasks": [
        {"index": t.index, "key": t.key, "grid_index": t.grid_index, "draw": t.draw,
         "parameters": t.parameters} for t in tasks]}
    path = folder / "plan.json"
    temporary = path.with_name(f".plan.json.tmp-{os.getpid()}")
    temporary.write_text(json.dumps(document, indent=1, default=str) + "\n", encoding="utf-8")
    os.replace(temporary, path)


def connect(scheduler: str, timeout: float = 5.0) -> Any:
    """A ``distributed.Client`` of the running scheduler at ``scheduler``.

    Raises
    ------
    ConfigError
        Nothing answers there within ``timeout`` seconds (one line, key ``--scheduler``).
    """
    from distributed import Client

    try:
        return Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise ConfigError("--scheduler", "", f"the address of a running Dask scheduler "
                          f"({scheduler}: {' '.join(str(error).split())})") from None


def _cluster(client: Any, scheduler: str | None) -> tuple[Any, list[Any]]:
    """The client to use and what to close afterwards."""
    if client is not None:
        return client, []
    from distributed import Client, LocalCluster

    if scheduler is not None:
        connected = connect(scheduler)
        return connected, [connected]
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    local = Client(cluster)
    return local, [local, cluster]


def run_sweep(
    sweep: SweepFile,
    sweep_file: str | Path,
    out: str | Path,
    *,
    client: Any = None,
    scheduler: str | None = None,
    task_function: Callable[[SweepTask, str], str] = run_task,
    progress: Callable[[SweepTask, str], None] | None = None,
) -> SweepOutcome:
    """Run the missing tasks of a sweep on Dask and collect every result file.

    Parameters
    ----------
    sweep : SweepFile
        The validated sweep file (:func:`load_sweep`).
    sweep_file : str or Path
        Its path (the base scenario is relative to it).
    out : str or Path
        Output folder; results go to ``out/results``.
    client : distributed.Client, optional
        Run on this client's cluster.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); ignored when ``client``
        is given. Neither: a ``LocalCluster`` (2 processes, 1 thread each) for this call.
    task_function : callable
        ``(task, results_folder) -> path``; default :func:`run_task`.
    progress : callable, optional
        Called with ``(task, "skipped" | "done" | "failed")`` as tasks finish.

    Returns
    -------
    SweepOutcome
    """
    folder = Path(out)
    results = folder / RESULTS
    tasks = plan(sweep, sweep_file)
    results.mkdir(parents=True, exist_ok=True)
    _write_plan(Path(sweep_file), tasks, folder)
    pending, done = pending_tasks(tasks, results)
    outcome = SweepOutcome(tasks=tasks, skipped=done, folder=folder)
    if progress is not None:
        for task in tasks:
            if task.index in done:
                progress(task, "skipped")
    if pending:
        from distributed import as_completed

        active, to_close = _cluster(client, scheduler)
        try:
            by_key: dict[str, SweepTask] = {}
            futures = []
            for task in pending:
                # a fresh key per submission: the same task of another output folder (or an
                # earlier call) must never be served from the cluster's memory
                key = f"sweep-{task.key}-{uuid.uuid4().hex[:8]}"
                future = active.submit(task_function, task, str(results), key=key,
                                       retries=sweep.options.retries, pure=False)
                by_key[future.key] = task
                futures.append(future)
            for future in as_completed(futures):
                task = by_key[future.key]
                try:
                    future.result()
                except Exception as error:  # a task that failed after its retries
                    outcome.failed[task.index] = f"{type(error).__name__}: {error}"
                    if progress is not None:
                        progress(task, "failed")
                else:
                    outcome.computed.append(task.index)
                    if progress is not None:
                        progress(task, "done")
        finally:
            for item in to_close:
                item.close()
    outcome.computed.sort()
    for task in tasks:
        path = results / f"{task.key}.parquet"
        if path.is_file():
            outcome.results[task.index] = path
    return outcome
