"""Argument types and option groups shared by the commands (``quartercar_mj.app.commands``).

Imports only the standard library and the project's light modules (option names, error
types), so building the parser stays fast: ``quartercar --help`` loads no simulation.
"""

from __future__ import annotations

import argparse
import math

from ..choices import BUILTIN_CONTROLLERS, MASS_MODES, ROAD_KINDS, TIRE_KINDS
from ..errors import InputError


def finite_float(text: str) -> float:
    """A finite number (argparse type): ``nan`` and ``inf`` are refused."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _override(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name.strip(), finite_float(value)


def _param(text: str) -> tuple[str, float | str]:
    """``NAME=VALUE`` of a user controller: a finite number if it reads as one, else the text."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    try:
        return name.strip(), finite_float(value)
    except argparse.ArgumentTypeError:
        return name.strip(), value


def _items(text: str) -> list[str]:
    """The stripped items of a comma list; an empty item (``2,,5``, a trailing comma, an
    empty list) is refused rather than skipped: a typo must not shrink a grid silently."""
    parts = [part.strip() for part in text.split(",")]
    if not all(parts):
        raise argparse.ArgumentTypeError(f"{text!r} has an empty item: write a comma list such as 2,5,10")
    return parts


def float_list(text: str) -> tuple[float, ...]:
    """A comma list of finite numbers (argparse type); an empty item is refused."""
    return tuple(finite_float(part) for part in _items(text))


def name_list(text: str) -> tuple[str, ...]:
    """A comma list of names (argparse type: controllers, roads, tires); an empty item is refused."""
    return tuple(_items(text))


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """Controller options (defaults: the report's tables 3-4; see ``ControllerSpec``)."""
    g = p.add_argument_group("controller options")
    g.add_argument("--q", type=finite_float, default=None, help="weight scale q (default: table value for the vehicle)")
    g.add_argument(
        "--q-diag",
        type=float_list,
        default=None,
        metavar="W1,W2,...",
        help="diagonal pattern of Q = q*diag(...) (default LQR 1,0,1,1; GPC 1,1,1)",
    )
    g.add_argument("--r", type=finite_float, default=1.0, help="force weight R (default 1)")
    g.add_argument(
        "--preview", type=int, default=20, metavar="N", help="preview samples for lqr-preview, gpc-preview (default 20)"
    )
    g.add_argument("--state-convention", default="absolute", help="LQR state: absolute | relative (default absolute)")
    g.add_argument("--arx-order", type=int, default=6, metavar="P", help="GPC ARX order (default 6)")
    g.add_argument(
        "--horizon", type=int, default=20, metavar="S", help="GPC prediction/control horizon [ticks] (default 20)"
    )
    g.add_argument("--id-samples", type=int, default=400, metavar="N", help="GPC identification samples (default 400)")
    g.add_argument(
        "--id-excitation",
        type=finite_float,
        default=None,
        metavar="N",
        help="std of the white-noise actuator excitation [N] (default 10%% of the actuator limit)",
    )
    g.add_argument(
        "--id-disturbance",
        default=None,
        help="identification road: sine | white | multisine | none (default: implicit sine, explicit white)",
    )
    g.add_argument(
        "--id-frequency",
        type=finite_float,
        default=10.0,
        metavar="HZ",
        help="sine identification road [Hz] (default 10)",
    )
    g.add_argument(
        "--id-amplitude",
        type=finite_float,
        default=0.02,
        metavar="M",
        help="identification road amplitude [m] (default 0.02)",
    )
    g.add_argument(
        "--reidentify-at",
        type=float_list,
        default=(),
        metavar="T1,T2,...",
        help="times [s] at which gpc-implicit re-identifies in closed loop",
    )
    g.add_argument(
        "--param",
        dest="params",
        action="append",
        type=_param,
        default=[],
        metavar="NAME=VALUE",
        help="parameter of skyhook, groundhook, hybrid, lqg (docs/controllers.md) or of a user controller "
        "(module:callable), passed as a keyword (repeatable)",
    )


def controller_spec_from_args(args: argparse.Namespace):
    """Build a :class:`ControllerSpec` from parsed options."""
    from ..spec import ControllerSpec

    return ControllerSpec(
        name=args.controller,
        q=args.q,
        q_diag=args.q_diag,
        r=args.r,
        preview_samples=args.preview,
        state_convention=args.state_convention,
        arx_order=args.arx_order,
        horizon=args.horizon,
        id_samples=args.id_samples,
        id_excitation_N=args.id_excitation,
        id_disturbance=args.id_disturbance,
        id_frequency_Hz=args.id_frequency,
        id_amplitude_m=args.id_amplitude,
        reidentify_at_s=args.reidentify_at,
        params=tuple(args.params),
    )


def add_vehicle_arguments(p: argparse.ArgumentParser) -> None:
    """``--vehicle`` (a preset) and ``--set NAME=VALUE`` (its parameter overrides)."""
    p.add_argument("--vehicle", default="light", help="vehicle preset: light | heavy (default light)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        type=_override,
        default=[],
        metavar="NAME=VALUE",
        help="override a vehicle parameter, e.g. --set sprung_mass_kg=300 (repeatable)",
    )


def add_run_arguments(p: argparse.ArgumentParser, tire: bool = True) -> None:
    """Options shared by every command that runs a simulation (``tire``: offer ``--tire``)."""
    add_vehicle_arguments(p)
    p.add_argument("--road", default="curb", help=f"road: {' | '.join(ROAD_KINDS)} (default curb)")
    p.add_argument("--road-csv", default=None, metavar="PATH", help="profile file (distance_m,height_m) for --road csv")
    p.add_argument("--iso-class", default="D", help="ISO 8608 class of the perryman3 stand-in (default D)")
    p.add_argument(
        "--controller",
        default="passive",
        help=f"controller: {' | '.join(BUILTIN_CONTROLLERS)}, an installed one, or module:callable "
        "(see docs/controllers.md)",
    )
    add_controller_arguments(p)
    p.add_argument(
        "--sine-wavelength",
        type=finite_float,
        default=1.0,
        metavar="M",
        help="wavelength of the sine road [m] (default 1, the report's)",
    )
    if tire:
        p.add_argument("--tire", default="ideal", help=f"tire model: {' | '.join(TIRE_KINDS)} (default ideal)")
    p.add_argument("--duration", type=finite_float, default=12.0, metavar="S", help="run length [s] (default 12)")
    p.add_argument("--seed", type=int, default=0, help="seed for every random element (default 0)")
    p.add_argument(
        "--control-dt", type=finite_float, default=0.01, metavar="S", help="control period [s] (default 0.01)"
    )
    p.add_argument(
        "--physics-dt",
        type=finite_float,
        default=None,
        metavar="S",
        help=(
            "MuJoCo step [s] (default on the idealized car 0.005 where it keeps 1e-3 of the "
            "continuous-time model, else 0.0025: docs/decisions.md; 0.001 on the contact tires and the rig)"
        ),
    )
    p.add_argument("--mjcf", default=None, metavar="PATH", help="alternative MJCF scene for the model")


def add_plant_option_arguments(p: argparse.ArgumentParser) -> None:
    """Sensor noise and bias, actuator bandwidth, the semi-active damper (``PlantOptions``)."""
    g = p.add_argument_group("plant options (the idealized car and the rig)")
    g.add_argument(
        "--sensor-noise",
        action="append",
        type=_override,
        default=[],
        metavar="FIELD=STD",
        help="white noise of this standard deviation on an observation field the controller reads, "
        "e.g. zdd_s_mps2=0.05 (seeded by --seed; repeatable)",
    )
    g.add_argument(
        "--sensor-bias",
        action="append",
        type=_override,
        default=[],
        metavar="FIELD=VALUE",
        help="constant offset on an observation field the controller reads (repeatable)",
    )
    g.add_argument(
        "--actuator-bandwidth-hz",
        type=finite_float,
        default=None,
        metavar="HZ",
        help="the force actuator as a first-order lag of this corner frequency [Hz] (default: none)",
    )
    g.add_argument(
        "--damper",
        type=float_list,
        default=None,
        metavar="C_MIN,C_MAX[,TAU]",
        help="a semi-active damper instead of the force actuator: damping range [N s/m] and response "
        "time [s] (default 0); the controller's force is clipped to what it can deliver",
    )


def plant_options_from_args(args: argparse.Namespace):
    """The :class:`~quartercar_mj.spec.PlantOptions` of parsed options (defaults where absent)."""
    from ..spec import PlantOptions, SemiActiveDamper

    damper = getattr(args, "damper", None)
    if damper is not None:
        if len(damper) not in (2, 3):
            raise InputError(f"--damper takes C_MIN,C_MAX[,TAU], got {len(damper)} numbers")
        damper = SemiActiveDamper(*damper)
    return PlantOptions(
        sensor_noise=tuple(getattr(args, "sensor_noise", ())),
        sensor_bias=tuple(getattr(args, "sensor_bias", ())),
        actuator_bandwidth_Hz=getattr(args, "actuator_bandwidth_hz", None),
        damper=damper,
    )


def module_name(text: str) -> str:
    """A dotted Python module name (``pkg.mod``), the argument of ``--allow-module``.

    A name no module can have would allow nothing: refused, not silently kept.
    """
    if not text or not all(part.isidentifier() for part in text.split(".")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a module name (dotted identifiers, e.g. mylaws or lab.laws)")
    return text


def add_trust_arguments(p: argparse.ArgumentParser) -> None:
    """``--allow-module NAME`` (repeatable): a module whose ``module:callable`` controllers
    the command's input files may name (a file that names a module runs its code)."""
    p.add_argument(
        "--allow-module",
        dest="allow_modules",
        action="append",
        type=module_name,
        default=[],
        metavar="MODULE",
        help="let the study, rig or plan file name controllers MODULE:callable from this module or package: it "
        "is imported and run, so allow only code you trust (repeatable; docs/commands.md#trust)",
    )


def add_rig_arguments(p: argparse.ArgumentParser) -> None:
    """Options of the 2-DOF test rig (``quartercar_mj.plants.rig``), and :func:`add_trust_arguments`
    for the rig file."""
    add_trust_arguments(p)
    p.add_argument(
        "--rig-spec",
        default=None,
        metavar="RIG.toml",
        help="rig specification file (RigSpec fields over the vehicle's default configuration, e.g. "
        "validate-rig's rig.toml; default: that configuration, the rig validate-rig validates; its "
        "[validation] table is only used by validate-rig)",
    )
    p.add_argument(
        "--rig-masses",
        default=None,
        metavar="MODE",
        help=f"how the rig carries the vehicle: {' | '.join(MASS_MODES)} (default scaled: masses, rates "
        "and forces times one factor so both carriages fit 250 kg)",
    )


def add_link_arguments(p: argparse.ArgumentParser) -> None:
    """``--latency-ticks`` and ``--loss-rate``: the injected link of :mod:`quartercar_mj.link`."""
    p.add_argument(
        "--latency-ticks",
        type=int,
        default=0,
        metavar="N",
        help="injected latency: each command reaches the actuator N control ticks late (default 0)",
    )
    p.add_argument(
        "--latency-ms",
        type=finite_float,
        default=None,
        metavar="MS",
        help="the injected latency in milliseconds instead: a whole number of control periods, "
        "else refused (not rounded)",
    )
    p.add_argument(
        "--loss-rate",
        type=finite_float,
        default=0.0,
        metavar="P",
        help="injected loss: each tick's command lost with probability P in [0, 1), the last force held, "
        "drawn from --seed (default 0)",
    )


def latency_ticks_from_args(args: argparse.Namespace) -> int:
    """The injected latency [control ticks] of ``--latency-ticks`` or ``--latency-ms``.

    A latency in ms must be a whole number of control periods (within 1e-9 relative):
    the link delays whole ticks, and a rounded latency would be another experiment than
    the one asked for.

    Raises
    ------
    InputError
        Both options given, a negative latency, or one that is not a whole number of ticks.
    """
    ticks = getattr(args, "latency_ticks", 0)
    ms = getattr(args, "latency_ms", None)
    if ms is None:
        return ticks
    if ticks:
        raise InputError("give --latency-ticks or --latency-ms, not both")
    if ms < 0:
        raise InputError(f"--latency-ms {ms:g} must be >= 0")
    dt_ms = 1e3 * args.control_dt
    n = round(ms / dt_ms)
    if not math.isclose(n * dt_ms, ms, rel_tol=1e-9, abs_tol=1e-9):
        raise InputError(
            f"--latency-ms {ms:g} is {ms / dt_ms:.4g} control periods of {dt_ms:g} ms; the link delays whole "
            f"periods: give a multiple of {dt_ms:g} ms (or --latency-ticks)"
        )
    return n


def spec_from_args(args: argparse.Namespace, speed_mps: float):
    """Build a :class:`RunSpec` from parsed options."""
    from ..params import vehicle
    from ..spec import RoadSpec, RunSpec

    veh = vehicle(args.vehicle, **dict(args.overrides))
    road = RoadSpec(
        kind=args.road, iso_class=args.iso_class, csv_path=args.road_csv, sine_wavelength_m=args.sine_wavelength
    )
    plant, rig = getattr(args, "plant", "car"), None
    if plant == "rig":
        from ..rig.toml import load_rig_toml, plan_from
        from ..rig_spec import check_carriages, configuration, represent
        from ..spec import represent_controller

        # The vehicle's default configuration, the rig validate-rig validates; a rig file's
        # fields replace its values.
        base = configuration(veh.name)
        allowed = getattr(args, "allow_modules", ())
        rig, plan_fields = load_rig_toml(args.rig_spec, base, allowed) if args.rig_spec else (base, {})
        # A [validation] table is validate-rig's; its bad values are errors here too, and a
        # GPC identifies as the validation makes it on this rig (its identification road and
        # resolution: ValidationPlan.identification), so a run replays the validation's case.
        plan = plan_from(plan_fields)
        masses = args.rig_masses or "scaled"
        check_carriages(veh, rig, masses)
        ctrl = plan.identification(represent_controller(controller_spec_from_args(args), veh, rig, masses))
        veh = represent(veh, rig, masses)
    else:
        for flag, value in (
            ("--rig-spec", getattr(args, "rig_spec", None)),
            ("--rig-masses", getattr(args, "rig_masses", None)),
        ):
            if value is not None:
                raise InputError(f"{flag} is an option of --plant rig")
        ctrl = controller_spec_from_args(args)
    return RunSpec(
        vehicle=veh,
        road=road,
        speed_mps=speed_mps,
        controller=ctrl,
        tire=getattr(args, "tire", "ideal"),
        duration_s=args.duration,
        seed=args.seed,
        control_dt_s=args.control_dt,
        physics_dt_s=args.physics_dt,
        mjcf_path=args.mjcf,
        plant=plant,
        rig=rig,
        bump_stop=getattr(args, "bump_stop", False),
        tire_spring=getattr(args, "tire_spring", "bilateral"),
        latency_ticks=latency_ticks_from_args(args),
        loss_rate=getattr(args, "loss_rate", 0.0),
        plant_options=plant_options_from_args(args),
    )


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--scheduler``, ``--workers`` and ``--no-progress`` of the commands that run many simulations."""
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="Dask distributed scheduler address (default: a local process pool)",
    )
    p.add_argument(
        "--workers", type=positive_int, default=None, metavar="N", help="local worker processes (default: all cores)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_out_arguments(p: argparse.ArgumentParser, default: str) -> None:
    """``--out DIR`` and ``--force`` (replace a folder that holds a different result)."""
    p.add_argument("--out", default=None, metavar="DIR", help=f"output directory (default {default})")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace the output directory even if it holds a different result of this command "
        "(never a folder of another command's or with files it does not write)",
    )


def positive_int(text: str) -> int:
    """An integer >= 1 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def port_type(low: int = 1):
    """An argparse type for a port number in ``low..65535`` (``low`` 0: 0 asks for any free port)."""

    def port(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
        if not low <= value <= 65535:
            raise argparse.ArgumentTypeError(f"port {value} is not in {low}..65535")
        return value

    return port
