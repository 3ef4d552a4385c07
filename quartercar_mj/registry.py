"""Controller registry: names to constructors, given the vehicle and control period."""

from __future__ import annotations

from typing import Callable

from controllers import Controller, Passive

from .errors import InputError
from .params import Vehicle
from .spec import ControllerSpec

Factory = Callable[[ControllerSpec, Vehicle, float], Controller]

FACTORIES: dict[str, Factory] = {
    "passive": lambda spec, veh, dt: Passive(),
}


def controller_names() -> tuple[str, ...]:
    return tuple(FACTORIES)


def make_controller(spec: ControllerSpec, veh: Vehicle, control_dt_s: float) -> Controller:
    """Build the controller a spec names.

    Raises
    ------
    InputError
        Unknown controller name, or options the controller rejects.
    """
    try:
        factory = FACTORIES[spec.name]
    except KeyError:
        raise InputError(f"unknown controller {spec.name!r}; choose from {', '.join(FACTORIES)}") from None
    return factory(spec, veh, control_dt_s)
