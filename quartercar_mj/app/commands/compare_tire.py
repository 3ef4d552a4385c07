"""``quartercar compare-tire``: idealized vs contact tires (``quartercar_mj.app.compare_tire`` writes the folder)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ...choices import TIRE_KINDS
from ...errors import InputError
from ..args import add_out_arguments, add_run_arguments, float_list, name_list, spec_from_args


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``compare-tire`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser("compare-tire", help="idealized vs contact tires: figures, table, SUMMARY.md, every run")
    add_run_arguments(p, tire=False)
    p.add_argument(
        "--speeds",
        type=float_list,
        default=(2.0, 5.0, 10.0, 20.0),
        metavar="V1,V2,...",
        help="speeds [m/s] (default 2,5,10,20); --controller takes a comma list too",
    )
    p.add_argument(
        "--tires",
        type=name_list,
        default=",".join(TIRE_KINDS),
        metavar="T1,T2,...",
        help=f"tire models, must include ideal (default {','.join(TIRE_KINDS)})",
    )
    add_out_arguments(p, "logs/compare-tire-VEHICLE-ROAD-CONTROLLERS-HASH")
    p.add_argument("--no-log", action="store_true", help="skip the Rerun/MCAP logs of the runs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar compare-tire`` with its parsed options; return the exit status."""
    from ...atomic import check_output_dir
    from ...registry import check_controller_name
    from ...tire_comparison import TireComparison
    from ..compare_tire import comparison_key, write_comparison
    from ..names import default_out

    if args.mjcf is not None:
        raise InputError("--mjcf is not an option of compare-tire: each tire model is built from its own MJCF")
    try:
        names = name_list(args.controller)
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"argument --controller: {exc}") from None
    for name in names:
        check_controller_name(name)
    tires = args.tires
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
    key = comparison_key(cmp)
    ctrls = "_".join(c.name for c in cmp.controllers)
    out = Path(args.out) if args.out else default_out("compare-tire", cmp.vehicle.name, cmp.road.kind, ctrls, key=key)
    check_output_dir(out, "compare-tire", key, args.force)  # before the runs, not after
    write_comparison(cmp, out, log=not args.no_log, progress=not args.no_progress, force=args.force)
    print((out / "SUMMARY.md").read_text())
    print(
        f"{out}: comparison.csv, SUMMARY.md, {len(list(out.glob('*.png')))} figures, "
        f"{len(cmp.controllers) * len(cmp.speeds_mps) * len(cmp.tires)} runs under runs/"
    )
    return 0
