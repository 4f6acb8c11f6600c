"""The schema of sweep files: a base scenario file, a parameter grid, Monte Carlo draws.

A sweep file names a base scenario file (relative to the sweep file) and what to vary, by key
paths into that scenario file (``"controller.gain"``, ``"plant.den[0]"``)::

    base = "first_order_pi.toml"
    seed = 2026                       # the sweep seed

    [grid]                            # every combination of these values
    "controller.gain" = [1.0, 3.0]

    [monte_carlo]                     # draws per grid point
    draws = 8
    [monte_carlo.parameters]
    "plant.den[0]" = { distribution = "uniform", low = 4.0, high = 6.0 }
    "plant.num[0]" = { distribution = "normal", mean = 2.0, std = 0.1 }

Tasks are the grid points times the draws, numbered grid point first. Task ``i`` draws its
parameters (and the seed of the scenario's measurement noise, if it has any) from its own
generator ``numpy.random.default_rng(SeedSequence(seed).spawn(n_tasks)[i])``, so every task is
reproducible on its own, whatever worker runs it and in whatever order.

Examples
--------
>>> sweep = SweepFile.model_validate({"base": "loop.toml", "grid": {"controller.gain": [1, 2]},
...                                   "monte_carlo": {"draws": 3}})
>>> sweep.task_count
6
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = ["DistributionModel", "MonteCarloModel", "SweepFile", "SweepOptionsModel"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class DistributionModel(_Strict):
    """A random parameter: ``normal`` (``mean``, ``std``), ``uniform`` (``low``, ``high``) or
    ``choice`` (``values``)."""

    distribution: Literal["normal", "uniform", "choice"]
    mean: float | None = None
    std: Annotated[float, Field(ge=0)] | None = None
    low: float | None = None
    high: float | None = None
    values: list[Any] | None = None

    @model_validator(mode="after")
    def _parameters(self) -> DistributionModel:
        needed = {"normal": ("mean", "std"), "uniform": ("low", "high"), "choice": ("values",)}
        wanted = needed[self.distribution]
        keys = ("mean", "std", "low", "high", "values")
        given = {k for k in keys if getattr(self, k) is not None}
        if given != set(wanted):
            raise ValueError(f"exactly the keys {' and '.join(wanted)} for distribution = "
                             f'"{self.distribution}"')
        if self.distribution == "uniform" and not (self.low or 0.0) < (self.high or 0.0):
            raise ValueError("low < high")
        if self.distribution == "choice" and not self.values:
            raise ValueError("a non-empty list of values")
        return self

    def draw(self, rng: Any) -> Any:
        """One value drawn with the generator ``rng``."""
        if self.distribution == "normal":
            return float(rng.normal(self.mean, self.std))
        if self.distribution == "uniform":
            return float(rng.uniform(self.low, self.high))
        values = self.values or []
        return values[int(rng.integers(len(values)))]


MAX_TASKS = 100_000  # a sweep file asking for more is refused at validation, before planning


class MonteCarloModel(_Strict):
    """``[monte_carlo]``: ``draws`` runs per grid point with the random ``parameters``."""

    draws: Annotated[int, Field(ge=1)]
    parameters: dict[str, DistributionModel] = Field(default_factory=dict)


class SweepOptionsModel(_Strict):
    """``[options]``: ``retries`` of a failed task (Dask ``retries``), ``keep_trajectories``."""

    retries: Annotated[int, Field(ge=0)] = 2
    keep_trajectories: bool = True


class SweepFile(_Strict):
    """A whole sweep file."""

    base: str
    seed: Annotated[int, Field(ge=0)] = 0
    name: str = ""
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    monte_carlo: MonteCarloModel | None = None
    options: SweepOptionsModel = Field(default_factory=SweepOptionsModel)

    @field_validator("grid")
    @classmethod
    def _non_empty(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in value.items():
            if not values:
                raise ValueError(f"at least one value for {key!r}")
        return value

    @model_validator(mode="after")
    def _something(self) -> SweepFile:
        if self.task_count > MAX_TASKS:
            raise ValueError(f"at most {MAX_TASKS} tasks (grid points times draws), "
                             f"got {self.task_count}")
        if self.monte_carlo is not None:
            both = set(self.grid) & set(self.monte_carlo.parameters)
            if both:
                raise ValueError(f"a key either in grid or in monte_carlo.parameters, not both "
                                 f"({', '.join(sorted(both))})")
        return self

    @property
    def grid_size(self) -> int:
        """Number of grid points (1 without a grid)."""
        size = 1
        for values in self.grid.values():
            size *= len(values)
        return size

    @property
    def draws(self) -> int:
        """Runs per grid point (1 without Monte Carlo)."""
        return self.monte_carlo.draws if self.monte_carlo is not None else 1

    @property
    def task_count(self) -> int:
        """Number of tasks: grid points times draws."""
        return self.grid_size * self.draws
