"""The record of one run: time, reference, output, state, commanded and applied input.

Examples
--------
>>> import numpy as np
>>> from constrained_control.sim.trajectory import Trajectory
>>> traj = Trajectory(t=np.arange(3.0), r=np.ones((3, 1)), y=np.zeros((3, 1)),
...                   y_measured=np.zeros((3, 1)), x=np.zeros((3, 2)),
...                   u_cmd=np.full((3, 1), 2.0), u_applied=np.ones((3, 1)))
>>> list(traj.to_dataframe().columns)
['t', 'r1', 'y1', 'y1_measured', 'x1', 'x2', 'u1_cmd', 'u1']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from constrained_control.core.validation import FloatArray


@dataclass
class Trajectory:
    """Arrays of one simulated run, time along axis 0.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times.
    r : numpy.ndarray, shape (N, n_r)
        Reference ``r(k)`` (the first row of the preview window for previewing controllers).
    y : numpy.ndarray, shape (N, n_y)
        True plant output at ``t_k``.
    y_measured : numpy.ndarray, shape (N, n_y)
        What the controller saw (output plus noise).
    x : numpy.ndarray, shape (N, n_x)
        Plant state at ``t_k``.
    u_cmd : numpy.ndarray, shape (N, n_u)
        Controller output.
    u_applied : numpy.ndarray, shape (N, n_u)
        Input after the actuator (before load disturbances).
    info : dict
        Per-sample diagnostics from ``controller.info`` (arrays of length N).
    u_min, u_max : numpy.ndarray, optional
        The actuator's magnitude limits (for plots).
    names : dict
        Signal names: keys ``"x"``, ``"u"``, ``"y"``.
    """

    t: FloatArray
    r: FloatArray
    y: FloatArray
    y_measured: FloatArray
    x: FloatArray
    u_cmd: FloatArray
    u_applied: FloatArray
    info: dict[str, Any] = field(default_factory=dict)
    u_min: FloatArray | None = None
    u_max: FloatArray | None = None
    names: dict[str, list[str]] = field(default_factory=dict)

    @property
    def sample_time(self) -> float:
        """Spacing of ``t``."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else float("nan")

    def _names(self, key: str, size: int) -> list[str]:
        names = self.names.get(key)
        return (
            list(names) if names and len(names) == size else [f"{key}{i + 1}" for i in range(size)]
        )

    def to_dataframe(self) -> pd.DataFrame:
        """All signals as columns of one data frame indexed by sample.

        Scalar diagnostics of ``info`` become columns, vector ones a column per entry
        (``name[j]``); other diagnostics stay in :attr:`info`.
        """
        columns: dict[str, Any] = {"t": self.t}
        for i in range(self.r.shape[1]):
            columns[f"r{i + 1}"] = self.r[:, i]
        for i, name in enumerate(self._names("y", self.y.shape[1])):
            columns[name] = self.y[:, i]
            columns[f"{name}_measured"] = self.y_measured[:, i]
        for i, name in enumerate(self._names("x", self.x.shape[1])):
            columns[name] = self.x[:, i]
        for i, name in enumerate(self._names("u", self.u_cmd.shape[1])):
            columns[f"{name}_cmd"] = self.u_cmd[:, i]
            columns[name] = self.u_applied[:, i]
        for key, value in self.info.items():
            # per-sample diagnostics: scalars become a column, vectors one column per entry;
            # anything else (ragged lists, strings per sample of other shapes) stays in info
            try:
                array = np.asarray(value)
            except ValueError:
                continue
            if array.dtype == object or array.ndim == 0 or array.shape[0] != len(self.t):
                continue
            if array.ndim == 1:
                columns[key] = array
            elif array.ndim == 2:
                for j in range(array.shape[1]):
                    columns[f"{key}[{j}]"] = array[:, j]
        return pd.DataFrame(columns)

    def plot(self, unconstrained: Trajectory | None = None, axes: Any = None) -> Any:
        """Output and reference above, commanded and applied input with limits below.

        Parameters
        ----------
        unconstrained : Trajectory, optional
            The unconstrained twin, drawn dashed.
        axes : sequence of two matplotlib axes, optional
            Where to draw; a new figure is made otherwise.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        if axes is None:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        else:
            fig = axes[0].figure
        top, bottom = axes
        for i in range(self.y.shape[1]):
            top.plot(self.t, self.y[:, i], label=f"{self._names('y', self.y.shape[1])[i]}")
        if unconstrained is not None:
            for i in range(unconstrained.y.shape[1]):
                top.plot(unconstrained.t, unconstrained.y[:, i], "--", label="unconstrained")
        for i in range(self.r.shape[1]):
            top.plot(self.t, self.r[:, i], ":", color="grey", label="reference")
        top.set_ylabel("output")
        top.legend(loc="best", fontsize="small")
        for i in range(self.u_cmd.shape[1]):
            bottom.plot(self.t, self.u_cmd[:, i], ":", label="commanded")
            bottom.plot(self.t, self.u_applied[:, i], label="applied")
        for limits in (self.u_min, self.u_max):
            if limits is not None:
                for value in np.atleast_1d(limits):
                    if np.isfinite(value):
                        bottom.axhline(value, color="red", lw=0.8, ls="--")
        bottom.set_ylabel("input")
        bottom.set_xlabel("time (s)")
        bottom.legend(loc="best", fontsize="small")
        fig.tight_layout()
        return fig
