"""``quartercar env``: the versions that set a run's numbers, and whether they are the lock's."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``env`` to the ``quartercar`` subcommands; return its parser."""
    p = subparsers.add_parser(
        "env",
        help="print Python's and the libraries' versions and whether they match requirements.lock; "
        "exit 1 if they differ",
    )
    p.add_argument("--lock", default=None, metavar="FILE", help="lock file to compare with (default: the checkout's)")
    p.set_defaults(func=handle)
    return p


def handle(args: argparse.Namespace) -> int:
    """Print the versions and the lock comparison; 0 when they match, 1 when they differ."""
    from ...environment import lock_status
    from ...errors import InputError
    from ...record import software_versions

    try:
        status = lock_status(args.lock)
    except OSError as exc:
        raise InputError(f"cannot read lock file {args.lock!r}: {exc.strerror or exc}") from None
    for name, version in software_versions().items():
        if name != "lock":
            print(f"{name:14s} {version}")
    print(f"{'lock':14s} {status.line()}")
    for name, have, want in status.differing:
        print(f"  {name}: installed {have}, locked {want}")
    return 0 if status.matches or not status.lock else 1
