"""Vehicle parameter sets: the report's light and heavy quarter cars (tables 1 and 2).

Mass reading
------------
Tables 1 and 2 of ARL-TR-5524 list ``m_s`` as the *total* chassis (sprung) mass
(1155.6 kg light, 34600 kg heavy). A quarter car carries one corner of it, and only
that reading reproduces the tables' modal rows: with ``m_s/4`` (288.9 kg and 8650 kg)
the damped natural frequencies of the 2-DOF model are 1.239 / 12.21 Hz (light, table:
1.237 / 12.15 Hz) and 1.056 / 10.95 Hz (heavy, table: 1.055 / 10.95 Hz), and the light
vehicle's footnoted damping ratio 0.17 is ``c_s / (2 sqrt(k_s m_s/4))`` = 0.170. With the
total mass the body mode would sit at 0.62 Hz. The presets therefore store the quarter
mass as ``sprung_mass_kg`` and keep the table's figure as ``total_sprung_mass_kg``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .errors import InputError
from .linear import matrices

# Range of every vehicle parameter [SI units]: positive ones at least VEHICLE_MIN, all at
# most VEHICLE_MAX: products of a few of them stay far from overflow (1e308), and the
# tests' deliberately unstable runs (a 1e-9 kg chassis, a 1e12 N actuator) stay inside.
VEHICLE_MIN = 1e-12
VEHICLE_MAX = 1e15

VehicleName = Literal["light", "heavy"]

GRAVITY_MPS2 = 9.81

# Suspension stroke (+- travel from static) of each preset [m]: the report states none; this
# project's assumption, which the rig's default configurations and the rig validation's
# travel check use too (:data:`quartercar_mj.rig.plan.VEHICLE_SUSPENSION_TRAVEL_M`). A
# vehicle of another name states :data:`DEFAULT_SUSPENSION_STROKE_M` unless given one.
SUSPENSION_STROKE_M = {"light": 0.15, "heavy": 0.25}
DEFAULT_SUSPENSION_STROKE_M = SUSPENSION_STROKE_M["light"]


@dataclass(frozen=True)
class Vehicle:
    """Quarter-car parameters, SI units.

    Attributes
    ----------
    name : str
        Preset name or a user label.
    sprung_mass_kg : float
        Quarter of the chassis mass carried by this corner [kg].
    unsprung_mass_kg : float
        Wheel, hub and tire mass [kg].
    k_s_Npm, c_s_Nspm : float
        Suspension spring rate [N/m] and damping [N s/m].
    k_u_Npm, c_u_Nspm : float
        Tire vertical stiffness [N/m] and damping [N s/m].
    actuator_limit_N : float
        Saturation of the active actuator force [N] (tables 3-4).
    wheel_radius_m : float
        Rolling radius for the contact-tire models [m] (not in the report).
    total_sprung_mass_kg : float
        The table's total chassis mass, kept for reference [kg].
    table_modes_Hz : tuple of float
        The table's modal rows (body, wheel hop) [Hz], for checks.
    suspension_stroke_m : float
        Stated suspension stroke: travel ``|z_s - z_u|`` from static the suspension allows
        [m] (:data:`SUSPENSION_STROKE_M`). The idealized car has no end stop there unless
        the run asks for its bump stop (``RunSpec.bump_stop``); every run states the travel
        beyond it (:mod:`quartercar_mj.limits`).
    """

    name: str
    sprung_mass_kg: float
    unsprung_mass_kg: float
    k_s_Npm: float
    c_s_Nspm: float
    k_u_Npm: float
    c_u_Nspm: float
    actuator_limit_N: float
    wheel_radius_m: float
    total_sprung_mass_kg: float = float("nan")
    table_modes_Hz: tuple[float, float] = (float("nan"), float("nan"))
    suspension_stroke_m: float = DEFAULT_SUSPENSION_STROKE_M

    def __post_init__(self) -> None:
        positive = (
            "sprung_mass_kg",
            "unsprung_mass_kg",
            "k_s_Npm",
            "k_u_Npm",
            "actuator_limit_N",
            "wheel_radius_m",
            "suspension_stroke_m",
        )
        nonnegative = ("c_s_Nspm", "c_u_Nspm")
        for field in positive + nonnegative:
            value = getattr(self, field)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise InputError(f"vehicle parameter {field}={value!r} must be a finite number")
            if field in positive and value <= 0:
                raise InputError(f"vehicle parameter {field}={value!r} must be > 0")
            if field in nonnegative and value < 0:
                raise InputError(f"vehicle parameter {field}={value!r} must be >= 0")
            if value > VEHICLE_MAX or (field in positive and value < VEHICLE_MIN):
                # Later arithmetic (modes, the rig's scaling, LQR weights) must not overflow
                # or divide by zero.
                raise InputError(f"vehicle parameter {field}={value!r} is outside {VEHICLE_MIN:g}..{VEHICLE_MAX:g}")
        if not math.isfinite(self.static_tire_load_N):
            raise InputError(
                f"vehicle masses {self.sprung_mass_kg:g} + {self.unsprung_mass_kg:g} kg give a "
                "non-finite static tire load"
            )

    @property
    def static_tire_load_N(self) -> float:
        """Static tire load ``(m_s + m_u) g`` [N]."""
        return (self.sprung_mass_kg + self.unsprung_mass_kg) * GRAVITY_MPS2

    def replace(self, **overrides: float) -> Vehicle:
        """Return a copy with some parameters overridden (validated).

        Raises
        ------
        InputError
            On an unknown parameter name or an invalid value.
        """
        names = {f.name for f in dataclasses.fields(self) if f.type in ("float", float)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise InputError(f"unknown vehicle parameter {unknown[0]!r}; known: {', '.join(sorted(names))}")
        # Only the float fields are accepted above; the checker matches ** against every field.
        return dataclasses.replace(self, **overrides)  # type: ignore[arg-type]

    def fastest_mode_radps(self) -> float:
        """Largest eigenvalue magnitude ``|lambda|`` [rad/s] of the passive 2-DOF car: what
        an explicit integrator's step must resolve (cached per vehicle)."""
        return _fastest_mode_radps(self)

    def modes(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Damped natural frequencies [Hz] and damping ratios of the passive 2-DOF car.

        Returns
        -------
        ((f_body_Hz, zeta_body), (f_wheel_Hz, zeta_wheel))
            Sorted by frequency; frequencies are ``|Im(lambda)| / 2 pi`` of the
            eigenvalues of the passive state matrix.
        """
        eig = np.linalg.eigvals(matrices(self)[0])
        upper = sorted(eig[eig.imag > 0], key=lambda e: e.imag)
        if len(upper) != 2:
            raise InputError(f"vehicle {self.name!r} has an overdamped mode; modal frequencies are undefined")
        return tuple((float(e.imag / (2 * np.pi)), float(-e.real / abs(e))) for e in upper)  # type: ignore[return-value]


@functools.lru_cache(maxsize=256)
def _fastest_mode_radps(veh: Vehicle) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(matrices(veh)[0]))))


PRESETS: dict[str, Vehicle] = {
    # Table 1 (El Madany et al.): total chassis 1155.6 kg; this corner carries a quarter.
    "light": Vehicle(
        name="light",
        sprung_mass_kg=1155.6 / 4,
        unsprung_mass_kg=28.58,
        k_s_Npm=19960.0,
        c_s_Nspm=816.46,
        k_u_Npm=155900.0,
        c_u_Nspm=0.0,
        actuator_limit_N=1.5e4,
        wheel_radius_m=0.30,
        total_sprung_mass_kg=1155.6,
        table_modes_Hz=(1.237, 12.15),
        suspension_stroke_m=SUSPENSION_STROKE_M["light"],
    ),
    # Table 2 (van der Aa et al.): total chassis 34600 kg.
    "heavy": Vehicle(
        name="heavy",
        sprung_mass_kg=34600.0 / 4,
        unsprung_mass_kg=1350.0,
        k_s_Npm=440000.0,
        c_s_Nspm=43100.0,
        k_u_Npm=6.5e6,
        c_u_Nspm=0.0,
        actuator_limit_N=1.5e6,
        wheel_radius_m=0.55,
        total_sprung_mass_kg=34600.0,
        table_modes_Hz=(1.055, 10.95),
        suspension_stroke_m=SUSPENSION_STROKE_M["heavy"],
    ),
}


def stated_stroke_default_m(name: str) -> float:
    """The suspension stroke a vehicle of this name states unless given another [m]."""
    return SUSPENSION_STROKE_M.get(name, DEFAULT_SUSPENSION_STROKE_M)


def vehicle(name: str, /, **overrides: float) -> Vehicle:
    """Look up a preset by name and apply parameter overrides.

    Parameters
    ----------
    name : {"light", "heavy"}
        Preset name.
    **overrides
        Any :class:`Vehicle` field, e.g. ``sprung_mass_kg=300.0``.

    Raises
    ------
    InputError
        Unknown preset or parameter, or an invalid value.
    """
    try:
        base = PRESETS[name]
    except KeyError:
        raise InputError(f"unknown vehicle {name!r}; choose from {', '.join(PRESETS)}") from None
    return base.replace(**overrides) if overrides else base
