"""Studies: declarative grids of runs, executed on any ``concurrent.futures.Executor``.

A :class:`Study` is a vehicle x road x speed grid with a list of controller
:class:`Variant` s. It splits into :class:`Group` s, one per (vehicle, road, speed):
a group runs the passive car once (the open-loop baseline ``J_open``), the reference
controller once (LQR with R = 1, the actuator normalizer), then every variant, and
returns one record per run with the report's normalized metrics already computed.
Groups are the unit of work sent to the executor: a local process pool, or a Dask
distributed cluster. The coordinating process stores each finished run in a
:class:`~quartercar_mj.store.Store`, so an interrupted study resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..choices import MASS_MODES, MassMode
from ..errors import InputError, UnstableRunError
from ..metrics import normalized, objective_J, settling_time_s
from ..params import Vehicle, vehicle
from ..plants.build import build_plant
from ..plants.rig import check_buildable
from ..registry import check_controller_name
from ..rig_spec import RigSpec, represent, represent_controller
from ..roads import CurbRoad
from ..sim import simulate
from ..spec import ControllerSpec, PlantKind, RoadSpec, RunSpec, read_toml
from ..store import Store

PASSIVE = ControllerSpec(name="passive")
# The report's actuator normalizer: "the baseline algorithm, LQR, R=1" with the
# table's state weights (the lqr defaults).
REFERENCE = ControllerSpec(name="lqr")

# Curb time-history metrics: settling band around the final chassis height, as a
# fraction of the curb height, and the threshold (fraction of the run's peak command)
# above which the actuator counts as acting.
CURB_SETTLING_BAND = 0.02
# Metrics of a study's ``sweep.rrd`` (against speed, one series per variant).
SWEEP_RRD_METRICS = (
    "norm_response",
    "norm_actuator",
    "norm_effectiveness",
    "J",
    "wk_rms_zdd_s_mps2",
    "vdv_mps175",
    "rms_susp_travel_m",
    "dynamic_tire_load_ratio",
    "rms_force_N",
)
# The settling window ends this long before the drop [s]: a preview controller already
# acts on the drop before it reaches the tire.
CURB_PREDROP_MARGIN_S = 1.0
COMMAND_ONSET_FRACTION = 0.01


@dataclass(frozen=True)
class Variant:
    """One controller configuration of a study, with the label its figures use.

    Attributes
    ----------
    label : str
        Unique within the study, e.g. ``"lqr q=1e7"``.
    controller : ControllerSpec
    beyond_report : bool
        Marks configurations the report did not study (e.g. GPC with preview).
    """

    label: str
    controller: ControllerSpec
    beyond_report: bool = False


@dataclass(frozen=True)
class Group:
    """The runs of one study at one (vehicle, road, speed): the unit of parallel work."""

    study: str
    vehicle: Vehicle
    road: RoadSpec
    speed_mps: float
    variants: tuple[Variant, ...]
    reference: ControllerSpec | None
    duration_s: float
    seed: int
    keep_trajectory: bool
    plant: PlantKind = "car"
    rig: RigSpec | None = None
    rig_masses: MassMode = "scaled"

    def spec(self, controller: ControllerSpec) -> RunSpec:
        """The run spec of ``controller`` at this group's grid point.

        On the test rig the vehicle and the controller are the ones the rig carries
        (:func:`quartercar_mj.rig.represent`, :func:`~quartercar_mj.rig.represent_controller`).
        """
        if self.plant == "rig":
            return RunSpec(
                vehicle=represent(self.vehicle, self.rig, self.rig_masses),
                road=self.road,
                speed_mps=self.speed_mps,
                controller=represent_controller(controller, self.vehicle, self.rig, self.rig_masses),
                duration_s=self.duration_s,
                seed=self.seed,
                plant="rig",
                rig=self.rig,
            )
        return RunSpec(
            vehicle=self.vehicle,
            road=self.road,
            speed_mps=self.speed_mps,
            controller=controller,
            duration_s=self.duration_s,
            seed=self.seed,
        )

    def keys(self) -> list[str]:
        """Store keys of the variants' runs, in variant order."""
        return [self.spec(v.controller).key() for v in self.variants]

    def done(self, store: Store) -> bool:
        """Whether every variant's run (and trajectory, if kept) is already in ``store``."""
        return all(store.has(k, with_trajectory=self.keep_trajectory) for k in self.keys())


@dataclass(frozen=True)
class Study:
    """A named, declarative grid of runs.

    Attributes
    ----------
    name : str
        Identifier, e.g. ``"6.1-algorithms"``.
    title : str
        One line for figures and reports.
    vehicles : tuple of Vehicle
    roads : tuple of RoadSpec
    speeds_mps : tuple of float
        Forward speeds [m/s].
    variants : tuple of Variant
    reference : ControllerSpec or None
        Normalizer of the actuator metrics (default: LQR with the table's weights, R = 1);
        ``None`` leaves the normalized actuator and effectiveness undefined.
    duration_s : float
        Run length [s].
    seed : int
    keep : tuple of (vehicle name, road kind, speed_mps)
        Grid points whose full trajectories are stored (for time-history figures).
    plant : {"car", "rig"}
        ``rig``: every run on the 2-DOF test rig (:mod:`quartercar_mj.rig`).
    rig : RigSpec, optional
        The rig (default ``RigSpec()``); only with ``plant="rig"``.
    rig_masses : {"scaled", "vehicle"}
        How the rig carries each vehicle (:func:`quartercar_mj.rig.represent`).
    """

    name: str
    title: str
    vehicles: tuple[Vehicle, ...]
    roads: tuple[RoadSpec, ...]
    speeds_mps: tuple[float, ...]
    variants: tuple[Variant, ...]
    reference: ControllerSpec | None = REFERENCE
    duration_s: float = 12.0
    seed: int = 0
    keep: tuple[tuple[str, str, float], ...] = ()
    plant: PlantKind = "car"
    rig: RigSpec | None = None
    rig_masses: MassMode = "scaled"

    def __post_init__(self) -> None:
        if self.plant == "rig":
            if self.rig is None:
                object.__setattr__(self, "rig", RigSpec())
            elif not isinstance(self.rig, RigSpec):
                raise InputError(f"study {self.name!r}: rig={self.rig!r} must be a RigSpec")
            if self.rig_masses not in MASS_MODES:
                raise InputError(
                    f"study {self.name!r}: unknown rig mass representation {self.rig_masses!r}; "
                    f"choose from {', '.join(MASS_MODES)}"
                )
        elif self.plant != "car":
            raise InputError(f"study {self.name!r}: unknown plant {self.plant!r}; choose from car, rig")
        elif self.rig is not None or self.rig_masses != "scaled":
            raise InputError(f'study {self.name!r}: rig and rig_masses are options of plant = "rig"')
        if not isinstance(self.name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", self.name):
            # The name becomes a folder (logs/sweep-NAME) and file names.
            raise InputError(
                f"study name {self.name!r} must be letters, digits, '.', '_' or '-' (not starting with '.' or '-')"
            )
        for attr in ("vehicles", "roads", "speeds_mps", "variants"):
            if not getattr(self, attr):
                raise InputError(f"study {self.name!r} has no {attr}")
        labels = [v.label for v in self.variants]
        dup = sorted({label for label in labels if labels.count(label) > 1})
        if dup:
            raise InputError(f"study {self.name!r} repeats variant label(s) {', '.join(dup)}")
        for attr in ("roads", "vehicles"):
            items = getattr(self, attr)
            if len(set(items)) != len(items):
                raise InputError(f"study {self.name!r} lists the same {attr[:-1]} twice")
        names = [v.name for v in self.vehicles]
        if len(set(names)) != len(names):
            raise InputError(f"study {self.name!r}: vehicles must have distinct names, got {', '.join(names)}")
        for s in self.speeds_mps:
            if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
                raise InputError(f"study {self.name!r}: speed {s!r} must be a finite number > 0")
        for ctrl in [v.controller for v in self.variants] + ([self.reference] if self.reference else []):
            try:
                check_controller_name(ctrl.name)
            except InputError as exc:
                raise InputError(f"study {self.name!r}: {exc}") from None
        # Timing and seed are checked once here rather than in every worker.
        spec = self.groups()[0].spec(self.variants[0].controller)
        if self.plant == "rig":
            for veh in self.vehicles:  # a rig that cannot carry one of them fails before any case runs
                check_buildable(represent(veh, self.rig, self.rig_masses), self.rig, spec.physics_dt_s)

    def road_labels(self) -> dict[RoadSpec, str]:
        """A name per road, unique in the study: its kind, plus what tells roads of the
        same kind apart (ISO class, sine wavelength and amplitude, CSV file name)."""

        def detail(road: RoadSpec) -> str:
            if road.kind == "perryman3":
                return road.iso_class
            if road.kind == "sine":
                return f"{road.sine_wavelength_m:g}m-{road.sine_amplitude_m:g}m"
            if road.kind == "csv" and road.csv_path is not None:
                return Path(road.csv_path).stem
            return ""

        kinds = [r.kind for r in self.roads]
        labels = [r.kind if kinds.count(r.kind) == 1 else f"{r.kind}-{detail(r)}" for r in self.roads]
        labels = [lab if labels.count(lab) == 1 else f"{lab}-{i + 1}" for i, lab in enumerate(labels)]
        return dict(zip(self.roads, labels))

    def groups(self) -> list[Group]:
        """One group per (vehicle, road, speed), in definition order."""
        keep = {(v, r, float(s)) for v, r, s in self.keep}
        return [
            Group(
                self.name,
                veh,
                road,
                float(speed),
                self.variants,
                self.reference,
                self.duration_s,
                self.seed,
                (veh.name, road.kind, float(speed)) in keep,
                self.plant,
                self.rig,
                self.rig_masses,
            )
            for veh in self.vehicles
            for road in self.roads
            for speed in self.speeds_mps
        ]

    @property
    def n_runs(self) -> int:
        """Variant runs in the grid: vehicles x roads x speeds x variants."""
        return len(self.vehicles) * len(self.roads) * len(self.speeds_mps) * len(self.variants)


MAX_GRID_SPEEDS = 10_000


def log_speeds(lo_mps: float, hi_mps: float, n: int) -> tuple[float, ...]:
    """``n`` log-spaced speeds from ``lo_mps`` to ``hi_mps`` [m/s], rounded to 4 significant digits.

    Raises
    ------
    InputError
        Bounds not finite with ``0 < lo_mps <= hi_mps``, or ``n`` not an integer in
        ``1..MAX_GRID_SPEEDS``.
    """
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo_mps, hi_mps))
    if not numbers or not (0 < lo_mps <= hi_mps < math.inf):
        raise InputError(f"speed grid {lo_mps!r}..{hi_mps!r} is invalid: need finite 0 < min_mps <= max_mps")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_GRID_SPEEDS:
        raise InputError(f"speed grid n={n!r} must be an integer from 1 to {MAX_GRID_SPEEDS}")
    return tuple(float(f"{s:.4g}") for s in np.geomspace(lo_mps, hi_mps, n))


def curb_metrics(result) -> dict[str, float]:
    """Time-history metrics on the curb (figures 10-11).

    ``curb_settling_s``: time after the tire reaches the rise until the chassis height
    stays within :data:`CURB_SETTLING_BAND` of the curb height of its final value, in a
    window ending :data:`CURB_PREDROP_MARGIN_S` before the drop (or at the run's end).
    ``curb_settled``: 1 if it settled inside that window, 0 if not; then
    ``curb_settling_s`` is the window's length (to within a tick), a lower bound rather
    than a time: at high speed the window is shorter than the transient (1.5 s at 20 m/s).
    ``curb_command_lead_s``: how long before the rise the actuator command first exceeds
    :data:`COMMAND_ONSET_FRACTION` of its peak (0 if it does not act before the rise).
    """
    spec = result.spec
    road = spec.road.build(spec.seed)
    if not isinstance(road, CurbRoad):
        return {}
    traj = result.trajectory
    t_rise = road.rise_at_m / spec.speed_mps
    t_drop = road.drop_at_m / spec.speed_mps
    t = traj["t_s"]
    # The window ends before the drop comes into a preview controller's view.
    t_end = min(t_drop - CURB_PREDROP_MARGIN_S, t[-1])
    settle = settling_time_s(t, traj["z_s_m"], t_rise, CURB_SETTLING_BAND * abs(road.height_step_m), t_end)
    settled = float(settle < (t_end - t_rise) - 0.5 * spec.control_dt_s) if math.isfinite(settle) else math.nan
    cmd = np.abs(traj["force_cmd_N"])
    peak = float(np.max(cmd))
    acting = np.flatnonzero(cmd > COMMAND_ONSET_FRACTION * peak) if peak > 0 else np.array([], int)
    lead = max(0.0, t_rise - float(t[acting[0]])) if acting.size and t_rise <= t[-1] else 0.0
    return {"curb_settling_s": settle, "curb_settled": settled, "curb_command_lead_s": lead}


def _simulate(spec: RunSpec, plant):

    try:
        return simulate(spec, plant=plant), "ok"
    except UnstableRunError as exc:
        return None, f"unstable: {exc}"


def run_group(group: Group) -> list[dict[str, Any]]:
    """Run one group and return a record per distinct variant run (see :meth:`Store.put`).

    Each record's metrics hold :func:`~quartercar_mj.metrics.run_metrics`, the curb
    metrics, ``J`` (the algorithm's own outputs and weights), ``J_open`` (the passive
    run scored with the same outputs and weights, ``u = 0``) and the normalizations.
    The passive variant is scored with the reference controller's weights, so its
    normalized response is 0 by construction.
    """

    base = group.spec(PASSIVE)
    plant = build_plant(base)
    results: dict[str, tuple[Any, str]] = {}

    def run(controller: ControllerSpec):
        spec = group.spec(controller)
        key = spec.key()
        if key not in results:
            results[key] = _simulate(spec, plant)
        return results[key]

    passive, passive_status = run(PASSIVE)
    if passive is None:
        raise UnstableRunError(f"passive run diverged at {group.speed_mps} m/s: {passive_status}")
    ref = run(group.reference)[0] if group.reference is not None else None
    ref_objective = ref.controller_info.get("objective") if ref is not None else None
    nan = float("nan")
    ref_force = ref.metrics["rms_force_N"] if ref is not None else nan
    ref_power = ref.metrics["mean_abs_power_W"] if ref is not None else nan
    dt = base.control_dt_s

    records, seen = [], set()
    for variant in group.variants:
        spec = group.spec(variant.controller)
        key = spec.key()
        if key in seen:
            continue
        seen.add(key)
        result, status = run(variant.controller)
        rec: dict[str, Any] = {"key": key, "spec": spec.to_dict(), "status": status, "trajectory": None}
        if result is None:
            rec.update(controller={}, metrics={})
            records.append(rec)
            continue
        objective = result.controller_info.get("objective")
        if objective is None and variant.controller.name == PASSIVE.name:
            objective = ref_objective
        metrics = dict(result.metrics)
        metrics.update(curb_metrics(result))
        if objective is not None:
            J = objective_J(result.trajectory, objective, dt)
            J_open = objective_J(passive.trajectory, objective, dt, passive=True)
        else:
            J = J_open = nan
        metrics.update(J=J, J_open=J_open, ref_rms_force_N=ref_force, ref_mean_abs_power_W=ref_power)
        metrics.update(normalized(J, J_open, metrics["rms_force_N"], ref_force, metrics["mean_abs_power_W"], ref_power))
        rec.update(controller=result.controller_info, metrics=metrics)
        if group.keep_trajectory:
            rec["trajectory"] = dict(result.trajectory.columns)
        records.append(rec)
    return records


@contextlib.contextmanager
def make_executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[cf.Executor]:
    """The executor a study runs on.

    Parameters
    ----------
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``); its workers must
        be able to import this package. Default: a local process pool.
    workers : int, optional
        Local processes (default: all cores).
    """
    if scheduler:
        from dask.distributed import Client

        try:
            client = Client(scheduler, timeout=10)
        except (OSError, ValueError, TypeError) as exc:  # unreachable, timed out, malformed address
            raise InputError(f"cannot reach Dask scheduler {scheduler!r}: {exc}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError(f"workers={n} must be >= 1")
    with cf.ProcessPoolExecutor(max_workers=n) as pool:
        yield pool


def pending_groups(studies: Sequence[Study], store: Store) -> list[Group]:
    """Groups with at least one run (or a wanted trajectory) not yet in the store."""
    out, seen = [], set()
    for study in studies:
        for group in study.groups():
            ident = (tuple(group.keys()), group.keep_trajectory, group.reference)
            if ident not in seen and not group.done(store):
                seen.add(ident)
                out.append(group)
    return out


def run_studies(studies: Sequence[Study], store: Store, executor: cf.Executor, progress: bool = True) -> int:
    """Run every pending group of ``studies`` on ``executor``; store runs as they finish.

    Returns
    -------
    int
        The number of groups run (0 when everything was already stored).
    """
    from tqdm import tqdm

    groups = pending_groups(studies, store)
    if not groups:
        return 0
    futures = {executor.submit(run_group, g): g for g in groups}
    bar = tqdm(
        total=sum(len(g.variants) for g in groups), unit="run", disable=not progress, desc="runs", dynamic_ncols=True
    )
    try:
        for fut in cf.as_completed(futures):
            store.put(fut.result())
            bar.update(len(futures[fut].variants))
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        bar.close()
    return len(groups)


# --- the results table ---------------------------------------------------------------


def _flatten(prefix: str, obj: Any, out: dict[str, Any]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, (list, tuple)):
        out[prefix] = " ".join(str(v) for v in obj)
    else:
        out[prefix] = obj


def study_rows(study: Study, store: Store) -> list[dict[str, Any]]:
    """One row per run of ``study`` (definition order): labels, flattened spec, metrics.

    Raises
    ------
    InputError
        A run of the study is missing from the store.
    """
    rows = []
    road_labels = study.road_labels()
    for group in study.groups():
        for variant, key in zip(group.variants, group.keys()):
            rec = store.get(key)
            if rec is None:
                raise InputError(f"run {key[:12]} of study {study.name!r} is not in the store {store.path!r}")
            row: dict[str, Any] = {
                "study": study.name,
                "label": variant.label,
                "road": road_labels[group.road],
                "beyond_report": int(variant.beyond_report),
                "status": rec["status"],
                "key": key,
            }
            _flatten("", rec["spec"], row)
            row.update(rec["metrics"])
            rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return str(value)


def write_results_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Write rows (union of their columns, in first-seen order) as CSV, atomically.

    Floats are written with ``repr`` (shortest exact form), so the same runs give a
    byte-identical file.
    """
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row.get(c)) for c in columns])
    os.replace(tmp, path)


def controller_spec(options: dict[str, Any]) -> ControllerSpec:
    """A :class:`ControllerSpec` from a mapping (e.g. a TOML table); unknown options are an InputError."""
    names = {f.name for f in dataclasses.fields(ControllerSpec)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise InputError(f"unknown controller option(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}")
    if "name" not in options:
        raise InputError("a controller entry needs a name")
    try:
        return ControllerSpec(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in options.items()})
    except TypeError as exc:
        raise InputError(f"bad controller options {options!r}: {exc}") from None


__all__ = [
    "Variant",
    "Group",
    "Study",
    "log_speeds",
    "run_group",
    "make_executor",
    "pending_groups",
    "run_studies",
    "study_rows",
    "write_results_csv",
    "controller_spec",
    "curb_metrics",
]


# --- user studies from TOML ----------------------------------------------------------

_TOML_KEYS = {
    "name",
    "title",
    "vehicles",
    "vehicle_set",
    "roads",
    "speeds_mps",
    "speeds",
    "controllers",
    "reference",
    "duration_s",
    "seed",
    "keep",
    "plant",
    "rig",
    "rig_masses",
}


def _road_spec(entry: Any) -> RoadSpec:
    if isinstance(entry, str):
        return RoadSpec(kind=entry)
    if isinstance(entry, dict):
        names = {f.name for f in dataclasses.fields(RoadSpec)}
        unknown = sorted(set(entry) - names)
        if unknown:
            raise InputError(f"unknown road option(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}")
        return RoadSpec(**entry)
    raise InputError(f"road entry {entry!r} must be a name or a table")


def _toml_list(key: str, value: Any) -> list:
    """``value`` if it is a TOML array, else an :class:`InputError` naming ``key``."""
    if not isinstance(value, list):
        raise InputError(f"study key {key} = {value!r} must be an array, e.g. {key} = [...]")
    return value


def _keep_entry(entry: Any) -> tuple[str, str, float]:
    if not (
        isinstance(entry, list)
        and len(entry) == 3
        and isinstance(entry[0], str)
        and isinstance(entry[1], str)
        and isinstance(entry[2], (int, float))
        and not isinstance(entry[2], bool)
    ):
        raise InputError(f"keep entry {entry!r} must be [vehicle, road kind, speed_mps]")
    return entry[0], entry[1], float(entry[2])


def study_from_toml(path: str | Path) -> Study:
    """Load a user study.

    Example::

        name = "soft-springs"
        vehicles = ["light"]
        vehicle_set = { k_s_Npm = 15000 }        # overrides applied to every vehicle
        roads = ["sine", { kind = "perryman3", iso_class = "C" }]
        speeds = { min_mps = 0.5, max_mps = 30, n = 12 }   # log-spaced; or speeds_mps = [...]
        reference = "lqr"                         # actuator normalizer; false for none
        plant = "rig"                             # optional: every run on the test rig
        rig = { guide_friction_N = 35.0 }         # optional: RigSpec fields
        rig_masses = "scaled"                     # optional: scaled | vehicle
        [[controllers]]
        name = "passive"
        [[controllers]]
        label = "lqr q=1e7"                       # defaults to the name
        name = "lqr"                              # further keys: ControllerSpec fields

    Raises
    ------
    InputError
        Missing or malformed file, unknown keys, bad values.
    """

    p = Path(path)
    data = read_toml(p, "study file")
    unknown = sorted(set(data) - _TOML_KEYS)
    if unknown:
        raise InputError(
            f"unknown study key(s) {', '.join(unknown)} in {str(p)!r}; valid: {', '.join(sorted(_TOML_KEYS))}"
        )
    for required in ("name", "vehicles", "roads", "controllers"):
        if required not in data:
            raise InputError(f"study file {str(p)!r} lacks {required!r}")
    if not isinstance(data["name"], str) or not data["name"]:
        raise InputError(f"study name {data['name']!r} must be a non-empty string")
    overrides = data.get("vehicle_set", {})
    if not isinstance(overrides, dict):
        raise InputError("vehicle_set must be a table of parameter = value")
    vehicles = tuple(vehicle(str(v), **overrides) for v in _toml_list("vehicles", data["vehicles"]))
    if "speeds_mps" in data and "speeds" in data:
        raise InputError("give either speeds_mps or speeds, not both")
    if "speeds" in data:
        grid = data["speeds"]
        extra = sorted(set(grid) - {"min_mps", "max_mps", "n"}) if isinstance(grid, dict) else []
        if extra:
            raise InputError(f"unknown speeds key(s) {', '.join(extra)}; valid: min_mps, max_mps, n")
        try:
            lo, hi, n = float(grid["min_mps"]), float(grid["max_mps"]), int(grid["n"])
        except (KeyError, TypeError, ValueError):
            raise InputError("speeds must be a table { min_mps = ..., max_mps = ..., n = ... }") from None
        speeds = log_speeds(lo, hi, n)
    elif "speeds_mps" in data:
        speeds = tuple(_toml_list("speeds_mps", data["speeds_mps"]))
    else:
        raise InputError(f"study file {str(p)!r} lacks speeds_mps or speeds")
    variants = []
    for entry in _toml_list("controllers", data["controllers"]):
        if not isinstance(entry, dict):
            raise InputError(f"controller entry {entry!r} must be a table")
        entry = dict(entry)
        label = entry.pop("label", entry.get("name", ""))
        if not isinstance(label, str):
            raise InputError(f"controller label {label!r} must be a string")
        beyond = bool(entry.pop("beyond_report", False))
        variants.append(Variant(label, controller_spec(entry), beyond))
    ref_entry = data.get("reference", REFERENCE.name)
    if ref_entry is False:
        reference = None
    elif isinstance(ref_entry, str):
        reference = controller_spec({"name": ref_entry})
    elif isinstance(ref_entry, dict):
        reference = controller_spec(ref_entry)
    else:
        raise InputError(f"reference {ref_entry!r} must be a controller name, a table or false")
    keep = tuple(_keep_entry(k) for k in _toml_list("keep", data.get("keep", [])))
    for name in ("duration_s", "seed"):
        if name in data and (isinstance(data[name], bool) or not isinstance(data[name], (int, float))):
            raise InputError(f"{name}={data[name]!r} must be a number")
    rig = None
    if "rig" in data:
        if not isinstance(data["rig"], dict):
            raise InputError("rig must be a table of RigSpec fields, e.g. rig = { guide_friction_N = 35.0 }")
        rig = RigSpec().replace(**data["rig"])
    return Study(
        name=str(data["name"]),
        title=str(data.get("title", data["name"])),
        vehicles=vehicles,
        roads=tuple(_road_spec(r) for r in _toml_list("roads", data["roads"])),
        speeds_mps=speeds,
        variants=tuple(variants),
        reference=reference,
        duration_s=float(data.get("duration_s", 12.0)),
        seed=data.get("seed", 0),
        keep=keep,
        plant=data.get("plant", "car"),
        rig=rig,
        rig_masses=data.get("rig_masses", "scaled"),
    )


def figure_name(*parts: Any) -> str:
    """A file-system-safe figure name from its parts."""
    text = "-".join(str(p) for p in parts)
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text) + ".png"
