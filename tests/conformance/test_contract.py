"""Every controller of the library passes the conformance battery.

Controllers added by other modules register here through ``CASES``; a module that is not
written yet is skipped with its name, so the list shows what is covered.
"""

import importlib

import numpy as np
import pytest

from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import StaticGain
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


# Controllers of the other packages: (module, factory function in tests/conformance/factories.py)
FACTORIES = importlib.import_module("tests.conformance.factories")


@pytest.mark.parametrize("name", sorted(FACTORIES.REGISTRY))
def test_library_controllers_conform(name):
    make, r, y, u_far, bumpless = FACTORIES.REGISTRY[name]()
    check_controller(make, r, y, u_far, bumpless=bumpless)


def test_actuator_object_unused_by_contract():
    # the contract never needs the actuator: the simulator owns it
    assert Actuator(0, 1).size == 1
