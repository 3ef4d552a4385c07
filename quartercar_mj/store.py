"""The results store of a study: one SQLite file, one row per finished run.

Runs are keyed by :meth:`RunSpec.key` (a hash of the full spec), so a run shared by
several studies is stored once, and an interrupted study resumes by skipping every run
already present. Only the coordinating process writes; workers return plain records. What
depends on a group's reference run (the normalized actuator and effectiveness, the passive
car's J) is computed per group by the results table from the stored reference run, since a
run shared by groups with different references has one record.
"""

from __future__ import annotations

import io
import json
import sqlite3
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

# Version of the stored records' metric definitions: a store written by another
# version is refused rather than mixed with fresh runs. Version 3: every group's
# reference run is stored, and the results table normalizes by it per group.
RECORD_VERSION = "3"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    spec_json TEXT NOT NULL,
    controller_json TEXT NOT NULL,
    metrics_json TEXT NOT NULL,
    status TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS meta (
    name TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS trajectories (
    key TEXT PRIMARY KEY,
    npz BLOB NOT NULL
);
"""
_COLUMNS = {
    "runs": ["key", "spec_json", "controller_json", "metrics_json", "status"],
    "meta": ["name", "value"],
    "trajectories": ["key", "npz"],
}


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and obj != obj:
        return None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nan_to_none(v) for v in obj]
    return obj


def _none_to_nan(metrics: Mapping[str, Any]) -> dict[str, float]:
    return {k: (float("nan") if v is None else v) for k, v in metrics.items()}


def encode_trajectory(columns: Mapping[str, np.ndarray]) -> bytes:
    """Compressed ``.npz`` bytes of named columns."""
    buf = io.BytesIO()
    # The checker matches ** against allow_pickle too; the trajectory's column names are never it.
    np.savez_compressed(buf, **{name: np.asarray(col) for name, col in columns.items()})  # type: ignore[arg-type]
    return buf.getvalue()


def decode_trajectory(blob: bytes) -> dict[str, np.ndarray]:
    """Columns (name to ndarray of shape (n_ticks,)) from an ``encode_trajectory`` blob."""
    with np.load(io.BytesIO(blob)) as npz:
        return {name: npz[name] for name in npz.files}


class Store:
    """SQLite store of finished runs.

    Parameters
    ----------
    path : str or Path
        Database file (created if missing); ``":memory:"`` for a throwaway store.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self._db = sqlite3.connect(self.path)
            # Before the schema script adds our tables to it: a database of something else
            # that happens to be called store.sqlite is never adopted and written into.
            foreign = self._foreign()
            if foreign is not None:
                self._db.close()
                raise InputError(
                    f"{self.path!r} is an SQLite database but not a quartercar results store ({foreign}): "
                    "not writing into it; move it away or choose another output directory"
                )
            self._db.executescript(_SCHEMA)
            with self._db:
                self._db.execute("INSERT OR IGNORE INTO meta VALUES ('record_version', ?)", (RECORD_VERSION,))
            found = self._db.execute("SELECT value FROM meta WHERE name = 'record_version'").fetchone()[0]
            check = self._db.execute("PRAGMA quick_check").fetchone()[0]
            columns = {table: [r[1] for r in self._db.execute(f"PRAGMA table_info({table})")] for table in _COLUMNS}
        except sqlite3.DatabaseError as exc:
            raise InputError(f"cannot open results store {self.path!r}: {exc}") from None
        if check != "ok" or columns != _COLUMNS:
            self._db.close()
            raise self._damaged(f"integrity check: {check}" if check != "ok" else "its tables have other columns")
        try:  # every record parses, before a resumed study deletes anything or runs
            for row in self._db.execute("SELECT key, spec_json, controller_json, metrics_json, status FROM runs"):
                self._record(row)
        except sqlite3.DatabaseError as exc:
            self._db.close()
            raise self._damaged(exc) from None
        except BaseException:
            self._db.close()
            raise
        if found != RECORD_VERSION:
            self._db.close()
            raise InputError(
                f"results store {self.path!r} holds records of version {found}, this build writes "
                f"{RECORD_VERSION}; delete it or choose another output directory"
            )

    def _foreign(self) -> str | None:
        """Why the open database is not a results store (None: it is one, or it is empty)."""
        tables = {row[0] for row in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            return None
        if not tables <= set(_COLUMNS) or "meta" not in tables:
            return f"its tables: {', '.join(sorted(tables))[:120]}"
        columns = [r[1] for r in self._db.execute("PRAGMA table_info(meta)")]
        if columns != _COLUMNS["meta"]:
            return "its meta table has other columns"
        if self._db.execute("SELECT 1 FROM meta WHERE name = 'record_version'").fetchone() is None:
            return "it records no record_version"
        return None

    def _damaged(self, detail: object) -> InputError:
        return InputError(
            f"results store {self.path!r} is damaged ({' '.join(str(detail).split())[:160]}); "
            "delete it or choose another output directory"
        )

    def close(self) -> None:
        """Close the database connection."""
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _status(self, key: str) -> str | None:
        """The stored status of run ``key`` (``None`` if it is not stored): one primary-key lookup."""
        try:
            row = self._db.execute("SELECT status FROM runs WHERE key = ?", (key,)).fetchone()
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None
        return None if row is None else str(row[0])

    def _has_trajectory(self, key: str) -> bool:
        try:
            return self._db.execute("SELECT 1 FROM trajectories WHERE key = ?", (key,)).fetchone() is not None
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None

    def has(self, key: str, with_trajectory: bool = False) -> bool:
        """Whether run ``key`` is stored (and, if asked, its trajectory too)."""
        return self._status(key) is not None and (not with_trajectory or self._has_trajectory(key))

    def failed(self, key: str) -> bool:
        """Whether run ``key`` is stored as failed (a status starting ``failed``)."""
        status = self._status(key)
        return status is not None and status.startswith("failed")

    def complete(self, key: str, with_trajectory: bool = False) -> bool:
        """Whether run ``key`` is stored, not as failed (and, if asked, with its trajectory).

        What a resumed study skips: :meth:`has` and not :meth:`failed`, from one lookup of
        the run's row.
        """
        status = self._status(key)
        return (
            status is not None
            and not status.startswith("failed")
            and (not with_trajectory or self._has_trajectory(key))
        )

    def put(self, records: Iterable[Mapping[str, Any]]) -> None:
        """Store run records in one transaction.

        Each record has ``key``, ``spec`` (dict), ``controller`` (dict), ``metrics``
        (dict of float), ``status`` (str) and optionally ``trajectory`` (columns).
        """
        with self._db:
            for rec in records:
                self._db.execute(
                    "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?)",
                    (
                        rec["key"],
                        json.dumps(rec["spec"], sort_keys=True, default=str),
                        json.dumps(_nan_to_none(rec["controller"]), sort_keys=True, default=str),
                        json.dumps(_nan_to_none(rec["metrics"]), sort_keys=True),
                        rec["status"],
                    ),
                )
                if rec.get("trajectory") is not None:
                    self._db.execute(
                        "INSERT OR REPLACE INTO trajectories VALUES (?, ?)",
                        (rec["key"], encode_trajectory(rec["trajectory"])),
                    )

    def get(self, key: str) -> dict[str, Any] | None:
        """A stored record (without trajectory), or ``None``."""
        try:
            row = self._db.execute(
                "SELECT key, spec_json, controller_json, metrics_json, status FROM runs WHERE key = ?", (key,)
            ).fetchone()
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None
        return None if row is None else self._record(row)

    def _record(self, row: tuple) -> dict[str, Any]:
        """A record from a ``runs`` row; an :class:`InputError` if the row is damaged."""
        key = row[0]
        try:
            rec = {
                "key": key,
                "spec": json.loads(row[1]),
                "controller": json.loads(row[2]),
                "metrics": json.loads(row[3]),
                "status": row[4],
            }
            if not isinstance(key, str) or not all(isinstance(rec[k], dict) for k in ("spec", "controller", "metrics")):
                raise ValueError(f"run {str(key)[:12]} is not a record")
            if not isinstance(rec["status"], str):
                raise ValueError(f"run {key[:12]} has no status")
            if not all(v is None or isinstance(v, (int, float)) for v in rec["metrics"].values()):
                raise ValueError(f"run {key[:12]} has a metric that is not a number")
        except (TypeError, ValueError) as exc:  # JSONDecodeError is a ValueError
            raise self._damaged(exc) from None
        rec["metrics"] = _none_to_nan(rec["metrics"])
        return rec

    def trajectory(self, key: str) -> dict[str, np.ndarray] | None:
        """The stored trajectory columns of run ``key``, or ``None`` if it was not kept."""
        try:
            row = self._db.execute("SELECT npz FROM trajectories WHERE key = ?", (key,)).fetchone()
            return None if row is None else decode_trajectory(row[0])
        except (sqlite3.DatabaseError, zipfile.BadZipFile, OSError, TypeError, ValueError, KeyError) as exc:
            raise self._damaged(exc) from None

    def count(self) -> int:
        """Number of runs in the store."""
        try:
            return int(self._db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
        except sqlite3.DatabaseError as exc:
            raise self._damaged(exc) from None
