"""Writing outputs so that a cut write never leaves a complete-looking file or folder,
and a folder of the user's is never replaced.

:func:`atomic_file` and :func:`atomic_dir` write into a temporary sibling (a dot name
ending ``.partial-...``) renamed into place only when the block succeeds;
:func:`check_output_dir` and :func:`check_writable` refuse an output path before any work.

Every output folder holds a marker, :data:`OUTPUT_MARKER` (``{"command": "run",
"format": 1, "key": "..."}``), written by the command that made it. A non-empty folder is
replaced or resumed only if its marker names the same command and format and every entry
in it is one that command writes (:data:`OUTPUT_FILES`); anything else refuses the
replacement. Given the new result's ``key`` (a hash of everything that changes it), a
folder holding a *different* result (another key, or none recorded) is replaced only
with ``force``; the same result may be written again.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

from .errors import InputError

# mkstemp/mkdtemp create entries readable by the owner only; finished ones get the usual mode.
_UMASK = os.umask(0)
os.umask(_UMASK)

Command = Literal[
    "run",
    "hil",
    "hil-map",
    "compare-tire",
    "validate-rig",
    "size-rig",
    "sweep",
    "reproduce",
    "frequency-response",
    "random-road",
    "trade-off",
]
OUTPUT_MARKER = "quartercar-output.json"
OUTPUT_FORMAT = 1
_SUMS = "SHA256SUMS"  # integrity.SUMS_NAME (integrity imports this module)
_RUN_FILES: tuple[str, ...] = (OUTPUT_MARKER, _SUMS, "run.json", "trajectory.csv", "model.xml", "run.rrd", "run.mcap")
_RUN_FILES += ("layout.foxglove.json",)
_STUDY_FILES: tuple[str, ...] = (
    OUTPUT_MARKER,
    _SUMS,
    "results.csv",
    "results.parquet",
    "sweep.rrd",
    "figures/*.png",
    "store.sqlite",
)
_STUDY_FILES += ("store.sqlite-journal", "store.sqlite-wal", "store.sqlite-shm")
# Relative paths (``/``-separated, ``*`` within one name) that each command writes.
OUTPUT_FILES: dict[str, tuple[str, ...]] = {
    "run": _RUN_FILES,
    "hil": (*_RUN_FILES, "timing.csv"),
    "hil-map": (OUTPUT_MARKER, _SUMS, "link-map.csv", "link-map.json", "link-map.png"),
    "compare-tire": (OUTPUT_MARKER, _SUMS, "comparison.csv", "comparison.rrd", "SUMMARY.md", "metrics-*.png")
    + ("history-*.png",)
    + tuple(f"runs/*/*/{name}" for name in _RUN_FILES),
    "validate-rig": (OUTPUT_MARKER, _SUMS, "VALIDATION.md", "checks.csv", "rig.xml", "validation.json")
    + ("envelope.png", "drives/*.csv")
    + tuple(f"runs/*/{name}" for name in _RUN_FILES),
    "size-rig": (OUTPUT_MARKER, _SUMS, "SIZING.md", "rig.toml", "sizing.json"),
    "frequency-response": (OUTPUT_MARKER, _SUMS, "frequency-response.csv", "SUMMARY.md", "bode-*.png"),
    "random-road": (OUTPUT_MARKER, _SUMS, "random-road.csv", "SUMMARY.md"),
    "trade-off": (OUTPUT_MARKER, _SUMS, "trade-off.csv", "trade-off.png", "SUMMARY.md", "roads/*.csv")
    + ("store.sqlite", "store.sqlite-journal", "store.sqlite-wal", "store.sqlite-shm"),
    "sweep": _STUDY_FILES,
    "reproduce": (*_STUDY_FILES, "REPRODUCTION.md", "claims.csv"),
}
_MARKER_MAX_BYTES = 4096


def _temporary(name: str) -> bool:
    """A name of this module's (or the manifest writer's) temporary entries."""
    return name.startswith(".") and (".partial" in name or ".old-" in name)


def _matches(rel: tuple[str, ...], pattern: str, prefix: bool) -> bool:
    parts = pattern.split("/")
    if len(rel) > len(parts) or (not prefix and len(rel) != len(parts)):
        return False
    return all(fnmatch.fnmatchcase(name, pat) for name, pat in zip(rel, parts))


def _foreign_entry(out: Path, command: str) -> str | None:
    """The first entry below ``out`` that ``command`` does not write (relative path), or None."""
    patterns = OUTPUT_FILES[command]
    errors: list[OSError] = []
    for top, dirs, files in os.walk(out, onerror=errors.append):
        rel_top = Path(top).relative_to(out).parts
        for name in sorted(dirs):
            rel = (*rel_top, name)
            if _temporary(name):
                dirs.remove(name)  # an interrupted write of this command's: its content is its own
            elif os.path.islink(os.path.join(top, name)) or not any(_matches(rel, p, True) for p in patterns):
                return "/".join(rel)
        for name in sorted(files):
            rel = (*rel_top, name)
            path = os.path.join(top, name)
            if _temporary(name) and not os.path.islink(path):
                continue
            regular = stat.S_ISREG(os.lstat(path).st_mode)
            if not regular or not any(_matches(rel, p, False) for p in patterns):
                return "/".join(rel)
    if errors:
        exc = errors[0]
        raise InputError(f"cannot read {str(exc.filename)!r}: {exc.strerror or exc}: not replacing it")
    return None


def read_marker(out_dir: str | Path) -> dict | None:
    """The parsed :data:`OUTPUT_MARKER` of a folder, or None if it has none (or a damaged one)."""
    path = Path(out_dir) / OUTPUT_MARKER
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode) or path.stat().st_size > _MARKER_MAX_BYTES:
            return None
        data = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def write_marker(out_dir: str | Path, command: Command, key: str | None = None) -> Path:
    """Write ``out_dir/``:data:`OUTPUT_MARKER` naming ``command``, :data:`OUTPUT_FORMAT`
    and, if given, the result's ``key``."""
    path = Path(out_dir) / OUTPUT_MARKER
    data: dict[str, object] = {"command": command, "format": OUTPUT_FORMAT}
    if key is not None:
        data["key"] = key
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(data) + "\n")
    return path


def _held_key(out: Path, marker: dict) -> str | None:
    """The key of the result in an output folder: its marker's, else (a run written before
    markers recorded one) its ``run.json``'s ``spec_key``."""
    key = marker.get("key")
    if isinstance(key, str):
        return key
    if marker.get("command") == "run":
        try:
            record = json.loads((out / "run.json").read_text())
        except (OSError, ValueError):
            return None
        held = record.get("spec_key") if isinstance(record, dict) else None
        return held if isinstance(held, str) else None
    return None


def check_output_dir(out_dir: str | Path, command: Command | None, key: str | None = None, force: bool = False) -> None:
    """Refuse an output path that is a file, or a non-empty directory that is not an earlier
    output of ``command``, or (given ``key``, unless ``force``) one that holds a different
    result of it.

    A non-empty directory qualifies only if its :data:`OUTPUT_MARKER` names ``command``
    and :data:`OUTPUT_FORMAT`, and every entry in it is one ``command`` writes
    (:data:`OUTPUT_FILES`; regular files, no symbolic links). ``command=None`` checks
    only that the path is a writable directory. ``key`` is the new result's key: a folder
    whose marker records another key, or none, holds a different (or unknown) result and
    is refused unless ``force``; ``force`` never lifts the other checks.

    Raises
    ------
    InputError
        Naming the path and the reason; a folder of the user's is never written over or deleted.
    """
    out = Path(out_dir)
    shown = repr(str(out_dir))
    try:
        st = os.stat(out)
    except FileNotFoundError:
        st = None
    except (OSError, ValueError) as exc:  # a symlink loop, a name too long, an embedded NUL
        raise InputError(f"output path {shown}: {getattr(exc, 'strerror', None) or exc}") from None
    if st is not None and not stat.S_ISDIR(st.st_mode):
        raise InputError(f"output path {shown} exists and is not a directory")
    if command is not None and st is not None:
        try:
            empty = not any(out.iterdir())
        except OSError as exc:
            raise InputError(f"output directory {shown} cannot be read: {exc.strerror or exc}") from None
        if not empty:
            refuse = "not replacing it; choose a new or empty directory"
            marker = read_marker(out)
            if marker is None:
                raise InputError(
                    f"output directory {shown} is not empty and holds no {OUTPUT_MARKER} of an earlier "
                    f"`quartercar {command}`: {refuse}"
                )
            if marker.get("command") != command:
                raise InputError(
                    f"output directory {shown} holds the output of `quartercar {marker.get('command')}`, "
                    f"not of `quartercar {command}`: {refuse}"
                )
            if marker.get("format") != OUTPUT_FORMAT:
                raise InputError(
                    f"output directory {shown} was written in output format {marker.get('format')!r}, "
                    f"this version writes {OUTPUT_FORMAT}: {refuse}"
                )
            foreign = _foreign_entry(out, command)
            if foreign is not None:
                raise InputError(
                    f"output directory {shown} holds {foreign!r}, which `quartercar {command}` does not write: {refuse}"
                )
            held = _held_key(out, marker) if key is not None and not force else key
            if key is not None and held != key:
                what = (
                    f"another result (key {held[:8]}, this one {key[:8]})" if held else "a result that records no key"
                )
                raise InputError(
                    f"output directory {shown} holds {what} of `quartercar {command}`: "
                    "not replacing it; pass --force to replace it, or choose another --out"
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
    try:
        probe_in = Path(path).resolve().parent
        while not probe_in.exists():
            probe_in = probe_in.parent
    except (OSError, RuntimeError, ValueError) as exc:  # symlink loop, name too long, NUL
        raise InputError(f"{what} {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    if not probe_in.is_dir():
        raise InputError(f"{what} {str(path)!r}: {str(probe_in)!r} is not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-probe-", dir=probe_in))
    except OSError as exc:
        raise InputError(f"{what} {str(path)!r}: cannot write into {str(probe_in)!r}: {exc.strerror or exc}") from None


def open_study_dir(out_dir: str | Path, command: Command, key: str | None = None, force: bool = False) -> Path:
    """Create (or reopen for resuming) a study's output directory and mark it as ``command``'s.

    Nothing in it is deleted: the caller removes stale artifacts once every input (and
    the results store) has been validated. ``key`` and ``force``: see
    :func:`check_output_dir`; a new folder's marker records ``key``, an existing one's is
    left to the caller to rewrite (:func:`write_marker`) once its inputs are validated.

    Raises
    ------
    InputError
        A file or a directory that is not an earlier output of ``command`` (see
        :func:`check_output_dir`), or a directory that cannot be created.
    """
    out = Path(out_dir)
    check_output_dir(out, command, key, force)
    try:
        out.mkdir(parents=True, exist_ok=True)
        if read_marker(out) is None:
            write_marker(out, command, key)
    except OSError as exc:
        raise InputError(f"cannot create output directory {str(out)!r}: {exc.strerror or exc}") from None
    return out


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


@contextlib.contextmanager
def atomic_dir(
    out_dir: str | Path, command: Command | None = None, key: str | None = None, force: bool = False
) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``out_dir`` only if the block succeeds.

    Parameters
    ----------
    out_dir : path
    command : str, optional
        The command whose output this is: an existing non-empty ``out_dir`` that is not
        an earlier output of it is refused rather than replaced (replacing deletes it, and
        it may be a user's folder given as ``--out`` by mistake), and the new folder gets
        its :data:`OUTPUT_MARKER`. ``None`` (a subfolder of an output, such as a study's
        ``figures/``) replaces whatever is there.
    key, force : see :func:`check_output_dir`; the marker records ``key``.

    Raises
    ------
    InputError
        ``out_dir`` is a file, or a non-empty directory that is not ``command``'s, or its
        parent cannot be created.
    """
    check_output_dir(out_dir, command, key, force)
    out = Path(out_dir).resolve()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {str(out.parent)!r}: {exc.strerror}") from None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    except OSError as exc:
        raise InputError(f"cannot write into {str(out.parent)!r}: {exc.strerror or exc}") from None
    try:
        if command is not None:
            write_marker(tmp, command, key)
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.chmod(tmp, 0o777 & ~_UMASK)
    if command is not None:
        try:  # again: the folder may have changed during the work
            check_output_dir(out_dir, command, key, force)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    if out.exists():
        trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, trash / out.name)
        os.replace(tmp, out)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(tmp, out)
