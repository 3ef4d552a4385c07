"""Validating the test rig's design: the report's controllers and roads run on the rig model
and every limit of the :class:`~quartercar_mj.rig.RigSpec` is checked with its margin.

Checks come in two kinds:

* **rig** checks, from the specification, the linear rig model and a sine-dwell modal
  test of the MuJoCo rig: carriage masses (the vehicle's own and as the rig represents
  it) and their stacks, body and wheel-hop frequencies of the rig against the vehicle's
  (damped natural frequencies of the linear models; resonance peaks of the road
  transmissibility, measured by a 5 mm shaker dwell with friction on, against the vehicle
  model's), the shaker's loaded bandwidth against the wheel-hop frequency, the shaker's
  static load, the control rate against the rig's sample rate and the wheel-hop
  frequency (Nyquist).
* **run** checks, from each run's trajectory (controller x road x speed): travel of both
  carriages and of the suspension against the end stops, the actuator's commanded force
  and rate, the shaker's stroke, rate, acceleration and force, its tracking error, and
  the tire load. Rates, accelerations and forces are peaks over every physics step (the
  plant's ``peak_*`` columns), displacements the control-rate samples. Two more compare
  the run with the same run on the idealized car (the vehicle the rig represents,
  without its limits, friction and shaker): RMS chassis acceleration and suspension
  travel within :attr:`~quartercar_mj.rig.RigSpec.response_tolerance`.

A check passes when its margin is positive: ``limit - measured`` for an upper limit,
``measured - limit`` for a lower one. A force at exactly its limit (saturation) or a
travel at exactly an end stop fails.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .choices import MASS_MODES, MassMode
from .controllers import Controller, Passive
from .errors import InputError, UnstableRunError
from .fmt import number
from .identification import unsupported_identifications
from .loop import RoadInput, drive
from .params import Vehicle
from .plants.ideal import MEASURED
from .plants.rig import build_rig, overload, rig_modes, shaker_bandwidth_Hz, shaker_gain_deviation, static_shaker_load_N
from .registry import GPC_ID_DISTURBANCE, check_controller_name
from .rig_drive import DRIVE_MODES, LIMIT_UNITS, Drive, DriveMode, ShakerEnvelope, build_drive, response_band_Hz
from .rig_spec import RigSpec, mass_scale, represent, represent_controller
from .roads import ROAD_KINDS
from .spec import ControllerSpec, RoadSpec, RunSpec, read_toml

# The report's controllers (registry names) and roads; the speed of its time histories.
REPORT_CONTROLLERS = ("passive", "lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")
REPORT_ROADS = ("curb", "sine", "perryman3")
REPORT_SPEEDS_MPS = (10.0,)
# The default plan's controllers: the report's. Where one asks the car model itself for more
# suspension travel than the vehicle has (the table weights' absolute-state LQR and GPC
# implicit on the curb and Perryman 3), that case is the plan's, reported in part (a) and
# not played (:data:`VEHICLE_SUSPENSION_TRAVEL_M`).
DEFAULT_CONTROLLERS = REPORT_CONTROLLERS
# A preset's default plan's controllers where not the report's (none: since the rig's
# identification has its resolution, RIG_ID_CUTOFF, both vehicles run all five).
VEHICLE_CONTROLLERS: dict[str, tuple[str, ...]] = {}
# RMS height of the default plan's white-noise identification road on the rig [m]
# (:attr:`ValidationPlan.identification_noise_m`): the controllers' own 0.02 m, held at the
# 10 ms ticks and linearly interpolated, asks the shaker for 9.4 m/s and 17 000 m/s^2 at
# the 1 ms physics step (its corners), far beyond its 2 m/s and 200 m/s^2, and its 25 kN
# servo clamps (the heavy vehicle's model identified on the rig is then 33 % off the
# car's); 0.1 mm asks 0.047 m/s and 85 m/s^2, within half the envelope.
RIG_ID_WHITE_NOISE_M = 1e-4
# Resolution of the default plan's GPC identifications on the rig and on the car compared
# with it (:attr:`ValidationPlan.identification_cutoff`, ControllerSpec.id_cutoff): the
# directions of the column-scaled identification data below 1e-3 of the largest are not
# fitted. Measured (both vehicles, GPC implicit on its 10 Hz sine and GPC explicit on the
# 0.1 mm road): the car's data have every direction at >= 4.0e-2 of the largest and the
# rest at rounding (1e-15), so its fit is the report's (its runs equal to 4e-10); the rig
# adds directions at <= 1.2e-4 (the shaker servo's platform) down to 3e-9 (the guide
# friction), which the exact fit took as data: heavy GPC implicit's sine tire load then
# moved 7.3 % of the static load (of the 15.7 % it was off the car's).
RIG_ID_CUTOFF = 1e-3
# The report's controllers a preset's default plan leaves out, and why: part (a) of
# VALIDATION.md states it whenever the plan does not run one of them.
LEFT_OUT: dict[str, dict[str, str]] = {}
# Suspension travel (+- from static) of the vehicle a plan represents [m]: the report states
# none; this project's assumption for each preset, the default rig configuration's
# suspension stroke (the rig carries the vehicle's whole travel). A run whose car model
# (no end stops) needs more has left the vehicle: no rig can reproduce it.
VEHICLE_SUSPENSION_TRAVEL_M = {"light": 0.15, "heavy": 0.25}
# The default plan's sine: the report's (0.20 m, 1 m wavelength: 10 Hz at 10 m/s), its
# amplitude reduced to the shaker's envelope at its frequency. A sine's linear responses
# scale with its amplitude, so the plan accepts it down to a tenth of the report's (a band
# RMS distortion of up to 0.9); the other roads keep the 10 % of `drive_tolerance`.
SINE_DRIVE_TOLERANCE = 0.9


def is_gpc(name: str) -> bool:
    """Whether a registry name is one of the built-in GPCs (which identify before they run)."""
    return name.startswith("gpc-") and name.removeprefix("gpc-") in GPC_ID_DISTURBANCE


def default_controllers(vehicle_name: str) -> tuple[str, ...]:
    """The default plan's controllers for a vehicle preset."""
    return VEHICLE_CONTROLLERS.get(vehicle_name, DEFAULT_CONTROLLERS)


DEFAULT_ROADS = (RoadSpec("curb"), RoadSpec("sine"), RoadSpec("perryman3"))
RIG_CASE = "rig"
DRIVE_CASE = "drive"
VALIDATION_MD = "VALIDATION.md"
CHECKS_CSV = "checks.csv"

Sense = Literal["max", "min"]


@dataclass(frozen=True)
class ValidationPlan:
    """Which runs a validation makes on the rig.

    Attributes
    ----------
    controllers : tuple of str
        Registry names (default :data:`DEFAULT_CONTROLLERS`: the report's).
    roads : tuple of RoadSpec
        Default: the report's curb, sine and Perryman 3 stand-in (:data:`DEFAULT_ROADS`),
        each played as the drive the shaker can follow.
    speeds_mps : tuple of float
        Default: 10 m/s, the report's time-history speed.
    masses : {"scaled", "vehicle"}
        How the rig carries the vehicle (:func:`quartercar_mj.rig.represent`).
    duration_s, control_dt_s, physics_dt_s : float
        Run timing [s].
    seed : int
    drive_tolerance : float
        Largest distortion of a drive against its road the plan accepts: relative change
        of the RMS height over the band the vehicle responds to
        (:func:`quartercar_mj.rig_drive.response_band_Hz`).
    sine_drive_tolerance : float
        The same for a sine road (default :data:`SINE_DRIVE_TOLERANCE`, 0.9: its amplitude
        down to a tenth of the road's).
    suspension_travel_m : float, optional
        Suspension travel (+- from static) of the vehicle the plan represents [m]; a case
        whose idealized car (on the same drive, no end stops) needs more is the plan's,
        reported and not played on the rig. Default: the preset's
        (:data:`VEHICLE_SUSPENSION_TRAVEL_M`), none for another vehicle; ``inf``: every
        case played.
    envelope_usage : float
        Fraction of the shaker's stroke and velocity a drive is built to; the rest is
        room for the rig's response and tracking error.
    acceleration_usage : float
        The same for the acceleration and the force: the platform's acceleration
        overshoots a drive's (measured: up to 1.75 x at a curb rise's corners).
    mechanism_checks : bool
        Also run each case with the guide friction off and with the latency of one
        sample of the rig's real-time target (their effects on the controller's
        objective are checked), and with one control period of extra latency (its effect
        is reported).
    drive_mode : {"envelope", "least-demanding"}
        How drives are built (:func:`quartercar_mj.rig_drive.build_drive`): the least
        distorted the shaker plays, or the least demanding the tolerance accepts (what
        ``quartercar size-rig`` sizes for and writes into its rig file).
    modal_test : bool
        Run the sine-dwell modal test of the MuJoCo rig (the two resonance checks).
    identification_noise_m : float, optional
        RMS height [m] of a GPC's white-noise identification road on the rig and on the
        car it is compared with, where below the controller's own: the identification
        drive the shaker plays (``quartercar validate-rig`` without ``--spec``:
        :data:`RIG_ID_WHITE_NOISE_M`, within half the default shaker's envelope). Default:
        the controllers' own (0.02 m).
    identification_cutoff : float, optional
        Resolution of a GPC's identification data on the rig and on the car it is
        compared with (``ControllerSpec.id_cutoff``: directions of the column-scaled data
        matrix below this fraction of the largest are not fitted; ``quartercar
        validate-rig`` without ``--spec``: :data:`RIG_ID_CUTOFF`). Default: the
        controllers' own (0, the report's fit).
    """

    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    roads: tuple[RoadSpec, ...] = DEFAULT_ROADS
    speeds_mps: tuple[float, ...] = REPORT_SPEEDS_MPS
    masses: MassMode = "scaled"
    duration_s: float = 12.0
    control_dt_s: float = 0.01
    physics_dt_s: float = 0.001
    seed: int = 0
    drive_tolerance: float = 0.10
    sine_drive_tolerance: float = SINE_DRIVE_TOLERANCE
    suspension_travel_m: float | None = None
    envelope_usage: float = 0.9
    acceleration_usage: float = 0.5
    mechanism_checks: bool = True
    drive_mode: DriveMode = "envelope"
    modal_test: bool = True
    identification_noise_m: float | None = None
    identification_cutoff: float | None = None

    def __post_init__(self) -> None:
        for name in self.controllers:
            check_controller_name(name)
        if self.masses not in MASS_MODES:
            raise InputError(f"unknown rig mass representation {self.masses!r}; choose from {', '.join(MASS_MODES)}")
        for name in ("controllers", "roads", "speeds_mps"):
            if not getattr(self, name):
                raise InputError(f"the validation needs at least one entry in {name}")
        for road in self.roads:
            if not isinstance(road, RoadSpec):
                raise InputError(f"road {road!r} must be a RoadSpec")
        for v in self.speeds_mps:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise InputError(f"speed {v!r} must be a finite number > 0 [m/s]")
        for name, lo, hi in (
            ("drive_tolerance", 0.0, math.inf),
            ("sine_drive_tolerance", 0.0, math.inf),
            ("envelope_usage", 0.0, 1.0),
            ("acceleration_usage", 0.0, 1.0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo < v <= hi):
                raise InputError(f"{name}={v!r} must be a number in ({lo:g}, {hi:g}]")
        n = self.identification_noise_m
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, float)) or not (0 < n < math.inf)):
            raise InputError(f"identification_noise_m={n!r} must be a finite number > 0 [m]")
        c = self.identification_cutoff
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float)) or not (0 <= c < 1)):
            raise InputError(f"identification_cutoff={c!r} must be a number in [0, 1)")
        t = self.suspension_travel_m
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or math.isnan(t) or t <= 0):
            raise InputError(f"suspension_travel_m={t!r} must be a number > 0 [m] (inf: no limit)")
        if self.drive_mode not in DRIVE_MODES:
            raise InputError(f"unknown drive_mode {self.drive_mode!r}; choose from {', '.join(DRIVE_MODES)}")
        for name in ("mechanism_checks", "modal_test"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name}={getattr(self, name)!r} must be true or false")
        labels = [road_label(r) for r in self.roads]
        if len(set(labels)) != len(labels):
            raise InputError(f"the plan names a road twice: {', '.join(labels)}")
        # Timing and seed checked as a run checks them, before any rig check uses them.
        from .params import PRESETS

        RunSpec(
            vehicle=PRESETS["light"],
            duration_s=self.duration_s,
            control_dt_s=self.control_dt_s,
            physics_dt_s=self.physics_dt_s,
            seed=self.seed,
        )

    def tolerance(self, road: RoadSpec) -> float:
        """The distortion the plan accepts for a road's drive."""
        return self.sine_drive_tolerance if road.kind == "sine" else self.drive_tolerance

    def travel_m(self, veh: Vehicle) -> float:
        """The vehicle's suspension travel the plan's cases must stay within in the car
        model [m] (:attr:`suspension_travel_m`; inf: no limit)."""
        if self.suspension_travel_m is not None:
            return float(self.suspension_travel_m)
        return VEHICLE_SUSPENSION_TRAVEL_M.get(veh.name, math.inf)

    def drive_length_s(self) -> float:
        """Length of a drive: the run, the longest preview and two ticks [s]."""
        preview = max(ControllerSpec(name=c).preview_samples for c in self.controllers)
        return self.duration_s + (preview + 2) * self.control_dt_s

    def drives(self, veh: Vehicle, rig: RigSpec) -> list[Drive]:
        """The shaker drive of every road x speed (:func:`~quartercar_mj.rig_drive.build_drive`),
        for the rig carrying ``veh`` (its envelope with that payload, the vehicle's band)."""
        carried = represent(veh, rig, self.masses)
        env = ShakerEnvelope.of(rig, carried)
        band = response_band_Hz(veh, rig)
        return [
            build_drive(
                road,
                road_label(road),
                float(v),
                self.drive_length_s(),
                self.physics_dt_s,
                self.seed,
                env,
                band,
                self.tolerance(road),
                self.envelope_usage,
                self.drive_mode,
                self.acceleration_usage,
            )
            for road in self.roads
            for v in self.speeds_mps
        ]

    def identification(self, ctrl: ControllerSpec) -> ControllerSpec:
        """The controller with its identification as the rig makes it: a white-noise road
        as the rig plays it (:attr:`identification_noise_m`, where below its own) and a
        GPC's fit at the rig data's resolution (:attr:`identification_cutoff`); others
        unchanged."""
        if not is_gpc(ctrl.name):  # nothing identified
            return ctrl
        disturbance = ctrl.id_disturbance or GPC_ID_DISTURBANCE[ctrl.name.removeprefix("gpc-")]
        noise, cutoff = self.identification_noise_m, self.identification_cutoff
        if noise is not None and disturbance == "white" and ctrl.id_amplitude_m > noise:
            ctrl = dataclasses.replace(ctrl, id_amplitude_m=noise)
        if cutoff is not None:
            ctrl = dataclasses.replace(ctrl, id_cutoff=cutoff)
        return ctrl

    def specs(self, veh: Vehicle, rig: RigSpec, road: RoadSpec, speed_mps: float) -> list[RunSpec]:
        """The run specs on one road (a drive file) and speed: the vehicle as the rig carries
        it (and the controllers' force weight to match,
        :func:`~quartercar_mj.rig.represent_controller`), every controller."""
        carried = represent(veh, rig, self.masses)
        return [
            RunSpec(
                vehicle=carried,
                road=road,
                speed_mps=float(speed_mps),
                controller=self.identification(represent_controller(ControllerSpec(name=c), veh, rig, self.masses)),
                duration_s=self.duration_s,
                seed=self.seed,
                control_dt_s=self.control_dt_s,
                physics_dt_s=self.physics_dt_s,
                plant="rig",
                rig=rig,
            )
            for c in self.controllers
        ]


def road_label(road: RoadSpec) -> str:
    """Name of a road in reports: its kind, with a sine's amplitude and wavelength or a
    random road's class when they are not the report's, a CSV's file name."""
    if road.kind == "sine":
        extra = []
        if road.sine_amplitude_m != 0.20:
            extra.append(f"{1e3 * road.sine_amplitude_m:g} mm")
        if road.sine_wavelength_m != 1.0:
            extra.append(f"{road.sine_wavelength_m:g} m")
        return "sine" + (f" {' '.join(extra)}" if extra else "")
    if road.kind == "perryman3" and road.iso_class != "D":
        return f"perryman3 {road.iso_class}"
    if road.kind == "csv":
        return f"csv {Path(str(road.csv_path)).stem}"
    return road.kind


@dataclass(frozen=True)
class Check:
    """One checked quantity against one limit.

    Attributes
    ----------
    case : str
        ``"rig"`` or the run, e.g. ``"lqr / curb / 10 m/s"``.
    name : str
        What is checked, e.g. ``"shaker stroke"``.
    measured, limit : float
        In ``unit``; ``measured`` is NaN when the run could not be made.
    unit : str
    sense : {"max", "min"}
        ``max``: ``measured`` must stay below ``limit``; ``min``: above it.
    note : str
    inclusive : bool
        Whether ``measured == limit`` passes (a mass at the carriage limit does; a force
        at its limit is saturated and does not).
    """

    case: str
    name: str
    measured: float
    limit: float
    unit: str
    sense: Sense = "max"
    note: str = ""
    inclusive: bool = False

    @property
    def margin(self) -> float:
        """Distance to the limit, positive on the safe side [unit]."""
        return self.limit - self.measured if self.sense == "max" else self.measured - self.limit

    @property
    def margin_fraction(self) -> float:
        """:attr:`margin` over ``|limit|`` (NaN for a zero limit)."""
        return self.margin / abs(self.limit) if self.limit else math.nan

    @property
    def passed(self) -> bool:
        return bool(self.margin >= 0.0 if self.inclusive else self.margin > 0.0)

    def row(self) -> dict[str, Any]:
        """The ``checks.csv`` row."""
        return {
            "case": self.case,
            "check": self.name,
            "measured": self.measured,
            "limit": self.limit,
            "unit": self.unit,
            "sense": self.sense,
            "margin": self.margin,
            "margin_fraction": self.margin_fraction,
            "inclusive": self.inclusive,
            "passed": self.passed,
            "note": self.note,
        }


# Sine-dwell modal test on the rig model: road amplitude [m], golden-section steps per
# resonance, the search band around the model's mode, settling time in decay constants
# 1 / (zeta w), and whole periods fitted after settling.
DWELL_AMPLITUDE_M = 0.005
DWELL_SEARCH_STEPS = 14
DWELL_BAND = (0.6, 1.6)
DWELL_SETTLE_DECAYS = 6.0
# Longest transient a dwell point waits for [s]: a nearly undamped mode would otherwise
# ask for minutes per point (the fit then sees a small residual transient).
DWELL_MAX_SETTLE_S = 30.0
DWELL_PERIODS = 4
# Resonances the dwell test looks for: name, body index, and the vehicle output.
RESONANCES = (("body", "z_s", 0), ("wheel-hop", "z_u", 1))


def dwell_gain(plant, f_Hz: float, amplitude_m: float, settle_s: float, output: str) -> float:
    """Steady-state amplitude ratio ``|output| / |z_r|`` of a shaker sine dwell on the rig.

    Parameters
    ----------
    plant : RigPlant
        Reset before the dwell.
    f_Hz, amplitude_m : float
        Road (shaker reference) frequency [Hz] and amplitude [m].
    settle_s : float
        Time left for the transient [s]; then :data:`DWELL_PERIODS` periods are fitted
        with a least-squares sine at ``f_Hz``.
    output : {"z_s", "z_u"}
        Sensor of the carriage.
    """
    dt = plant.physics_dt_s
    row = MEASURED.index({"z_s": "z_s_m", "z_u": "z_u_m"}[output])
    w = 2 * math.pi * f_Hz
    n_settle = int(math.ceil(settle_s / dt))
    n_fit = int(math.ceil(DWELL_PERIODS / f_Hz / dt))
    n = n_settle + n_fit
    z = amplitude_m * np.sin(w * (dt * np.arange(n + 1)))
    # Through the stepping loop at one physics step per tick, passive: every step's
    # start state is a sample (the road is the step's mean and mean rate, as in any run).
    plant.reset()
    rec = drive(
        plant,
        Passive(),
        RoadInput.from_function(
            lambda t: amplitude_m * np.sin(w * t),
            lambda t: amplitude_m * (1.0 - np.cos(w * t)) / w,
            z,
            n_ticks=n,
            physics_dt_s=dt,
            control_dt_s=dt,
            substeps=1,
        ),
        n_ticks=n,
        substeps=1,
        control_dt_s=dt,
        speed_mps=0.0,
        force_limit_N=0.0,
        record_internals=False,
    ).measured
    y = rec[n_settle:, row]
    t = dt * np.arange(n_settle, n_settle + n_fit)
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.hypot(coef[0], coef[1])) / amplitude_m


def _golden_max(f, lo: float, hi: float, steps: int) -> float:
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = f(a), f(b)
    for _ in range(steps):
        if fa > fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = f(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = f(b)
    return 0.5 * (lo + hi)


def measured_resonances(
    veh: Vehicle, rig: RigSpec, amplitude_m: float = DWELL_AMPLITUDE_M, physics_dt_s: float = 1e-3
) -> dict[str, float]:
    """Body and wheel-hop resonances of the rig model found by a sine dwell [Hz].

    The peak of ``|z_s / z_r|`` near the body mode and of ``|z_u / z_r|`` near the wheel hop,
    by golden-section search over the shaker frequency, each point a dwell of the MuJoCo
    rig (guide friction, servo, stops included) at ``amplitude_m``.
    """
    plant = build_rig(veh, rig, physics_dt_s)
    modes = rig_modes(veh, rig)
    out = {}
    for name, output, i in RESONANCES:
        f0, zeta = modes[i]
        if not math.isfinite(f0):
            raise InputError(f"the rig has no oscillatory {name} mode (overdamped): no resonance to dwell on")
        settle = min(DWELL_SETTLE_DECAYS / (zeta * 2 * math.pi * f0), DWELL_MAX_SETTLE_S)
        out[name] = _golden_max(
            lambda f: dwell_gain(plant, f, amplitude_m, settle, output),
            DWELL_BAND[0] * f0,
            DWELL_BAND[1] * f0,
            DWELL_SEARCH_STEPS,
        )
    return out


def vehicle_resonances(veh: Vehicle) -> dict[str, float]:
    """Peaks of the vehicle model's ``|z_s / z_r|`` and ``|z_u / z_r|`` near its modes [Hz]
    (python-control frequency response of :func:`quartercar_mj.linear.continuous` on a
    fine grid)."""
    import control as ct

    from .linear import continuous

    sys = continuous(veh)
    road = ct.ss2tf(sys[:, 1]) + ct.ss2tf(sys[:, 2]) * ct.tf("s")  # z_r with zd_r = s z_r
    out = {}
    for (name, output, _i), (f0, _) in zip(RESONANCES, veh.modes()):
        f = np.linspace(DWELL_BAND[0] * f0, DWELL_BAND[1] * f0, 20001)
        row = ("z_s", "zd_s", "z_u", "zd_u", "zdd_s", "susp_defl", "tire_defl").index(output)
        gain = np.abs(road[row, 0](2j * np.pi * f))
        out[name] = float(f[np.argmax(gain)])
    return out


def vehicle_masses(veh: Vehicle, rig: RigSpec) -> list[tuple[str, float, float]]:
    """The vehicle's own masses against the carriage limit: ``(name, kg, limit kg)`` rows,
    and :func:`~quartercar_mj.rig_spec.mass_scale` is what the scaled representation
    multiplies them by."""
    lim = rig.max_carriage_mass_kg
    return [("sprung (quarter)", veh.sprung_mass_kg, lim), ("unsprung", veh.unsprung_mass_kg, lim)]


def rig_checks(veh: Vehicle, rig: RigSpec, plan: ValidationPlan) -> list[Check]:
    """Checks from the specification, the linear rig model and the sine-dwell modal test.

    Parameters
    ----------
    veh : Vehicle
        The vehicle itself; its masses as the plan's representation carries them are
        checked (the vehicle's own are the plan's to report, :func:`vehicle_masses`).
    rig : RigSpec
    plan : ValidationPlan
        Its mass representation and control period.
    """
    carried = represent(veh, rig, plan.masses)
    lim = rig.max_carriage_mass_kg
    how = f"{plan.masses} masses; report: carriages up to {lim:g} kg"
    out = [
        Check(RIG_CASE, "sprung carriage mass as carried", carried.sprung_mass_kg, lim, "kg", note=how, inclusive=True),
        Check(RIG_CASE, "unsprung carriage mass as carried", carried.unsprung_mass_kg, lim, "kg", inclusive=True),
        Check(
            RIG_CASE,
            "sprung mass stack (carried - tare)",
            carried.sprung_mass_kg - rig.sprung_tare_kg,
            0.0,
            "kg",
            "min",
            note=f"tare {rig.sprung_tare_kg:g} kg",
            inclusive=True,
        ),
        Check(
            RIG_CASE,
            "unsprung mass stack (carried - tare)",
            carried.unsprung_mass_kg - rig.unsprung_tare_kg,
            0.0,
            "kg",
            "min",
            note=f"tare {rig.unsprung_tare_kg:g} kg",
            inclusive=True,
        ),
    ]
    (vb, _), (vh, _) = veh.modes()
    (rb, _), (rh, _) = rig_modes(carried, rig)[:2]
    for label, f_rig, f_veh in (("body", rb, vb), ("wheel-hop", rh, vh)):
        out.append(
            Check(
                RIG_CASE,
                f"{label} mode deviation, linear rig model",
                abs(f_rig - f_veh) / f_veh,
                rig.mode_tolerance,
                "1",
                note=f"rig {f_rig:.4g} Hz, vehicle {f_veh:.4g} Hz",
            )
        )
    reference = vehicle_resonances(veh)
    why = overload(carried, rig)
    if why:  # the rig cannot carry the vehicle at all
        measured = {}
        out += [
            Check(
                RIG_CASE,
                f"{name} resonance deviation, sine dwell on the rig",
                math.nan,
                rig.mode_tolerance,
                "1",
                note=f"not measured: {why}",
            )
            for name, _, _ in RESONANCES
        ]
    elif plan.modal_test:
        measured = measured_resonances(carried, rig, physics_dt_s=plan.physics_dt_s)
    else:
        measured = {}
    for name, f_rig in measured.items():
        f_veh = reference[name]
        out.append(
            Check(
                RIG_CASE,
                f"{name} resonance deviation, sine dwell on the rig",
                abs(f_rig - f_veh) / f_veh,
                rig.mode_tolerance,
                "1",
                note=f"rig {f_rig:.4g} Hz (MuJoCo, {1e3 * DWELL_AMPLITUDE_M:g} mm shaker dwell, friction "
                f"{rig.guide_friction_N:g} N), vehicle {f_veh:.4g} Hz (peak of its road transmissibility)",
            )
        )
    bw = shaker_bandwidth_Hz(carried, rig)
    out.append(
        Check(
            RIG_CASE,
            "shaker bandwidth (loaded, -3 dB)",
            bw,
            rig.bandwidth_ratio_min * rh,
            "Hz",
            "min",
            note=f"{rig.bandwidth_ratio_min:g} x the rig's wheel hop {rh:.4g} Hz; design "
            f"{rig.shaker_bandwidth_Hz:g} Hz unloaded",
        )
    )
    dev, f_dev = shaker_gain_deviation(carried, rig, rig.bandwidth_ratio_min * rh)
    out.append(
        Check(
            RIG_CASE,
            "shaker gain flatness (loaded) up to the bandwidth target",
            dev,
            rig.flatness_tolerance,
            "1",
            note=f"largest | |z_p/z_r| - 1 | up to {rig.bandwidth_ratio_min * rh:.4g} Hz, at {f_dev:.3g} Hz",
        )
    )
    out.append(
        Check(
            RIG_CASE,
            "shaker static load",
            static_shaker_load_N(carried, rig),
            rig.shaker_force_limit_N,
            "N",
            note="platform and both carriages",
        )
    )
    rate = 1.0 / plan.control_dt_s
    out.append(
        Check(RIG_CASE, "control rate within the rig's sample rate", rate, rig.sample_rate_Hz, "Hz", inclusive=True)
    )
    out.append(Check(RIG_CASE, "control rate above twice the wheel hop (Nyquist)", rate, 2.0 * rh, "Hz", "min"))
    return out


def _peak(traj, column: str) -> float:
    return float(np.max(np.abs(traj[column])))


def run_checks(case: str, traj, rig: RigSpec) -> list[Check]:
    """Checks of one run's trajectory against the rig's limits.

    Parameters
    ----------
    case : str
        Label of the run.
    traj : Trajectory
        A rig run's trajectory (with the ``shaker_*`` and ``peak_*`` columns).
    rig : RigSpec
    """
    road = np.asarray(traj["road_m"], float)
    err = np.asarray(traj["shaker_z_m"], float) - road
    road_rms = float(np.sqrt(np.mean((road - road.mean()) ** 2)))
    tracking = float(np.sqrt(np.mean(err**2))) / road_rms if road_rms > 0 else 0.0
    return [
        Check(case, "sprung carriage travel", _peak(traj, "z_s_m"), rig.sprung_travel_m, "m"),
        Check(case, "unsprung carriage travel", _peak(traj, "z_u_m"), rig.unsprung_travel_m, "m"),
        Check(case, "suspension stroke", _peak(traj, "susp_defl_m"), rig.suspension_stroke_m, "m"),
        Check(
            case,
            "actuator force commanded",
            _peak(traj, "force_cmd_N"),
            rig.actuator_peak_force_N,
            "N",
            note="above the limit the actuator saturates",
        ),
        Check(case, "actuator velocity", _peak(traj, "peak_actuator_rate_mps"), rig.actuator_velocity_limit_mps, "m/s"),
        Check(
            case,
            "shaker stroke",
            _peak(traj, "shaker_z_m"),
            rig.shaker_stroke_m,
            "m",
            note=f"road demand {float(np.max(np.abs(road))):.4g} m",
        ),
        Check(case, "shaker velocity", _peak(traj, "peak_shaker_zd_mps"), rig.shaker_velocity_limit_mps, "m/s"),
        Check(
            case,
            "shaker acceleration",
            _peak(traj, "peak_shaker_zdd_mps2"),
            rig.shaker_acceleration_limit_mps2,
            "m/s^2",
        ),
        Check(
            case,
            "shaker force",
            _peak(traj, "peak_shaker_force_N"),
            rig.shaker_force_limit_N,
            "N",
            note="static load included; at the limit the servo saturates",
        ),
        Check(case, "shaker tracking error (RMS / road RMS)", tracking, rig.tracking_error_max, "1"),
        Check(
            case,
            "floor load",
            _peak(traj, "peak_floor_load_N"),
            rig.floor_load_limit_N,
            "N",
            note="weight and inertia forces of the platform and carriages, sum m (zdd + g)",
        ),
        Check(
            case,
            "frame load",
            _peak(traj, "peak_frame_load_N"),
            rig.frame_load_limit_N,
            "N",
            note="guide friction and end stops of the carriages on the columns",
        ),
        Check(
            case,
            "end-stop impacts",
            float(np.sum(traj["stop_impacts"])),
            0.0,
            "",
            note=f"peak end-stop force {_peak(traj, 'peak_stop_force_N'):.4g} N (carriages, suspension, shaker)",
            inclusive=True,
        ),
    ]


def drive_checks(drive: Drive, rig: RigSpec, plan: ValidationPlan, carried: Vehicle) -> list[Check]:
    """Checks of one drive: its distortion against the plan's tolerance and what it asks of
    the shaker against the rig's limits (at a limit passes: the drive is playable)."""
    case = f"{DRIVE_CASE}: {drive.label}"
    env = ShakerEnvelope.of(rig, carried)
    out = [
        Check(
            case,
            "drive distortion (band RMS)",
            drive.distortion,
            drive.tolerance,
            "1",
            note=f"{drive.method}: {drive.detail}; band {drive.band_Hz[0]:.3g}-{drive.band_Hz[1]:.3g} Hz",
            inclusive=True,
        )
    ]
    road = drive.road_demand.limits(env)
    for name, (demand, limit) in drive.demand.limits(env).items():
        note = f"the road itself asks {road[name][0]:.4g} {LIMIT_UNITS[name]}"
        if name == "force":
            note += " (static load, platform inertia and the passive vehicle's tire load)"
        out.append(Check(case, f"drive {name}", demand, limit, LIMIT_UNITS[name], note=note, inclusive=True))
    return out


@dataclass(frozen=True)
class Feasibility:
    """What one literal road at one speed asks of the shaker.

    Attributes
    ----------
    road : str
    speed_mps : float
    demand : dict of str to (float, float)
        ``{limit: (demand, rig limit)}`` for stroke, velocity, acceleration, force.
    """

    road: str
    speed_mps: float
    demand: dict[str, tuple[float, float]]

    @property
    def playable(self) -> bool:
        """Whether the shaker plays the road as it is."""
        return all(d <= lim for d, lim in self.demand.values())

    def ratios(self) -> dict[str, float]:
        """Demand over limit per limit."""
        return {k: d / lim for k, (d, lim) in self.demand.items()}


def feasibility(
    veh: Vehicle, rig: RigSpec, plan: ValidationPlan, roads: Sequence[RoadSpec], speeds_mps: Sequence[float]
) -> list[Feasibility]:
    """What each literal road at each speed asks of the shaker carrying ``veh`` (over the
    plan's duration, at its physics step), against the rig's limits."""
    from .rig_drive import Demand

    env = ShakerEnvelope.of(rig, represent(veh, rig, plan.masses))
    out = []
    for road in roads:
        profile = road.build(plan.seed)
        for v in speeds_mps:
            n = int(math.ceil(plan.duration_s / plan.physics_dt_s)) + 1
            x = float(v) * plan.physics_dt_s * np.arange(n)
            x = x[x <= profile.length_m]
            demand = Demand.of(profile.height_m(x), plan.physics_dt_s, env)
            out.append(Feasibility(road_label(road), float(v), demand.limits(env)))
    return out


def response_checks(case: str, traj, reference, rig: RigSpec, static_tire_load_N: float) -> list[Check]:
    """How closely the rig reproduces the vehicle: RMS chassis acceleration, RMS suspension
    travel and the minimum tire load (as a fraction of ``static_tire_load_N``) of a rig run
    against the same run on the idealized car (``reference``)."""
    out = []
    for label, column in (
        ("chassis RMS acceleration vs the car model", "zdd_s_mps2"),
        ("suspension RMS travel vs the car model", "susp_defl_m"),
    ):
        rig_rms = float(np.sqrt(np.mean(np.square(traj[column]))))
        car_rms = float(np.sqrt(np.mean(np.square(reference[column]))))
        deviation = abs(rig_rms - car_rms) / car_rms if car_rms > 0 else math.inf
        out.append(
            Check(case, label, deviation, rig.response_tolerance, "1", note=f"rig {rig_rms:.4g}, car {car_rms:.4g}")
        )
    # Lift-off is the drive's and the vehicle's (the car model's tire is bilateral too):
    # the rig is checked against the car, the car's own minimum reported.
    rig_min, car_min = float(np.min(traj["tire_force_N"])), float(np.min(reference["tire_force_N"]))
    out.append(
        Check(
            case,
            "minimum tire load vs the car model (of the static load)",
            abs(rig_min - car_min) / static_tire_load_N,
            rig.response_tolerance,
            "1",
            note=f"rig {rig_min:.4g} N, car {car_min:.4g} N"
            + (
                "; below 0 the tire would leave the road (the car model's tire is bilateral too)"
                if car_min <= 0
                else ""
            ),
        )
    )
    return out


def case_label(spec: RunSpec) -> str:
    """``"controller / road / speed"`` of a run."""
    return f"{spec.controller.name} / {spec.road.kind} / {spec.speed_mps:g} m/s"


class OneTickLate(Controller):
    """A controller whose command reaches the actuator one control period late (the extra
    sensor-to-actuator latency of a hardware loop); the first tick applies no force.

    Every other member of the contract (identification, preview, internals) is the wrapped
    controller's; it offers no linear law (the delay is not in the wrapped law's numbers).
    """

    def __init__(self, inner: Controller) -> None:
        self._inner = inner
        self._held = 0.0
        self.name = inner.name
        self.preview_samples = inner.preview_samples
        self.identification_request = inner.identification_request
        self.internals = inner.internals
        self.begin_identification = inner.begin_identification
        self.finish_identification = inner.finish_identification

    def reset(self) -> None:
        self._inner.reset()
        self._held = 0.0

    def __call__(self, obs) -> float:
        out, self._held = self._held, float(self._inner(obs))
        return out

    def describe(self) -> dict:
        return {**self._inner.describe(), "extra_latency_ticks": 1}


def objective_of(result) -> tuple[float, str]:
    """The run's score: the controller's objective ``J`` (its own outputs and weights,
    :func:`~quartercar_mj.metrics.objective_J`), or for a controller without one (passive)
    the RMS chassis acceleration."""
    from .metrics import objective_J

    traj = result.trajectory
    objective = result.controller_info.get("objective")
    if objective:
        return objective_J(traj, objective, result.spec.control_dt_s), "J"
    return float(np.sqrt(np.mean(np.square(traj["zdd_s_mps2"])))), "RMS chassis acceleration [m/s^2]"


@dataclass(frozen=True)
class Effect:
    """How much a change to the rig or loop moves a run's objective.

    Attributes
    ----------
    case, name : str
    objective : str
        What is scored (:func:`objective_of`).
    value, changed : float
        The objective on the rig as specified and with the change.
    what : str
        The change, e.g. ``"with the guide friction off"``.
    """

    case: str
    name: str
    objective: str
    value: float
    changed: float
    what: str

    @property
    def effect(self) -> float:
        """``|changed - value| / |value|``."""
        return abs(self.changed - self.value) / abs(self.value) if self.value else math.inf

    def check(self, tolerance: float) -> Check:
        """The effect as a check against ``tolerance``."""
        return Check(
            self.case,
            self.name,
            self.effect,
            tolerance,
            "1",
            note=f"{self.objective}: {self.value:.4g} on the rig, {self.changed:.4g} {self.what}",
        )


@dataclass(frozen=True)
class CarDemand:
    """What one case asks of the vehicle: the idealized car (no end stops) on the same drive.

    Attributes
    ----------
    case : str
    peak_m, rms_m : float
        Peak and RMS suspension travel ``|z_s - z_u|`` of the car model [m].
    travel_m : float
        The vehicle's suspension travel the plan assumes [m] (inf: no limit).
    """

    case: str
    peak_m: float
    rms_m: float
    travel_m: float

    @property
    def played(self) -> bool:
        """Whether the car model stays within the vehicle's travel (the case is played on the rig)."""
        return self.peak_m <= self.travel_m


@dataclass(frozen=True)
class CaseTask:
    """One validation case for :func:`run_case`: a label, the rig run's spec and what else to
    run (``mechanism``: the friction-off run, with ``latency_s`` above 0 the run with the
    command that much late (checked), with ``latency`` the one-tick-late run (reported));
    ``travel_m``: the vehicle's suspension travel, beyond which the case is not played."""

    case: str
    spec: RunSpec
    mechanism: bool = True
    keep_result: bool = False
    latency: bool = True
    travel_m: float = math.inf
    latency_s: float = 0.0


def real_time_latency_s(rig: RigSpec) -> float:
    """Sensor-to-actuator latency of the rig's real-time target: one of its samples,
    ``1 / sample_rate_Hz`` (it reads the sensors at a sample and writes the command at the
    next) [s]."""
    return 1.0 / rig.sample_rate_Hz


def run_case(task: CaseTask) -> tuple[list[Check], list[Effect], Any, CarDemand | None]:
    """Run one case: the idealized car on the drive (what the case asks of the vehicle, and
    the fidelity reference), and, if the car stays within ``task.travel_m``, the rig run
    and its checks and, with ``task.mechanism``, the rig with its guide friction off, with
    the real-time target's latency and with one control period of extra latency (their
    effect on the objective).

    A module-level function of picklable arguments, so that a process pool or a Dask
    cluster can run the cases.

    Returns
    -------
    (checks, effects, result, demand)
        ``effects`` the reported (unchecked) one-tick latency effects; ``result`` the rig
        run's :class:`~quartercar_mj.sim.RunResult` if ``task.keep_result``, else None;
        ``demand`` the car model's suspension travel (None if the car run diverged). A
        case beyond the vehicle's travel has no checks and no result.
    """
    from .registry import make_controller
    from .sim import simulate

    case, spec = task.case, task.spec
    effects: list[Effect] = []
    car_spec = dataclasses.replace(spec, plant="car", rig=None)
    reference, demand, car_failure = None, None, None
    try:
        reference = simulate(car_spec).trajectory
    except UnstableRunError as exc:
        car_failure = Check(case, "car model run completes", math.nan, 0.0, "", "min", note=str(exc))
    else:
        susp = np.asarray(reference["susp_defl_m"], float)
        demand = CarDemand(case, float(np.max(np.abs(susp))), float(np.sqrt(np.mean(susp**2))), task.travel_m)
        if not demand.played:
            return [], effects, None, demand
    try:
        result = simulate(spec)
    except UnstableRunError as exc:  # a finding about the rig; bad input (InputError) is raised
        return [Check(case, "run completes", math.nan, 0.0, "", "min", note=str(exc))], effects, None, demand
    except InputError as exc:
        # A controller that cannot be identified on the rig is a finding: the same spec got past
        # the car run above (bad input would have raised there), which ran or diverged.
        note = f"fails on the rig, {'runs' if car_failure is None else 'diverges'} on the car: {exc}"
        checks = [Check(case, "run completes", math.nan, 0.0, "", "min", note=note)]
        return checks + ([car_failure] if car_failure is not None else []), effects, None, demand
    traj = result.trajectory
    checks = run_checks(case, traj, spec.rig)
    for reason in unsupported_identifications(result.controller_info):
        # A law fitted to rounding is no evidence about the rig: never passed silently.
        checks.append(Check(case, "identification supported by its data", math.nan, 0.0, "", "min", note=reason))
    if car_failure is not None:
        checks.append(car_failure)
    else:
        checks += response_checks(case, traj, reference, spec.rig, spec.vehicle.static_tire_load_N)
    if task.mechanism:
        rig = spec.rig
        late = build_rig(spec.vehicle, rig, spec.physics_dt_s) if task.latency_s > 0 else None
        if late is not None:
            late.command_delay_s = task.latency_s
        variants = [
            (
                "guide friction effect on the objective",
                dataclasses.replace(spec, rig=rig.replace(guide_friction_N=0.0)),
                None,
                None,
                "with the guide friction off",
                True,
            )
        ]
        if late is not None:
            variants.append(
                (
                    "real-time target latency effect on the objective",
                    spec,
                    None,
                    late,
                    f"with the command {1e3 * task.latency_s:.4g} ms late (one sample of the "
                    f"{rig.sample_rate_Hz:g} Hz real-time target)",
                    True,
                )
            )
        if task.latency:
            variants.append(
                (
                    "one tick of extra latency, effect on the objective",
                    spec,
                    OneTickLate(make_controller(spec.controller, spec.vehicle, spec.control_dt_s)),
                    None,
                    f"with the command {1e3 * spec.control_dt_s:g} ms late",
                    False,
                )
            )
        for name, other_spec, ctrl, plant, what, checked in variants:
            try:
                other = simulate(other_spec, controller=ctrl, plant=plant)
            except UnstableRunError as exc:
                effect = Effect(case, name, *objective_of(result)[::-1], math.nan, what + f": {exc}")
            else:
                j, label = objective_of(result)
                if unsupported_identifications(other.controller_info):
                    # e.g. with the friction off the rig is linear, its noise-free data exact and
                    # the law's fit rounding (controllers.sysid): the effect is shown, flagged
                    what += "; its identification is flagged unsupported by its data (docs/rig.md)"
                effect = Effect(case, name, label, j, objective_of(other)[0], what)
            if checked:  # the rig's friction and its real-time target's latency: checked
                checks.append(effect.check(rig.response_tolerance))
            else:  # a tick of latency is a loop that writes late: reported
                effects.append(effect)
    return checks, effects, (result if task.keep_result else None), demand


@dataclass
class RigValidation:
    """A finished validation.

    Attributes
    ----------
    vehicle : Vehicle
        The vehicle validated (before any scaling).
    rig : RigSpec
    plan : ValidationPlan
    checks : list of Check
        Rig checks first, then each drive's, then each run's.
    model_xml : str
        The rig model carrying the vehicle (MJCF after the MjSpec edits); empty if the
        rig cannot hold it.
    wall_time_s : float
    results : list of RunResult
        The runs, when ``validate_rig(..., keep_results=True)``.
    drives : list of Drive
        The shaker drive of each road and speed.
    feasibility : list of Feasibility
        What the report's literal roads at the plan's speeds ask of the shaker.
    effects : list of Effect
        One control period of extra latency: its effect on each run's objective
        (reported, not checked: a loop that writes a tick late is not the rig's design;
        the real-time target's own latency is checked).
    demands : list of CarDemand
        What each case asks of the vehicle (the car model's suspension travel); a case
        beyond the vehicle's travel is the plan's and is not played on the rig.
    """

    vehicle: Vehicle
    rig: RigSpec
    plan: ValidationPlan
    checks: list[Check]
    model_xml: str
    wall_time_s: float = 0.0
    results: list[Any] = field(default_factory=list, repr=False)
    drives: list[Drive] = field(default_factory=list, repr=False)
    feasibility: list[Feasibility] = field(default_factory=list)
    effects: list[Effect] = field(default_factory=list)
    demands: list[CarDemand] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def beyond_vehicle(self) -> list[CarDemand]:
        """The cases the plan asks beyond the vehicle's travel (not played)."""
        return [d for d in self.demands if not d.played]

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]


def validate_rig(
    veh: Vehicle,
    rig: RigSpec | None = None,
    plan: ValidationPlan | None = None,
    progress: bool = False,
    keep_results: bool = False,
    executor: Executor | None = None,
) -> RigValidation:
    """Build the plan's drives, run them on the rig and check every limit.

    Parameters
    ----------
    veh : Vehicle
    rig : RigSpec, optional
    plan : ValidationPlan, optional
    progress : bool
        Show a tqdm progress bar over the cases.
    keep_results : bool
        Keep each rig run's :class:`~quartercar_mj.sim.RunResult` (for writing logs).
    executor : concurrent.futures.Executor, optional
        Runs the cases (:func:`run_case`), e.g. a process pool or a Dask client's
        executor; default: one after the other in this process.

    Returns
    -------
    RigValidation
        If the rig cannot hold the vehicle at all (its weight above the shaker's force
        limit), the runs are not made and each is recorded as a failed check; so is a
        run that diverges. A drive outside the shaker's envelope is not played (a rig's
        controller refuses such a file): its drive checks fail with their margins.

    Raises
    ------
    InputError
        A plan the runs reject (e.g. a road shorter than a run).
    """
    import tempfile
    import time

    from tqdm import tqdm

    t0 = time.perf_counter()
    rig = rig if rig is not None else RigSpec()
    plan = plan if plan is not None else ValidationPlan()
    checks = rig_checks(veh, rig, plan)
    carried = represent(veh, rig, plan.masses)
    why = overload(carried, rig)  # a finding; any other build error is bad input
    model_xml = "" if why else build_rig(carried, rig, plan.physics_dt_s).spec.to_xml()
    literal = tuple(RoadSpec(kind) for kind in REPORT_ROADS)
    feasible = feasibility(veh, rig, plan, literal, plan.speeds_mps)
    drives = plan.drives(veh, rig)
    results = []
    with tempfile.TemporaryDirectory(prefix="quartercar-drives-") as tmp:
        tasks, skipped = [], []
        for shaker_drive in drives:
            these = drive_checks(shaker_drive, rig, plan, carried)
            checks += these
            road = RoadSpec("csv", csv_path=str(shaker_drive.write_csv(Path(tmp) / shaker_drive.file_name)))
            refused = [c for c in these if c.name != "drive distortion (band RMS)" and not c.passed]
            for spec in plan.specs(veh, rig, road, shaker_drive.speed_mps):
                case = f"{spec.controller.name} / {shaker_drive.label}"
                if why:
                    skipped.append(Check(case, "run completes", math.nan, 0.0, "", "min", note=why))
                elif refused:
                    names = ", ".join(c.name for c in refused)
                    skipped.append(
                        Check(case, "run completes", math.nan, 0.0, "", "min", note=f"not played: the {names} exceed")
                    )
                else:
                    tasks.append(
                        CaseTask(
                            case,
                            spec,
                            plan.mechanism_checks,
                            keep_results,
                            travel_m=plan.travel_m(veh),
                            latency_s=real_time_latency_s(rig),
                        )
                    )
        mapped = executor.map(run_case, tasks) if executor is not None else map(run_case, tasks)
        effects, demands = [], []
        for case_checks, case_effects, result, demand in tqdm(
            mapped, total=len(tasks), desc="rig validation", unit="case", disable=not progress
        ):
            checks += case_checks
            effects += case_effects
            if demand is not None:
                demands.append(demand)
            if result is not None:
                results.append(result)
        checks += skipped
    return RigValidation(
        vehicle=veh,
        rig=rig,
        plan=plan,
        checks=checks,
        model_xml=model_xml,
        wall_time_s=time.perf_counter() - t0,
        results=results,
        drives=drives,
        feasibility=feasible,
        effects=effects,
        demands=demands,
    )


def _fmt(value: float) -> str:
    return number(value, digits=4, missing="n/a")


def _cell(c: Check) -> str:
    pct = c.margin_fraction
    if c.margin == 0.0 and c.limit == 0.0:
        margin = "none"
    elif c.margin == 0.0:
        margin = "at limit"
    elif math.isfinite(pct):
        margin = f"{100 * pct:+.0f} %"
    else:
        margin = f"{c.margin:+.4g} {c.unit}" if math.isfinite(c.margin) else "n/a"
    return f"{'PASS' if c.passed else '**FAIL**'} {margin}"


def _bound(c: Check) -> str:
    return ("<=" if c.inclusive else "<") if c.sense == "max" else (">=" if c.inclusive else ">")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"] + ["| " + " | ".join(r) + " |" for r in rows]


def _check_rows(checks: Sequence[Check]) -> list[list[str]]:
    return [
        [c.case, c.name, _fmt(c.measured), f"{_bound(c)} {_fmt(c.limit)}", c.unit, _fmt(c.margin), _cell(c), c.note]
        for c in checks
    ]


def validation_markdown(v: RigValidation, figure: str | None = None) -> str:
    """The ``VALIDATION.md`` report.

    (a) what the test plan asks of any shaker: the vehicle's own masses, the report's
    literal roads at the plan's speeds against the envelope, the drives built from the
    plan's roads (and ``figure``, the envelope plot's file name, if given); (b) the rig's
    own checks: rig, drives, a run x check matrix, the mechanism effects and the worst
    case per check.
    """
    plan, rig = v.plan, v.rig
    n_fail = len(v.failed())
    rig_rows = [c for c in v.checks if c.case == RIG_CASE]
    drive_rows = [c for c in v.checks if c.case.startswith(f"{DRIVE_CASE}: ")]
    runs = [c for c in v.checks if c.case != RIG_CASE and not c.case.startswith(f"{DRIVE_CASE}: ")]
    lines = [
        f"# Test-rig validation: {v.vehicle.name} vehicle",
        "",
        f"**{'PASS' if v.passed else 'FAIL'}**: {len(v.checks) - n_fail} of {len(v.checks)} checks pass "
        f"({n_fail} fail). Rig: carriages up to {rig.max_carriage_mass_kg:g} kg (ARL-TR-5524 section 8); the "
        f"other limits are this rig specification's (`checks.csv` has every number). Vehicle masses: "
        f"`{plan.masses}`. Runs: {', '.join(plan.controllers)} on the drives of "
        f"{', '.join(road_label(r) for r in plan.roads)} at {', '.join(f'{s:g}' for s in plan.speeds_mps)} m/s, "
        f"{plan.duration_s:g} s each ({v.wall_time_s:.1f} s wall).",
        "",
        "Margin: distance to the limit on the safe side (limit - measured for an upper limit), in % of the "
        "limit; a check passes when it is positive.",
        "",
        "## (a) What the test plan asks of any shaker",
        "",
    ]
    own = vehicle_masses(v.vehicle, rig)
    masses = "; ".join(f"{name} {kg:.4g} kg" for name, kg, _ in own)
    scale = mass_scale(v.vehicle, rig)
    lines.append(
        f"The vehicle's own masses: {masses}, on carriages of up to {rig.max_carriage_mass_kg:g} kg"
        + (
            f": over by {max(kg - lim for _, kg, lim in own):.4g} kg; the scaled "
            f"representation carries it times {scale:.4g} (frequencies, damping ratios and displacements kept)."
            if scale < 1
            else ": within."
        )
    )
    left_out = {c: why for c, why in LEFT_OUT.get(v.vehicle.name, {}).items() if c not in plan.controllers}
    if left_out:
        lines += ["", "The report's controllers this plan leaves out for this vehicle, and why:", ""]
        lines += [f"- **{c}**: {why}." for c, why in left_out.items()]
    gpcs = [c for c in plan.controllers if is_gpc(c)]
    if gpcs and (plan.identification_noise_m is not None or plan.identification_cutoff is not None):
        how = []
        if plan.identification_noise_m is not None:
            how.append(
                f"a white-noise identification road of {_fmt(plan.identification_noise_m)} m RMS at most (what "
                "the shaker plays within its envelope)"
            )
        if plan.identification_cutoff is not None:
            how.append(
                f"the fit at the data's resolution of {_fmt(plan.identification_cutoff)}: directions of the "
                "column-scaled identification data below that fraction of the largest are not fitted (the shaker "
                "servo's platform and the guide friction add such directions, which the vehicle does not have; the "
                "car's data have none between it and rounding, so the car's fit is the report's)"
            )
        lines += [
            "",
            f"The GPCs ({', '.join(gpcs)}) identify on the rig, and the car compared with alike: "
            + "; ".join(how)
            + ".",
        ]
    if v.feasibility:
        lines += [
            "",
            "The report's roads as they are (the shaker's limits in brackets; force: static load, platform inertia "
            "and the passive vehicle's tire load):",
            "",
        ]
        rows = []
        for f in v.feasibility:
            cells = [f.road, f"{f.speed_mps:g}"]
            for name, (d, lim) in f.demand.items():
                cells.append(f"{d:.4g} {LIMIT_UNITS[name]} ({d / lim:.3g} x)")
            cells.append("yes" if f.playable else f"**no**: {max(f.ratios().values()):.3g} x the envelope")
            rows.append(cells)
        lines += _table(["road", "speed [m/s]", "stroke", "velocity", "acceleration", "force", "playable"], rows)
    if v.drives:
        lines += [
            "",
            f"The plan's drives ({plan.drive_mode}; distortion: change of the RMS height over the band the "
            f"vehicle responds to, accepted up to {plan.drive_tolerance:g}, a sine's up to "
            f"{plan.sine_drive_tolerance:g}: its amplitude reduced to the envelope at its frequency):",
            "",
        ]
        rows = [
            [
                d.label,
                d.method,
                f"{d.distortion:.3g}",
                f"{d.demand.stroke_m:.4g}",
                f"{d.demand.velocity_mps:.4g}",
                f"{d.demand.acceleration_mps2:.4g}",
                f"{d.demand.force_N:.4g}",
                d.detail,
            ]
            for d in v.drives
        ]
        lines += _table(
            ["drive", "method", "distortion", "stroke [m]", "velocity [m/s]", "acc. [m/s^2]", "force [N]", "how"], rows
        )
    if figure:
        lines += ["", f"![Shaker envelope and the plan's demands]({figure})"]
    if v.demands:
        travel = v.demands[0].travel_m
        beyond = v.beyond_vehicle()
        lines += [
            "",
            f"What each case asks of the vehicle: the idealized car (no end stops) on the same drive, against the "
            f"vehicle's suspension travel of {_fmt(travel)} m the plan assumes. {len(v.demands) - len(beyond)} of "
            f"{len(v.demands)} cases stay within it and are played on the rig"
            + (
                f"; {len(beyond)} ask more of the car model itself, which no rig reproduces: they are the plan's, "
                "not played (no rig check)."
                if beyond
                else "."
            ),
            "",
        ]
        lines += _table(
            ["case", "peak suspension travel [m]", "RMS [m]", "of the vehicle's travel", "played"],
            [
                [
                    d.case,
                    f"{d.peak_m:.4g}",
                    f"{d.rms_m:.4g}",
                    f"{d.peak_m / d.travel_m:.3g} x" if math.isfinite(d.travel_m) else "n/a",
                    "yes" if d.played else "**no**: beyond the vehicle",
                ]
                for d in v.demands
            ],
        )
    lines += ["", "## (b) The rig's own checks", "", "### Rig checks", ""]
    lines += _table(["case", "check", "measured", "limit", "unit", "margin", "verdict", "note"], _check_rows(rig_rows))
    if drive_rows:
        lines += ["", "### Drives against the rig's limits", ""]
        lines += _table(
            ["case", "check", "measured", "limit", "unit", "margin", "verdict", "note"], _check_rows(drive_rows)
        )
    names = list(dict.fromkeys(c.name for c in runs))
    cases = list(dict.fromkeys(c.case for c in runs))
    grid = {(c.case, c.name): c for c in runs}
    if runs:
        lines += ["", "### Run checks (verdict and margin in % of the limit)", ""]
        lines += _table(
            ["run", *names],
            [[case] + [_cell(grid[(case, n)]) if (case, n) in grid else "" for n in names] for case in cases],
        )
    if v.effects:
        lines += [
            "",
            "### One control period of extra latency (reported, not checked)",
            "",
            "A loop that writes its command a control period late (the real-time target's own one-sample "
            "latency is checked above); its effect on each run's objective:",
            "",
        ]
        lines += _table(
            ["run", "objective", "on the rig", "one tick late", "effect"],
            [[e.case, e.objective, f"{e.value:.4g}", f"{e.changed:.4g}", f"{100 * e.effect:.1f} %"] for e in v.effects],
        )

    def rank(c: Check) -> float:
        return c.margin_fraction if math.isfinite(c.margin_fraction) else c.margin

    worst: dict[str, Check] = {}
    for c in runs:
        if math.isfinite(c.margin) and (c.name not in worst or rank(c) < rank(worst[c.name])):
            worst[c.name] = c
    if worst:
        lines += ["", "### Worst case per run check", ""]
        lines += _table(
            ["check", "run", "measured", "limit", "unit", "margin"],
            [[n, c.case, _fmt(c.measured), f"{_bound(c)} {_fmt(c.limit)}", c.unit, _cell(c)] for n, c in worst.items()],
        )
    notes = [c for c in runs if c.note and not math.isfinite(c.measured)]
    if notes:
        lines += ["", "### Runs not made", ""] + [f"- {c.case}: {c.note}" for c in notes]
    return "\n".join(lines) + "\n"


_PLAN_KEYS = {f.name for f in dataclasses.fields(ValidationPlan)}


def _road(entry: Any, path: str) -> RoadSpec:
    if isinstance(entry, str):
        return RoadSpec(entry)
    if isinstance(entry, dict):
        unknown = sorted(set(entry) - {f.name for f in dataclasses.fields(RoadSpec)})
        if unknown:
            raise InputError(f"unknown road key(s) {', '.join(unknown)} in {path!r}")
        return RoadSpec(**entry)
    raise InputError(f"road {entry!r} in {path!r} must be a name ({', '.join(ROAD_KINDS)}) or a table")


def load_rig_toml(path: str | Path) -> tuple[RigSpec, dict[str, Any]]:
    """Read a rig file: :class:`RigSpec` fields at the top, a ``[validation]`` table.

    Example::

        actuator_peak_force_N = 8000.0      # any RigSpec field
        guide_friction_N = 35.0
        [validation]                        # any ValidationPlan field
        controllers = ["passive", "lqr"]
        roads = ["curb", { kind = "perryman3", iso_class = "C" }]
        speeds_mps = [5.0, 10.0]
        masses = "scaled"

    Returns
    -------
    (RigSpec, dict)
        The rig and the validation plan's fields (roads as RoadSpec, sequences as tuples).

    Raises
    ------
    InputError
        Missing or malformed file, unknown keys, bad values.
    """
    p = Path(path)
    data = read_toml(p, "rig file")
    plan = data.pop("validation", {})
    if not isinstance(plan, dict):
        raise InputError(f"'validation' in {str(p)!r} must be a table")
    rig = RigSpec().replace(**data)
    return rig, plan_table(plan, _PLAN_KEYS, "validation", str(p))


def plan_table(table: dict[str, Any], keys: set[str], what: str, path: str) -> dict[str, Any]:
    """A plan table's fields: unknown keys refused, lists as tuples, roads as RoadSpec.

    Raises
    ------
    InputError
        An unknown key, or a list key whose value is not a list.
    """
    unknown = sorted(set(table) - keys)
    if unknown:
        raise InputError(f"unknown {what} key(s) {', '.join(unknown)} in {path!r}; valid: {', '.join(sorted(keys))}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key in ("vehicles", "controllers", "roads", "speeds_mps"):
            if not isinstance(value, list):
                raise InputError(f"{what} {key} in {path!r} must be a list")
            value = tuple(_road(r, path) for r in value) if key == "roads" else tuple(value)
        out[key] = value
    return out


def plan_from(fields: dict[str, Any], **overrides: Sequence | str | float | None) -> ValidationPlan:
    """A :class:`ValidationPlan` from a rig file's fields and command-line overrides (None: keep)."""
    merged = dict(fields)
    merged.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return ValidationPlan(**merged)
    except TypeError as exc:  # a value of the wrong type reaching a comparison
        raise InputError(f"invalid validation plan: {exc}") from None


__all__ = [
    "Check",
    "REPORT_CONTROLLERS",
    "REPORT_ROADS",
    "RigValidation",
    "ValidationPlan",
    "case_label",
    "load_rig_toml",
    "plan_from",
    "response_checks",
    "rig_checks",
    "run_checks",
    "validate_rig",
    "validation_markdown",
    "vehicle_masses",
]
