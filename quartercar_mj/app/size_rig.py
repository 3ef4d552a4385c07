"""``quartercar size-rig``: write the sized rig specification and the sizing report."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from ..atomic import atomic_dir
from ..integrity import write_sums
from ..record import jsonable
from ..rig.report import sizing_markdown
from ..rig.sizing import RIG_TOML, SIZING_MD, Sizing
from ..rig.toml import rig_toml


def write_sizing(s: Sizing, out_dir: str | Path, key: str | None = None, force: bool = False) -> dict[str, Path]:
    """Write ``rig.toml`` (a ``validate-rig --spec`` file), ``SIZING.md`` and ``sizing.json`` atomically
    (``key``, ``force``: see :func:`quartercar_mj.atomic.check_output_dir`)."""
    with atomic_dir(out_dir, "size-rig", key, force) as tmp:
        (tmp / RIG_TOML).write_text(rig_toml(s), encoding="utf-8")
        record = {
            "plan": dataclasses.asdict(s.plan),
            "base": s.base.to_dict(),
            "rig": s.rig.to_dict(),
            "needs": [dataclasses.asdict(n) for n in s.needs],
            "notes": s.notes,
            "wall_time_s": s.wall_time_s,
        }
        (tmp / "sizing.json").write_text(json.dumps(jsonable(record), indent=2) + "\n", encoding="utf-8")
        (tmp / SIZING_MD).write_text(sizing_markdown(s), encoding="utf-8")
        write_sums(tmp)
    out = Path(out_dir)
    return {"spec": out / RIG_TOML, "report": out / SIZING_MD, "record": out / "sizing.json"}
