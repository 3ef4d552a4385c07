"""The rig's TOML files: rig files (:class:`~quartercar_mj.rig_spec.RigSpec` fields and a
``[validation]`` table, :func:`load_rig_toml`), size-rig test plans
(:func:`load_sizing_toml`), and the sized rig (:func:`rig_toml`) and a validated rig
(:func:`validation_toml`) written as rig files.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..registry import check_file_controllers
from ..rig_spec import RigSpec
from ..roads import ROAD_KINDS
from ..spec import RoadSpec, read_toml
from .plan import ValidationPlan
from .sizing import Sizing, SizingPlan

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


def load_rig_toml(
    path: str | Path, base: RigSpec | None = None, allow_modules: Collection[str] = ()
) -> tuple[RigSpec, dict[str, Any]]:
    """Read a rig file: :class:`RigSpec` fields at the top, a ``[validation]`` table.

    The fields it states replace ``base``'s (default ``RigSpec()``; the command line passes
    the vehicle's default configuration, :func:`quartercar_mj.rig_spec.configuration`). Its
    ``controllers`` may name a ``module:callable`` only of ``allow_modules``
    (:func:`quartercar_mj.registry.check_file_controllers`: the file would run that code).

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
    rig = (base if base is not None else RigSpec()).replace(**data)
    return rig, plan_table(plan, _PLAN_KEYS, "validation", str(p), allow_modules)


def plan_table(
    table: dict[str, Any], keys: set[str], what: str, path: str, allow_modules: Collection[str] = ()
) -> dict[str, Any]:
    """A plan table's fields: unknown keys refused, lists as tuples, roads as RoadSpec.

    Raises
    ------
    InputError
        An unknown key, a list key whose value is not a list, or a controller
        ``module:callable`` whose module is not in ``allow_modules``.
    """
    unknown = sorted(set(table) - keys)
    if unknown:
        raise InputError(f"unknown {what} key(s) {', '.join(unknown)} in {path!r}; valid: {', '.join(sorted(keys))}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key in ("vehicles", "controllers", "roads", "speeds_mps"):
            if not isinstance(value, list):
                raise InputError(f"{what} {key} in {path!r} must be a list")
            value = tuple(_road(r, path) for r in value) if key == "roads" else tuple(value)
            if key == "controllers":  # before anything imports them
                check_file_controllers(value, allow_modules, f"{what} file {path!r}")
        out[key] = value
    return out


def plan_from(fields: dict[str, Any], **overrides: Sequence | str | float | None) -> ValidationPlan:
    """A :class:`ValidationPlan` from a rig file's fields and command-line overrides (None: keep)."""
    merged = dict(fields)
    merged.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return ValidationPlan(**merged)
    except TypeError as exc:  # a value of the wrong type reaching a comparison
        raise InputError(f"invalid validation plan: {exc}") from None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} to TOML")


def _road_entry(road: RoadSpec) -> dict[str, Any]:
    default = RoadSpec(road.kind)
    return {
        f.name: getattr(road, f.name)
        for f in dataclasses.fields(RoadSpec)
        if f.name == "kind" or (getattr(road, f.name) != getattr(default, f.name) and getattr(road, f.name) is not None)
    }


def _rig_lines(rig: RigSpec) -> list[str]:
    """Every :class:`RigSpec` field as a TOML line."""
    return [f"{f.name} = {_toml_value(_rig_value(getattr(rig, f.name)))}" for f in dataclasses.fields(RigSpec)]


def _rig_value(value: Any) -> Any:
    return value if isinstance(value, str) else float(value)


# What a plan's None means, written as the value that does the same (TOML has no null):
# the controllers' own identification road (0.02 m, above which the plan never raises it)
# and fit (cutoff 0).
_NONE_AS = {"identification_noise_m": 0.02, "identification_cutoff": 0.0}


def validation_toml(rig: RigSpec, plan: ValidationPlan, header: str = "") -> str:
    """A rig and its validation plan as a rig file (``validate-rig --spec``, ``run
    --rig-spec``): every :class:`RigSpec` field and every :class:`ValidationPlan` field in
    ``[validation]``; :func:`load_rig_toml` and :func:`plan_from` read back the same rig
    and plan (a suspension travel left to the preset is omitted, so it stays the preset's)."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += _rig_lines(rig) + ["", "[validation]"]
    for f in dataclasses.fields(ValidationPlan):
        value = getattr(plan, f.name)
        if value is None:
            if f.name not in _NONE_AS:
                continue
            value = _NONE_AS[f.name]
        if f.name == "roads":
            value = [_road_entry(r) for r in value]
        elif f.name == "speeds_mps":
            value = [float(v) for v in value]
        elif isinstance(value, tuple):
            value = list(value)
        elif isinstance(value, (int, float)) and not isinstance(value, bool) and f.name != "seed":
            value = float(value)
        lines.append(f"{f.name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def rig_toml(s: Sizing) -> str:
    """The sized rig as a ``validate-rig --spec`` file: every :class:`RigSpec` field and a
    ``[validation]`` table with the plan's runs and its least demanding drives."""
    lines = [
        "# Rig specification sized by `quartercar size-rig` for the plan below, margin "
        f"{s.plan.margin:g} (SIZING.md has the worst case behind every number).",
    ]
    lines += _rig_lines(s.rig)
    lines += ["", "[validation]"]
    if s.plan.controllers:
        lines.append(f"controllers = {_toml_value(list(s.plan.controllers))}")
    lines += [
        f"roads = {_toml_value([_road_entry(r) for r in s.plan.roads])}",
        f"speeds_mps = {_toml_value([float(v) for v in s.plan.speeds_mps])}",
        f"masses = {_toml_value(s.plan.masses)}",
        f"duration_s = {_toml_value(float(s.plan.duration_s))}",
        f"seed = {s.plan.seed}",
        f"drive_tolerance = {_toml_value(float(s.plan.drive_tolerance))}",
        f"sine_drive_tolerance = {_toml_value(float(s.plan.sine_drive_tolerance))}",
        'drive_mode = "least-demanding"',
    ]
    if s.plan.suspension_travel_m is not None:
        lines.append(f"suspension_travel_m = {_toml_value(float(s.plan.suspension_travel_m))}")
    for name in ("identification_noise_m", "identification_cutoff"):
        value = getattr(s.plan, name)
        if value is not None:
            lines.append(f"{name} = {_toml_value(float(value))}")
    return "\n".join(lines) + "\n"


_SIZING_KEYS = {f.name for f in dataclasses.fields(SizingPlan)}


def load_sizing_toml(path: str | Path, allow_modules: Collection[str] = ()) -> dict[str, Any]:
    """Read a test plan file: :class:`SizingPlan` fields (roads as names or tables).

    Example::

        vehicles = ["light"]
        controllers = ["passive", "lqr-preview"]
        roads = ["curb", { kind = "sine", sine_amplitude_m = 0.01 }]
        speeds_mps = [10.0]
        margin = 0.25

    Raises
    ------
    InputError
        Missing or malformed file, unknown keys, bad values.
    """
    p = Path(path)
    return plan_table(read_toml(p, "test plan"), _SIZING_KEYS, "test plan", str(p), allow_modules)


def sizing_plan_from(fields: dict[str, Any], **overrides: Sequence | str | float | None) -> SizingPlan:
    """A :class:`SizingPlan` from a plan file's fields and command-line overrides (None: keep)."""
    merged = dict(fields)
    merged.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return SizingPlan(**merged)
    except TypeError as exc:
        raise InputError(f"invalid sizing plan: {exc}") from None


__all__ = [
    "load_rig_toml",
    "load_sizing_toml",
    "plan_from",
    "plan_table",
    "rig_toml",
    "sizing_plan_from",
    "validation_toml",
]
