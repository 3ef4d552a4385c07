"""Controller registry: names to constructors, given the vehicle and control period.

The factories hold the report's per-vehicle defaults (tables 3-4) and hand each
model-based controller its discrete design model (:func:`quartercar_mj.linear.discrete`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controllers import GPC, LQR, Controller, IdentificationRequest, Passive

from . import linear
from .errors import InputError
from .params import Vehicle
from .spec import ControllerSpec

Factory = Callable[[ControllerSpec, Vehicle, float], Controller]

# Tables 3-4: weight scales by vehicle preset, and the diagonal patterns.
LQR_Q_SCALE = {"light": 1e8, "heavy": 1e12}
LQR_Q_DIAG = (1.0, 0.0, 1.0, 1.0)
GPC_Q_SCALE = {"light": 1e5, "heavy": 5e9}
GPC_Q_DIAG = (1.0, 1.0, 1.0)
# Identification road per GPC form when the spec leaves it open (tables 3-4).
GPC_ID_DISTURBANCE = {"implicit": "sine", "explicit": "white", "preview": "white"}
# Default actuator excitation: this fraction of the actuator limit, as standard deviation.
ID_EXCITATION_FRACTION = 0.1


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
        raise InputError(
            f"no table weight for vehicle {veh.name!r} (tables 3-4 cover {', '.join(table)}); give q explicitly"
        ) from None


def diagonal_weight(spec: ControllerSpec, default: tuple[float, ...], scale: float) -> np.ndarray:
    """``scale * diag(spec.q_diag or default)``, checked for length."""
    pattern = spec.q_diag if spec.q_diag is not None else default
    if len(pattern) != len(default):
        raise InputError(f"q_diag={pattern!r} must have {len(default)} entries for {spec.name!r}")
    return scale * np.diag(pattern)


def _lqr(spec: ControllerSpec, veh: Vehicle, dt: float, preview: bool) -> LQR:
    q = diagonal_weight(spec, LQR_Q_DIAG, table_weight(LQR_Q_SCALE, spec, veh))
    return LQR(
        linear.discrete(veh, dt),
        q,
        spec.r,
        preview_samples=spec.preview_samples if preview else 0,
        state_convention=spec.state_convention,
        name=spec.name,
    )


def _gpc(spec: ControllerSpec, veh: Vehicle, dt: float, form: str) -> GPC:
    q = diagonal_weight(spec, GPC_Q_DIAG, table_weight(GPC_Q_SCALE, spec, veh))
    req = IdentificationRequest(
        n_samples=spec.id_samples,
        disturbance=spec.id_disturbance or GPC_ID_DISTURBANCE[form],
        frequency_Hz=spec.id_frequency_Hz,
        amplitude_m=spec.id_amplitude_m,
    )
    excitation = (
        spec.id_excitation_N if spec.id_excitation_N is not None else ID_EXCITATION_FRACTION * veh.actuator_limit_N
    )
    if spec.reidentify_at_s and form != "implicit":
        raise InputError(f"reidentify_at_s is an option of gpc-implicit, not {spec.name!r}")
    return GPC(
        q,
        spec.r,
        form,
        spec.arx_order,
        spec.horizon,
        req,
        excitation,
        veh.actuator_limit_N,
        preview_samples=spec.preview_samples if form == "preview" else 0,
        reidentify_at_s=spec.reidentify_at_s,
        name=spec.name,
    )


FACTORIES: dict[str, Factory] = {
    "passive": lambda spec, veh, dt: Passive(),
    "lqr": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=False),
    "lqr-preview": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=True),
    "gpc-implicit": lambda spec, veh, dt: _gpc(spec, veh, dt, "implicit"),
    "gpc-explicit": lambda spec, veh, dt: _gpc(spec, veh, dt, "explicit"),
    "gpc-preview": lambda spec, veh, dt: _gpc(spec, veh, dt, "preview"),
}


def controller_names() -> tuple[str, ...]:
    """Registered controller names, in registry order."""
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
