"""Logs users can inspect: Rerun recordings and MCAP files of runs and sweeps.

``viz`` only reads finished results (trajectories, specs, metrics); it never steers the
simulation.

* :func:`write_logs`: a run's ``run.rrd``, ``run.mcap`` and ``layout.foxglove.json``.
* :func:`viz.sweep.write_sweep_rrd`: a study's ``sweep.rrd`` (metric against speed).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from quartercar_mj.sim import RunResult

RUN_RRD = "run.rrd"
RUN_MCAP = "run.mcap"
FOXGLOVE_LAYOUT = "layout.foxglove.json"


def write_logs(result: RunResult, out_dir: str | Path, record: dict[str, Any] | None = None) -> list[Path]:
    """Write ``run.rrd``, ``run.mcap`` and ``layout.foxglove.json`` into ``out_dir``.

    Each file is written under a temporary name and renamed when complete.

    Parameters
    ----------
    result : RunResult
        A finished run.
    out_dir : path
        An existing directory (``write_run`` passes its temporary directory).
    record : dict, optional
        The run record (``run.json`` content).

    Returns
    -------
    list of Path
        The written files.
    """
    from quartercar_mj.atomic import atomic_file

    from .bounded import bounded_write
    from .mcap_file import foxglove_layout, write_run_mcap
    from .rrd import write_run_rrd

    out = Path(out_dir)
    files = [write_run_rrd(result, out / RUN_RRD, record)]
    bounded_write(lambda: files.append(write_run_mcap(result, out / RUN_MCAP, record)), out / RUN_MCAP)
    with atomic_file(out / FOXGLOVE_LAYOUT) as tmp:
        tmp.write_text(foxglove_layout(result.trajectory.names) + "\n", encoding="utf-8")
    return files + [out / FOXGLOVE_LAYOUT]
