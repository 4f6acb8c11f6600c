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
import scipy.linalg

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
    C, D = model.C, model.D
    has_feedthrough = bool(np.any(D != 0))
    n = nx + nc
    # The loop as one augmented state z = (x, xc) per run (y = C x + D u_hold(k-1)):
    #   u_cmd(k)  = Kz z(k) + Ku u_app(k-1) + off_u(k)
    #   z(k+1)    = Az z(k) + Bz u_app(k) + Ez u_app(k-1) + off_z(k)
    # where off_u, off_z collect the reference, noise, load and impulse terms, computed for
    # whole chunks of samples at once outside the per-sample loop.
    Dr = Out[:, :, nc : nc + nr]
    Dy = Out[:, :, nc + nr :]
    Gr = Upd[:, :, nc : nc + nr]
    Gy = Upd[:, :, nc + nr : nc + nr + ny]
    Kz = np.concatenate([Dy @ C, Out[:, :, :nc]], axis=2)
    AB = np.zeros((runs, n, n + nu))
    AB[:, :nx, :nx] = Ad
    AB[:, nx:, :nx] = Gy @ C
    AB[:, nx:, nx:n] = Upd[:, :, :nc]
    AB[:, :nx, n:] = Bd
    AB[:, nx:, n:] = Upd[:, :, nc + nr + ny :]
    Ku = Dy @ D  # (runs, nu, nu)
    Ez = np.concatenate([np.zeros((runs, nx, nu)), Gy @ D], axis=1)
    Az, Bz = AB[:, :, :n], AB[:, :, n:]

    # Time-major records; the state of all runs is one flat vector w = (z_1..z_R, u_1..u_R).
    Z = np.zeros((samples, runs * n))
    Uc = np.zeros((samples, runs * nu))
    Ua = np.zeros((samples, runs * nu))
    # the held input before each sample's measurement: u_hold(k-1) = u_app(k-1) + load(k-1)
    load_before = np.concatenate([np.zeros((runs, 1, nu)), L[:, :-1]], axis=1)

    x = X0 + Imp[:, 0]
    xc = np.zeros((runs, nc))
    if np.any(has_prev):
        # bumpless start from u(-1) where the scenario gives it
        y0 = x @ C.T + U_prev @ D.T + Noise[:, 0]
        for b in map(int, np.nonzero(has_prev)[0]):
            xc[b, : laws[b].n_states] = controllers[b].initial_state(R[b, 0], y0[b], U_prev[b])
    w = np.zeros(runs * (n + nu))
    zv, uv = w[: runs * n], w[runs * n :]
    zv[:] = np.concatenate([x, xc], axis=1).reshape(-1)
    uv[:] = U_prev.reshape(-1)  # u_app(-1): the scenario's initial input, else 0
    z3, u3 = zv.reshape(runs, n, 1), uv.reshape(runs, nu, 1)
    lo_mag, hi_mag = u_min.reshape(-1), u_max.reshape(-1)
    lo_rate, hi_rate = du_min.reshape(-1), du_max.reshape(-1)
    prev_flag = np.repeat(has_prev, nu)
    # Few small runs: one block-diagonal matrix product per stage is cheapest; many runs:
    # stacked (batched) products.
    block = runs * (n + nu) <= 48
    if block:
        Kb = scipy.linalg.block_diag(*Kz)
        ABb = np.hstack([scipy.linalg.block_diag(*Az), scipy.linalg.block_diag(*Bz)])
        Kub = scipy.linalg.block_diag(*Ku)
        Ezb = scipy.linalg.block_diag(*Ez)
    any_prev = bool(np.any(has_prev))
    chunk = 2048
    for c0 in range(0, samples, chunk):
        c1 = min(samples, c0 + chunk)
        seen = Noise[:, c0:c1] + load_before[:, c0:c1] @ D.T  # noise + D load(k-1)
        off_u = np.einsum("bij,bkj->kbi", Dr, R[:, c0:c1]) + np.einsum(
            "bij,bkj->kbi", Dy, seen
        )
        off_u = off_u.reshape(c1 - c0, runs * nu)
        off_z = np.zeros((c1 - c0, runs, n))
        off_z[:, :, :nx] = (L[:, c0:c1] @ Bd.T + Imp[:, c0 + 1 : c1 + 1]).transpose(1, 0, 2)
        off_z[:, :, nx:] = np.einsum("bij,bkj->kbi", Gr, R[:, c0:c1]) + np.einsum(
            "bij,bkj->kbi", Gy, seen
        )
        off_z = off_z.reshape(c1 - c0, runs * n)
        for k in range(c0, c1):
            j = k - c0
            Z[k] = zv
            if block:
                u_cmd = Kb @ zv + off_u[j]
                if has_feedthrough:
                    u_cmd += Kub @ uv
            else:
                u_cmd = np.matmul(Kz, z3).reshape(-1) + off_u[j]
                if has_feedthrough:
                    u_cmd += np.matmul(Ku, u3).reshape(-1)
            if rate_limited and (k > 0 or any_prev):
                active = prev_flag | (k > 0)
                lower = np.where(active, np.maximum(lo_mag, uv + lo_rate), lo_mag)
                upper = np.where(active, np.minimum(hi_mag, uv + hi_rate), hi_mag)
                lower, upper = nonempty_interval(lower, upper, uv, lo_mag, hi_mag)
                u_app = np.minimum(np.maximum(u_cmd, lower), upper)
            else:
                u_app = np.minimum(np.maximum(u_cmd, lo_mag), hi_mag)
            Uc[k] = u_cmd
            Ua[k] = u_app
            if block:
                z_next = off_z[j] + (Ezb @ uv if has_feedthrough else 0.0)
                uv[:] = u_app
                z_next = z_next + ABb @ w
            else:
                z_next = off_z[j] + (np.matmul(Ez, u3).reshape(-1) if has_feedthrough else 0.0)
                uv[:] = u_app
                z_next = z_next + np.matmul(Az, z3).reshape(-1) + np.matmul(Bz, u3).reshape(-1)
            zv[:] = z_next

    Z = Z.reshape(samples, runs, n).transpose(1, 0, 2)
    Uc = Uc.reshape(samples, runs, nu).transpose(1, 0, 2)
    Ua = Ua.reshape(samples, runs, nu).transpose(1, 0, 2)
    X = Z[:, :, :nx]
    u_before = np.concatenate([U_prev[:, None, :], Ua[:, :-1]], axis=1) + load_before
    Y = X @ C.T + u_before @ D.T
    Ym = Y + Noise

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
