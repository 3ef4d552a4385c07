"""The folder of ``quartercar hil map``: the link map's table, record, figure and sums."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

from ..atomic import atomic_dir
from ..hil.study import LinkPoint
from ..integrity import write_sums
from ..record import jsonable, software_versions
from ..spec import RunSpec
from ..viz.link_map import link_map_figure


def write_link_map(
    out: Path,
    key: str,
    force: bool,
    specs: Sequence[RunSpec],
    latencies: Sequence[int],
    loss_rates: Sequence[float],
    points: Sequence[LinkPoint],
    title: str,
) -> None:
    """Write ``link-map.csv``, ``link-map.json``, ``link-map.png`` and ``SHA256SUMS`` into
    ``out`` atomically (the folder appears whole or not at all).

    Parameters
    ----------
    out : Path
        The folder.
    key : str
        The map's digest (its specs, latencies and loss rates), for the folder's marker.
    force : bool
        Replace a folder of another map.
    specs : sequence of RunSpec
        One per controller, without the link.
    latencies : sequence of int
        The latencies mapped [control ticks].
    loss_rates : sequence of float
        The loss rates mapped [-].
    points : sequence of LinkPoint
        The map (:func:`~quartercar_mj.hil.study.link_map`).
    title : str
        The figure's title.
    """
    first = specs[0]
    with atomic_dir(out, "hil-map", key, force) as tmp:
        with open(tmp / "link-map.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(
                ["controller", "latency_ticks", "latency_s", "loss_rate", "J", "J_open", "J_over_J_open", "status"]
            )
            for pt in points:
                w.writerow(
                    [
                        pt.controller,
                        pt.latency_ticks,
                        f"{pt.latency_ticks * first.control_dt_s:.6g}",
                        f"{pt.loss_rate:g}",
                        f"{pt.J:.10g}",
                        f"{pt.J_open:.10g}",
                        f"{pt.ratio:.10g}",
                        pt.status,
                    ]
                )
        record = {
            "specs": [sp.to_dict() for sp in specs],
            "spec_keys": [sp.key() for sp in specs],
            "latencies_ticks": latencies,
            "loss_rates": list(loss_rates),
            "failed": [
                f"{p.controller} latency {p.latency_ticks} loss {p.loss_rate:g}: {p.status}: {p.detail}"
                for p in points
                if p.status != "ok"
            ],
            "versions": software_versions(),
        }
        (tmp / "link-map.json").write_text(json.dumps(jsonable(record), indent=2) + "\n", encoding="utf-8")
        link_map_figure(points, first.control_dt_s, title, tmp / "link-map.png")
        write_sums(tmp)
