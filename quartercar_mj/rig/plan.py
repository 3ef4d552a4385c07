"""The rig validation's test plan: which runs a validation makes and with which drives.

The report's controllers, roads and speeds, the default plan's constants (the GPCs'
identification on the rig, the vehicles' suspension travel, the sine's tolerance), the
:class:`ValidationPlan` that turns them into drives (:mod:`quartercar_mj.rig.drive`) and
run specs, and :func:`road_label`, the name of a road in every rig report.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from ..choices import MASS_MODES, MassMode
from ..errors import InputError
from ..params import SUSPENSION_STROKE_M, Vehicle
from ..registry import GPC_ID_DISTURBANCE, check_controller_name
from ..rig_spec import RigSpec, represent
from ..spec import ControllerSpec, RoadSpec, RunSpec, check_work, represent_controller
from .drive import DRIVE_MODES, Drive, DriveMode, ShakerEnvelope, build_drive, response_band_Hz

# The report's controllers (registry names) and roads; the speed of its time histories.
REPORT_CONTROLLERS = ("passive", "lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")
REPORT_ROADS = ("curb", "sine", "perryman3")
REPORT_SPEEDS_MPS = (10.0,)
# Rig runs a case's mechanism checks add (rig.cases._mechanism_effects): the guide friction
# off, the command one sample of the real-time target late, one control tick late.
MECHANISM_RUNS = 3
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
VEHICLE_SUSPENSION_TRAVEL_M = SUSPENSION_STROKE_M  # the presets' stated strokes (params.py)
# The default plan's sine: the report's (0.20 m, 1 m wavelength: 10 Hz at 10 m/s), its
# amplitude reduced to the shaker's envelope at its frequency. A sine's linear responses
# scale with its amplitude, so the plan accepts it down to a tenth of the report's (a band
# RMS distortion of up to 0.9); the other roads keep the 10 % of `drive_tolerance`.
SINE_DRIVE_TOLERANCE = 0.9
# The share of the plan's cases a validation must play on the rig to pass
# (:attr:`ValidationPlan.min_played_fraction`): a case not played (beyond the vehicle's own
# travel, or a drive the shaker refuses) tests nothing of the rig, so it counts against the
# verdict. Two of every three: with fewer, a third of what the plan names was never on the
# rig and "PASS" would speak for it. The default plans play 11 of 15 (73 %): LQR and GPC
# implicit with the table weights take the car model itself beyond the vehicle's travel on
# the curb and Perryman 3 (no rig could play them); one more unplayed case (10 of 15, 67 %)
# still passes, two (9 of 15) fail.
MIN_PLAYED_FRACTION = 2.0 / 3.0


def is_gpc(name: str) -> bool:
    """Whether a registry name is one of the built-in GPCs (which identify before they run)."""
    return name.startswith("gpc-") and name.removeprefix("gpc-") in GPC_ID_DISTURBANCE


def default_controllers(vehicle_name: str) -> tuple[str, ...]:
    """The default plan's controllers for a vehicle preset."""
    return VEHICLE_CONTROLLERS.get(vehicle_name, DEFAULT_CONTROLLERS)


DEFAULT_ROADS = (RoadSpec("curb"), RoadSpec("sine"), RoadSpec("perryman3"))


@dataclass(frozen=True)
class ValidationPlan:
    """Which runs a validation makes on the rig.

    ``ValidationPlan()`` is the plan ``quartercar validate-rig`` makes without ``--spec``
    and options (the default controllers are every preset's,
    :func:`default_controllers`); with ``validate_rig(veh)`` and no rig, the rig is the
    vehicle's default configuration (:func:`quartercar_mj.rig_spec.configuration`).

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
        How the rig carries the vehicle (:func:`quartercar_mj.rig_spec.represent`).
    duration_s, control_dt_s, physics_dt_s : float
        Run timing [s].
    seed : int
    drive_tolerance : float
        Largest distortion of a drive against its road the plan accepts: relative change
        of the RMS height over the band the vehicle responds to
        (:func:`quartercar_mj.rig.drive.response_band_Hz`).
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
        How drives are built (:func:`quartercar_mj.rig.drive.build_drive`): the least
        distorted the shaker plays, or the least demanding the tolerance accepts (what
        ``quartercar size-rig`` sizes for and writes into its rig file).
    modal_test : bool
        Run the sine-dwell modal test of the MuJoCo rig (the two resonance checks).
    identification_noise_m : float, optional
        RMS height [m] of a GPC's white-noise identification road on the rig and on the
        car it is compared with, where below the controller's own: the identification
        drive the shaker plays (``quartercar validate-rig`` without ``--spec``:
        :data:`RIG_ID_WHITE_NOISE_M`, within half the default shaker's envelope). Default:
        :data:`RIG_ID_WHITE_NOISE_M` (the command line's too, with or without ``--spec``);
        None: the controllers' own (0.02 m).
    identification_cutoff : float, optional
        Resolution of a GPC's identification data on the rig and on the car it is
        compared with (``ControllerSpec.id_cutoff``: directions of the column-scaled data
        matrix below this fraction of the largest are not fitted; ``quartercar
        validate-rig`` without ``--spec``: :data:`RIG_ID_CUTOFF`). Default: the
        :data:`RIG_ID_CUTOFF` (the command line's too); 0: the report's exact fit; None: the
        controllers' own.
    min_played_fraction : float
        Share of the plan's cases (controllers x roads x speeds) the validation must play
        on the rig to pass (default :data:`MIN_PLAYED_FRACTION`, 2/3): a case not played
        (beyond the vehicle's travel, or its drive refused) counts against it.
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
    identification_noise_m: float | None = RIG_ID_WHITE_NOISE_M
    identification_cutoff: float | None = RIG_ID_CUTOFF
    min_played_fraction: float = MIN_PLAYED_FRACTION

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
        m = self.min_played_fraction
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (0 <= m <= 1):
            raise InputError(f"min_played_fraction={m!r} must be a number in [0, 1]")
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
        from ..params import PRESETS

        RunSpec(
            vehicle=PRESETS["light"],
            duration_s=self.duration_s,
            control_dt_s=self.control_dt_s,
            physics_dt_s=self.physics_dt_s,
            seed=self.seed,
        )
        # Every case runs on the car and on the rig, and with the mechanism checks three
        # more rig runs (rig.cases: the guide friction off, the real-time target's latency,
        # one tick of extra latency).
        per_case = 2 + (MECHANISM_RUNS if self.mechanism_checks else 0)
        runs = per_case * len(self.controllers) * len(self.roads) * len(self.speeds_mps)
        check_work("the validation plan", runs, self.duration_s, self.physics_dt_s, len(self.speeds_mps))
        for road in self.roads:  # before the modal test, not after it
            if road.kind == "csv" and road.csv_path is None:
                raise InputError(
                    "road 'csv' needs its profile file: give it in the rig file's [validation] roads, "
                    'e.g. roads = [{ kind = "csv", csv_path = "profile.csv" }] (--spec RIG.toml)'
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
        """The shaker drive of every road x speed (:func:`~quartercar_mj.rig.drive.build_drive`),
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
        :func:`~quartercar_mj.spec.represent_controller`), every controller."""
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


__all__ = [
    "DEFAULT_CONTROLLERS",
    "DEFAULT_ROADS",
    "LEFT_OUT",
    "MECHANISM_RUNS",
    "MIN_PLAYED_FRACTION",
    "REPORT_CONTROLLERS",
    "REPORT_ROADS",
    "REPORT_SPEEDS_MPS",
    "RIG_ID_CUTOFF",
    "RIG_ID_WHITE_NOISE_M",
    "SINE_DRIVE_TOLERANCE",
    "VEHICLE_CONTROLLERS",
    "VEHICLE_SUSPENSION_TRAVEL_M",
    "ValidationPlan",
    "default_controllers",
    "is_gpc",
    "road_label",
]
