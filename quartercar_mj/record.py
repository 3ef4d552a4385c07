"""The record of a run: ``run.json``'s content and the trajectory table.

Core data that the logs (:mod:`quartercar_mj.viz`) and the output folders
(:mod:`quartercar_mj.app.output`) both read.
"""

from __future__ import annotations

import functools
import math
import platform
from importlib import metadata
from pathlib import Path

import numpy as np

from .environment import lock_line
from .limits import limits_record
from .sim import COLUMNS, RunResult


def software_versions() -> dict[str, str]:
    """Versions of Python and the libraries that determine a run's numbers (a fresh copy)."""
    return dict(_software_versions())


@functools.lru_cache(maxsize=1)
def _software_versions() -> dict[str, str]:
    # Reading installed-package metadata costs ~1.7 ms per package and versions cannot
    # change inside a process: a study writing thousands of records reads them once.
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("quartercar-mj", "mujoco", "numpy", "scipy", "numba", "control", "rerun-sdk", "mcap"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    out["lock"] = lock_line()
    return out


def jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    return str(obj)


def run_record(result: RunResult) -> dict:
    """The ``run.json`` content: spec, software versions, metrics, the limits checked and
    crossed (:mod:`quartercar_mj.limits`), controller design."""
    spec = result.spec
    return jsonable(
        {
            "spec": spec.to_dict(),
            "spec_key": spec.key(),
            "input_sha256": spec.input_digests(),
            "substeps": spec.substeps,
            "n_ticks": spec.n_ticks,
            "road": spec.road.build(spec.seed).describe(),
            "versions": software_versions(),
            "metrics": result.metrics,
            "limits": limits_record(result.limits),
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
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g", encoding="utf-8")
