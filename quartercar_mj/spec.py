"""Declarative run specifications: everything that determines a run's numbers."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .choices import MASS_MODES, PLANT_KINDS, TIRE_KINDS, TIRE_SIDES, PlantKind, TireSide
from .controllers.base import ID_DISTURBANCES, OBSERVED
from .errors import InputError
from .inputs import MAX_CSV_BYTES, MAX_MJCF_BYTES, MAX_TOML_BYTES, check_input_file, read_text_input
from .integrity import sha256_of
from .link import check_link
from .params import Vehicle, stated_stroke_default_m
from .rig_spec import RigSpec, configuration, mass_scale
from .roads import ROAD_KINDS, Road, make_road


@dataclass(frozen=True)
class RoadSpec:
    """Which road to drive: a named profile plus its options.

    Attributes
    ----------
    kind : {"sine", "curb", "perryman3", "csv"}
    iso_class : str
        ISO 8608 class of the ``perryman3`` stand-in.
    csv_path : str, optional
        Profile file for ``csv``.
    sine_wavelength_m, sine_amplitude_m : float
        Wavelength [m] and half-amplitude [m] of ``sine`` (report: 1 m, 0.20 m).
    highpass_m : float, optional
        ``perryman3`` only: the stand-in detrended by a zero-phase second-order Butterworth
        high-pass at this wavelength [m] (Army course profiles: 60 ft = 18.288 m). Left out
        of the spec's key when None.
    """

    kind: str = "curb"
    iso_class: str = "D"
    csv_path: str | None = None
    sine_wavelength_m: float = 1.0
    sine_amplitude_m: float = 0.20
    highpass_m: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ROAD_KINDS:
            raise InputError(f"unknown road {self.kind!r}; choose from {', '.join(ROAD_KINDS)}")
        if not isinstance(self.iso_class, str):
            raise InputError(f"iso_class={self.iso_class!r} must be a string, e.g. 'D'")
        for name in ("sine_wavelength_m", "sine_amplitude_m"):
            _check_number(name, getattr(self, name), low=0.0, strict=True)
        if self.csv_path is not None and not isinstance(self.csv_path, (str, PathLike)):
            raise InputError(f"csv_path={self.csv_path!r} must be a path")
        if self.csv_path is not None and self.kind != "csv":
            # It would be ignored, yet change the spec's key.
            raise InputError(f"csv_path={str(self.csv_path)!r} is only for road kind 'csv', not {self.kind!r}")
        if self.highpass_m is not None:
            _check_number("road highpass_m", self.highpass_m, low=0.0, strict=True)
            if self.kind != "perryman3":
                raise InputError(f"highpass_m is an option of road 'perryman3', not {self.kind!r}")

    def build(self, seed: int) -> Road:
        """The road object, seeded with the run's seed."""
        return make_road(
            self.kind,
            seed=seed,
            csv_path=self.csv_path,
            iso_class=self.iso_class,
            sine_wavelength_m=self.sine_wavelength_m,
            sine_amplitude_m=self.sine_amplitude_m,
            highpass_m=self.highpass_m,
        )


StateConvention = Literal["absolute", "relative"]
STATE_CONVENTIONS: tuple[str, ...] = ("absolute", "relative")
# Fit of the rank-deficient identification (controllers.sysid.fit_arx).
IdFit = Literal["pinv", "scaled"]
ID_FITS: tuple[str, ...] = ("pinv", "scaled")
IdDisturbance = Literal["sine", "white", "multisine", "none", "operating"]
# What GPC senses of the wheel: its height z_u (the report) or the tire deflection z_u - z_r.
GpcTireSensor = Literal["height", "deflection"]
GPC_TIRE_SENSORS: tuple[GpcTireSensor, ...] = ("height", "deflection")


def read_toml(path: str | PathLike, what: str) -> dict[str, Any]:
    """Parse a TOML file of the user's (``what`` names it in messages, e.g. ``"study file"``).

    Raises
    ------
    InputError
        Missing, not a regular file, larger than :data:`~quartercar_mj.inputs.MAX_TOML_BYTES`,
        unreadable, nested too deeply or malformed.
    """
    import tomllib

    p = Path(path)
    text = read_text_input(p, what, MAX_TOML_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what} {str(p)!r} is not valid TOML: {exc}") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise InputError(f"{what} {str(p)!r} is nested too deeply") from None


def _check_number(name: str, value: Any, *, low: float, strict: bool) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or (value <= low if strict else value < low)
    ):
        raise InputError(f"{name}={value!r} must be a finite number {'>' if strict else '>='} {low:g}")


# Upper bounds on sizes, so that a typo gives an error rather than hours of stepping or
# an out-of-memory failure: the GPC design factors (3 s) x (3 s) matrices and its fit
# a (id_samples) x (4 p) regressor; a run keeps every physics step's road height.
MAX_CONTROLLER_SIZE = {"preview_samples": 10_000, "arx_order": 100, "horizon": 1_000, "id_samples": 1_000_000}
MAX_PHYSICS_STEPS = 100_000_000  # 28 h simulated at 1 kHz, about 15 min of stepping
MAX_SPEED_MPS = 1000.0  # about Mach 3: a road's distance and a recording's speed axis stay finite
# Speeds of one grid (a study, a validation, a sizing plan, a tire comparison).
MAX_GRID_SPEEDS = 10_000
# Total physics steps of one command's runs (a study with each grid point's passive and
# reference runs, a validation's car and rig runs, a comparison's): about a day of
# stepping on one core.
MAX_TOTAL_PHYSICS_STEPS = 10_000_000_000
# h / tau below which RK4's step factor of a first-order lag lies in (0, 1) (RunSpec._check_actuation_step).
RK4_FILTER_STEP_LIMIT = 2.78
# Seeds seed NumPy's generators and are stored as int64 (results.parquet).
MAX_SEED = 2**63 - 1


def check_work(what: str, runs: int, duration_s: float, physics_dt_s: float, n_speeds: int) -> None:
    """Refuse a grid of more than :data:`MAX_GRID_SPEEDS` speeds or more than
    :data:`MAX_TOTAL_PHYSICS_STEPS` physics steps in all, before any run.

    Parameters
    ----------
    what : str
        The grid, for the message (``"study 'x'"``, ``"the validation plan"``).
    runs : int
        Runs the grid makes (at least).
    duration_s, physics_dt_s : float
        Each run's length and MuJoCo step [s].
    n_speeds : int
        Speeds of the grid.

    Raises
    ------
    InputError
        Too many speeds or steps.
    """
    if n_speeds > MAX_GRID_SPEEDS:
        raise InputError(f"{what} has {n_speeds} speeds, above the limit {MAX_GRID_SPEEDS}")
    per_run = duration_s / physics_dt_s
    steps = runs * per_run
    if steps > MAX_TOTAL_PHYSICS_STEPS:
        raise InputError(
            f"{what}: {runs} runs of {per_run:.3g} physics steps are {steps:.3g} steps, "
            f"above the limit {MAX_TOTAL_PHYSICS_STEPS:.0e}; shorten the runs or split the grid"
        )


def _check_int(name: str, value: Any, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise InputError(f"{name}={value!r} must be an integer >= {low}")
    if high is not None and value > high:
        raise InputError(f"{name}={value!r} exceeds the limit {high}")


def _check_params(params: Any) -> tuple[tuple[str, float | str], ...]:
    """Normalize a user controller's parameters to sorted ``(name, value)`` pairs."""
    if isinstance(params, Mapping):
        items = list(params.items())
    else:
        try:
            items = [tuple(p) for p in params]
        except TypeError:
            raise InputError(f"controller params={params!r} must be a table of NAME = VALUE") from None
    out = {}
    for item in items:
        if len(item) != 2:
            raise InputError(f"controller parameter {item!r} must be a (name, value) pair")
        name, value = item
        if not isinstance(name, str) or not name.isidentifier():
            raise InputError(f"controller parameter name {name!r} must be a Python identifier")
        if name in out:
            raise InputError(f"controller parameter {name!r} is given twice")
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise InputError(f"controller parameter {name}={value!r} must be a number or a string")
        if isinstance(value, (int, float)):
            _check_number(f"controller parameter {name}", value, low=-math.inf, strict=False)
            value = float(value)
        out[name] = value
    return tuple(sorted(out.items()))


@dataclass(frozen=True)
class ControllerSpec:
    """Which controller and its options; ``quartercar_mj.registry`` builds it.

    Defaults are the report's tables 3-4; options a controller does not use are ignored
    (e.g. ``arx_order`` for LQR).

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"passive"``, ``"lqr"``, ``"gpc-explicit"``.
    q : float, optional
        Output/state weight scale; ``None`` is the table value for the vehicle (LQR:
        1e8 light, 1e12 heavy; GPC: 1e5 light, 5e9 heavy).
    q_diag : tuple of float, optional
        Pattern of the diagonal weight ``Q = q * diag(q_diag)``; ``None`` is the table's
        (LQR ``(1, 0, 1, 1)`` on the state, GPC ``(1, 1, 1)`` on ``[z_s, z_u, zdd_s]``).
    r : float
        Force weight ``R`` [1/N^2] (tables: 1).
    preview_samples : int
        Future road samples at the control rate for ``lqr-preview`` and ``gpc-preview``
        (table: 20).
    state_convention : {"absolute", "relative"}
        LQR state: ``absolute`` ``[z_s, zd_s, z_u, zd_u]`` (the report's) or ``relative``
        ``[z_s - z_u, zd_s, z_u - z_r, zd_u]`` (what a vehicle can measure).
    arx_order : int
        ARX / observer-Markov order ``p`` of the GPC identification (table: 6).
    horizon : int
        GPC prediction and control horizon [control ticks].
    id_samples : int
        Samples of the identification run (table: 400).
    id_excitation_N : float, optional
        Standard deviation [N] of the band-limited white-noise actuator excitation;
        ``None`` is 10 % of the vehicle's actuator limit.
    id_disturbance : {"sine", "white", "multisine", "none", "operating"}, optional
        Road during identification; ``None`` is the table's (implicit: 10 Hz sine,
        explicit and preview: white noise). ``multisine`` is the report's 1, 5, 7, 11,
        17 Hz composite.
    id_frequency_Hz : float
        Frequency of the ``sine`` identification road [Hz] (table: 10).
    id_amplitude_m : float
        Amplitude [m] of the identification road (sine amplitude; white-noise standard
        deviation; each multisine component gets ``amplitude / 5``).
    reidentify_at_s : tuple of float
        Times [s] of the main run at which the implicit GPC starts a closed-loop
        re-identification (report figure 17); empty for none.
    params : tuple of (str, float or str)
        Keyword parameters of a user's controller (``module:callable`` or an entry point,
        see :mod:`quartercar_mj.registry`), sorted by name; the built-in controllers take
        none. A mapping is accepted.
    id_fit : {"pinv", "scaled"}
        Fit of the rank-deficient identification data: the plain pseudo-inverse (the
        report's) or the column-scaled minimum-norm solution. Left out of the key at "pinv".
    id_cutoff : float
        Resolution of the identification data (:func:`controllers.sysid.fit_arx`): the
        directions of the column-scaled data matrix below this fraction of its largest
        singular value are not fitted. 0 (default, the report's fit): every direction;
        left out of the key at 0. A test rig's identification sets it
        (:data:`quartercar_mj.rig.plan.RIG_ID_CUTOFF`).
    gpc_tire_sensor : {"height", "deflection"}
        GPC's second sensor (and objective output): the wheel height ``z_u`` (default, the
        report's three sensors) or the tire deflection ``z_u - z_r``, which carries no offset
        from the start height on a curb (the cause section 6.1 gives for GPC implicit's curb
        result). Left out of the key at "height".

    ``id_disturbance="operating"`` identifies on a sine at the run's own road frequency
    (speed / sine wavelength; the sine road only).
    """

    name: str = "passive"
    q: float | None = None
    q_diag: tuple[float, ...] | None = None
    r: float = 1.0
    preview_samples: int = 20
    state_convention: StateConvention = "absolute"
    arx_order: int = 6
    horizon: int = 20
    id_samples: int = 400
    id_excitation_N: float | None = None
    id_disturbance: IdDisturbance | None = None
    id_frequency_Hz: float = 10.0
    id_amplitude_m: float = 0.02
    reidentify_at_s: tuple[float, ...] = ()
    params: tuple[tuple[str, float | str], ...] = ()
    id_fit: IdFit = "pinv"
    id_cutoff: float = 0.0
    gpc_tire_sensor: GpcTireSensor = "height"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"controller name {self.name!r} must be a non-empty string")
        object.__setattr__(self, "params", _check_params(self.params))
        if self.q is not None:
            _check_number("q", self.q, low=0.0, strict=True)
        if self.q_diag is not None:
            if isinstance(self.q_diag, (str, bytes)) or not hasattr(self.q_diag, "__iter__"):
                raise InputError(f"q_diag={self.q_diag!r} must be a sequence of weights, e.g. (1, 0, 1, 1)")
            object.__setattr__(self, "q_diag", tuple(self.q_diag))
            for value in self.q_diag:
                _check_number("q_diag entry", value, low=0.0, strict=False)
            if not any(self.q_diag):
                raise InputError(f"q_diag={self.q_diag!r} must have a positive entry")
        _check_number("r", self.r, low=0.0, strict=True)
        _check_int("preview_samples", self.preview_samples, 0, MAX_CONTROLLER_SIZE["preview_samples"])
        if self.gpc_tire_sensor not in GPC_TIRE_SENSORS:
            raise InputError(
                f"unknown gpc_tire_sensor {self.gpc_tire_sensor!r}; choose from {', '.join(GPC_TIRE_SENSORS)}"
            )
        if self.state_convention not in STATE_CONVENTIONS:
            raise InputError(
                f"unknown state_convention {self.state_convention!r}; choose from {', '.join(STATE_CONVENTIONS)}"
            )
        _check_int("arx_order", self.arx_order, 1, MAX_CONTROLLER_SIZE["arx_order"])
        _check_int("horizon", self.horizon, 1, MAX_CONTROLLER_SIZE["horizon"])
        _check_int("id_samples", self.id_samples, 1, MAX_CONTROLLER_SIZE["id_samples"])
        if self.id_excitation_N is not None:
            _check_number("id_excitation_N", self.id_excitation_N, low=0.0, strict=True)
        if self.id_disturbance is not None and self.id_disturbance not in ID_DISTURBANCES:
            raise InputError(
                f"unknown id_disturbance {self.id_disturbance!r}; choose from {', '.join(ID_DISTURBANCES)}"
            )
        _check_number("id_frequency_Hz", self.id_frequency_Hz, low=0.0, strict=True)
        if self.id_fit not in ID_FITS:
            raise InputError(f"unknown id_fit {self.id_fit!r}; choose from {', '.join(ID_FITS)}")
        _check_number("id_amplitude_m", self.id_amplitude_m, low=0.0, strict=False)
        _check_number("id_cutoff", self.id_cutoff, low=0.0, strict=False)
        if self.id_cutoff >= 1:
            raise InputError(f"id_cutoff={self.id_cutoff!r} must be below 1 (a fraction of the largest singular value)")
        times = self.reidentify_at_s
        if isinstance(times, (int, float)) and not isinstance(times, bool):
            times = (times,)  # one re-identification time given as a bare number
        try:
            object.__setattr__(self, "reidentify_at_s", tuple(times))
        except TypeError:
            raise InputError(f"reidentify_at_s={times!r} must be a sequence of times [s]") from None
        for value in self.reidentify_at_s:
            _check_number("reidentify_at_s entry", value, low=0.0, strict=False)


# Observation fields a sensor model may perturb (controllers.base.OBSERVED).
SENSOR_FIELDS: tuple[str, ...] = OBSERVED


def _check_sensor_table(what: str, table: Any, *, low: float) -> tuple[tuple[str, float], ...]:
    """Normalize ``{field: value}`` of the sensor model to sorted pairs (fields of the observation)."""
    items = table.items() if isinstance(table, Mapping) else table
    out: dict[str, float] = {}
    try:
        pairs = [tuple(p) for p in items]
    except TypeError:
        raise InputError(f"{what}={table!r} must be a table of FIELD = VALUE") from None
    for pair in pairs:
        if len(pair) != 2:
            raise InputError(f"{what} entry {pair!r} must be a (field, value) pair")
        name, value = pair
        if name not in SENSOR_FIELDS:
            raise InputError(f"{what}: unknown observation field {name!r}; choose from {', '.join(SENSOR_FIELDS)}")
        if name in out:
            raise InputError(f"{what}: {name!r} is given twice")
        _check_number(f"{what} {name}", value, low=low, strict=False)
        out[name] = float(value)
    return tuple(sorted(out.items()))


@dataclass(frozen=True)
class SemiActiveDamper:
    """A continuously variable damper in place of the force actuator.

    It is the car's damper: it replaces the vehicle's passive damper ``c_s_Nspm`` on the
    suspension (the spring stays), and delivers ``F = -c v`` at the suspension velocity ``v = zd_s - zd_u``
    with ``c`` between the two bounds: never a positive power ``F v``. Each tick the
    controller's force ``u`` asks for ``c* = -u / v`` clipped to ``[c_min, c_max]`` (the
    clipped-optimal rule: the desired force clipped to what the damper can deliver at the
    current relative velocity); ``c`` follows ``c*`` as a first-order lag of
    ``response_time_s`` (the valve's).

    Attributes
    ----------
    c_min_Nspm, c_max_Nspm : float
        Damping range [N s/m], ``0 <= c_min <= c_max``, ``c_max > 0``.
    response_time_s : float
        Time constant of the damping's lag [s] (0: immediate).
    """

    c_min_Nspm: float
    c_max_Nspm: float
    response_time_s: float = 0.0

    def __post_init__(self) -> None:
        _check_number("damper c_min_Nspm", self.c_min_Nspm, low=0.0, strict=False)
        _check_number("damper c_max_Nspm", self.c_max_Nspm, low=0.0, strict=True)
        if self.c_max_Nspm < self.c_min_Nspm:
            raise InputError(
                f"damper range inverted: c_max_Nspm={self.c_max_Nspm:g} is below c_min_Nspm={self.c_min_Nspm:g}"
            )
        _check_number("damper response_time_s", self.response_time_s, low=0.0, strict=False)


@dataclass(frozen=True)
class PlantOptions:
    """What a real car adds to the model between the controller and the physics.

    Attributes
    ----------
    sensor_noise : tuple of (str, float)
        Standard deviation of white Gaussian noise per observation field (in its unit, e.g.
        ``zdd_s_mps2`` [m/s^2]), drawn every tick from the run's seed. It enters only the
        :class:`~quartercar_mj.controllers.Observation` the controller sees; the trajectory
        keeps the true values. A mapping is accepted.
    sensor_bias : tuple of (str, float)
        A constant offset per observation field, likewise only in the controller's view.
    actuator_bandwidth_Hz : float, optional
        The force actuator as a first-order lag of this corner frequency [Hz]
        (time constant ``1 / (2 pi f)``): MuJoCo's exact filter dynamics on the actuator.
    damper : SemiActiveDamper, optional
        The semi-active damper instead of the force actuator.
    """

    sensor_noise: tuple[tuple[str, float], ...] = ()
    sensor_bias: tuple[tuple[str, float], ...] = ()
    actuator_bandwidth_Hz: float | None = None
    damper: SemiActiveDamper | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensor_noise", _check_sensor_table("sensor_noise", self.sensor_noise, low=0.0))
        object.__setattr__(self, "sensor_bias", _check_sensor_table("sensor_bias", self.sensor_bias, low=-math.inf))
        if self.actuator_bandwidth_Hz is not None:
            _check_number("actuator_bandwidth_Hz", self.actuator_bandwidth_Hz, low=0.0, strict=True)
        if isinstance(self.damper, Mapping):
            known = [f.name for f in dataclasses.fields(SemiActiveDamper)]
            if set(self.damper) - set(known) or not {"c_min_Nspm", "c_max_Nspm"} <= set(self.damper):
                raise InputError(
                    f"damper {dict(self.damper)!r} must give c_min_Nspm, c_max_Nspm and optionally response_time_s"
                )
            object.__setattr__(self, "damper", SemiActiveDamper(**self.damper))
        elif self.damper is not None and not isinstance(self.damper, SemiActiveDamper):
            raise InputError(f"damper={self.damper!r} must be a SemiActiveDamper")
        if self.damper is not None and self.actuator_bandwidth_Hz is not None:
            raise InputError("actuator_bandwidth_Hz is the force actuator's; the damper has its response_time_s")

    @property
    def observes_truth(self) -> bool:
        """Whether the controller sees the sensors as they are (no noise, no bias)."""
        return not (any(v for _, v in self.sensor_noise) or any(v for _, v in self.sensor_bias))

    @property
    def is_default(self) -> bool:
        return self == PlantOptions()


def plant_options_of(table: Mapping[str, Any]) -> PlantOptions:
    """:class:`PlantOptions` of a table of its fields (a study file's, a mapping in Python).

    Raises
    ------
    InputError
        An unknown field or a bad value.
    """
    fields = [f.name for f in dataclasses.fields(PlantOptions)]
    unknown = sorted(str(k) for k in set(table) - set(fields))
    if unknown:
        raise InputError(f"unknown plant_options key(s) {', '.join(unknown)}; valid: {', '.join(fields)}")
    return PlantOptions(**table)


def represent_controller(ctrl: ControllerSpec, veh: Vehicle, rig: RigSpec, masses: str = "scaled") -> ControllerSpec:
    """The controller spec that applies the same law on the rig as on the vehicle.

    Under the ``scaled`` representation the rig's forces are ``s`` times the vehicle's for
    the same motion, so a weight ``R`` on the force squared becomes ``R / s^2``: LQR and
    GPC then command ``s`` times the vehicle's force (state and output weights are
    unchanged); an explicit ``id_excitation_N`` is scaled by ``s``. ``vehicle`` and
    ``s = 1`` return ``ctrl`` itself.

    Parameters
    ----------
    ctrl : ControllerSpec
        The controller as specified for the vehicle (``r`` in 1 / N^2 of its objective).
    veh : Vehicle
        The vehicle itself, before the rig represents it.
    rig : RigSpec
        Its carriage limit [kg] sets the scale ``s`` (:func:`~quartercar_mj.rig_spec.mass_scale`).
    masses : {"scaled", "vehicle"}
        How the rig carries the vehicle (:func:`~quartercar_mj.rig_spec.represent`).

    Returns
    -------
    ControllerSpec
        ``r / s^2`` and ``s * id_excitation_N`` [N]; everything else unchanged.
    """
    if masses not in MASS_MODES:
        raise InputError(f"unknown rig mass representation {masses!r}; choose from {', '.join(MASS_MODES)}")
    s = mass_scale(veh, rig) if masses == "scaled" else 1.0
    if s == 1.0:
        return ctrl
    # An explicit identification excitation is a force too (the default is a fraction of
    # the actuator limit, which represent() already scales).
    excitation = None if ctrl.id_excitation_N is None else s * ctrl.id_excitation_N
    return dataclasses.replace(ctrl, r=ctrl.r / (s * s), id_excitation_N=excitation)


# How the stepping loop gives the road to a physics step (quartercar_mj.loop), part of
# every run's key: runs stored under an earlier timing (the road height at each step's
# start) are not taken for runs under this one.
ROAD_TIMING = "step-mean-line"
# Default MuJoCo step per plant [s]. The idealized car (RK4, its road slide moved along
# each step's parabola) keeps chassis and hub height and chassis acceleration within 3e-4
# of their peaks against the continuous-time model at 2.5 ms, on every road up to 40 m/s;
# where the run allows it (ideal_physics_dt_s) it steps 5 ms. The contact tires' stiff
# contacts and the rig's 50 Hz shaker servo (its fastest mode times the step must stay
# below 0.5) keep 1 ms.
DEFAULT_PHYSICS_DT_S: dict[str, float] = {"ideal": 2.5e-3, "contact": 1e-3, "contact-envelope": 1e-3, "rig": 1e-3}


# The idealized car's coarse step [s] and where it keeps the 1e-3 bound, measured against
# the continuous-time model (tests/test_continuous_time.py, docs/decisions.md#physics-step):
# the passive car's fastest mode |lambda| times the step (light 0.39, heavy 0.35), a sine's
# frequency v / wavelength, Perryman 3 up to the speed measured. The curb is level between
# its jumps, which the loop places at their true times.
IDEAL_COARSE_DT_S = 5e-3
COARSE_MODE_LIMIT = 0.4
COARSE_SINE_HZ = 10.0
COARSE_PERRYMAN_MPS = 40.0


def ideal_physics_dt_s(vehicle: Vehicle, road: RoadSpec, speed_mps: float, control_dt_s: float) -> float:
    """The idealized car's default physics step [s] for a run: 5 ms where it keeps chassis
    and hub height and chassis acceleration within 1e-3 of their peaks against the
    continuous-time model (the curb; Perryman 3 up to 40 m/s; a sine up to 10 Hz; a car
    whose fastest mode is at most 0.4 rad per step) and divides the control period,
    otherwise 2.5 ms (a road CSV, whose content is the user's, among them)."""
    fine = DEFAULT_PHYSICS_DT_S["ideal"]
    h = IDEAL_COARSE_DT_S
    try:
        speed, ratio = float(speed_mps), float(control_dt_s) / h
        if road.kind == "curb":
            smooth = True
        elif road.kind == "perryman3":
            smooth = speed <= COARSE_PERRYMAN_MPS
        elif road.kind == "sine":
            smooth = speed / float(road.sine_wavelength_m) <= COARSE_SINE_HZ
        else:
            smooth = False
        fits = math.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio
    except (TypeError, ValueError, ZeroDivisionError):
        return fine  # RunSpec reports the bad number
    if not (smooth and fits):
        return fine
    try:
        fast = vehicle.fastest_mode_radps()
    except (InputError, np.linalg.LinAlgError, ValueError):
        return fine
    return h if fast * h <= COARSE_MODE_LIMIT else fine


# Leaves that dataclasses.asdict would deep-copy to themselves.
_ATOMS = (str, int, float, bool, type(None))


# Field names of each dataclass _plain has met (None: the type is no dataclass instance's).
_FIELD_NAMES: dict[type, tuple[str, ...] | None] = {}


def _field_names(value: Any) -> tuple[str, ...] | None:
    cls = type(value)
    try:
        return _FIELD_NAMES[cls]
    except KeyError:
        names = (
            tuple(f.name for f in dataclasses.fields(value))
            if dataclasses.is_dataclass(value) and not isinstance(value, type)
            else None
        )
        _FIELD_NAMES[cls] = names
        return names


def _plain(value: Any) -> Any:
    """:func:`dataclasses.asdict` of a spec, the same dict, without its generic machinery
    (a study computes tens of thousands of keys; asdict was most of their cost, and
    ``dataclasses.fields`` is looked up once per class)."""
    if isinstance(value, _ATOMS):
        return value
    names = _field_names(value)
    if names is not None:
        return {name: _plain(getattr(value, name)) for name in names}
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(_plain(v) for v in value)
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {_plain(k): _plain(v) for k, v in value.items()}
    return copy.deepcopy(value)


def digest(*parts: Any) -> str:
    """Hex SHA-256 of plain values and (nested) dataclasses: the key of a result that is
    more than one run (a comparison, a validation, a study), as :meth:`RunSpec.key` is a run's."""
    blob = json.dumps([_plain(p) for p in parts], sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One run: vehicle, road, speed, controller, tire model, timing, seed.

    Attributes
    ----------
    vehicle : Vehicle
    road : RoadSpec
    speed_mps : float
        Constant forward speed [m/s].
    controller : ControllerSpec
    tire : {"ideal", "contact", "contact-envelope"}
        Tire model (``ideal``: the report's point follower; ``contact``: a rigid wheel
        rolling over road geometry on a tire spring; ``contact-envelope``: a radial-spring
        tire that envelopes road features; see :mod:`quartercar_mj.plants.contact`).
    duration_s : float
        Run length [s] (report: 12 s).
    seed : int
        Seed of every random element (random road, excitation).
    control_dt_s : float
        Control and measurement period [s] (report: 0.01 s).
    physics_dt_s : float, optional
        MuJoCo step [s]; must divide ``control_dt_s`` into an integer number of substeps.
        ``None`` (the default) is the plant's :data:`DEFAULT_PHYSICS_DT_S` (on the idealized
        car :func:`ideal_physics_dt_s` of the vehicle, road and speed), filled in here,
        so the spec (and its key) always holds the number.
    mjcf_path : str, optional
        Alternative MJCF scene for the model.
    plant : {"car", "rig"}
        ``rig``: the 2-DOF test rig (:mod:`quartercar_mj.plants.rig`) carrying ``vehicle`` as
        given (map a vehicle onto it with :func:`quartercar_mj.rig_spec.represent`); needs
        ``tire="ideal"``.
    rig : RigSpec, optional
        The rig's specification for ``plant="rig"`` (default: the vehicle's default
        configuration, :func:`quartercar_mj.rig_spec.configuration` of its name, the rig
        ``validate-rig`` validates).
    bump_stop : bool
        Give the idealized car (``plant="car"``, ``tire="ideal"``) an end stop at
        ``vehicle.suspension_stroke_m``: a stiff tendon-range limit on the suspension
        (:func:`quartercar_mj.plants.ideal.build_ideal`). Off by default, as in the report
        (whose car has no stated stroke) and its reproduction.
    tire_spring : {"bilateral", "unilateral"}
        The idealized car's tire spring (``plant="car"``, ``tire="ideal"``): ``bilateral``
        (default, the report's) pulls the hub down where the tire load would go negative;
        ``unilateral`` leaves the road there (tire load 0 while airborne; needs
        ``vehicle.c_u_Nspm = 0``, as both presets). The rig's tire is
        :attr:`RigSpec.tire <quartercar_mj.rig_spec.RigSpec.tire>`.
    latency_ticks : int
        Injected latency between the controller and the actuator [control ticks]
        (:mod:`quartercar_mj.link`; 0, the default: none).
    loss_rate : float
        Probability in [0, 1) that a tick's command is lost and the last force held,
        drawn from ``seed`` (:mod:`quartercar_mj.link`; 0, the default: none).
    plant_options : PlantOptions
        Sensor noise and bias, actuator bandwidth, the semi-active damper (the idealized car
        and the rig; a mapping of its fields is accepted). Left out of the key at its default.
    """

    vehicle: Vehicle
    road: RoadSpec = field(default_factory=RoadSpec)
    speed_mps: float = 10.0
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    tire: str = "ideal"
    duration_s: float = 12.0
    seed: int = 0
    control_dt_s: float = 0.01
    physics_dt_s: float | None = None
    mjcf_path: str | None = None
    plant: PlantKind = "car"
    rig: RigSpec | None = None
    bump_stop: bool = False
    tire_spring: TireSide = "bilateral"
    latency_ticks: int = 0
    loss_rate: float = 0.0
    plant_options: PlantOptions = field(default_factory=PlantOptions)

    def __post_init__(self) -> None:
        check_link(self.latency_ticks, self.loss_rate)
        object.__setattr__(self, "loss_rate", float(self.loss_rate))
        if isinstance(self.plant_options, Mapping):
            object.__setattr__(self, "plant_options", plant_options_of(self.plant_options))
        if not isinstance(self.plant_options, PlantOptions):
            raise InputError(f"plant_options={self.plant_options!r} must be a PlantOptions")
        if not self.plant_options.is_default and self.tire != "ideal":
            raise InputError(
                "sensor noise, actuator bandwidth and the semi-active damper are options of the idealized car "
                "and the rig (tire='ideal')"
            )
        if self.tire_spring not in TIRE_SIDES:
            raise InputError(f"unknown tire_spring {self.tire_spring!r}; choose from {', '.join(TIRE_SIDES)}")
        if self.tire_spring != "bilateral" and (self.plant != "car" or self.tire != "ideal"):
            raise InputError(
                "tire_spring is an option of the idealized car (plant='car', tire='ideal'); "
                "the rig's tire is its rig file's tire = \"unilateral\" (RigSpec.tire)"
            )
        if not isinstance(self.bump_stop, bool):
            raise InputError(f"bump_stop={self.bump_stop!r} must be true or false")
        if self.bump_stop and (self.plant != "car" or self.tire != "ideal"):
            raise InputError(
                "bump_stop is an option of the idealized car (plant='car', tire='ideal'); the rig has its own end stops"
            )
        if self.plant not in PLANT_KINDS:
            raise InputError(f"unknown plant {self.plant!r}; choose from {', '.join(PLANT_KINDS)}")
        if self.plant == "rig":
            if self.rig is None:
                object.__setattr__(self, "rig", configuration(self.vehicle.name))
            elif not isinstance(self.rig, RigSpec):
                raise InputError(f"rig={self.rig!r} must be a RigSpec")
            if self.tire != "ideal":
                raise InputError(
                    f"the test rig carries a tire spring on a shaker: tire={self.tire!r} needs plant='car'"
                )
        elif self.rig is not None:
            raise InputError("rig is an option of plant='rig'")
        for name, kind in (("vehicle", Vehicle), ("road", RoadSpec), ("controller", ControllerSpec)):
            if not isinstance(getattr(self, name), kind):
                raise InputError(f"{name}={getattr(self, name)!r} must be a {kind.__name__}")
        if self.unilateral_tire and self.vehicle.c_u_Nspm > 0:
            raise InputError(
                f"a unilateral tire is modelled as a spring only: the {self.vehicle.name} vehicle's tire damping "
                f"c_u_Nspm={self.vehicle.c_u_Nspm:g} must be 0"
            )
        if self.physics_dt_s is None:
            dt_kind = "rig" if self.plant == "rig" else (self.tire if self.tire in TIRE_KINDS else "ideal")
            dt = DEFAULT_PHYSICS_DT_S[dt_kind]
            if dt_kind == "ideal" and self.plant == "car" and self.tire_spring == "bilateral":
                # A unilateral tire's kink at lift-off is no smooth road: the fine step.
                dt = ideal_physics_dt_s(self.vehicle, self.road, self.speed_mps, self.control_dt_s)
            object.__setattr__(self, "physics_dt_s", dt)
        if self.mjcf_path is not None and not isinstance(self.mjcf_path, (str, PathLike)):
            raise InputError(f"mjcf_path={self.mjcf_path!r} must be a path")
        for name in ("speed_mps", "duration_s", "control_dt_s", "physics_dt_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise InputError(f"{name}={value!r} must be a finite number > 0")
        if self.speed_mps > MAX_SPEED_MPS:
            raise InputError(f"speed_mps={self.speed_mps!r} exceeds the limit {MAX_SPEED_MPS:g} m/s")
        if self.tire not in TIRE_KINDS:
            raise InputError(f"unknown tire {self.tire!r}; choose from {', '.join(TIRE_KINDS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise InputError(f"seed={self.seed!r} must be an integer from 0 to 2**63 - 1")
        if self.duration_s < self.control_dt_s:
            raise InputError(f"duration_s={self.duration_s} is shorter than one control tick ({self.control_dt_s} s)")
        assert self.physics_dt_s is not None  # filled in above
        ratio = self.control_dt_s / self.physics_dt_s
        if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise InputError(
                f"physics_dt_s={self.physics_dt_s} does not divide control_dt_s={self.control_dt_s} "
                f"into an integer number of substeps (ratio {ratio:.6g})"
            )
        self._check_actuation_step()
        steps = self.duration_s / self.physics_dt_s
        if steps > MAX_PHYSICS_STEPS:
            raise InputError(
                f"duration_s={self.duration_s:g} at physics_dt_s={self.physics_dt_s:g} is {steps:.3g} "
                f"physics steps, above the limit {MAX_PHYSICS_STEPS:.0e}"
            )
        ctrl = self.controller
        late = [t for t in ctrl.reidentify_at_s if t >= self.duration_s]
        if late:
            raise InputError(
                f"reidentify_at_s entry {late[0]:g} s is not inside the run (duration_s={self.duration_s:g})"
            )
        nyquist_Hz = 0.5 / self.control_dt_s
        if ctrl.id_disturbance == "operating":
            if self.road.kind != "sine":
                raise InputError(
                    f"id_disturbance='operating' identifies on the sine road's frequency at the run's speed; "
                    f"road {self.road.kind!r} has none"
                )
            f_Hz = self.speed_mps / self.road.sine_wavelength_m
            if f_Hz >= nyquist_Hz:
                raise InputError(
                    f"id_disturbance='operating' at {self.speed_mps:g} m/s is a {f_Hz:g} Hz sine, not below the "
                    f"control rate's Nyquist frequency {nyquist_Hz:g} Hz"
                )
        if ctrl.id_disturbance in (None, "sine") and ctrl.id_frequency_Hz >= nyquist_Hz:
            # Sampled at the control rate it would alias to another frequency.
            raise InputError(
                f"id_frequency_Hz={ctrl.id_frequency_Hz:g} is not below the control rate's Nyquist "
                f"frequency {nyquist_Hz:g} Hz"
            )

    def _check_actuation_step(self) -> None:
        """Refuse an actuator lag or damper response time the physics step cannot integrate.

        Both are a first-order filter ``da/dt = (u - a) / tau`` that MuJoCo steps with the
        model's RK4 (:mod:`quartercar_mj.plants.actuation`): a step of ``h`` multiplies
        ``a - u`` by ``1 - x + x^2/2 - x^3/6 + x^4/24`` (``x = h / tau``), which lies in
        (0, 1) only while ``x < 2.785``. Beyond it the filter's state grows each step (the
        run ended in MuJoCo's instability warning) and a damper's coefficient leaves its range.
        """
        opts, h = self.plant_options, self.physics_dt_s
        assert h is not None
        if opts.actuator_bandwidth_Hz is not None:
            tau, what = 1.0 / (2.0 * math.pi * opts.actuator_bandwidth_Hz), "actuator_bandwidth_Hz"
            value = opts.actuator_bandwidth_Hz
        elif opts.damper is not None and opts.damper.response_time_s > 0.0:
            tau, what, value = opts.damper.response_time_s, "damper response_time_s", opts.damper.response_time_s
        else:
            return
        if h >= RK4_FILTER_STEP_LIMIT * tau:
            bound = (
                f"at most {RK4_FILTER_STEP_LIMIT / (2.0 * math.pi * h):.3g} Hz"
                if what == "actuator_bandwidth_Hz"
                else f"at least {h / RK4_FILTER_STEP_LIMIT:.3g} s"
            )
            raise InputError(
                f"{what}={value:g} is a time constant of {tau:.3g} s, too short for physics_dt_s={h:g}: "
                f"RK4 integrates the lag only while the step is below {RK4_FILTER_STEP_LIMIT} time constants "
                f"({bound} at this step; a smaller physics step allows more)"
            )

    @property
    def unilateral_tire(self) -> bool:
        """Whether the run's tire spring leaves the road / platform where its load would go
        negative (:attr:`tire_spring` on the car, :attr:`RigSpec.tire` on the rig)."""
        if self.plant == "rig":
            return self.rig is not None and self.rig.tire == "unilateral"
        return self.tire_spring == "unilateral"

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        assert self.physics_dt_s is not None  # __post_init__ fills it in
        return int(round(self.control_dt_s / self.physics_dt_s))

    @property
    def n_ticks(self) -> int:
        """Control ticks in the run."""
        return int(math.floor(self.duration_s / self.control_dt_s + 1e-9))

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable form (nested dataclasses as dicts).

        A quarter-car spec leaves out ``plant`` and ``rig``, so its :meth:`key` is the
        one it had before the rig existed (stores made then still resume).
        """
        out = _plain(self)
        if not self.controller.params:
            # Specs of the built-in controllers keep the key they had before user controllers.
            del out["controller"]["params"]
        # Options added later keep the earlier specs' keys at their defaults.
        if self.controller.id_fit == "pinv":
            del out["controller"]["id_fit"]
        if self.controller.id_cutoff == 0:
            del out["controller"]["id_cutoff"]
        if self.controller.gpc_tire_sensor == "height":
            del out["controller"]["gpc_tire_sensor"]
        if self.road.highpass_m is None:
            del out["road"]["highpass_m"]
        if self.plant == "car":
            del out["plant"], out["rig"]
        elif self.rig is not None:
            out["rig"] = self.rig.to_dict()  # its tire at the default left out
        # The stated stroke and the bump stop came later too: at their defaults (a preset's
        # stroke, no bump stop) the spec, its key and the study tables are the earlier ones.
        if not self.bump_stop:
            del out["bump_stop"]
        if self.tire_spring == "bilateral":  # the tire's sides came later still
            del out["tire_spring"]
        if self.latency_ticks == 0 and self.loss_rate == 0:  # and the link later still
            del out["latency_ticks"], out["loss_rate"]
        if self.plant_options.is_default:  # and the plant options later again
            del out["plant_options"]
        if self.vehicle.suspension_stroke_m == stated_stroke_default_m(self.vehicle.name):
            del out["vehicle"]["suspension_stroke_m"]
        return out

    def input_digests(self) -> dict[str, str]:
        """SHA-256 of the input files the spec names (road CSV, MJCF), by field.

        A path alone does not pin a run's numbers: the file behind it can change.

        Raises
        ------
        InputError
            A file that is missing, not a regular file, too large or unreadable: it is
            checked before it is hashed (hashing a FIFO or ``/dev/zero`` never ends).
        """
        out = {}
        for field_name, what, limit, path in (
            ("road.csv_path", "road CSV", MAX_CSV_BYTES, self.road.csv_path if self.road.kind == "csv" else None),
            ("mjcf_path", "MJCF file", MAX_MJCF_BYTES, self.mjcf_path),
        ):
            if path is not None:
                check_input_file(path, what, limit)
                try:
                    out[field_name] = sha256_of(path)
                except OSError as exc:
                    raise InputError(f"{what} {str(path)!r} cannot be read: {exc.strerror or exc}") from None
        return out

    def key(self) -> str:
        """Stable hash of the full spec, of its input files' contents and of the loop's
        :data:`ROAD_TIMING` (hex SHA-256), e.g. for a results store: editing a road CSV
        makes a new key, and so does a new road timing, so a resumed study reruns the
        cases on it."""
        payload: dict[str, Any] = {"spec": self.to_dict(), "road_timing": ROAD_TIMING}
        digests = self.input_digests()
        if digests:
            payload["inputs"] = digests
        blob = json.dumps(payload, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()
