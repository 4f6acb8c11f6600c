"""Monte Carlo runs and parameter grids of a user's loop on Dask (``docs/sweeps.md``).

:func:`load_sweep` reads a sweep file, :func:`run_sweep` runs its missing tasks on a Dask
cluster (resumable, one Parquet file per finished task) and :func:`write_summary` writes the
per-parameter summary table and the Monte Carlo band plots.
"""

from constrained_control.sweep.runner import SweepOutcome, load_sweep, run_sweep
from constrained_control.sweep.summary import summary_table, task_table
from constrained_control.sweep.tasks import SweepTask, plan, read_result, run_task
from constrained_control.sweep.write import write_summary

__all__ = [
    "SweepOutcome",
    "SweepTask",
    "load_sweep",
    "plan",
    "read_result",
    "run_sweep",
    "run_task",
    "summary_table",
    "task_table",
    "write_summary",
]
