"""The folder of ``quartercar trade-off``: road files, the resumable store, the carpet's table, figure and summary."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..atomic import OUTPUT_MARKER, atomic_file, listed_outputs, locked_study_dir, write_marker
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
    with locked_study_dir(out_dir, "trade-off", key, force) as out:
        return _write_trade_off_into(out, trade, key, scheduler, workers, progress, on_outcome)


def _write_trade_off_into(
    out: Path,
    trade: TradeOff,
    key: str,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    on_outcome: Callable[[StudyOutcome], None] | None,
) -> tuple[Path, list[dict]]:
    """:func:`write_trade_off`'s work in its locked folder ``out``."""
    own = [f"roads/{name}" for name in trade.road_names()]
    # The road files an earlier carpet's records list (another one's, replaced with --force).
    earlier = sorted(f for f in listed_outputs(out) if f.startswith("roads/") and f not in own)
    roads = [out / f for f in own]
    with Store(out / "store.sqlite") as store:
        # Only now that the store is validated: the earlier tables go, and the road files
        # are recorded as this carpet's before they appear, so a kill while writing them
        # leaves them listed (and a user's own file in roads/ never taken for one).
        remove_stale(out, STALE)
        write_marker(out, "trade-off", key, files=[*own, *earlier])
        for f in earlier:
            (out / f).unlink(missing_ok=True)
        write_marker(out, "trade-off", key, files=own)
        for seed, path in zip(trade.seeds, roads, strict=True):
            # The same bytes for the same carpet: a resumed store finds its runs' keys.
            with atomic_file(path) as tmp:
                trade.write_road(seed, tmp)
        studies = trade.studies(roads)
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
        tmp.write_text(summary(trade, rows, outcome), encoding="utf-8")
    # The manifest lists this carpet's files only (never a file it did not write).
    write_sums(out, names=[OUTPUT_MARKER, "trade-off.csv", "trade-off.png", "SUMMARY.md", *own])
    return out, rows


__all__ = ["write_trade_off", "summary"]
