"""Generalized Conditioning Technique (2.54)-(2.61) and the realizable reference (2.45), (2.57)."""

from __future__ import annotations

import numpy as np
import pytest

from constrained_control.awbt.conditioning import (
    GeneralizedConditioningController,
    ReferenceFilterController,
    realizable_reference,
)
from constrained_control.awbt.framework import KothareController, hanus_lambdas
from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
from constrained_control.core.actuator import Actuator
from constrained_control.core.errors import DesignError
from constrained_control.core.plant import LinearPlant
from constrained_control.sim.scenario import Scenario, steps
from constrained_control.sim.simulator import simulate, simulate_unconstrained

K, TI, B = 2.0, 2.0, 0.5
DT = 0.02
PLANT = LinearPlant([[-1.0]], [[1.0]], [[1.0]])       # 1/(s + 1)
LIMITS = Actuator(-1.0, 1.0)
SCENARIO = Scenario(20.0, reference=steps([(0.0, 1.5), (10.0, -0.5)]))


def split_pi() -> ReferenceFilterController:
    """``u = K (b r - y) + K/Ti int(r - y)`` as (2.54)-(2.56): ``int r`` is the filter state."""
    return ReferenceFilterController(
        F=[[0.0]], Gy=[[-1.0]], H=[[-K / TI]], Jy=[[K]],          # xc = int y
        Ff=[[0.0]], Gf=[[1.0]], Hf=[[K / TI]], Jf=[[K * B]],      # xf = int r
    )


def lead_filter() -> ReferenceFilterController:
    """Measurement filter plus a first-order reference filter with direct gain (nc = nf = 1)."""
    return ReferenceFilterController(
        F=[[-1.0]], Gy=[[-1.0]], H=[[-3.0]], Jy=[[1.0]],
        Ff=[[-0.5]], Gf=[[0.5]], Hf=[[2.0]], Jf=[[2.0]],
    )


def test_stacked_form_is_the_pi() -> None:
    """The split realization has the PI's transfer: same unconstrained response."""
    ordinary = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[K / TI]], [[K * B]], [[K]])
    a = simulate_unconstrained(PLANT, StateSpaceController(ordinary, None, DT), SCENARIO)
    b = simulate_unconstrained(PLANT, StateSpaceController(split_pi().two_dof(), None, DT),
                               SCENARIO)
    np.testing.assert_allclose(b.y, a.y, atol=1e-9)
    np.testing.assert_allclose(b.u_cmd, a.u_cmd, atol=1e-9)


def test_conditioning_gain_is_hanus_of_the_stacked_controller() -> None:
    design = split_pi()
    np.testing.assert_allclose(design.conditioning_gain(), [[0.0], [1.0 / (K * B)]])
    stacked = design.two_dof()
    np.testing.assert_allclose(design.conditioning_gain(), hanus_lambdas(stacked)[0])
    gct = GeneralizedConditioningController(design, DT)
    kothare = KothareController(stacked, *hanus_lambdas(stacked), sample_time=DT)
    for name in ("Phi", "Gamma_r", "Gamma_y", "Gamma_u", "H", "Dr", "Dy"):
        np.testing.assert_allclose(getattr(gct.law, name), getattr(kothare.law, name),
                                   atol=1e-15, err_msg=name)
    # (2.59): saturated-mode filter dynamics Ff - Gf Jf^-1 Hf, no direct r term
    F_M = stacked.anti_windup_matrix(design.conditioning_gain())
    np.testing.assert_allclose(F_M[1, 1], 0.0 - 1.0 / (K * B) * K / TI)
    np.testing.assert_allclose(F_M[1, 0], -1.0 / (K * B) * (-K / TI))


@pytest.mark.parametrize("make", [split_pi, lead_filter])
def test_inactive_limits_equal_the_unconditioned_controller(make) -> None:
    design = make()
    plain = StateSpaceController(design.two_dof(), None, DT)
    reference = simulate_unconstrained(PLANT, plain, SCENARIO)
    wide = Actuator(-1e3, 1e3)
    run = simulate(PLANT, GeneralizedConditioningController(design, DT, hold="mismatch"),
                   wide, SCENARIO)
    np.testing.assert_allclose(run.y, reference.y, atol=1e-9)
    np.testing.assert_allclose(run.u_cmd, reference.u_cmd, atol=1e-9)
    # the "applied" hold agrees to first order in the sample time
    errors = []
    for dt in (0.04, 0.02):
        base = simulate_unconstrained(PLANT, StateSpaceController(design.two_dof(), None, dt),
                                      SCENARIO)
        conditioned = simulate(PLANT, GeneralizedConditioningController(design, dt, hold="applied"),
                               wide, SCENARIO)
        errors.append(np.max(np.abs(conditioned.y - base.y)))
    assert 1.8 < errors[0] / errors[1] < 2.2


@pytest.mark.parametrize("make", [split_pi, lead_filter])
def test_applied_input_is_the_output_for_the_realizable_reference(make) -> None:
    """(2.57): driven by r_r = r + Jf^-1 (u_hat - u), the plain controller outputs u_hat."""
    design = make()
    run = simulate(PLANT, GeneralizedConditioningController(design, DT, hold="mismatch"),
                   LIMITS, SCENARIO)
    assert np.mean(np.abs(run.u_cmd - run.u_applied) > 1e-6) > 0.05        # saturated
    plain = StateSpaceController(design.two_dof(), None, DT)
    nc = design.F.shape[0]
    states = np.hstack([run.info["controller_state"], run.info["filter_state"]])  # x(k+1)
    x = plain.initial_state(run.r[0], run.y[0])
    for k in range(run.t.size):
        r_r = realizable_reference(design.Jf, run.r[k], run.u_cmd[k], run.u_applied[k])
        np.testing.assert_allclose(plain.output(x, r_r, run.y[k]), run.u_applied[k], atol=1e-9)
        x = plain.update(x, r_r, run.y[k], run.u_applied[k])
        np.testing.assert_allclose(x, states[k], atol=1e-9)
    # conditioning changes the response: the unconditioned loop winds up
    wound = simulate(PLANT, plain, LIMITS, SCENARIO)
    assert np.max(np.abs(wound.y - run.y)) > 1e-3
    assert nc == 1


def test_singular_jf() -> None:
    design = split_pi()
    singular = ReferenceFilterController(design.F, design.Gy, design.H, design.Jy,
                                         design.Ff, design.Gf, design.Hf, [[0.0]])
    with pytest.raises(DesignError, match="Jf"):
        GeneralizedConditioningController(singular, DT)
    wide = ReferenceFilterController(design.F, design.Gy, design.H, design.Jy,
                                     design.Ff, [[1.0, 0.0]], design.Hf, [[1.0, 1.0]])
    with pytest.raises(DesignError, match="Jf"):
        wide.conditioning_gain()


def test_realizable_reference_values() -> None:
    np.testing.assert_allclose(realizable_reference([[26.5]], [1.0], [26.5], [1.0]),
                               [1.0 - 25.5 / 26.5])
    np.testing.assert_allclose(realizable_reference([[26.5]], [1.0], [26.5], [1.0], gamma=3.5),
                               [1.0 - 25.5 / 30.0])
    with pytest.raises(DesignError, match="Jr"):
        realizable_reference([[0.0]], [1.0], [2.0], [1.0])


@pytest.mark.parametrize("hold", ["applied", "mismatch"])
@pytest.mark.parametrize("make", [split_pi, lead_filter])
def test_gct_controller_conforms(make, hold: str) -> None:
    from tests.conformance.battery import check_controller

    design = make()
    check_controller(lambda: GeneralizedConditioningController(design, DT, hold=hold),
                     [1.0], [0.2], [0.6])
