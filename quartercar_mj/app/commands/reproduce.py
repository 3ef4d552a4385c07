"""``quartercar reproduce``: the report's studies (``quartercar_mj.app.reproduce`` runs and writes them)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..args import add_executor_arguments, add_out_arguments


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``reproduce`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser("reproduce", help="run the report's studies; write figures, results.csv, REPRODUCTION.md")
    add_out_arguments(p, "logs/reproduce[-quick]; resumed if it holds the same studies")
    p.add_argument("--quick", action="store_true", help="a reduced grid that runs in under a minute")
    p.add_argument(
        "--profile",
        action="append",
        default=None,
        metavar="NAME",
        help="reading profile to run (repeatable; default: literal, corrected and literal's single switches "
        "literal+FIELD); the first one's rows make the figures",
    )
    add_executor_arguments(p)
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar reproduce`` with its parsed options; return the exit status."""
    from ..reproduce import reproduce
    from ..study_dir import report_outcome

    out = Path(args.out) if args.out else Path("logs") / ("reproduce-quick" if args.quick else "reproduce")
    outcomes = []
    paths = reproduce(
        out,
        quick=args.quick,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        on_outcome=outcomes.append,
        profiles=args.profile,
        force=args.force,
    )
    print(f"{out}: the report's studies{' (quick grid)' if args.quick else ''}")
    for path in paths.values():
        print(f"  {path}")
    return report_outcome(outcomes)
