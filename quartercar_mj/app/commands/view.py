"""``quartercar view``: open a recording in the Rerun viewer, or save a screenshot of it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...errors import InputError
from ..args import finite_float, port_type

_port = port_type(1)  # a TCP port number, 1..65535


def _check_file_target(path: Path, what: str) -> None:
    """Refuse an output file path that cannot be written, or that names anything but a
    regular file (a device node, a FIFO, a socket, a symbolic link: the PNG would replace
    it), before the work that makes it. Nothing is opened for the check."""
    import os
    import stat

    from ...atomic import check_writable

    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    except (OSError, ValueError) as exc:  # a name too long, an embedded NUL
        raise InputError(f"{what} {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise InputError(f"{what} {str(path)!r} is a directory; give a file name")
    if mode is not None and not stat.S_ISREG(mode):
        raise InputError(f"{what} {str(path)!r} exists and is not a regular file: not replacing it; give a file name")
    check_writable(path, what)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``view`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser("view", help="open a run's run.rrd or a study's sweep.rrd in the Rerun viewer")
    p.add_argument("path", metavar="PATH", help="run or study directory, or a .rrd/.mcap file")
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead of a window")
    p.add_argument("--port", type=_port, default=None, help="viewer gRPC port (default: a free one)")
    p.add_argument("--web-viewer-port", type=_port, default=None, help="web viewer HTTP port (default: a free one)")
    p.add_argument(
        "--screenshot", default=None, metavar="PNG", help="instead: open it in a headless viewer and save a screenshot"
    )
    p.add_argument(
        "--time", type=finite_float, default=None, metavar="S", help="sim_time [s] of the --screenshot cursor"
    )
    p.set_defaults(func=handle)
    return p


# Latest --time [s]: Rerun's time axis is int64 nanoseconds (9.2e9 s), far past any run.
MAX_TIME_S = 1e9


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar view`` with its parsed options; return the exit status."""
    from ...viz.viewer import check_viewer_tmpdir, recordings_in, save_screenshot, view

    if args.time is not None and not 0.0 <= args.time <= MAX_TIME_S:
        # Rerun's time axis counts int64 nanoseconds: 1e300 s overflowed there.
        raise InputError(f"--time {args.time:g} must be from 0 to {MAX_TIME_S:g} s")
    if args.screenshot:
        rrd = [p for p in recordings_in(args.path) if p.suffix == ".rrd"]
        if not rrd:
            raise InputError(f"{args.path!r}: --screenshot needs a .rrd recording")
        _check_file_target(Path(args.screenshot), "--screenshot")
        from ...viz.validate import verify_rrd

        # The headless viewer shows an empty window for a recording it cannot read, and says nothing.
        verdict = verify_rrd(rrd[0])
        if not verdict.ok:
            raise InputError(f"{str(rrd[0])!r} is not a readable recording: {verdict.detail}")
        check_viewer_tmpdir()  # before the line saying it starts
        # A headless viewer takes seconds to start and draw: say so before it does.
        print(f"view: rendering {rrd[0]} in a headless viewer", file=sys.stderr, flush=True)
        print(save_screenshot(rrd[0], args.screenshot, time_s=args.time))
        return 0
    return view(args.path, web=args.web, port=args.port, web_port=args.web_viewer_port)
