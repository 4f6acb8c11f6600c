"""ModelledSaturationFeedback: the AWBT loop sees its own magnitude model, not the rate limit."""

import numpy as np
import pytest

import constrained_control as cc
from constrained_control.awbt.saturation_model import ModelledSaturationFeedback
from constrained_control.studies import double_tank as tank
from tests.conformance.battery import check_controller


def _ms(dt):
    from constrained_control.awbt import design

    gain = design.slowest_poles_gain(tank.pid(), tank.plant()).M
    return cc.StateSpaceController(tank.pid(), gain, sample_time=dt)


def test_without_rate_limit_it_is_the_plain_awbt_controller():
    ctrl = _ms(0.1)
    scenario = cc.Scenario(300.0, reference=1.0)
    a = cc.simulate(tank.plant(), ctrl, tank.pump(), scenario)
    b = cc.simulate(tank.plant(), ModelledSaturationFeedback(ctrl, tank.pump()), tank.pump(),
                    scenario)
    np.testing.assert_allclose(a.y, b.y, atol=1e-12)


def test_update_sees_the_magnitude_model_not_the_applied_input():
    ctrl = _ms(0.1)
    wrapped = ModelledSaturationFeedback(ctrl, tank.pump())
    state = wrapped.initial_state([1.0], [0.0])
    u = wrapped.output(state, [1.0], [0.0])
    # whatever the rate-limited actuator applied, the update uses sat(u) = 1
    np.testing.assert_array_equal(wrapped.update(state, [1.0], [0.0], [0.123]),
                                  ctrl.update(state, [1.0], [0.0], np.clip(u, 0, 1)))


def test_contract_and_errors():
    check_controller(lambda: ModelledSaturationFeedback(_ms(0.1), tank.pump()), [1.0], [0.2],
                     [0.5])
    with pytest.raises(ValueError, match="model"):
        ModelledSaturationFeedback(_ms(0.1), cc.Actuator(0, 1, size=2))
