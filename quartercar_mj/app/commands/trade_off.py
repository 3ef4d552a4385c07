"""``quartercar trade-off``: the comfort / working-space / road-holding carpet over each controller's weight."""

from __future__ import annotations

import argparse

from ..args import (
    add_controller_arguments,
    add_executor_arguments,
    add_out_arguments,
    add_vehicle_arguments,
    finite_float,
    positive_int,
)


def _weight(text: str) -> tuple[str, str, float, float]:
    """``CONTROLLER=PARAM:LOW:HIGH`` (argparse type)."""
    name, eq, rest = text.partition("=")
    parts = rest.split(":")
    if not eq or not name.strip() or len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not CONTROLLER=PARAM:LOW:HIGH, e.g. lqr=r:0.01:1000")
    try:
        lo, hi = float(parts[1]), float(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: LOW and HIGH must be numbers") from None
    return name.strip(), parts[0].strip(), lo, hi


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``trade-off`` and its options; return its parser."""
    p = subparsers.add_parser(
        "trade-off",
        help="carpet of Wk RMS chassis acc. against RMS travel and dynamic tire load over each controller's "
        "weight on an ISO 8608 road: MuJoCo runs in a resumable store, covariance beside them",
    )
    add_vehicle_arguments(p)
    p.add_argument(
        "--controller",
        default="passive,lqr,lqr-preview",
        help="comma list of controllers (default passive,lqr,lqr-preview); a controller without a default "
        "weight parameter needs --weight",
    )
    p.add_argument(
        "--weight",
        action="append",
        type=_weight,
        default=[],
        metavar="CTRL=PARAM:LOW:HIGH",
        help="the swept parameter of CTRL and its range (repeatable): a numeric controller option (r, q, ...), "
        "params.NAME of a user's controller or vehicle.FIELD (default passive vehicle.c_s_Nspm 0.25-4x the "
        "vehicle's; LQR and GPC r 0.01-1000)",
    )
    add_controller_arguments(p)
    p.add_argument("--road-class", default="C", metavar="A-H", help="ISO 8608 class (default C)")
    p.add_argument("--speed", type=finite_float, default=20.0, metavar="V", help="forward speed [m/s] (default 20)")
    p.add_argument("--points", type=positive_int, default=5, metavar="N", help="values per sweep, log-spaced (5)")
    p.add_argument("--seeds", type=positive_int, default=2, metavar="N", help="road seeds per point, >= 2 (2)")
    p.add_argument("--duration", type=finite_float, default=15.0, metavar="S", help="each run [s] (default 15)")
    p.add_argument("--settle", type=finite_float, default=5.0, metavar="S", help="left out of the RMS [s] (5)")
    add_out_arguments(p, "logs/trade-off-VEHICLE-CLASS-SPEED; resumed if it holds the same carpet")
    add_executor_arguments(p)
    p.set_defaults(func=handle)
    return p


def trade_off_from_args(args: argparse.Namespace):
    """The :class:`~quartercar_mj.tradeoff.TradeOff` the options describe."""
    from ...errors import InputError
    from ...params import vehicle
    from ...registry import check_controller_name
    from ...tradeoff import TradeOff, WeightSweep, default_sweep
    from ..args import controller_spec_from_args, name_list

    try:
        names = name_list(args.controller)
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"argument --controller: {exc}") from None
    for n in names:
        check_controller_name(n)
    weights = {}
    for ctrl, param, lo, hi in args.weight:
        if ctrl not in names:
            raise InputError(f"--weight {ctrl}=...: {ctrl!r} is not in --controller {','.join(names)}")
        if ctrl in weights:
            raise InputError(f"--weight given twice for {ctrl!r}")
        weights[ctrl] = WeightSweep(ctrl, param, lo, hi)
    veh = vehicle(args.vehicle, **dict(args.overrides))
    args.controller = names[0] if names else "passive"
    base = controller_spec_from_args(args)
    sweeps = tuple(weights.get(n) or default_sweep(n, veh) for n in names)
    return TradeOff(
        vehicle=veh,
        iso_class=args.road_class,
        speed_mps=args.speed,
        sweeps=sweeps,
        points=args.points,
        seeds=tuple(range(args.seeds)),
        duration_s=args.duration,
        settle_s=args.settle,
        base=base,
    )


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar trade-off``; return the exit status."""
    from pathlib import Path

    from ...registry import make_controller
    from ..study_dir import report_outcome
    from ..tradeoff import write_trade_off

    trade = trade_off_from_args(args)
    for sweep in trade.sweeps:  # every point's design checked before the first run
        for _, cs, veh in trade.point_specs(sweep):
            make_controller(cs, veh, trade.control_dt_s)
    out = (
        Path(args.out)
        if args.out
        else Path("logs") / f"trade-off-{trade.vehicle.name}-{trade.iso_class}-{trade.speed_mps:g}mps"
    )
    outcomes: list = []
    out, rows = write_trade_off(
        trade,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        on_outcome=outcomes.append,
        force=args.force,
    )
    print((out / "SUMMARY.md").read_text(), end="")
    print(f"{out}: trade-off.csv, trade-off.png, SUMMARY.md, store.sqlite ({len(rows)} rows)")
    return report_outcome(outcomes)
