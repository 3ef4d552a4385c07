"""``quartercar sweep``: run a user study, then write its results table, figures and recording."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..atomic import atomic_dir, check_name_fits, locked_study_dir, write_marker
from ..integrity import SUMS_NAME, write_sums
from ..store import Store
from ..studies.execute import StudyOutcome, make_executor, run_studies
from ..studies.grid import SWEEP_RRD_METRICS, Study
from ..studies.table import study_rows, write_results_csv, write_results_parquet
from ..viz import figures
from ..viz.sweep import write_sweep_rrd
from .study_dir import check_study_inputs, remove_stale, stale_figures, studies_key


def figure_name(*parts: Any) -> str:
    """A file-system-safe figure name from its parts."""
    text = "-".join(str(p) for p in parts)
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text) + ".png"


def write_sweep(
    study: Study,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_outcome: Callable[[StudyOutcome], None] | None = None,
    force: bool = False,
) -> dict[str, Path]:
    """Run a study into ``out_dir`` (resuming from its store) and write its artifacts.

    Writes ``store.sqlite`` (resumable), ``results.csv`` and ``results.parquet`` (the same
    rows), ``sweep.rrd`` and one figure per vehicle (per cell of a vehicle-parameter grid)
    and road under ``figures/``: normalized metrics against speed, over several seeds
    their median and 10-90 % band. A folder of another study (its marker's key) is
    refused unless ``force`` (then its store is kept and its tables rewritten).

    Returns
    -------
    dict
        Artifact name to path.
    """
    check_study_inputs([study])
    names = [
        figure_name(study.name, veh_label, road_label)
        for veh_label in study.vehicle_labels().values()
        for road_label in study.road_labels().values()
    ]
    for name in names:  # before any run: a name the file system refuses would fail only at the end
        check_name_fits(Path(out_dir) / "figures", name, "figure name")
    key = studies_key([study])
    with locked_study_dir(out_dir, "sweep", key, force) as out:
        return _write_sweep_into(out, study, key, names, scheduler, workers, progress, on_outcome)


def _write_sweep_into(
    out: Path,
    study: Study,
    key: str,
    names: list[str],
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    on_outcome: Callable[[StudyOutcome], None] | None,
) -> dict[str, Path]:
    """:func:`write_sweep`'s work in its locked folder ``out``."""
    with Store(out / "store.sqlite") as store:
        # Only now that the inputs and the store are validated: a previous study's table
        # must not pass for this one's if this one fails.
        own = stale_figures(out)
        remove_stale(out, ("results.csv", "results.parquet", "sweep.rrd", SUMS_NAME))
        # The folder now holds this study (a --force'd one too); the earlier figures stay its own.
        write_marker(out, "sweep", key, files=own)
        with make_executor(scheduler, workers) as executor:
            outcome = run_studies([study], store, executor, progress)
        if on_outcome is not None:
            on_outcome(outcome)
        rows = study_rows(study, store)
    seeds = study.effective_seeds()
    spread = f" (median and 10-90 % band over {len(seeds)} seeds)" if len(seeds) > 1 else ""
    # Recorded before the new figures/ replaces the old one: a kill in between leaves both listed.
    write_marker(out, "sweep", key, files=[*own, *(f"figures/{n}" for n in names)])
    with atomic_dir(out / "figures") as tmp:
        for veh_label in study.vehicle_labels().values():
            for _road, road_label in study.road_labels().items():
                sel = [r for r in rows if r.get("vehicle", r["vehicle.name"]) == veh_label and r["road"] == road_label]
                figures.normalized_vs_speed(
                    sel,
                    tmp / figure_name(study.name, veh_label, road_label),
                    f"{study.title}: {veh_label} vehicle, {road_label} road{spread}",
                )
    write_sweep_rrd(rows, out / "sweep.rrd", metrics=SWEEP_RRD_METRICS, title=study.name)
    write_results_parquet(rows, out / "results.parquet")
    write_results_csv(rows, out / "results.csv")
    return {
        "store": out / "store.sqlite",
        "results": out / "results.csv",
        "table": out / "results.parquet",
        "figures": out / "figures",
        "recording": out / "sweep.rrd",
        "checksums": write_sums(out, exclude=("store.sqlite",)),
    }
