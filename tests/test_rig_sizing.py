"""Sizing the rig from a test plan (quartercar_mj.rig.sizing): the round trip through
validate-rig, the margins, the plan file and the command line.

Reference: the sized rig validated on the same plan; its runs are the sizing's (the sized
limits are out of their reach), so every sized limit is the validation's worst measured
value times 1 + margin, recomputed here from the checks.
"""

from __future__ import annotations

import math

import pytest

from quartercar_mj import params
from quartercar_mj.app.cli import main
from quartercar_mj.app.size_rig import write_sizing
from quartercar_mj.errors import InputError
from quartercar_mj.rig.sizing import SizingPlan, size_rig
from quartercar_mj.rig.toml import load_rig_toml, load_sizing_toml, plan_from
from quartercar_mj.rig.validate import validate_rig
from quartercar_mj.spec import RoadSpec

PLAN = SizingPlan(
    vehicles=("light",), controllers=("passive", "lqr-preview"), roads=(RoadSpec("curb"),), duration_s=3.0
)
CHECK_OF = {
    "shaker stroke": "shaker stroke",
    "shaker velocity": "shaker velocity",
    "shaker acceleration": "shaker acceleration",
    "shaker force (static load included)": "shaker force",
    "actuator force": "actuator force commanded",
    "actuator velocity": "actuator velocity",
    "suspension stroke": "suspension stroke",
    "sprung carriage travel": "sprung carriage travel",
    "unsprung carriage travel": "unsprung carriage travel",
    "floor load": "floor load",
    "frame load": "frame load",
}


@pytest.mark.slow
def test_sizing_round_trip_passes_with_the_margin(tmp_path):
    sizing = size_rig(PLAN)
    paths = write_sizing(sizing, tmp_path / "size")
    rig, fields = load_rig_toml(paths["spec"])
    assert rig == sizing.rig
    v = validate_rig(params.vehicle("light"), rig, plan_from(fields, modal_test=False))
    assert v.passed, [(c.case, c.name, c.margin) for c in v.failed()]
    needs = {n.name: n for n in sizing.needs}
    for need, check in CHECK_OF.items():
        n = needs[need]
        assert n.required == pytest.approx(1.25 * n.worst, rel=1e-12)
        assert getattr(rig, n.field) == n.required
        measured = max(c.measured for c in v.checks if c.name == check)
        if need.startswith("shaker"):  # the drive's own demand may be the worst case
            drive = max(c.measured for c in v.checks if c.name.startswith("drive ") and check.endswith(c.name[6:]))
            assert max(measured, drive) == pytest.approx(n.worst, rel=1e-9), need
        else:  # the same runs: the worst case measured again
            assert measured == pytest.approx(n.worst, rel=1e-9), need
    assert math.isfinite(needs["guide friction budget (each carriage)"].required)
    text = paths["report"].read_text()
    assert "| shaker stroke |" in text and "light / drive curb @ 10 m/s" in text


def test_plan_file_and_bad_input(tmp_path, capsys):
    path = tmp_path / "plan.toml"
    path.write_text(
        'vehicles = ["light"]\nroads = ["curb", { kind = "sine", sine_amplitude_m = 0.01 }]\nmargin = 0.5\n'
    )
    fields = load_sizing_toml(path)
    assert fields["roads"][1] == RoadSpec("sine", sine_amplitude_m=0.01) and fields["margin"] == 0.5
    path.write_text("wheels = 4\n")
    with pytest.raises(InputError, match="unknown test plan key"):
        load_sizing_toml(path)
    with pytest.raises(InputError, match="margin"):
        SizingPlan(margin=-0.1)
    for args, needle in ((["--vehicles", "bus"], "bus"), (["--margin", "-1"], "margin"), (["--roads", "ice"], "ice")):
        out = tmp_path / "s"
        assert main(["size-rig", *args, "--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and not out.exists()


def test_cli_size_rig(tmp_path, capsys):
    out = tmp_path / "s"
    args = ["size-rig", "--vehicles", "light", "--controllers", "passive", "--roads", "curb", "--duration", "2"]
    assert main([*args, "--out", str(out), "--no-progress", "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "shaker stroke" in printed and (out / "rig.toml").exists() and (out / "SHA256SUMS").exists()


def test_a_case_beyond_the_vehicle_is_not_sized_for_unless_asked():
    """The absolute-state LQR on the curb needs more suspension travel in the car model than
    the light vehicle's 0.15 m: the sizing lists it as the plan's and sizes nothing for it
    (no suspension stroke need); with ``suspension_travel_m = inf`` (the literal plan's
    sizing) it is sized for, its stroke need the car-reproducing run's peak x 1.25."""
    plan = SizingPlan(vehicles=("light",), controllers=("lqr",), roads=(RoadSpec("curb"),), duration_s=3.0)
    skipped = size_rig(plan)
    assert any("the plan's, not sized for" in n for n in skipped.notes)
    assert "suspension stroke" not in {n.name for n in skipped.needs}
    sized = size_rig(SizingPlan(**{**plan.__dict__, "suspension_travel_m": math.inf}))
    stroke = {n.name: n for n in sized.needs}["suspension stroke"]
    assert stroke.worst > 0.15 and stroke.required == pytest.approx(1.25 * stroke.worst, rel=1e-12)


def test_sizing_starts_from_the_default_configurations_design_and_identification():
    """What sizing does not compute comes from the vehicles' default configurations (the
    0.05 N air-bearing guides, the heavy servo's 0.8 load feedforward), and the GPCs
    identify as the default validation plan has them (0.1 mm road, 1e-3 resolution), which
    the written rig file carries so that ``validate-rig --spec`` runs the same plan."""
    from quartercar_mj.rig.plan import RIG_ID_CUTOFF, RIG_ID_WHITE_NOISE_M
    from quartercar_mj.rig.sizing import sizing_base
    from quartercar_mj.rig.toml import rig_toml
    from quartercar_mj.rig_spec import CONFIGURATIONS, RigSpec

    assert sizing_base(["light"]) == RigSpec().replace(guide_friction_N=0.05)
    both = sizing_base(["light", "heavy"])
    assert both.guide_friction_N == 0.05
    assert both.shaker_load_compensation == CONFIGURATIONS["heavy"]["shaker_load_compensation"] == 0.8
    assert both.shaker_force_limit_N == RigSpec().shaker_force_limit_N  # limits are sized, not taken
    plan = SizingPlan(vehicles=("light",), controllers=("passive",), roads=(RoadSpec("curb"),), duration_s=2.0)
    vplan = plan.validation("light")
    assert (vplan.identification_noise_m, vplan.identification_cutoff) == (RIG_ID_WHITE_NOISE_M, RIG_ID_CUTOFF)
    text = rig_toml(size_rig(plan))
    assert f"identification_noise_m = {RIG_ID_WHITE_NOISE_M!r}" in text
    assert f"identification_cutoff = {RIG_ID_CUTOFF!r}" in text


def test_the_identification_experiment_is_sized_for():
    """A GPC identifies on the rig before its run, its excitation through the same actuator:
    sized from the run alone, the actuator clipped the experiment (the heavy vehicle's round
    trip then failed 46 of 244 checks). On a short curb run the experiment is the worst case."""
    plan = SizingPlan(vehicles=("light",), controllers=("gpc-explicit",), roads=(RoadSpec("curb"),), duration_s=2.0)
    need = next(n for n in size_rig(plan).needs if n.name == "actuator force")
    assert need.case.endswith("(identification)")
    assert need.required == pytest.approx(1.25 * need.worst)
