"""Running one rig validation case: the idealized car on the drive, the rig run and its
checks, and the mechanism runs (guide friction off, the real-time target's latency, one
control period late) with their effect on the controller's objective.

:func:`run_case` is a module-level function of a picklable :class:`CaseTask`, so a
process pool or a Dask cluster can run the cases of :func:`quartercar_mj.rig.validate.validate_rig`
and :func:`quartercar_mj.rig.sizing.size_rig`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers import Controller
from ..errors import InputError, UnstableRunError
from ..identification import unsupported_identifications
from ..limits import spells
from ..plants.base import Plant
from ..plants.rig import build_rig
from ..rig_spec import RigSpec
from ..spec import RunSpec
from .checks import Check, response_checks, run_checks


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
        # The wrapped controller's methods as instance attributes (shadowing the base's methods).
        self.internals = inner.internals  # type: ignore[method-assign]
        self.begin_identification = inner.begin_identification  # type: ignore[method-assign]
        self.finish_identification = inner.finish_identification  # type: ignore[method-assign]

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
    from ..metrics import objective_J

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
    car_min_tire_N, rig_min_tire_N : float
        Minimum tire load of the car model and of the rig run (nan: not run) [N]; below
        0 the bilateral tire spring is in tension, where a real tire leaves the road.
    static_tire_N : float
        The static tire load of the vehicle as carried [N].
    tire : {"bilateral", "unilateral"}
        The tire spring of both runs (:attr:`RigSpec.tire`).
    car_airborne_s, rig_airborne_s : float
        Time the tire spent off the road / platform (load at 0 N or below, control ticks
        times the period) in the car model and on the rig (nan: not run) [s].
    car_liftoffs, rig_liftoffs : int
        How many times it left them (separate spells; -1: not run).
    """

    case: str
    peak_m: float
    rms_m: float
    travel_m: float
    car_min_tire_N: float = math.nan
    rig_min_tire_N: float = math.nan
    static_tire_N: float = math.nan
    tire: str = "bilateral"
    car_airborne_s: float = math.nan
    rig_airborne_s: float = math.nan
    car_liftoffs: int = -1
    rig_liftoffs: int = -1

    @property
    def left(self) -> bool:
        """Whether the tire left the road / platform in either run (a unilateral tire)."""
        return self.car_liftoffs > 0 or self.rig_liftoffs > 0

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
    from ..sim import simulate

    case, spec = task.case, task.spec
    effects: list[Effect] = []
    assert spec.rig is not None  # a rig case's spec (plant="rig"): RunSpec fills in its RigSpec
    # Like with like: the car reference has the rig's tire (bilateral or unilateral).
    car_spec = dataclasses.replace(spec, plant="car", rig=None, tire_spring=spec.rig.tire)
    reference, demand, car_failure = None, None, None
    try:
        reference = simulate(car_spec).trajectory
    except UnstableRunError as exc:
        car_failure = Check(case, "car model run completes", math.nan, 0.0, "", "min", note=str(exc))
    else:
        susp = np.asarray(reference["susp_defl_m"], float)
        demand = CarDemand(
            case,
            float(np.max(np.abs(susp))),
            float(np.sqrt(np.mean(susp**2))),
            task.travel_m,
            car_min_tire_N=float(np.min(reference["tire_force_N"])),
            static_tire_N=float(spec.vehicle.static_tire_load_N),
            tire=spec.rig.tire,
            car_airborne_s=_airborne_s(reference, spec.control_dt_s),
            car_liftoffs=_liftoffs(reference),
        )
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
    if demand is not None:
        demand = dataclasses.replace(
            demand,
            rig_min_tire_N=float(np.min(traj["tire_force_N"])),
            rig_airborne_s=_airborne_s(traj, spec.control_dt_s),
            rig_liftoffs=_liftoffs(traj),
        )
    checks = run_checks(case, traj, spec.rig)
    for reason in unsupported_identifications(result.controller_info):
        # A law fitted to rounding is no evidence about the rig: never passed silently.
        checks.append(Check(case, "identification supported by its data", math.nan, 0.0, "", "min", note=reason))
    if car_failure is not None:
        checks.append(car_failure)
    else:
        checks += response_checks(case, traj, reference, spec.rig, spec.vehicle.static_tire_load_N)
    if task.mechanism:
        more, effects = _mechanism_effects(task, result)
        checks += more
    return checks, effects, (result if task.keep_result else None), demand


def _airborne_s(traj, control_dt_s: float) -> float:
    """Time the tire load was at or below 0 N (off the road / platform for a unilateral
    tire, in tension for a bilateral one) [s]."""
    return float(np.count_nonzero(np.asarray(traj["tire_force_N"], float) <= 0.0)) * control_dt_s


def _liftoffs(traj) -> int:
    """Separate spells of a tire load at or below 0 N."""
    return spells(np.asarray(traj["tire_force_N"], float) <= 0.0)


def _mechanism_effects(task: CaseTask, result) -> tuple[list[Check], list[Effect]]:
    """The mechanism runs of a case whose rig run is ``result``: the guide friction off and,
    with ``task.latency_s``, the real-time target's latency (their effects on the objective
    checked), and with ``task.latency`` one control period late (its effect reported).

    Returns
    -------
    (checks, effects)
        The checked effects as checks (against the rig's response tolerance), the reported ones.
    """
    from ..registry import make_controller
    from ..sim import simulate

    case, spec = task.case, task.spec
    checks: list[Check] = []
    effects: list[Effect] = []
    rig = spec.rig
    assert rig is not None and spec.physics_dt_s is not None  # a rig case's spec, filled in by RunSpec
    late = build_rig(spec.vehicle, rig, spec.physics_dt_s) if task.latency_s > 0 else None
    if late is not None:
        late.command_delay_s = task.latency_s
    variants: list[tuple[str, RunSpec, Controller | None, Plant | None, str, bool]] = [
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
    return checks, effects


__all__ = [
    "CarDemand",
    "CaseTask",
    "Effect",
    "OneTickLate",
    "case_label",
    "objective_of",
    "real_time_latency_s",
    "run_case",
]
