"""``quartercar hil serve`` and ``quartercar hil control``: the plant and the controller in
two processes over UDP (``quartercar_mj.hil``; the protocol is docs/hil.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...choices import ROAD_KINDS
from ..args import (
    add_controller_arguments,
    add_link_arguments,
    add_out_arguments,
    add_rig_arguments,
    add_vehicle_arguments,
    controller_spec_from_args,
    finite_float,
    float_list,
    name_list,
    port_type,
    positive_int,
    spec_from_args,
)

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 47230
# hil serve's exit status after a safe stop on Ctrl-C or TERM (a shell's 128 + SIGINT).
EXIT_INTERRUPTED = 130
# The report's controllers, the link map's default.
MAP_CONTROLLERS = ("passive", "lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")


_port = port_type(0)  # a UDP port number; 0: any free one


def _add_plant_arguments(s: argparse.ArgumentParser, plant: str = "car") -> None:
    """The run options of the plant side (``hil serve``, ``hil map``)."""
    add_vehicle_arguments(s)
    s.add_argument("--road", default="curb", help=f"road: {' | '.join(ROAD_KINDS)} (default curb)")
    s.add_argument("--road-csv", default=None, metavar="PATH", help="profile file for --road csv")
    s.add_argument("--iso-class", default="D", help="ISO 8608 class of the perryman3 stand-in (default D)")
    s.add_argument("--sine-wavelength", type=finite_float, default=1.0, metavar="M", help="sine road wavelength [m]")
    s.add_argument("--duration", type=finite_float, default=12.0, metavar="S", help="run length [s] (default 12)")
    s.add_argument("--seed", type=int, default=0, help="seed for every random element (default 0)")
    s.add_argument(
        "--control-dt", type=finite_float, default=0.01, metavar="S", help="control period [s] (default 0.01: 100 Hz)"
    )
    s.add_argument("--physics-dt", type=finite_float, default=None, metavar="S", help="MuJoCo step [s]")
    s.add_argument("--mjcf", default=None, metavar="PATH", help="alternative MJCF scene for the model")
    s.add_argument("--plant", default=plant, help=f"car | rig (default {plant})")
    add_rig_arguments(s)
    s.add_argument("--speed", type=finite_float, default=10.0, metavar="MPS", help="forward speed [m/s] (default 10)")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``hil`` (``serve``, ``control``) to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser("hil", help="hardware in the loop: plant and controller in two processes over UDP")
    sub = p.add_subparsers(dest="hil_command", required=True, metavar="serve|control|map")

    s = sub.add_parser("serve", help="the plant: step the model paced to the wall clock, the controller over UDP")
    _add_plant_arguments(s)
    add_link_arguments(s)
    add_out_arguments(s, "logs/hil-VEHICLE-ROAD-CONTROLLER-SPEEDmps-HASH")
    s.add_argument("--no-log", action="store_true", help="skip the logs (run.rrd, run.mcap, layout.foxglove.json)")
    s.add_argument("--host", default=LOOPBACK, help=f"address to listen on (default {LOOPBACK}; another warns)")
    s.add_argument("--port", type=_port, default=DEFAULT_PORT, help=f"UDP port (default {DEFAULT_PORT}; 0: any free)")
    s.add_argument("--lockstep", action="store_true", help="no wall clock: wait for every reply (as quartercar run)")
    s.add_argument(
        "--realtime",
        action="store_true",
        help="ask for SCHED_FIFO and mlockall for the paced run (off by default: on a shared machine a "
        "real-time process takes the CPU from everything else)",
    )
    s.add_argument(
        "--deadline",
        type=finite_float,
        default=None,
        metavar="S",
        help="a reply counts if it arrives this long after the tick's start (default half the control period)",
    )
    s.add_argument(
        "--max-misses",
        type=positive_int,
        default=10,
        metavar="N",
        help="consecutive missed replies before the safe stop (default 10)",
    )
    s.add_argument(
        "--on-miss", default="hold", choices=("hold", "zero"), help="force on a missed reply (default hold the last)"
    )
    s.add_argument(
        "--wait", type=finite_float, default=30.0, metavar="S", help="wait for the controller's hello (default 30)"
    )
    s.set_defaults(func=handle)

    c = sub.add_parser("control", help="the controller: answer a hil serve plant's measurements")
    c.add_argument("--host", default=LOOPBACK, help=f"the plant's address (default {LOOPBACK})")
    # The plant's port is a real one: 0 ("any free") names no plant to send to.
    c.add_argument(
        "--port", type=port_type(1), default=DEFAULT_PORT, help=f"the plant's UDP port (default {DEFAULT_PORT})"
    )
    c.add_argument(
        "--controller", default="passive", help="a built-in controller, an installed one, or module:callable"
    )
    add_controller_arguments(c)
    c.add_argument("--wait", type=finite_float, default=30.0, metavar="S", help="wait for the plant (default 30)")
    c.set_defaults(func=handle)

    m = sub.add_parser(
        "map", help="each controller's objective against an injected latency and loss rate (no real time)"
    )
    _add_plant_arguments(m, plant="rig")
    m.add_argument(
        "--controllers",
        type=name_list,
        default=MAP_CONTROLLERS,
        metavar="A,B",
        help=f"controllers (default the report's: {','.join(MAP_CONTROLLERS)})",
    )
    m.add_argument(
        "--max-latency-ticks", type=int, default=5, metavar="N", help="latencies 0..N control ticks (default 5)"
    )
    m.add_argument(
        "--loss-rates",
        type=float_list,
        default=(0.05, 0.1, 0.2, 0.3, 0.5),
        metavar="P,Q",
        help="loss rates in [0, 1) (default 0.05,0.1,0.2,0.3,0.5)",
    )
    add_out_arguments(m, "logs/hil-map-VEHICLE-ROAD-SPEEDmps-HASH")
    m.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar hil serve`` or ``hil control``; return the exit status."""
    if args.hil_command == "control":
        return _control(args)
    if args.hil_command == "map":
        return _map(args)
    return _serve(args)


def _control(args: argparse.Namespace) -> int:
    from ...hil.client import PlantLost, run_controller
    from ...registry import check_controller_name

    spec = controller_spec_from_args(args)
    # A name that is no controller is refused at once, not after waiting for a plant (the
    # design itself needs the plant's vehicle and rate, so it waits for the handshake).
    check_controller_name(spec.name)
    if args.host != LOOPBACK:
        print(f"quartercar: warning: talking to {args.host}, not loopback", file=sys.stderr)
    try:
        reason = run_controller(spec, args.host, args.port, wait_s=args.wait)
    except PlantLost as exc:
        print(f"quartercar: hil control: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("quartercar: hil control: interrupted; the plant was told (BYE) and stops safely", file=sys.stderr)
        return 130
    print(f"hil control: {args.controller}: the plant ended the run ({reason})")
    return 0


def _map(args: argparse.Namespace) -> int:
    from ...errors import InputError
    from ...hil.study import link_map
    from ...link import check_link
    from ...spec import digest
    from ..hil_map import write_link_map
    from ..names import default_out

    if not 0 <= args.max_latency_ticks <= 100:
        raise InputError(f"--max-latency-ticks {args.max_latency_ticks} must be in 0..100")
    if len(args.loss_rates) > 20:
        raise InputError(f"--loss-rates gives {len(args.loss_rates)} rates, more than 20")
    for rate in args.loss_rates:
        check_link(0, rate)
    if not args.controllers or len(args.controllers) > 10:
        raise InputError("--controllers must name 1 to 10 controllers")
    base = _controller_defaults(args)
    specs = [
        spec_from_args(argparse.Namespace(**{**vars(base), "controller": name}), args.speed)
        for name in args.controllers
    ]
    latencies = list(range(args.max_latency_ticks + 1))
    key = digest("hil-map", [sp.key() for sp in specs], latencies, list(args.loss_rates))
    first = specs[0]
    out = (
        Path(args.out)
        if args.out
        else default_out("hil-map", first.vehicle.name, first.road.kind, f"{args.speed:g}mps", key=key)
    )
    from ...atomic import check_output_dir

    check_output_dir(out, "hil-map", key, args.force)
    points = link_map(specs, latencies, args.loss_rates)
    title = (
        f"{'rig' if first.plant == 'rig' else 'car'} {first.vehicle.name}, {first.road.kind}, {args.speed:g} m/s, "
        f"{first.duration_s:g} s, seed {first.seed}: J / J_open against the link"
    )
    write_link_map(out, key, args.force, specs, latencies, args.loss_rates, points, title)
    for name in args.controllers:
        mine = [p for p in points if p.controller == name]
        cells = ", ".join(
            f"{'L' + str(p.latency_ticks) if not p.loss_rate else f'p{p.loss_rate:g}'} {p.ratio:.3g}"
            if p.status == "ok"
            else f"{'L' + str(p.latency_ticks) if not p.loss_rate else f'p{p.loss_rate:g}'} {p.status}"
            for p in mine
        )
        print(f"{name}: J/J_open {cells}")
    print(f"{out}: link-map.csv, link-map.png")
    return 0


def _controller_defaults(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with the controller options' defaults (the controller is the other process's)."""
    p = argparse.ArgumentParser(add_help=False)
    add_controller_arguments(p)
    merged = vars(p.parse_args([])) | vars(args)
    merged.setdefault("controller", "passive")
    return argparse.Namespace(**merged)


def _serve(args: argparse.Namespace) -> int:
    import dataclasses
    import signal
    import socket

    from ...atomic import check_output_dir
    from ...errors import InputError
    from ...hil.plant import MALFORMED, RemoteController, SafeStop, await_controller, realtime_grants, safe_stop
    from ...loop import FORCE
    from ...plants.build import build_plant
    from ...sim import simulate
    from ...spec import ControllerSpec
    from ..names import default_out
    from ..output import write_run

    spec = spec_from_args(_controller_defaults(args), args.speed)
    if args.deadline is not None and not 0 < args.deadline <= spec.control_dt_s:
        raise InputError(f"--deadline {args.deadline:g} s must be in (0, the control period {spec.control_dt_s:g} s]")
    grants = realtime_grants() if args.realtime and not args.lockstep else {}
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind((args.host, args.port))
        except OSError as exc:
            raise InputError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}") from None
        # Warned once the address is one it listens on: a bad address is one line, the error.
        if args.host != LOOPBACK:
            print(f"quartercar: warning: the plant listens on {args.host}, not loopback", file=sys.stderr)
        port = sock.getsockname()[1]
        print(f"hil serve: listening on {args.host}:{port}", flush=True)
        welcome = {
            "vehicle": dataclasses.asdict(spec.vehicle),
            "control_dt_s": spec.control_dt_s,
            "speed_mps": spec.speed_mps,
            "force_limit_N": spec.vehicle.actuator_limit_N,
            "n_ticks": spec.n_ticks,
            "lockstep": args.lockstep,
        }
        if spec.plant == "rig":
            from ...params import vehicle

            # The controller is represented for the rig as quartercar run represents it.
            base = vehicle(args.vehicle, **dict(args.overrides))
            masses = args.rig_masses or "scaled"
            welcome["represent"] = {
                "vehicle": dataclasses.asdict(base),
                "rig": dataclasses.asdict(spec.rig),
                "masses": masses,
            }
        try:
            peer, hello, ready = await_controller(sock, welcome, args.wait)
        except SafeStop as stop:
            print(f"quartercar: hil serve: {stop}", file=sys.stderr)
            return 1
        print(f"hil serve: controller {ready.get('name', '?')} at {peer[0]}:{peer[1]}", flush=True)
        try:
            spec = dataclasses.replace(spec, controller=ControllerSpec(name=str(hello.get("controller", "remote"))))
        except (InputError, ValueError, TypeError):
            pass  # the spec keeps the placeholder controller; run.json's hil entry names the remote one
        key = spec.key()
        if args.out:
            out = Path(args.out)
        else:
            out = default_out(
                "hil", spec.vehicle.name, spec.road.kind, spec.controller.name, f"{args.speed:g}mps", key=key
            )
        check_output_dir(out, "hil", key, args.force)
        proxy = RemoteController(
            sock,
            peer,
            ready,
            control_dt_s=spec.control_dt_s,
            force_limit_N=spec.vehicle.actuator_limit_N,
            lockstep=args.lockstep,
            deadline_s=args.deadline,
            max_misses=args.max_misses,
            hold=args.on_miss == "hold",
        )
        plant = build_plant(spec)
        hil = {
            "mode": "lockstep" if args.lockstep else "paced",
            "host": args.host,
            "port": port,
            "peer": list(peer),
            "handshake": {"hello": hello, "ready": ready},
            "deadline_s": proxy.deadline_s,
            "max_misses": args.max_misses,
            "on_miss": args.on_miss,
            "realtime": grants,
        }

        # Ctrl-C (or a TERM) mid-run is a safe stop at the next tick, not an exception
        # somewhere in the physics: the folder is then complete up to the stop.
        def interrupt(signum, frame) -> None:
            proxy.interrupted = signal.Signals(signum).name

        previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            result = simulate(spec, controller=proxy, plant=plant)
        except SafeStop as stop:
            safe_stop(plant, proxy.road_m)
            proxy.end(f"safe stop: {stop}")
            hil |= {
                "stopped": str(stop),
                "stopped_tick": stop.tick,
                "last_reply_tick": proxy.last_reply_tick,
                "last_heard_tick": proxy.last_heard_tick,
                # Tick 0's start on CLOCK_MONOTONIC (time.perf_counter on Linux): lines the
                # stop up with other logs of the machine (a controller's death).
                "t0_monotonic_s": proxy.t0,
                "counts": proxy.counts,
                "timing": proxy.timing.summary(),
                "link": _link_record(spec, args, stop.result),
            }
            if stop.result is not None:  # the trajectory up to the stop
                write_run(
                    stop.result,
                    out,
                    log=not args.no_log,
                    force=args.force,
                    command="hil",
                    record_extra={"hil": hil},
                    extra_files=lambda tmp: proxy.timing.write_csv(tmp / "timing.csv"),
                )
            else:
                _write_stopped(out, spec, hil, proxy, args.force)
            print(
                f"quartercar: hil serve: safe stop at t={stop.tick * spec.control_dt_s:.3f} s: {stop} ({out})",
                file=sys.stderr,
            )
            return EXIT_INTERRUPTED if proxy.interrupted else 1
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        proxy.end("done")
    hil |= {"counts": proxy.counts, "timing": proxy.timing.summary(), "link": _link_record(spec, args, result)}
    applied = result.trajectory["force_N"]
    assert applied.shape[0] == len(proxy.timing.force_N) and FORCE >= 0
    write_run(
        result,
        out,
        log=not args.no_log,
        force=args.force,
        command="hil",
        record_extra={"hil": hil},
        extra_files=lambda tmp: proxy.timing.write_csv(tmp / "timing.csv"),
    )
    c, tm = proxy.counts, hil["timing"]
    lat = tm["latency_us"]
    print(
        f"{out}: {spec.vehicle.name} {spec.road.kind} {args.speed:g} m/s {proxy.name} ({hil['mode']}): "
        f"{c['ok']} replies, {c['missed']} missed, {c['stale'] + c['duplicate']} late or duplicated, "
        f"{sum(c[k] for k in MALFORMED)} malformed; "
        f"latency p50 {lat.get('p50', float('nan')):.0f} us, p99 {lat.get('p99', float('nan')):.0f} us"
    )
    return 0


def _link_record(spec, args: argparse.Namespace, result) -> dict:
    """``hil.link`` of run.json: the injected link as the spec has it, the latency as
    given, and the commands the injected loss dropped (``lost_commands``; 0 before the
    first tick)."""
    link = result.controller_info.get("link", {}) if result is not None else {}
    record = {
        "latency_ticks": spec.latency_ticks,
        "latency_s": spec.latency_ticks * spec.control_dt_s,
        "loss_rate": spec.loss_rate,
        "lost_commands": int(link.get("lost_commands", 0)),
    }
    if args.latency_ms is not None:
        record["latency_ms_given"] = args.latency_ms
    return record


def _write_stopped(out, spec, hil, proxy, force: bool) -> None:
    """The folder of a run the plant stopped: run.json (why), timing.csv, SHA256SUMS."""
    import json

    from ...atomic import atomic_dir
    from ...integrity import write_sums
    from ...record import jsonable, software_versions

    record = jsonable({"spec": spec.to_dict(), "spec_key": spec.key(), "versions": software_versions(), "hil": hil})
    with atomic_dir(out, "hil", spec.key(), force) as tmp:
        (tmp / "run.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        proxy.timing.write_csv(tmp / "timing.csv")
        write_sums(tmp)
