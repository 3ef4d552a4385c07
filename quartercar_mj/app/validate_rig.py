"""``quartercar validate-rig``: write the validation's report, checks table, record and runs."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

from ..atomic import atomic_dir
from ..integrity import write_sums
from ..record import jsonable
from ..rig_validation import CHECKS_CSV, VALIDATION_MD, RigValidation, validation_markdown
from .output import write_run


def write_validation(v: RigValidation, out_dir: str | Path, logs: bool = False) -> dict[str, Path]:
    """Write ``VALIDATION.md``, ``checks.csv``, ``rig.xml``, ``validation.json`` atomically.

    Parameters
    ----------
    v : RigValidation
    out_dir : path
    logs : bool
        Also write every run's folder (trajectory, ``run.json``, ``run.rrd``,
        ``run.mcap``) under ``runs/``; needs ``validate_rig(..., keep_results=True)``.
    """
    with atomic_dir(out_dir, "validate-rig") as tmp:
        with open(tmp / CHECKS_CSV, "w", newline="") as f:
            rows = [c.row() for c in v.checks]
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        if v.model_xml:
            (tmp / "rig.xml").write_text(v.model_xml)
        record = {
            "vehicle": dataclasses.asdict(v.vehicle),
            "rig": dataclasses.asdict(v.rig),
            "plan": dataclasses.asdict(v.plan),
            "passed": v.passed,
            "n_checks": len(v.checks),
            "n_failed": len(v.failed()),
            "wall_time_s": v.wall_time_s,
        }
        (tmp / "validation.json").write_text(json.dumps(jsonable(record), indent=2) + "\n")
        if logs:
            for result in v.results:
                s = result.spec
                write_run(result, tmp / "runs" / f"{s.controller.name}-{s.road.kind}-{s.speed_mps:g}mps")
        (tmp / VALIDATION_MD).write_text(validation_markdown(v))
        write_sums(tmp)
    out = Path(out_dir)
    return {"report": out / VALIDATION_MD, "checks": out / CHECKS_CSV, "record": out / "validation.json"}
