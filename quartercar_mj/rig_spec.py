"""The test rig's specification and how it carries a vehicle (pure data, no MuJoCo).

:class:`RigSpec` holds the 2-DOF rig's limits and design values (report section 8: carriages
of up to 250 kg); :func:`represent` maps a vehicle onto the carriages
(:func:`quartercar_mj.spec.represent_controller` scales a controller's force weight to
match, next to the :class:`~quartercar_mj.spec.ControllerSpec` it edits). The MuJoCo model
of the rig is :mod:`quartercar_mj.plants.rig`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from .choices import MASS_MODES, TIRE_SIDES, TireSide
from .errors import InputError
from .params import SUSPENSION_STROKE_M, Vehicle


@dataclass(frozen=True)
class RigSpec:
    """Specification of the 2-DOF test rig (the hardware's limits and design values).

    Travel limits are end stops at ``+-`` the value from the static equilibrium.
    Defaults: the report's 250 kg carriages; the other values are this project's design
    choices for a rig of that class (the report states none of them).

    Attributes
    ----------
    max_carriage_mass_kg : float
        Mass limit of each carriage with its stack (report: 250 kg) [kg].
    sprung_tare_kg, unsprung_tare_kg : float
        Empty carriage masses; the stacks make up the rest [kg].
    sprung_travel_m, unsprung_travel_m : float
        Carriage end stops [m].
    suspension_stroke_m : float
        End stops of the suspension (and actuator) stroke ``z_s - z_u`` [m].
    actuator_peak_force_N : float
        Active actuator's peak force; the model saturates there [N].
    actuator_velocity_limit_mps : float
        Active actuator's velocity limit (checked) [m/s]. Default 5 m/s: the report's
        sine played at the shaker's envelope (25 mm at 10 Hz) moves the light vehicle's
        suspension at up to 3.8 m/s (GPC explicit).
    shaker_stroke_m : float
        Shaker end stops [m].
    shaker_velocity_limit_mps, shaker_acceleration_limit_mps2 : float
        Shaker limits (checked) [m/s], [m/s^2].
    shaker_force_limit_N : float
        Shaker servo force limit, static load included; the model clamps there [N].
    shaker_bandwidth_Hz : float
        Design -3 dB tracking bandwidth of the unloaded platform [Hz].
    shaker_damping_ratio : float
        Damping ratio of the shaker servo loop.
    shaker_moving_mass_kg : float
        Platform and ram mass [kg].
    shaker_acceleration_feedforward : float
        Fraction of the reference acceleration times the platform mass the servo feeds
        forward (0: velocity feedforward only; 1: the platform's own inertia cancelled).
    shaker_load_compensation : float
        Fraction of the tire load, measured by the load cell under the tire spring, the
        servo feeds forward (0: none; 1: the carriages decoupled from the platform).
        Below 1 for a load cell and valve that are not perfectly calibrated.
    guide_friction_N : float
        Coulomb friction of each carriage's guides (``frictionloss``) [N].
    floor_load_limit_N : float
        Rating of the floor anchors: peak of the vertical load the rig puts on the floor
        (weight of the moving masses plus their inertia forces) [N].
    frame_load_limit_N : float
        Rating of the columns and crosshead: peak of the load the carriages put on the
        frame through their guides and end stops [N].
    sample_rate_Hz : float
        Highest control / data-acquisition rate of the rig's real-time target [Hz]; one
        of its samples is the sensor-to-actuator latency the hardware loop adds (read at
        a sample, written at the next). Default 2 kHz: at 1 kHz the 1 ms latency makes
        GPC explicit unstable on the curb (its objective 67 x), at 0.5 ms it moves 4 %
        (identified with its own 0.02 m road and exact fit, on 10 N guides; with the
        default plan's identification on the light configuration, 1 ms moves it 0.25 %).
    bandwidth_ratio_min : float
        The shaker's bandwidth must exceed the wheel-hop frequency by this factor.
    mode_tolerance : float
        Allowed relative deviation of the rig's modal frequencies from the vehicle's.
    tracking_error_max : float
        Allowed RMS shaker tracking error, as a fraction of the road's RMS height
        (about its mean).
    response_tolerance : float
        Allowed relative deviation of the rig's RMS chassis acceleration and RMS
        suspension travel from the same run on the idealized car (the vehicle the rig
        represents, without the rig's limits, friction and shaker).
    flatness_tolerance : float
        Allowed deviation of the loaded shaker's tracking gain ``|z_p / z_r|`` from 1 up
        to ``bandwidth_ratio_min`` times the wheel hop: a -3 dB bandwidth alone lets a
        resonant servo through that amplifies the road near the wheel hop.
    tire : {"bilateral", "unilateral"}
        The tire spring between platform and unsprung carriage: ``bilateral`` (default,
        the report's idealized tire) pulls the carriage down where its load would go
        negative; ``unilateral`` leaves the platform there (no force while airborne; needs
        a tire without damping, ``c_u_Nspm = 0``, as both presets). The validation's car
        reference runs with the same tire (``RunSpec.tire_spring``).
    """

    max_carriage_mass_kg: float = 250.0
    sprung_tare_kg: float = 30.0
    unsprung_tare_kg: float = 12.0
    sprung_travel_m: float = 0.25
    unsprung_travel_m: float = 0.15
    suspension_stroke_m: float = 0.15
    actuator_peak_force_N: float = 8000.0
    actuator_velocity_limit_mps: float = 5.0
    shaker_stroke_m: float = 0.125
    shaker_velocity_limit_mps: float = 2.0
    shaker_acceleration_limit_mps2: float = 200.0
    shaker_force_limit_N: float = 25000.0
    shaker_bandwidth_Hz: float = 120.0
    shaker_damping_ratio: float = 0.7
    shaker_moving_mass_kg: float = 60.0
    shaker_acceleration_feedforward: float = 1.0
    shaker_load_compensation: float = 0.5
    guide_friction_N: float = 10.0
    floor_load_limit_N: float = 40000.0
    frame_load_limit_N: float = 10000.0
    sample_rate_Hz: float = 2000.0
    bandwidth_ratio_min: float = 2.0
    mode_tolerance: float = 0.05
    tracking_error_max: float = 0.05
    response_tolerance: float = 0.10
    flatness_tolerance: float = 0.10
    tire: TireSide = "bilateral"

    def __post_init__(self) -> None:
        if self.tire not in TIRE_SIDES:
            raise InputError(f"rig parameter tire={self.tire!r}: choose from {', '.join(TIRE_SIDES)}")
        nonnegative = (
            "sprung_tare_kg",
            "unsprung_tare_kg",
            "guide_friction_N",
            "shaker_acceleration_feedforward",
            "shaker_load_compensation",
        )
        for f in dataclasses.fields(self):
            if f.name in TEXT_FIELDS:
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(f"rig parameter {f.name}={value!r} must be a finite number")
            if f.name in nonnegative:
                if value < 0:
                    raise InputError(f"rig parameter {f.name}={value!r} must be >= 0")
            elif value <= 0:
                raise InputError(f"rig parameter {f.name}={value!r} must be > 0")
        for name in ("shaker_acceleration_feedforward", "shaker_load_compensation"):
            if getattr(self, name) > 1:
                raise InputError(f"rig parameter {name}={getattr(self, name)!r} must be <= 1 (a fraction)")

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict, ``tire`` left out at its default (``bilateral``): the keys of
        runs and validations on a bilateral rig are the ones they had before the option."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.tire == "bilateral":
            del out["tire"]
        return out

    def replace(self, **overrides: Any) -> RigSpec:
        """A copy with some fields overridden (validated; unknown names are an InputError)."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise InputError(f"unknown rig parameter {unknown[0]!r}; known: {', '.join(sorted(names))}")
        return dataclasses.replace(self, **overrides)


# RigSpec's fields that are names, not numbers.
TEXT_FIELDS = ("tire",)


# The rig's configuration for each vehicle preset (what changes when the rig is set up for
# it): the heavy vehicle's scaled corner needs more suspension stroke, sprung travel and
# actuator force on the default plan, and its tire, stiff against the platform, a larger
# share of the tire load fed forward (tracking of its 10 Hz sine within 5 %). Both get
# air-bearing guides (0.05 N): GPC explicit's identified law leaves lightly damped modes
# that rolling guides' 10 N excites (heavy, curb: chassis RMS 7.7 m/s^2 against the car's
# 0.31; 0.2 N: suspension RMS travel 17 % off; light, curb: the friction's effect 28 %);
# on the heavy vehicle's sine it moves the actuator at 6.6 m/s and asks the 25 kN shaker
# for more (a faster valve, 8 m/s, and a 40 kN shaker).
CONFIGURATIONS: dict[str, dict[str, float]] = {
    "light": {"guide_friction_N": 0.05},
    "heavy": {
        "suspension_stroke_m": SUSPENSION_STROKE_M["heavy"],
        "sprung_travel_m": 0.35,
        "actuator_peak_force_N": 15000.0,
        "actuator_velocity_limit_mps": 8.0,
        "shaker_force_limit_N": 40000.0,
        "shaker_load_compensation": 0.8,
        "guide_friction_N": 0.05,
    },
}


def configuration(vehicle_name: str) -> RigSpec:
    """The default rig set up for a vehicle preset (:data:`CONFIGURATIONS`; others: ``RigSpec()``).

    The one default rig: ``run --plant rig``, a sweep with ``plant = "rig"``,
    ``RunSpec(plant="rig")``, ``Study(plant="rig")``, :func:`~quartercar_mj.plants.rig.build_rig`
    and :func:`~quartercar_mj.rig.validate.validate_rig` all use it when no rig is given
    (``RigSpec()`` alone is the bare hardware, with rolling guides of 10 N).
    """
    return RigSpec().replace(**CONFIGURATIONS.get(vehicle_name, {}))


def check_carriages(veh: Vehicle, rig: RigSpec, masses: str) -> None:
    """Refuse (``run --plant rig``, sweeps, ``validate-rig``) a vehicle carried unscaled
    (``masses="vehicle"``) whose sprung or unsprung mass exceeds the carriages' rating
    (:attr:`RigSpec.max_carriage_mass_kg`).

    Raises
    ------
    InputError
        One line, naming the mass, the rating and the way out (the scaled representation).
    """
    if masses != "vehicle":
        return
    limit = rig.max_carriage_mass_kg
    for what, kg in (("sprung", veh.sprung_mass_kg), ("unsprung", veh.unsprung_mass_kg)):
        if kg > limit:
            raise InputError(
                f"the {veh.name} vehicle's {what} mass {kg:.4g} kg exceeds the rig's {limit:g} kg carriages: "
                'carry it scaled (--rig-masses scaled, --masses scaled, masses = "scaled")'
            )


def mass_scale(veh: Vehicle, rig: RigSpec) -> float:
    """Largest factor ``s <= 1`` that fits both of the vehicle's masses on the carriages."""
    return min(1.0, rig.max_carriage_mass_kg / veh.sprung_mass_kg, rig.max_carriage_mass_kg / veh.unsprung_mass_kg)


def represent(veh: Vehicle, rig: RigSpec, masses: str = "scaled") -> Vehicle:
    """The vehicle the rig carries.

    Parameters
    ----------
    veh : Vehicle
    rig : RigSpec
    masses : {"scaled", "vehicle"}
        ``scaled``: masses, spring rates, dampings and the actuator limit times
        :func:`mass_scale` (frequencies, damping ratios and displacements unchanged,
        forces times ``s``); ``vehicle``: unchanged (may exceed the carriage limit: the
        command line and sweeps refuse that, :func:`check_carriages`; the rig validation
        reports it as a failed check).

    Returns
    -------
    Vehicle
        Same name (the controllers' table weights still apply).
    """
    if masses not in MASS_MODES:
        raise InputError(f"unknown rig mass representation {masses!r}; choose from {', '.join(MASS_MODES)}")
    s = mass_scale(veh, rig) if masses == "scaled" else 1.0
    if s == 1.0:
        return veh
    # s = limit / m can round to a product a few ulp above the limit: clamp it.
    limit = rig.max_carriage_mass_kg
    return veh.replace(
        sprung_mass_kg=min(s * veh.sprung_mass_kg, limit),
        unsprung_mass_kg=min(s * veh.unsprung_mass_kg, limit),
        k_s_Npm=s * veh.k_s_Npm,
        c_s_Nspm=s * veh.c_s_Nspm,
        k_u_Npm=s * veh.k_u_Npm,
        c_u_Nspm=s * veh.c_u_Nspm,
        actuator_limit_N=s * veh.actuator_limit_N,
    )
