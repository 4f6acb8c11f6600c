"""Study mission (thesis Fig 3.5): one mission through the whole library, checked by invariants."""

import math

import numpy as np
import pytest

from constrained_control.robot.posture import velocity_from_chained
from constrained_control.robot.unicycle import body_from_wheels, wheels_from_body
from constrained_control.studies import mission as study
from constrained_control.studies.base import load_reference


@pytest.fixture(scope="module")
def flown():
    return study.fly(seed=1)


def test_every_check_holds_quick():
    result = study.run(quick=True)
    frame = result.compare()
    assert len(frame) == len(load_reference("mission")["checks"])
    assert frame["holds"].all(), frame.loc[~frame["holds"], ["quantity", "thesis", "ours"]]
    assert set(result.figures) == {"path", "velocities", "events", "posture_error"}


def test_events_in_order_and_plan_kept(flown):
    traj = flown["trajectory"]
    events = [str(e) for e in traj.info["event"] if str(e)]
    assert events == ["obstacle", "resume", "rate", "goal", "accomplished"]
    assert set(np.asarray(traj.info["revision"]).tolist()) == {0}
    # paused while the obstacle is within the 0.3 m sensor range, resumed when it clears
    k_resume = [str(e) for e in traj.info["event"]].index("resume")
    assert traj.t[k_resume] == pytest.approx(study.OBSTACLE.clears)


def test_wheel_speeds_respect_the_limits(flown):
    commanded, true = study.wheel_velocities(flown)
    assert np.abs(commanded).max() <= study.WHEEL_LIMIT + 1e-6
    body = body_from_wheels(commanded, flown["nominal"].wheel_base)
    assert np.abs(body[:, 1]).max() <= study.ANGULAR_LIMIT + 1e-6
    # the motor loops follow: true wheel speeds exceed the limit by under 2 % (loop overshoot)
    assert np.abs(true).max() <= 1.02 * study.WHEEL_LIMIT


def test_hand_over_to_posture_stabilization(flown):
    """The first posture-stabilization command is the Morin-Samson closed form on the fused
    estimate, and it starts from rest: the jump is that command, under 0.1 m/s."""
    traj = flown["trajectory"]
    events = [str(e) for e in traj.info["event"]]
    k = events.index("goal") + 1
    commanded, _ = study.wheel_velocities(flown)
    assert np.abs(commanded[k - 1]).max() < 1e-12  # the path reference had come to rest
    executor, plan = flown["executor"], flown["plan"]
    # the fused estimate the controller used at sample k (after the update of sample k)
    estimate = np.array([traj.info[f"estimate_{n}"][k] for n in ("x", "y", "theta")])
    error = executor._goal_error(plan, estimate)
    ms = flown["posture"]
    first = wheels_from_body(velocity_from_chained(error, ms.inputs(error, 0.0)),
                             flown["nominal"].wheel_base)
    np.testing.assert_allclose(commanded[k], first, atol=2e-4)  # calibrated vs nominal base
    assert np.abs(commanded[k] - commanded[k - 1]).max() < 0.1


def test_final_posture_and_calibration(flown):
    traj, plan = flown["trajectory"], flown["plan"]
    final = traj.x[-1, :3]
    assert math.hypot(*(final[:2] - plan.target[:2])) < study.GOAL_TOLERANCE
    assert abs(final[2] - plan.target[2]) < study.HEADING_TOLERANCE
    gamma_r = flown["true"].right_gain / flown["nominal"].right_gain
    gamma_b = flown["true"].wheel_base / flown["nominal"].wheel_base
    assert traj.info["gamma_r"][-1] == pytest.approx(gamma_r, rel=2e-3)
    assert traj.info["gamma_b"][-1] == pytest.approx(gamma_b, rel=2e-3)
    # the fused position stays within 5 mm of the truth over the whole mission
    estimate = np.column_stack([traj.info["estimate_x"], traj.info["estimate_y"]])
    assert np.hypot(*(estimate - traj.x[:, :2]).T).max() < 0.005
