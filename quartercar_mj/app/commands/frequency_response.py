"""``quartercar frequency-response``: closed-loop transmissibility from road height, analytic and measured."""

from __future__ import annotations

import argparse

from ..args import add_controller_arguments, add_out_arguments, add_vehicle_arguments, finite_float, float_list


def add_common(p: argparse.ArgumentParser) -> None:
    """Vehicle, controllers, control period and speed (shared with ``random-road``)."""
    add_vehicle_arguments(p)
    p.add_argument(
        "--controller",
        default="passive,lqr",
        help="comma list of controllers with a linear law (default passive,lqr; see docs/controllers.md)",
    )
    add_controller_arguments(p)
    p.add_argument(
        "--control-dt", type=finite_float, default=0.01, metavar="S", help="control period [s] (default 0.01)"
    )
    p.add_argument("--speed", type=finite_float, default=10.0, metavar="V", help="forward speed [m/s] (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed (a GPC's identification; default 0)")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``frequency-response`` and its options; return its parser."""
    p = subparsers.add_parser(
        "frequency-response",
        help="closed-loop transmissibility road -> chassis acc. (and Wk), travel, tire load: analytic and "
        "MuJoCo stepped sine; Bode figures with the invariant points",
    )
    add_common(p)
    p.add_argument("--f-min", type=finite_float, default=0.1, metavar="HZ", help="analytic from [Hz] (default 0.1)")
    p.add_argument(
        "--f-max", type=finite_float, default=50.0, metavar="HZ", help="analytic to [Hz] (default 50, Nyquist)"
    )
    p.add_argument("--points", type=int, default=200, metavar="N", help="analytic frequencies, log-spaced (200)")
    p.add_argument(
        "--measured",
        type=float_list,
        default=None,
        metavar="F1,F2,...",
        help="stepped-sine frequencies [Hz] (default 0.5,1,2,5,8,15,20 and both invariant points; "
        "at most 1/(4 control-dt)); 'none' for none",
    )
    p.add_argument("--source", default="both", help="analytic | measured | both (default both)")
    p.add_argument(
        "--amplitude", type=finite_float, default=1e-3, metavar="M", help="stepped-sine road amplitude [m] (1e-3)"
    )
    p.add_argument("--settle", type=finite_float, default=8.0, metavar="S", help="settling time before the fit [s] (8)")
    add_out_arguments(p, "logs/frequency-response-VEHICLE-CONTROLLERS")
    p.set_defaults(func=handle)
    return p


def specs_from_args(args: argparse.Namespace) -> list:
    """One :class:`RunSpec` per controller of ``--controller``."""
    import dataclasses

    from ...errors import InputError
    from ...params import vehicle
    from ...registry import check_controller_name
    from ...spec import RunSpec
    from ..args import controller_spec_from_args, name_list

    try:
        names = name_list(args.controller)
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"argument --controller: {exc}") from None
    if not names:
        raise InputError("--controller needs at least one controller")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # the same rows twice in the table, as a study's speed listed twice would be
        raise InputError(f"--controller lists {', '.join(twice)} more than once")
    for n in names:
        check_controller_name(n)
    veh = vehicle(args.vehicle, **dict(args.overrides))
    args.controller = names[0]
    cs = controller_spec_from_args(args)
    return [
        RunSpec(
            vehicle=veh,
            speed_mps=args.speed,
            controller=dataclasses.replace(cs, name=n),
            control_dt_s=args.control_dt,
            seed=args.seed,
        )
        for n in names
    ]


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar frequency-response``; return the exit status."""
    from pathlib import Path

    import numpy as np

    from ...errors import InputError
    from ...frequency_response import agreement, check_frequencies, invariant_points, table
    from ..bench import write_frequency_response

    if args.source not in ("analytic", "measured", "both"):
        raise InputError(f"--source {args.source!r}: choose analytic, measured or both")
    if args.points < 2:
        raise InputError(f"--points {args.points} must be >= 2")
    if not 0 < args.f_min < args.f_max:
        raise InputError(f"--f-min {args.f_min:g} and --f-max {args.f_max:g} must satisfy 0 < f-min < f-max")
    specs = specs_from_args(args)
    veh = specs[0].vehicle
    inv = invariant_points(veh)
    fa = np.geomspace(args.f_min, args.f_max, args.points) if args.source != "measured" else np.zeros(0)
    if args.measured is None:
        fm = np.array(sorted([0.5, 1.0, 2.0, 5.0, 8.0, 15.0, 20.0, inv["f1_Hz"], inv["f2_Hz"]]))
        fm = fm[fm <= 0.25 / args.control_dt]
    else:
        fm = np.array(args.measured, float)
    if args.source == "analytic":
        fm = np.zeros(0)
    # Every frequency checked before the first run.
    if fa.size:
        check_frequencies(fa, args.control_dt, measured=False)
    if fm.size:
        check_frequencies(fm, args.control_dt, measured=True)
    rows: list[dict] = []
    lines = [f"# Frequency response: {veh.name} vehicle, control period {args.control_dt:g} s", ""]
    lines.append(
        f"Invariant points (no tire damping): f1 = {inv['f1_Hz']:.4f} Hz, chassis acc. k_t/m_s = "
        f"{inv['acc_at_f1']:.4g} 1/s^2 per m; f2 = {inv['f2_Hz']:.4f} Hz, travel (m_s+m_u)/m_s = "
        f"{inv['travel_at_f2']:.5g} m/m"
        + (f" (tire damping c_u = {veh.c_u_Nspm:g} N s/m moves them)" if veh.c_u_Nspm else "")
    )
    lines.append("")
    sat: list[str] = []
    lines += ["| controller | f [Hz] | |acc| | |travel| | max dev. magnitude | max dev. phase [deg] | peak force [N] |"]
    lines += ["|---|---|---|---|---|---|---|"]
    for spec in specs:
        ctrl_rows, points, ctrl = table(spec, fa, fm, amplitude_m=args.amplitude, settle_s=args.settle)
        rows += ctrl_rows
        for pt in points:
            dm, dp = agreement(veh, ctrl, args.control_dt, pt) if fa.size else (float("nan"), float("nan"))
            lines.append(
                f"| {spec.controller.name} | {pt.freq_Hz:.4g} | {abs(pt.values['chassis_acc']):.5g} | "
                f"{abs(pt.values['susp_travel']):.5g} | {dm:.2e} | {dp:.3f} | {pt.peak_command_N:.4g} |"
            )
            if pt.saturated:
                sat.append(
                    f"- {spec.controller.name}: saturated at {pt.freq_Hz:g} Hz (peak command "
                    f"{pt.peak_command_N:.4g} N > limit {pt.force_limit_N:.4g} N)"
                )
    lines += ["", *(sat or ["No measured point saturated the actuator."])]
    names = "_".join(s.controller.name for s in specs)
    out = Path(args.out) if args.out else Path("logs") / f"frequency-response-{veh.name}-{names}"
    write_frequency_response(out, veh, rows, "\n".join(lines) + "\n", force=args.force)
    print("\n".join(lines))
    print(f"{out}: frequency-response.csv, SUMMARY.md, {len(list(out.glob('bode-*.png')))} figures")
    return 0
