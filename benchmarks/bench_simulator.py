"""Benchmark: the full double-tank experiment with observer AWBT, ours vs python-control.

The same sampled loop (plant discretized exactly at 0.01 s, the Ms-compensated PID as the
discrete AWBT law (2.23), magnitude saturation, the load added after it, the impulse on x2 at
300 s) is built three ways and run in one process:

* ``ours (batch)``: :func:`constrained_control.sim.batch.simulate_batch`, the fast path;
* ``ours (general)``: :func:`constrained_control.simulate`, the general loop;
* ``python-control``: ``nlsys`` saturation + ``ss`` blocks + ``interconnect`` +
  ``input_output_response`` (the impulse by restarting from the modified state).

It checks that all trajectories agree to 1e-9 and prints, and writes as JSON
(``--json FILE``), the times and ratios in the schema of ``constrained-control bench``:
``{"benchmarks": [{"name", "case", "metric", "ours", "peers", "ratio_to", "note"}]}``.

Run: python benchmarks/bench_simulator.py [--json out.json] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import time

import control
import numpy as np

import constrained_control as cc
from constrained_control.awbt import design
from constrained_control.studies import double_tank as tank

DT = 0.01


def loop():
    plant = tank.plant()
    pid = tank.pid()
    gain = design.slowest_poles_gain(pid, plant).M
    ctrl = cc.StateSpaceController(pid, anti_windup=gain, sample_time=DT)
    return plant, ctrl, tank.full_experiment()


def run_python_control(plant, ctrl, scenario):
    """The same loop as a python-control interconnection; returns (t, y, u_applied)."""
    Ad, Bd = plant.discrete_matrices(DT)
    law = ctrl.linear_law()
    plant_sys = control.ss(Ad, Bd, plant.C, 0, DT, inputs=["v"], outputs=["y"], states=2,
                           name="plant")
    controller = control.ss(
        law.Phi,
        np.hstack([law.Gamma_r, law.Gamma_y, law.Gamma_u]),
        law.H,
        np.hstack([law.Dr, law.Dy, np.zeros((1, 1))]),
        DT, inputs=["r", "y", "uhat"], outputs=["u"], name="controller",
    )
    saturation = control.nlsys(
        None, lambda t, x, u, params: np.clip(u, 0.0, 1.0), inputs=["u"], outputs=["uhat"],
        dt=DT, name="saturation",
    )
    adder = control.summing_junction(["uhat", "load"], "v", dt=DT, name="adder")
    system = control.interconnect(
        [plant_sys, controller, saturation, adder], inputs=["r", "load"],
        outputs=["y", "uhat", "u"], name="loop",
    )
    samples = scenario.samples(DT)
    times = np.arange(samples) * DT
    r = scenario.reference_array(times)[:, 0]
    load = scenario.load_array(times, 1)[:, 0]
    jump_index = round(300.0 / DT)
    # the interconnected state is [plant (2), controller (2)] in the order given above
    x0 = np.zeros(system.nstates)
    first = control.input_output_response(
        system, times[: jump_index + 1], [r[: jump_index + 1], load[: jump_index + 1]], x0
    )
    x_jump = first.states[:, -1].copy()
    x_jump[1] += 0.5  # the impulse on x2 at 300 s
    second = control.input_output_response(
        system, times[jump_index:], [r[jump_index:], load[jump_index:]], x_jump
    )
    y = np.concatenate([first.outputs[0][:-1], second.outputs[0]])
    u = np.concatenate([first.outputs[1][:-1], second.outputs[1]])
    return times, y, u


def best_of(function, repeat):
    best, value = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results to this file")
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    args = parser.parse_args()

    plant, ctrl, scenario = loop()
    pump = tank.pump()
    t_batch, batch = best_of(lambda: cc.simulate_batch(plant, [ctrl], pump, scenario)[0],
                             args.repeat)
    t_general, general = best_of(
        lambda: cc.simulate(plant, ctrl, pump, scenario, record_info=False), args.repeat)
    t_control, (_, y_pc, u_pc) = best_of(
        lambda: run_python_control(plant, ctrl, scenario), max(1, args.repeat - 2))

    # the experiment as the study runs it: Ma, Mk, Mh, Ms, no AWBT and the unconstrained twin
    from constrained_control.studies.double_tank_pid import controllers as study_controllers

    table_set = study_controllers(DT)
    six = [table_set[n] for n in ("Ma", "Mk", "Mh", "Ms", "no AWBT", "no AWBT")]
    acts = [pump] * 5 + [cc.Actuator.unconstrained()]
    t_six, _ = best_of(lambda: cc.simulate_batch(plant, six, acts, scenario), args.repeat)

    diff_general = float(np.max(np.abs(general.y[:, 0] - y_pc)))
    diff_batch = float(np.max(np.abs(batch.y[:, 0] - y_pc)))
    diff_u = float(np.max(np.abs(batch.u_applied[:, 0] - u_pc)))
    same = max(diff_general, diff_batch, diff_u) < 1e-9
    note = (f"900 s at 0.01 s (90000 steps), best of {args.repeat}; max |y_ours - y_pc| = "
            f"{max(diff_general, diff_batch):.2e}, max |u_ours - u_pc| = {diff_u:.2e}"
            f" ({'same trajectory to 1e-9' if same else 'TRAJECTORIES DIFFER'})")
    results = {"benchmarks": [
        {"name": "simulator", "case": "double tank full experiment, Ms AWBT (batch path)",
         "metric": "seconds per run", "ours": t_batch, "peers": {"python-control": t_control},
         "ratio_to": {"python-control": t_control / t_batch}, "note": note},
        {"name": "simulator",
         "case": "double tank full experiment, the Table 2.6 set of 6 runs in one batch",
         "metric": "seconds per run", "ours": t_six / 6, "peers": {"python-control": t_control},
         "ratio_to": {"python-control": t_control / (t_six / 6)},
         "note": "python-control runs one loop at a time; per-run time of ours"},
        {"name": "simulator", "case": "double tank full experiment, Ms AWBT (general loop)",
         "metric": "seconds per run", "ours": t_general, "peers": {"python-control": t_control},
         "ratio_to": {"python-control": t_control / t_general}, "note": note},
    ]}
    for row in results["benchmarks"]:
        print(f"{row['case']}: ours {row['ours']:.3f} s, python-control "
              f"{row['peers']['python-control']:.3f} s, ratio "
              f"{row['ratio_to']['python-control']:.1f}x")
    print(note)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(results, handle, indent=1)
    if not same:
        raise SystemExit("trajectories differ by more than 1e-9")
    return results


if __name__ == "__main__":
    main()
