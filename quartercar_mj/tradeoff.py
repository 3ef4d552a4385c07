"""Trade-off carpets: comfort against working space and road holding over a weight sweep.

For each controller, one parameter (its *weight*, :class:`WeightSweep`) is swept over a
log-spaced grid on one ISO 8608 road class at one speed (the white-noise road model of
:mod:`quartercar_mj.covariance`). Every point is a MuJoCo run per road seed through the
study machinery (:mod:`quartercar_mj.studies`: one :class:`~quartercar_mj.studies.grid.Study`
per controller, runs in the SQLite :class:`~quartercar_mj.store.Store`, resumable); its RMS
values are taken from the stored trajectories after a settling time, with the 95 %
interval over the seeds (:func:`quartercar_mj.covariance.interval`). Beside each point
whose law is linear, the covariance (Lyapunov) RMS of the same law
(:func:`quartercar_mj.covariance.rms_by_covariance`).

The swept parameter is named as one of

- a numeric :class:`~quartercar_mj.spec.ControllerSpec` field (``r``, ``q``, or a field a
  controller added later),
- ``params.NAME``: a keyword parameter of a user's controller,
- ``vehicle.FIELD``: a vehicle parameter (the passive damping ``vehicle.c_s_Nspm``), the
  controller designed on each vehicle.

:data:`DEFAULT_SWEEPS` names the built-in controllers' parameters; any other controller
joins with an explicit :class:`WeightSweep`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .covariance import QUANTITIES, RoadModel, interval, mean_squares, rms_by_covariance, write_road_csv
from .errors import InputError
from .params import Vehicle
from .spec import ControllerSpec, RoadSpec, RunSpec
from .store import Store
from .studies.grid import Study, Variant

# Built-in controllers' swept parameter and its range: (parameter, low, high); a
# ``vehicle.`` range is relative to the vehicle's own value (factors), the others absolute.
DEFAULT_SWEEPS: dict[str, tuple[str, float, float]] = {
    "passive": ("vehicle.c_s_Nspm", 0.25, 4.0),
    "lqr": ("r", 1e-2, 1e3),
    "lqr-preview": ("r", 1e-2, 1e3),
    "gpc-explicit": ("r", 1e-2, 1e3),
    "gpc-implicit": ("r", 1e-2, 1e3),
    "gpc-preview": ("r", 1e-2, 1e3),
}
MAX_POINTS = 200
MAX_SEEDS = 1000


@dataclass(frozen=True)
class WeightSweep:
    """One controller's swept parameter over ``points`` log-spaced values from ``low`` to ``high``.

    Attributes
    ----------
    controller : str
        Registry name (built-in, ``module:callable`` or an entry point).
    parameter : str
        A numeric ``ControllerSpec`` field, ``params.NAME`` or ``vehicle.FIELD`` (module docstring).
    low, high : float
        The range, ``0 < low <= high`` (absolute values, in the parameter's unit).
    """

    controller: str
    parameter: str
    low: float
    high: float

    def __post_init__(self) -> None:
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (self.low, self.high))
        if not ok or not (0 < self.low <= self.high < math.inf):
            raise InputError(
                f"weight range of {self.controller!r} {self.low!r}..{self.high!r} must satisfy 0 < low <= high (finite)"
            )
        kind, _, name = self.parameter.partition(".")
        if kind in ("vehicle", "params") and name:
            if not name.isidentifier():
                raise InputError(f"weight parameter {self.parameter!r}: {name!r} is not a parameter name")
            return
        fields = {f.name: f for f in dataclasses.fields(ControllerSpec)}
        f = fields.get(self.parameter)
        if f is None or "float" not in str(f.type) or "tuple" in str(f.type):
            numeric = sorted(n for n, g in fields.items() if "float" in str(g.type) and "tuple" not in str(g.type))
            raise InputError(
                f"weight parameter {self.parameter!r} of {self.controller!r} is no numeric controller option "
                f"({', '.join(numeric)}), params.NAME or vehicle.FIELD"
            )

    def values(self, points: int) -> tuple[float, ...]:
        """The grid: ``points`` log-spaced values rounded to 4 significant digits (stable run keys)."""
        if points == 1 or self.low == self.high:
            return (float(f"{math.sqrt(self.low * self.high):.4g}"),)
        return tuple(dict.fromkeys(float(f"{v:.4g}") for v in np.geomspace(self.low, self.high, points)))

    def apply(self, base: ControllerSpec, veh: Vehicle, value: float) -> tuple[ControllerSpec, Vehicle]:
        """The controller and vehicle of one point (``base`` renamed to :attr:`controller`)."""
        cs = dataclasses.replace(base, name=self.controller)
        kind, _, name = self.parameter.partition(".")
        if kind == "vehicle" and name:
            return cs, veh.replace(**{name: value})
        if kind == "params" and name:
            params = dict(cs.params)
            params[name] = value
            return dataclasses.replace(cs, params=tuple(params.items())), veh
        changes: dict[str, Any] = {self.parameter: value}
        return dataclasses.replace(cs, **changes), veh


def default_sweep(controller: str, veh: Vehicle) -> WeightSweep:
    """The :data:`DEFAULT_SWEEPS` entry of a built-in controller on ``veh``.

    Raises
    ------
    InputError
        A controller without a default: it needs an explicit sweep.
    """
    if controller not in DEFAULT_SWEEPS:
        raise InputError(
            f"controller {controller!r} has no default weight parameter; give one, e.g. "
            f"--weight {controller}=PARAM:LOW:HIGH (PARAM a numeric controller option, params.NAME or vehicle.FIELD)"
        )
    param, lo, hi = DEFAULT_SWEEPS[controller]
    if param.startswith("vehicle."):
        own = getattr(veh, param.partition(".")[2])
        lo, hi = lo * own, hi * own
    return WeightSweep(controller, param, lo, hi)


@dataclass(frozen=True)
class TradeOff:
    """A carpet: sweeps on one vehicle, ISO 8608 class and speed.

    Attributes
    ----------
    vehicle : Vehicle
    iso_class : str
        ISO 8608 class A-H.
    speed_mps : float
        Forward speed [m/s].
    sweeps : tuple of WeightSweep
        One per controller (names unique).
    points : int
        Values per sweep.
    seeds : tuple of int
        Road realizations; each point runs once per seed (at least 2: the interval).
    duration_s, settle_s : float
        Run length [s]; the RMS leaves out the first ``settle_s`` [s] (the start from rest).
    base : ControllerSpec
        Options of every controller besides the swept one (its name is replaced).

    The control period is the studies' (``RunSpec``'s default, 0.01 s).
    """

    vehicle: Vehicle
    iso_class: str
    speed_mps: float
    sweeps: tuple[WeightSweep, ...]
    points: int = 7
    seeds: tuple[int, ...] = (0, 1)
    duration_s: float = 20.0
    settle_s: float = 5.0
    base: ControllerSpec = ControllerSpec()

    def __post_init__(self) -> None:
        RoadModel(self.iso_class, self.speed_mps)  # class and speed checked  # noqa: B018
        if not self.sweeps:
            raise InputError("a trade-off needs at least one controller")
        names = [s.controller for s in self.sweeps]
        if len(set(names)) != len(names):
            raise InputError(f"controller listed twice: {', '.join(sorted({n for n in names if names.count(n) > 1}))}")
        if isinstance(self.points, bool) or not isinstance(self.points, int) or not 1 <= self.points <= MAX_POINTS:
            raise InputError(f"--points {self.points!r} must be an integer from 1 to {MAX_POINTS}")
        seeds = tuple(self.seeds)
        if len(seeds) < 2 or len(seeds) > MAX_SEEDS or len(set(seeds)) != len(seeds):
            raise InputError(
                f"--seeds {len(seeds)} must be 2 to {MAX_SEEDS} distinct seeds (the interval needs a spread)"
            )
        if not (math.isfinite(self.settle_s) and math.isfinite(self.duration_s) and 0 <= self.settle_s):
            raise InputError("--duration and --settle must be finite, --settle >= 0")
        if self.duration_s <= self.settle_s + 1.0:
            raise InputError(
                f"--duration {self.duration_s:g} s must exceed the settling time {self.settle_s:g} s by at least 1 s"
            )

    @property
    def control_dt_s(self) -> float:
        """The control period [s] of every run (the study runs' default)."""
        default = RunSpec.__dataclass_fields__["control_dt_s"].default
        assert isinstance(default, float)
        return default

    @property
    def road_model(self) -> RoadModel:
        return RoadModel(self.iso_class, self.speed_mps)

    def road_names(self) -> tuple[str, ...]:
        """The road profile's file name of each seed (``road-CLASS-SPEEDmps-seedN.csv``)."""
        return tuple(f"road-{self.iso_class}-{self.speed_mps:g}mps-seed{s}.csv" for s in self.seeds)

    def write_road(self, seed: int, path: str | Path) -> Path:
        """Seed ``seed``'s road profile, long enough for a run, at ``path``: the same bytes for
        the same trade-off (:func:`quartercar_mj.covariance.write_road_csv`)."""
        return write_road_csv(self.road_model, seed, self.speed_mps * (self.duration_s + 1.0), path)

    def road_files(self, folder: str | Path) -> tuple[Path, ...]:
        """Every seed's road profile written in ``folder``, in seed order."""
        return tuple(self.write_road(s, Path(folder) / n) for s, n in zip(self.seeds, self.road_names(), strict=True))

    def point_specs(self, sweep: WeightSweep) -> list[tuple[float, ControllerSpec, Vehicle]]:
        """(value, controller, vehicle) of each point of ``sweep``."""
        return [(v, *sweep.apply(self.base, self.vehicle, v)) for v in sweep.values(self.points)]

    def studies(self, roads: Sequence[str | Path]) -> list[Study]:
        """One study per sweep on the road files ``roads``, every trajectory kept."""
        road_specs = tuple(RoadSpec(kind="csv", csv_path=str(p)) for p in roads)
        out = []
        for sweep in self.sweeps:
            pts = self.point_specs(sweep)
            vehicles = tuple(dict.fromkeys(veh for _, _, veh in pts))
            variants = tuple(dict.fromkeys(Variant(f"{sweep.parameter}={v:g}", cs) for v, cs, _ in pts))
            if len(vehicles) > 1:  # a vehicle sweep: one vehicle a point, the same controller
                variants = (Variant(sweep.controller, pts[0][1]),)
            study_name = "trade-off-" + "".join(c if c.isalnum() or c in "._-" else "_" for c in sweep.controller)
            out.append(
                Study(
                    name=study_name,
                    title=f"trade-off {sweep.controller} over {sweep.parameter}",
                    vehicles=vehicles,
                    roads=road_specs,
                    speeds_mps=(float(self.speed_mps),),
                    variants=variants,
                    reference=None,
                    duration_s=float(self.duration_s),
                    seed=0,
                    keep=tuple((veh.name, "csv", float(self.speed_mps)) for veh in vehicles[:1]),
                )
            )
        return out

    def run_spec(self, cs: ControllerSpec, veh: Vehicle, road_file: str | Path, seed: int = 0) -> RunSpec:
        """The run of one point on one road file (as its study's group builds it)."""
        return RunSpec(
            vehicle=veh,
            road=RoadSpec(kind="csv", csv_path=str(road_file)),
            speed_mps=float(self.speed_mps),
            controller=cs,
            duration_s=float(self.duration_s),
            seed=seed,
        )


ROW_FIELDS: tuple[str, ...] = (
    "controller",
    "parameter",
    "value",
    "source",
    "status",
    "n_runs",
    *(f"{q}_{k}" for q in QUANTITIES for k in ("rms", "low_95", "high_95")),
    "peak_command_N",
    "saturated",
)


def _covariance_row(trade: TradeOff, sweep: WeightSweep, value: float, cs: ControllerSpec, veh: Vehicle) -> dict:
    from .frequency_response import controller_for

    row: dict = {"controller": sweep.controller, "parameter": sweep.parameter, "value": value, "source": "covariance"}
    spec = RunSpec(vehicle=veh, speed_mps=float(trade.speed_mps), controller=cs)
    law = controller_for(spec).linear_law()
    nan = float("nan")
    row.update(n_runs=0, peak_command_N=nan, saturated="")
    if law is None:
        row["status"] = "no linear law"
        cov = dict.fromkeys(QUANTITIES, nan)
    else:
        try:
            cov = rms_by_covariance(veh, law, spec.control_dt_s, trade.road_model)
            row["status"] = "ok"
        except InputError as exc:  # an unstable closed loop has no stationary covariance
            row["status"] = str(exc)
            cov = dict.fromkeys(QUANTITIES, nan)
    for q in QUANTITIES:
        row[f"{q}_rms"] = row[f"{q}_low_95"] = row[f"{q}_high_95"] = cov[q]
    return row


def table(trade: TradeOff, roads: Sequence[str | Path], store: Store, covariance: bool = True) -> list[dict]:
    """Rows (:data:`ROW_FIELDS`) of every point: ``source = mujoco`` from the stored runs
    (RMS after the settling time, 95 % interval over the seeds) and ``covariance`` beside it.

    A point whose runs are not all stored and finite, or that diverged, has ``status`` saying so
    and NaN values; ``saturated`` is ``yes`` where a run's command exceeded the actuator limit
    (the linear law's covariance then does not apply).
    """
    nan = float("nan")
    rows: list[dict] = []
    for sweep in trade.sweeps:
        for value, cs, veh in trade.point_specs(sweep):
            samples: dict[str, list[float]] = {q: [] for q in QUANTITIES}
            status, peak = "ok", 0.0
            for road in roads:
                spec = trade.run_spec(cs, veh, road)
                rec = store.get(spec.key())
                tr = store.trajectory(spec.key()) if rec is not None else None
                if rec is None or tr is None or rec["status"] != "ok":
                    status = rec["status"] if rec is not None and rec["status"] != "ok" else "not run"
                    break
                for q, v in mean_squares(tr, spec.control_dt_s, veh.static_tire_load_N, trade.settle_s).items():
                    samples[q].append(v)
                peak = max(peak, float(np.max(np.abs(tr["force_cmd_N"]))))
            row: dict = {"controller": sweep.controller, "parameter": sweep.parameter, "value": value}
            row.update(source="mujoco", status=status, n_runs=len(samples["chassis_acc"]))
            ok = status == "ok" and all(math.isfinite(v) for vs in samples.values() for v in vs)
            rms, low, high = interval(samples) if ok else ({}, {}, {})
            for q in QUANTITIES:
                row[f"{q}_rms"], row[f"{q}_low_95"], row[f"{q}_high_95"] = (
                    rms.get(q, nan),
                    low.get(q, nan),
                    high.get(q, nan),
                )
            row["peak_command_N"] = peak if ok else nan
            row["saturated"] = ("yes" if peak > veh.actuator_limit_N else "no") if ok else ""
            rows.append(row)
            if covariance:
                rows.append(_covariance_row(trade, sweep, value, cs, veh))
    return rows


__all__ = ["DEFAULT_SWEEPS", "WeightSweep", "default_sweep", "TradeOff", "ROW_FIELDS", "table"]
