"""The folders of ``quartercar frequency-response`` and ``quartercar random-road``."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..atomic import atomic_dir
from ..covariance import RMS_FIELDS
from ..frequency_response import OUTPUTS, ROW_FIELDS, invariant_points
from ..integrity import write_sums
from ..params import Vehicle
from ..viz.bode import bode


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[Mapping]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})


def write_frequency_response(
    out_dir: str | Path, veh: Vehicle, rows: Sequence[Mapping], summary: str, force: bool = False
) -> Path:
    """``frequency-response.csv``, one Bode figure per output (invariant points marked) and
    ``SUMMARY.md``, atomically."""
    inv = invariant_points(veh)
    marks = {
        "chassis_acc": [(inv["f1_Hz"], inv["acc_at_f1"], "k_t/m_s")],
        "susp_travel": [(inv["f2_Hz"], inv["travel_at_f2"], "(m_s+m_u)/m_s")],
    }
    with atomic_dir(out_dir, "frequency-response", None, force) as tmp:
        _write_csv(tmp / "frequency-response.csv", ROW_FIELDS, rows)
        for out in OUTPUTS:
            bode(rows, out, tmp / f"bode-{out}.png", marks.get(out, ()))
        (tmp / "SUMMARY.md").write_text(summary, encoding="utf-8")
        write_sums(tmp)
    return Path(out_dir)


def write_random_road(out_dir: str | Path, rows: Sequence[Mapping], summary: str, force: bool = False) -> Path:
    """``random-road.csv`` and ``SUMMARY.md``, atomically."""
    with atomic_dir(out_dir, "random-road", None, force) as tmp:
        _write_csv(tmp / "random-road.csv", RMS_FIELDS, rows)
        (tmp / "SUMMARY.md").write_text(summary, encoding="utf-8")
        write_sums(tmp)
    return Path(out_dir)
