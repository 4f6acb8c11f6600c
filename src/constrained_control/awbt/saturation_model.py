"""Anti-windup that knows only a model of the actuator.

The contract feeds every controller the input that was really applied. A real AWBT loop often
sees less: the magnitude saturation it computes itself, but not the rate limit of the valve
(DETAILS.md 1.8(c): "AWBT feedback does not compensate for rate saturation", thesis L1832).
:class:`ModelledSaturationFeedback` wraps a controller so that its update sees
``model.apply(u_cmd)`` — the modelled saturation of its own command — instead of the applied
input, while the plant still receives what the real actuator does.

Examples
--------
>>> from constrained_control.core.actuator import Actuator
>>> from constrained_control.core.controller import StaticGain
>>> ctrl = ModelledSaturationFeedback(StaticGain(2.0, 0.1), Actuator(0.0, 1.0))
>>> s = ctrl.initial_state([1.0], [0.0])
>>> ctrl.output(s, [1.0], [0.0])
array([2.])
"""

from __future__ import annotations

from typing import Any

from constrained_control.core.actuator import Actuator
from constrained_control.core.controller import Controller
from constrained_control.core.errors import ArgumentTypeError, DimensionError


class ModelledSaturationFeedback(Controller):
    """Feed a controller the modelled saturation of its command instead of the applied input.

    Parameters
    ----------
    controller : Controller
        The wrapped controller.
    model : Actuator
        The actuator model the AWBT loop knows; ``model.apply`` is used without a previous
        input, i.e. magnitude saturation only (a rate limit in the model is ignored).

    Examples
    --------
    >>> from constrained_control.core.controller import StaticGain
    >>> wrapped = ModelledSaturationFeedback(StaticGain(1.0), Actuator(-1.0, 1.0))
    >>> wrapped.sample_time
    1.0
    """

    def __init__(self, controller: Controller, model: Actuator) -> None:
        if not isinstance(controller, Controller):
            raise ArgumentTypeError("controller", "a Controller", controller)
        if not isinstance(model, Actuator):
            raise ArgumentTypeError("model", "an Actuator", model)
        if model.size != controller.input_size:
            raise DimensionError("model", f"{controller.input_size} inputs", model.size)
        self.controller = controller
        self.model = model
        self.input_size = controller.input_size
        self.reference_size = controller.reference_size
        self.measurement_size = controller.measurement_size
        self.sample_time = controller.sample_time
        self.preview = controller.preview

    def initial_state(self, r0: Any, y0: Any, u0: Any = None) -> Any:
        return self.controller.initial_state(r0, y0, u0)

    def output(self, state: Any, r: Any, y: Any) -> Any:
        return self.controller.output(state, r, y)

    def update(self, state: Any, r: Any, y: Any, u_applied: Any) -> Any:
        fed_back = self.model.saturate(self.controller.output(state, r, y))
        return self.controller.update(state, r, y, fed_back)

    def info(self, state: Any) -> dict[str, Any]:
        return self.controller.info(state)
