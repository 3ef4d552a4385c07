"""Writing a run's folder: ``run.json``, ``trajectory.csv``, ``model.xml``, the logs
``run.rrd`` (Rerun), ``run.mcap`` and ``layout.foxglove.json`` (Foxglove) from
:mod:`quartercar_mj.viz`, and last ``SHA256SUMS`` over all of them
(:mod:`quartercar_mj.integrity`).

Everything is written into a temporary sibling directory that is renamed into place
only when complete (:func:`quartercar_mj.atomic.atomic_dir`), so an interrupted or failed
run never leaves a folder that looks finished.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..atomic import Command, atomic_dir
from ..integrity import write_sums
from ..record import run_record, write_csv
from ..sim import RunResult
from ..viz import write_logs


def write_run(
    result: RunResult,
    out_dir: str | Path,
    log: bool = True,
    force: bool = False,
    *,
    command: Command = "run",
    record_extra: dict[str, Any] | None = None,
    extra_files: Callable[[Path], None] | None = None,
) -> Path:
    """Write a run's files into ``out_dir`` atomically.

    Parameters
    ----------
    result : RunResult
    out_dir : path
    log : bool
        Also write ``run.rrd``, ``run.mcap`` and ``layout.foxglove.json`` (see :mod:`viz`).
        ``SHA256SUMS`` (every file's digest) is written either way.
    force : bool
        Replace a folder holding another run (its marker's key is the spec's
        :meth:`~quartercar_mj.spec.RunSpec.key`); the same run is replaced either way.
    command : str
        The command the folder is of (``"hil"``: ``quartercar hil serve``'s run folder).
    record_extra : dict, optional
        More entries of ``run.json``.
    extra_files : callable, optional
        Writes more files into the temporary folder (``timing.csv``) before the manifest.

    Returns
    -------
    Path
        The finished output directory.
    """
    record = run_record(result) | (record_extra or {})
    with atomic_dir(out_dir, command, record["spec_key"], force) as tmp:
        write_csv(result, tmp / "trajectory.csv")
        # UTF-8 whatever the locale (a user's MJCF may name a geom "gelände").
        (tmp / "model.xml").write_text(result.model_xml, encoding="utf-8")
        (tmp / "run.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        if log:
            write_logs(result, tmp, record)
        if extra_files is not None:
            extra_files(tmp)
        write_sums(tmp)
    return Path(out_dir)
