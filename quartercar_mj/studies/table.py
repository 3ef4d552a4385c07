"""The results table of a study: one row per run, and its CSV file."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..atomic import atomic_file
from ..errors import InputError
from ..metrics import against_reference
from ..store import Store
from .grid import PASSIVE, Study


def _flatten(prefix: str, obj: Any, out: dict[str, Any]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(obj, (list, tuple)):
        out[prefix] = " ".join(str(v) for v in obj)
    else:
        out[prefix] = obj


def study_rows(study: Study, store: Store) -> list[dict[str, Any]]:
    """One row per run of ``study`` (definition order): labels, flattened spec, metrics.

    Raises
    ------
    InputError
        A run of the study is missing from the store.
    """
    rows = []
    road_labels = study.road_labels()
    vehicle_labels = study.vehicle_labels()
    # A vehicle-parameter grid puts vehicles of one name in the study: a ``vehicle``
    # column tells them apart (other studies keep their columns unchanged).
    label_vehicles = any(label != veh.name for veh, label in vehicle_labels.items())
    for group in study.groups():
        ref_key = group.reference_key()
        ref = store.get(ref_key) if ref_key is not None else None
        ref_metrics = ref["metrics"] if ref is not None else None
        for variant, key in zip(group.variants, group.keys()):
            rec = store.get(key)
            if rec is None:
                raise InputError(f"run {key[:12]} of study {study.name!r} is not in the store {store.path!r}")
            row: dict[str, Any] = {
                "study": study.name,
                "label": variant.label if len(study.tires) == 1 else f"{variant.label} {group.tire}",
                "road": road_labels[group.road],
                **({"vehicle": vehicle_labels[group.vehicle]} if label_vehicles else {}),
                "beyond_report": int(variant.beyond_report),
                "status": rec["status"],
                "key": key,
            }
            _flatten("", rec["spec"], row)
            metrics = rec["metrics"]
            if metrics:  # a run that failed has none
                if ref_key is not None and ref is None:  # (the reference of a failed case is not stored)
                    raise InputError(
                        f"reference run {ref_key[:12]} of study {study.name!r} is not in the store {store.path!r}"
                    )
                # The normalizations by this group's reference: the stored run may be shared
                # with a group whose reference differs (another reading profile's).
                passive = variant.controller.name == PASSIVE.name and "objective" not in rec["controller"]
                metrics = dict(sorted(against_reference(metrics, ref_metrics, passive=passive).items()))
            row.update(metrics)
            rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return str(value)


def write_results_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Write rows (union of their columns, in first-seen order) as CSV, atomically.

    Floats are written with ``repr`` (shortest exact form), so the same runs give a
    byte-identical file.
    """
    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    with atomic_file(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row.get(c)) for c in columns])


def write_results_parquet(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """The rows of :func:`write_results_csv` as a Parquet file (pyarrow), atomically.

    A column whose values are all numbers (or missing) is float64, an all-integer one
    int64; any other column is text, with missing values null.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns: dict[str, None] = {}
    for row in rows:
        columns.update(dict.fromkeys(row))
    arrays = {}
    for name in columns:
        values = [row.get(name) for row in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            arrays[name] = pa.array(values, type=pa.int64())
        elif present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
            arrays[name] = pa.array([math.nan if v is None else float(v) for v in values], type=pa.float64())
        else:
            arrays[name] = pa.array([None if v is None else str(v) for v in values], type=pa.string())
    with atomic_file(path) as tmp:
        pq.write_table(pa.table(arrays), tmp)


__all__ = ["study_rows", "write_results_csv", "write_results_parquet"]
