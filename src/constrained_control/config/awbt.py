"""The AWBT design assistant on a scenario file: :func:`~constrained_control.awbt.compare.compare`
(and :func:`~constrained_control.awbt.compare.search_gain`) on the user's plant and experiment.

The scenario's ``statespace`` controller gives the linear design ``(F, G, H, J)``; the
candidates are the thesis's gains (Astrom with ``[awbt] astrom_poles``, Kapoor, Hanus, the
slowest closed-loop poles, none). Each is run on the scenario with the actuator and measured
by the index (2.190) against the shared unconstrained twin, over the ``[awbt] windows``
(Tables 2.6-2.9: each column divided by its smallest entry, row ``min(I)``). The rankings per
column are written as the thesis prints them (``Ms < Ma < Mh < Mk < no AWBT``, ties at two
decimals as ``=``).

Examples
--------
>>> from constrained_control.config.build import build_loop
>>> from constrained_control.config.models import ScenarioFile
>>> doc = ScenarioFile.model_validate({
...     "plant": {"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]]},
...     "actuator": {"lower": -1.0, "upper": 1.0},
...     "controller": {"type": "statespace", "sample_time": 0.05, "matrices": {
...         "F": [[0.0]], "Gr": [[1.0]], "Gy": [[1.0]], "H": [[1.0]], "Jr": [[2.0]],
...         "Jy": [[2.0]]}},
...     "scenario": {"duration": 10.0, "reference": 1.5}})
>>> result = assistant(build_loop(doc))
>>> result.comparison.ranking[-1]
'no AWBT'
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from constrained_control.awbt.compare import Comparison, compare, search_gain
from constrained_control.config.build import Loop
from constrained_control.config.errors import ConfigError, from_library_error
from constrained_control.core.errors import ConstrainedControlError
from constrained_control.sim.experiment import rank_string

__all__ = ["AssistantResult", "assistant", "write_assistant"]


@dataclass(frozen=True, eq=False)
class AssistantResult:
    """The comparison, the ranking of each column, and the search (with ``--search``)."""

    comparison: Comparison
    rankings: dict[str, str]
    search: dict[str, Any] | None
    scenario: str


def _eig_text(values: Any) -> str:
    parts = []
    for v in np.asarray(values, dtype=complex):
        parts.append(f"{v.real:.4g}" if abs(v.imag) < 1e-12 else f"{v.real:.4g}{v.imag:+.4g}j")
    return ", ".join(parts)


def assistant(loop: Loop, file: str | Path = "<scenario>", search: bool = False
              ) -> AssistantResult:
    """Compare the anti-windup designs on ``loop`` (see the module docstring).

    Raises
    ------
    ConfigError
        The controller is not a ``statespace`` one (there is no ``F, G, H, J`` to give ``M``).
    """
    if loop.two_dof is None:
        raise ConfigError(file, "controller.type", '"statespace" for the AWBT assistant (it '
                          "compares choices of M on a 2-DoF controller F, G, H, J)",
                          loop.document.controller.type)
    options = loop.document.awbt
    spec = loop.document.controller
    poles = options.astrom_poles
    if poles is None and getattr(spec, "anti_windup", None) == "astrom":
        poles = getattr(spec, "poles", None)
    sample_time = options.sample_time or loop.sample_time
    name = loop.scenario.name or "scenario"
    keys = list(type(options).model_fields)
    try:
        comparison = compare(loop.two_dof, loop.plant, loop.actuator, {name: loop.scenario},
                             windows=options.windows, sample_time=sample_time,
                             astrom_poles=poles)
    except (ConstrainedControlError, ValueError) as error:
        raise from_library_error(file, "awbt", error, keys,
                                 aliases={"poles": "astrom_poles"}) from None
    designs = comparison.normed.drop(index="min(I)")
    rankings = {str(column): rank_string(designs[column]) for column in designs.columns}
    found: dict[str, Any] | None = None
    if search:
        result = search_gain(loop.two_dof, loop.plant, loop.actuator, {name: loop.scenario},
                             windows=options.windows, sample_time=sample_time,
                             max_evaluations=options.max_evaluations)
        found = {"eigenvalues": _eig_text(result.design.eigenvalues),
                 "M": np.asarray(result.design.M).tolist(), "index": result.index,
                 "slowest_index": result.slowest_index, "improved": result.improved,
                 "evaluations": result.evaluations, "stable": bool(result.design.stable)}
    return AssistantResult(comparison, rankings, found, str(file))


def _number(value: Any) -> Any:
    number = float(value)
    return number if math.isfinite(number) else None


def write_assistant(result: AssistantResult, folder: str | Path) -> dict[str, Path]:
    """Write ``awbt.csv`` (the normed table with eigenvalues) and ``awbt.json``."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    comparison = result.comparison
    columns = [str(c) for c in comparison.indices.columns]
    designs = []
    for name, design in comparison.designs.items():
        designs.append({
            "name": name, "method": design.method, "M": np.asarray(design.M).tolist(),
            "eigenvalues": _eig_text(design.eigenvalues), "stable": bool(design.stable),
            "normed": {c: _number(comparison.normed.loc[name, c]) for c in columns},
            "index": {c: _number(comparison.indices.loc[name, c]) for c in columns},
        })
    document = {"scenario": result.scenario, "columns": columns, "designs": designs,
                "min_index": {c: _number(comparison.normed.loc["min(I)", c]) for c in columns},
                "ranking": comparison.ranking, "rankings": result.rankings,
                "skipped": comparison.skipped, "search": result.search}
    files = {"csv": out / "awbt.csv", "json": out / "awbt.json"}
    for key, write in (("csv", lambda p: comparison.table.to_csv(p, index_label="design")),
                       ("json", lambda p: p.write_text(json.dumps(document, indent=2,
                                                                  allow_nan=False) + "\n",
                                                       encoding="utf-8"))):
        path = files[key]
        temporary = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        try:
            write(temporary)
            os.replace(temporary, path)
        finally:
            temporary.unlink(missing_ok=True)
    return files
