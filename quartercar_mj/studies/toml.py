"""User studies from a TOML file (``quartercar sweep STUDY.toml``)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..params import vehicle
from ..profiles import apply_controller, apply_road, profile
from ..registry import check_file_controllers
from ..spec import MAX_SEED, ControllerSpec, PlantOptions, RoadSpec, plant_options_of, read_toml
from .grid import REFERENCE, Study, Variant, log_speeds


def controller_spec(options: dict[str, Any]) -> ControllerSpec:
    """A :class:`ControllerSpec` from a mapping (e.g. a TOML table); unknown options are an InputError."""
    names = {f.name for f in dataclasses.fields(ControllerSpec)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise InputError(f"unknown controller option(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}")
    if "name" not in options:
        raise InputError("a controller entry needs a name")
    try:
        # The TOML table's values as they come (ControllerSpec checks them).
        fields: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in options.items()}
        return ControllerSpec(**fields)
    except TypeError as exc:
        raise InputError(f"bad controller options {options!r}: {exc}") from None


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
    "grid",
    "profile",
    "latency_ticks",
    "loss_rate",
    "plant_options",
    "tires",
}

# Most runs a study file may ask for (its grid's product, checked before anything runs).
MAX_STUDY_RUNS = 1_000_000
_GRID_KEYS = {"seed", "vehicle", "controller"}


def _grid_axes(grid: Any) -> tuple[tuple[int, ...], list[tuple[str, list]], list[tuple[str, list]]]:
    """The ``[grid]`` table: seeds, vehicle-parameter axes and controller-field axes."""
    if not isinstance(grid, dict):
        raise InputError("grid must be a table, e.g. [grid] seed = [0, 1, 2]")
    extra = sorted(set(grid) - _GRID_KEYS)
    if extra:
        raise InputError(f"unknown grid key(s) {', '.join(extra)}; valid: {', '.join(sorted(_GRID_KEYS))}")
    seeds = tuple(_toml_list("grid.seed", grid.get("seed", [])))
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
            raise InputError(f"grid seed {s!r} must be an integer from 0 to 2**63 - 1")
    axes = []
    for part in ("vehicle", "controller"):
        table = grid.get(part, {})
        if not isinstance(table, dict):
            raise InputError(f"grid.{part} must be a table of NAME = [values]")
        found = []
        for name, values in table.items():
            values = _toml_list(f"grid.{part}.{name}", values)
            if not values:
                raise InputError(f"grid.{part}.{name} is empty")
            found.append((name, values))
        axes.append(found)
    return seeds, axes[0], axes[1]


def _product(axes: list[tuple[str, list]]) -> list[dict[str, Any]]:
    cells: list[dict[str, Any]] = [{}]
    for name, values in axes:
        cells = [{**c, name: v} for c in cells for v in values]
    return cells


def _cell_label(cell: dict[str, Any]) -> str:
    return " ".join(
        f"{k}={v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{k}={v}" for k, v in cell.items()
    )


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


def study_from_toml(path: str | Path, allow_modules: Collection[str] = ()) -> Study:
    """Load a user study.

    A study file is code where it names a ``module:callable`` controller: it may name one
    only of a module in ``allow_modules`` (``--allow-module``), checked before anything is
    imported (:func:`quartercar_mj.registry.check_file_controllers`).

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
        plant_options = { damper = { c_min_Nspm = 300, c_max_Nspm = 4000 } }  # optional
        [grid]                                    # optional: a Cartesian product of
        seed = [0, 1, 2, 3]                       #   road realizations,
        vehicle = { k_s_Npm = [15000, 20000] }    #   vehicle parameters (per vehicle)
        controller = { r = [0.1, 1.0, 10.0] }     #   and controller fields (per controller but passive)
        profile = "corrected"                     # optional: a reading profile's choices
                                                  # (options given here win over it; none:
                                                  # the controllers' own defaults)
        [[controllers]]
        name = "passive"
        [[controllers]]
        label = "lqr q=1e7"                       # defaults to the name
        plant_options = { damper = { c_min_Nspm = 300, c_max_Nspm = 4000 } }  # optional: this
                                                  #   variant's (over the study's)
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
    seeds, vehicle_axes, controller_axes = _grid_axes(data.get("grid", {}))
    if seeds and "seed" in data:
        raise InputError("give either seed or grid.seed, not both")
    names = _toml_list("vehicles", data["vehicles"])
    # The grid's size from its axes' lengths, before any cell, vehicle or controller is built.
    n_speeds = len(data["speeds_mps"]) if isinstance(data.get("speeds_mps"), list) else 1
    if isinstance(data.get("speeds"), dict) and isinstance(data["speeds"].get("n"), int):
        n_speeds = data["speeds"]["n"]
    n_ctrl = len(data["controllers"]) if isinstance(data["controllers"], list) else 1
    n_roads = len(data["roads"]) if isinstance(data["roads"], list) else 1
    n_vehicle_cells = math.prod(len(values) for _, values in vehicle_axes)
    n_controller_cells = math.prod(len(values) for _, values in controller_axes)
    n_tires = len(data["tires"]) if isinstance(data.get("tires"), list) else 1
    size = (
        len(names) * n_vehicle_cells * n_roads * n_speeds * max(len(seeds), 1) * n_tires * n_ctrl * n_controller_cells
    )
    if size > MAX_STUDY_RUNS:
        raise InputError(
            f"study file {str(p)!r} asks for {size:,} runs (vehicles x vehicle grid x roads x speeds x seeds x "
            f"tires x controllers x controller grid), more than {MAX_STUDY_RUNS:,}; split it"
        )
    vehicle_cells, controller_cells = _product(vehicle_axes), _product(controller_axes)
    # Vehicle parameters are floats: 15000 and 15000.0 are one vehicle (and one spec key).
    vehicle_cells = [
        {k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v for k, v in cell.items()}
        for cell in vehicle_cells
    ]
    vehicles = tuple(vehicle(str(v), **{**overrides, **cell}) for v in names for cell in vehicle_cells)
    if "speeds_mps" in data and "speeds" in data:
        raise InputError("give either speeds_mps or speeds, not both")
    if "speeds" in data:
        grid = data["speeds"]
        extra = sorted(set(grid) - {"min_mps", "max_mps", "n"}) if isinstance(grid, dict) else []
        if extra:
            raise InputError(f"unknown speeds key(s) {', '.join(extra)}; valid: min_mps, max_mps, n")
        try:
            lo, hi, n = grid["min_mps"], grid["max_mps"], grid["n"]  # types checked by log_speeds
        except (KeyError, TypeError):
            raise InputError("speeds must be a table { min_mps = ..., max_mps = ..., n = ... }") from None
        speeds = log_speeds(lo, hi, n)
    elif "speeds_mps" in data:
        speeds = tuple(_toml_list("speeds_mps", data["speeds_mps"]))
    else:
        raise InputError(f"study file {str(p)!r} lacks speeds_mps or speeds")
    if "profile" in data and not isinstance(data["profile"], str):
        raise InputError(f"profile={data['profile']!r} must be a profile name")
    # Without a profile a file takes the controllers' own defaults (ControllerSpec), not a reading's.
    prof = profile(data["profile"]) if "profile" in data else None
    variants = []
    for entry in _toml_list("controllers", data["controllers"]):
        if not isinstance(entry, dict):
            raise InputError(f"controller entry {entry!r} must be a table")
        entry = dict(entry)
        label = entry.pop("label", entry.get("name", ""))
        if not isinstance(label, str):
            raise InputError(f"controller label {label!r} must be a string")
        beyond = entry.pop("beyond_report", False)
        if not isinstance(beyond, bool):
            raise InputError(f"beyond_report={beyond!r} must be true or false")
        own = entry.pop("plant_options", None)
        options = None if own is None else _plant_options(own)
        for cell in controller_cells:
            if cell and entry.get("name") == "passive":  # the open-loop car has no fields to vary
                if cell is controller_cells[0]:
                    variants.append(
                        Variant(label, apply_controller(controller_spec(entry), prof, tuple(entry)), beyond, options)
                    )
                continue
            cell_label = f"{label} {_cell_label(cell)}" if cell else label
            variants.append(
                Variant(
                    cell_label,
                    apply_controller(controller_spec({**entry, **cell}), prof, (*entry, *cell)),
                    beyond,
                    options,
                )
            )
    ref_entry = data.get("reference", REFERENCE.name)
    if ref_entry is False:
        reference = None
    elif isinstance(ref_entry, str):
        reference = apply_controller(controller_spec({"name": ref_entry}), prof)
    elif isinstance(ref_entry, dict):
        reference = apply_controller(controller_spec(ref_entry), prof, tuple(ref_entry))
    else:
        raise InputError(f"reference {ref_entry!r} must be a controller name, a table or false")
    ctrl_names = [v.controller.name for v in variants] + ([reference.name] if reference is not None else [])
    check_file_controllers(ctrl_names, allow_modules, f"study file {str(p)!r}")
    keep = tuple(_keep_entry(k) for k in _toml_list("keep", data.get("keep", [])))
    for name in ("duration_s", "seed"):
        if name in data and (isinstance(data[name], bool) or not isinstance(data[name], (int, float))):
            raise InputError(f"{name}={data[name]!r} must be a number")
    rig_changes: tuple[tuple[str, Any], ...] = ()
    if "rig" in data:
        if not isinstance(data["rig"], dict):
            raise InputError("rig must be a table of RigSpec fields, e.g. rig = { guide_friction_N = 35.0 }")
        # Changes to each vehicle's default rig (rig_spec.configuration), not to RigSpec().
        rig_changes = tuple(sorted(data["rig"].items()))
    return Study(
        name=str(data["name"]),
        title=str(data.get("title", data["name"])),
        vehicles=vehicles,
        roads=tuple(
            apply_road(_road_spec(r), prof, tuple(r) if isinstance(r, dict) else ())
            for r in _toml_list("roads", data["roads"])
        ),
        speeds_mps=speeds,
        variants=tuple(variants),
        reference=reference,
        duration_s=float(data.get("duration_s", 12.0)),
        seed=data.get("seed", 0),
        keep=keep,
        plant=data.get("plant", "car"),
        rig_changes=rig_changes,
        rig_masses=data.get("rig_masses", "scaled"),
        seeds=seeds,
        latency_ticks=data.get("latency_ticks", 0),
        loss_rate=data.get("loss_rate", 0.0),
        plant_options=_plant_options(data.get("plant_options", {})),
        tires=tuple(_tires(data.get("tires", ["ideal"]))),
    )


def _tires(value: Any) -> list[str]:
    """``tires = ["ideal", "contact"]``: the tire models every (vehicle, road, speed) runs on."""
    tires = _toml_list("tires", value)
    for tire in tires:
        if not isinstance(tire, str):
            raise InputError(f"tire {tire!r} must be a tire model's name")
    return tires


def _plant_options(table: Any) -> PlantOptions:
    """``plant_options = { sensor_noise = { zdd_s_mps2 = 0.05 }, actuator_bandwidth_Hz = 20,
    damper = { c_min_Nspm = 300, c_max_Nspm = 4000, response_time_s = 0.01 } }``."""
    if not isinstance(table, dict):
        raise InputError("plant_options must be a table of PlantOptions fields")
    return plant_options_of(table)


__all__ = ["MAX_STUDY_RUNS", "controller_spec", "study_from_toml"]
