"""Constrained predictive control (thesis Section 2.3, case study 2.6.3).

Examples
--------
>>> from constrained_control.mpc import MPCProblem, PredictiveController
>>> MPCProblem.__name__, PredictiveController.__name__
('MPCProblem', 'PredictiveController')
"""

from constrained_control.mpc.constraints import (
    CombinedInputConstraint,
    InputLimits,
    OutputLimits,
    ReferenceShaping,
    SoftPenalty,
)
from constrained_control.mpc.controller import MPCState, PredictiveController
from constrained_control.mpc.problem import DenseQP, MPCProblem
from constrained_control.mpc.solvers import DaqpSolver, OsqpSolver, QPSolution, WarmStart
from constrained_control.mpc.suboptimal import InterpolationSolver

__all__ = [
    "CombinedInputConstraint",
    "DaqpSolver",
    "DenseQP",
    "InputLimits",
    "InterpolationSolver",
    "MPCProblem",
    "MPCState",
    "OsqpSolver",
    "OutputLimits",
    "PredictiveController",
    "QPSolution",
    "ReferenceShaping",
    "SoftPenalty",
    "WarmStart",
]
