"""Writing outputs so that a cut write never leaves a complete-looking file or folder.

:func:`atomic_file` and :func:`atomic_dir` write into a temporary sibling (a dot name
ending ``.partial-...``) renamed into place only when the block succeeds;
:func:`check_output_dir` and :func:`check_writable` refuse an output path before any work.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import InputError

# mkstemp/mkdtemp create entries readable by the owner only; finished ones get the usual mode.
_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    The temporary name starts with a dot and keeps the suffix (``.run.rrd.partial-xyz.rrd``),
    so tools that sniff extensions still work on it. On any exception it is removed.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.partial-", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, out)


def check_output_dir(out_dir: str | Path, marker: str | None) -> None:
    """Refuse an output path that is a file, or a non-empty directory without ``marker``.

    Raises
    ------
    InputError
        Naming the path; a folder of the user's is never written over or deleted.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output path {str(out_dir)!r} exists and is not a directory")
    if marker is not None and out.is_dir() and any(out.iterdir()) and not (out / marker).exists():
        raise InputError(
            f"output directory {str(out_dir)!r} is not empty and holds no {marker}: not replacing it; "
            "choose a new or empty directory"
        )
    check_writable(out, "output directory")


def check_writable(path: str | Path, what: str) -> None:
    """Refuse an output path that cannot be created or written, before any work is done.

    Probes the nearest existing ancestor of ``path``'s parent with a temporary folder
    (removed at once): permission bits alone do not tell (root, read-only mounts, /sys).

    Raises
    ------
    InputError
        Naming ``what`` (e.g. ``"output directory"``), the path and the reason.
    """
    probe_in = Path(path).resolve().parent
    while not probe_in.exists():
        probe_in = probe_in.parent
    if not probe_in.is_dir():
        raise InputError(f"{what} {str(path)!r}: {str(probe_in)!r} is not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-probe-", dir=probe_in))
    except OSError as exc:
        raise InputError(f"{what} {str(path)!r}: cannot write into {str(probe_in)!r}: {exc.strerror or exc}") from None


def open_study_dir(out_dir: str | Path, marker: str = "store.sqlite") -> Path:
    """Create (or reopen for resuming) a study's output directory.

    Raises
    ------
    InputError
        A file or a foreign non-empty directory (see :func:`check_output_dir`), or a
        directory that cannot be created.
    """
    out = Path(out_dir)
    check_output_dir(out, marker)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {str(out)!r}: {exc.strerror}") from None
    return out


@contextlib.contextmanager
def atomic_dir(out_dir: str | Path, marker: str | None = None) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``out_dir`` only if the block succeeds.

    Parameters
    ----------
    out_dir : path
    marker : str, optional
        A file every output of this kind contains (e.g. ``run.json``). An existing
        non-empty ``out_dir`` without it is refused rather than replaced: replacing
        deletes it, and it may be a user's folder given as ``--out`` by mistake.

    Raises
    ------
    InputError
        ``out_dir`` is a file, or a non-empty directory without ``marker``, or its
        parent cannot be created.
    """
    out = Path(out_dir).resolve()
    check_output_dir(out_dir, marker)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {str(out.parent)!r}: {exc.strerror}") from None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    except OSError as exc:
        raise InputError(f"cannot write into {str(out.parent)!r}: {exc.strerror or exc}") from None
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.chmod(tmp, 0o777 & ~_UMASK)
    if out.exists():
        trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, trash / out.name)
        os.replace(tmp, out)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(tmp, out)
