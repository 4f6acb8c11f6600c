"""Predictions (2.100)-(2.113) against a brute-force simulation of the same model."""

from __future__ import annotations

import numpy as np
import pytest

from constrained_control.core.errors import InvalidArgumentError, TimebaseError
from constrained_control.core.timebase import Continuous, Discrete
from constrained_control.lti.statespace import StateSpace
from constrained_control.mpc.prediction import (
    augment_model,
    control_horizon_matrices,
    filtered_input_prediction,
    predict,
    prediction_matrices,
)


def _random_model(rng: np.random.Generator, n: int = 3, m: int = 2, p: int = 2) -> StateSpace:
    A = rng.normal(size=(n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    return StateSpace(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), None, Discrete(0.5))


def _simulate(A, B, x0, inputs):
    x = np.array(x0, float)
    states = []
    for u in inputs:
        x = A @ x + B @ u
        states.append(x.copy())
    return np.array(states)


@pytest.mark.parametrize("first", [1, 3])
def test_prediction_matrices_equal_simulation(first: int) -> None:
    rng = np.random.default_rng(1)
    sys = _random_model(rng)
    N2 = 7
    F, G = prediction_matrices(sys.A, sys.B, N2, first)
    x0 = rng.normal(size=3)
    U = rng.normal(size=(N2, 2))
    simulated = _simulate(sys.A, sys.B, x0, U)[first - 1 :]
    np.testing.assert_allclose((F @ x0 + G @ U.ravel()).reshape(-1, 3), simulated, atol=1e-12)


@pytest.mark.parametrize("Nu", [0, 2, 6])
def test_control_horizon_hold_equals_simulation_with_held_input(Nu: int) -> None:
    rng = np.random.default_rng(2)
    sys = _random_model(rng)
    N2 = 7
    F, Gu = control_horizon_matrices(sys.A, sys.B, N2, Nu)
    assert Gu.shape == (N2 * 3, (Nu + 1) * 2)
    x0 = rng.normal(size=3)
    moves = rng.normal(size=(Nu + 1, 2))
    full = np.array([moves[min(i, Nu)] for i in range(N2)])  # (2.105) hold after Nu
    np.testing.assert_allclose(
        (F @ x0 + Gu @ moves.ravel()).reshape(-1, 3), _simulate(sys.A, sys.B, x0, full), atol=1e-12
    )


def test_control_horizon_zero_blocking() -> None:
    rng = np.random.default_rng(3)
    sys = _random_model(rng)
    F, Gu = control_horizon_matrices(sys.A, sys.B, 6, 2, blocking="zero")
    x0 = rng.normal(size=3)
    moves = rng.normal(size=(3, 2))
    full = np.vstack([moves, np.zeros((3, 2))])
    np.testing.assert_allclose(
        (F @ x0 + Gu @ moves.ravel()).reshape(-1, 3), _simulate(sys.A, sys.B, x0, full), atol=1e-12
    )


@pytest.mark.parametrize("integral", [False, True])
@pytest.mark.parametrize("delta_input", [False, True])
def test_augmented_predictions_equal_brute_force(integral: bool, delta_input: bool) -> None:
    rng = np.random.default_rng(4)
    sys = _random_model(rng)
    N2, Nu = 8, 3
    aug = augment_model(sys, integral=integral, delta_input=delta_input)
    pred = predict(aug, N2, Nu)
    x0, z0, u_prev = rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)
    moves = rng.normal(size=(Nu + 1, 2))
    refs = rng.normal(size=(N2, 2))
    # brute force on the plant itself: build u, step x and z by their definitions
    if delta_input:
        du = np.vstack([moves, np.zeros((N2 - Nu - 1, 2))])  # (2.88)
        u = u_prev + np.cumsum(du, axis=0)
    else:
        u = np.array([moves[min(i, Nu)] for i in range(N2)])
    x, z = x0.copy(), z0.copy()
    expected = []
    for i in range(N2):
        z = z + refs[i] - sys.C @ x  # z(k+1) = z(k) + r(k) - y(k)
        x = sys.A @ x + sys.B @ u[i]
        parts = [x]
        if integral:
            parts.append(z)
        if delta_input:
            parts.append(u[i])
        expected.append(np.concatenate(parts))
    xa = aug.state(x0, z0, u_prev)
    np.testing.assert_allclose(pred.states(xa, moves.ravel(), refs), np.array(expected), atol=1e-10)
    np.testing.assert_allclose(pred.inputs(xa, moves.ravel()), u, atol=1e-12)


def test_filtered_input_equals_filter_simulation() -> None:
    rng = np.random.default_rng(5)
    Au, Bu = np.array([[0.7, 0.1], [0.0, 0.5]]), rng.normal(size=(2, 1))
    Cu, Du = rng.normal(size=(1, 2)), np.array([[0.3]])
    Fu, Gf = filtered_input_prediction(Au, Bu, Cu, Du, 5)
    xu, U = rng.normal(size=2), rng.normal(size=5)
    x, expected = xu.copy(), []
    for u in U:
        expected.append(float((Cu @ x + Du @ [u])[0]))  # (2.112)
        x = Au @ x + Bu @ [u]
    np.testing.assert_allclose(Fu @ xu + Gf @ U, expected, atol=1e-12)


def test_validation() -> None:
    with pytest.raises(InvalidArgumentError, match="control_horizon"):
        control_horizon_matrices([[1.0]], [[1.0]], 3, 3)
    with pytest.raises(InvalidArgumentError, match="first"):
        prediction_matrices([[1.0]], [[1.0]], 3, 4)
    with pytest.raises(TimebaseError):
        augment_model(StateSpace([[-1.0]], [[1.0]], [[1.0]], None, Continuous()))
