"""Calibration filters (4.11)-(4.21), Appendix A, and the one-step baseline."""

import numpy as np
import pytest

from constrained_control.core.errors import NonFiniteError
from constrained_control.robot.calibration import (
    AugmentedCalibrationFilter,
    GaussianEstimate,
    OneStepCalibrationFilter,
    ScalingCalibrationFilter,
    joseph_update,
    observability_condition_number,
    straight_line_distance,
)
from constrained_control.robot.odometry import (
    OdometryParameters,
    SystematicErrors,
    integrate_odometry,
    relative_errors,
)
from constrained_control.robot.unicycle import wheels_from_body

NOMINAL = OdometryParameters(21.5e-6, 21.5e-6, 0.54)


def _finite_difference(fun, x, h):
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h[i]
        cols.append((fun(x + e) - fun(x - e)) / (2 * h[i]))
    return np.column_stack(cols)


@pytest.mark.parametrize("filter_class", [AugmentedCalibrationFilter, OneStepCalibrationFilter])
@pytest.mark.parametrize("increments", [(620.0, 130.0), (250.0, -250.0), (372.0, 372.0)])
def test_appendix_a_jacobians_match_finite_differences(filter_class, increments):
    ekf = filter_class(NOMINAL, 1.0, 0.0, 1e-6)
    rng = np.random.default_rng(7)
    mean = np.concatenate([[0.3, -0.1, 2.1], 1 + 0.02 * rng.uniform(-1, 1, ekf.n_factors)])
    A_aug, G_aug = ekf.jacobians(mean, increments)
    A_fd = _finite_difference(lambda x: ekf.transition(x, increments), mean, [1e-6] * mean.size)
    np.testing.assert_allclose(A_aug, A_fd, atol=1e-9)
    # noise distribution: derivative with respect to the increments, identity on the factors
    G_fd = _finite_difference(lambda d: ekf.transition(mean, d), np.array(increments), [1e-3] * 2)
    np.testing.assert_allclose(G_aug[:, :2], G_fd, atol=1e-11)
    np.testing.assert_array_equal(G_aug[3:, 2:], np.eye(ekf.n_factors))


def test_scaling_jacobian_matches_finite_difference():
    ekf = ScalingCalibrationFilter(OdometryParameters(2.1e-5, 2.2e-5, 0.5), 1.0, 1e-6)
    mean = np.array([0.7, 1.013])
    d = (300.0, 320.0)

    def f(x):
        return ekf.predict(GaussianEstimate(x, np.eye(2)), d).mean

    A, _ = ekf.jacobians(mean, d)
    np.testing.assert_allclose(A, _finite_difference(f, mean, [1e-6, 1e-6]), atol=1e-10)


def test_joseph_form_equals_short_form_for_the_optimal_gain():
    rng = np.random.default_rng(0)
    L = rng.normal(size=(5, 5))
    P = L @ L.T + np.eye(5)
    H = np.hstack([np.eye(3), np.zeros((3, 2))])
    R = np.diag([1e-2, 2e-2, 3e-3])
    post = joseph_update(GaussianEstimate(np.zeros(5), P), [0.1, -0.2, 0.05], H, R)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(post.covariance, (np.eye(5) - K @ H) @ P, atol=1e-12)
    np.testing.assert_allclose(post.mean, K @ [0.1, -0.2, 0.05], atol=1e-12)
    assert np.all(np.linalg.eigvalsh(post.covariance) > 0)


def test_step1_recovers_the_scaling_factor_from_exact_distances():
    # both gains 1.7 % too small: the robot drives straight, so the chord is the distance
    true = SystematicErrors(scaling=1.017, right=1.017).true_parameters(NOMINAL)
    ekf = ScalingCalibrationFilter(NOMINAL, 0.1, 1e-8)
    est = ekf.initial_estimate(0.02)
    d = np.array([372.0, 372.0])
    path = integrate_odometry([0, 0, 0], np.tile(d, (500, 1)), true)
    for k in range(1, 501):
        est = ekf.predict(est, d)
        if k % 25 == 0:
            est = ekf.update(est, straight_line_distance(path[k], path[0])[0])
    eps = relative_errors(ekf.corrected_parameters(est), true)["scaling"]
    assert abs(eps) < 1e-6


def _square_increments(params, T=0.04):
    """Encoder increments of a 1 m square with 90 degree spot turns, CCW then CW."""
    rows = []
    for direction in (1, -1):
        for _ in range(4):
            rows += [wheels_from_body([0.2, 0.0], params.wheel_base)] * 125
            rows += [wheels_from_body([0.0, direction * 0.5], params.wheel_base)] * round(
                np.pi / 2 / 0.5 / T
            )
    wheel_dist = np.array(rows) * T
    return wheel_dist / np.array([params.right_gain, params.left_gain])


def test_step2_converges_exactly_with_noiseless_fixes():
    # Fig 4.5 analogue on the ideal kinematic model: exact convergence, zero posture error
    errors = SystematicErrors(scaling=1.0, right=1.015, wheel_base=0.982)
    true = errors.true_parameters(NOMINAL)
    d = _square_increments(true)
    path = integrate_odometry([0, 0, 0], d, true)
    fixes = np.full_like(path, np.nan)
    fixes[::25] = path[::25]  # one fix per second
    ekf = AugmentedCalibrationFilter(NOMINAL, 0.0, 0.0, [1e-6, 1e-6, 1e-5])
    means, _ = ekf.run(ekf.initial_estimate([0, 0, 0], 1e-3, 0.02), d, fixes)
    final = ekf.estimated_parameters(GaussianEstimate(means[-1], np.eye(5)))
    eps = relative_errors(final, true)
    assert abs(eps["right"]) < 1e-5 and abs(eps["wheel_base"]) < 1e-5  # from 1.5 % and 1.8 %
    np.testing.assert_allclose(means[-200:, :3], path[-200:], atol=5e-5)  # 0.05 mm, 0.003 deg


def test_observability_table_4_1_reconstruction():
    ekf = AugmentedCalibrationFilter(NOMINAL, 1.0, 0.0, 1e-6)

    def increments(v, omega):
        return wheels_from_body([v, omega], 0.54) * 0.04 / 21.5e-6

    # straight driving: the gamma_b column of (A.2) vanishes, rank deficient
    assert ekf.observability_condition_number(increments(0.2, 0.0)) == np.inf
    # DETAILS 5.3 reconstruction: spot turn ~1.3e2, arc ~2.4e2
    assert ekf.observability_condition_number(increments(0.0, 0.5)) == pytest.approx(131, rel=0.01)
    assert ekf.observability_condition_number(increments(0.2, 0.5)) == pytest.approx(238, rel=0.01)
    # the one-step filter cannot separate three factors on any constant motion
    one = OneStepCalibrationFilter(NOMINAL, 1.0, 0.0, 1e-6)
    assert one.observability_condition_number(increments(0.2, 0.5)) == np.inf


def test_observability_matches_rank_test():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    assert np.isfinite(observability_condition_number(A, [[1.0, 0.0]]))
    assert observability_condition_number(A, [[0.0, 1.0]]) == np.inf


def test_filters_reject_non_finite_vectors_on_the_fast_path():
    # right-shaped float arrays skip the general validation, but not the finiteness check
    ekf = AugmentedCalibrationFilter(NOMINAL, 1.0, 0.0, 1e-6)
    estimate = ekf.initial_estimate([0.0, 0.0, 0.0], 1e-3, 0.02)
    with pytest.raises(NonFiniteError, match="measured_posture"):
        ekf.update(estimate, np.array([0.0, np.nan, 0.0]))
    with pytest.raises(NonFiniteError, match="increments"):
        ekf.predict(estimate, np.array([np.inf, 10.0]))
