"""Actuator invariants (1.2)-(1.3), tested over random limits and commands."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from constrained_control.core.actuator import Actuator

finite = st.floats(-100, 100, allow_nan=False)


@st.composite
def actuator_and_signal(draw):
    n = draw(st.integers(1, 3))
    lo = np.array([draw(st.floats(-10, 0)) for _ in range(n)])
    hi = lo + np.array([draw(st.floats(0, 10)) for _ in range(n)])
    rate = np.array([draw(st.floats(0.01, 5)) for _ in range(n)])
    dt = draw(st.floats(0.01, 1.0))
    commands = np.array([[draw(finite) for _ in range(n)] for _ in range(draw(st.integers(1, 30)))])
    start = np.array([draw(st.floats(-20, 20)) for _ in range(n)])  # may be off limits
    return Actuator(lo, hi, -rate, rate), dt, commands, start


@settings(max_examples=200, deadline=None)
@given(actuator_and_signal())
def test_rate_and_magnitude_invariants(case):
    act, dt, commands, start = case
    prev = start
    for command in commands:
        applied = act.apply(command, prev, dt)
        inside = (prev >= act.u_min) & (prev <= act.u_max)
        # the step never exceeds the rate limit
        assert np.all(np.abs(applied - prev) <= act.du_max * dt + 1e-9)
        # from inside the limits, the result stays inside them
        assert np.all(applied[inside] >= act.u_min[inside] - 1e-12)
        assert np.all(applied[inside] <= act.u_max[inside] + 1e-12)
        # off limits, it moves toward them as fast as the rate allows (never away)
        dist_before = np.maximum(act.u_min - prev, prev - act.u_max).clip(0)
        dist_after = np.maximum(act.u_min - applied, applied - act.u_max).clip(0)
        assert np.all(dist_after <= dist_before + 1e-12)
        # a command already feasible passes through unchanged
        lo, hi = act.rate_bounds(prev, dt)
        feasible = 0.5 * (lo + hi)
        np.testing.assert_allclose(act.apply(feasible, prev, dt), feasible)
        prev = applied


@given(st.lists(finite, min_size=1, max_size=5))
def test_magnitude_saturation_is_clip(values):
    act = Actuator(-1.0, 2.0, size=len(values))
    np.testing.assert_array_equal(act.saturate(values), np.clip(values, -1.0, 2.0))


def test_rate_saturation_example_from_thesis_valve():
    # "full speed change from 0 to 1 takes minimum 3 seconds" (2.6.3): 1/3 per second
    valve = Actuator(0.0, 1.0, rate_lower=-1 / 3, rate_upper=1 / 3)
    u, out = np.zeros(1), []
    for _ in range(4):
        u = valve.apply([1.0], u, 1.0)
        out.append(float(u[0]))
    np.testing.assert_allclose(out, [1 / 3, 2 / 3, 1.0, 1.0])


def test_nan_command_holds_previous_input():
    act = Actuator(-1.0, 1.0)
    np.testing.assert_array_equal(act.apply([np.nan], [0.4], 0.1), [0.4])
    np.testing.assert_array_equal(act.apply([np.nan]), [0.0])


def test_as_positive_rejects_booleans_by_name():
    # True would otherwise be read as 1.0 (e.g. a sample time or a transfer time of 1 s)
    from constrained_control.core.errors import ArgumentTypeError
    from constrained_control.core.validation import as_positive

    with pytest.raises(ArgumentTypeError, match="transfer_time"):
        as_positive(True, "transfer_time")
    assert as_positive(0.5, "transfer_time") == 0.5
