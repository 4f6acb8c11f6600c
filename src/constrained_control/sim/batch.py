"""The fast path: many runs of linear controllers on one linear plant, vectorized.

The double-tank tables need about 120 runs of 900 s at a 0.01 s step (some 10^7 controller
steps). :func:`simulate_batch` runs a batch of loops at once, one numpy operation per stage
per sample for the whole batch, with exactly the timing of
:func:`~constrained_control.sim.simulator.simulate` (tested: same trajectories to 1e-9).

It applies to every controller that exposes ``linear_law()`` (a
:class:`~constrained_control.lti.linear_law.LinearLaw`, e.g.
:class:`~constrained_control.awbt.statespace.StateSpaceController`), on a
:class:`~constrained_control.core.plant.LinearPlant`, with any mix of actuators and scenarios.
Runs of different durations are padded to the longest and cut back.

Examples
--------
>>> from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
>>> from constrained_control.core.actuator import Actuator, nonempty_interval
>>> from constrained_control.core.plant import LinearPlant
>>> from constrained_control.sim.scenario import Scenario
>>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[1.0]], [[2.0]], [[2.0]])
>>> ctrls = [StateSpaceController(pi, M, sample_time=0.1) for M in (None, [[0.5]])]
>>> runs = simulate_batch(LinearPlant([[-1.0]], [[1.0]], [[1.0]]), ctrls, Actuator(-1, 1),
...                       [Scenario(5.0, reference=2.0)] * 2)
>>> len(runs), runs[0].y.shape
(2, (50, 1))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from constrained_control.core.actuator import Actuator, nonempty_interval
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, DimensionError, InvalidArgumentError
from constrained_control.core.plant import LinearPlant
from constrained_control.lti.linear_law import LinearLaw
from constrained_control.sim.scenario import Scenario
from constrained_control.sim.simulator import as_plant, check_loop, reference_window
from constrained_control.sim.trajectory import Trajectory


def _law(controller: Controller, index: int) -> LinearLaw:
    get = getattr(controller, "linear_law", None)
    if not callable(get):
        raise ArgumentTypeError(
            f"controllers[{index}]",
            "a controller with linear_law() (a linear controller)",
            controller,
        )
    law = get()
    if not isinstance(law, LinearLaw):
        raise ArgumentTypeError(f"controllers[{index}].linear_law()", "a LinearLaw", law)
    return law


def _broadcast(items: Any, count: int, name: str) -> list[Any]:
    if isinstance(items, Sequence) and not isinstance(items, str):
        values = list(items)
        if len(values) == 1:
            values = values * count
        if len(values) != count:
            raise DimensionError(name, f"1 or {count} items (one per run)", len(values))
        return values
    return [items] * count


def simulate_batch(
    plant: Any,
    controllers: Sequence[Controller],
    actuators: Actuator | Sequence[Actuator],
    scenarios: Scenario | Sequence[Scenario],
) -> list[Trajectory]:
    """Simulate ``len(controllers)`` linear loops at once.

    Parameters
    ----------
    plant : LinearPlant or python-control system
        The plant, shared by every run.
    controllers : sequence of Controller
        Controllers with ``linear_law()`` and a common sample time.
    actuators : Actuator or sequence of Actuator
        One for all runs, or one per run.
    scenarios : Scenario or sequence of Scenario
        One for all runs, or one per run.

    Returns
    -------
    list of Trajectory
        One per run, as :func:`~constrained_control.sim.simulator.simulate` would return
        (``info`` is empty).
    """
    model = as_plant(plant)
    if not isinstance(model, LinearPlant):
        raise ArgumentTypeError(
            "plant", "a LinearPlant (the fast path is for linear plants)", plant
        )
    runs = len(controllers)
    if runs == 0:
        return []
    acts = _broadcast(actuators, runs, "actuators")
    scens = _broadcast(scenarios, runs, "scenarios")
    laws = [_law(c, i) for i, c in enumerate(controllers)]
    for c, a in zip(controllers, acts, strict=True):
        check_loop(model, c, a)
    dt = model.check_sample_time(controllers[0].sample_time)
    for i, c in enumerate(controllers):
        if not np.isclose(c.sample_time, dt, rtol=0, atol=1e-12):
            raise InvalidArgumentError(
                f"controllers[{i}].sample_time",
                f"the batch's common sample time {dt}",
                c.sample_time,
            )
        if getattr(c, "preview", 0):
            raise InvalidArgumentError(f"controllers[{i}]", "a controller without preview")

    nx, nu, ny = model.n_states, model.n_inputs, model.n_outputs
    nr = laws[0].reference_size
    nc = max(law.n_states for law in laws)
    lengths = [s.samples(dt) for s in scens]
    samples = max(lengths)
    times = np.arange(samples) * dt

    # Stacked law matrices, padded to the largest controller order:
    #   u_cmd = Out @ [xc; r; y],   xc+ = Upd @ [xc; r; y; u_hat]
    Out = np.zeros((runs, nu, nc + nr + ny))
    Upd = np.zeros((runs, nc, nc + nr + ny + nu))
    for b, law in enumerate(laws):
        if law.reference_size != nr:
            raise DimensionError(f"controllers[{b}]", f"{nr} references", law.reference_size)
        n = law.n_states
        Out[b, :, :n] = law.H
        Out[b, :, nc : nc + nr] = law.Dr
        Out[b, :, nc + nr :] = law.Dy
        Upd[b, :n, :n] = law.Phi
        Upd[b, :n, nc : nc + nr] = law.Gamma_r
        Upd[b, :n, nc + nr : nc + nr + ny] = law.Gamma_y
        Upd[b, :n, nc + nr + ny :] = law.Gamma_u

    R = np.zeros((runs, samples, nr))
    L = np.zeros((runs, samples, nu))
    Imp = np.zeros((runs, samples + 1, nx))
    Noise = np.zeros((runs, samples, ny))
    X0 = np.zeros((runs, nx))
    U_prev = np.zeros((runs, nu))
    has_prev = np.zeros(runs, dtype=bool)
    for b, s in enumerate(scens):
        n = lengths[b]
        ref = reference_window(s, times, 0, dt)
        if ref.shape[1] != nr:
            raise DimensionError(f"scenarios[{b}].reference", f"{nr} components", ref.shape[1])
        R[b] = ref
        L[b] = s.load_array(times, nu)
        Imp[b, : n + 1] = s.impulse_array(n, dt, nx)
        Noise[b, :n] = s.noise_array(n, ny)
        X0[b] = s.initial_state_vector(nx)
        if s.initial_input is not None:
            U_prev[b] = np.asarray(s.initial_input, dtype=float)
            has_prev[b] = True

    u_min = np.array([a.u_min for a in acts])
    u_max = np.array([a.u_max for a in acts])
    du_min = np.array([a.du_min for a in acts]) * dt
    du_max = np.array([a.du_max for a in acts]) * dt
    rate_limited = bool(np.any(np.isfinite(du_min)) or np.any(np.isfinite(du_max)))

    Ad, Bd = model.discrete_matrices(dt)
    AdT, BdT, CT, DT = Ad.T, Bd.T, model.C.T, model.D.T

    X = np.zeros((runs, samples, nx))
    Y = np.zeros((runs, samples, ny))
    Ym = np.zeros((runs, samples, ny))
    Uc = np.zeros((runs, samples, nu))
    Ua = np.zeros((runs, samples, nu))

    x = X0 + Imp[:, 0]
    u_hold = np.where(has_prev[:, None], U_prev, 0.0)
    u_prev = U_prev.copy()
    signals = np.zeros((runs, nc + nr + ny + nu))
    # Initial controller states: bumpless start from u(-1) where the scenario gives it.
    xc = np.zeros((runs, nc))
    if np.any(has_prev):
        y0 = x @ CT + u_hold @ DT + Noise[:, 0]
        for b in np.nonzero(has_prev)[0]:
            xc[b, : laws[b].n_states] = controllers[b].initial_state(R[b, 0], y0[b], U_prev[b])
    signals[:, :nc] = xc
    out_view = signals[:, : nc + nr + ny, None]
    for k in range(samples):
        y = x @ CT + u_hold @ DT
        y_meas = y + Noise[:, k]
        signals[:, nc : nc + nr] = R[:, k]
        signals[:, nc + nr : nc + nr + ny] = y_meas
        u_cmd = np.matmul(Out, out_view)[:, :, 0]
        lower, upper = u_min, u_max
        if rate_limited:
            active = has_prev[:, None] | (k > 0)
            lower = np.where(active, np.maximum(u_min, u_prev + du_min), u_min)
            upper = np.where(active, np.minimum(u_max, u_prev + du_max), u_max)
            lower, upper = nonempty_interval(lower, upper, u_prev, u_min, u_max)
        u_app = np.clip(u_cmd, lower, upper)
        signals[:, nc + nr + ny :] = u_app
        signals[:, :nc] = np.matmul(Upd, signals[:, :, None])[:, :, 0]
        X[:, k], Y[:, k], Ym[:, k], Uc[:, k], Ua[:, k] = x, y, y_meas, u_cmd, u_app
        u_hold = u_app + L[:, k]
        x = x @ AdT + u_hold @ BdT + Imp[:, k + 1]
        u_prev = u_app

    names = {"x": model.state_names, "u": model.input_names, "y": model.output_names}
    return [
        Trajectory(
            t=times[: lengths[b]].copy(),
            r=R[b, : lengths[b]].copy(),
            y=Y[b, : lengths[b]].copy(),
            y_measured=Ym[b, : lengths[b]].copy(),
            x=X[b, : lengths[b]].copy(),
            u_cmd=Uc[b, : lengths[b]].copy(),
            u_applied=Ua[b, : lengths[b]].copy(),
            info={},
            u_min=np.array(acts[b].u_min),
            u_max=np.array(acts[b].u_max),
            names=names,
        )
        for b in range(runs)
    ]
