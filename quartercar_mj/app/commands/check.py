"""``quartercar check``: verify output folders (``SHA256SUMS``) and their ``.rrd``/``.mcap`` files."""

from __future__ import annotations

import argparse

from ...errors import InputError


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``check`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "check",
        help="verify output folders (SHA256SUMS) and their .rrd/.mcap files with the "
        "formats' own tools; exit 1 if any fails",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="run or study directory, or a .rrd/.mcap file")
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar check`` with its parsed options; return the exit status."""
    from ...viz.validate import check_path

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
