"""The rig validation's checks: every limit of the :class:`~quartercar_mj.rig_spec.RigSpec`
with its margin, and the sine-dwell modal test they use.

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
  travel within :attr:`~quartercar_mj.rig_spec.RigSpec.response_tolerance`.

Each drive is checked too (:func:`drive_checks`), and :func:`feasibility` states what the
report's literal roads ask of the shaker. A check passes when its margin is positive:
``limit - measured`` for an upper limit, ``measured - limit`` for a lower one. A force at
exactly its limit (saturation) or a travel at exactly an end stop fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..controllers import Passive
from ..errors import InputError
from ..loop import RoadInput, drive
from ..params import Vehicle
from ..plants.ideal import MEASURED
from ..plants.rig import (
    build_rig,
    overload,
    rig_modes,
    shaker_bandwidth_Hz,
    shaker_gain_deviation,
    static_shaker_load_N,
)
from ..rig_spec import RigSpec, represent
from ..spec import RoadSpec
from .drive import LIMIT_UNITS, Demand, Drive, ShakerEnvelope
from .plan import ValidationPlan, road_label

RIG_CASE = "rig"
DRIVE_CASE = "drive"

Sense = Literal["max", "min"]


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

    from ..linear import continuous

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
    (rb, _), (rh, _) = rig_modes(carried, rig)[:2]
    return (
        _mass_checks(carried, rig, plan.masses)
        + _frequency_checks(veh, carried, rig, plan, rb, rh)
        + _shaker_checks(carried, rig, rh)
        + _rate_checks(rig, plan, rh)
    )


def _mass_checks(carried: Vehicle, rig: RigSpec, masses: str) -> list[Check]:
    """The carried masses against the carriage limit and the tares [kg]."""
    lim = rig.max_carriage_mass_kg
    how = f"{masses} masses; report: carriages up to {lim:g} kg"
    return [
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


def _frequency_checks(
    veh: Vehicle, carried: Vehicle, rig: RigSpec, plan: ValidationPlan, rb: float, rh: float
) -> list[Check]:
    """The rig's body and wheel-hop frequencies (``rb``, ``rh`` [Hz] of the linear rig model,
    and the sine dwell's resonances) against the vehicle's."""
    out = []
    (vb, _), (vh, _) = veh.modes()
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
    return out


def _shaker_checks(carried: Vehicle, rig: RigSpec, rh: float) -> list[Check]:
    """The loaded shaker's bandwidth and flatness against the rig's wheel hop ``rh`` [Hz],
    and its static load [N]."""
    out = []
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
    return out


def _rate_checks(rig: RigSpec, plan: ValidationPlan, rh: float) -> list[Check]:
    """The plan's control rate [Hz] against the rig's sample rate and the wheel hop ``rh`` [Hz]."""
    rate = 1.0 / plan.control_dt_s
    return [
        Check(RIG_CASE, "control rate within the rig's sample rate", rate, rig.sample_rate_Hz, "Hz", inclusive=True),
        Check(RIG_CASE, "control rate above twice the wheel hop (Nyquist)", rate, 2.0 * rh, "Hz", "min"),
    ]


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
    # Lift-off is the drive's and the vehicle's (the car model has the rig's tire):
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
                ""
                if car_min > 0
                else "; the unilateral tire leaves the road (in the car model too)"
                if rig.tire == "unilateral"
                else "; below 0 the tire would leave the road (the car model's tire is bilateral too)"
            ),
        )
    )
    return out


__all__ = [
    "Check",
    "DRIVE_CASE",
    "DWELL_AMPLITUDE_M",
    "DWELL_BAND",
    "DWELL_MAX_SETTLE_S",
    "DWELL_PERIODS",
    "DWELL_SEARCH_STEPS",
    "DWELL_SETTLE_DECAYS",
    "Feasibility",
    "RESONANCES",
    "RIG_CASE",
    "Sense",
    "drive_checks",
    "dwell_gain",
    "feasibility",
    "measured_resonances",
    "response_checks",
    "rig_checks",
    "run_checks",
    "vehicle_masses",
    "vehicle_resonances",
]
