"""SHA-256 manifests of output folders (``SHA256SUMS``, the format of GNU ``sha256sum``).

Every run folder and every study folder gets one, written last, so a copy of the folder
can be checked byte for byte: ``quartercar check FOLDER`` (or ``sha256sum -c SHA256SUMS``
inside it). It matters most for ``.rrd`` files, which carry no checksums of their own: a
flipped byte in a compressed payload can decode to different numbers without an error.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .atomic import atomic_file

SUMS_NAME = "SHA256SUMS"
# Files that mark a folder as one of this project's outputs (run, tire comparison,
# study, rig validation): such a folder must carry a manifest.
OUTPUT_MARKERS = ("run.json", "comparison.csv", "store.sqlite", "VALIDATION.md")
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
    lines = "".join(f"{sha256_of(root / name)}  {name}\n" for name in names)
    out = root / SUMS_NAME
    with atomic_file(out) as tmp:
        tmp.write_text(lines)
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


def verify_sums(folder: str | Path) -> list[SumCheck]:
    """Check every entry of ``folder/SHA256SUMS``.

    Returns
    -------
    list of SumCheck
        One per manifest line, in its order; a malformed line is a failed entry, and an
        empty or non-text manifest one failed entry named ``SHA256SUMS``.

    Raises
    ------
    FileNotFoundError
        The folder has no manifest.
    """
    root = Path(folder)
    try:
        text = (root / SUMS_NAME).read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        return [SumCheck(SUMS_NAME, False, "the manifest is not a text file (damaged)")]
    if not text.strip():
        return [SumCheck(SUMS_NAME, False, "the manifest lists no files (damaged or emptied)")]
    out = []
    for line in text.splitlines():
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64 or not name:
            out.append(SumCheck(line[:60], False, "malformed SHA256SUMS line"))
            continue
        path = root / name
        if not path.is_file():
            out.append(SumCheck(name, False, "missing"))
            continue
        got = sha256_of(path)
        out.append(
            SumCheck(
                name,
                got == digest,
                "matches" if got == digest else f"differs (listed {digest[:12]}..., file {got[:12]}...)",
            )
        )
    return out
