"""SHA-256 manifests of output folders (``SHA256SUMS``, the format of GNU ``sha256sum``).

Every run folder and every study folder gets one, written last, so a copy of the folder
can be checked byte for byte: ``quartercar check FOLDER`` (or ``sha256sum -c SHA256SUMS``
inside it). It matters most for ``.rrd`` files, which carry no checksums of their own: a
flipped byte in a compressed payload can decode to different numbers without an error.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .atomic import atomic_file
from .sumsfile import SUMS_NAME, manifest_lines, parse_sums_line, sums_line

# Files that mark a folder as one of this project's outputs (run, tire comparison,
# study, rig validation): such a folder must carry a manifest.
OUTPUT_MARKERS = ("quartercar-output.json", "run.json", "comparison.csv", "store.sqlite", "VALIDATION.md")
_BLOCK_BYTES = 1 << 20


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(_BLOCK_BYTES):
            h.update(block)
    return h.hexdigest()


def write_sums(folder: str | Path, names: Iterable[str] | None = None, exclude: Iterable[str] = ()) -> Path:
    """Write ``folder/SHA256SUMS`` for ``names`` (default: every file below ``folder``).

    Parameters
    ----------
    folder : path
    names : iterable of str, optional
        Paths relative to ``folder`` (``/``-separated). When omitted: every file below
        ``folder`` except hidden ones (temporary names of the atomic writers start with a
        dot), ``SHA256SUMS`` itself, files in subfolders that have their own manifest
        (the runs inside a tire comparison), and ``exclude``.
    exclude : iterable of str
        Relative paths left out of the default listing (a study's resumable
        ``store.sqlite``, which changes when the study is resumed).

    Returns
    -------
    Path
        The manifest, written under a temporary name and renamed.
    """
    root = Path(folder)
    if names is None:
        skip = set(exclude)
        files = [p.relative_to(root) for p in root.rglob("*") if p.is_file()]
        own = {rel.parent for rel in files if rel.name == SUMS_NAME and rel.parent != Path(".")}
        names = sorted(
            rel.as_posix()
            for rel in files
            if rel.name != SUMS_NAME
            and rel.as_posix() not in skip
            and not any(part.startswith(".") for part in rel.parts)
            and not any(d == rel.parent or d in rel.parents for d in own)
        )
    lines = "".join(sums_line(sha256_of(root / name), name) for name in names)
    out = root / SUMS_NAME
    with atomic_file(out) as tmp:
        tmp.write_text(lines, encoding="utf-8")
    return out


@dataclass(frozen=True)
class SumCheck:
    """One manifest entry checked against the file.

    Attributes
    ----------
    name : str
        Path relative to the manifest's folder.
    ok : bool
    detail : str
        ``"matches"``, ``"missing"`` or ``"differs (...)"``.
    """

    name: str
    ok: bool
    detail: str


# A folder's files a manifest does not list: itself, and a study's resumable store (and
# SQLite's journals beside it), which changes when the study is resumed.
UNLISTED = (SUMS_NAME, "store.sqlite", "store.sqlite-journal", "store.sqlite-wal", "store.sqlite-shm")
MAX_MANIFEST_BYTES = 16 << 20


def safe_relative(name: str) -> bool:
    """Whether a manifest name is a normalised relative path inside its folder."""
    parts = name.split("/")
    return "\0" not in name and not name.startswith("/") and all(part not in ("", ".", "..") for part in parts)


def _read_manifest(path: Path) -> str | SumCheck:
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode):
            return SumCheck(SUMS_NAME, False, "the manifest is not a regular file")
        if st.st_size > MAX_MANIFEST_BYTES:
            return SumCheck(SUMS_NAME, False, f"the manifest is larger than {MAX_MANIFEST_BYTES >> 20} MiB")
        with open(path, "rb") as f:
            data = f.read(MAX_MANIFEST_BYTES + 1)
    except OSError as exc:
        return SumCheck(SUMS_NAME, False, f"cannot read the manifest: {exc.strerror or exc}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return SumCheck(SUMS_NAME, False, "the manifest is not a text file (damaged)")


def _check_entry(root: Path, name: str, digest: str) -> SumCheck:
    path = root / name
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return SumCheck(name, False, "missing")
    except OSError as exc:
        return SumCheck(name, False, f"cannot read: {exc.strerror or exc}")
    if stat.S_ISLNK(st.st_mode):
        return SumCheck(name, False, "a symbolic link, not a file of the folder")
    if not stat.S_ISREG(st.st_mode):
        return SumCheck(name, False, "not a regular file")
    if os.path.realpath(path) != os.path.join(os.path.realpath(root), name):
        return SumCheck(name, False, "reached through a symbolic link, not a file of the folder")
    try:
        got = sha256_of(path)
    except OSError as exc:
        return SumCheck(name, False, f"cannot read: {exc.strerror or exc}")
    if got != digest:
        return SumCheck(name, False, f"differs (listed {digest[:12]}..., file {got[:12]}...)")
    return SumCheck(name, True, "matches")


def verify_sums(folder: str | Path) -> list[SumCheck]:
    """Check every entry of ``folder/SHA256SUMS``.

    Names must be normalised relative paths inside ``folder`` (no ``/`` at the start,
    no ``.`` or ``..`` parts) naming regular files, not symbolic links; GNU binary-mode
    lines (``digest *name``) and escaped names are accepted.

    Returns
    -------
    list of SumCheck
        One per manifest line, in its order; a malformed or unsafe line is a failed entry,
        and an empty, unreadable or non-text manifest one failed entry named ``SHA256SUMS``.

    Raises
    ------
    FileNotFoundError
        The folder has no manifest.
    """
    root = Path(folder)
    if not os.path.lexists(root / SUMS_NAME):
        raise FileNotFoundError(f"{str(root / SUMS_NAME)!r} does not exist")
    text = _read_manifest(root / SUMS_NAME)
    if isinstance(text, SumCheck):
        return [text]
    if not text.strip():
        return [SumCheck(SUMS_NAME, False, "the manifest lists no files (damaged or emptied)")]
    out, seen = [], set()
    for line in manifest_lines(text):
        parsed = parse_sums_line(line)
        if parsed is None:
            out.append(SumCheck(line[:60], False, "malformed SHA256SUMS line"))
            continue
        digest, name = parsed
        if not safe_relative(name):
            out.append(SumCheck(name[:200], False, "not a relative path inside the folder"))
        elif name in seen:
            out.append(SumCheck(name, False, "listed twice"))
        else:
            seen.add(name)
            out.append(_check_entry(root, name, digest))
    return out
