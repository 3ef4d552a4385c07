"""Reading the user's input files safely: regular files of bounded size, bounded reads.

Every input file (a road CSV, a study or rig TOML, an MJCF model) is checked with
:func:`check_input_file` before it is read or hashed, so a FIFO, a device such as
``/dev/zero``, a directory, a symbolic-link loop or a huge file is one
:class:`~quartercar_mj.errors.InputError` rather than a hang or an exhausted memory.
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from .errors import InputError

# Largest input files read [bytes]: far above any real one (the Perryman 3 profile as
# CSV is under 1 MB), far below what a machine cannot hold.
MAX_CSV_BYTES = 64 << 20
MAX_TOML_BYTES = 1 << 20
MAX_MJCF_BYTES = 16 << 20


def os_reason(exc: BaseException) -> str:
    """The short reason of an ``OSError`` (its ``strerror``), or the message of another error."""
    return getattr(exc, "strerror", None) or str(exc)


def check_input_file(path: str | os.PathLike, what: str, max_bytes: int) -> Path:
    """Refuse an input path that is not a regular file of at most ``max_bytes``.

    Parameters
    ----------
    path : path
    what : str
        Names the file in messages, e.g. ``"road CSV"``.
    max_bytes : int

    Returns
    -------
    Path

    Raises
    ------
    InputError
        Missing, not a regular file (a folder, FIFO, device), a symbolic-link loop, a
        name too long or with a NUL character, unreadable, or larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{what} {str(p)!r} does not exist") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {os_reason(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {str(p)!r} is not a regular file")
    if st.st_size > max_bytes:
        raise InputError(f"{what} {str(p)!r} is {st.st_size} bytes, above the limit of {max_bytes} bytes")
    return p


def read_input(path: str | os.PathLike, what: str, max_bytes: int) -> bytes:
    """The bytes of an input file checked by :func:`check_input_file`, read with a bound.

    Opened without blocking (a file swapped for a FIFO after the check does not hang)
    and checked again on the open descriptor.

    Raises
    ------
    InputError
        See :func:`check_input_file`.
    """
    p = check_input_file(path, what, max_bytes)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(f"{what} {str(p)!r} is not a regular file")
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {os_reason(exc)}") from None
    if len(data) > max_bytes:
        raise InputError(f"{what} {str(p)!r} is larger than the limit of {max_bytes} bytes")
    return data


def read_text_input(path: str | os.PathLike, what: str, max_bytes: int) -> str:
    """:func:`read_input` decoded as UTF-8 (an error naming the file if it is not text)."""
    try:
        return read_input(path, what, max_bytes).decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {str(path)!r} is not a text file (UTF-8)") from None


class _Bounded(io.RawIOBase):
    """A file descriptor read as a raw stream that refuses to deliver more than ``limit`` bytes."""

    def __init__(self, fd: int, limit: int, refuse: str) -> None:
        self._file = os.fdopen(fd, "rb", buffering=0)
        self._left, self._refuse = limit, refuse

    def readable(self) -> bool:
        return True

    def readinto(self, buf) -> int:  # type: ignore[override]
        n = self._file.readinto(buf)
        if n:
            self._left -= n
            if self._left < 0:  # the file grew past the limit after its size was checked
                raise InputError(self._refuse)
        return n or 0

    def close(self) -> None:
        self._file.close()
        super().close()


@contextlib.contextmanager
def open_text_input(path: str | os.PathLike, what: str, max_bytes: int) -> Iterator[io.TextIOBase]:
    """An input file checked by :func:`check_input_file`, streamed as UTF-8 text (newlines
    untranslated, as ``open(..., newline="")``: what :mod:`csv` reads), never more than
    ``max_bytes`` of it.

    Opened without blocking and checked again on the open descriptor, as :func:`read_input`.
    A decoding or read error inside the block is an :class:`InputError` naming the file.

    Raises
    ------
    InputError
        See :func:`check_input_file`; not UTF-8; unreadable; larger than ``max_bytes``.
    """
    p = check_input_file(path, what, max_bytes)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {os_reason(exc)}") from None
    raw = _Bounded(fd, max_bytes, f"{what} {str(p)!r} is larger than the limit of {max_bytes} bytes")
    text = io.TextIOWrapper(io.BufferedReader(raw, 1 << 16), encoding="utf-8", newline="")
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(f"{what} {str(p)!r} is not a regular file")
        yield text
    except UnicodeDecodeError:
        raise InputError(f"{what} {str(p)!r} is not a text file (UTF-8)") from None
    except OSError as exc:
        raise InputError(f"{what} {str(p)!r} cannot be read: {os_reason(exc)}") from None
    finally:
        text.close()
