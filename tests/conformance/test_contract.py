"""Every controller of the library passes the conformance battery.

Controllers added by other modules register here through ``CASES``; a module that is not
written yet is skipped with its name, so the list shows what is covered.
"""

import importlib
import re
from pathlib import Path

import numpy as np
import pytest

from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.controller import Controller, StaticGain
from constrained_control.lti.linear_law import LinearLaw, LinearLawController
from tests.conformance.battery import check_controller

PID = TwoDofController(
    [[0, 0], [0, -1 / 3]], [[1], [-5 / 3]], [[1], [-5 / 3]], [[0.125, 5]], [[26.5]], [[30.0]]
)
MIMO = TwoDofController(
    np.diag([-1.0, -2.0]), np.eye(2), np.eye(2), [[1.0, 0.5], [0.0, 1.0]], np.eye(2), 2 * np.eye(2)
)


CASES = {
    "StaticGain": (lambda: StaticGain(2.0, 0.1), [1.0], [0.0], [0.3]),
    "LinearLawController": (
        lambda: LinearLawController(
            LinearLaw([[0.9]], [[0.1]], [[-0.1]], [[0.05]], [[1.0]], [[1.0]], [[-1.0]]), 0.1
        ),
        [1.0],
        [0.2],
        [0.0],
    ),
    "StateSpaceController(PID, Ms)": (
        lambda: StateSpaceController(PID, [[0.05161], [-0.05768]], sample_time=0.01),
        [1.0],
        [0.0],
        [1.0],
    ),
    "StateSpaceController(MIMO)": (
        lambda: StateSpaceController(MIMO, np.eye(2), sample_time=0.1),
        [1.0, -1.0],
        [0.0, 0.0],
        [0.5, 0.5],
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_core_controllers_conform(name):
    make, r, y, u_far = CASES[name]
    check_controller(make, r, y, u_far)


def _library_controllers():
    """Every concrete Controller subclass defined in the package."""
    import inspect
    import pkgutil

    import constrained_control

    for module in pkgutil.walk_packages(constrained_control.__path__, "constrained_control."):
        importlib.import_module(module.name)
    found, stack = set(), [Controller]
    while stack:
        cls = stack.pop()
        for sub in cls.__subclasses__():
            stack.append(sub)
            if (sub.__module__.startswith("constrained_control.") and not inspect.isabstract(sub)
                    and not sub.__name__.startswith("_")):
                found.add(sub)
    return found


def test_every_library_controller_runs_the_battery():
    """Each controller class is put through check_controller somewhere in tests/.

    The battery runs next to each controller's own tests (tests/awbt/test_pid.py, ...); this
    guard fails when a new controller class is added without it.
    """
    root = Path(__file__).resolve().parents[1]
    texts = [p.read_text(encoding="utf-8") for p in root.rglob("test_*.py")]
    battery_files = [t for t in texts if "check_controller(" in t]
    missing = sorted(
        f"{cls.__module__}.{cls.__name__}"
        for cls in _library_controllers()
        if not any(re.search(rf"\b{cls.__name__}\b", t) for t in battery_files)
    )
    assert missing == []
