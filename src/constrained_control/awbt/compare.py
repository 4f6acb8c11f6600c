"""The AWBT design assistant: rank anti-windup gains on a user's plant (Tables 2.6-2.9).

:func:`compare` runs a linear 2-DoF controller with several choices of the anti-windup gain
``M`` (by default the designs of :mod:`constrained_control.awbt.design`: Astrom with given
poles, Kapoor, Hanus, the slowest closed-loop poles, and no anti-windup) through a set of
scenarios with the actuator's limits, and measures each run by the index (2.190) against the
unconstrained twin (the same loop and scenario without limits)::

    I = 1/(N2 - N1 + 1) sum_{i=N1}^{N2} |y(i) - y_u(i)|                       (2.190)

Each column (a scenario, or a time window of one) is divided by its smallest entry, the
thesis's "normed error", and the row ``min(I)`` holds that smallest entry (Tables 2.6-2.9).
:func:`search_gain` goes one step further: it minimizes the summed index over the placement of
``eig(F - M H)``, starting from the slowest-poles rule, and reports whether it beats it.

Sampling: the controllers are discretized at ``sample_time`` with the hold of
:mod:`constrained_control.awbt.framework`, by default ``"mismatch"``: with inactive limits every
design then *is* the linear controller, so all designs share one unconstrained twin exactly, as
in the thesis's continuous-time comparison (at ``sample_time = 0.01`` the double-tank tables come
out as in DETAILS.md 1.6). ``hold="applied"`` is the discretization of
:class:`~constrained_control.awbt.statespace.StateSpaceController`; each design then has its own
twin.

Examples
--------
>>> import numpy as np
>>> from constrained_control.awbt.statespace import TwoDofController
>>> from constrained_control.awbt.compare import compare
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.core.plant import LinearPlant
>>> from constrained_control.sim.scenario import Scenario
>>> pid = TwoDofController(F=[[0, 0], [0, -1 / 3]], Gr=[[1], [-5 / 3]], Gy=[[1], [-5 / 3]],
...                        H=[[0.125, 5]], Jr=[[26.5]], Jy=[[30]])
>>> plant = LinearPlant([[-0.015, 0], [0.015, -0.015]], [[0.05], [0]], [[0, 1]])
>>> result = compare(pid, plant, Actuator(0, 1), {"Reference": Scenario(300.0, reference=1.0)},
...                  astrom_poles=[-0.05, -0.05], sample_time=0.1)
>>> result.ranking[0], result.ranking[-1]
('Ms', 'no AWBT')
>>> float(result.normed.loc["Ms", "Reference"])
1.0
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import scipy.optimize

from constrained_control.awbt.design import (
    AwbtDesign,
    astrom_gain,
    design_from_gain,
    hanus_gain,
    kapoor_gain,
    place_gain,
    slowest_poles,
    slowest_poles_gain,
)
from constrained_control.awbt.framework import HOLDS, KothareController
from constrained_control.awbt.statespace import TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import (
    ArgumentTypeError,
    DesignError,
    InvalidArgumentError,
)
from constrained_control.core.validation import as_positive
from constrained_control.sim.experiment import run_pairs
from constrained_control.sim.metrics import performance_index
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import as_plant
from constrained_control.sim.trajectory import Trajectory

__all__ = ["Comparison", "GainSearch", "compare", "default_designs", "search_gain"]

NO_AWBT = "no AWBT"
MIN_ROW = "min(I)"


# -- inputs ------------------------------------------------------------------------------------
def _scenarios(scenarios: Any) -> dict[str, Scenario]:
    if isinstance(scenarios, Scenario):
        return {scenarios.name or "scenario": scenarios}
    if isinstance(scenarios, Mapping):
        items = dict(scenarios)
    elif isinstance(scenarios, Sequence) and not isinstance(scenarios, str):
        items = {}
        for i, s in enumerate(scenarios):
            name = getattr(s, "name", "") or f"scenario {i}"
            if name in items:
                name = f"{name} ({i})"
            items[name] = s
    else:
        raise ArgumentTypeError(
            "scenarios", "a Scenario, a sequence or a mapping of them", scenarios
        )
    if not items:
        raise InvalidArgumentError("scenarios", "at least one scenario")
    for name, s in items.items():
        if not isinstance(s, Scenario):
            raise ArgumentTypeError(f"scenarios[{name!r}]", "a Scenario", s)
    return items


def _window(value: Any, name: str) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(name, "a window (t0, t1)", value) from exc
    if not t0 < t1:
        raise InvalidArgumentError(name, "a window (t0, t1) with t0 < t1", value)
    return t0, t1


def _columns(
    scenarios: dict[str, Scenario], windows: Any
) -> list[tuple[str, str, tuple[float, float] | None]]:
    """``(column name, scenario name, window)`` for every column of the table."""
    if windows is None:
        return [(name, name, None) for name in scenarios]
    if not isinstance(windows, Mapping) or not windows:
        raise ArgumentTypeError("windows", "a mapping of window name to (t0, t1)", windows)
    per_scenario = all(isinstance(v, Mapping) for v in windows.values())
    columns: list[tuple[str, str, tuple[float, float] | None]] = []
    if per_scenario:
        for scenario_name, table in windows.items():
            if scenario_name not in scenarios:
                raise InvalidArgumentError(
                    "windows", f"keys among the scenario names {list(scenarios)}", scenario_name
                )
            for window_name, value in table.items():
                label = window_name if len(windows) == 1 else f"{scenario_name}: {window_name}"
                columns.append((label, scenario_name, _window(value, f"windows[{window_name!r}]")))
        return columns
    for scenario_name in scenarios:
        for window_name, value in windows.items():
            label = window_name if len(scenarios) == 1 else f"{scenario_name}: {window_name}"
            columns.append((label, scenario_name, _window(value, f"windows[{window_name!r}]")))
    return columns


def default_designs(
    controller: TwoDofController, plant: Any, astrom_poles: Any = None
) -> tuple[dict[str, AwbtDesign], dict[str, str]]:
    """The thesis's candidate gains: ``Ma`` (if poles given), ``Mk``, ``Mh``, ``Ms``, no AWBT.

    A method that does not apply to the controller (for example Hanus with a singular ``Jr``)
    is left out, with the reason in the second dictionary.

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    plant : LinearPlant, StateSpace or python-control system
        The plant.
    astrom_poles : array_like, optional
        Poles for the Astrom and Rundqwist design ``Ma``.

    Returns
    -------
    designs : dict of str to AwbtDesign
    skipped : dict of str to str

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[0.0]], [[2.0]])
    >>> designs, skipped = default_designs(pi, ([[-1.0]], [[1.0]], [[1.0]]))
    >>> list(designs), list(skipped)
    (['Mk', 'Ms', 'no AWBT'], ['Mh'])
    """
    system = getattr(plant, "system", plant)
    makers: list[tuple[str, Any]] = []
    if astrom_poles is not None:
        makers.append(("Ma", lambda: astrom_gain(controller, astrom_poles)))
    makers += [
        ("Mk", lambda: kapoor_gain(controller, system)),
        ("Mh", lambda: hanus_gain(controller)),
        ("Ms", lambda: slowest_poles_gain(controller, system)),
        (NO_AWBT, lambda: design_from_gain(controller, None, "none")),
    ]
    designs: dict[str, AwbtDesign] = {}
    skipped: dict[str, str] = {}
    for name, make in makers:
        try:
            designs[name] = make()
        except DesignError as exc:
            skipped[name] = str(exc)
    return designs, skipped


def _designs(controller: TwoDofController, designs: Any) -> dict[str, AwbtDesign]:
    if isinstance(designs, AwbtDesign):
        designs = [designs]
    if isinstance(designs, Mapping):
        items = dict(designs)
    elif isinstance(designs, Sequence) and not isinstance(designs, str):
        items = {}
        for i, d in enumerate(designs):
            if not isinstance(d, AwbtDesign):
                raise ArgumentTypeError(f"designs[{i}]", "an AwbtDesign (or use a mapping)", d)
            items[d.method if d.method not in items else f"{d.method} ({i})"] = d
    else:
        raise ArgumentTypeError("designs", "a mapping of name to AwbtDesign or gain M", designs)
    if not items:
        raise InvalidArgumentError("designs", "at least one design")
    out: dict[str, AwbtDesign] = {}
    for name, value in items.items():
        out[str(name)] = (
            value if isinstance(value, AwbtDesign) else design_from_gain(controller, value, "user")
        )
    return out


# -- running -----------------------------------------------------------------------------------
def _evaluate(
    controller: TwoDofController,
    model: Any,
    actuator: Actuator,
    scenarios: dict[str, Scenario],
    columns: list[tuple[str, str, tuple[float, float] | None]],
    gains: dict[str, Any],
    sample_time: float,
    hold: str,
    twins: dict[str, Trajectory] | None = None,
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, Trajectory]], dict[str, Trajectory]]:
    """Index of every (design, column); returns indices, runs and the shared twins."""
    controllers = {
        name: KothareController(controller, M, None, sample_time=sample_time, hold=hold)
        for name, M in gains.items()
    }
    # With the mismatch hold every design equals the plain controller while unsaturated, so
    # one unconstrained twin per scenario serves all designs.
    shared = (
        KothareController(controller, None, None, sample_time=sample_time, hold=hold)
        if hold == "mismatch" else None
    )
    runs, pairs = run_pairs(model, controllers, actuator, scenarios, unconstrained=shared,
                            twins=twins if shared is not None else None)
    constrained: dict[str, dict[str, Trajectory]] = {
        d: {s: runs[(d, s)] for s in scenarios} for d in gains
    }
    indices: dict[str, dict[str, float]] = {}
    for d in gains:
        indices[d] = {}
        for label, s, window in columns:
            run, twin = runs[(d, s)], pairs[(d, s)]
            indices[d][label] = performance_index(run.y, twin.y, run.t, window)
    twin_cache = {s: pairs[(next(iter(gains)), s)] for s in scenarios} if shared else {}
    return indices, constrained, twin_cache


def _eig_text(values: np.ndarray) -> str:
    parts = []
    for v in values:
        if abs(v.imag) < 1e-12:
            parts.append(f"{v.real:.4g}")
        else:
            parts.append(f"{v.real:.4g}{v.imag:+.4g}j")
    return ", ".join(parts)


@dataclass(frozen=True, eq=False)
class Comparison:
    """Result of :func:`compare`.

    Parameters
    ----------
    indices : pandas.DataFrame
        Index (2.190) of every design (rows) in every column (scenario or window).
    normed : pandas.DataFrame
        ``indices`` divided column-wise by the column minimum, plus the row ``"min(I)"``
        (Tables 2.6-2.9).
    table : pandas.DataFrame
        ``normed`` with the columns ``"eig(F - MH)"`` and ``"stable"``.
    ranking : list of str
        Design names, best first, by the mean normed error over the columns.
    designs : dict of str to AwbtDesign
        The designs compared.
    skipped : dict of str to str
        Default designs that did not apply, with the reason.
    trajectories : dict
        ``trajectories[design][scenario]``: the constrained runs (when kept).
    unconstrained : dict
        ``unconstrained[scenario]``: the shared unconstrained twins (hold ``"mismatch"``).
    """

    indices: pd.DataFrame
    normed: pd.DataFrame
    table: pd.DataFrame
    ranking: list[str]
    designs: dict[str, AwbtDesign]
    skipped: dict[str, str] = field(default_factory=dict)
    trajectories: dict[str, dict[str, Trajectory]] = field(default_factory=dict)
    unconstrained: dict[str, Trajectory] = field(default_factory=dict)

    @property
    def best(self) -> str:
        """Name of the best design."""
        return self.ranking[0]


def compare(
    controller: TwoDofController,
    plant: Any,
    actuator: Actuator,
    scenarios: Any,
    designs: Any = None,
    windows: Any = None,
    sample_time: float = 0.01,
    *,
    astrom_poles: Any = None,
    hold: str = "mismatch",
    keep_trajectories: bool = False,
) -> Comparison:
    """Compare anti-windup gains on a plant by the normed index of Tables 2.6-2.9.

    Parameters
    ----------
    controller : TwoDofController
        The linear 2-DoF design ``(F, Gr, Gy, H, Jr, Jy)``.
    plant : LinearPlant, NonlinearPlant or python-control system
        The plant (a linear plant runs on the batch fast path).
    actuator : Actuator
        The limits.
    scenarios : Scenario, sequence of Scenario or mapping of name to Scenario
        The experiments (a sequence is named by ``Scenario.name``).
    designs : mapping of name to AwbtDesign or gain M, or sequence of AwbtDesign, optional
        Default :func:`default_designs` (``Ma`` with ``astrom_poles`` if given, ``Mk``, ``Mh``,
        ``Ms``, ``"no AWBT"``).
    windows : mapping, optional
        Time windows ``[t0, t1)`` of the index: ``{name: (t0, t1)}`` applied to every
        scenario, or ``{scenario: {name: (t0, t1)}}``. Default: one column per scenario, whole
        run.
    sample_time : float
        Sample time of the runs (0.01 s emulates the thesis's continuous-time loop for the
        double tank).
    astrom_poles : array_like, optional
        Poles for the default Astrom design.
    hold : {"mismatch", "applied"}
        Discretization hold (module docstring).
    keep_trajectories : bool
        Keep the runs in the result.

    Returns
    -------
    Comparison

    Examples
    --------
    See the module docstring.
    """
    if not isinstance(controller, TwoDofController):
        raise ArgumentTypeError("controller", "a TwoDofController", controller)
    if not isinstance(actuator, Actuator):
        raise ArgumentTypeError("actuator", "an Actuator", actuator)
    if hold not in HOLDS:
        raise InvalidArgumentError("hold", "'applied' or 'mismatch'", hold)
    dt = as_positive(sample_time, "sample_time")
    model = as_plant(plant)
    named = _scenarios(scenarios)
    columns = _columns(named, windows)
    skipped: dict[str, str] = {}
    if designs is None:
        chosen, skipped = default_designs(controller, model, astrom_poles)
    else:
        chosen = _designs(controller, designs)
    gains = {name: d.M for name, d in chosen.items()}
    indices, runs, twins = _evaluate(controller, model, actuator, named, columns, gains, dt, hold)

    labels = [c[0] for c in columns]
    frame = pd.DataFrame.from_dict(indices, orient="index")[labels]
    minimum = frame.min(axis=0)
    normed = frame / minimum
    score = normed.mean(axis=1)
    ranking = [str(name) for name in score.sort_values(kind="stable").index]
    normed_table = pd.concat([normed, minimum.to_frame(MIN_ROW).T])
    table = normed_table.copy()
    table["eig(F - MH)"] = [_eig_text(chosen[n].eigenvalues) for n in normed.index] + [""]
    table["stable"] = [bool(chosen[n].stable) for n in normed.index] + [None]
    return Comparison(
        indices=frame,
        normed=normed_table,
        table=table,
        ranking=ranking,
        designs=chosen,
        skipped=skipped,
        trajectories=runs if keep_trajectories else {},
        unconstrained=twins if keep_trajectories else {},
    )


# -- search over the placement of eig(F - M H) ----------------------------------------------------
@dataclass(frozen=True, eq=False)
class GainSearch:
    """Result of :func:`search_gain`.

    Parameters
    ----------
    design : AwbtDesign
        The best gain found (method ``"search"``).
    index : float
        Its summed index (over all columns).
    slowest : AwbtDesign
        The slowest-poles design the search started from.
    slowest_index : float
        Its summed index.
    improved : bool
        ``index < slowest_index``: the search beat the slowest-poles rule.
    evaluations : int
        Number of evaluated placements.
    indices : dict of str to float
        Per-column index of the best design.
    """

    design: AwbtDesign
    index: float
    slowest: AwbtDesign
    slowest_index: float
    improved: bool
    evaluations: int
    indices: dict[str, float]


def _poles_from(theta: np.ndarray, layout: list[str]) -> np.ndarray:
    # "pair": sigma +/- i omega with sigma = -exp(theta_0), omega = |theta_1|;
    # "real": -exp(theta_0). Every parameter vector gives stable, conjugate-closed poles.
    poles: list[complex] = []
    i = 0
    for kind in layout:
        if kind == "pair":
            sigma, omega = -np.exp(theta[i]), abs(theta[i + 1])
            poles += [complex(sigma, omega), complex(sigma, -omega)]
            i += 2
        else:
            poles.append(complex(-np.exp(theta[i])))
            i += 1
    return np.asarray(poles)


def _parameters(start: np.ndarray, parametrization: str) -> tuple[np.ndarray, list[str]]:
    values = np.sort_complex(np.asarray(start, dtype=complex))
    if np.any(values.real >= 0):
        raise DesignError("start: the search needs stable starting poles (Re < 0)")
    layout: list[str] = []
    theta: list[float] = []
    if parametrization == "real":
        for v in values:
            layout.append("real")
            theta.append(float(np.log(abs(v))))
        return np.asarray(theta), layout
    pairs = [v for v in values if v.imag > 1e-12]
    reals = [v for v in values if abs(v.imag) <= 1e-12]
    if parametrization == "pair":
        if len(values) % 2:
            raise InvalidArgumentError("parametrization", "'pair' needs an even controller order")
        reals_sorted = sorted(reals, key=lambda v: v.real)
        while len(reals_sorted) >= 2:                    # two real poles -> a pair at their mean
            a, b = reals_sorted.pop(), reals_sorted.pop()
            pairs.append(complex((a.real + b.real) / 2, 0.0))
        reals = []
    for v in pairs:
        layout.append("pair")
        theta += [float(np.log(-v.real)), float(abs(v.imag))]
    for v in reals:
        layout.append("real")
        theta.append(float(np.log(-v.real)))
    return np.asarray(theta), layout


def search_gain(
    controller: TwoDofController,
    plant: Any,
    actuator: Actuator,
    scenarios: Any,
    windows: Any = None,
    sample_time: float = 0.01,
    *,
    parametrization: str = "auto",
    start: Any = None,
    max_evaluations: int = 60,
    hold: str = "mismatch",
    tolerance: float = 1e-3,
) -> GainSearch:
    """Minimize the summed index (2.190) over the placement of ``eig(F - M H)``.

    The poles are parametrized so that every trial is stable: complex pairs
    ``-exp(a) +/- i |w|`` and real poles ``-exp(a)``. Nelder-Mead (SciPy) starts from the
    slowest closed-loop poles (the thesis's rule, :func:`slowest_poles_gain`) unless
    ``start`` is given; the result is never worse than the start.

    Parameters
    ----------
    controller : TwoDofController
        The linear design.
    plant : LinearPlant or python-control system
        The plant.
    actuator : Actuator
        The limits.
    scenarios : Scenario, sequence or mapping
        As for :func:`compare`.
    windows : mapping, optional
        As for :func:`compare`.
    sample_time : float
        Sample time of the runs.
    parametrization : {"auto", "pair", "real"}
        ``"auto"``: the structure of the start (pairs stay pairs, real poles stay real);
        ``"pair"``: complex pairs (which may become double real poles, ``w = 0``); ``"real"``:
        real poles only.
    start : array_like, optional
        Starting poles, shape ``(nc,)``.
    max_evaluations : int
        Budget of index evaluations (each runs every scenario once).
    hold : {"mismatch", "applied"}
        Discretization hold.
    tolerance : float
        Relative tolerance on the index for Nelder-Mead.

    Returns
    -------
    GainSearch

    Examples
    --------
    >>> from constrained_control.awbt.statespace import TwoDofController
    >>> from constrained_control.core.actuator import Actuator
    >>> from constrained_control.core.plant import LinearPlant
    >>> from constrained_control.sim.scenario import Scenario
    >>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[1.0]], [[2.0]], [[2.0]])
    >>> found = search_gain(pi, LinearPlant([[-1.0]], [[1.0]], [[1.0]]), Actuator(-1, 1),
    ...                     Scenario(10.0, reference=1.0), sample_time=0.05, max_evaluations=15)
    >>> found.index <= found.slowest_index
    True
    """
    if not isinstance(controller, TwoDofController):
        raise ArgumentTypeError("controller", "a TwoDofController", controller)
    if parametrization not in ("auto", "pair", "real"):
        raise InvalidArgumentError("parametrization", "'auto', 'pair' or 'real'", parametrization)
    if hold not in HOLDS:
        raise InvalidArgumentError("hold", "'applied' or 'mismatch'", hold)
    budget = int(max_evaluations)
    if budget < 1:
        raise InvalidArgumentError("max_evaluations", "a positive number", max_evaluations)
    dt = as_positive(sample_time, "sample_time")
    model = as_plant(plant)
    named = _scenarios(scenarios)
    columns = _columns(named, windows)
    system = getattr(model, "system", model)
    slowest = slowest_poles_gain(controller, system)
    first = slowest_poles(controller, system) if start is None else np.asarray(start, complex)
    theta0, layout = _parameters(first, parametrization)

    twins: dict[str, Trajectory] = {}
    cache: dict[tuple[float, ...], tuple[float, dict[str, float], AwbtDesign]] = {}

    def evaluate_design(design: AwbtDesign) -> tuple[float, dict[str, float]]:
        with np.errstate(over="ignore", invalid="ignore"):
            indices, _, shared = _evaluate(controller, model, actuator, named, columns,
                                           {"trial": design.M}, dt, hold, twins)
        twins.update(shared)
        values = indices["trial"]
        return float(sum(values.values())), values

    def objective(theta: np.ndarray) -> float:
        key = tuple(np.round(theta, 12))
        if key not in cache:
            poles = _poles_from(theta, layout)
            try:
                design = place_gain(controller, poles, method="search")
            except DesignError:
                cache[key] = (np.inf, {}, slowest)
                return np.inf
            total, values = evaluate_design(design)
            if not np.isfinite(total):
                total = np.inf
            cache[key] = (total, values, design)
        return cache[key][0]

    slowest_total, slowest_values = evaluate_design(slowest)
    scipy.optimize.minimize(
        objective, theta0, method="Nelder-Mead",
        options={"maxfev": budget, "xatol": 1e-4, "fatol": tolerance * slowest_total},
    )
    best_total, best_values, best_design = slowest_total, slowest_values, slowest
    for total, values, design in cache.values():
        if total < best_total:
            best_total, best_values, best_design = total, values, design
    if best_design is slowest:
        best_design = design_from_gain(controller, slowest.M, "search", "no better placement found")
    return GainSearch(
        design=best_design,
        index=best_total,
        slowest=slowest,
        slowest_index=slowest_total,
        improved=bool(best_total < slowest_total),
        evaluations=len(cache) + 1,
        indices=best_values,
    )
