"""Controller registry: names to constructors, given the vehicle and control period.

The built-in factories hold the report's per-vehicle defaults (tables 3-4) and hand each
model-based controller its discrete design model (:func:`quartercar_mj.linear.discrete`).

A user's own controller runs by name wherever a controller name is taken (``run``,
``sweep``, ``compare-tire``, ``validate-rig``, the Python API), in three ways:

* ``"package.module:callable"``: imported on first use;
* an entry point in the group :data:`ENTRY_POINT_GROUP` of an installed package
  (``[project.entry-points."quartercar_mj.controllers"] skyhook = "mylaws:skyhook"``);
* :func:`register` from Python.

A ``module:callable`` is called only if it declares itself a factory
(:func:`~quartercar_mj.controllers.controller_factory`), and a study or rig *file* may name
one only if its module is allowed (:func:`check_file_controllers`; ``--allow-module NAME``
on the command line): a file that names a module runs that module's code, so it is to be
trusted like a script (docs/commands.md#trust).

The callable is called as ``callable(vehicle=Vehicle, control_dt_s=float, **params)``
with the spec's :attr:`~quartercar_mj.spec.ControllerSpec.params` (``--param NAME=VALUE``
on the command line, a ``params`` table in a study TOML) and returns a
:class:`~quartercar_mj.controllers.Controller`, or any object with its required members
(``name``, ``__call__``), which :func:`as_controller` gives the contract's defaults for
the rest. See docs/controllers.md.
"""

from __future__ import annotations

import copy
import functools
import importlib
from collections import OrderedDict
from collections.abc import Callable, Collection, Iterable
from importlib import metadata
from typing import Any

import numpy as np

from . import linear
from .controllers import GPC, LQG, LQR, Controller, DesignError, IdentificationRequest, Passive, conform
from .controllers import base as controllers_base
from .controllers.base import FACTORY_MARK, is_controller_factory
from .controllers.gpc import GpcForm
from .controllers.reference import groundhook, groundhook_tire_optimum_Nspm, hybrid, skyhook
from .controllers.weights import serial_blas
from .errors import ControllerError, InputError
from .guard import Guarded, failure, is_builtin
from .params import Vehicle
from .spec import ControllerSpec

Factory = Callable[[ControllerSpec, Vehicle, float], Controller]

# Tables 3-4: weight scales by vehicle preset, and the diagonal patterns.
LQR_Q_SCALE = {"light": 1e8, "heavy": 1e12}
LQR_Q_DIAG = (1.0, 0.0, 1.0, 1.0)
GPC_Q_SCALE = {"light": 1e5, "heavy": 5e9}
GPC_Q_DIAG = (1.0, 1.0, 1.0)
# Identification road per GPC form when the spec leaves it open (tables 3-4).
GPC_ID_DISTURBANCE = {"implicit": "sine", "explicit": "white", "preview": "white"}
# Default actuator excitation: this fraction of the actuator limit, as standard deviation.
ID_EXCITATION_FRACTION = 0.1


def table_weight(table: dict[str, float], spec: ControllerSpec, veh: Vehicle) -> float:
    """``spec.q`` or the table value for the vehicle preset.

    Raises
    ------
    InputError
        No ``q`` given and the vehicle is not a preset of the tables.
    """
    if spec.q is not None:
        return float(spec.q)
    try:
        return table[veh.name]
    except KeyError:
        raise InputError(
            f"no table weight for vehicle {veh.name!r} (tables 3-4 cover {', '.join(table)}); give q explicitly"
        ) from None


def diagonal_weight(spec: ControllerSpec, default: tuple[float, ...], scale: float) -> np.ndarray:
    """``scale * diag(spec.q_diag or default)``, checked for length."""
    pattern = spec.q_diag if spec.q_diag is not None else default
    if len(pattern) != len(default):
        raise InputError(f"q_diag={pattern!r} must have {len(default)} entries for {spec.name!r}")
    return scale * np.diag(pattern)


def _lqr(spec: ControllerSpec, veh: Vehicle, dt: float, preview: bool) -> LQR:
    q = diagonal_weight(spec, LQR_Q_DIAG, table_weight(LQR_Q_SCALE, spec, veh))
    return LQR(
        linear.discrete(veh, dt),
        q,
        spec.r,
        preview_samples=spec.preview_samples if preview else 0,
        state_convention=spec.state_convention,
        name=spec.name,
    )


def _gpc(spec: ControllerSpec, veh: Vehicle, dt: float, form: GpcForm) -> GPC:
    q = diagonal_weight(spec, GPC_Q_DIAG, table_weight(GPC_Q_SCALE, spec, veh))
    req = IdentificationRequest(
        n_samples=spec.id_samples,
        disturbance=spec.id_disturbance or GPC_ID_DISTURBANCE[form],
        frequency_Hz=spec.id_frequency_Hz,
        amplitude_m=spec.id_amplitude_m,
    )
    excitation = (
        spec.id_excitation_N if spec.id_excitation_N is not None else ID_EXCITATION_FRACTION * veh.actuator_limit_N
    )
    if spec.reidentify_at_s and form != "implicit":
        raise InputError(f"reidentify_at_s is an option of gpc-implicit, not {spec.name!r}")
    return GPC(
        q,
        spec.r,
        form,
        spec.arx_order,
        spec.horizon,
        req,
        excitation,
        veh.actuator_limit_N,
        preview_samples=spec.preview_samples if form == "preview" else 0,
        reidentify_at_s=spec.reidentify_at_s,
        name=spec.name,
        id_fit=spec.id_fit,
        id_cutoff=spec.id_cutoff,
        tire_sensor=spec.gpc_tire_sensor,
    )


def reference_defaults(veh: Vehicle) -> dict[str, dict[str, float]]:
    """The reference laws' parameters where ``--param`` leaves them out [N s/m]: skyhook
    critical damping of the body on its spring, ``2 sqrt(k_s m_s)``; groundhook the gain of
    least dynamic tire load RMS on the velocity-input random road
    (:func:`~.controllers.reference.groundhook_tire_optimum_Nspm`; the wheel's critical
    damping on its tire, ``2 sqrt(k_u m_u)``, was four to six times that and worse than
    passive); hybrid the skyhook's as ``G`` with ``alpha = 0.5``; LQG's noise levels
    (:class:`~.controllers.LQG`)."""
    c_sky = 2.0 * float(np.sqrt(veh.k_s_Npm * veh.sprung_mass_kg))
    c_gnd = _groundhook_default(veh)
    return {
        "skyhook": {"c_sky_Nspm": c_sky},
        "groundhook": {"c_gnd_Nspm": c_gnd},
        "hybrid": {"gain_Nspm": c_sky, "alpha": 0.5},
        "lqg": dict(LQG_NOISE),
    }


@functools.lru_cache(maxsize=64)
def _groundhook_default(veh: Vehicle) -> float:
    return groundhook_tire_optimum_Nspm(
        veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm
    )


# LQG's stated noise (standard deviations): chassis accelerometer [m/s^2], suspension
# travel sensor [m], road rate over a tick [m/s] (its process noise).
LQG_NOISE = {"acc_noise_std_mps2": 0.05, "travel_noise_std_m": 1e-3, "road_rate_std_mps": 0.2}


def reference_params(spec: ControllerSpec, veh: Vehicle) -> dict[str, float]:
    """``spec.params`` over the defaults of a reference law (:func:`reference_defaults`).

    Raises
    ------
    InputError
        A parameter the law does not take, or one that is not a number.
    """
    out = reference_defaults(veh)[spec.name]
    for key, value in spec.params:
        if key not in out:
            raise InputError(f"controller {spec.name!r} takes no parameter {key!r} (it takes {', '.join(out)})")
        if not isinstance(value, float):
            raise InputError(f"controller {spec.name!r} parameter {key}={value!r} must be a number")
        out[key] = value
    return out


def _hybrid_params(spec: ControllerSpec, veh: Vehicle) -> tuple[float, float]:
    p = reference_params(spec, veh)
    return p["gain_Nspm"], p["alpha"]


def _lqg(spec: ControllerSpec, veh: Vehicle, dt: float) -> LQG:
    # The relative state has the LQR's relative weights (tables 3-4's pattern and scale).
    q = diagonal_weight(spec, LQR_Q_DIAG, table_weight(LQR_Q_SCALE, spec, veh))
    noise = reference_params(spec, veh)
    return LQG(linear.continuous(veh), dt, q, spec.r, name=spec.name, **noise)


FACTORIES: dict[str, Factory] = {
    "passive": lambda spec, veh, dt: Passive(),
    "lqr": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=False),
    "lqr-preview": lambda spec, veh, dt: _lqr(spec, veh, dt, preview=True),
    "gpc-implicit": lambda spec, veh, dt: _gpc(spec, veh, dt, "implicit"),
    "gpc-explicit": lambda spec, veh, dt: _gpc(spec, veh, dt, "explicit"),
    "gpc-preview": lambda spec, veh, dt: _gpc(spec, veh, dt, "preview"),
    "skyhook": lambda spec, veh, dt: skyhook(reference_params(spec, veh)["c_sky_Nspm"], name=spec.name),
    "groundhook": lambda spec, veh, dt: groundhook(reference_params(spec, veh)["c_gnd_Nspm"], name=spec.name),
    "hybrid": lambda spec, veh, dt: hybrid(*_hybrid_params(spec, veh), name=spec.name),
    "lqg": _lqg,
}
# Built-in controllers whose parameters come as ``--param`` (ControllerSpec.params).
PARAMETRIC: frozenset[str] = frozenset({"skyhook", "groundhook", "hybrid", "lqg"})


# Entry-point group of user controllers in installed packages.
ENTRY_POINT_GROUP = "quartercar_mj.controllers"
# User controllers registered from Python: name -> callable(vehicle=, control_dt_s=, **params).
USER: dict[str, Callable[..., Controller]] = {}


def register(name: str, factory: Callable[..., Controller]) -> None:
    """Register a user controller under ``name`` (called as ``factory(vehicle=, control_dt_s=, **params)``).

    Raises
    ------
    InputError
        ``name`` is a built-in controller's or not a non-empty string.
    """
    if not isinstance(name, str) or not name or name in FACTORIES:
        raise InputError(f"controller name {name!r} must be a new non-empty name (built-in: {', '.join(FACTORIES)})")
    if not callable(factory):
        raise InputError(f"controller factory {factory!r} for {name!r} is not callable")
    USER[name] = factory


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def user_factory(name: str) -> Callable[..., Controller]:
    """The callable behind a user controller name (registered, entry point, or ``module:callable``).

    Raises
    ------
    InputError
        No such controller, or its module cannot be imported.
    """
    if name in USER:
        return USER[name]
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj: Any = importlib.import_module(module)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except ImportError as exc:
            raise InputError(f"controller {name!r}: cannot import module {module!r} ({exc})") from None
        except AttributeError:
            raise InputError(f"controller {name!r}: module {module!r} has no {attr!r}") from None
        except (Exception, SystemExit) as exc:  # the user's module failed (or exited) while importing
            what = f"SystemExit({exc.code!r})" if isinstance(exc, SystemExit) else f"{type(exc).__name__}: {exc}"
            raise ControllerError(f"controller {name!r}: importing {module!r} failed: {what}") from None
        if not callable(obj):
            raise InputError(f"controller {name!r} is not callable")
        if not is_controller_factory(obj):
            # Any installed callable that takes **kwargs would otherwise run with the
            # file's params (logging:basicConfig truncates a file).
            raise InputError(
                f"controller {name!r}: {module}.{attr} is not declared a controller factory; decorate it with "
                f"@quartercar_mj.controllers.controller_factory (or set its {FACTORY_MARK} = True; "
                "docs/controllers.md)"
            )
        return obj
    ep = _entry_points().get(name)
    if ep is None:
        raise InputError(
            f"unknown controller {name!r}; choose from {', '.join(controller_names())} or give "
            "module:callable (see docs/controllers.md)"
        )
    try:
        return ep.load()
    except (Exception, SystemExit) as exc:
        raise ControllerError(f"controller {name!r} (entry point {ep.value}) cannot be loaded: {exc!r}") from None


def module_allowed(module: str, allowed: Collection[str]) -> bool:
    """Whether ``module`` is one of ``allowed`` or inside one of those packages."""
    return any(module == a or module.startswith(f"{a}.") for a in allowed)


def check_file_controllers(names: Iterable[object], allowed: Collection[str], where: str) -> None:
    """Refuse a ``module:callable`` that a file names unless its module is allowed, before
    anything is imported.

    A study or rig file may name the built-in controllers, registered ones and installed
    entry points freely; a ``module:callable`` imports (runs) that module, so the user must
    allow it (``--allow-module NAME``, or a package that holds it).

    Parameters
    ----------
    names : iterable
        The controller names the file gives (non-strings are left to the spec's checks).
    allowed : collection of str
        Modules (or packages) the user allowed.
    where : str
        The file, for the message.

    Raises
    ------
    InputError
        A ``module:callable`` whose module is not allowed.
    """
    for name in names:
        if not isinstance(name, str) or name in FACTORIES or name in USER or ":" not in name:
            continue
        module = name.partition(":")[0]
        if not module_allowed(module, allowed):
            raise InputError(
                f"{where} names controller {name!r}, which would import and run the module {module!r}: a file may "
                f"name only built-in, registered or installed controllers; if you trust it like a script, run with "
                f"--allow-module {module} (docs/commands.md#trust)"
            )


def check_controller_name(name: str) -> None:
    """Refuse a controller name that resolves to no controller (before any run)."""
    if name not in FACTORIES:
        user_factory(name)


def controller_names() -> tuple[str, ...]:
    """Built-in controller names, then registered and installed (entry-point) ones."""
    return tuple(dict.fromkeys([*FACTORIES, *USER, *sorted(_entry_points())]))


# Built-in controllers designed in this process, never run (make_controller hands out
# copies): a study designs the same LQR for every road and speed of a vehicle.
_DESIGNED: OrderedDict[tuple, Controller] = OrderedDict()
MAX_DESIGNED = 256


def _designed(factory, spec: ControllerSpec, veh: Vehicle, control_dt_s: float) -> Controller:
    """The pristine built-in controller of ``(spec, veh, control_dt_s)``, designed once
    (BLAS single-threaded: the designs factor small matrices)."""
    key = (spec, veh, float(control_dt_s))
    cache_key: tuple | None = key
    try:
        ctrl = _DESIGNED.get(key)
    except TypeError:  # an unhashable field: design it every time
        cache_key, ctrl = None, None
    if ctrl is None:
        with serial_blas():
            ctrl = factory(spec, veh, control_dt_s)
        if cache_key is not None:
            _DESIGNED[cache_key] = ctrl
            while len(_DESIGNED) > MAX_DESIGNED:
                _DESIGNED.popitem(last=False)
    return ctrl


def as_controller(obj: Any, what: str, control_dt_s: float | None = None, source: str | None = None) -> Controller:
    """A user's controller object as a :class:`~quartercar_mj.controllers.Controller`
    (:func:`~quartercar_mj.controllers.conform`: itself if it derives from the base class,
    else wrapped with its defaults); every object from outside the package comes in here,
    and one that is not the package's own is put behind :class:`~quartercar_mj.guard.Guarded`.

    Parameters
    ----------
    obj : object
    what : str
        The object for the message, e.g. ``"controller 'x' returned float, which"``.
    control_dt_s : float, optional
        Control period [s], for the tick named by a failure.
    source : str, optional
        The name it was asked by, for the messages.

    Raises
    ------
    InputError
        ``obj`` lacks a required member (``name``, ``__call__``).
    """
    try:
        ctrl = conform(obj)
    except TypeError:
        raise ControllerError(
            f"{what} does not implement quartercar_mj.controllers.Controller "
            f"(missing {', '.join(controllers_base.missing(obj))}; required: {', '.join(controllers_base.REQUIRED)})"
        ) from None
    if is_builtin(ctrl) or isinstance(ctrl, Guarded):
        return ctrl
    return Guarded(ctrl, control_dt_s, source)


def make_controller(spec: ControllerSpec, veh: Vehicle, control_dt_s: float) -> Controller:
    """Build the controller a spec names.

    A built-in controller's design (gains, weights) is computed once per process for each
    ``(spec, vehicle, control period)`` and each call returns a fresh copy of it.

    Raises
    ------
    InputError
        Unknown controller name, or options the controller rejects (a controller's own
        :class:`~quartercar_mj.controllers.DesignError` is reported as an InputError).
    """
    factory = FACTORIES.get(spec.name)
    try:
        if factory is not None:
            if spec.params and spec.name not in PARAMETRIC:
                raise InputError(
                    f"controller {spec.name!r} takes no params (got {', '.join(k for k, _ in spec.params)})"
                )
            # A factory added to the table (a test's, a plugin's) may return a duck-typed
            # object too: it gets the contract's defaults like a user's controller.
            ctrl = copy.deepcopy(_designed(factory, spec, veh, control_dt_s))
            return as_controller(ctrl, f"controller {spec.name!r} returned {type(ctrl).__name__}, which", control_dt_s)
        user = user_factory(spec.name)
        try:
            ctrl = user(vehicle=veh, control_dt_s=control_dt_s, **dict(spec.params))
        except TypeError as exc:  # most often the params: say so
            raise ControllerError(f"controller {spec.name!r} rejects its parameters: {exc}") from None
        except (KeyboardInterrupt, MemoryError):
            raise
        except (Exception, SystemExit) as exc:
            raise failure(spec.name, "factory", exc) from None
        return as_controller(
            ctrl, f"controller {spec.name!r} returned {type(ctrl).__name__}, which", control_dt_s, spec.name
        )
    except DesignError as exc:
        raise InputError(str(exc)) from None
