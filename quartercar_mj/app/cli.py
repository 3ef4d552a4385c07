"""Command line: ``quartercar run ...`` (also ``python -m quartercar_mj``).

Bad input prints one line ``quartercar: error: ...`` to stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ..choices import BUILTIN_CONTROLLERS, MASS_MODES, ROAD_KINDS, TIRE_KINDS
from ..controllers.errors import DesignError
from ..errors import InputError, UnstableRunError

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"quartercar: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _travel(text: str) -> float:
    """A suspension travel [m]: a number > 0, or ``inf`` (no limit)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if math.isnan(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number > 0 [m] or inf")
    return value


def _override(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name.strip(), _finite_float(value)


def _param(text: str) -> tuple[str, float | str]:
    """``NAME=VALUE`` of a user controller: a finite number if it reads as one, else the text."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    try:
        return name.strip(), _finite_float(value)
    except argparse.ArgumentTypeError:
        return name.strip(), value


def _float_list(text: str) -> tuple[float, ...]:
    return tuple(_finite_float(part) for part in text.split(",") if part.strip())


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """Controller options (defaults: the report's tables 3-4; see ``ControllerSpec``)."""
    g = p.add_argument_group("controller options")
    g.add_argument(
        "--q", type=_finite_float, default=None, help="weight scale q (default: table value for the vehicle)"
    )
    g.add_argument(
        "--q-diag",
        type=_float_list,
        default=None,
        metavar="W1,W2,...",
        help="diagonal pattern of Q = q*diag(...) (default LQR 1,0,1,1; GPC 1,1,1)",
    )
    g.add_argument("--r", type=_finite_float, default=1.0, help="force weight R (default 1)")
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
        type=_finite_float,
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
        type=_finite_float,
        default=10.0,
        metavar="HZ",
        help="sine identification road [Hz] (default 10)",
    )
    g.add_argument(
        "--id-amplitude",
        type=_finite_float,
        default=0.02,
        metavar="M",
        help="identification road amplitude [m] (default 0.02)",
    )
    g.add_argument(
        "--reidentify-at",
        type=_float_list,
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
        help="parameter of a user controller (module:callable), passed as a keyword (repeatable)",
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
        type=_finite_float,
        default=1.0,
        metavar="M",
        help="wavelength of the sine road [m] (default 1, the report's)",
    )
    if tire:
        p.add_argument("--tire", default="ideal", help=f"tire model: {' | '.join(TIRE_KINDS)} (default ideal)")
    p.add_argument("--duration", type=_finite_float, default=12.0, metavar="S", help="run length [s] (default 12)")
    p.add_argument("--seed", type=int, default=0, help="seed for every random element (default 0)")
    p.add_argument(
        "--control-dt", type=_finite_float, default=0.01, metavar="S", help="control period [s] (default 0.01)"
    )
    p.add_argument(
        "--physics-dt",
        type=_finite_float,
        default=None,
        metavar="S",
        help=(
            "MuJoCo step [s] (default on the idealized car 0.005 where it keeps 1e-3 of the "
            "continuous-time model, else 0.0025: docs/decisions.md; 0.001 on the contact tires and the rig)"
        ),
    )
    p.add_argument("--mjcf", default=None, metavar="PATH", help="alternative MJCF scene for the model")


def add_rig_arguments(p: argparse.ArgumentParser) -> None:
    """Options of the 2-DOF test rig (``quartercar_mj.plants.rig``)."""
    p.add_argument(
        "--rig-spec",
        default=None,
        metavar="RIG.toml",
        help="rig specification file (RigSpec fields; default: the built-in rig; its [validation] table "
        "is only used by validate-rig)",
    )
    p.add_argument(
        "--rig-masses",
        default=None,
        metavar="MODE",
        help=f"how the rig carries the vehicle: {' | '.join(MASS_MODES)} (default scaled: masses, rates "
        "and forces times one factor so both carriages fit 250 kg)",
    )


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
        from ..rig_spec import RigSpec, represent
        from ..spec import represent_controller

        rig, plan_fields = load_rig_toml(args.rig_spec) if args.rig_spec else (RigSpec(), {})
        plan_from(plan_fields)  # a [validation] table is validate-rig's; still, bad values are errors here
        masses = args.rig_masses or "scaled"
        ctrl = represent_controller(controller_spec_from_args(args), veh, rig, masses)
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
    )


def _cmd_run(args: argparse.Namespace) -> int:
    from ..atomic import check_output_dir
    from ..identification import unsupported_identifications
    from ..sim import simulate
    from .output import write_run

    spec = spec_from_args(args, args.speed)
    prefix = "rig" if spec.plant == "rig" else "run"
    out = (
        Path(args.out)
        if args.out
        else Path("logs") / f"{prefix}-{spec.vehicle.name}-{spec.road.kind}-{spec.controller.name}-{args.speed:g}mps"
    )
    check_output_dir(out, "run")  # before the run, not after
    result = simulate(spec)
    write_run(result, out, log=not args.no_log)
    m = result.metrics
    print(
        f"{out}: {spec.vehicle.name} {spec.road.kind} {args.speed:g} m/s {spec.controller.name}: "
        f"rms zdd_s {m['rms_zdd_s_mps2']:.3f} m/s^2, peak susp travel {m['peak_susp_travel_m']:.4f} m, "
        f"peak tire force {m['peak_tire_force_N']:.1f} N ({result.wall_time_s:.2f} s wall)"
    )
    for name in sorted(p.name for p in out.iterdir()):
        print(f"  {out / name}")
    for reason in unsupported_identifications(result.controller_info):
        # The run is written (it is what happened), but its law is not evidence: say so.
        print(
            f"quartercar: warning: {spec.controller.name}'s identification is flagged unsupported: {reason}",
            file=sys.stderr,
        )
    return 0


def _cmd_size_rig(args: argparse.Namespace) -> int:
    from ..atomic import check_output_dir
    from ..rig.sizing import size_rig
    from ..rig.toml import load_rig_toml, load_sizing_toml, sizing_plan_from
    from ..spec import RoadSpec
    from ..studies.execute import make_executor
    from .size_rig import write_sizing

    fields = load_sizing_toml(args.plan) if args.plan else {}
    base = load_rig_toml(args.spec)[0] if args.spec else None  # None: size_rig's sizing_base

    def names(text: str | None) -> tuple[str, ...] | None:
        return tuple(n.strip() for n in text.split(",") if n.strip()) if text else None

    roads = names(args.roads)
    plan = sizing_plan_from(
        fields,
        vehicles=names(args.vehicles),
        controllers=names(args.controllers),
        roads=tuple(RoadSpec(r) for r in roads) if roads else None,
        speeds_mps=tuple(args.speeds) if args.speeds is not None else None,
        margin=args.margin,
        drive_tolerance=args.tolerance,
        sine_drive_tolerance=args.sine_tolerance,
        suspension_travel_m=args.travel,
        duration_s=args.duration,
    )
    out = Path(args.out) if args.out else Path("logs") / "size-rig"
    check_output_dir(out, "size-rig")  # before the runs, not after
    with make_executor(args.scheduler, args.workers) as executor:
        sizing = size_rig(plan, base, executor=executor, progress=not args.no_progress)
    paths = write_sizing(sizing, out)
    print(
        f"{out}: rig sized for {', '.join(plan.vehicles)} with margin {plan.margin:g} ({sizing.wall_time_s:.1f} s wall)"
    )
    for n in sizing.needs:
        unit = f" {n.unit}" if n.unit not in ("", "1") else ""
        print(f"  {n.name}: {n.required:.4g}{unit} (worst {n.worst:.4g}: {n.case})")
    for note in sizing.notes[: max(args.show, 0)]:
        print(f"  note: {note}")
    if len(sizing.notes) > max(args.show, 0):
        print(f"  ... {len(sizing.notes) - max(args.show, 0)} more notes in {paths['report']}")
    for path in paths.values():
        print(f"  {path}")
    return 0


def _cmd_validate_rig(args: argparse.Namespace) -> int:
    from ..atomic import check_output_dir
    from ..params import vehicle
    from ..rig.plan import RIG_ID_CUTOFF, RIG_ID_WHITE_NOISE_M, default_controllers
    from ..rig.toml import load_rig_toml, plan_from
    from ..rig.validate import validate_rig
    from ..rig_spec import configuration
    from ..spec import RoadSpec
    from ..studies.execute import make_executor
    from .validate_rig import write_validation

    veh = vehicle(args.vehicle, **dict(args.overrides))
    rig, fields = load_rig_toml(args.spec) if args.spec else (configuration(args.vehicle), {})
    fields.setdefault("controllers", default_controllers(args.vehicle))
    if not args.spec:  # the default design's plan: its identification drive and resolution
        fields.setdefault("identification_noise_m", RIG_ID_WHITE_NOISE_M)
        fields.setdefault("identification_cutoff", RIG_ID_CUTOFF)
    names = [n.strip() for n in args.controllers.split(",") if n.strip()] if args.controllers else None
    roads = [RoadSpec(r.strip()) for r in args.roads.split(",") if r.strip()] if args.roads else None
    plan = plan_from(
        fields,
        controllers=tuple(names) if names is not None else None,
        roads=tuple(roads) if roads is not None else None,
        speeds_mps=tuple(args.speeds) if args.speeds is not None else None,
        masses=args.masses,
        duration_s=args.duration,
    )
    out = Path(args.out) if args.out else Path("logs") / f"validate-rig-{veh.name}"
    check_output_dir(out, "validate-rig")  # before the runs, not after
    with make_executor(args.scheduler, args.workers) as executor:
        result = validate_rig(veh, rig, plan, progress=not args.no_progress, keep_results=args.logs, executor=executor)
    paths = write_validation(result, out, logs=args.logs)
    n_fail = len(result.failed())
    print(
        f"{out}: rig validation of the {veh.name} vehicle ({plan.masses} masses): "
        f"{'PASS' if result.passed else 'FAIL'}, {len(result.checks) - n_fail} of {len(result.checks)} checks pass"
    )
    show = max(args.show, 0)
    for check in result.failed()[:show]:
        unit = f" {check.unit}" if check.unit not in ("", "1") else ""
        print(
            f"  FAIL {check.case}: {check.name}: {check.measured:.4g} vs {check.limit:.4g}{unit} "
            f"(margin {check.margin:+.4g})"
        )
    if n_fail > show:
        print(f"  ... {n_fail - show} more failures in {paths['report']}")
    for path in paths.values():
        print(f"  {path}")
    return 0 if result.passed else 1


def _cmd_compare_tire(args: argparse.Namespace) -> int:
    from ..atomic import check_output_dir
    from ..registry import check_controller_name
    from ..tire_comparison import TireComparison
    from .compare_tire import write_comparison

    if args.mjcf is not None:
        raise InputError("--mjcf is not an option of compare-tire: each tire model is built from its own MJCF")
    names = [n.strip() for n in args.controller.split(",") if n.strip()]
    for name in names:
        check_controller_name(name)
    tires = tuple(t.strip() for t in args.tires.split(",") if t.strip())
    if not args.speeds:
        raise InputError("--speeds needs at least one speed, e.g. --speeds 2,5,10,20")
    args.controller = names[0] if names else ""
    base = spec_from_args(args, args.speeds[0])
    cmp = TireComparison(
        vehicle=base.vehicle,
        road=base.road,
        speeds_mps=tuple(args.speeds),
        controllers=tuple(dataclasses.replace(base.controller, name=n) for n in names),
        tires=tires,
        duration_s=base.duration_s,
        seed=base.seed,
        control_dt_s=base.control_dt_s,
        physics_dt_s=args.physics_dt if args.physics_dt is not None else TireComparison.physics_dt_s,
    )
    out = Path(args.out) if args.out else Path("logs") / f"compare-tire-{cmp.vehicle.name}-{cmp.road.kind}"
    check_output_dir(out, "compare-tire")  # before the runs, not after
    write_comparison(cmp, out, log=not args.no_log, progress=not args.no_progress)
    print((out / "SUMMARY.md").read_text())
    print(
        f"{out}: comparison.csv, SUMMARY.md, {len(list(out.glob('*.png')))} figures, "
        f"{len(cmp.controllers) * len(cmp.speeds_mps) * len(cmp.tires)} runs under runs/"
    )
    return 0


def _add_executor_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="Dask distributed scheduler address (default: a local process pool)",
    )
    p.add_argument(
        "--workers", type=_positive_int, default=None, metavar="N", help="local worker processes (default: all cores)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..studies.toml import study_from_toml
    from .sweep import write_sweep

    study = study_from_toml(args.spec)
    out = Path(args.out) if args.out else Path("logs") / f"sweep-{study.name}"
    outcomes = []
    paths = write_sweep(
        study,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        on_outcome=outcomes.append,
    )
    print(f"{out}: study {study.name!r}, {study.n_runs} runs")
    for path in paths.values():
        print(f"  {path}")
    return _report_outcome(outcomes)


def _report_outcome(outcomes) -> int:
    """Print the study's done / failed / skipped counts; exit status 1 if a case failed."""
    status = 0
    for outcome in outcomes:
        print(outcome.summary())
        for case in outcome.failed:
            print(f"  FAILED {case}")
        status = max(status, 1 if outcome.runs_failed else 0)
    return status


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port {value} is not in 1..65535")
    return value


def _check_file_target(path: Path, what: str) -> None:
    """Refuse an output file path that cannot be written, before the work that makes it."""
    from ..atomic import check_writable

    if path.is_dir():
        raise InputError(f"{what} {str(path)!r} is a directory; give a file name")
    check_writable(path, what)


def _cmd_view(args: argparse.Namespace) -> int:
    from ..viz.viewer import recordings_in, save_screenshot, view

    if args.screenshot:
        rrd = [p for p in recordings_in(args.path) if p.suffix == ".rrd"]
        if not rrd:
            raise InputError(f"{args.path!r}: --screenshot needs a .rrd recording")
        _check_file_target(Path(args.screenshot), "--screenshot")
        print(save_screenshot(rrd[0], args.screenshot, time_s=args.time))
        return 0
    return view(args.path, web=args.web, port=args.port, web_port=args.web_viewer_port)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    out = Path(args.out) if args.out else Path("logs") / ("reproduce-quick" if args.quick else "reproduce")
    outcomes = []
    paths = reproduce(
        out,
        quick=args.quick,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        on_outcome=outcomes.append,
        profiles=args.profile,
    )
    print(f"{out}: the report's studies{' (quick grid)' if args.quick else ''}")
    for path in paths.values():
        print(f"  {path}")
    return _report_outcome(outcomes)


def _cmd_check(args: argparse.Namespace) -> int:
    from ..viz.validate import check_path

    failed = 0
    for path in args.paths:
        try:
            reports = check_path(path)
        except (FileNotFoundError, ValueError) as exc:
            raise InputError(str(exc)) from None
        if not reports:
            raise InputError(f"{path!r} holds no SHA256SUMS, .rrd or .mcap file to check")
        for rep in reports:
            failed += not rep.ok
            detail = "; ".join(f"{kind}: {c.detail}" for kind, c in rep.checks)
            print(f"{'ok  ' if rep.ok else 'FAIL'}  {rep.path}  ({detail})")
    print(f"{'all files passed' if not failed else f'{failed} file(s) FAILED'} ({len(args.paths)} path(s) checked)")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The ``quartercar`` argument parser with its subcommands (bad arguments exit with status 2)."""
    parser = _Parser(prog="quartercar", description="MuJoCo quarter-car active-suspension studies (ARL-TR-5524)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser(
        "run", help="simulate one run and write run.json, trajectory.csv, model.xml, the logs, SHA256SUMS"
    )
    add_run_arguments(run)
    run.add_argument("--plant", default="car", help="car | rig: the quarter car, or the 2-DOF test rig (default car)")
    add_rig_arguments(run)
    run.add_argument(
        "--speed", type=_finite_float, default=10.0, metavar="MPS", help="forward speed [m/s] (default 10)"
    )
    run.add_argument("--out", default=None, metavar="DIR", help="output directory (default logs/run-...)")
    run.add_argument("--no-log", action="store_true", help="skip the logs (run.rrd, run.mcap, layout.foxglove.json)")
    run.set_defaults(func=_cmd_run)
    sweep = sub.add_parser(
        "sweep",
        help="run a user study (TOML) and write results.csv, results.parquet, figures, sweep.rrd, store.sqlite, "
        "SHA256SUMS",
    )
    sweep.add_argument("spec", metavar="SPEC.toml", help="study file (see README)")
    sweep.add_argument("--out", default=None, metavar="DIR", help="output directory (default logs/sweep-NAME)")
    _add_executor_arguments(sweep)
    sweep.set_defaults(func=_cmd_sweep)
    view = sub.add_parser("view", help="open a run's run.rrd or a study's sweep.rrd in the Rerun viewer")
    view.add_argument("path", metavar="PATH", help="run or study directory, or a .rrd/.mcap file")
    view.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead of a window")
    view.add_argument("--port", type=_port, default=None, help="viewer gRPC port (default: a free one)")
    view.add_argument("--web-viewer-port", type=_port, default=None, help="web viewer HTTP port (default: a free one)")
    view.add_argument(
        "--screenshot", default=None, metavar="PNG", help="instead: open it in a headless viewer and save a screenshot"
    )
    view.add_argument(
        "--time", type=_finite_float, default=None, metavar="S", help="sim_time [s] of the --screenshot cursor"
    )
    view.set_defaults(func=_cmd_view)
    cmp = sub.add_parser("compare-tire", help="idealized vs contact tires: figures, table, SUMMARY.md, every run")
    add_run_arguments(cmp, tire=False)
    cmp.add_argument(
        "--speeds",
        type=_float_list,
        default=(2.0, 5.0, 10.0, 20.0),
        metavar="V1,V2,...",
        help="speeds [m/s] (default 2,5,10,20); --controller takes a comma list too",
    )
    cmp.add_argument(
        "--tires",
        default=",".join(TIRE_KINDS),
        metavar="T1,T2,...",
        help=f"tire models, must include ideal (default {','.join(TIRE_KINDS)})",
    )
    cmp.add_argument(
        "--out", default=None, metavar="DIR", help="output directory (default logs/compare-tire-VEHICLE-ROAD)"
    )
    cmp.add_argument("--no-log", action="store_true", help="skip the Rerun/MCAP logs of the runs")
    cmp.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmp.set_defaults(func=_cmd_compare_tire)
    val = sub.add_parser(
        "validate-rig",
        help="run the report's controllers and roads on the 2-DOF test rig; "
        "write VALIDATION.md, checks.csv (exit 1 if a check fails)",
    )
    add_vehicle_arguments(val)
    val.add_argument(
        "--spec",
        default=None,
        metavar="RIG.toml",
        help="rig specification and [validation] plan (default: the built-in rig set up for the vehicle, "
        "and the default plan)",
    )
    val.add_argument("--masses", default=None, metavar="MODE", help="scaled | vehicle (default: the plan's, scaled)")
    val.add_argument(
        "--controllers",
        default=None,
        metavar="C1,C2,...",
        help="controllers (default: the report's five)",
    )
    val.add_argument(
        "--roads",
        default=None,
        metavar="R1,R2,...",
        help="roads, as the report's (default: curb, sine, perryman3)",
    )
    val.add_argument("--speeds", type=_float_list, default=None, metavar="V1,V2,...", help="speeds [m/s] (default 10)")
    val.add_argument("--duration", type=_finite_float, default=None, metavar="S", help="run length [s] (default 12)")
    val.add_argument("--out", default=None, metavar="DIR", help="output directory (default logs/validate-rig-VEHICLE)")
    val.add_argument(
        "--logs", action="store_true", help="also write every run (trajectory, run.rrd, run.mcap) under runs/"
    )
    val.add_argument("--show", type=int, default=10, metavar="N", help="failed checks to print (default 10)")
    _add_executor_arguments(val)
    val.set_defaults(func=_cmd_validate_rig)
    size = sub.add_parser(
        "size-rig",
        help="size the 2-DOF test rig for a test plan with a design margin; write rig.toml (a validate-rig "
        "--spec file) and SIZING.md",
    )
    size.add_argument(
        "--plan",
        default=None,
        metavar="PLAN.toml",
        help="test plan: vehicles, controllers, roads, speeds_mps, margin, drive_tolerance, duration_s, masses, seed",
    )
    size.add_argument(
        "--spec", default=None, metavar="RIG.toml", help="base rig whose servo, masses and friction are kept"
    )
    size.add_argument("--vehicles", default=None, metavar="V1,V2", help="vehicle presets (default light,heavy)")
    size.add_argument(
        "--controllers", default=None, metavar="C1,C2,...", help="controllers (default: each vehicle's default plan's)"
    )
    size.add_argument(
        "--roads", default=None, metavar="R1,R2,...", help="roads (default: the report's curb, sine and perryman3)"
    )
    size.add_argument("--speeds", type=_float_list, default=None, metavar="V1,V2,...", help="speeds [m/s] (default 10)")
    size.add_argument("--margin", type=_finite_float, default=None, metavar="M", help="design margin (default 0.25)")
    size.add_argument(
        "--tolerance", type=_finite_float, default=None, metavar="D", help="accepted drive distortion (default 0.1)"
    )
    size.add_argument(
        "--sine-tolerance",
        type=_finite_float,
        default=None,
        metavar="D",
        help="accepted distortion of a sine's drive (default 0.9: its amplitude down to a tenth)",
    )
    size.add_argument(
        "--travel",
        type=_travel,
        default=None,
        metavar="M",
        help="the vehicles' suspension travel [m]: a case whose car model needs more is not sized for "
        "(default: light 0.15, heavy 0.25; inf: every case)",
    )
    size.add_argument("--duration", type=_finite_float, default=None, metavar="S", help="run length [s] (default 12)")
    size.add_argument("--out", default=None, metavar="DIR", help="output directory (default logs/size-rig)")
    size.add_argument("--show", type=int, default=10, metavar="N", help="notes to print (default 10)")
    _add_executor_arguments(size)
    size.set_defaults(func=_cmd_size_rig)
    rep = sub.add_parser("reproduce", help="run the report's studies; write figures, results.csv, REPRODUCTION.md")
    rep.add_argument("--out", default=None, metavar="DIR", help="output directory (default logs/reproduce[-quick])")
    rep.add_argument("--quick", action="store_true", help="a reduced grid that runs in under a minute")
    rep.add_argument(
        "--profile",
        action="append",
        default=None,
        metavar="NAME",
        help="reading profile to run (repeatable; default: literal, reader and literal's single switches "
        "literal+FIELD); the first one's rows make the figures",
    )
    _add_executor_arguments(rep)
    rep.set_defaults(func=_cmd_reproduce)
    chk = sub.add_parser(
        "check",
        help="verify output folders (SHA256SUMS) and their .rrd/.mcap files with the "
        "formats' own tools; exit 1 if any fails",
    )
    chk.add_argument("paths", nargs="+", metavar="PATH", help="run or study directory, or a .rrd/.mcap file")
    chk.set_defaults(func=_cmd_check)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``quartercar`` console script; returns the exit status.

    If a log writer got stuck (a full disk, see :mod:`quartercar_mj.viz.bounded`), the
    process ends here at once (``os._exit``) rather than in exit handlers that would wait
    for it forever.
    """
    status = _main(argv)
    bounded = sys.modules.get("quartercar_mj.viz.bounded")
    if bounded is not None and bounded.STUCK:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # The Rerun SDK logs its own errors (a full disk) to stderr in several lines; the
    # command reports them in one. Its logger reads RUST_LOG once, when first used; the
    # viewer (quartercar view) and any process started later keep their messages.
    quiet = args.command != "view" and "RUST_LOG" not in os.environ
    if quiet:
        os.environ["RUST_LOG"] = "off"
    try:
        return int(args.func(args))
    except (InputError, DesignError, UnstableRunError) as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    except KeyboardInterrupt as exc:
        # A study says how many runs it stored and how to resume.
        sys.stderr.write(f"quartercar: {exc or 'interrupted'}\n")
        return 130
    except OSError as exc:
        return _fail(_os_message(exc), EXIT_BAD_INPUT if exc.errno in _BAD_PATH_ERRNOS else EXIT_ENVIRONMENT)
    except RecursionError:
        return _fail("input nested too deeply", EXIT_BAD_INPUT)
    except MemoryError:
        return _fail("out of memory", EXIT_ENVIRONMENT)
    except Exception as exc:  # a bug: still one line, named as one (the tests assert it never shows)
        return _fail(f"{INTERNAL_ERROR} {type(exc).__name__}: {exc}", EXIT_ENVIRONMENT)
    finally:
        if quiet:
            os.environ.pop("RUST_LOG", None)


# Exit status of an environment failure (full disk, permission, I/O error); 2 is bad input.
EXIT_ENVIRONMENT = 1
INTERNAL_ERROR = "internal error (please report it):"
# OSError kinds that mean a path of the user's is wrong, not the machine: bad input.
_BAD_PATH_ERRNOS = frozenset(
    {errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.ELOOP, errno.EEXIST, errno.EINVAL}
)


def _os_message(exc: OSError) -> str:
    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        what += " (the disk is full: nothing was left behind that looks complete)"
    name = exc.filename if exc.filename is not None else None
    return f"{what}: {str(name)!r}" if name is not None else what


def _fail(message: str, status: int) -> int:
    """Write ``quartercar: error: MESSAGE`` as one line (newlines folded) and return ``status``."""
    sys.stderr.write(f"quartercar: error: {' '.join(str(message).split())}\n")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
