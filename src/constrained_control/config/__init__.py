"""Scenario files for a user's own loop: TOML read with ``tomllib``, validated with pydantic.

See ``docs/scenarios.md``. :func:`load_scenario` turns a file into library objects
(:class:`Loop`); :func:`run_loop` simulates it beside its unconstrained twin; every problem
in a file is a one-line :class:`ConfigError` naming the file, the key path and what was
expected.
"""

from constrained_control.config.build import Loop, build_loop
from constrained_control.config.errors import ConfigError
from constrained_control.config.loader import (
    apply_overrides,
    load_scenario,
    read_toml,
    validate_scenario,
)
from constrained_control.config.models import ScenarioFile
from constrained_control.config.run import LoopRun, loop_metrics, run_loop, write_run

__all__ = [
    "ConfigError",
    "Loop",
    "LoopRun",
    "ScenarioFile",
    "apply_overrides",
    "build_loop",
    "load_scenario",
    "loop_metrics",
    "read_toml",
    "run_loop",
    "validate_scenario",
    "write_run",
]
