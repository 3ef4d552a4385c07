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
import fcntl
import fnmatch
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Literal

from .errors import InputError
from .sumsfile import SUMS_NAME, manifest_lines, parse_sums_line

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
_SUMS = SUMS_NAME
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
_MARKER_MAX_BYTES = 1 << 20
_MANIFEST_MAX_BYTES = 16 << 20  # integrity.MAX_MANIFEST_BYTES


# tempfile's random part of mkstemp/mkdtemp names: 8 characters of this alphabet.
_RANDOM = "[a-z0-9_]{8}"
_TEMP_FILE = re.compile(rf"\.(?P<name>.+)\.partial-{_RANDOM}(?P<suffix>.*)", re.DOTALL)
_TEMP_DIR = re.compile(rf"\.(?P<name>.+)\.(?:partial|old)-{_RANDOM}", re.DOTALL)


def _temp_file_of(name: str) -> str | None:
    """The output name whose :func:`atomic_file` temporary ``name`` is (``.NAME.partial-XXXXXXXX``
    plus NAME's suffix), or None."""
    m = _TEMP_FILE.fullmatch(name)
    return m["name"] if m and m["suffix"] == Path(m["name"]).suffix else None


def _temp_dir_of(name: str) -> str | None:
    """The folder whose :func:`atomic_dir` temporary or trash ``name`` is, or None."""
    m = _TEMP_DIR.fullmatch(name)
    return m["name"] if m else None


def _matches(rel: tuple[str, ...], pattern: str, prefix: bool) -> bool:
    """Whether ``rel`` is a file ``pattern`` names, or (``prefix``) a folder on its way."""
    parts = pattern.split("/")
    if (prefix and len(rel) >= len(parts)) or (not prefix and len(rel) != len(parts)):
        return False
    return all(fnmatch.fnmatchcase(name, pat) for name, pat in zip(rel, parts))


def listed_outputs(out: str | Path) -> set[str]:
    """Relative paths an output folder's own records say its command wrote: every
    ``SHA256SUMS`` below it (each for its own folder; entries are not digest-checked
    here) and the marker's ``files``."""
    names: set[str] = set()
    marker = read_marker(out)
    files = marker.get("files") if marker else None
    if isinstance(files, list):
        names.update(f for f in files if isinstance(f, str))
    for top, _dirs, found in os.walk(out):
        if SUMS_NAME not in found:
            continue
        path = os.path.join(top, SUMS_NAME)
        try:
            if not stat.S_ISREG(os.lstat(path).st_mode) or os.lstat(path).st_size > _MANIFEST_MAX_BYTES:
                continue
            text = Path(path).read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError):
            continue
        rel_top = Path(top).relative_to(out).as_posix()
        for line in manifest_lines(text):
            parsed = parse_sums_line(line)
            if parsed is not None:
                names.add(parsed[1] if rel_top == "." else f"{rel_top}/{parsed[1]}")
    return names


def _foreign_entry(out: Path, command: str) -> str | None:
    """The first entry below ``out`` that ``command`` does not write (relative path), or None.

    A name of a fixed pattern (``run.json``) is the command's; one that only a wildcard
    pattern names (``figures/*.png``) is the command's only if the folder's records
    (:func:`listed_outputs`) list it, so a user's file of that shape is never taken for an
    output (a folder with neither a manifest nor a marker ``files`` list, a study
    interrupted before it wrote either, falls back to the pattern). Temporaries count
    only in the exact form the writers make, for a name the command writes there.
    """
    patterns = OUTPUT_FILES[command]
    fixed = [p for p in patterns if "*" not in p]
    wild = [p for p in patterns if "*" in p]
    listed: set[str] | None = None
    recorded: bool | None = None
    errors: list[OSError] = []
    for top, dirs, files in os.walk(out, onerror=errors.append):
        rel_top = Path(top).relative_to(out).parts
        for name in sorted(dirs):
            rel = (*rel_top, name)
            if os.path.islink(os.path.join(top, name)):
                return "/".join(rel)
            of = _temp_dir_of(name)
            if of is not None and any(_matches((*rel_top, of), p, True) for p in patterns):
                dirs.remove(name)  # an interrupted write of this command's: its content is its own
            elif not any(_matches(rel, p, True) for p in patterns):
                return "/".join(rel)
        for name in sorted(files):
            rel = (*rel_top, name)
            path = os.path.join(top, name)
            try:
                mode = os.lstat(path).st_mode
            except FileNotFoundError:  # gone since the listing (another writer's journal)
                continue
            if not stat.S_ISREG(mode):
                return "/".join(rel)
            of = _temp_file_of(name)
            if of is not None and any(_matches((*rel_top, of), p, False) for p in patterns):
                continue
            if any(_matches(rel, p, False) for p in fixed):
                continue
            if name == _SUMS and any(_matches(rel, p, False) for p in wild):
                continue  # a nested run's manifest: it lists its own folder (listed_outputs)
            if any(_matches(rel, p, False) for p in wild):
                if recorded is None:
                    marker = read_marker(out)
                    recorded = os.path.lexists(out / _SUMS) or bool(marker and "files" in marker)
                if not recorded:
                    continue  # an interrupted study of a writer that records no files: the pattern's
                listed = listed_outputs(out) if listed is None else listed
                if "/".join(rel) in listed:
                    continue
            return "/".join(rel)
    if errors:
        exc = errors[0]
        raise InputError(f"cannot read {str(exc.filename)!r}: {exc.strerror or exc}: not replacing it")
    return None


def remove_temporaries(out: str | Path, command: Command) -> list[str]:
    """Delete the temporaries an interrupted ``command`` left below its folder ``out``
    (exact writer names only, see :func:`_foreign_entry`); return their relative paths.

    Only call it while holding the folder's lock (:func:`open_study_dir`): another
    writer's temporaries are live.
    """
    root = Path(out)
    patterns = OUTPUT_FILES[command]
    removed: list[str] = []
    for top, dirs, files in os.walk(root):
        rel_top = Path(top).relative_to(root).parts
        for name in sorted(dirs):
            of = _temp_dir_of(name)
            path = os.path.join(top, name)
            if of is not None and not os.path.islink(path) and any(_matches((*rel_top, of), p, True) for p in patterns):
                dirs.remove(name)
                shutil.rmtree(path, ignore_errors=True)
                removed.append("/".join((*rel_top, name)))
        for name in sorted(files):
            of = _temp_file_of(name)
            path = os.path.join(top, name)
            if of is not None and any(_matches((*rel_top, of), p, False) for p in patterns):
                with contextlib.suppress(FileNotFoundError):
                    if stat.S_ISREG(os.lstat(path).st_mode):
                        os.unlink(path)
                        removed.append("/".join((*rel_top, name)))
    return removed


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


def write_marker(
    out_dir: str | Path, command: Command, key: str | None = None, files: Iterable[str] | None = None
) -> Path:
    """Write ``out_dir/``:data:`OUTPUT_MARKER` naming ``command``, :data:`OUTPUT_FORMAT`
    and, if given, the result's ``key`` and ``files``: relative paths of outputs that only
    a wildcard of :data:`OUTPUT_FILES` names (a study's ``figures/*.png``), recorded before
    they appear so that an interrupted study's folder still counts them as its own while
    no manifest lists them."""
    path = Path(out_dir) / OUTPUT_MARKER
    data: dict[str, object] = {"command": command, "format": OUTPUT_FORMAT}
    if key is not None:
        data["key"] = key
    if files is not None:
        data["files"] = sorted(set(files))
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
    name_max = _name_max(probe_in)
    parts = Path(path).parts
    for i, part in enumerate(parts):
        # The last name is written first as its temporary sibling (atomic_file, atomic_dir).
        extra = _TEMP_OVERHEAD + len(os.fsencode(Path(part).suffix)) if i == len(parts) - 1 else 0
        if len(os.fsencode(part)) + extra > name_max:
            raise InputError(
                f"{what} {str(path)!r}: the name {part[:40]!r}... is too long ({len(os.fsencode(part))} bytes, "
                f"at most {name_max - extra} here)"
            )
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-probe-", dir=probe_in))
    except OSError as exc:
        raise InputError(f"{what} {str(path)!r}: cannot write into {str(probe_in)!r}: {exc.strerror or exc}") from None


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


# What a temporary adds to a name: the leading dot and ``.partial-XXXXXXXX`` (plus the suffix again).
_TEMP_OVERHEAD = len(".") + len(".partial-") + 8


def check_name_fits(folder: str | Path, name: str, what: str) -> None:
    """Refuse an output file ``name`` to be written into ``folder`` (which need not exist)
    whose name, or its temporary's (:func:`atomic_file`), is longer than the file system
    allows, before any work.

    Raises
    ------
    InputError
        Naming ``what`` and the allowed length.
    """
    probe = Path(folder).resolve()
    while not probe.exists():
        probe = probe.parent
    allowed = _name_max(probe) - _TEMP_OVERHEAD - len(os.fsencode(Path(name).suffix))
    if len(os.fsencode(name)) > allowed:
        raise InputError(
            f"{what} {name[:40]!r}... is too long for a file name ({len(os.fsencode(name))} bytes, "
            f"at most {allowed} here); shorten it"
        )


# Descriptors holding a folder's lock in this process, with the folder's (device, inode):
# a second open of a folder this process holds is its own, not another command's. A
# forked child (a study's pool worker) closes its copies at once: the lock then ends with
# the process that took it, not with the last of its workers (which die with it, but some
# milliseconds later).
_HELD_LOCKS: dict[int, tuple[int, int]] = {}


def _drop_inherited_locks() -> None:
    for fd in _HELD_LOCKS:
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_LOCKS.clear()


os.register_at_fork(after_in_child=_drop_inherited_locks)


def _lock(out: Path) -> tuple[int, bool]:
    """An open descriptor of the folder holding an exclusive ``flock`` on it (and True), or
    one of a folder this process holds already (and False); an InputError if another
    process holds it."""
    try:
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as exc:
        raise InputError(f"cannot open output directory {str(out)!r}: {exc.strerror or exc}") from None
    st = os.fstat(fd)
    if (st.st_dev, st.st_ino) in _HELD_LOCKS.values():
        return fd, False  # this process holds it already (an earlier open of the same folder)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise InputError(
            f"output directory {str(out)!r} is in use by another quartercar command (it holds the folder's lock); "
            "wait for it to finish or choose another --out"
        ) from None
    except OSError as exc:  # a file system without locks: refuse rather than race
        os.close(fd)
        raise InputError(f"cannot lock output directory {str(out)!r}: {exc.strerror or exc}") from None
    _HELD_LOCKS[fd] = (st.st_dev, st.st_ino)
    return fd, True


def open_study_dir(out_dir: str | Path, command: Command, key: str | None = None, force: bool = False) -> Path:
    """:func:`locked_study_dir` with the lock held until this process exits (a command's
    life); a later call on the same folder from this process is not refused."""
    held = locked_study_dir(out_dir, command, key, force)
    out = held.__enter__()
    _PROCESS_HELD.append(held)
    return out


# The folders open_study_dir locked for the rest of the process.
_PROCESS_HELD: list[contextlib.AbstractContextManager[Path]] = []


@contextlib.contextmanager
def locked_study_dir(
    out_dir: str | Path, command: Command, key: str | None = None, force: bool = False
) -> Iterator[Path]:
    """Create (or reopen for resuming) a study's output directory, lock it for the block
    and mark it as ``command``'s.

    The lock is an exclusive ``fcntl.flock`` on the directory itself, held until the block
    ends (the kernel drops it when the process dies, however it dies): a second command
    on the same folder is refused at once (this process's own second block on it is not).
    Under the lock the folder is checked again (:func:`check_output_dir`) and the
    temporaries an interrupted run left in it are deleted (:func:`remove_temporaries`);
    nothing else in it is: the caller removes stale artifacts once every input (and the
    results store) has been validated. ``key`` and ``force``: see :func:`check_output_dir`;
    a new folder's marker records ``key``, an existing one's is left to the caller to
    rewrite (:func:`write_marker`) once its inputs are validated.

    Raises
    ------
    InputError
        A file or a directory that is not an earlier output of ``command`` (see
        :func:`check_output_dir`), a directory that cannot be created, or one locked by
        another process.
    """
    out = Path(out_dir)
    if not out.is_dir() or out.is_symlink():
        check_output_dir(out, command, key, force)  # before creating anything
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create output directory {str(out)!r}: {exc.strerror or exc}") from None
    # The lock first: a folder another command is writing is reported as such, and it
    # does not change while it is checked.
    fd, _owner = _lock(out)
    # Held here: a generator left open until interpreter shutdown may run its finally after
    # the module's globals are gone.
    held, close = _HELD_LOCKS, os.close
    try:
        check_output_dir(out, command, key, force)
        remove_temporaries(out, command)
        try:
            if read_marker(out) is None:
                write_marker(out, command, key)
        except OSError as exc:
            raise InputError(f"cannot create output directory {str(out)!r}: {exc.strerror or exc}") from None
        yield out
    finally:
        held.pop(fd, None)
        close(fd)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    The temporary name starts with a dot and keeps the suffix (``.run.rrd.partial-xyz.rrd``),
    so tools that sniff extensions still work on it. On any exception it is removed.
    """
    out = Path(path)
    _refuse_special(out)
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
    try:
        _refuse_special(out)  # again: it may have appeared during the work
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, out)


def _refuse_special(path: Path) -> None:
    """Refuse an existing ``path`` that is not a regular file: renaming onto it would
    replace a device node, a FIFO, a socket or a symbolic link."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise InputError(f"output file {str(path)!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        kinds = {stat.S_IFDIR: "a directory", stat.S_IFLNK: "a symbolic link"}
        kind = kinds.get(stat.S_IFMT(mode), "not a regular file")
        raise InputError(f"output file {str(path)!r} exists and is {kind}: not replacing it")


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
