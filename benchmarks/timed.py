"""A controller wrapper that times one sample's ``output`` + ``update`` (shared by the benchmarks).

Not a benchmark itself (``constrained-control bench`` runs only ``bench_*.py``). The scripts
import it as a sibling module: ``python benchmarks/bench_mpc.py`` puts ``benchmarks/`` on the
path.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from constrained_control.core.controller import Controller

# record(controller, state, r, y, u_applied, new_state) -> anything kept per step
Record = Callable[[Any, Any, Any, Any, Any, Any], Any]


class TimedController(Controller):
    """Wrap ``controller``; keep the time of each sample's ``output`` + ``update``.

    ``record``, if given, is called after the timed region of each sample and its result is
    appended to ``records`` (e.g. the QP data of the step, replayed to peer tools).
    """

    def __init__(self, controller: Any, record: Record | None = None) -> None:
        self.controller = controller
        for key in ("input_size", "reference_size", "measurement_size", "sample_time", "preview"):
            setattr(self, key, getattr(controller, key))
        self.times: list[float] = []
        self.records: list[Any] = []
        self._record = record
        self._start = 0.0

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        return self.controller.initial_state(r0, y0, u0)

    def output(self, state: Any, r: Any, y: Any) -> Any:
        self._start = time.perf_counter()
        return self.controller.output(state, r, y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        new = self.controller.update(state, r, y, u_applied)
        self.times.append(time.perf_counter() - self._start)
        if self._record is not None:  # outside the timed region
            self.records.append(self._record(self.controller, state, r, y, u_applied, new))
        return new

    def info(self, state: Any) -> dict[str, Any]:
        return self.controller.info(state)
