"""Writing a run's files: ``run.json``, ``trajectory.csv``, ``model.xml``, the logs
``run.rrd`` (Rerun), ``run.mcap`` and ``layout.foxglove.json`` (Foxglove) from :mod:`viz`,
and last ``SHA256SUMS`` over all of them (:mod:`quartercar_mj.integrity`).

Everything is written into a temporary sibling directory that is renamed into place
only when complete, so an interrupted or failed run never leaves a folder that looks
finished.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import platform
import shutil
import tempfile
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np

from .errors import InputError
from .integrity import write_sums
from .sim import COLUMNS, RunResult


def software_versions() -> dict[str, str]:
    """Versions of Python and the libraries that determine a run's numbers (a fresh copy)."""
    return dict(_software_versions())


@functools.lru_cache(maxsize=1)
def _software_versions() -> dict[str, str]:
    # Reading installed-package metadata costs ~1.7 ms per package and versions cannot
    # change inside a process: a study writing thousands of records reads them once.
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("quartercar-mj", "mujoco", "numpy", "scipy", "control", "rerun-sdk", "mcap"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    return str(obj)


def run_record(result: RunResult) -> dict:
    """The ``run.json`` content: spec, software versions, metrics, controller design."""
    spec = result.spec
    return _jsonable(
        {
            "spec": spec.to_dict(),
            "spec_key": spec.key(),
            "input_sha256": spec.input_digests(),
            "substeps": spec.substeps,
            "n_ticks": spec.n_ticks,
            "road": spec.road.build(spec.seed).describe(),
            "versions": software_versions(),
            "metrics": result.metrics,
            "controller": result.controller_info,
            **({"plant": result.plant_info} if result.plant_info else {}),
            "wall_time_s": result.wall_time_s,
            "columns": result.trajectory.names,
        }
    )


def write_csv(result: RunResult, path: Path) -> None:
    """Write the trajectory as CSV; core columns first, controller internals after."""
    traj = result.trajectory
    names = list(COLUMNS) + [n for n in traj.names if n not in COLUMNS]
    data = np.column_stack([traj[n] for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")


# mkdtemp creates folders readable by the owner only; finished folders get the usual mode.
_UMASK = os.umask(0)
os.umask(_UMASK)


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


def write_run(result: RunResult, out_dir: str | Path, log: bool = True) -> Path:
    """Write a run's files into ``out_dir`` atomically.

    Parameters
    ----------
    result : RunResult
    out_dir : path
    log : bool
        Also write ``run.rrd``, ``run.mcap`` and ``layout.foxglove.json`` (see :mod:`viz`).
        ``SHA256SUMS`` (every file's digest) is written either way.

    Returns
    -------
    Path
        The finished output directory.
    """
    record = run_record(result)
    with atomic_dir(out_dir, marker="run.json") as tmp:
        write_csv(result, tmp / "trajectory.csv")
        (tmp / "model.xml").write_text(result.model_xml)
        (tmp / "run.json").write_text(json.dumps(record, indent=2) + "\n")
        if log:
            from viz import write_logs

            write_logs(result, tmp, record)
        write_sums(tmp)
    return Path(out_dir)
