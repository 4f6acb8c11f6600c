"""Timebases: a system runs in continuous time or in discrete time with a sample time.

A timebase is a type, never a sentinel such as ``dt=0`` or ``dt=True``.

Examples
--------
>>> from constrained_control.core.timebase import Continuous, Discrete
>>> Discrete(0.1).sample_time
0.1
>>> Continuous().is_discrete
False
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from constrained_control.core.errors import ArgumentTypeError
from constrained_control.core.validation import as_positive


@dataclass(frozen=True)
class Continuous:
    """Continuous time: the system is a differential equation."""

    @property
    def is_discrete(self) -> bool:
        """False: continuous time."""
        return False


@dataclass(frozen=True)
class Discrete:
    """Discrete time with a fixed sample time.

    Parameters
    ----------
    sample_time : float
        Seconds between samples, > 0.

    Examples
    --------
    >>> Discrete(0.01)
    Discrete(sample_time=0.01)
    """

    sample_time: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "sample_time", as_positive(self.sample_time, "sample_time"))

    @property
    def is_discrete(self) -> bool:
        """True: discrete time."""
        return True


Timebase = Continuous | Discrete


def check_timebase(value: Any, name: str = "timebase") -> Timebase:
    """Return ``value`` if it is a timebase, else raise a clear error.

    Examples
    --------
    >>> check_timebase(Discrete(1.0))
    Discrete(sample_time=1.0)
    """
    if not isinstance(value, Continuous | Discrete):
        raise ArgumentTypeError(name, "Continuous() or Discrete(sample_time)", value)
    return value
