"""``quartercar validate-rig``: write the validation's report, checks table, record, drive
files, envelope figure and runs."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

from ..atomic import atomic_dir
from ..integrity import write_sums
from ..record import jsonable
from ..rig.report import CHECKS_CSV, VALIDATION_MD, validation_markdown
from ..rig.sizing import RIG_TOML
from ..rig.toml import validation_toml
from ..rig.validate import RigValidation, envelope_demands
from ..viz.rig_envelope import envelope_figure
from .output import write_run

ENVELOPE_PNG = "envelope.png"
DRIVES_DIR = "drives"


def write_envelope(v: RigValidation, path: Path) -> Path:
    """The shaker envelope with the payload ``v`` carries, each literal road's and drive's demand."""
    return envelope_figure(*envelope_demands(v), path)


def write_validation(
    v: RigValidation, out_dir: str | Path, logs: bool = False, key: str | None = None, force: bool = False
) -> dict[str, Path]:
    """Write ``VALIDATION.md``, ``checks.csv``, ``rig.xml``, ``rig.toml`` (the rig and plan
    validated, :func:`~quartercar_mj.rig.toml.validation_toml`), ``validation.json``, the drive
    files ``drives/ROAD-SPEEDmps.csv`` and ``envelope.png`` atomically.

    Parameters
    ----------
    v : RigValidation
    out_dir : path
    logs : bool
        Also write every run's folder (trajectory, ``run.json``, ``run.rrd``,
        ``run.mcap``) under ``runs/``; needs ``validate_rig(..., keep_results=True)``.
    key, force : str, bool
        The validation's key (recorded in the marker) and whether a folder holding
        another one may be replaced (:func:`quartercar_mj.atomic.check_output_dir`).
    """
    with atomic_dir(out_dir, "validate-rig", key, force) as tmp:
        with open(tmp / CHECKS_CSV, "w", newline="", encoding="utf-8") as f:
            rows = [c.row() for c in v.checks]
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        if v.model_xml:
            (tmp / "rig.xml").write_text(v.model_xml, encoding="utf-8")
        (tmp / RIG_TOML).write_text(
            validation_toml(
                v.rig,
                v.plan,
                f"The rig and plan `quartercar validate-rig` validated for the {v.vehicle.name} vehicle "
                f"({'PASS' if v.passed else 'FAIL'}; VALIDATION.md).\n"
                "Replay: `quartercar validate-rig --spec rig.toml`; run on it: `quartercar run --plant rig "
                "--rig-spec rig.toml`.",
            ),
            encoding="utf-8",
        )
        record = {
            "vehicle": dataclasses.asdict(v.vehicle),
            "rig": v.rig.to_dict(),
            "plan": dataclasses.asdict(v.plan),
            "passed": v.passed,
            "checks_passed": v.checks_passed,
            "cases": v.cases,
            "not_played": v.not_played,
            "played_fraction": v.played_fraction,
            "tension": [dataclasses.asdict(d) for d in v.tension()],
            "tire": v.rig.tire,
            "lifted": [dataclasses.asdict(d) for d in v.lifted()],
            "n_checks": len(v.checks),
            "n_failed": len(v.failed()),
            "wall_time_s": v.wall_time_s,
            "drives": [
                {
                    "road": d.road,
                    "speed_mps": d.speed_mps,
                    "method": d.method,
                    "detail": d.detail,
                    "distortion": d.distortion,
                    "amplitude_fraction": d.amplitude_fraction,
                    "band_Hz": list(d.band_Hz),
                    "demand": dataclasses.asdict(d.demand),
                    "road_demand": dataclasses.asdict(d.road_demand),
                    "file": f"{DRIVES_DIR}/{d.file_name}",
                }
                for d in v.drives
            ],
            "feasibility": [
                {"road": f.road, "speed_mps": f.speed_mps, "playable": f.playable, "demand": f.demand}
                for f in v.feasibility
            ],
            "latency_effects": [dataclasses.asdict(e) | {"effect": e.effect} for e in v.effects],
        }
        (tmp / "validation.json").write_text(json.dumps(jsonable(record), indent=2) + "\n", encoding="utf-8")
        for d in v.drives:
            (tmp / DRIVES_DIR).mkdir(exist_ok=True)
            d.write_csv(tmp / DRIVES_DIR / d.file_name)
        figure = write_envelope(v, tmp / ENVELOPE_PNG).name if v.drives else None
        if logs:
            for result in v.results:
                s = result.spec
                # The run played a drive file that lived only while validate_rig ran; its copy
                # in drives/ (the same bytes, so the same input_sha256) is what run.json names.
                drive = tmp / DRIVES_DIR / Path(str(s.road.csv_path)).name
                s = dataclasses.replace(s, road=dataclasses.replace(s.road, csv_path=str(drive)))
                write_run(dataclasses.replace(result, spec=s), tmp / "runs" / f"{s.controller.name}-{drive.stem}")
        (tmp / VALIDATION_MD).write_text(validation_markdown(v, figure), encoding="utf-8")
        write_sums(tmp)
    out = Path(out_dir)
    return {
        "report": out / VALIDATION_MD,
        "checks": out / CHECKS_CSV,
        "record": out / "validation.json",
        "rig": out / RIG_TOML,
    }
