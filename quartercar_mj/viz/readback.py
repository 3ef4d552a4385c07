"""Reading the logs back: signals out of ``run.rrd`` and ``run.mcap`` as numpy columns,
and a recording's stored default blueprint (its views) and name.

Used by the round-trip tests and handy for analysis without the CSV. Readers are the
formats' own: :class:`rerun.chunk.RrdReader` and the ``mcap`` reader with CRC checks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun.chunk as rc
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from .scene import CTRL_PREFIX, TIME_COLUMN


def _column_of_entity(entity: str) -> str:
    """Inverse of :func:`viz.scene.signal_entity`."""
    parts = entity.strip("/").split("/")
    return CTRL_PREFIX + parts[-1] if parts[1] == "ctrl" else parts[-1]


def rrd_component(path: str | Path, entity: str, component: str, timeline: str = "sim_time") -> tuple[np.ndarray, list]:
    """All temporal values of one component of one entity, sorted by time.

    Parameters
    ----------
    path : path
        An ``.rrd`` file.
    entity : str
        Entity path, e.g. ``"/world/car"``.
    component : str
        Column name, e.g. ``"Transform3D:translation"``.
    timeline : str

    Returns
    -------
    times : ndarray, shape (n,)
        Timeline values: seconds for a duration timeline, integers for a sequence.
    values : list
        One Python value (usually a list) per row.
    """
    times: list[np.ndarray] = []
    values: list = []
    for chunk in rc.RrdReader(str(path)).store().stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if timeline not in batch.schema.names or component not in batch.schema.names:
            continue
        col = batch.column(timeline)
        if pa.types.is_duration(col.type):
            times.append(col.cast(pa.int64()).to_numpy(zero_copy_only=False) * 1e-9)
        else:
            times.append(col.to_numpy(zero_copy_only=False))
        values.extend(batch.column(component).to_pylist())
    if not times:
        raise KeyError(f"{path}: no {component!r} on {entity!r} over {timeline!r}")
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def rrd_signals(path: str | Path) -> dict[str, np.ndarray]:
    """Every ``/signals/**`` scalar series of a run recording, keyed by trajectory column.

    Returns
    -------
    dict of str to ndarray
        ``t_s`` (from ``sim_time``, [s]) plus one array of shape (n,) per column.
    """
    out: dict[str, np.ndarray] = {}
    entities = sorted(
        {ch.entity_path for ch in rc.RrdReader(str(path)).store().stream() if ch.entity_path.startswith("/signals/")}
    )
    for entity in entities:
        try:
            t, vals = rrd_component(path, entity, "Scalars:scalars")
        except KeyError:
            continue
        out.setdefault(TIME_COLUMN, t)
        out[_column_of_entity(entity)] = np.array([v[0] if v else np.nan for v in vals], float)
    return out


def _last_values(path: str | Path, entry: rc.StoreEntry | None) -> dict[str, dict[str, list]]:
    """Per entity, the latest logged value of each component of one store of the file."""
    out: dict[str, dict[str, list]] = {}
    for ch in rc.RrdReader(str(path)).stream(store=entry):
        batch = ch.to_record_batch()
        comps = out.setdefault(ch.entity_path, {})
        for name in batch.schema.names:
            if ":" in name:  # components ("Archetype:field"), not the row id or the timelines
                value = batch.column(name).to_pylist()[-1]
                if value is not None:
                    comps[name] = value
    return out


def rrd_blueprint_views(path: str | Path) -> dict[str, dict[str, object]]:
    """The views of a recording's stored default blueprint, keyed by their names.

    Returns
    -------
    dict of str to dict
        ``{"class": "TimeSeries" | "3D" | ..., "origin": str, "contents": [query, ...]}``
        per view name, as the viewer reads them from the file.
    """
    blueprints = rc.RrdReader(str(path)).blueprints()
    if not blueprints:
        raise KeyError(f"{path}: no blueprint stored")
    comps = _last_values(path, blueprints[0])
    views: dict[str, dict[str, object]] = {}
    for entity, values in comps.items():
        if entity.startswith("/view/") and entity.count("/") == 2 and "ViewBlueprint:display_name" in values:
            name = values["ViewBlueprint:display_name"][0]
            views[name] = {
                "class": values.get("ViewBlueprint:class_identifier", [None])[0],
                "origin": values.get("ViewBlueprint:space_origin", [None])[0],
                "contents": comps.get(f"{entity}/ViewContents", {}).get("ViewContents:query", []),
            }
    return views


def rrd_recording_name(path: str | Path) -> str | None:
    """The recording's name (its ``RecordingInfo:name`` property), if it has one."""
    info = _last_values(path, None).get("/__properties", {}).get("RecordingInfo:name")
    return info[0] if info else None


def mcap_messages(path: str | Path, topic: str) -> list[tuple[int, object]]:
    """Decoded messages of one topic, CRCs checked: ``[(log_time_ns, message), ...]``."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        return [(m.log_time, obj) for _, _, m, obj in reader.iter_decoded_messages(topics=[topic])]


def mcap_signals(path: str | Path) -> dict[str, np.ndarray]:
    """The ``/signals`` channel of a run's MCAP, keyed by trajectory column.

    Column names come from the channel's ``columns`` metadata (field names replace
    ``.`` by ``_``).
    """
    with open(path, "rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    channel = next(c for c in summary.channels.values() if c.topic == "/signals")
    columns = json.loads(channel.metadata["columns"])
    msgs = mcap_messages(path, "/signals")
    fields = [f.name for f in msgs[0][1].DESCRIPTOR.fields] if msgs else []
    return {c: np.array([getattr(m, fld) for _, m in msgs], float) for c, fld in zip(columns, fields)}
