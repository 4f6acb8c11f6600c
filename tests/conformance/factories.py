"""Factories of the controllers of every package, for the conformance battery.

Each entry maps a name to a function returning ``(make, r, y, u_far, bumpless)``. Add one line
per new controller class; the battery in ``test_contract.py`` runs them all.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

REGISTRY: dict[str, Callable[[], tuple[Any, ...]]] = {}


def _gain_scheduling() -> tuple[Any, ...]:
    from constrained_control.core.actuator import Actuator
    from constrained_control.nonlinear.gain_scheduling import GainSchedulingController

    gain = [1.0, 2.1213203435596424, 3.0, 2.1213203435596424]  # (2.171)
    return (lambda: GainSchedulingController(gain, Actuator(-1.0, 1.0), sample_time=0.01),
            [0.0], [5.0, 1.0, 0.0, 0.0], [-1.0], False)


def _rescaling() -> tuple[Any, ...]:
    from constrained_control.core.actuator import Actuator
    from constrained_control.nonlinear.rescaling import RescalingController

    return (lambda: RescalingController.double_integrator(0.5, 1.0, Actuator(-1.0, 1.0)),
            [0.0], [10.0, 1.0], [-1.0], False)


REGISTRY["GainSchedulingController"] = _gain_scheduling
REGISTRY["RescalingController"] = _rescaling
