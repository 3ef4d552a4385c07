"""A study's Rerun recording (``sweep.rrd``): metrics against speed, one series per controller.

The x axis of a Rerun time-series view is the active timeline, so the sweep lives in its
own recording with the integer timeline ``speed_cmps`` (speed in cm/s; 10 m/s shows as
``#1000``) and a blueprint that selects it.

Entities: ``/sweep/<group>/<metric>/<label>``, where ``<group>`` is
``<vehicle>/<road>`` when rows carry ``vehicle.name`` and ``road`` (the
:func:`quartercar_mj.studies.table.study_rows` form) and ``all`` otherwise. A metric
without a single finite value in a group (e.g. a normalized metric of a study without a
reference) gets neither entities nor a plot there, and a series without one no entity.
Each series is one line (a marker if it has a single value) with one legend entry, its label.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .bounded import layout, write_recording
from .rrd import PALETTE

APP_ID = "quartercar_mj_sweep"
TIMELINE = "speed_cmps"
# Row keys that are labels or spec fields, never metrics.
NOT_METRICS = frozenset(
    {
        "study",
        "label",
        "controller",
        "beyond_report",
        "status",
        "key",
        "speed_mps",
        "duration_s",
        "seed",
        "control_dt_s",
        "physics_dt_s",
        "tire",
        "mjcf_path",
    }
)
GROUP_KEYS = ("vehicle.name", "road")


def speed_index(speed_mps: float) -> int:
    """The ``speed_cmps`` timeline value of a speed [m/s]: centimetres per second."""
    return int(round(100.0 * speed_mps))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


def metric_names(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Row keys holding numbers that are metrics: not spec fields (dotted) nor labels."""
    names: dict[str, None] = {}
    for row in rows:
        for key, value in row.items():
            if "." not in key and key not in NOT_METRICS and _is_number(value):
                names[key] = None
    return list(names)


def _segment(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)) or "_"


def _finite(value: Any) -> bool:
    return _is_number(value) and math.isfinite(float(value))


def _group(row: Mapping[str, Any]) -> str:
    if all(k in row for k in GROUP_KEYS):
        return "/".join(_segment(row[k]) for k in GROUP_KEYS)
    return "all"


def write_sweep_rrd(
    rows: Iterable[Mapping[str, Any]],
    path: str | Path,
    metrics: Sequence[str] | None = None,
    by: str = "label",
    title: str = "sweep",
) -> Path:
    """Write a sweep's metrics against speed as a Rerun recording, atomically.

    Parameters
    ----------
    rows : iterable of mapping
        One per run: ``speed_mps`` [m/s], the series label under ``by`` (e.g. the
        controller or study variant label), metric values (numbers; ``None``/NaN are
        gaps), and optionally ``vehicle.name`` and ``road`` (the study's road label) to split the plots.
        :func:`quartercar_mj.studies.table.study_rows` returns exactly these.
    path : path
        Destination ``.rrd``.
    metrics : sequence of str, optional
        Metrics to log, in plot order; default: every numeric non-spec key
        (:func:`metric_names`).
    by : str
        Row key naming the series (default ``"label"``; ``"controller"`` also works).
    title : str
        Recording name shown in the viewer.

    Returns
    -------
    Path
        ``path``, complete.

    Raises
    ------
    ValueError
        No rows, or a row without ``speed_mps`` or ``by``.
    """
    rows = list(rows)
    if not rows:
        raise ValueError("write_sweep_rrd needs at least one row")
    for row in rows:
        if "speed_mps" not in row or by not in row:
            raise ValueError(f"sweep row lacks 'speed_mps' or {by!r}: {sorted(row)[:8]}...")
    metrics = list(metrics) if metrics is not None else metric_names(rows)
    labels = list(dict.fromkeys(str(r[by]) for r in rows))
    colors = {lab: PALETTE[i % len(PALETTE)] for i, lab in enumerate(labels)}
    groups = list(dict.fromkeys(_group(r) for r in rows))
    # Per group, the metrics it has a finite value of (in plot order): no empty plots.
    present: dict[str, list[str]] = {
        g: [m for m in metrics if any(_finite(r.get(m)) for r in rows if _group(r) == g)] for g in groups
    }
    all_speeds = [speed_index(float(r["speed_mps"])) for r in rows]

    def fill(rec: rr.RecordingStream) -> None:
        # One pass over the rows (a full reproduce has some 16 000 in a few hundred series).
        series: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
        for r in rows:
            series.setdefault((_group(r), str(r[by])), []).append(r)
        for group in groups:
            for label in labels:
                mine = sorted(series.get((group, label), ()), key=lambda r: float(r["speed_mps"]))
                if not mine:
                    continue
                speeds = np.array([speed_index(float(r["speed_mps"])) for r in mine], np.int64)
                for metric in present[group]:
                    vals = np.array([float(v) if _is_number(v := r.get(metric)) else math.nan for r in mine])
                    if not np.isfinite(vals).any():  # e.g. passive's J: no line, no legend entry
                        continue
                    entity = f"/sweep/{group}/{_segment(metric)}/{_segment(label)}"
                    # One visualizer per series, so one legend entry: a SeriesPoints
                    # next to the SeriesLines had one of its own. A single value draws
                    # no line, so it is a marker instead.
                    style: Any = (
                        rr.SeriesLines(colors=[colors[label]], names=[label])
                        if np.isfinite(vals).sum() > 1
                        else rr.SeriesPoints(
                            colors=[colors[label]], names=[label], markers=["circle"], marker_sizes=[4.0]
                        )
                    )
                    rec.log(entity, style, static=True)
                    rec.send_columns(
                        entity,
                        indexes=[rr.TimeColumn(TIMELINE, sequence=speeds)],
                        columns=rr.Scalars.columns(scalars=vals),
                    )

    return write_recording(path, APP_ID, sweep_blueprint(present, (min(all_speeds), max(all_speeds))), title, fill)


def sweep_blueprint(metrics: Mapping[str, Sequence[str]], speed_range: tuple[int, int]) -> rrb.Blueprint:
    """One tab per vehicle/road group, a grid of metric-vs-speed plots in each.

    ``metrics`` maps each group to the metrics plotted in its tab (a group without any
    gets no tab).

    ``speed_range`` ([cm/s], the timeline's values) fixes the x axis to the whole sweep;
    otherwise the plots open scrolled to the time cursor.
    """
    pad = max(1, (speed_range[1] - speed_range[0]) // 20)
    x_axis = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rr.TimeRangeBoundary.absolute(seq=speed_range[0] - pad),
            end=rr.TimeRangeBoundary.absolute(seq=speed_range[1] + pad),
        )
    )
    tabs = [
        rrb.Grid(*(rrb.TimeSeriesView(origin=f"/sweep/{g}/{_segment(m)}", name=m, axis_x=x_axis) for m in ms), name=g)
        for g, ms in metrics.items()
        if ms
    ]
    return layout(rrb.Tabs(*tabs), TIMELINE)
