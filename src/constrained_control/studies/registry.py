"""The registry of thesis studies: name, title, thesis section and the module that runs it.

A study module exposes ``run(quick: bool = False) -> StudyResult``. Add a study by adding a
line to :data:`STUDIES`.

Examples
--------
>>> from constrained_control.studies.registry import STUDIES
>>> all(info.name == name for name, info in STUDIES.items())
True
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass

from constrained_control.core.errors import InvalidArgumentError
from constrained_control.studies.base import StudyResult


@dataclass(frozen=True)
class StudyInfo:
    """One registered study."""

    name: str
    title: str
    section: str
    module: str


_ENTRIES = [
    StudyInfo(
        "pi_unstable",
        "PI control of an unstable plant with saturation (Fig 1.1)",
        "1.1",
        "constrained_control.studies.pi_unstable",
    ),
    StudyInfo(
        "single_integrator_pi",
        "PI design for a single integrator, t_max (2.178)",
        "2.6.1",
        "constrained_control.studies.single_integrator_pi",
    ),
    StudyInfo(
        "double_tank_pid",
        "Double tank, 2-DoF PID with observer-based AWBT (Figs 2.21-2.24, Tables 2.6-2.8)",
        "2.6.2",
        "constrained_control.studies.double_tank_pid",
    ),
    StudyInfo(
        "double_tank_pole_placement",
        "Double tank, pole placement with AWBT (Figs 2.25-2.26, Table 2.9)",
        "2.6.2",
        "constrained_control.studies.double_tank_pole_placement",
    ),
    StudyInfo("gain_scheduling", "Gain scheduling of a saturated integrator chain (Figs 2.13-2.19)", "2.4.2", "constrained_control.studies.gain_scheduling"),  # noqa: E501
    StudyInfo("rescaling", "Dynamic rescaling with an adaptive Lyapunov level (Fig 2.12)", "2.4.1", "constrained_control.studies.rescaling"),  # noqa: E501
    StudyInfo("double_tank_mpc", "Double tank, constrained predictive control vs AWBT (Figs 2.27-2.28)", "2.6.3", "constrained_control.studies.double_tank_mpc"),  # noqa: E501
    StudyInfo("strategy_comparison", "Comparison of AWBT, MPC, rescaling and gain scheduling (Table 2.5, generated)", "2.5", "constrained_control.studies.strategy_comparison"),  # noqa: E501
    StudyInfo("odometry_calibration", "Odometry auto-calibration, two-step EKF on a realistic robot (Figs 4.2-4.6, Table 4.1)", "4.2.5", "constrained_control.studies.odometry_calibration"),  # noqa: E501
    StudyInfo("posture_stabilization", "Posture stabilization with noisy measurements and filtering (Figs 4.20-4.22, Table 4.3)", "4.4", "constrained_control.studies.posture_stabilization"),  # noqa: E501
    StudyInfo("path_following", "Receding-horizon path following with velocity scaling (Figs 4.12-4.17)", "4.3.6", "constrained_control.studies.path_following"),  # noqa: E501
    StudyInfo("reference_windup", "Reference windup: open-loop time-based vs closed-loop trajectory execution (Figs 3.2-3.4)", "3.2-3.4", "constrained_control.studies.reference_windup"),  # noqa: E501
    StudyInfo("mission", "A mission through the whole library: plan, fused execution, obstacle, posture stabilization (Fig 3.5)", "3.4", "constrained_control.studies.mission"),  # noqa: E501
]

STUDIES: dict[str, StudyInfo] = {entry.name: entry for entry in _ENTRIES}


def available() -> list[StudyInfo]:
    """The registered studies whose module can be imported, in registry order."""
    found = []
    for info in STUDIES.values():
        try:
            importlib.import_module(info.module)
        except ModuleNotFoundError:
            continue
        found.append(info)
    return found


def run_study(name: str, quick: bool = False) -> StudyResult:
    """Run one study by name and time it.

    Parameters
    ----------
    name : str
        A key of :data:`STUDIES`.
    quick : bool
        Run the quick mode (shorter, coarser) of the study.
    """
    if name not in STUDIES:
        raise InvalidArgumentError("name", f"one of {sorted(STUDIES)}", name)
    module = importlib.import_module(STUDIES[name].module)
    start = time.perf_counter()
    result: StudyResult = module.run(quick=quick)
    result.seconds = time.perf_counter() - start
    result.quick = quick
    return result
