"""``quartercar size-rig``: the rig a test plan needs (``quartercar_mj.app.size_rig`` writes the folder)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..args import add_executor_arguments, add_out_arguments, add_trust_arguments, finite_float, float_list, name_list


def _travel(text: str) -> float:
    """A suspension travel [m]: a number > 0, or ``inf`` (no limit)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if math.isnan(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number > 0 [m] or inf")
    return value


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``size-rig`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "size-rig",
        help="size the 2-DOF test rig for a test plan with a design margin; write rig.toml (a validate-rig "
        "--spec file) and SIZING.md",
    )
    p.add_argument(
        "--plan",
        default=None,
        metavar="PLAN.toml",
        help="test plan: vehicles, controllers, roads, speeds_mps, margin, drive_tolerance, duration_s, masses, seed",
    )
    p.add_argument(
        "--spec", default=None, metavar="RIG.toml", help="base rig whose servo, masses and friction are kept"
    )
    p.add_argument(
        "--vehicles", type=name_list, default=None, metavar="V1,V2", help="vehicle presets (default light,heavy)"
    )
    p.add_argument(
        "--controllers",
        type=name_list,
        default=None,
        metavar="C1,C2,...",
        help="controllers (default: each vehicle's default plan's)",
    )
    p.add_argument(
        "--roads",
        type=name_list,
        default=None,
        metavar="R1,R2,...",
        help="roads (default: the report's curb, sine and perryman3)",
    )
    p.add_argument("--speeds", type=float_list, default=None, metavar="V1,V2,...", help="speeds [m/s] (default 10)")
    p.add_argument("--margin", type=finite_float, default=None, metavar="M", help="design margin (default 0.25)")
    p.add_argument(
        "--tolerance", type=finite_float, default=None, metavar="D", help="accepted drive distortion (default 0.1)"
    )
    p.add_argument(
        "--sine-tolerance",
        type=finite_float,
        default=None,
        metavar="D",
        help="accepted distortion of a sine's drive (default 0.9: its amplitude down to a tenth)",
    )
    p.add_argument(
        "--travel",
        type=_travel,
        default=None,
        metavar="M",
        help="the vehicles' suspension travel [m]: a case whose car model needs more is not sized for "
        "(default: light 0.15, heavy 0.25; inf: every case)",
    )
    p.add_argument("--duration", type=finite_float, default=None, metavar="S", help="run length [s] (default 12)")
    add_out_arguments(p, "logs/size-rig-VEHICLES-HASH")
    p.add_argument("--show", type=int, default=10, metavar="N", help="notes to print (default 10)")
    add_executor_arguments(p)
    add_trust_arguments(p)
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar size-rig`` with its parsed options; return the exit status."""
    from ...atomic import check_output_dir
    from ...rig.sizing import size_rig, sizing_base
    from ...rig.toml import load_rig_toml, load_sizing_toml, sizing_plan_from
    from ...spec import RoadSpec, digest
    from ...studies.execute import make_executor
    from ..names import default_out
    from ..size_rig import write_sizing

    fields = load_sizing_toml(args.plan, args.allow_modules) if args.plan else {}

    plan = sizing_plan_from(
        fields,
        vehicles=args.vehicles,
        controllers=args.controllers,
        roads=tuple(RoadSpec(r) for r in args.roads) if args.roads is not None else None,
        speeds_mps=tuple(args.speeds) if args.speeds is not None else None,
        margin=args.margin,
        drive_tolerance=args.tolerance,
        sine_drive_tolerance=args.sine_tolerance,
        suspension_travel_m=args.travel,
        duration_s=args.duration,
    )
    # A base rig file's fields replace those of the plan's default base (sizing_base, what
    # size_rig(plan) starts from too), not RigSpec()'s.
    base = load_rig_toml(args.spec, sizing_base(plan.vehicles), args.allow_modules)[0] if args.spec else None
    key = digest(plan, base)
    out = Path(args.out) if args.out else default_out("size-rig", "_".join(plan.vehicles), key=key)
    check_output_dir(out, "size-rig", key, args.force)  # before the runs, not after
    with make_executor(args.scheduler, args.workers) as executor:
        sizing = size_rig(plan, base, executor=executor, progress=not args.no_progress)
    paths = write_sizing(sizing, out, key, args.force)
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
