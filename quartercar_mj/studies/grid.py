"""Studies as data: declarative grids of runs and the groups they split into.

A :class:`Study` is a vehicle x road x speed grid with a list of controller
:class:`Variant` s. It splits into :class:`Group` s, one per (vehicle, road, speed):
a group runs the passive car once (the open-loop baseline ``J_open``), the reference
controller once (LQR with R = 1, the actuator normalizer), then every variant.
Groups are the unit of work sent to an executor (:mod:`quartercar_mj.studies.execute`);
:mod:`quartercar_mj.studies.table` turns the stored runs into the results table and
:mod:`quartercar_mj.studies.toml` reads a user's study from a TOML file.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..choices import MASS_MODES, MassMode
from ..errors import InputError
from ..link import check_link
from ..params import Vehicle
from ..plants.rig import check_buildable
from ..registry import check_controller_name
from ..rig_spec import RigSpec, check_carriages, configuration, represent
from ..spec import (
    MAX_GRID_SPEEDS,
    MAX_SEED,
    MAX_SPEED_MPS,
    TIRE_KINDS,
    ControllerSpec,
    PlantKind,
    PlantOptions,
    RoadSpec,
    RunSpec,
    check_work,
    plant_options_of,
    represent_controller,
)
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


def rig_for(veh: Vehicle, rig: RigSpec | None, changes: tuple[tuple[str, Any], ...] = ()) -> RigSpec:
    """The rig a study runs ``veh`` on: the given one, else the vehicle's default
    configuration with ``changes`` (:func:`quartercar_mj.rig_spec.configuration`)."""
    return rig if rig is not None else configuration(veh.name).replace(**dict(changes))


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
    plant_options : PlantOptions, optional
        This variant's plant options (e.g. the semi-active damper) instead of the study's.
    """

    label: str
    controller: ControllerSpec
    beyond_report: bool = False
    plant_options: PlantOptions | None = None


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
    rig_changes: tuple[tuple[str, Any], ...] = ()
    latency_ticks: int = 0
    loss_rate: float = 0.0
    plant_options: PlantOptions = field(default_factory=PlantOptions)
    score_from_s: float | None = None
    tire: str = "ideal"

    def variant_spec(self, variant: Variant) -> RunSpec:
        """The run spec of one of the group's variants (its own plant options, if any)."""
        return self.spec(variant.controller, variant.plant_options)

    def spec(self, controller: ControllerSpec, plant_options: PlantOptions | None = None) -> RunSpec:
        """The run spec of ``controller`` at this group's grid point (``plant_options``:
        instead of the group's).

        On the test rig the vehicle and the controller are the ones the rig carries
        (:func:`quartercar_mj.rig_spec.represent`, :func:`~quartercar_mj.spec.represent_controller`).
        """
        options = plant_options if plant_options is not None else self.plant_options
        if self.plant == "rig":
            rig = rig_for(self.vehicle, self.rig, self.rig_changes)
            return RunSpec(
                vehicle=represent(self.vehicle, rig, self.rig_masses),
                road=self.road,
                speed_mps=self.speed_mps,
                controller=represent_controller(controller, self.vehicle, rig, self.rig_masses),
                duration_s=self.duration_s,
                seed=self.seed,
                plant="rig",
                rig=rig,
                latency_ticks=self.latency_ticks,
                loss_rate=self.loss_rate,
                plant_options=options,
            )
        return RunSpec(
            vehicle=self.vehicle,
            road=self.road,
            speed_mps=self.speed_mps,
            controller=controller,
            tire=self.tire,
            duration_s=self.duration_s,
            seed=self.seed,
            latency_ticks=self.latency_ticks,
            loss_rate=self.loss_rate,
            plant_options=options,
        )

    # The keys are hashed once per group and kept with it (a run spec's key serializes and
    # hashes the whole spec and its input files; the coordinator asks for them many times).
    # A frozen dataclass still has an instance dict, which cached_property writes directly;
    # the cached keys travel with the group to the workers, so both sides use the same keys.
    @functools.cached_property
    def _variant_keys(self) -> tuple[str, ...]:
        return tuple(self.variant_spec(v).key() for v in self.variants)

    @functools.cached_property
    def _reference_key(self) -> str | None:
        return self.spec(self.reference).key() if self.reference is not None else None

    @functools.cached_property
    def _passive_key(self) -> str:
        return self.spec(PASSIVE).key()

    def keys(self) -> tuple[str, ...]:
        """Store keys of the variants' runs, in variant order.

        Computed on the first call and kept: an input file edited afterwards (a road CSV)
        changes the keys of a new group, not of this one.
        """
        return self._variant_keys

    def reference_key(self) -> str | None:
        """Store key of the reference run (``None`` without a reference)."""
        return self._reference_key

    def passive_key(self) -> str:
        """Store key of the passive run: the same for every group of one grid point."""
        return self._passive_key

    def done(self, store: Store) -> bool:
        """Whether every variant's run (and trajectory, if kept) is in ``store``, none as failed,
        and the reference run too (the results table normalizes by it)."""
        ref = self.reference_key()
        return all(store.complete(k, with_trajectory=self.keep_trajectory) for k in self.keys()) and (
            ref is None or store.complete(ref)
        )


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
    seeds : tuple of int
        Road realizations: when given, every grid point runs once per seed (``seed`` is
        then unused); the figures show the median and the 10-90 % band over them.
    keep : tuple of (vehicle name, road kind, speed_mps)
        Grid points whose full trajectories are stored (for time-history figures).
    plant : {"car", "rig"}
        ``rig``: every run on the 2-DOF test rig (:mod:`quartercar_mj.plants.rig`).
    rig : RigSpec, optional
        The rig; only with ``plant="rig"``. Default (None): each vehicle's default
        configuration (:func:`quartercar_mj.rig_spec.configuration`), the rig
        ``validate-rig`` validates.
    rig_changes : tuple of (name, value)
        With ``rig`` None: RigSpec fields changed on each vehicle's default configuration
        (a sweep file's ``rig = {...}`` table), so every vehicle keeps its own rig.
    rig_masses : {"scaled", "vehicle"}
        How the rig carries each vehicle (:func:`quartercar_mj.rig_spec.represent`).
    latency_ticks : int
        Injected latency of every run [control ticks] (:mod:`quartercar_mj.link`).
    loss_rate : float
        Injected command loss rate of every run, in [0, 1) (:mod:`quartercar_mj.link`).
    plant_options : PlantOptions
        Sensor noise and bias, actuator bandwidth or the semi-active damper of every run
        (the passive and reference runs too); a mapping of its fields is accepted.
    score_from_s : float, optional
        Besides the whole-run objective, score every run from this time [s] to its end too
        (``J_window``, ``J_open_window``, ``norm_response_window``; e.g. after a closed-loop
        re-identification has switched laws). A run shared with another study is scored
        with the window of the study that first stores it (``window_from_s`` records it).
    tires : tuple of str
        Tire models (:data:`~quartercar_mj.spec.TIRE_KINDS`) every grid point runs on, each
        its own group (its passive run and reference on the same tire); default the
        idealized tire alone. With several, a row's label is the variant's and the tire's
        (``"passive contact"``).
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
    seeds: tuple[int, ...] = ()
    rig_changes: tuple[tuple[str, Any], ...] = ()
    latency_ticks: int = 0
    loss_rate: float = 0.0
    plant_options: PlantOptions = field(default_factory=PlantOptions)
    score_from_s: float | None = None
    tires: tuple[str, ...] = ("ideal",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tires", tuple(self.tires))
        for tire in self.tires:
            if tire not in TIRE_KINDS:
                raise InputError(f"study {self.name!r}: unknown tire {tire!r}; choose from {', '.join(TIRE_KINDS)}")
        if not self.tires or len(set(self.tires)) != len(self.tires):
            raise InputError(f"study {self.name!r} needs its tires listed once each")
        if self.plant == "rig" and self.tires != ("ideal",):
            raise InputError(f'study {self.name!r}: the test rig carries the idealized tire (tires = ["ideal"])')
        try:
            check_link(self.latency_ticks, self.loss_rate)
        except InputError as exc:
            raise InputError(f"study {self.name!r}: {exc}") from None
        if isinstance(self.plant_options, Mapping):
            object.__setattr__(self, "plant_options", plant_options_of(self.plant_options))
        if not isinstance(self.plant_options, PlantOptions):
            raise InputError(f"study {self.name!r}: plant_options={self.plant_options!r} must be a table")
        object.__setattr__(self, "seeds", tuple(self.seeds))
        w = self.score_from_s
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, float)) or not 0 <= w < self.duration_s):
            raise InputError(
                f"study {self.name!r}: score_from_s={w!r} must be a time [s] in [0, duration_s={self.duration_s:g})"
            )
        for s in self.seeds:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
                raise InputError(f"study {self.name!r}: seed {s!r} must be an integer from 0 to 2**63 - 1")
        if len(set(self.seeds)) != len(self.seeds):
            raise InputError(f"study {self.name!r} lists a seed twice")
        if self.plant == "rig":
            if self.rig is not None and not isinstance(self.rig, RigSpec):
                raise InputError(f"study {self.name!r}: rig={self.rig!r} must be a RigSpec")
            object.__setattr__(self, "rig_changes", tuple((str(k), v) for k, v in self.rig_changes))
            if self.rig is not None and self.rig_changes:
                raise InputError(f"study {self.name!r}: give rig or rig_changes, not both")
            RigSpec().replace(**dict(self.rig_changes))  # unknown names: one line
            if self.rig_masses not in MASS_MODES:
                raise InputError(
                    f"study {self.name!r}: unknown rig mass representation {self.rig_masses!r}; "
                    f"choose from {', '.join(MASS_MODES)}"
                )
        elif self.plant != "car":
            raise InputError(f"study {self.name!r}: unknown plant {self.plant!r}; choose from car, rig")
        elif self.rig is not None or self.rig_masses != "scaled" or self.rig_changes:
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
        if len(self.speeds_mps) > MAX_GRID_SPEEDS:
            raise InputError(
                f"study {self.name!r} has {len(self.speeds_mps)} speeds, above the limit {MAX_GRID_SPEEDS}"
            )
        if len({float(s) for s in self.speeds_mps if isinstance(s, (int, float))}) != len(self.speeds_mps):
            raise InputError(f"study {self.name!r} lists the same speed twice")
        for speed in self.speeds_mps:
            if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed) or speed <= 0:
                raise InputError(f"study {self.name!r}: speed {speed!r} must be a finite number > 0")
            if speed > MAX_SPEED_MPS:
                raise InputError(f"study {self.name!r}: speed {speed!r} exceeds the limit {MAX_SPEED_MPS:g} m/s")
        grid = {(v.name, r.kind, float(s)) for v in self.vehicles for r in self.roads for s in self.speeds_mps}
        for entry in self.keep:
            vname, kind, speed = entry
            if (vname, kind, float(speed)) not in grid:
                # Matching nothing would keep nothing, silently.
                raise InputError(
                    f"study {self.name!r}: keep entry [{vname!r}, {kind!r}, {float(speed):g}] is no run of the grid "
                    f"(vehicles {', '.join(sorted({v.name for v in self.vehicles}))}; roads "
                    f"{', '.join(dict.fromkeys(r.kind for r in self.roads))}; speeds "
                    f"{', '.join(f'{float(s):g}' for s in self.speeds_mps)})"
                )
        for ctrl in [v.controller for v in self.variants] + ([self.reference] if self.reference else []):
            try:
                check_controller_name(ctrl.name)
            except InputError as exc:
                raise InputError(f"study {self.name!r}: {exc}") from None
        # Timing and seed are checked once here rather than in every worker (on each tire:
        # the contact tires step finer).
        groups = self.groups()
        steps = [g.spec(self.variants[0].controller) for g in groups[:: len(groups) // len(self.tires)]]
        dt = min(s.physics_dt_s for s in steps if s.physics_dt_s is not None)
        # Every grid point runs the passive car and the reference besides the variants.
        runs = len(groups) * (len(self.variants) + 2)
        check_work(f"study {self.name!r}", runs, steps[0].duration_s, dt, len(self.speeds_mps))
        if self.plant == "rig":
            for veh in self.vehicles:  # a rig that cannot carry one of them fails before any case runs
                rig = rig_for(veh, self.rig, self.rig_changes)
                check_carriages(veh, rig, self.rig_masses)
                check_buildable(represent(veh, rig, self.rig_masses), rig, dt)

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

    def vehicle_labels(self) -> dict[Vehicle, str]:
        """A name per vehicle, unique in the study: its preset name, plus the parameters
        in which vehicles of the same name differ (a parameter grid), e.g.
        ``light k_s_Npm=15000``."""
        labels = {}
        for veh in self.vehicles:
            same = [v for v in self.vehicles if v.name == veh.name]
            if len(same) == 1:
                labels[veh] = veh.name
                continue
            differ = [
                f.name
                for f in dataclasses.fields(veh)
                if f.name != "name" and len({repr(getattr(v, f.name)) for v in same}) > 1
            ]
            labels[veh] = " ".join([veh.name, *(f"{n}={getattr(veh, n):g}" for n in differ)])
        values = list(labels.values())
        alike = {label for label in values if values.count(label) > 1}
        for veh, label in labels.items():  # parameters alike to 6 digits: every digit
            if label in alike:
                names = [part.partition("=")[0] for part in label.split(" ")[1:]]
                labels[veh] = " ".join([veh.name, *(f"{n}={getattr(veh, n)!r}" for n in names)])
        return labels

    def effective_seeds(self) -> tuple[int, ...]:
        """The seeds the grid runs: :attr:`seeds`, or just :attr:`seed`."""
        return self.seeds or (self.seed,)

    def groups(self) -> list[Group]:
        """One group per (tire, vehicle, road, speed, seed), in definition order.

        A study that reads no file (no CSV road) makes its groups once and hands out the
        same ones (new lists of them): their keys are functions of their fields alone, so
        the store check, the run and the tables of one study share the keys the groups
        computed once (:meth:`Group.keys`). A study over a road CSV makes new groups at
        every call, so an edited file gives new keys.
        """
        kept = self.__dict__.get("_groups")
        if kept is not None:
            return list(kept)
        groups = self._make_groups()
        if all(road.kind != "csv" for road in self.roads):
            object.__setattr__(self, "_groups", tuple(groups))  # frozen: not a field, not compared
        return groups

    def _make_groups(self) -> list[Group]:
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
                seed,
                (veh.name, road.kind, float(speed)) in keep,
                self.plant,
                self.rig,
                self.rig_masses,
                self.rig_changes,
                self.latency_ticks,
                float(self.loss_rate),
                self.plant_options,
                self.score_from_s,
                tire,
            )
            for tire in self.tires
            for veh in self.vehicles
            for road in self.roads
            for speed in self.speeds_mps
            for seed in self.effective_seeds()
        ]

    @property
    def n_runs(self) -> int:
        """Variant runs in the grid: tires x vehicles x roads x speeds x seeds x variants."""
        return (
            len(self.tires)
            * len(self.vehicles)
            * len(self.roads)
            * len(self.speeds_mps)
            * len(self.effective_seeds())
            * len(self.variants)
        )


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


__all__ = [
    "PASSIVE",
    "REFERENCE",
    "CURB_SETTLING_BAND",
    "CURB_PREDROP_MARGIN_S",
    "COMMAND_ONSET_FRACTION",
    "SWEEP_RRD_METRICS",
    "MAX_GRID_SPEEDS",
    "Variant",
    "Group",
    "Study",
    "log_speeds",
]
