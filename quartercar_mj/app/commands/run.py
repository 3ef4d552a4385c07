"""``quartercar run``: one simulation, written to a run folder (``quartercar_mj.app.output``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...choices import TIRE_SIDES
from ..args import (
    add_link_arguments,
    add_out_arguments,
    add_plant_option_arguments,
    add_rig_arguments,
    add_run_arguments,
    finite_float,
    spec_from_args,
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``run`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "run", help="simulate one run and write run.json, trajectory.csv, model.xml, the logs, SHA256SUMS"
    )
    add_run_arguments(p)
    p.add_argument("--plant", default="car", help="car | rig: the quarter car, or the 2-DOF test rig (default car)")
    add_rig_arguments(p)
    p.add_argument(
        "--bump-stop",
        action="store_true",
        help="end stops at the vehicle's stated suspension stroke on the idealized car (default: none, as the report)",
    )
    p.add_argument(
        "--tire-spring",
        choices=TIRE_SIDES,
        default="bilateral",
        help="the idealized car's tire spring: bilateral (default, the report's: it can pull) or unilateral "
        "(it leaves the road); the rig's is its rig file's tire = \"unilateral\"",
    )
    add_link_arguments(p)
    add_plant_option_arguments(p)
    p.add_argument("--speed", type=finite_float, default=10.0, metavar="MPS", help="forward speed [m/s] (default 10)")
    add_out_arguments(p, "logs/run-VEHICLE-ROAD-CONTROLLER-SPEEDmps[-TIRE]-HASH")
    p.add_argument("--no-log", action="store_true", help="skip the logs (run.rrd, run.mcap, layout.foxglove.json)")
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar run`` with its parsed options; return the exit status."""
    from ...atomic import check_output_dir
    from ...identification import unsupported_identifications
    from ...limits import summary
    from ...sim import simulate
    from ..names import default_out
    from ..output import write_run

    spec = spec_from_args(args, args.speed)
    key = spec.key()
    if args.out:
        out = Path(args.out)
    else:
        prefix = "rig" if spec.plant == "rig" else "run"
        tire = spec.tire if spec.tire != "ideal" else ""
        out = default_out(
            prefix, spec.vehicle.name, spec.road.kind, spec.controller.name, f"{args.speed:g}mps", tire, key=key
        )
    check_output_dir(out, "run", key, args.force)  # before the run, not after
    result = simulate(spec)
    write_run(result, out, log=not args.no_log, force=args.force)
    m = result.metrics
    print(
        f"{out}: {spec.vehicle.name} {spec.road.kind} {args.speed:g} m/s {spec.controller.name}: "
        f"rms zdd_s {m['rms_zdd_s_mps2']:.3f} m/s^2, peak susp travel {m['peak_susp_travel_m']:.4f} m, "
        f"peak tire force {m['peak_tire_force_N']:.1f} N ({result.wall_time_s:.2f} s wall); "
        f"{summary(result.limits)}"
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
