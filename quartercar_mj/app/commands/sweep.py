"""``quartercar sweep SPEC.toml``: a user study (``quartercar_mj.app.sweep`` writes its folder)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..args import add_executor_arguments, add_out_arguments, add_trust_arguments


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``sweep`` and its options to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "sweep",
        help="run a user study (TOML) and write results.csv, results.parquet, figures, sweep.rrd, store.sqlite, "
        "SHA256SUMS",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="study file (see README)")
    add_out_arguments(p, "logs/sweep-NAME; resumed if it holds the same study")
    add_executor_arguments(p)
    add_trust_arguments(p)
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Run ``quartercar sweep`` with its parsed options; return the exit status."""
    from ...studies.toml import study_from_toml
    from ..study_dir import report_outcome
    from ..sweep import write_sweep

    study = study_from_toml(args.spec, args.allow_modules)
    out = Path(args.out) if args.out else Path("logs") / f"sweep-{study.name}"
    outcomes = []
    paths = write_sweep(
        study,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.no_progress,
        on_outcome=outcomes.append,
        force=args.force,
    )
    print(f"{out}: study {study.name!r}, {study.n_runs} runs")
    for path in paths.values():
        print(f"  {path}")
    return report_outcome(outcomes)
