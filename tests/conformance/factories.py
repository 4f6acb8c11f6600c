"""Factories of the controllers of every package, for the conformance battery.

Each entry maps a name to a function returning ``(make, r, y, u_far, bumpless)``. Add one line
per new controller class; the battery in ``test_contract.py`` runs them all.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

REGISTRY: dict[str, Callable[[], tuple[Any, ...]]] = {}
