"""Retrofit anti-windup on an existing PID (the README example), and measure what it buys.

Run: python examples/retrofit_anti_windup.py
"""

import constrained_control as cc
from constrained_control.awbt import design

plant = cc.LinearPlant([[-0.015, 0], [0.015, -0.015]], [[0.05], [0]], [[0, 1]])
pid = cc.pid_controller(
    gain=5, integral_time=40, derivative_time=15, filter_ratio=5, setpoint_weight=0.3
)
pump = cc.Actuator(lower=0.0, upper=1.0)
M = design.slowest_poles_gain(pid, plant)
print("eig(F - M H) =", M.eigenvalues, "stable:", M.stable)
scenario = cc.Scenario(duration=900, reference=1.0)
for name, gain in (("no anti-windup", None), ("slowest poles", M.M)):
    ctrl = cc.StateSpaceController(pid, anti_windup=gain, sample_time=0.01)
    run = cc.simulate(plant, ctrl, pump, scenario, record_info=False)
    twin = cc.simulate_unconstrained(plant, ctrl, scenario, record_info=False)
    print(f"{name:15s} index (2.190) = {cc.performance_index(run.y, twin.y, run.t):.4f}")
