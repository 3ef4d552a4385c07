"""Validating the test rig's design: the plan's controllers and roads run on the rig model
and every limit of the :class:`~quartercar_mj.rig_spec.RigSpec` is checked with its margin.

:func:`validate_rig` builds the plan's drives (:mod:`quartercar_mj.rig.drive`), makes the
rig checks (:mod:`quartercar_mj.rig.checks`), runs every case (:mod:`quartercar_mj.rig.cases`)
and gathers them into a :class:`RigValidation`; :mod:`quartercar_mj.rig.report` writes it
up.
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..params import Vehicle
from ..plants.rig import build_rig, overload
from ..rig_spec import RigSpec, configuration, represent
from ..spec import RoadSpec
from .cases import CarDemand, CaseTask, Effect, real_time_latency_s, run_case
from .checks import Check, Feasibility, drive_checks, feasibility, rig_checks
from .drive import Drive, ShakerEnvelope, band_amplitudes
from .plan import REPORT_ROADS, ValidationPlan, default_controllers, road_label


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
    cases : list of str
        Every case of the plan (controller / drive), in the plan's order.
    not_played : dict of str to str
        The cases not played on the rig, and why.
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
    cases: list[str] = field(default_factory=list)
    not_played: dict[str, str] = field(default_factory=dict)

    @property
    def checks_passed(self) -> bool:
        """Whether every check passes (whatever share of the plan was played)."""
        return all(c.passed for c in self.checks)

    @property
    def played_fraction(self) -> float:
        """Share of the plan's cases played on the rig (1 for a plan without cases)."""
        return (len(self.cases) - len(self.not_played)) / len(self.cases) if self.cases else 1.0

    @property
    def enough_played(self) -> bool:
        """Whether the plan's :attr:`~ValidationPlan.min_played_fraction` was played."""
        return self.played_fraction >= self.plan.min_played_fraction - 1e-12

    @property
    def passed(self) -> bool:
        """Every check passes and the plan's share of its cases was played on the rig."""
        return self.checks_passed and self.enough_played

    def played(self) -> list[str]:
        """The cases played on the rig."""
        return [c for c in self.cases if c not in self.not_played]

    def tension(self) -> list[CarDemand]:
        """The played cases whose tire load went negative on the rig or in the car model
        (the bilateral tire spring in tension, where a real tire leaves the road; none
        with a unilateral tire, whose load is never negative)."""
        return [d for d in self.demands if d.played and (d.rig_min_tire_N < 0 or d.car_min_tire_N < 0)]

    def lifted(self) -> list[CarDemand]:
        """The played cases whose unilateral tire (:attr:`RigSpec.tire`) left the platform on
        the rig or the road in the car model."""
        return [d for d in self.demands if d.played and d.tire == "unilateral" and d.left]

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
        Default: the vehicle's default configuration
        (:func:`quartercar_mj.rig_spec.configuration`), what ``quartercar validate-rig``
        validates without ``--spec``.
    plan : ValidationPlan, optional
        Default: ``ValidationPlan()`` with the preset's controllers
        (:func:`~quartercar_mj.rig.plan.default_controllers`), the command line's plan.
    progress : bool
        Show progress on stderr from the first second: a tqdm bar over the phases before
        the runs (the rig's own checks with its sine-dwell modal test, the feasibility of
        the report's roads, the drives), then one over the cases.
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
    rig = rig if rig is not None else configuration(veh.name)
    plan = plan if plan is not None else ValidationPlan(controllers=default_controllers(veh.name))
    # The phases before the runs take up to a minute together (the modal test, the drives):
    # their bar shows at once which one is running.
    phases = tqdm(total=len(PHASES), desc="rig validation", unit="phase", disable=not progress, leave=False)
    phases.set_postfix_str(PHASES[0], refresh=True)
    checks = rig_checks(veh, rig, plan)
    carried = represent(veh, rig, plan.masses)
    why = overload(carried, rig)  # a finding; any other build error is bad input
    model_xml = "" if why else build_rig(carried, rig, plan.physics_dt_s).spec.to_xml()
    _next_phase(phases)
    literal = tuple(RoadSpec(kind) for kind in REPORT_ROADS)
    feasible = feasibility(veh, rig, plan, literal, plan.speeds_mps)
    _next_phase(phases)
    drives = plan.drives(veh, rig)
    _next_phase(phases)
    phases.close()
    results = []
    with tempfile.TemporaryDirectory(prefix="quartercar-drives-") as tmp:
        these, tasks, skipped = _case_tasks(veh, carried, rig, plan, drives, Path(tmp), why, keep_results)
        checks += these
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
    cases = list(dict.fromkeys([t.case for t in tasks] + [c.case for c in skipped]))
    order = {f"{c} / {d.label}": i for i, (d, c) in enumerate((d, c) for d in drives for c in plan.controllers)}
    cases.sort(key=lambda c: order.get(c, len(order)))
    not_played = {c.case: c.note or "not played" for c in skipped}
    for d in demands:
        if not d.played:
            not_played[d.case] = (
                f"beyond the vehicle: its car model needs {d.peak_m:.3g} m of suspension travel, "
                f"the vehicle has {d.travel_m:g} m"
            )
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
        cases=cases,
        not_played=not_played,
    )


# What validate_rig does before the runs, in order (its progress bar's phases).
PHASES = (
    "the rig's checks and sine-dwell modal test",
    "feasibility of the report's roads",
    "the plan's drives",
)


def _next_phase(bar) -> None:
    """Count a phase done and name the next one (if any)."""
    bar.update(1)
    if bar.n < len(PHASES):
        bar.set_postfix_str(PHASES[bar.n], refresh=True)


def _case_tasks(
    veh: Vehicle,
    carried: Vehicle,
    rig: RigSpec,
    plan: ValidationPlan,
    drives: list[Drive],
    tmp: Path,
    why: str,
    keep_results: bool,
) -> tuple[list[Check], list[CaseTask], list[Check]]:
    """Each drive's checks, and its cases (``carried``: ``veh`` as the rig carries it):
    the drive written to a file in ``tmp``, a case to run for each controller, or a failed
    "run completes" check where the rig cannot hold the vehicle (``why``) or the drive
    exceeds its limits (not played).

    Returns
    -------
    (drive checks, tasks, skipped)
    """
    checks, tasks, skipped = [], [], []
    for shaker_drive in drives:
        these = drive_checks(shaker_drive, rig, plan, carried)
        checks += these
        road = RoadSpec("csv", csv_path=str(shaker_drive.write_csv(tmp / shaker_drive.file_name)))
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
    return checks, tasks, skipped


def envelope_demands(v: RigValidation) -> tuple[ShakerEnvelope, list[tuple[str, np.ndarray, np.ndarray, bool]]]:
    """What the envelope figure shows: the shaker's envelope and what each road asks of it.

    Parameters
    ----------
    v : RigValidation
        Its drives, and the plan's speeds, seed, duration [s] and physics step [s] for the
        report's literal roads.

    Returns
    -------
    (ShakerEnvelope, list of (str, ndarray, ndarray, bool))
        The envelope with the payload ``v`` carries, and ``(label, f_Hz, amplitude_m,
        is_drive)`` per demand (:func:`~quartercar_mj.rig.drive.band_amplitudes`: band
        centres [Hz], equivalent sine amplitudes [m]): each drive's road and the drive, then
        the report's literal roads at the plan's speeds the drives do not already show.
    """
    env = ShakerEnvelope.of(v.rig, represent(v.vehicle, v.rig, v.plan.masses))
    demands = []
    for d in v.drives:
        demands.append((d.label, *band_amplitudes(d.road_z_m, d.dt_s), False))
        demands.append((d.label, *band_amplitudes(d.z_m, d.dt_s), True))
    # The report's literal roads the plan's drives do not already show (its 0.20 m sine).
    shown = {d.label for d in v.drives}
    dt = v.plan.physics_dt_s
    n = int(v.plan.duration_s / dt) + 1
    for kind in REPORT_ROADS:
        road = RoadSpec(kind)
        for speed in v.plan.speeds_mps:
            label = f"{road_label(road)} @ {speed:g} m/s"
            if label not in shown:
                z = road.build(v.plan.seed).height_m(speed * dt * np.arange(n))
                demands.append((f"report's {label}", *band_amplitudes(z, dt), False))
    return env, demands


__all__ = [
    "RigValidation",
    "envelope_demands",
    "validate_rig",
]
