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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .choices import MASS_MODES, MassMode
from .controllers import Passive
from .errors import InputError, UnstableRunError
from .fmt import number
from .loop import RoadInput, drive
from .params import Vehicle
from .plants.ideal import MEASURED
from .plants.rig import build_rig, overload, rig_modes, shaker_bandwidth_Hz, shaker_gain_deviation, static_shaker_load_N
from .registry import check_controller_name
from .rig_spec import RigSpec, mass_scale, represent, represent_controller
from .roads import ROAD_KINDS
from .spec import ControllerSpec, RoadSpec, RunSpec, read_toml

# The report's controllers (registry names) and roads; the speed of its time histories.
REPORT_CONTROLLERS = ("passive", "lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")
REPORT_ROADS = ("curb", "sine", "perryman3")
REPORT_SPEEDS_MPS = (10.0,)
RIG_CASE = "rig"
VALIDATION_MD = "VALIDATION.md"
CHECKS_CSV = "checks.csv"

Sense = Literal["max", "min"]


@dataclass(frozen=True)
class ValidationPlan:
    """Which runs a validation makes on the rig.

    Attributes
    ----------
    controllers : tuple of str
        Registry names (default: the report's five).
    roads : tuple of RoadSpec
        Default: the report's curb, sine and Perryman 3 stand-in.
    speeds_mps : tuple of float
        Default: 10 m/s, the report's time-history speed.
    masses : {"scaled", "vehicle"}
        How the rig carries the vehicle (:func:`quartercar_mj.rig.represent`).
    duration_s, control_dt_s, physics_dt_s : float
        Run timing [s].
    seed : int
    """

    controllers: tuple[str, ...] = REPORT_CONTROLLERS
    roads: tuple[RoadSpec, ...] = tuple(RoadSpec(kind) for kind in REPORT_ROADS)
    speeds_mps: tuple[float, ...] = REPORT_SPEEDS_MPS
    masses: MassMode = "scaled"
    duration_s: float = 12.0
    control_dt_s: float = 0.01
    physics_dt_s: float = 0.001
    seed: int = 0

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
        # Timing and seed checked as a run checks them, before any rig check uses them.
        from .params import PRESETS

        RunSpec(
            vehicle=PRESETS["light"],
            duration_s=self.duration_s,
            control_dt_s=self.control_dt_s,
            physics_dt_s=self.physics_dt_s,
            seed=self.seed,
        )

    def specs(self, veh: Vehicle, rig: RigSpec) -> list[RunSpec]:
        """The run specs: the vehicle as the rig carries it (and the controllers' force
        weight to match, :func:`~quartercar_mj.rig.represent_controller`), every controller
        x road x speed."""
        carried = represent(veh, rig, self.masses)
        return [
            RunSpec(
                vehicle=carried,
                road=road,
                speed_mps=float(v),
                controller=represent_controller(ControllerSpec(name=c), veh, rig, self.masses),
                duration_s=self.duration_s,
                seed=self.seed,
                control_dt_s=self.control_dt_s,
                physics_dt_s=self.physics_dt_s,
                plant="rig",
                rig=rig,
            )
            for road in self.roads
            for v in self.speeds_mps
            for c in self.controllers
        ]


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
    # start state is a sample (the road rate is the mean over the step, as in any run).
    plant.reset()
    rec = drive(
        plant,
        Passive(),
        RoadInput.sampled(z, z, dt, dt),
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


def rig_checks(veh: Vehicle, rig: RigSpec, plan: ValidationPlan) -> list[Check]:
    """Checks from the specification, the linear rig model and the sine-dwell modal test.

    Parameters
    ----------
    veh : Vehicle
        The vehicle itself (its masses are checked unscaled too).
    rig : RigSpec
    plan : ValidationPlan
        Its mass representation and control period.
    """
    carried = represent(veh, rig, plan.masses)
    lim = rig.max_carriage_mass_kg
    scale = mass_scale(veh, rig)
    how = (
        f"the rig carries it scaled by {scale:.4g}"
        if plan.masses == "scaled" and scale < 1
        else "the rig carries it as is"
    )
    out = [
        Check(
            RIG_CASE,
            "vehicle sprung mass (quarter) on one carriage",
            veh.sprung_mass_kg,
            lim,
            "kg",
            note=f"report: carriages up to {lim:g} kg; {how}",
            inclusive=True,
        ),
        Check(RIG_CASE, "vehicle unsprung mass on one carriage", veh.unsprung_mass_kg, lim, "kg", inclusive=True),
        Check(RIG_CASE, "sprung carriage mass as carried", carried.sprung_mass_kg, lim, "kg", inclusive=True),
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
    else:
        measured = measured_resonances(carried, rig, physics_dt_s=plan.physics_dt_s)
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
            "tire load stays positive",
            float(np.min(traj["tire_force_N"])),
            0.0,
            "N",
            "min",
            note="the tire spring is bilateral; below 0 a real tire leaves the platform",
        ),
    ]


def response_checks(case: str, traj, reference, rig: RigSpec) -> list[Check]:
    """How closely the rig reproduces the vehicle: RMS chassis acceleration and suspension
    travel of a rig run against the same run on the idealized car (``reference``)."""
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
    return out


def case_label(spec: RunSpec) -> str:
    """``"controller / road / speed"`` of a run."""
    return f"{spec.controller.name} / {spec.road.kind} / {spec.speed_mps:g} m/s"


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
        Rig checks first, then each run's.
    model_xml : str
        The rig model carrying the vehicle (MJCF after the MjSpec edits); empty if the
        rig cannot hold it.
    wall_time_s : float
    results : list of RunResult
        The runs, when ``validate_rig(..., keep_results=True)``.
    """

    vehicle: Vehicle
    rig: RigSpec
    plan: ValidationPlan
    checks: list[Check]
    model_xml: str
    wall_time_s: float = 0.0
    results: list[Any] = field(default_factory=list, repr=False)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]


def validate_rig(
    veh: Vehicle,
    rig: RigSpec | None = None,
    plan: ValidationPlan | None = None,
    progress: bool = False,
    keep_results: bool = False,
) -> RigValidation:
    """Run the plan on the rig and check every limit.

    Parameters
    ----------
    veh : Vehicle
    rig : RigSpec, optional
    plan : ValidationPlan, optional
    progress : bool
        Show a tqdm progress bar over the runs.
    keep_results : bool
        Keep each run's :class:`~quartercar_mj.sim.RunResult` (for writing logs).

    Returns
    -------
    RigValidation
        If the rig cannot hold the vehicle at all (its weight above the shaker's force
        limit), the runs are not made and each is recorded as a failed check; so is a
        run that diverges.

    Raises
    ------
    InputError
        A plan the runs reject (e.g. a road shorter than a run).
    """
    import time

    from tqdm import tqdm

    from .sim import simulate

    t0 = time.perf_counter()
    rig = rig if rig is not None else RigSpec()
    plan = plan if plan is not None else ValidationPlan()
    checks = rig_checks(veh, rig, plan)
    specs = plan.specs(veh, rig)
    results = []
    why = overload(specs[0].vehicle, rig)  # a finding; any other build error is bad input
    plant = None if why else build_rig(specs[0].vehicle, rig, plan.physics_dt_s)
    model_xml = plant.spec.to_xml() if plant is not None else ""
    for spec in tqdm(specs, desc="rig validation", unit="run", disable=not progress):
        case = case_label(spec)
        if plant is None:
            checks.append(Check(case, "run completes", math.nan, 0.0, "", "min", note=why))
            continue
        try:
            result = simulate(spec, plant=plant)
        except UnstableRunError as exc:  # a finding about the rig; bad input (InputError) is raised
            checks.append(Check(case, "run completes", math.nan, 0.0, "", "min", note=str(exc)))
            continue
        checks += run_checks(case, result.trajectory, rig)
        try:
            reference = simulate(dataclasses.replace(spec, plant="car", rig=None)).trajectory
        except UnstableRunError as exc:
            checks.append(Check(case, "car model run completes", math.nan, 0.0, "", "min", note=str(exc)))
        else:
            checks += response_checks(case, result.trajectory, reference, rig)
        if keep_results:
            results.append(result)
    return RigValidation(
        vehicle=veh,
        rig=rig,
        plan=plan,
        checks=checks,
        model_xml=model_xml,
        wall_time_s=time.perf_counter() - t0,
        results=results,
    )


def _fmt(value: float) -> str:
    return number(value, digits=4, missing="n/a")


def _cell(c: Check) -> str:
    pct = c.margin_fraction
    if c.margin == 0.0:
        margin = "at limit"
    elif math.isfinite(pct):
        margin = f"{100 * pct:+.0f} %"
    else:
        margin = f"{c.margin:+.4g} {c.unit}" if math.isfinite(c.margin) else "n/a"
    return f"{'PASS' if c.passed else '**FAIL**'} {margin}"


def _bound(c: Check) -> str:
    return ("<=" if c.inclusive else "<") if c.sense == "max" else (">=" if c.inclusive else ">")


def validation_markdown(v: RigValidation) -> str:
    """The ``VALIDATION.md`` report: verdict, rig checks, a case x check matrix, failures."""
    plan, rig = v.plan, v.rig
    n_fail = len(v.failed())
    rig_rows = [c for c in v.checks if c.case == RIG_CASE]
    runs = [c for c in v.checks if c.case != RIG_CASE]
    lines = [
        f"# Test-rig validation: {v.vehicle.name} vehicle",
        "",
        f"**{'PASS' if v.passed else 'FAIL'}**: {len(v.checks) - n_fail} of {len(v.checks)} checks pass "
        f"({n_fail} fail). Rig: carriages up to {rig.max_carriage_mass_kg:g} kg (ARL-TR-5524 section 8); the "
        f"other limits are this rig specification's (`checks.csv` has every number). Vehicle masses: "
        f"`{plan.masses}`. Runs: {', '.join(plan.controllers)} on {', '.join(r.kind for r in plan.roads)} at "
        f"{', '.join(f'{s:g}' for s in plan.speeds_mps)} m/s, {plan.duration_s:g} s each "
        f"({v.wall_time_s:.1f} s wall).",
        "",
        "Margin: distance to the limit on the safe side (limit - measured for an upper limit), in % of the "
        "limit; a check passes when it is positive.",
        "",
        "## Rig checks",
        "",
        "| check | measured | limit | unit | margin | verdict | note |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {c.name} | {_fmt(c.measured)} | {_bound(c)} {_fmt(c.limit)} | {c.unit} | "
        f"{_fmt(c.margin)} | {_cell(c)} | {c.note} |"
        for c in rig_rows
    ]
    names = list(dict.fromkeys(c.name for c in runs))
    cases = list(dict.fromkeys(c.case for c in runs))
    grid = {(c.case, c.name): c for c in runs}
    lines += [
        "",
        "## Run checks (verdict and margin in % of the limit)",
        "",
        "| run | " + " | ".join(names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for case in cases:
        lines.append(
            f"| {case} | " + " | ".join(_cell(grid[(case, n)]) if (case, n) in grid else "" for n in names) + " |"
        )

    def rank(c: Check) -> float:
        return c.margin_fraction if math.isfinite(c.margin_fraction) else c.margin

    worst: dict[str, Check] = {}
    for c in runs:
        if math.isfinite(c.margin) and (c.name not in worst or rank(c) < rank(worst[c.name])):
            worst[c.name] = c
    if worst:
        lines += [
            "",
            "## Worst case per run check",
            "",
            "| check | run | measured | limit | unit | margin |",
            "|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {n} | {c.case} | {_fmt(c.measured)} | {_bound(c)} {_fmt(c.limit)} | {c.unit} | {_cell(c)} |"
            for n, c in worst.items()
        ]
    notes = [c for c in runs if c.note and not math.isfinite(c.measured)]
    if notes:
        lines += ["", "## Runs not made", ""] + [f"- {c.case}: {c.note}" for c in notes]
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
    unknown = sorted(set(plan) - _PLAN_KEYS)
    if unknown:
        raise InputError(
            f"unknown validation key(s) {', '.join(unknown)} in {str(p)!r}; valid: {', '.join(sorted(_PLAN_KEYS))}"
        )
    out: dict[str, Any] = {}
    for key, value in plan.items():
        if key in ("controllers", "roads", "speeds_mps"):
            if not isinstance(value, list):
                raise InputError(f"validation {key} in {str(p)!r} must be a list")
            value = tuple(_road(r, str(p)) for r in value) if key == "roads" else tuple(value)
        out[key] = value
    return rig, out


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
]
