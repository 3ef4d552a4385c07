"""``quartercar validate-rig``: the 2-DOF test rig against its specification
(``quartercar_mj.app.validate_rig`` writes the folder)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..args import (
    add_executor_arguments,
    add_out_arguments,
    add_trust_arguments,
    add_vehicle_arguments,
    finite_float,
    float_list,
    name_list,
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``validate-rig`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "validate-rig",
        help="run the report's controllers and roads on the 2-DOF test rig; "
        "write VALIDATION.md, checks.csv (exit 1 if a check fails)",
    )
    add_vehicle_arguments(p)
    p.add_argument(
        "--spec",
        default=None,
        metavar="RIG.toml",
        help="rig specification and [validation] plan (default: the built-in rig set up for the vehicle, "
        "and the default plan)",
    )
    p.add_argument("--masses", default=None, metavar="MODE", help="scaled | vehicle (default: the plan's, scaled)")
    p.add_argument(
        "--controllers",
        type=name_list,
        default=None,
        metavar="C1,C2,...",
        help="controllers (default: the report's five)",
    )
    p.add_argument(
        "--roads",
        type=name_list,
        default=None,
        metavar="R1,R2,...",
        help="roads, as the report's (default: curb, sine, perryman3)",
    )
    p.add_argument("--speeds", type=float_list, default=None, metavar="V1,V2,...", help="speeds [m/s] (default 10)")
    p.add_argument("--duration", type=finite_float, default=None, metavar="S", help="run length [s] (default 12)")
    add_out_arguments(p, "logs/validate-rig-VEHICLE-HASH")
    p.add_argument(
        "--logs", action="store_true", help="also write every run (trajectory, run.rrd, run.mcap) under runs/"
    )
    p.add_argument("--show", type=int, default=10, metavar="N", help="failed checks to print (default 10)")
    add_executor_arguments(p)
    add_trust_arguments(p)
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar validate-rig`` with its parsed options; return the exit status."""
    from ...atomic import check_output_dir
    from ...params import vehicle
    from ...rig.plan import default_controllers
    from ...rig.report import summary_line
    from ...rig.toml import load_rig_toml, plan_from
    from ...rig.validate import validate_rig
    from ...rig_spec import check_carriages, configuration
    from ...spec import RoadSpec, digest
    from ...studies.execute import make_executor
    from ..names import default_out
    from ..validate_rig import write_validation

    veh = vehicle(args.vehicle, **dict(args.overrides))
    # A rig file's fields are changes to the vehicle's default configuration (the rig a
    # `run --plant rig` and a sweep use); a plan's, to ValidationPlan()'s.
    base = configuration(veh.name)
    rig, fields = load_rig_toml(args.spec, base, args.allow_modules) if args.spec else (base, {})
    fields.setdefault("controllers", default_controllers(veh.name))
    names = args.controllers
    roads = [RoadSpec(r) for r in args.roads] if args.roads is not None else None
    plan = plan_from(
        fields,
        controllers=tuple(names) if names is not None else None,
        roads=tuple(roads) if roads is not None else None,
        speeds_mps=tuple(args.speeds) if args.speeds is not None else None,
        masses=args.masses,
        duration_s=args.duration,
    )
    check_carriages(veh, rig, plan.masses)  # an unscaled vehicle above the carriages: refused
    key = digest(veh, rig.to_dict(), plan)  # a bilateral rig's key as before its tire option
    out = Path(args.out) if args.out else default_out("validate-rig", veh.name, key=key)
    check_output_dir(out, "validate-rig", key, args.force)  # before the runs, not after
    with make_executor(args.scheduler, args.workers) as executor:
        result = validate_rig(veh, rig, plan, progress=not args.no_progress, keep_results=args.logs, executor=executor)
    paths = write_validation(result, out, logs=args.logs, key=key, force=args.force)
    n_fail = len(result.failed())
    print(f"{out}: rig validation of the {veh.name} vehicle ({plan.masses} masses): {summary_line(result)}")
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
