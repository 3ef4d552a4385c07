"""The folder of ``quartercar trade-off``: road files, the resumable store, the carpet's table, figure and summary."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..atomic import atomic_file, open_study_dir, write_marker
from ..integrity import SUMS_NAME, write_sums
from ..spec import digest
from ..store import Store
from ..studies.execute import StudyOutcome, make_executor, run_studies
from ..tradeoff import ROW_FIELDS, TradeOff, table
from ..viz.carpet import carpet
from .bench import _write_csv
from .study_dir import remove_stale

STALE = ("trade-off.csv", "trade-off.png", "SUMMARY.md", SUMS_NAME)


def _fmt(r: Mapping, q: str, interval: bool) -> str:
    v = r[f"{q}_rms"]
    if not math.isfinite(v):
        return "-"
    return f"{v:.4g} [{r[f'{q}_low_95']:.4g}, {r[f'{q}_high_95']:.4g}]" if interval else f"{v:.4g}"


def summary(trade: TradeOff, rows: Sequence[Mapping], outcome: StudyOutcome | None) -> str:
    """``SUMMARY.md``: the conditions, then per point the MuJoCo RMS with its interval beside the covariance."""
    road = trade.road_model
    lines = [
        f"# Trade-off carpet: {trade.vehicle.name} vehicle, ISO 8608 class {trade.iso_class}, {trade.speed_mps:g} m/s",
        "",
        f"Road: velocity-input white noise, G_d(n0) = {road.gd_n0_m3:.4g} m^3, height RMS "
        f"{1e3 * road.height_rms_m:.3g} mm (docs/bench.md). MuJoCo: {len(trade.seeds)} road seeds "
        f"({', '.join(map(str, trade.seeds))}) of {trade.duration_s:g} s per point, RMS after {trade.settle_s:g} s, "
        "95 % interval over the seeds (Student t); covariance: the discrete Lyapunov equation of the same law.",
        "",
    ]
    if outcome is not None:
        lines += [outcome.summary(), ""]
    lines += [
        "| controller | parameter | value | Wk acc. [m/s^2] MuJoCo | covariance | travel [m] MuJoCo | covariance "
        "| tire load [N] MuJoCo | covariance | saturated | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    cov = {(r["controller"], r["value"]): r for r in rows if r["source"] == "covariance"}
    for r in rows:
        if r["source"] != "mujoco":
            continue
        c = cov.get((r["controller"], r["value"]))
        cells = []
        for q in ("chassis_acc_wk", "susp_travel", "tire_load"):
            cells += [_fmt(r, q, True), _fmt(c, q, False) if c else "-"]
        status = r["status"] if c is None or c["status"] == "ok" else f"{r['status']}; covariance: {c['status']}"
        lines.append(
            f"| {r['controller']} | {r['parameter']} | {r['value']:g} | {' | '.join(cells)} | "
            f"{r['saturated']} | {status} |"
        )
    lines += [
        "",
        "A saturated point ran into the actuator limit: it is not the linear law's, and its covariance "
        "value does not apply.",
    ]
    return "\n".join(lines) + "\n"


def write_trade_off(
    trade: TradeOff,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_outcome: Callable[[StudyOutcome], None] | None = None,
    force: bool = False,
) -> tuple[Path, list[dict]]:
    """Run a carpet into ``out_dir`` (resuming from its store) and write its artifacts.

    Writes ``roads/*.csv`` (one profile per seed), ``store.sqlite`` (every point's runs,
    trajectories kept; resumable), ``trade-off.csv`` (:data:`~quartercar_mj.tradeoff.ROW_FIELDS`),
    ``trade-off.png`` (:func:`~quartercar_mj.viz.carpet.carpet`), ``SUMMARY.md`` and
    ``SHA256SUMS`` (the store left out: it changes on a resume). A folder of another
    carpet is refused unless ``force``.

    Returns
    -------
    (Path, list of dict)
        The folder and the table's rows.
    """
    key = digest(trade)
    out = open_study_dir(out_dir, "trade-off", key, force)
    roads = []
    for seed, name in zip(trade.seeds, trade.road_names(), strict=True):
        # The same bytes for the same carpet: a resumed store finds its runs' keys.
        with atomic_file(out / "roads" / name) as tmp:
            trade.write_road(seed, tmp)
        roads.append(out / "roads" / name)
    studies = trade.studies(roads)
    with Store(out / "store.sqlite") as store:
        remove_stale(out, STALE)
        write_marker(out, "trade-off", key)
        with make_executor(scheduler, workers) as executor:
            outcome = run_studies(studies, store, executor, progress)
        if on_outcome is not None:
            on_outcome(outcome)
        rows = table(trade, roads, store)
    with atomic_file(out / "trade-off.csv") as tmp:
        _write_csv(tmp, ROW_FIELDS, rows)
    with atomic_file(out / "trade-off.png") as tmp:
        carpet(
            rows,
            tmp,
            f"{trade.vehicle.name} vehicle, ISO 8608 class {trade.iso_class}, {trade.speed_mps:g} m/s: "
            f"{len(trade.seeds)} seeds of {trade.duration_s:g} s a point",
        )
    with atomic_file(out / "SUMMARY.md") as tmp:
        tmp.write_text(summary(trade, rows, outcome))
    write_sums(out, exclude=("store.sqlite",))
    return out, rows


__all__ = ["write_trade_off", "summary"]
