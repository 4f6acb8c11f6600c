"""Exceptions raised by constrained-control on bad input.

Every validation error names the argument and what was expected. They subclass the
standard :class:`ValueError` / :class:`TypeError`, so ``except ValueError`` keeps working.

Examples
--------
>>> from constrained_control.core.errors import DimensionError
>>> try:
...     raise DimensionError("B", "(2, 1)", (3, 1))
... except ValueError as err:
...     print(err)
B: expected shape (2, 1), got (3, 1)
"""

from __future__ import annotations

from typing import Any


class ConstrainedControlError(Exception):
    """Base class of every error raised by the library."""


class InvalidArgumentError(ConstrainedControlError, ValueError):
    """An argument has a wrong value.

    Parameters
    ----------
    argument : str
        Name of the offending argument.
    expected : str
        What was expected, in words.
    got : object, optional
        What was received.
    """

    def __init__(self, argument: str, expected: str, got: Any = None) -> None:
        self.argument = argument
        self.expected = expected
        self.got = got
        message = f"{argument}: expected {expected}"
        if got is not None:
            message += f", got {got!r}"
        super().__init__(message)


class DimensionError(InvalidArgumentError):
    """An array has the wrong shape. ``expected`` is the shape, in words or as a tuple."""

    def __init__(self, argument: str, expected: Any, got: Any = None) -> None:
        InvalidArgumentError.__init__(self, argument, f"shape {expected}", got)


class NonFiniteError(InvalidArgumentError):
    """An array holds NaN or infinity where finite numbers are required."""

    def __init__(self, argument: str) -> None:
        super().__init__(argument, "finite values (no NaN or inf)")


class TimebaseError(InvalidArgumentError):
    """Two objects have incompatible timebases (continuous vs discrete, or different samples)."""


class ArgumentTypeError(ConstrainedControlError, TypeError):
    """An argument has the wrong type."""

    def __init__(self, argument: str, expected: str, got: Any = None) -> None:
        self.argument = argument
        self.expected = expected
        message = f"{argument}: expected {expected}"
        if got is not None:
            message += f", got {type(got).__name__}"
        super().__init__(message)


class DesignError(ConstrainedControlError, ValueError):
    """A design method cannot be applied (for example a singular ``Jr`` for Hanus conditioning)."""
