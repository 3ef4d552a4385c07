"""A tire that leaves the road (issue 20): ``RunSpec.tire_spring`` on the idealized car,
``RigSpec.tire`` on the rig, ``unilateral`` a spring that pushes only."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.rig.plan import ValidationPlan
from quartercar_mj.rig.report import summary_line, validation_markdown
from quartercar_mj.rig.validate import validate_rig
from quartercar_mj.rig_spec import RigSpec, configuration
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec

# A 50 mm sine at 10 Hz: the light car's tire leaves the road twice a period or so.
SINE = RoadSpec("sine", sine_amplitude_m=0.05)


def _car(tire_spring: str) -> RunSpec:
    # One physics step for both (the bilateral car's default on a sine is the coarse 5 ms).
    return RunSpec(vehicle("light"), road=SINE, duration_s=2.0, physics_dt_s=2.5e-3, tire_spring=tire_spring)


def _names(result) -> dict[str, object]:
    return {c.name: c for c in result.limits}


@pytest.mark.slow
def test_unilateral_car_leaves_the_road_and_never_pulls():
    bi, uni = simulate(_car("bilateral")), simulate(_car("unilateral"))
    f_bi, f_uni = np.asarray(bi.trajectory["tire_force_N"]), np.asarray(uni.trajectory["tire_force_N"])
    assert f_bi.min() < -5000.0  # the bilateral spring pulls the hub down
    assert f_uni.min() == 0.0 and np.all(f_uni >= 0.0)
    lifted = np.asarray(uni.trajectory["liftoff"]) > 0
    assert lifted.any() and np.array_equal(lifted, f_uni <= 0.0)
    # Up to the first lift-off both tires are the same spring.
    first = int(np.argmax(f_bi <= 0.0))
    assert first > 0 and np.array_equal(f_uni[:first], f_bi[:first])
    # Newton on both masses (gravity off, about the static equilibrium): the road's force
    # on the car is the tire load less the static one, so the car falls freely off the road.
    veh, t = uni.spec.vehicle, uni.trajectory
    inertia = veh.sprung_mass_kg * np.asarray(t["zdd_s_mps2"]) + veh.unsprung_mass_kg * np.asarray(t["zdd_u_mps2"])
    assert np.max(np.abs(inertia - (f_uni - veh.static_tire_load_N))) < 1e-6 * veh.static_tire_load_N
    # limits: lift-off, not tension, for the unilateral tire.
    assert "tire tension" in _names(bi) and _names(bi)["tire tension"].crossed
    assert "tire tension" not in _names(uni)
    off = _names(uni)["tire lift-off"]
    assert off.crossed and off.duration_s == pytest.approx(np.count_nonzero(lifted) * 0.01)


def test_the_bilateral_default_keeps_every_key():
    veh = vehicle("light")
    assert RunSpec(veh).key() == RunSpec(veh, tire_spring="bilateral").key()
    assert "tire_spring" not in RunSpec(veh).to_dict()
    assert RunSpec(veh, tire_spring="unilateral").key() != RunSpec(veh).key()
    assert RunSpec(veh, tire_spring="unilateral").to_dict()["tire_spring"] == "unilateral"
    assert "tire" not in RigSpec().to_dict() and RigSpec().to_dict() == {
        k: v for k, v in vars(RigSpec()).items() if k != "tire"
    }
    rig_spec = RunSpec(veh, plant="rig")
    assert "tire" not in rig_spec.to_dict()["rig"]
    uni = RunSpec(veh, plant="rig", rig=configuration("light").replace(tire="unilateral"))
    assert uni.to_dict()["rig"]["tire"] == "unilateral" and uni.key() != rig_spec.key()
    assert uni.unilateral_tire and not rig_spec.unilateral_tire


def test_bad_tire_options_are_refused():
    veh = vehicle("light")
    with pytest.raises(InputError, match="tire_spring"):
        RunSpec(veh, tire_spring="sticky")
    with pytest.raises(InputError, match="RigSpec.tire"):
        RunSpec(veh, plant="rig", tire_spring="unilateral")
    with pytest.raises(InputError, match="tire"):
        RigSpec(tire="sticky")
    with pytest.raises(InputError, match="c_u_Nspm"):
        RunSpec(vehicle("light", c_u_Nspm=100.0), tire_spring="unilateral")
    with pytest.raises(InputError, match="c_u_Nspm"):
        RunSpec(vehicle("light", c_u_Nspm=100.0), plant="rig", rig=RigSpec(tire="unilateral"))


@pytest.mark.slow
def test_unilateral_rig_leaves_the_platform_like_the_car():
    rig = configuration("light").replace(tire="unilateral")
    spec = RunSpec(vehicle("light"), road=SINE, duration_s=2.0, plant="rig", rig=rig)
    result = simulate(spec)
    force = np.asarray(result.trajectory["tire_force_N"])
    assert force.min() == 0.0 and np.all(force >= 0.0)
    off = _names(result)["tire lift-off"]
    assert off.crossed and "tire tension" not in _names(result)
    car = _names(simulate(_car("unilateral")))["tire lift-off"]
    assert off.events == car.events and off.duration_s == pytest.approx(car.duration_s, abs=0.05)


@pytest.mark.slow
def test_validation_reports_where_the_unilateral_tire_left(capsys):
    # test_rig_verdict.py's quick plan: the curb and the report's sine, 2 s runs.
    quick = {"duration_s": 2.0, "mechanism_checks": False, "modal_test": False}
    plan = ValidationPlan(controllers=("passive", "lqr"), roads=(RoadSpec("curb"), RoadSpec("sine")), **quick)
    v = validate_rig(vehicle("light"), rig=configuration("light").replace(tire="unilateral"), plan=plan, progress=True)
    # Progress from the first phase on (the modal test, before any case runs), then the cases.
    err = capsys.readouterr().err
    assert "the rig's checks and sine-dwell modal test" in err and "the plan's drives" in err and "case" in err
    assert v.passed and v.tension() == []
    sine = {"passive / sine @ 10 m/s", "lqr / sine @ 10 m/s"}
    assert {d.case for d in v.lifted()} == sine
    for d in v.lifted():
        assert d.tire == "unilateral" and d.rig_min_tire_N == 0.0 and d.car_min_tire_N == 0.0
        assert d.rig_liftoffs > 0 and d.car_liftoffs > 0 and d.rig_airborne_s > 0.3
    curb = next(d for d in v.demands if d.case == "passive / curb @ 10 m/s")
    assert curb.rig_liftoffs == curb.car_liftoffs == 0
    line = summary_line(v)
    assert "unilateral tire: left the platform in 2 of 3 played cases" in line and "negative" not in line
    head = "\n".join(validation_markdown(v).splitlines()[:12])
    assert "**Tire left the platform in 2 of 3 played cases** (unilateral tire spring" in head
    assert "  - passive / sine @ 10 m/s: 0.81 s (17x) / 0.81 s (17x)" in head


@pytest.mark.slow
def test_run_rig_with_a_unilateral_rig_file(tmp_path, capsys):
    rig_file = tmp_path / "rig.toml"
    rig_file.write_text('tire = "unilateral"\n')
    out = tmp_path / "run"
    argv = ["run", "--plant", "rig", "--rig-spec", str(rig_file), "--road", "sine", "--duration", "1"]
    assert main([*argv, "--no-log", "--out", str(out)]) == 0
    assert "tire lift-off for" in capsys.readouterr().out
    record = json.loads((out / "run.json").read_text())
    assert "tire lift-off" in record["limits"]["crossed"]
    assert record["spec"]["rig"]["tire"] == "unilateral"


@pytest.mark.slow
def test_run_car_with_a_unilateral_tire(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "--road", "sine", "--duration", "1", "--tire-spring", "unilateral", "--no-log", "--out", str(out)]
    assert main(argv) == 0
    assert "tire lift-off for" in capsys.readouterr().out
    assert json.loads((out / "run.json").read_text())["spec"]["tire_spring"] == "unilateral"
