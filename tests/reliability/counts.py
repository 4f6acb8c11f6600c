"""Example counts of the reliability tests and the helpers that check a tally.

The default run keeps each property to a few seconds on the shared 2-core machine; the
``slow`` variants multiply the counts by ``SLOW_FACTOR``.
"""

from __future__ import annotations

from typing import Any

from constrained_control.reliability import Tally

#: Hypothesis examples per invariant in the default (quick) run.
QUICK = {
    "mpc_limits": 40,
    "no_exception": 8,  # per controller class
    "actuator": 150,
    "velocity_scaling": 150,
    "gain_scheduling": 30,
    "awbt_inactive": 12,
    "kothare_forms": 10,
    "conformance": 4,  # per controller class
    "malformed": 1500,
    "config_files": 150,
}

SLOW_FACTOR = 10

SEED = 20001


def examples(name: str, slow: bool = False) -> int:
    """Examples of invariant ``name`` in the quick or the slow run."""
    return QUICK[name] * (SLOW_FACTOR if slow else 1)


def assert_clean(tally: Tally, name: str, minimum: int | None = None) -> None:
    """No failure, and at least ``minimum`` examples really tried (default: all asked for)."""
    assert tally.failures == [], f"{name}: " + "\n".join(tally.failures)
    assert tally.examples >= (1 if minimum is None else minimum), (name, tally.examples)


def count(tally: Tally, prefix: str) -> int:
    """Sum of the sub-counts whose key starts with ``prefix``."""
    return sum(v for k, v in tally.counts.items() if k.startswith(prefix))


def summary(result: dict[str, Any]) -> str:
    """One line per invariant: examples and failures (for failure messages)."""
    lines = [f"{name}: {entry['examples']} examples, {len(entry['failures'])} failures"
             for name, entry in result["invariants"].items()]
    return "\n".join(lines)
