"""The plant a run spec asks for."""

from __future__ import annotations

from ..errors import InputError
from ..spec import RunSpec
from .base import Plant
from .contact import CONTACT_TIRES, build_contact
from .ideal import build_ideal
from .rig import build_rig


def build_plant(spec: RunSpec) -> Plant:
    """Build the MuJoCo plant of ``spec`` (contact plants carry the spec's road geometry).

    Raises
    ------
    InputError
        Bad MJCF, an unknown tire, or a rig that cannot carry the vehicle.
    """
    try:
        return _build(spec)
    except (AttributeError, IndexError, KeyError, TypeError) as exc:
        if spec.mjcf_path is None:
            raise  # the shipped models name every element: a bug, not bad input
        detail = " ".join(str(exc).split())[:160]
        raise InputError(
            f"MJCF file {str(spec.mjcf_path)!r} lacks or misnames an element the {spec.plant} plant "
            f"needs ({type(exc).__name__}: {detail})"
        ) from None


def _build(spec: RunSpec) -> Plant:
    assert spec.physics_dt_s is not None  # RunSpec.__post_init__ fills it in
    if spec.plant == "rig":
        assert spec.rig is not None  # RunSpec.__post_init__: a RigSpec on plant="rig"
        return build_rig(spec.vehicle, spec.rig, spec.physics_dt_s, spec.mjcf_path, spec.plant_options)
    if spec.tire == "ideal":
        return build_ideal(
            spec.vehicle, spec.physics_dt_s, spec.mjcf_path, spec.bump_stop, spec.tire_spring, spec.plant_options
        )
    if spec.tire in CONTACT_TIRES:
        return build_contact(
            spec.vehicle,
            spec.road.build(spec.seed),
            spec.speed_mps,
            spec.duration_s,
            spec.tire,
            spec.physics_dt_s,
            spec.mjcf_path,
        )
    raise InputError(f"unknown tire {spec.tire!r}")
