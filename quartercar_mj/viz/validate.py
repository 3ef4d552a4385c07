"""Checking log files with the formats' own tools.

* ``.rrd``: ``rerun rrd verify`` (exit status **and** its "1 file verified" count: it
  exits 0 on an empty or garbage file) plus a full decode with ``rerun.chunk``.
* ``.mcap``: ``rerun mcap check`` (schemas, channels, time order, chunk CRCs) plus a full
  front-to-back read with the ``mcap`` stream reader and ``validate_crcs=True`` (chunk
  CRCs and the data-section CRC, which also covers the metadata records).

RRD files carry no checksums: a byte flipped inside an LZ4-compressed payload can decode
to different numbers without any error (measured: 10 of 19 single-byte flips at evenly
spread positions of a 12 s run's run.rrd passed both checks, 1 of 19 for a 1 s run). MCAP
chunks have CRCs, so there it is caught. Every output folder therefore carries a
``SHA256SUMS`` manifest (:mod:`quartercar_mj.integrity`), and :func:`check_path` verifies
it along with the format checks.
"""

from __future__ import annotations

import importlib.util
import os
import stat
import subprocess
from dataclasses import dataclass
from pathlib import Path

# Every call to the rerun binary ends within this [s]; a corrupt input can make some
# rerun subcommands hang (``mcap convert``).
RERUN_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class Check:
    """Outcome of a file check.

    Attributes
    ----------
    ok : bool
    detail : str
        The tool's message (last lines) or the reader's error.
    """

    ok: bool
    detail: str


def rerun_binary() -> Path:
    """The native ``rerun`` executable shipped in the rerun-sdk wheel (``rerun_cli/rerun``).

    The ``rerun`` console script is a Python wrapper around it; calling the binary itself
    means a timeout or kill reaches the process doing the work.
    """
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("rerun_cli (from rerun-sdk) is not installed")
    exe = Path(next(iter(spec.submodule_search_locations))) / "rerun"
    if not exe.is_file():
        raise FileNotFoundError(f"rerun binary missing at {exe}")
    return exe


def _run(args: list[str]) -> tuple[int, str]:
    try:
        # The tool prints UTF-8 (check marks) whatever the locale: decoded as such, not as the locale's.
        proc = subprocess.run(
            [str(rerun_binary()), *args],
            capture_output=True,
            encoding="utf-8",
            errors="replace",
            timeout=RERUN_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return 124, f"rerun {' '.join(args[:2])} timed out after {RERUN_TIMEOUT_S:g} s"
    return proc.returncode, (proc.stdout + proc.stderr).strip()


def _tail(text: str, n: int = 3) -> str:
    return " | ".join(line.strip() for line in text.splitlines()[-n:])


def verify_rrd(path: str | Path) -> Check:
    """Verify a Rerun recording: ``rerun rrd verify`` plus a full decode."""
    p = Path(path)
    if not p.is_file():
        return Check(False, f"{p} does not exist")
    rc, out = _run(["rrd", "verify", str(p)])
    if rc != 0 or "1 file verified without error" not in out:
        return Check(False, f"rerun rrd verify (status {rc}): {_tail(out)}")
    import rerun.chunk as rc_mod

    try:
        n = sum(1 for _ in rc_mod.RrdReader(str(p)).store().stream())
    except Exception as exc:  # the reader raises RuntimeError with the codec's message
        return Check(False, f"decoding failed: {str(exc).splitlines()[0]}")
    return Check(n > 0, f"1 file verified, {n} chunks decoded")


def check_mcap(path: str | Path) -> Check:
    """Check an MCAP file: ``rerun mcap check`` plus a full CRC-checked read."""
    p = Path(path)
    if not p.is_file():
        return Check(False, f"{p} does not exist")
    rc, out = _run(["mcap", "check", str(p)])
    if rc != 0:
        return Check(False, f"rerun mcap check (status {rc}): {_tail(out)}")
    from mcap.records import DataEnd, Message
    from mcap.stream_reader import StreamReader

    try:
        with open(p, "rb") as f:
            # Reading the stream front to back also checks the data-section CRC, which
            # covers records outside chunks (e.g. metadata) that ``mcap check`` skips.
            records = list(StreamReader(f, validate_crcs=True).records)
        n = sum(isinstance(r, Message) for r in records)
        if not any(isinstance(r, DataEnd) for r in records):
            return Check(False, "no DataEnd record: the file was cut")
    except Exception as exc:  # mcap raises format-specific errors (CRC, record length, zstd)
        return Check(False, f"reading failed: {type(exc).__name__}: {exc}")
    return Check(n > 0, f"rerun mcap check ok, {n} messages read with CRCs checked")


@dataclass(frozen=True)
class FileReport:
    """The checks of one file below a checked path.

    Attributes
    ----------
    path : Path
    checks : tuple of (str, Check)
        ``("sha256", ...)`` when a ``SHA256SUMS`` lists the file, ``("format", ...)`` for
        ``.rrd`` and ``.mcap`` files.
    """

    path: Path
    checks: tuple[tuple[str, Check], ...]

    @property
    def ok(self) -> bool:
        return all(c.ok for _, c in self.checks)


FORMAT_CHECKS = {".rrd": verify_rrd, ".mcap": check_mcap}


def _walk(root: Path) -> tuple[list[Path], list[tuple[Path, str]]]:
    """Every entry below ``root`` that is not a directory (symbolic links included, never
    followed), and the folders that could not be read, with the reason."""
    entries: list[Path] = []
    errors: list[tuple[Path, str]] = []

    def failed(exc: OSError) -> None:
        errors.append((Path(exc.filename), exc.strerror or str(exc)))

    for top, dirs, files in os.walk(root, onerror=failed):
        links = [d for d in dirs if os.path.islink(os.path.join(top, d))]
        dirs[:] = sorted(d for d in dirs if d not in links)
        entries.extend(Path(top) / name for name in sorted(files + links))
    return entries, errors


def _store_commands() -> tuple[str, ...]:
    """The commands whose folders keep an unlisted, resumable results store
    (integrity.UNLISTED): those whose outputs (atomic.OUTPUT_FILES) include one."""
    from quartercar_mj.atomic import OUTPUT_FILES

    return tuple(c for c, files in OUTPUT_FILES.items() if "store.sqlite" in files)


def _nested_run_depths() -> dict[str, int]:
    """Where a command's folder holds runs with their own manifests (``runs/TIRE/SPEED``
    of a tire comparison, ``runs/CASE`` of a rig validation): how many folders down."""
    from quartercar_mj.atomic import OUTPUT_FILES
    from quartercar_mj.sumsfile import SUMS_NAME

    depths = {}
    for command, files in OUTPUT_FILES.items():
        for pattern in files:
            parts = pattern.split("/")
            if parts[0] == "runs" and parts[-1] == SUMS_NAME:
                depths[command] = len(parts) - 1
    return depths


def _command_of(folder: Path) -> str | None:
    from quartercar_mj.atomic import read_marker

    marker = read_marker(folder)
    command = marker.get("command") if marker else None
    return command if isinstance(command, str) else None


def _own_run(command: str | None, folder: Path, nested: Path) -> bool:
    """Whether ``nested`` (a folder with a manifest below ``folder``) is one of the runs
    ``command`` writes with their own manifests; any other nested manifest vouches for
    nothing, so its files must be listed in ``folder``'s."""
    rel = nested.relative_to(folder).parts
    depths = _nested_run_depths()
    return command in depths and len(rel) == depths[command] and rel[0] == "runs"


def _hidden(p: Path, root: Path) -> bool:
    return any(part.startswith(".") for part in p.relative_to(root).parts)


def check_path(path: str | Path) -> list[FileReport]:
    """Check a log file, or every manifest and log file below a folder.

    A folder's ``SHA256SUMS`` files (a run's, a study's, every run inside a tire
    comparison) are verified entry by entry (:func:`~quartercar_mj.integrity.verify_sums`),
    and every file below a manifest's folder must be listed in it, except those of
    :data:`~quartercar_mj.integrity.UNLISTED` beside it and those below a subfolder
    with its own manifest. An output folder (one holding a file of
    :data:`~quartercar_mj.integrity.OUTPUT_MARKERS`) without a manifest fails, and so
    does a folder that cannot be read. Every ``.rrd`` and ``.mcap`` file goes through
    :func:`verify_rrd` / :func:`check_mcap`. Hidden files (temporary names of
    interrupted writes) are not searched for manifests and logs, but one inside a
    manifest's folder fails as unlisted.

    Parameters
    ----------
    path : path
        A ``.rrd`` or ``.mcap`` file, or a folder.

    Returns
    -------
    list of FileReport
        Sorted by path; empty if the folder holds nothing to check.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    ValueError
        ``path`` is a file of another kind, or cannot be looked up.
    """
    from quartercar_mj.integrity import OUTPUT_MARKERS, SUMS_NAME, UNLISTED, verify_sums

    root = Path(path)
    try:
        st = os.stat(root)
    except FileNotFoundError:
        raise FileNotFoundError(f"{str(root)!r} does not exist") from None
    except (OSError, ValueError) as exc:  # a symlink loop, a name too long, an embedded NUL
        raise ValueError(f"{str(root)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    if stat.S_ISREG(st.st_mode):
        if root.suffix not in FORMAT_CHECKS:
            raise ValueError(f"{str(root)!r} is not a .rrd or .mcap file or a folder")
        return [FileReport(root, (("format", FORMAT_CHECKS[root.suffix](root)),))]
    if not stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{str(root)!r} is not a .rrd or .mcap file or a folder")
    checks: dict[Path, list[tuple[str, Check]]] = {}

    def fail(p: Path, kind: str, detail: str) -> None:
        checks.setdefault(p, []).append((kind, Check(False, detail)))

    entries, errors = _walk(root)
    for folder, reason in errors:
        fail(folder, "read", f"cannot read this folder: {reason}")
    visible = [p for p in entries if not _hidden(p, root)]
    manifests = sorted(p.parent for p in visible if p.name == SUMS_NAME)
    for folder in manifests:
        listed = set()
        for entry in verify_sums(folder):
            listed.add(folder / entry.name)
            checks.setdefault(folder / entry.name, []).append(("sha256", Check(entry.ok, entry.detail)))
        command = _command_of(folder)
        nested = [m for m in manifests if m != folder and folder in m.parents and _own_run(command, folder, m)]
        unlisted = UNLISTED if command in _store_commands() else (SUMS_NAME,)
        for p in entries:
            if folder not in p.parents or p in listed or any(m in p.parents for m in nested):
                continue
            if p.parent == folder and p.name in unlisted:
                continue
            fail(p, "sha256", f"not listed in {SUMS_NAME}: this file cannot be verified")
    # An output folder without its manifest cannot be verified (deleted, or cut before
    # the manifest was written): that is a failure, not a pass.
    folders = {p.parent for p in visible if p.name in OUTPUT_MARKERS}
    for folder in sorted(f for f in folders if f not in manifests):
        fail(folder / SUMS_NAME, "sha256", "missing: this output folder cannot be verified")
    for p in visible:
        if p.suffix in FORMAT_CHECKS and p.is_file() and not p.is_symlink():
            checks.setdefault(p, []).append(("format", FORMAT_CHECKS[p.suffix](p)))
    return [FileReport(p, tuple(c)) for p, c in sorted(checks.items())]
