"""python-control in both directions: our linear controllers as ``control.StateSpace`` and
python-control systems as our controllers.

Every linear controller of the library (anything with ``linear_law()``: the 2-DoF
:class:`~constrained_control.awbt.statespace.StateSpaceController` with its anti-windup gain,
the back-calculation PID, ...) is the discrete law of :mod:`constrained_control.lti.linear_law`::

    u(k)   = H x(k) + Dr r(k) + Dy y(k)
    x(k+1) = Phi x(k) + Gamma_r r(k) + Gamma_y y(k) + Gamma_u u_hat(k)

:func:`to_control_system` writes it as a discrete python-control ``StateSpace`` with the
inputs ``(r, y, u_hat)`` and the output ``u`` (named signals), so that closing the loop with a
saturation block ``u_hat = sat(u)`` in ``control.interconnect`` reproduces
:func:`~constrained_control.sim.simulator.simulate` (tested to 1e-9). The anti-windup lives
in the ``u_hat`` input: it has no feedthrough to ``u`` (no algebraic loop).

:func:`from_control_system` goes the other way: a python-control system (discrete, or
continuous with a ``sample_time`` to discretize at) with inputs ``(r, y[, u_hat])`` and output
``u``, or an error-feedback controller ``C(z)`` acting on ``e = r - y``, becomes a
:class:`~constrained_control.lti.linear_law.LinearLawController` that runs anywhere a
controller of the library does. python-control plants need nothing: ``LinearPlant.from_system``
and the simulator accept them as they are.

Examples
--------
>>> import control
>>> from constrained_control.awbt.statespace import StateSpaceController, TwoDofController
>>> pi = TwoDofController([[0.0]], [[1.0]], [[1.0]], [[0.5]], [[2.0]], [[2.0]])
>>> system = to_control_system(StateSpaceController(pi, [[0.25]], sample_time=0.1))
>>> system.input_labels, system.output_labels, system.dt
(['r', 'y', 'u_hat'], ['u'], 0.1)
>>> back = from_control_system(system)
>>> bool((back.linear_law().Gamma_u == system.B[:, 2:]).all())
True
>>> pi_z = control.tf([2.0, -1.9], [1.0, -1.0], 0.1)      # C(z) on e = r - y
>>> from_control_system(pi_z, error_feedback=True).output(np.zeros(1), [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, DimensionError, InvalidArgumentError
from constrained_control.core.timebase import Discrete
from constrained_control.lti.linear_law import LinearLaw, LinearLawController
from constrained_control.lti.statespace import as_statespace, discretize

__all__ = ["SIGNALS", "from_control_system", "signal_names", "to_control_system"]

SIGNALS = ("r", "y", "u_hat")  # input groups of an exported controller, in order
_LABEL = re.compile(r"^(.*?)(?:\[(\d+)\])?$")


def signal_names(base: str, size: int) -> list[str]:
    """``["r"]`` for one signal, ``["r[0]", "r[1]"]`` for several (python-control's style).

    Examples
    --------
    >>> signal_names("y", 1), signal_names("u_hat", 2)
    (['y'], ['u_hat[0]', 'u_hat[1]'])
    """
    return [base] if size == 1 else [f"{base}[{i}]" for i in range(size)]


def to_control_system(controller: Controller, name: str = "controller") -> Any:
    """A linear controller as a discrete python-control ``StateSpace``.

    Parameters
    ----------
    controller : Controller with ``linear_law()``
        For example a :class:`~constrained_control.awbt.statespace.StateSpaceController`
        (its anti-windup gain ``M`` is part of the law).
    name : str
        The system's name in an interconnection.

    Returns
    -------
    control.StateSpace
        ``dt = controller.sample_time``; inputs ``r, y, u_hat`` (``r[0], r[1], ...`` when a
        signal has several components), output ``u``, states ``xc``::

            A = Phi, B = [Gamma_r Gamma_y Gamma_u], C = H, D = [Dr Dy 0]
    """
    get = getattr(controller, "linear_law", None)
    if not callable(get):
        raise ArgumentTypeError("controller", "a linear controller (with linear_law())",
                                controller)
    law = get()
    if not isinstance(law, LinearLaw):
        raise ArgumentTypeError("controller.linear_law()", "a LinearLaw", law)
    import control

    nr, ny, nu, n = law.reference_size, law.measurement_size, law.input_size, law.n_states
    B = np.hstack([law.Gamma_r, law.Gamma_y, law.Gamma_u])
    D = np.hstack([law.Dr, law.Dy, np.zeros((nu, nu))])
    inputs = signal_names("r", nr) + signal_names("y", ny) + signal_names("u_hat", nu)
    return control.ss(
        np.array(law.Phi), B, np.array(law.H), D, float(controller.sample_time),
        inputs=inputs, outputs=signal_names("u", nu), states=signal_names("xc", n) if n else 0,
        name=name,
    )


def _groups(labels: list[str]) -> list[tuple[str, int]] | None:
    """``[("r", 1), ("y", 1), ("u_hat", 1)]`` when the labels are our signal groups."""
    groups: list[tuple[str, int]] = []
    for label in labels:
        match = _LABEL.match(label)
        base = match.group(1) if match else label
        if groups and groups[-1][0] == base:
            groups[-1] = (base, groups[-1][1] + 1)
        else:
            groups.append((base, 1))
    bases = [g[0] for g in groups]
    if bases in (["r", "y"], ["r", "y", "u_hat"]):
        return groups
    return None


def from_control_system(
    system: Any,
    reference_size: int | None = None,
    measurement_size: int | None = None,
    *,
    error_feedback: bool = False,
    sample_time: float | None = None,
    method: str = "zoh",
) -> LinearLawController:
    """A python-control system as a controller of the library.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        Output ``u``. Inputs ``(r, y)`` or ``(r, y, u_hat)``, told apart by the input
        labels ``r``, ``y``, ``u_hat`` (as :func:`to_control_system` writes them) or by
        ``reference_size`` and ``measurement_size``; with ``error_feedback=True`` a controller
        ``u = C e`` on ``e = r - y`` (one input per measured output).
    reference_size, measurement_size : int, optional
        Lengths of ``r`` and ``y`` when the labels do not say; any remaining inputs (as many
        as outputs) are ``u_hat``, the applied input (anti-windup).
    error_feedback : bool
        The system acts on ``e = r - y``: ``Dr = D, Dy = -D, Gamma_r = B, Gamma_y = -B``.
    sample_time : float, optional
        Required for a continuous system (discretized by ``method``); for a discrete one it
        must equal the system's ``dt``.
    method : {"zoh", "tustin"}
        Discretization of a continuous system.

    Returns
    -------
    LinearLawController

    Raises
    ------
    InvalidArgumentError
        The inputs cannot be split, or ``u_hat`` feeds through to ``u`` (an algebraic loop).
    """
    sys = as_statespace(system)
    if isinstance(sys.timebase, Discrete):
        own = sys.timebase.sample_time
        if sample_time is not None and not np.isclose(sample_time, own):
            raise InvalidArgumentError("sample_time", f"the system's dt {own}", sample_time)
        dt = own
    else:
        if sample_time is None:
            raise InvalidArgumentError("sample_time", "a sample time to discretize the "
                                       "continuous system at")
        sys = discretize(sys, sample_time, method)
        dt = float(sample_time)
    nu, m = sys.n_outputs, sys.n_inputs
    A, B, C, D = sys.A, sys.B, sys.C, sys.D
    if error_feedback:
        law = LinearLaw(A, B, -B, np.zeros((A.shape[0], nu)), C, D, -D)
        return LinearLawController(law, dt)
    if reference_size is None and measurement_size is None:
        groups = _groups(list(getattr(system, "input_labels", []) or []))
        if groups is None:
            raise InvalidArgumentError(
                "system", "inputs labelled r, y[, u_hat] (as to_control_system writes them), "
                "or give reference_size and measurement_size, or error_feedback=True",
                list(getattr(system, "input_labels", [])))
        sizes = dict(groups)
        nr, ny = sizes["r"], sizes["y"]
    else:
        if reference_size is None or measurement_size is None:
            raise InvalidArgumentError("reference_size", "both reference_size and "
                                       "measurement_size (or neither)")
        nr, ny = int(reference_size), int(measurement_size)
    rest = m - nr - ny
    if rest not in (0, nu):
        raise DimensionError("system inputs", f"{nr} + {ny} (r, y) or {nr} + {ny} + {nu} "
                             f"(r, y, u_hat)", m)
    n = A.shape[0]
    Gamma_u = B[:, nr + ny:] if rest else np.zeros((n, nu))
    if rest and np.any(D[:, nr + ny:] != 0):
        raise InvalidArgumentError("system", "no feedthrough from u_hat to u (D columns of "
                                   "u_hat zero: the applied input enters through the state)")
    law = LinearLaw(A, B[:, :nr], B[:, nr:nr + ny], Gamma_u, C, D[:, :nr], D[:, nr:nr + ny])
    return LinearLawController(law, dt)
