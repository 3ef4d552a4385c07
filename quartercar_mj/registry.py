"""Controller registry: names to constructors, given the vehicle and control period.

The factories hold the report's per-vehicle defaults (tables 3-4) and hand each
model-based controller its discrete design model (:func:`quartercar_mj.linear.discrete`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from controllers import LQR, Controller, Passive

from . import linear
from .errors import InputError
from .params import Vehicle
from .spec import ControllerSpec

Factory = Callable[[ControllerSpec, Vehicle, float], Controller]

# Tables 3-4: weight scales by vehicle preset, and the diagonal patterns.
LQR_Q_SCALE = {"light": 1e8, "heavy": 1e12}
LQR_Q_DIAG = (1.0, 0.0, 1.0, 1.0)


def table_weight(table: dict[str, float], spec: ControllerSpec, veh: Vehicle) -> float:
    """``spec.q`` or the table value for the vehicle preset.

    Raises
    ------
    InputError
        No ``q`` given and the vehicle is not a preset of the tables.
    """
    if spec.q is not None:
        return float(spec.q)
    try:
        return table[veh.name]
    except KeyError:
        raise InputError(f"no table weight for vehicle {veh.name!r} (tables 3-4 cover "
                         f"{', '.join(table)}); give q explicitly") from None


def diagonal_weight(spec: ControllerSpec, default: tuple[float, ...], scale: float) -> np.ndarray:
    """``scale * diag(spec.q_diag or default)``, checked for length."""
    pattern = spec.q_diag if spec.q_diag is not None else default
    if len(pattern) != len(default):
        raise InputError(f"q_diag={pattern!r} must have {len(default)} entries for {spec.name!r}")
    return scale * np.diag(pattern)


def _lqr(spec: ControllerSpec, veh: Vehicle, dt: float, preview: bool) -> LQR:
    q = diagonal_weight(spec, LQR_Q_DIAG, table_weight(LQR_Q_SCALE, spec, veh))
    return LQR(linear.discrete(veh, dt), q, spec.r, preview_samples=spec.preview_samples if preview else 0,
               state_convention=spec.state_convention, name=spec.name)


FACTORIES: dict[str, Factory] = {
    "passive": lambda spec, veh, dt: Passive(),
    "lqr": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=False),
    "lqr-preview": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=True),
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
