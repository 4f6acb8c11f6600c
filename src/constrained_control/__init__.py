"""constrained-control: control of systems with constraints (after M. Bak, DTU 2000).

The names most loops need are available at the top level::

    import constrained_control as cc
    plant = cc.LinearPlant(A, B, C)
    run = cc.simulate(plant, controller, cc.Actuator(0.0, 1.0), cc.Scenario(900.0, reference=1.0))

Examples
--------
>>> import constrained_control as cc
>>> cc.Actuator(0.0, 1.0).saturate([2.0])
array([1.])
"""

from constrained_control.awbt.statespace import (
    StateSpaceController,
    TwoDofController,
    observer_controller,
    pid_controller,
)
from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller, ControllerRunner
from constrained_control.core.plant import InputSaturatedPlant, LinearPlant, NonlinearPlant
from constrained_control.core.polytope import Polytope
from constrained_control.core.timebase import Continuous, Discrete
from constrained_control.lti.statespace import StateSpace, discretize
from constrained_control.sim.batch import simulate_batch
from constrained_control.sim.metrics import overshoot, performance_index, rise_time, settling_time
from constrained_control.sim.scenario import GaussianNoise, Scenario, UniformNoise, steps
from constrained_control.sim.simulator import simulate, simulate_unconstrained
from constrained_control.sim.trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "Actuator",
    "Continuous",
    "Controller",
    "ControllerRunner",
    "Discrete",
    "GaussianNoise",
    "InputSaturatedPlant",
    "LinearPlant",
    "NonlinearPlant",
    "Polytope",
    "Scenario",
    "StateSpace",
    "StateSpaceController",
    "Trajectory",
    "TwoDofController",
    "UniformNoise",
    "discretize",
    "observer_controller",
    "overshoot",
    "performance_index",
    "pid_controller",
    "rise_time",
    "settling_time",
    "simulate",
    "simulate_batch",
    "simulate_unconstrained",
    "steps",
]
