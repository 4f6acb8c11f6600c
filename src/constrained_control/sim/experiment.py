"""Constrained runs beside their unconstrained twins, and tables of the index (2.190).

The thesis measures anti-windup by the error between the constrained response and the
unconstrained one. :func:`index_table` runs every controller through every experiment with
the actuator and without it, and returns the indices over each experiment's window — the
raw material of Tables 2.6-2.9. Linear loops go through the batch fast path
(:func:`~constrained_control.sim.batch.simulate_batch`) in one call; others run one by one.

Examples
--------
>>> from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.core.plant import LinearPlant
>>> from constrained_control.sim.scenario import Scenario
>>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[1.0]], [[2.0]], [[2.0]])
>>> ctrls = {"none": StateSpaceController(pi, None, 0.1),
...          "M=1": StateSpaceController(pi, [[1.0]], 0.1)}
>>> table = index_table(LinearPlant([[-1.0]], [[1.0]], [[1.0]]), ctrls, Actuator(-1, 1),
...                     {"step": (Scenario(20.0, reference=1.5), None)})
>>> bool(table.loc["M=1", "step"] < table.loc["none", "step"])
True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pandas as pd

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.metrics import performance_index
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import (
    as_plant,
    simulate,
    simulate_unconstrained,
    unconstrained_controller,
)
from constrained_control.sim.trajectory import Trajectory


def _is_linear(model: Any, controllers: list[Controller]) -> bool:
    return isinstance(model, LinearPlant) and all(
        callable(getattr(c, "linear_law", None)) and not getattr(c, "preview", 0)
        for c in controllers
    )


def run_pairs(
    plant: Any,
    controllers: Mapping[str, Controller],
    actuator: Actuator,
    scenarios: Mapping[str, Scenario],
    unconstrained: Controller | None = None,
    twins: Mapping[str, Trajectory] | None = None,
) -> tuple[dict[tuple[str, str], Trajectory], dict[tuple[str, str], Trajectory]]:
    """Run every controller on every scenario, constrained and unconstrained.

    Parameters
    ----------
    plant : Plant or python-control system
        The plant.
    controllers : mapping name -> Controller
        The designs to compare.
    actuator : Actuator
        The limits of the constrained runs.
    scenarios : mapping name -> Scenario
        The experiments.
    unconstrained : Controller, optional
        One controller whose unconstrained response serves as the twin of every design (for
        anti-windup designs of one linear controller the twin does not depend on ``M``).
        Without it, each controller gets its own twin.
    twins : mapping scenario name -> Trajectory, optional
        Shared twins already computed (with ``unconstrained``); they are reused, not rerun.

    Returns
    -------
    (constrained, twins) : two dicts keyed by ``(controller name, scenario name)``
    """
    model = as_plant(plant)
    names = list(controllers)
    free = Actuator.unconstrained(model.n_inputs)
    jobs: list[tuple[str, str, Controller, Actuator, Scenario, str]] = []
    for s_name, scenario in scenarios.items():
        for c_name in names:
            jobs.append(("run", c_name, controllers[c_name], actuator, scenario, s_name))
        if unconstrained is not None:
            jobs.append(
                ("twin", "*", unconstrained_controller(unconstrained), free, scenario, s_name)
            )
        else:
            for c_name in names:
                jobs.append(
                    (
                        "twin",
                        c_name,
                        unconstrained_controller(controllers[c_name]),
                        free,
                        scenario,
                        s_name,
                    )
                )
    ctrls = [job[2] for job in jobs]
    if _is_linear(model, ctrls) and len({c.sample_time for c in ctrls}) == 1:
        results = simulate_batch(model, ctrls, [j[3] for j in jobs], [j[4] for j in jobs])
    else:
        results = [
            simulate(model, j[2], j[3], j[4])
            if j[0] == "run"
            else simulate_unconstrained(model, j[2], j[4])
            for j in jobs
        ]
    runs: dict[tuple[str, str], Trajectory] = {}
    pairs: dict[tuple[str, str], Trajectory] = {}
    if unconstrained is not None and twins is not None:
        for s_name in scenarios:
            if s_name in twins:
                pairs.update({(name, s_name): twins[s_name] for name in names})
    for job, traj in zip(jobs, results, strict=True):
        kind, c_name, _, _, _, s_name = job
        if kind == "run":
            runs[(c_name, s_name)] = traj
        elif c_name == "*":
            for name in names:
                pairs[(name, s_name)] = traj
        else:
            pairs[(c_name, s_name)] = traj
    return runs, pairs


def index_table(
    plant: Any,
    controllers: Mapping[str, Controller],
    actuator: Actuator,
    columns: Mapping[str, tuple[Scenario, tuple[float, float] | None]],
    unconstrained: Controller | None = None,
) -> pd.DataFrame:
    """Index (2.190) of every controller (rows) in every experiment window (columns).

    Parameters
    ----------
    plant, controllers, actuator, unconstrained
        As for :func:`run_pairs`.
    columns : mapping column name -> (Scenario, window)
        Each column is a scenario and the window ``[t0, t1)`` the index is taken over
        (``None``: the whole run). Columns that share a scenario object are simulated once.

    Returns
    -------
    pandas.DataFrame
        Absolute indices; divide each column by its minimum for the thesis's normed errors.
    """
    scenarios: dict[str, Scenario] = {}
    key_of: dict[str, str] = {}
    for column, (scenario, _) in columns.items():
        for key, known in scenarios.items():
            if known is scenario:
                key_of[column] = key
                break
        else:
            scenarios[column] = scenario
            key_of[column] = column
    runs, twins = run_pairs(plant, controllers, actuator, scenarios, unconstrained)
    table = pd.DataFrame(index=list(controllers), columns=list(columns), dtype=float)
    for column, (_, window) in columns.items():
        key = key_of[column]
        for name in controllers:
            run, twin = runs[(name, key)], twins[(name, key)]
            table.loc[name, column] = performance_index(run.y, twin.y, run.t, window)
    return table


def normed_table(table: pd.DataFrame) -> pd.DataFrame:
    """Each column divided by its smallest entry, with a last row ``min(I)`` (Tables 2.6-2.9).

    Examples
    --------
    >>> t = normed_table(pd.DataFrame({"A": [2.0, 4.0]}, index=["x", "y"]))
    >>> t["A"].tolist()
    [1.0, 2.0, 2.0]
    """
    minimum = table.min(axis=0)
    out = table / minimum
    out.loc["min(I)"] = minimum
    return out


def rank_string(column: Mapping[str, float] | pd.Series, decimals: int = 2) -> str:
    """Names from best (smallest) to worst, ``=`` where the values agree to ``decimals``.

    This is how the rankings of Tables 2.6-2.9 are compared with the thesis: at the printed
    precision, ties included.

    Examples
    --------
    >>> rank_string({"Ma": 1.111, "Ms": 1.0, "Mh": 1.108})
    'Ms < Ma = Mh'
    """
    values = {str(name): round(float(v), decimals) for name, v in dict(column).items()}
    items = sorted(values.items(), key=lambda kv: (kv[1], kv[0]))
    parts: list[str] = []
    last = None
    for name, value in items:
        if last is not None and value == last:
            parts[-1] += f" = {name}"
        else:
            parts.append(name)
        last = value
    return " < ".join(parts)
