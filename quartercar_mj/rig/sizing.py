"""Sizing the test rig from a test plan: what the rig needs to meet the plan with a margin.

:func:`size_rig` builds the plan's least demanding drives (the distortion the plan accepts
spent, :func:`quartercar_mj.rig.drive.build_drive`), runs every vehicle x controller x
drive on the rig with its limits out of reach, and takes each limit as the worst peak
times ``1 + margin``: shaker stroke, velocity, acceleration, force and bandwidth;
actuator force, velocity and the suspension stroke; carriage travel and mass range; the
floor and frame loads; and the guide-friction budget (the friction at which the
friction's effect on the controllers' objective reaches the plan's tolerance over the
margin, extrapolated linearly from the rig's own friction). The sized
:class:`~quartercar_mj.rig_spec.RigSpec` keeps every other design value of the base rig
(servo, masses, friction), so the sized rig moves exactly as the runs did and
``validate-rig --spec`` on its file passes the same plan with the margin.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..choices import MASS_MODES, MassMode
from ..errors import InputError
from ..params import PRESETS, vehicle
from ..plants.rig import rig_modes
from ..rig_spec import CONFIGURATIONS, RigSpec, represent
from ..spec import RoadSpec, check_work
from .cases import CaseTask, run_case
from .plan import (
    DEFAULT_ROADS,
    RIG_ID_CUTOFF,
    RIG_ID_WHITE_NOISE_M,
    SINE_DRIVE_TOLERANCE,
    ValidationPlan,
    default_controllers,
)

SIZING_MD = "SIZING.md"
RIG_TOML = "rig.toml"
# Limits out of reach for the sizing runs (the runs then show what the plan asks).
UNBOUNDED = {
    "shaker_stroke_m": 10.0,
    "shaker_velocity_limit_mps": 1e3,
    "shaker_acceleration_limit_mps2": 1e6,
    "shaker_force_limit_N": 1e9,
    "actuator_peak_force_N": 1e9,
    "actuator_velocity_limit_mps": 1e3,
    "sprung_travel_m": 10.0,
    "unsprung_travel_m": 10.0,
    "suspension_stroke_m": 10.0,
    "floor_load_limit_N": 1e12,
    "frame_load_limit_N": 1e12,
}


@dataclass(frozen=True)
class SizingPlan:
    """A test plan to size the rig for.

    Attributes
    ----------
    vehicles : tuple of str
        Vehicle presets.
    controllers : tuple of str, optional
        Registry names; default each vehicle's default plan's
        (:func:`~quartercar_mj.rig.plan.default_controllers`).
    roads : tuple of RoadSpec
    speeds_mps : tuple of float
    margin : float
        Design margin: each limit is the worst case times ``1 + margin``.
    drive_tolerance, sine_drive_tolerance : float
        Distortion of the drives the plan accepts, of a sine's (see ``ValidationPlan``).
    suspension_travel_m : float, optional
        The vehicles' suspension travel (see ``ValidationPlan``): a case whose car model
        needs more is the plan's, not sized for (listed in the notes); ``inf``: every
        case sized for.
    masses : {"scaled", "vehicle"}
    duration_s : float
    seed : int
    identification_noise_m, identification_cutoff : float, optional
        How the GPCs identify on the rig and on the car compared with it (see
        ``ValidationPlan``); default the default validation plan's
        (:data:`~quartercar_mj.rig.plan.RIG_ID_WHITE_NOISE_M`,
        :data:`~quartercar_mj.rig.plan.RIG_ID_CUTOFF`), so the sized rig is sized for
        the runs ``validate-rig`` makes; ``None``: the controllers' own.
    """

    vehicles: tuple[str, ...] = ("light", "heavy")
    controllers: tuple[str, ...] | None = None
    roads: tuple[RoadSpec, ...] = DEFAULT_ROADS
    speeds_mps: tuple[float, ...] = (10.0,)
    margin: float = 0.25
    drive_tolerance: float = 0.10
    sine_drive_tolerance: float = SINE_DRIVE_TOLERANCE
    suspension_travel_m: float | None = None
    masses: MassMode = "scaled"
    duration_s: float = 12.0
    seed: int = 0
    identification_noise_m: float | None = RIG_ID_WHITE_NOISE_M
    identification_cutoff: float | None = RIG_ID_CUTOFF

    def __post_init__(self) -> None:
        if not self.vehicles:
            raise InputError("the sizing plan needs at least one vehicle")
        for name in self.vehicles:
            if name not in PRESETS:
                raise InputError(f"unknown vehicle {name!r}; choose from {', '.join(PRESETS)}")
        m = self.margin
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m) or m < 0:
            raise InputError(f"margin={m!r} must be a finite number >= 0")
        if self.masses not in MASS_MODES:
            raise InputError(f"unknown rig mass representation {self.masses!r}; choose from {', '.join(MASS_MODES)}")
        for name in self.vehicles:  # every field checked as the validation checks it
            plan = self.validation(name)
        runs = sum(2 * len(self.validation(v).controllers) for v in self.vehicles) * len(self.roads)
        check_work("the sizing plan", runs * len(self.speeds_mps), self.duration_s, plan.physics_dt_s,
                   len(self.speeds_mps))  # fmt: skip

    def validation(self, vehicle_name: str, mechanism: bool = True) -> ValidationPlan:
        """The validation plan of one vehicle: the same runs, least demanding drives."""
        return ValidationPlan(
            controllers=self.controllers or default_controllers(vehicle_name),
            roads=self.roads,
            speeds_mps=self.speeds_mps,
            masses=self.masses,
            duration_s=self.duration_s,
            seed=self.seed,
            drive_tolerance=self.drive_tolerance,
            sine_drive_tolerance=self.sine_drive_tolerance,
            suspension_travel_m=self.suspension_travel_m,
            drive_mode="least-demanding",
            mechanism_checks=mechanism,
            modal_test=False,
            identification_noise_m=self.identification_noise_m,
            identification_cutoff=self.identification_cutoff,
        )


@dataclass(frozen=True)
class Need:
    """One thing the rig needs.

    Attributes
    ----------
    name : str
    required : float
        What the rig needs, margin included [unit].
    worst : float
        The worst case's value, without the margin [unit].
    unit : str
    case : str
        Where the worst case occurs (vehicle / controller / drive).
    field : str or None
        The :class:`RigSpec` field the sized rig sets to ``required``.
    note : str
    """

    name: str
    required: float
    worst: float
    unit: str
    case: str
    field: str | None = None
    note: str = ""


@dataclass
class Sizing:
    """A finished sizing: the needs, the sized rig, the plan, the base rig."""

    plan: SizingPlan
    base: RigSpec
    needs: list[Need]
    rig: RigSpec
    wall_time_s: float = 0.0
    notes: list[str] = field(default_factory=list)


# Run peaks: need name, trajectory column, unit, RigSpec field.
PEAKS = (
    ("shaker stroke", "shaker_z_m", "m", "shaker_stroke_m"),
    ("shaker velocity", "peak_shaker_zd_mps", "m/s", "shaker_velocity_limit_mps"),
    ("shaker acceleration", "peak_shaker_zdd_mps2", "m/s^2", "shaker_acceleration_limit_mps2"),
    ("shaker force (static load included)", "peak_shaker_force_N", "N", "shaker_force_limit_N"),
    ("actuator force", "force_cmd_N", "N", "actuator_peak_force_N"),
    ("actuator velocity", "peak_actuator_rate_mps", "m/s", "actuator_velocity_limit_mps"),
    ("suspension stroke", "susp_defl_m", "m", "suspension_stroke_m"),
    ("sprung carriage travel", "z_s_m", "m", "sprung_travel_m"),
    ("unsprung carriage travel", "z_u_m", "m", "unsprung_travel_m"),
    ("floor load", "peak_floor_load_N", "N", "floor_load_limit_N"),
    ("frame load", "peak_frame_load_N", "N", "frame_load_limit_N"),
)
# What each drive asks (Demand attribute) for the shaker's needs.
DRIVE_DEMANDS = {
    "shaker stroke": "stroke_m",
    "shaker velocity": "velocity_mps",
    "shaker acceleration": "acceleration_mps2",
    "shaker force (static load included)": "force_N",
}


# The default configurations' choices that sizing does not compute (the guides, the servo's
# load feedforward): the fidelity checks depend on them whatever the limits.
DESIGN_CHOICES = ("guide_friction_N", "shaker_load_compensation")


def sizing_base(vehicles: Sequence[str]) -> RigSpec:
    """The rig a plan is sized from by default: ``RigSpec()`` with the design choices
    (:data:`DESIGN_CHOICES`) of the vehicles' default configurations
    (:data:`~quartercar_mj.rig_spec.CONFIGURATIONS`; a later vehicle's where they differ:
    the heavy vehicle's 0.8 load feedforward over the light's 0.5)."""
    choices: dict[str, float] = {}
    for name in vehicles:
        choices.update({k: v for k, v in CONFIGURATIONS.get(name, {}).items() if k in DESIGN_CHOICES})
    return RigSpec().replace(**choices)


def size_rig(
    plan: SizingPlan, base: RigSpec | None = None, executor: Executor | None = None, progress: bool = False
) -> Sizing:
    """Size the rig for ``plan`` (see the module docstring).

    Parameters
    ----------
    plan : SizingPlan
    base : RigSpec, optional
        The design whose servo, masses, friction and tolerances are kept (default
        :func:`sizing_base` of the plan's vehicles).
    executor : concurrent.futures.Executor, optional
        Runs the cases (default: in this process).
    progress : bool
        A tqdm progress bar over the cases.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    base = base if base is not None else sizing_base(plan.vehicles)
    free = base.replace(**UNBOUNDED)
    worst: dict[str, tuple[float, str]] = {}

    def take(name: str, value: float, case: str) -> None:
        if name not in worst or value > worst[name][0]:
            worst[name] = (float(value), case)

    tasks, masses, hops = [], [], []
    friction: list[tuple[float, str]] = []
    for name in plan.vehicles:
        veh = vehicle(name)
        vplan = plan.validation(name)
        carried = represent(veh, base, plan.masses)
        masses.append((name, carried.sprung_mass_kg, carried.unsprung_mass_kg))
        hops.append((name, rig_modes(carried, base)[1][0]))
        for drive in vplan.drives(veh, free):
            for key, attr in DRIVE_DEMANDS.items():
                take(key, getattr(drive.demand, attr), f"{name} / drive {drive.label}")
            tasks.append((name, drive, vplan))
    import tempfile

    with tempfile.TemporaryDirectory(prefix="quartercar-sizing-") as tmp:
        cases = []
        for name, drive, vplan in tasks:
            file = Path(tmp) / f"{name}-{drive.file_name}"
            road = RoadSpec("csv", csv_path=str(drive.write_csv(file)))
            for spec in vplan.specs(vehicle(name), free, road, drive.speed_mps):
                case = f"{name} / {spec.controller.name} / {drive.label}"
                travel = vplan.travel_m(vehicle(name))
                cases.append(CaseTask(case, spec, mechanism=True, keep_result=True, latency=False, travel_m=travel))
        mapped = executor.map(run_case, cases) if executor is not None else map(run_case, cases)
        notes = []
        for task, (checks, _effects, result, demand) in tqdm(
            zip(cases, mapped), total=len(cases), desc="rig sizing", unit="case", disable=not progress
        ):
            if demand is not None and not demand.played:
                notes.append(
                    f"{task.case}: the plan's, not sized for: the car model itself needs {demand.peak_m:.4g} m of "
                    f"suspension travel (RMS {demand.rms_m:.4g} m), the vehicle has {demand.travel_m:.4g} m"
                )
                continue
            if result is None:
                why = "; ".join(c.note for c in checks if c.name == "run completes")
                notes.append(f"{task.case}: not run ({why})")
                continue
            traj = result.trajectory
            for need, column, _unit, _field in PEAKS:
                take(need, float(np.max(np.abs(traj[column]))), task.case)
            # A GPC's identification experiment on the rig, before the run, commands its
            # excitation through the same actuator: a limit below it clips the experiment.
            for ident in result.controller_info.get("identifications", ()):
                take("actuator force", float(ident.get("peak_force_N", 0.0)), f"{task.case} (identification)")
            for c in checks:
                if c.name == "guide friction effect on the objective" and math.isfinite(c.measured):
                    friction.append((c.measured, task.case))
                elif c.name != "guide friction effect on the objective" and not c.passed:
                    why = f"{c.measured:.4g} against {_bound_text(c)} {c.limit:.4g}" + (f"; {c.note}" if c.note else "")
                    notes.append(f"{task.case}: {c.name} fails on the rig whatever its limits ({why})")
    k = 1.0 + plan.margin
    needs = []
    for need, _column, unit, fld in PEAKS:
        if need in worst:
            value, case = worst[need]
            needs.append(Need(need, k * value, value, unit, case, fld))
    more, more_notes = _design_needs(base, k, hops, masses, friction)
    needs += more
    notes += more_notes
    # A limit the plan does not use (passive: no actuator force) keeps the base rig's value.
    sized = base.replace(**{n.field: n.required for n in needs if n.field is not None and n.required > 0})
    notes += [f"{n.name}: the plan asks none; the base rig's value is kept" for n in needs if n.required == 0]
    return Sizing(plan, base, needs, sized, time.perf_counter() - t0, notes)


def _design_needs(
    base: RigSpec,
    k: float,
    hops: list[tuple[str, float]],
    masses: list[tuple[str, float, float]],
    friction: list[tuple[float, str]],
) -> tuple[list[Need], list[str]]:
    """The needs not read off a run's peaks: the shaker's bandwidth from the largest wheel
    hop on the rig (``hops``: vehicle, Hz), the carriages' mass ranges (``masses``: vehicle,
    sprung kg, unsprung kg) and the guide-friction budget from the friction's worst effect
    (``friction``: effect, case), each with the margin factor ``k``.

    Returns
    -------
    (needs, notes)
    """
    notes: list[str] = []
    (hop_vehicle, hop) = max(hops, key=lambda h: h[1])
    bw = base.bandwidth_ratio_min * hop
    needs = []
    needs.append(
        Need(
            "shaker bandwidth (feedback, loaded)",
            k * bw,
            bw,
            "Hz",
            f"{hop_vehicle}: {base.bandwidth_ratio_min:g} x its wheel hop on the rig {hop:.4g} Hz",
            "shaker_bandwidth_Hz" if base.shaker_bandwidth_Hz < k * bw else None,
            note=f"the base servo's {base.shaker_bandwidth_Hz:g} Hz is kept if higher",
        )
    )
    columns: tuple[tuple[str, Literal[1, 2]], ...] = (("sprung", 1), ("unsprung", 2))  # of masses' rows
    for label, i in columns:
        lo = min(m[i] for m in masses)
        hi = max(masses, key=lambda m: m[i])
        needs.append(
            Need(
                f"{label} carriage mass range",
                hi[i],
                lo,
                "kg",
                f"{hi[0]} (largest), {min(masses, key=lambda m: m[i])[0]} (smallest {lo:.4g} kg)",
                note=f"carriage limit {base.max_carriage_mass_kg:g} kg; the tare must stay below {lo:.4g} kg",
            )
        )
    if friction and base.guide_friction_N > 0:
        effect, case = max(friction)
        budget = base.guide_friction_N * base.response_tolerance / (k * effect) if effect > 0 else math.inf
        needs.append(
            Need(
                "guide friction budget (each carriage)",
                budget,
                effect,
                "N",
                case,
                note=f"worst effect on the objective {100 * effect:.3g} % at {base.guide_friction_N:g} N, "
                f"extrapolated linearly to {100 * base.response_tolerance:g} % / {k:g}",
            )
        )
        if budget < base.guide_friction_N:
            notes.append(
                f"the base rig's guide friction {base.guide_friction_N:g} N is above the budget {budget:.3g} N"
            )
    return needs, notes


def _bound_text(c) -> str:
    return "a limit of" if c.sense == "max" else "a minimum of"


__all__ = [
    "DESIGN_CHOICES",
    "DRIVE_DEMANDS",
    "Need",
    "PEAKS",
    "RIG_TOML",
    "SIZING_MD",
    "Sizing",
    "SizingPlan",
    "UNBOUNDED",
    "size_rig",
    "sizing_base",
]
