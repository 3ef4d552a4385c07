"""Command line: ``quartercar CMD ...`` (also ``python -m quartercar_mj``).

This module holds the entry point and the error policy; each command's options and
handler are in :mod:`quartercar_mj.app.commands` (one module per command), the option
groups they share in :mod:`quartercar_mj.app.args`.

Bad input prints one line ``quartercar: error: ...`` to stderr and exits with status 2.
An unexpected exception (a bug) prints one line too, and exits with status 1; with
``quartercar --debug`` or ``QUARTERCAR_DEBUG=1`` its full traceback goes to stderr first.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
import traceback
import warnings
from collections.abc import Sequence

from ..controllers.errors import DesignError
from ..errors import InputError, UnstableRunError
from .commands import COMMANDS

EXIT_BAD_INPUT = 2
# Set to anything but empty or 0: print an internal error's traceback, as --debug does.
DEBUG_ENV = "QUARTERCAR_DEBUG"


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"quartercar: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    """The ``quartercar`` argument parser with its subcommands (bad arguments exit with status 2)."""
    parser = _Parser(prog="quartercar", description="MuJoCo quarter-car active-suspension studies (ARL-TR-5524)")
    parser.add_argument(
        "--debug",
        action="store_true",
        help=f"on an internal error, print its full traceback to stderr (also {DEBUG_ENV}=1)",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def debug_requested(args: argparse.Namespace) -> bool:
    """Whether an internal error shows its traceback: ``--debug``, or ``QUARTERCAR_DEBUG`` set (not to 0)."""
    return args.debug or os.environ.get(DEBUG_ENV, "") not in ("", "0")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``quartercar`` console script; returns the exit status.

    If a log writer got stuck (a full disk, see :mod:`quartercar_mj.viz.bounded`), the
    process ends here at once (``os._exit``) rather than in exit handlers that would wait
    for it forever.
    """
    stdout = sys.stdout
    sys.stdout = _Stdout(stdout)
    try:
        status = _main(argv)
        try:
            sys.stdout.flush()
        except StdoutError as exc:
            status = _stdout_failed(exc)
    finally:
        sys.stdout = stdout
    bounded = sys.modules.get("quartercar_mj.viz.bounded")
    if bounded is not None and bounded.STUCK:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # The Rerun SDK logs its own errors (a full disk) to stderr in several lines; the
    # command reports them in one. Its logger reads RUST_LOG once, when first used; the
    # viewer (quartercar view) and any process started later keep their messages.
    quiet = args.command != "view" and "RUST_LOG" not in os.environ
    if quiet:
        os.environ["RUST_LOG"] = "off"
    try:
        with warnings.catch_warnings():
            # NumPy's overflow / invalid-value warnings name a source line before the
            # error that follows them (a non-finite weight, a diverged run is refused in
            # one line): the one line is the report.
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(args.func(args))
    except (InputError, DesignError, UnstableRunError) as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    except KeyboardInterrupt as exc:
        # A study says how many runs it stored and how to resume; a bare Ctrl-C has no text.
        sys.stderr.write(f"quartercar: {str(exc) or _interrupted(args.command)}\n")
        return 130
    except StdoutError as exc:
        return _stdout_failed(exc)
    except OSError as exc:
        return _fail(_os_message(exc), EXIT_BAD_INPUT if exc.errno in _BAD_PATH_ERRNOS else EXIT_ENVIRONMENT)
    except RecursionError:  # a user's controller recursing is its own error (quartercar_mj.guard)
        return _fail("input nested too deeply to process (RecursionError)", EXIT_BAD_INPUT)
    except MemoryError:
        return _fail("out of memory", EXIT_ENVIRONMENT)
    except Exception as exc:  # a bug: still one line, named as one (the tests assert it never shows)
        if debug_requested(args):
            traceback.print_exc(file=sys.stderr)
        return _fail(f"{INTERNAL_ERROR} {type(exc).__name__}: {exc}", EXIT_ENVIRONMENT)
    finally:
        if quiet:
            os.environ.pop("RUST_LOG", None)


# Exit status of an environment failure (full disk, permission, I/O error); 2 is bad input.
EXIT_ENVIRONMENT = 1
INTERNAL_ERROR = "internal error (please report it):"
# OSError kinds that mean a path of the user's is wrong, not the machine: bad input.
_BAD_PATH_ERRNOS = frozenset(
    {errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.ELOOP, errno.EEXIST, errno.EINVAL}
)


class StdoutError(OSError):
    """Standard output could not be written (``> /dev/full``, a closed pipe): the command's
    files are what they are; only its printed summary was lost."""


class _Stdout:
    """``sys.stdout`` whose write failures are :class:`StdoutError`, told apart from a
    failure to write the command's files (whose message says what was left behind)."""

    def __init__(self, inner) -> None:
        self._inner = inner

    def write(self, text: str) -> int:
        try:
            return self._inner.write(text)
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror) from None

    def flush(self) -> None:
        try:
            self._inner.flush()
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror) from None

    def __getattr__(self, name: str):
        return getattr(self._inner, name)


def _stdout_failed(exc: OSError) -> int:
    """One line for a standard output that cannot be written; what is unwritten is dropped
    (the interpreter's own flush at exit would fail again)."""
    try:
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (kept for the interpreter's exit)
    except OSError:
        pass
    return _fail(f"cannot write to standard output: {exc.strerror or exc}", EXIT_ENVIRONMENT)


# Commands whose output folder resumes: an interrupted one is finished by running it again.
_RESUMABLE = frozenset({"sweep", "reproduce"})


def _interrupted(command: str) -> str:
    """The line of a Ctrl-C that carries no text of its own."""
    if command in _RESUMABLE:
        return "interrupted; what was stored is kept: run the same command again to resume"
    return "interrupted"


def _os_message(exc: OSError) -> str:
    what = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        what += " (the disk is full: nothing was left behind that looks complete)"
    name = exc.filename if exc.filename is not None else None
    return f"{what}: {str(name)!r}" if name is not None else what


def _fail(message: str, status: int) -> int:
    """Write ``quartercar: error: MESSAGE`` as one line (newlines folded) and return ``status``."""
    sys.stderr.write(f"quartercar: error: {' '.join(str(message).split())}\n")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
