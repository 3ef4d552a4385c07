"""``quartercar random-road``: RMS responses to ISO 8608 roads by covariance, and by Monte Carlo."""

from __future__ import annotations

import argparse

from ..args import add_out_arguments, finite_float, name_list
from .frequency_response import add_common, specs_from_args


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``random-road`` and its options; return its parser."""
    p = subparsers.add_parser(
        "random-road",
        help="RMS chassis acc. (and Wk), travel, tire load on ISO 8608 roads A-H: discrete Lyapunov "
        "covariance, beside MuJoCo Monte Carlo with a 95 %% interval",
    )
    add_common(p)
    p.add_argument("--classes", type=name_list, default="A,B,C,D,E,F,G,H", help="ISO 8608 classes (default A-H)")
    p.add_argument(
        "--monte-carlo", type=int, default=0, metavar="N", help="MuJoCo runs per class (road seeds; 0: none)"
    )
    p.add_argument(
        "--duration", type=finite_float, default=30.0, metavar="S", help="each Monte-Carlo run [s] (default 30)"
    )
    add_out_arguments(p, "logs/random-road-VEHICLE-CONTROLLERS")
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar random-road``; return the exit status."""
    from pathlib import Path

    from ...covariance import rms_table
    from ...errors import InputError
    from ...frequency_response import controller_for, law_of
    from ..bench import write_random_road

    if args.monte_carlo != 0 and args.monte_carlo < 2:
        raise InputError(f"--monte-carlo {args.monte_carlo} must be 0 or >= 2 (the interval needs a spread)")
    twice = sorted({c for c in args.classes if args.classes.count(c) > 1})
    if twice:  # each class's rows would stand twice in random-road.csv
        raise InputError(f"--classes lists {', '.join(twice)} more than once")
    specs = specs_from_args(args)
    ctrls = [controller_for(s) for s in specs]
    for c in ctrls:
        law_of(c)  # every law checked before the first run
    rows: list[dict] = []
    for spec, ctrl in zip(specs, ctrls, strict=True):
        rows += rms_table(spec, ctrl, args.classes, args.monte_carlo, args.duration)
    lines = [
        f"# Random roads: {specs[0].vehicle.name} vehicle at {args.speed:g} m/s, control period {args.control_dt:g} s",
        "",
        "| controller | class | quantity | covariance | Monte Carlo [95 % interval] |",
        "|---|---|---|---|---|",
    ]
    cov = {(r["controller"], r["iso_class"], r["quantity"]): r for r in rows if r["source"] == "covariance"}
    mc = {(r["controller"], r["iso_class"], r["quantity"]): r for r in rows if r["source"].startswith("monte_carlo")}
    for key, r in cov.items():
        m = mc.get(key)
        mtxt = f"{m['rms']:.4g} [{m['low_95']:.4g}, {m['high_95']:.4g}]" if m else "-"
        if m and m["source"].endswith("saturated"):
            mtxt += " (actuator saturated: not the linear law)"
        lines.append(f"| {key[0]} | {key[1]} | {key[2]} | {r['rms']:.4g} | {mtxt} |")
    names = "_".join(s.controller.name for s in specs)
    out = Path(args.out) if args.out else Path("logs") / f"random-road-{specs[0].vehicle.name}-{names}"
    write_random_road(out, rows, "\n".join(lines) + "\n", force=args.force)
    print("\n".join(lines))
    print(f"{out}: random-road.csv, SUMMARY.md")
    return 0
