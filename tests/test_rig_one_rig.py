"""One rig (issue 20): ``run --plant rig``, sweeps, the Python API and ``validate-rig`` use
the same per-vehicle default configuration; ``validate-rig`` writes the rig it validated
as ``rig.toml``; an unscaled vehicle above the carriages' rating is refused."""

from __future__ import annotations

import argparse
import json

import pytest

from quartercar_mj import params
from quartercar_mj.app.args import spec_from_args
from quartercar_mj.app.cli import build_parser, main
from quartercar_mj.rig.plan import RIG_ID_CUTOFF, RIG_ID_WHITE_NOISE_M, ValidationPlan
from quartercar_mj.rig.toml import load_rig_toml, plan_from, validation_toml
from quartercar_mj.rig_spec import RigSpec, configuration, represent
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec
from quartercar_mj.studies.grid import Study, Variant


def _run_args(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(["run", "--plant", "rig", *argv])


@pytest.mark.parametrize("name", ["light", "heavy"])
def test_every_default_rig_is_the_vehicles_configuration(name):
    veh = params.vehicle(name)
    rig = configuration(name)
    assert rig.guide_friction_N == 0.05 and rig != RigSpec()
    assert spec_from_args(_run_args("--vehicle", name), 10.0).rig == rig
    assert RunSpec(vehicle=represent(veh, rig), plant="rig").rig == rig
    study = Study("s", "s", (veh,), (RoadSpec("curb"),), (10.0,), (Variant("p", ControllerSpec()),), plant="rig")
    assert {g.spec(ControllerSpec()).rig for g in study.groups()} == {rig}


def test_the_python_plan_is_the_command_lines():
    """ValidationPlan() identifies the GPCs as validate-rig does (its road and resolution)."""
    plan = ValidationPlan()
    assert (plan.identification_noise_m, plan.identification_cutoff) == (RIG_ID_WHITE_NOISE_M, RIG_ID_CUTOFF)


@pytest.mark.parametrize("name", ["light", "heavy"])
def test_rig_toml_round_trip(tmp_path, name):
    rig = configuration(name)
    plan = ValidationPlan(roads=(RoadSpec("curb"), RoadSpec("sine", sine_amplitude_m=0.01)), speeds_mps=(5.0, 10.0))
    path = tmp_path / "rig.toml"
    path.write_text(validation_toml(rig, plan, "a header"))
    back, fields = load_rig_toml(path)
    assert back == rig and plan_from(fields) == plan
    # Read over another base, every field is the file's.
    assert load_rig_toml(path, configuration("heavy" if name == "light" else "light"))[0] == rig


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--plant", "rig", "--rig-masses", "vehicle", "--duration", "1", "--no-log"],
        ["validate-rig", "--masses", "vehicle", "--no-progress"],
    ],
)
def test_an_unscaled_vehicle_above_the_carriages_is_refused(tmp_path, capsys, argv):
    out = tmp_path / "o"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "288.9 kg exceeds the rig's 250 kg carriages" in err and "scaled" in err
    assert not out.exists()


@pytest.mark.slow
def test_run_on_the_rig_replays_the_validation(tmp_path):
    """`run --plant rig` on a validation's drive, with the default rig or its rig.toml, is
    the validation's own run (same rig, same vehicle and law as carried, same numbers)."""
    v = tmp_path / "v"
    argv = ["validate-rig", "--controllers", "lqr-preview,gpc-explicit", "--roads", "curb", "--duration", "2"]
    assert main([*argv, "--logs", "--out", str(v), "--no-progress", "--workers", "1"]) == 0
    back, fields = load_rig_toml(v / "rig.toml")
    assert back == configuration("light")
    plan = ValidationPlan(controllers=("lqr-preview", "gpc-explicit"), roads=(RoadSpec("curb"),), duration_s=2.0)
    assert plan_from(fields) == plan
    drive = v / "drives" / "curb-10mps.csv"
    for name in plan.controllers:
        ref = json.loads((v / "runs" / f"{name}-curb-10mps" / "run.json").read_text())
        for i, extra in enumerate(([], ["--rig-spec", str(v / "rig.toml")])):
            out = tmp_path / f"{name}-{i}"
            run = ["run", "--plant", "rig", "--controller", name, "--road", "csv", "--road-csv", str(drive)]
            assert main([*run, "--duration", "2", "--out", str(out), "--no-log", *extra]) == 0
            rec = json.loads((out / "run.json").read_text())
            assert rec["spec"] == ref["spec"] | {"road": rec["spec"]["road"]}  # the drive's path differs
            assert rec["metrics"] == pytest.approx(ref["metrics"], rel=1e-12, abs=1e-12)


def test_a_sweeps_rig_table_changes_each_vehicles_own_rig(tmp_path):
    """A sweep file's ``rig = {...}`` changes each vehicle's default configuration, so a
    light and a heavy vehicle in one study keep their own rigs but for the changed field."""
    from quartercar_mj.rig_spec import configuration
    from quartercar_mj.studies.toml import study_from_toml

    path = tmp_path / "rig.toml"
    path.write_text(
        'name = "r"\nvehicles = ["light", "heavy"]\nroads = ["curb"]\nspeeds_mps = [10.0]\nreference = false\n'
        'plant = "rig"\nrig = { guide_friction_N = 35.0 }\n[[controllers]]\nname = "passive"\n'
    )
    study = study_from_toml(path)
    rigs = {g.vehicle.name: g.spec(g.variants[0].controller).rig for g in study.groups()}
    for name in ("light", "heavy"):
        assert rigs[name] == configuration(name).replace(guide_friction_N=35.0)
    assert rigs["light"] != rigs["heavy"]
