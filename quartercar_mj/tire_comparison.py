"""``quartercar compare-tire``: the idealized point-follower tire against the contact tires.

For every controller and speed the same run is made with each tire model
(:data:`~quartercar_mj.spec.TIRE_KINDS`: ``ideal``, ``contact`` rigid wheel,
``contact-envelope`` radial-spring tire) and scored with the same metrics, so the
effect of the wheel's geometry (rigid-wheel filtering) and of tire enveloping on each
controller can be read side by side (report section 5.2 admits its curb ignores both).

Outputs (one directory, written atomically):

- ``comparison.csv``: one row per (controller, speed, tire) with peak chassis
  acceleration, peak tire force, peak suspension travel, settling time (and whether it
  is a lower bound), lift-off time and count, ``J`` and the ISO 2631-1 Wk-weighted RMS
  acceleration (and a few more), and the :func:`flags` of impossible states;
- ``SUMMARY.md``: the same as markdown tables, the flags spelled out, ratios to the
  idealized tire and, with several controllers, their ranking under each tire;
- ``history-<controller>-<speed>mps.png``: time histories of chassis height and
  acceleration, suspension travel, hub height, tire force and actuator force, one line
  per tire, in the :func:`history_windows` around the curb's rise and drop;
- ``metrics-<controller>.png``: the table's metrics against speed;
- ``runs/<controller>/<speed>mps-<tire>/``: every run's files (``output.write_run``).

``J`` is the report's objective (section 6) with the controller's own outputs and
weights; a controller without an objective (the passive car) is scored with the
reference LQR's (tables 3-4), as the studies do for ``J_open``.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from .errors import InputError
from .fmt import number
from .metrics import objective_J
from .params import Vehicle
from .plants.build import build_plant
from .registry import make_controller
from .roads import CurbRoad
from .sim import simulate
from .spec import TIRE_KINDS, ControllerSpec, RoadSpec, RunSpec, check_work
from .studies.execute import curb_metrics
from .studies.grid import CURB_PREDROP_MARGIN_S, REFERENCE

# Table columns: (metric key, markdown header).
TABLE: tuple[tuple[str, str], ...] = (
    ("peak_zdd_s_mps2", "peak chassis acc. [m/s²]"),
    ("peak_tire_force_N", "peak tire force [N]"),
    ("peak_susp_travel_m", "peak susp. travel [m]"),
    ("peak_hub_off_road_m", "peak hub off road [m]"),
    ("curb_settling_s", "settling time [s]"),
    ("liftoff_time_s", "lift-off time (ideal: tension) [s]"),
    ("liftoff_count", "lift-offs [-]"),
    ("J", "J [-]"),
    ("wk_rms_zdd_s_mps2", "Wk RMS acc. [m/s²]"),
)
# Further columns of the CSV.
EXTRA = (
    "curb_settled",
    "peak_z_u_m",
    "dynamic_tire_load_ratio",
    "rms_force_N",
    "peak_z_s_m",
)
# Columns of the ratio table: counts and times that are 0 on one tire make no ratio.
NO_RATIO = ("liftoff_time_s", "liftoff_count")
# Time-history windows around the curb's rise and its drop [s before, s after].
CURB_WINDOW_S = (0.15, 1.5)
DROP_WINDOW_S = (0.15, 3.0)


def suspension_stroke_m(vehicle: Vehicle) -> float:
    """The vehicle's stated suspension stroke (+- from static) [m]
    (:attr:`~quartercar_mj.params.Vehicle.suspension_stroke_m`: light 0.15 m, heavy 0.25 m);
    the car model has no end stops unless asked, so travel beyond it is a state the vehicle
    cannot reach.
    """
    return float(vehicle.suspension_stroke_m)


def hub_bound_m(vehicle: Vehicle) -> float:
    """Bound on the hub's distance from its static height over the road under it [m].

    The suspension stroke: a hub that far above (or below) its place over the road is a
    wheel off the road by more than the suspension can travel, or a tire compressed
    through its rim; neither is a state the car model describes.
    """
    return suspension_stroke_m(vehicle)


def flags(row: dict[str, Any], vehicle: Vehicle) -> list[str]:
    """Impossible or out-of-bounds states of one run (table row), as short phrases.

    - ``travel``: peak suspension travel beyond :func:`suspension_stroke_m`;
    - ``hub``: the hub off its static place over the road by more than :func:`hub_bound_m`;
    - ``tension``: the idealized (bilateral) tire's spring pulled on the road, which a real
      tire cannot do (its ``liftoff_time_s`` is that time).
    """
    out = []
    stroke = suspension_stroke_m(vehicle)
    if row["peak_susp_travel_m"] > stroke:
        out.append(f"travel {_fmt(row['peak_susp_travel_m'])} m > stroke {stroke:g} m")
    bound = hub_bound_m(vehicle)
    if row.get("peak_hub_off_road_m", math.nan) > bound:
        out.append(f"hub {_fmt(row['peak_hub_off_road_m'])} m off the road > {bound:g} m")
    if row["tire"] == "ideal" and row["liftoff_time_s"] > 0:
        out.append(f"tension {_fmt(row['liftoff_time_s'])} s (idealized tire pulls on the road)")
    return out


def flag_codes(row: dict[str, Any], vehicle: Vehicle) -> str:
    """:func:`flags` as the CSV's ``flags`` column: ``travel;hub;tension`` (empty: none)."""
    return ";".join(f.split(" ")[0] for f in flags(row, vehicle))


def curb_events(road: Any, speed_mps: float, duration_s: float) -> list[tuple[str, float]]:
    """The curb's rise and drop under the hub, ``[(name, t_s), ...]``, those inside the run."""
    if not isinstance(road, CurbRoad):
        return []
    events = [("rise", road.rise_at_m / speed_mps), ("drop", road.drop_at_m / speed_mps)]
    return [(n, t) for n, t in events if t <= duration_s]


def history_windows(road: Any, speed_mps: float, duration_s: float) -> list[tuple[float, float]]:
    """Time windows of the history figures [s]: the whole run off a curb; on a curb, one
    around the rise (:data:`CURB_WINDOW_S`) and, if the drop is inside the run, one around
    the drop (:data:`DROP_WINDOW_S`), merged into one span where they overlap."""
    events = curb_events(road, speed_mps, duration_s)
    if not events:
        return [(0.0, duration_s)]
    margins = {"rise": CURB_WINDOW_S, "drop": DROP_WINDOW_S}
    windows: list[tuple[float, float]] = []
    for name, t in events:
        before, after = margins[name]
        lo, hi = max(0.0, t - before), min(duration_s, t + after)
        if windows and lo <= windows[-1][1]:
            windows[-1] = (windows[-1][0], hi)
        else:
            windows.append((lo, hi))
    return windows


@dataclass(frozen=True)
class TireComparison:
    """What ``compare-tire`` runs: every controller x speed x tire on one vehicle and road.

    Attributes
    ----------
    vehicle : Vehicle
    road : RoadSpec
    speeds_mps : tuple of float
    controllers : tuple of ControllerSpec
    tires : tuple of str
        Tire models, default all of :data:`~quartercar_mj.spec.TIRE_KINDS`.
    duration_s, seed, control_dt_s, physics_dt_s
        As in :class:`~quartercar_mj.spec.RunSpec`.
    """

    vehicle: Vehicle
    road: RoadSpec = dataclasses.field(default_factory=RoadSpec)
    speeds_mps: tuple[float, ...] = (2.0, 5.0, 10.0, 20.0)
    controllers: tuple[ControllerSpec, ...] = (ControllerSpec(),)
    tires: tuple[str, ...] = TIRE_KINDS
    duration_s: float = 12.0
    seed: int = 0
    control_dt_s: float = 0.01
    physics_dt_s: float = 0.001

    def __post_init__(self) -> None:
        if not self.speeds_mps:
            raise InputError("compare-tire needs at least one speed")
        if not self.controllers:
            raise InputError("compare-tire needs at least one controller")
        names = [c.name for c in self.controllers]
        if len(set(names)) != len(names):
            raise InputError(f"controller list {','.join(names)} names a controller twice")
        for tire in self.tires:
            if tire not in TIRE_KINDS:
                raise InputError(f"unknown tire {tire!r}; choose from {', '.join(TIRE_KINDS)}")
        if len(set(self.tires)) != len(self.tires):
            raise InputError(f"tire list {','.join(self.tires)} names a tire twice")
        # Runs are filed under f"{speed:g}mps": speeds that print alike would overwrite each other.
        labels = [f"{float(s):g}" for s in self.speeds_mps]
        if len(set(labels)) != len(labels):
            raise InputError(f"speed list {','.join(labels)} names a speed twice")
        if "ideal" not in self.tires:
            raise InputError("compare-tire compares against the idealized tire: include 'ideal' in the tires")
        runs = len(self.controllers) * len(self.speeds_mps) * len(self.tires)
        check_work("the tire comparison", runs, self.duration_s, self.physics_dt_s, len(self.speeds_mps))
        for s in self.speeds_mps:
            RunSpec(vehicle=self.vehicle, speed_mps=s)  # validates the speed

    def spec(self, controller: ControllerSpec, speed_mps: float, tire: str) -> RunSpec:
        return RunSpec(
            vehicle=self.vehicle,
            road=self.road,
            speed_mps=float(speed_mps),
            controller=controller,
            tire=tire,
            duration_s=self.duration_s,
            seed=self.seed,
            control_dt_s=self.control_dt_s,
            physics_dt_s=self.physics_dt_s,
        )


def score(result, reference_objective: dict | None) -> dict[str, float]:
    """Table metrics of one run (see :data:`TABLE`, :data:`EXTRA`)."""
    m = dict(result.metrics)
    m.update(curb_metrics(result))
    objective = result.controller_info.get("objective") or reference_objective
    m["J"] = objective_J(result.trajectory, objective, result.spec.control_dt_s) if objective else math.nan
    traj = result.trajectory
    m["peak_hub_off_road_m"] = float(np.max(np.abs(traj["z_u_m"] - traj["road_m"])))
    return {k: float(m.get(k, math.nan)) for k, _ in TABLE + tuple((e, e) for e in EXTRA)}


def run_comparison(
    cmp: TireComparison, on_result: Callable[[Any], None] | None = None, *, progress: bool = True
) -> tuple[list[dict[str, Any]], dict[tuple[str, float, str], dict]]:
    """Run every case; hand each :class:`~quartercar_mj.sim.RunResult` to ``on_result`` (e.g. to write it).

    Returns
    -------
    rows : list of dict
        ``controller``, ``speed_mps``, ``tire`` and the metrics.
    trajectories : dict
        (controller, speed, tire) -> trajectory columns.
    """
    ref = make_controller(REFERENCE, cmp.vehicle, cmp.control_dt_s).describe().get("objective")
    cases = [(c, s, t) for c in cmp.controllers for s in cmp.speeds_mps for t in cmp.tires]
    rows, trajs = [], {}
    plants: dict[tuple[float, str], Any] = {}
    for ctrl, speed, tire in tqdm(cases, desc="compare-tire", unit="run", disable=not progress):
        spec = cmp.spec(ctrl, speed, tire)
        key = (float(speed), tire)
        if key not in plants:  # contact plants carry the road of their speed: build once per speed
            plants[key] = build_plant(spec)
        result = simulate(spec, plant=plants[key])
        if on_result is not None:
            on_result(result)
        rows.append({"controller": ctrl.name, "speed_mps": float(speed), "tire": tire, **score(result, ref)})
        trajs[(ctrl.name, float(speed), tire)] = dict(result.trajectory.columns)
    return rows, trajs


def settling_kind(row: dict[str, Any]) -> str:
    """``settled``, ``lower bound`` (not settled within the window: ``curb_settling_s``
    bounds the transient from below) or ``''`` (no curb)."""
    settled = row.get("curb_settled", math.nan)
    return "settled" if settled == 1.0 else "lower bound" if settled == 0.0 else ""


def write_table(rows: Sequence[dict[str, Any]], path: Path, vehicle: Vehicle) -> None:
    """``comparison.csv``: the metrics, ``curb_settling_kind`` (:func:`settling_kind`) and
    ``flags`` (:func:`flag_codes`)."""
    keys = ["controller", "speed_mps", "tire"] + [k for k, _ in TABLE] + list(EXTRA)
    keys += ["curb_settling_kind", "flags"]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for row in rows:
            full = {**row, "curb_settling_kind": settling_kind(row), "flags": flag_codes(row, vehicle)}
            w.writerow({k: (f"{full[k]:.6g}" if isinstance(full[k], float) else full[k]) for k in keys})


def _fmt(value: float) -> str:
    return number(value, digits=4, missing="–", sci_from=1e5)


def _bound(row: dict[str, Any], key: str) -> bool:
    """Whether ``row[key]`` is a settling time that only bounds the transient from below."""
    return key == "curb_settling_s" and row.get("curb_settled") == 0.0


def _cell(row: dict[str, Any], key: str) -> str:
    """A table cell; a settling time that only bounds the transient reads ``> T``."""
    return f"> {_fmt(row[key])}" if _bound(row, key) else _fmt(row[key])


def summary_markdown(cmp: TireComparison, rows: Sequence[dict[str, Any]], plants_info: dict[str, dict]) -> str:
    """``SUMMARY.md``: tables per controller, ratios to the idealized tire, rankings."""
    v = cmp.vehicle
    lines = [
        f"# Tire comparison: {v.name} vehicle, {cmp.road.kind} road",
        "",
        f"Speeds {', '.join(f'{s:g}' for s in cmp.speeds_mps)} m/s; {cmp.duration_s:g} s runs; controllers "
        f"{', '.join(c.name for c in cmp.controllers)}; wheel radius {v.wheel_radius_m:g} m.",
        "",
        "Tires: `ideal` is the report's point follower (road height applied at one point); `contact` a rigid "
        "wheel of real radius on a vertical tire spring k_u rolling over road geometry (geometric filtering "
        "only); `contact-envelope` a radial-spring tire (Davis) whose springs wrap around road features "
        "(enveloping), tangent vertical stiffness k_u at the static load.",
        "",
    ]
    for tire, info in plants_info.items():
        lines.append(
            f"- `{tire}`: " + ", ".join(f"{k} {_fmt(v) if isinstance(v, float) else v}" for k, v in info.items())
        )
    lines.append("")
    stroke, bound = suspension_stroke_m(v), hub_bound_m(v)
    lines += [
        f"Flags (column `flags`, ⚠): `travel` peak suspension travel |z_s - z_u| beyond the {v.name} "
        f"vehicle's stroke ±{stroke:g} m (the car model has no end stops); `hub` the hub more than "
        f"{bound:g} m from its static place over the road under it; `tension` the idealized tire's "
        "spring pulled on the road (its lift-off time is that time; a real tire cannot pull). "
        "Lift-off on the contact tires is time and number of times airborne. A settling time "
        "`> T` is a lower bound (not settled within the run's window), not a time.",
        "",
    ]
    ratio_keys = [(k, h) for k, h in TABLE if k not in NO_RATIO]
    header = "| speed [m/s] | tire | " + " | ".join(h for _, h in TABLE) + " | flags |"
    rule = "|" + "---|" * (len(TABLE) + 3)
    by = {(r["controller"], r["speed_mps"], r["tire"]): r for r in rows}
    flagged: list[str] = []
    for ctrl in cmp.controllers:
        lines += [f"## {ctrl.name}", "", header, rule]
        for s in cmp.speeds_mps:
            for t in cmp.tires:
                r = by[(ctrl.name, float(s), t)]
                fl = flags(r, v)
                flagged += [f"- {ctrl.name}, {s:g} m/s, `{t}`: " + "; ".join(fl)] if fl else []
                mark = "⚠ " + ", ".join(f.split(" ")[0] for f in fl) if fl else ""
                lines.append(f"| {s:g} | {t} | " + " | ".join(_cell(r, k) for k, _ in TABLE) + f" | {mark} |")
        lines += [
            "",
            "Ratio to the idealized tire at the same speed:",
            "",
            "| speed [m/s] | tire | " + " | ".join(h.split(" [")[0] for _, h in ratio_keys) + " |",
            "|" + "---|" * (len(ratio_keys) + 2),
        ]
        for s in cmp.speeds_mps:
            ideal = by[(ctrl.name, float(s), "ideal")]
            for t in cmp.tires:
                if t == "ideal":
                    continue
                r = by[(ctrl.name, float(s), t)]
                cells = [
                    _fmt(r[k] / ideal[k]) if ideal[k] and not (_bound(r, k) or _bound(ideal, k)) else "–"
                    for k, _ in ratio_keys
                ]
                lines.append(f"| {s:g} | {t} | " + " | ".join(cells) + " |")
        lines.append("")
    if any(r["curb_settled"] == 0.0 for r in rows):
        lines += [
            "Settling time `> T` (a lower bound, drawn △ in the metrics figure, not joined to the settled "
            "times): the chassis had not settled when the window closed, "
            f"{CURB_PREDROP_MARGIN_S:g} s before the drop (or at the run's end).",
            "",
        ]
    lines += ["## Impossible or out-of-bounds states", ""]
    lines += flagged or ["None."]
    lines.append("")
    if len(cmp.controllers) > 1:
        lines += [
            "## Ranking by Wk RMS chassis acceleration (best first)",
            "",
            "| speed [m/s] | " + " | ".join(cmp.tires) + " |",
            "|" + "---|" * (len(cmp.tires) + 1),
        ]
        for s in cmp.speeds_mps:
            cells = []
            for t in cmp.tires:
                ranked = sorted(cmp.controllers, key=lambda c: by[(c.name, float(s), t)]["wk_rms_zdd_s_mps2"])
                cells.append(" > ".join(c.name for c in ranked))
            lines.append(f"| {s:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
