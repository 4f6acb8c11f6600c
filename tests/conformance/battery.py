"""The conformance battery: the controller contract, checked the same way for every controller.

``check_controller(make, r, y, u_far)`` runs the invariants of DESIGN.md "Controller":
output is pure (calling it twice gives the same value and leaves the state untouched),
``u0`` gives a bumpless start, ``update`` accepts ``u_applied != u_cmd``, the controller is
deterministic, and every shape is right.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from constrained_control.core.controller import Controller


def _snapshot(state: Any) -> Any:
    return copy.deepcopy(state)


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))
    if hasattr(a, "__dataclass_fields__"):
        return all(_equal(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return bool(a == b)


def check_controller(
    make: Callable[[], Controller],
    r: Any,
    y: Any,
    u_far: Any,
    steps: int = 20,
    bumpless: bool = True,
    seed: int = 0,
) -> None:
    """Assert the controller contract for the controller built by ``make``.

    Parameters
    ----------
    make : callable
        Builds a fresh controller (called twice, to check determinism across objects).
    r, y : array_like
        A reference and a measurement to run with (``r`` in the controller's preview shape).
    u_far : array_like
        An applied input different from the command (as after saturation).
    steps : int
        Samples to run.
    bumpless : bool
        Check that ``initial_state(..., u0)`` gives ``output == u0``.
    seed : int
        Seed of the measurement perturbations.
    """
    ctrl = make()
    rng = np.random.default_rng(seed)
    n_u = ctrl.input_size
    assert ctrl.sample_time > 0
    state = ctrl.initial_state(r, y)
    outputs = []
    for _ in range(steps):
        y_k = np.asarray(y, dtype=float) + 0.01 * rng.standard_normal(ctrl.measurement_size)
        before = _snapshot(state)
        u1 = ctrl.output(state, r, y_k)
        u2 = ctrl.output(state, r, y_k)
        assert _equal(state, before), "output() changed the state"
        assert np.shape(u1) == (n_u,), f"output shape {np.shape(u1)} != ({n_u},)"
        assert np.array_equal(u1, u2), "output() is not pure"
        assert np.all(np.isfinite(u1)), "output() not finite for finite input"
        state = ctrl.update(state, r, y_k, np.asarray(u_far, dtype=float))
        outputs.append(np.array(u1))
        info = ctrl.info(state)
        assert isinstance(info, dict)
    # determinism: a second controller object with the same inputs gives the same outputs
    again = make()
    rng = np.random.default_rng(seed)
    state = again.initial_state(r, y)
    for k in range(steps):
        y_k = np.asarray(y, dtype=float) + 0.01 * rng.standard_normal(again.measurement_size)
        np.testing.assert_array_equal(again.output(state, r, y_k), outputs[k])
        state = again.update(state, r, y_k, np.asarray(u_far, dtype=float))
    # a missing sample (non-finite measurement) never poisons the controller (core/controller.py)
    y_missing = np.full(again.measurement_size, np.nan)
    u_missing = again.output(state, r, y_missing)
    assert np.shape(u_missing) == (n_u,)
    assert np.all(np.isnan(u_missing)) or np.all(np.isfinite(u_missing)), u_missing
    after = again.update(state, r, y_missing, np.asarray(u_far, dtype=float))
    after = again.update(after, r, y, np.full(n_u, np.nan))  # a non-finite applied input too
    recovered = again.output(after, r, np.asarray(y, dtype=float))
    assert np.all(np.isfinite(recovered)), "a missing sample poisoned the state"
    if bumpless:
        u0 = np.asarray(u_far, dtype=float)
        start = again.initial_state(r, y, u0)
        np.testing.assert_allclose(
            again.output(start, r, y), u0, atol=1e-9, err_msg="u0 did not give a bumpless start"
        )
