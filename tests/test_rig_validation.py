"""Rig validation (quartercar_mj.rig: plan, checks, cases, validate, report): checks and
margins recomputed from the trajectories and the specification, the report files and the CLI.

References: each margin is recomputed here from the run's own trajectory columns (numpy
peaks, RMS) and the RigSpec's limits; the modal check from ``Vehicle.modes`` and
``rig_modes``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from quartercar_mj import params
from quartercar_mj.app.cli import main
from quartercar_mj.app.validate_rig import write_validation
from quartercar_mj.errors import InputError
from quartercar_mj.plants.rig import rig_modes, rig_state_space
from quartercar_mj.rig.checks import RIG_CASE, Check, measured_resonances, rig_checks, vehicle_resonances
from quartercar_mj.rig.plan import ValidationPlan
from quartercar_mj.rig.report import validation_markdown
from quartercar_mj.rig.toml import load_rig_toml, plan_from
from quartercar_mj.rig.validate import validate_rig
from quartercar_mj.rig_spec import RigSpec, represent
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec

LIGHT = params.vehicle("light")
PLAN = ValidationPlan(
    controllers=("passive", "lqr-preview"),
    roads=(RoadSpec("perryman3"), RoadSpec("curb")),
    duration_s=4.0,
    modal_test=False,  # tested on its own below
)


@pytest.fixture(scope="module")
def validation():
    return validate_rig(LIGHT, RigSpec(), PLAN, keep_results=True)


def _case(validation, result) -> str:
    """The case label of a kept run: its controller and the drive its road file holds."""
    name = Path(str(result.spec.road.csv_path)).name
    drive = next(d for d in validation.drives if d.file_name == name)
    return f"{result.spec.controller.name} / {drive.label}"


def _on_drive(validation, result, tmp_path) -> RunSpec:
    """The run's spec with its drive written again (the validation's own copy is gone)."""
    name = Path(str(result.spec.road.csv_path)).name
    drive = next(d for d in validation.drives if d.file_name == name)
    road = RoadSpec("csv", csv_path=str(drive.write_csv(tmp_path / name)))
    return dataclasses.replace(result.spec, road=road)


def test_run_margins_recomputed_from_the_trajectory(validation):
    """Every run check's measured value and margin follow from the trajectory and limits."""
    rig = validation.rig
    for result in validation.results:
        traj = result.trajectory
        case = _case(validation, result)
        got = {c.name: c for c in validation.checks if c.case == case}
        road = traj["road_m"]
        expected = {
            "suspension stroke": (np.max(np.abs(traj["susp_defl_m"])), rig.suspension_stroke_m),
            "sprung carriage travel": (np.max(np.abs(traj["z_s_m"])), rig.sprung_travel_m),
            "shaker acceleration": (np.max(traj["peak_shaker_zdd_mps2"]), rig.shaker_acceleration_limit_mps2),
            "actuator force commanded": (np.max(np.abs(traj["force_cmd_N"])), rig.actuator_peak_force_N),
            "shaker tracking error (RMS / road RMS)": (
                np.sqrt(np.mean((traj["shaker_z_m"] - road) ** 2)) / np.std(road),
                rig.tracking_error_max,
            ),
        }
        for name, (measured, limit) in expected.items():
            c = got[name]
            assert c.measured == pytest.approx(measured, rel=1e-12) and c.limit == limit
            assert c.margin == pytest.approx(limit - measured, rel=1e-9, abs=1e-12)
            assert c.passed == (measured < limit)
        assert got["end-stop impacts"].measured == np.sum(traj["stop_impacts"])
        assert got["floor load"].measured == np.max(traj["peak_floor_load_N"])


def test_response_checks_against_the_car_run_on_the_same_drive(validation, tmp_path):
    """The fidelity checks: the rig run's RMS chassis acceleration, suspension travel and
    minimum tire load against the same spec, on the same drive file, simulated on the
    idealized car (recomputed here); the guide-friction check against the rig with its
    friction off (objective J of the controller)."""
    from quartercar_mj.metrics import objective_J

    result = next(
        r for r in validation.results if r.spec.controller.name == "lqr-preview" and "perryman3" in _case(validation, r)
    )
    spec = _on_drive(validation, result, tmp_path)
    car = simulate(dataclasses.replace(spec, plant="car", rig=None)).trajectory
    got = {c.name: c for c in validation.checks if c.case == _case(validation, result)}
    for name, col in (
        ("chassis RMS acceleration vs the car model", "zdd_s_mps2"),
        ("suspension RMS travel vs the car model", "susp_defl_m"),
    ):
        rig_rms, car_rms = (np.sqrt(np.mean(t[col] ** 2)) for t in (result.trajectory, car))
        assert got[name].measured == pytest.approx(abs(rig_rms - car_rms) / car_rms, rel=1e-9)
        assert got[name].limit == validation.rig.response_tolerance
    tire = got["minimum tire load vs the car model (of the static load)"]
    lift = abs(np.min(result.trajectory["tire_force_N"]) - np.min(car["tire_force_N"]))
    assert tire.measured == pytest.approx(lift / spec.vehicle.static_tire_load_N, rel=1e-9)
    smooth = simulate(dataclasses.replace(spec, rig=spec.rig.replace(guide_friction_N=0.0)))
    j, j0 = (objective_J(r.trajectory, r.controller_info["objective"], 0.01) for r in (result, smooth))
    assert got["guide friction effect on the objective"].measured == pytest.approx(abs(j0 - j) / j, rel=1e-9)


def test_peaks_cover_the_control_samples(validation):
    """The per-physics-step peaks bound the control-rate samples of the same signal."""
    for result in validation.results:
        traj = result.trajectory
        assert np.all(traj["peak_shaker_zd_mps"] >= np.abs(traj["shaker_zd_mps"]) - 1e-12)
        assert np.all(traj["peak_shaker_zdd_mps2"] >= np.abs(traj["shaker_zdd_mps2"]) - 1e-12)
        assert np.all(traj["peak_shaker_force_N"] >= np.abs(traj["shaker_force_N"]) - 1e-9)


def test_peaks_are_the_maxima_over_every_physics_step():
    """Reference: the same passive run recorded at every physics step (control period =
    physics step; the passive law applies no force, so the motion is the same). The peak
    reported at tick k is the largest |zd_p| over the physics-step states t_(k-1) .. t_k."""
    veh = represent(LIGHT, RigSpec())
    kw = dict(vehicle=veh, road=RoadSpec("perryman3"), speed_mps=10.0, duration_s=3.0, plant="rig")
    coarse = simulate(RunSpec(**kw)).trajectory
    fine = np.abs(simulate(RunSpec(**kw, control_dt_s=0.001)).trajectory["shaker_zd_mps"])
    sub = 10
    ref = np.array([fine[max(0, sub * (k - 1)) : sub * k + 1].max() for k in range(len(coarse))])
    np.testing.assert_array_equal(coarse["peak_shaker_zd_mps"], ref)


def test_rig_checks_report_the_vehicle_mass_honestly(validation):
    """Light vehicle: 288.9 kg sprung on a 250 kg carriage is over by 38.9 kg (reported in
    the plan's section); the scaled representation carries exactly 250 kg and keeps the
    modes (Vehicle.modes); unscaled, the carried-mass check fails."""
    checks = {c.name: c for c in rig_checks(LIGHT, RigSpec(), ValidationPlan(modal_test=False))}
    assert "vehicle sprung mass (quarter) on one carriage" not in checks
    assert "over by 38.9 kg" in validation_markdown(validation)
    carried = checks["sprung carriage mass as carried"]
    assert carried.passed and carried.margin == pytest.approx(0.0, abs=1e-9)
    (vb, _), (vh, _) = LIGHT.modes()
    rh = rig_modes(represent(LIGHT, RigSpec()), RigSpec())[1][0]
    hop = checks["wheel-hop mode deviation, linear rig model"]
    assert hop.measured == pytest.approx(abs(rh - vh) / vh)
    unscaled = {c.name: c for c in rig_checks(LIGHT, RigSpec(), ValidationPlan(masses="vehicle", modal_test=False))}
    assert not unscaled["sprung carriage mass as carried"].passed
    assert unscaled["sprung carriage mass as carried"].margin == pytest.approx(250.0 - 1155.6 / 4)


@pytest.mark.slow
def test_sine_dwell_finds_the_linear_rig_model_resonances():
    """Friction 0: the dwell's resonances on the MuJoCo rig are the peaks of the linear rig
    model's |z_s / z_r| and |z_u / z_r| (python-control, 20001-point grid), to the golden
    search's resolution (0.618^14 of the band, 0.1 %)."""
    import control as ct

    carried = represent(LIGHT, RigSpec())
    rig = RigSpec(guide_friction_N=0.0)
    measured = measured_resonances(carried, rig)
    sys = rig_state_space(carried, rig)
    s = ct.tf("s")  # the road's height, rate and (the servo's feedforward) acceleration
    road = ct.ss2tf(sys[:, 1]) + ct.ss2tf(sys[:, 2]) * s + ct.ss2tf(sys[:, 3]) * s * s
    for (name, f0), row in zip(zip(("body", "wheel-hop"), (m[0] for m in rig_modes(carried, rig))), (4, 2)):
        f = np.linspace(0.6 * f0, 1.6 * f0, 20001)
        peak = f[np.argmax(np.abs(road[row, 0](2j * np.pi * f)))]
        assert measured[name] == pytest.approx(peak, rel=2e-3), name
    # The vehicle model's own peaks come from the same kind of response (linear.continuous).
    ref = vehicle_resonances(LIGHT)
    assert ref["body"] < LIGHT.modes()[0][0] and ref["wheel-hop"] < LIGHT.modes()[1][0]


def test_heavy_vehicle_unscaled_is_refused_with_a_reason():
    """8650 kg + 1350 kg weigh 98 kN, above the 25 kN shaker: no run, each a failed check."""
    v = validate_rig(
        params.vehicle("heavy"),
        RigSpec(),
        ValidationPlan(masses="vehicle", controllers=("passive",), roads=(RoadSpec("curb"),)),
    )
    runs = [c for c in v.checks if c.case != RIG_CASE and not c.case.startswith("drive: ")]
    assert len(runs) == 1 and not runs[0].passed and "shaker force limit" in runs[0].note
    assert not v.passed


def test_check_sense_and_inclusive_limits():
    assert not Check("c", "force", 5000.0, 5000.0, "N").passed  # saturated
    assert Check("c", "mass", 250.0, 250.0, "kg", inclusive=True).passed
    below = Check("c", "tire", -3.0, 0.0, "N", "min")
    assert below.margin == -3.0 and not below.passed and math.isnan(below.margin_fraction)


def test_validation_files(validation, tmp_path):
    out = write_validation(validation, tmp_path / "val")
    rows = list(csv.DictReader(out["checks"].open()))
    assert len(rows) == len(validation.checks)
    assert {r["passed"] for r in rows} <= {"True", "False"}
    text = out["report"].read_text()
    assert text.index("## (a) What the test plan asks") < text.index("## (b) The rig's own checks")
    assert "lqr-preview / perryman3 @ 10 m/s" in text and "![Shaker envelope" in text
    record = json.loads(out["record"].read_text())
    assert record["n_failed"] == len(validation.failed())
    assert (tmp_path / "val" / "rig.xml").read_text().startswith("<mujoco")
    assert (tmp_path / "val" / "envelope.png").stat().st_size > 10_000
    for drive in validation.drives:  # the drive files replay as roads: the same heights
        road = RoadSpec("csv", csv_path=str(tmp_path / "val" / "drives" / drive.file_name)).build(0)
        x = drive.speed_mps * drive.dt_s * np.arange(drive.z_m.size)
        np.testing.assert_array_equal(road.height_m(x), drive.z_m)


def test_rig_toml(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(
        'actuator_peak_force_N = 8000.0\n[validation]\ncontrollers = ["passive"]\n'
        'roads = ["curb", { kind = "perryman3", iso_class = "C" }]\nspeeds_mps = [5.0]\n'
    )
    rig, plan = load_rig_toml(path)
    assert rig.actuator_peak_force_N == 8000.0 and rig.guide_friction_N == RigSpec().guide_friction_N
    assert plan["roads"][1] == RoadSpec("perryman3", iso_class="C") and plan["speeds_mps"] == (5.0,)
    path.write_text("stroke = 1.0\n")
    with pytest.raises(Exception, match="unknown rig parameter 'stroke'"):
        load_rig_toml(path)


@pytest.mark.slow
def test_cli_validate_rig(tmp_path, capsys):
    out = tmp_path / "v"
    status = main(
        [
            "validate-rig",
            "--controllers",
            "passive",
            "--roads",
            "perryman3",
            "--duration",
            "2",
            "--out",
            str(out),
            "--no-progress",
            "--workers",
            "1",
        ]
    )
    printed = capsys.readouterr().out
    assert status == 0 and "PASS" in printed, printed
    assert (out / "VALIDATION.md").exists() and (out / "SHA256SUMS").exists()
    assert (out / "drives" / "perryman3-10mps.csv").exists()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--masses", "half"], "half"),
        (["--controllers", "magic"], "magic"),
        (["--roads", "gravel"], "gravel"),
        (["--spec", "/nonexistent/rig.toml"], "rig.toml"),
        (["--vehicle", "medium"], "medium"),
    ],
)
def test_cli_validate_rig_bad_input(tmp_path, capsys, args, needle):
    out = tmp_path / "v"
    assert main(["validate-rig", *args, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


def test_cli_validate_rig_bad_rig_spec_is_an_error_not_a_finding(tmp_path, capsys):
    """A shaker servo beyond RK4's reach at the plan's step is bad input (exit 2), not a
    failed check; only a rig too weak to hold the vehicle is a finding."""
    spec = tmp_path / "rig.toml"
    spec.write_text("shaker_bandwidth_Hz = 900.0\n")
    out = tmp_path / "v"
    assert main(["validate-rig", "--spec", str(spec), "--out", str(out), "--no-progress"]) == 2
    assert "shaker_bandwidth_Hz=900" in capsys.readouterr().err and not out.exists()


def test_cli_validate_rig_refuses_a_foreign_folder_before_running(tmp_path, capsys):
    """A non-empty --out that is not an earlier validate-rig output is refused at once (no run, nothing written)."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["validate-rig", "--out", str(out), "--no-progress"]) == 2
    assert "holds no quartercar-output.json of an earlier `quartercar validate-rig`" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_cli_run_on_the_rig(tmp_path):
    out = tmp_path / "r"
    assert main(["run", "--plant", "rig", "--controller", "lqr", "--duration", "1", "--out", str(out), "--no-log"]) == 0
    rec = json.loads((out / "run.json").read_text())
    assert rec["spec"]["plant"] == "rig" and rec["spec"]["vehicle"]["sprung_mass_kg"] == pytest.approx(250.0)
    assert rec["plant"]["shaker_kp_Npm"] > 0 and rec["plant"]["rig"] == rec["spec"]["rig"]
    assert rec["spec"]["controller"]["r"] == pytest.approx((1155.6 / 4 / 250.0) ** 2)  # R / s^2
    assert main(["run", "--plant", "rig", "--rig-masses", "bogus", "--out", str(tmp_path / "x")]) == 2


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"control_dt_s": 0.0}, "control_dt_s=0.0 must be a finite number > 0"),
        ({"physics_dt_s": -0.001}, "physics_dt_s=-0.001"),
        ({"control_dt_s": "x"}, "control_dt_s='x'"),
        ({"seed": -1}, "seed=-1"),
        ({"physics_dt_s": 0.003}, "does not divide"),
    ],
)
def test_plan_timing_is_checked_before_any_rig_check(fields, message):
    with pytest.raises(InputError, match=message):
        plan_from(fields)


FIDELITY = {
    "chassis RMS acceleration vs the car model",
    "suspension RMS travel vs the car model",
    "minimum tire load vs the car model (of the static load)",
}
# A rig too weak in one respect: the check that names it fails with its margin; every other
# failure is one the weakness causes (a saturated actuator or a carriage on its stops does
# not reproduce the car; a stop carries load into the frame and floor; a soft servo moves
# the wheel hop); the same plan on the default rig passes.
WEAK = [
    ("shaker_stroke_m", 0.08, "curb", "drive stroke", "shaker_stroke_m", {"drive stroke", "run completes"}),
    (
        "actuator_peak_force_N",
        1500.0,
        "perryman3",
        "actuator force commanded",
        "actuator_peak_force_N",
        {"actuator force commanded"} | FIDELITY,
    ),
    (
        "sprung_travel_m",
        0.1,
        "curb",
        "sprung carriage travel",
        "sprung_travel_m",
        {"sprung carriage travel", "end-stop impacts", "floor load", "frame load"} | FIDELITY,
    ),
    (
        "shaker_bandwidth_Hz",
        20.0,
        "perryman3",
        "shaker bandwidth (loaded, -3 dB)",
        None,
        {
            "shaker bandwidth (loaded, -3 dB)",
            "shaker gain flatness (loaded) up to the bandwidth target",
            "wheel-hop mode deviation, linear rig model",
            "shaker tracking error (RMS / road RMS)",
        }
        | FIDELITY,
    ),
]
QUICK = dict(controllers=("passive", "lqr-preview"), duration_s=3.0, modal_test=False, mechanism_checks=False)


@pytest.mark.parametrize("field,value,road,check,limit_field,allowed", WEAK, ids=[w[0] for w in WEAK])
def test_a_rig_too_weak_in_one_respect_fails_the_matching_checks(field, value, road, check, limit_field, allowed):
    plan = ValidationPlan(roads=(RoadSpec(road),), **QUICK)
    assert validate_rig(LIGHT, RigSpec(), plan).passed
    weak = validate_rig(LIGHT, RigSpec().replace(**{field: value}), plan)
    failed = weak.failed()
    assert {c.name for c in failed} <= allowed, sorted({c.name for c in failed} - allowed)
    named = [c for c in failed if c.name == check]
    assert named and all(c.margin < 0 for c in named)
    for c in named:
        if limit_field is not None:
            assert c.limit == value and c.margin == pytest.approx(value - c.measured, rel=1e-12)
        assert c.row()["margin"] == c.margin and not c.row()["passed"]


@pytest.mark.slow
def test_the_executor_runs_the_same_cases(tmp_path):
    """A process pool gives the same checks, in the same order, as running in-process."""
    from concurrent.futures import ProcessPoolExecutor

    plan = ValidationPlan(roads=(RoadSpec("perryman3"), RoadSpec("curb")), **QUICK)
    serial = validate_rig(LIGHT, RigSpec(), plan)
    with ProcessPoolExecutor(max_workers=2) as pool:
        pooled = validate_rig(LIGHT, RigSpec(), plan, executor=pool)
    assert [c.row() for c in pooled.checks] == [c.row() for c in serial.checks]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["light", "heavy"])
def test_the_default_design_passes_its_default_plan(tmp_path, capsys, name):
    """The default rig, set up for the vehicle, on the default plan (its controllers, the
    report's curb, sine at the envelope's amplitude and Perryman 3 at 10 m/s, modal test and
    mechanism checks, the cases beyond the vehicle's travel left to the plan), runs
    shortened to 4 s: exit status 0 (the 12 s plan's numbers are in docs/rig.md)."""
    out = tmp_path / name
    status = main(["validate-rig", "--vehicle", name, "--duration", "4", "--out", str(out), "--no-progress"])
    assert status == 0, capsys.readouterr().out
    record = json.loads((out / "validation.json").read_text())
    assert record["passed"] and record["n_failed"] == 0 and len(record["drives"]) == 3


def test_a_case_beyond_the_vehicle_is_the_plans_not_the_rigs(tmp_path):
    """The absolute-state LQR on the curb asks the car model itself (no end stops) for more
    suspension travel than the light vehicle's 0.15 m: the case is reported in part (a) with
    the car's own peak (recomputed here from a separate car run on the same drive file) and
    not played, so every check passes, but the verdict fails (0 of its 1 case played, below
    the plan's min_played_fraction); with no travel limit it is played and fails the rig's
    suspension stroke by a margin."""
    plan = ValidationPlan(
        controllers=("lqr",), roads=(RoadSpec("curb"),), duration_s=3.0, modal_test=False, mechanism_checks=False
    )
    v = validate_rig(LIGHT, RigSpec(), plan)
    assert v.checks_passed, [(c.case, c.name) for c in v.failed()]
    assert not v.passed and v.played_fraction == 0.0 and list(v.not_played) == ["lqr / curb @ 10 m/s"]
    assert validate_rig(LIGHT, RigSpec(), dataclasses.replace(plan, min_played_fraction=0.0)).passed
    (demand,) = v.demands
    assert not demand.played and demand.travel_m == 0.15
    assert not [c for c in v.checks if c.case == demand.case]
    drive = v.drives[0]
    road = RoadSpec("csv", csv_path=str(drive.write_csv(tmp_path / drive.file_name)))
    (spec,) = plan.specs(LIGHT, RigSpec(), road, drive.speed_mps)
    car = simulate(dataclasses.replace(spec, plant="car", rig=None)).trajectory
    assert demand.peak_m == pytest.approx(float(np.max(np.abs(car["susp_defl_m"]))), rel=1e-12)
    assert demand.peak_m > 0.15
    text = validation_markdown(v)
    assert "**no**: beyond the vehicle" in text and "1 ask more of the car model itself" in text
    played = validate_rig(LIGHT, RigSpec(), dataclasses.replace(plan, suspension_travel_m=math.inf))
    stroke = [c for c in played.failed() if c.name == "suspension stroke"]
    assert stroke and stroke[0].margin < 0 and played.demands[0].played


def test_the_default_sine_is_the_reports_at_the_envelope():
    """The default plan's sine is the report's 0.20 m at 10 Hz (10 m/s), its amplitude the
    envelope's at that frequency (hand-computed: 0.9 of the velocity over w, 0.5 of the
    acceleration over w^2; the force is not the binding limit here), its distortion
    1 - amplitude / 0.20 within the plan's 0.9; a shaker of 60 m/s^2 plays 0.038 of the
    report's, which the plan does not accept: the drive is held at the tolerance (20 mm,
    79 m/s^2) and fails its acceleration check by a margin."""
    from quartercar_mj.rig.checks import drive_checks

    plan = ValidationPlan(roads=(RoadSpec("sine"),), modal_test=False)
    rig = RigSpec()
    (drive,) = plan.drives(LIGHT, rig)
    w = 2 * np.pi * 10.0
    amplitude = min(0.9 * rig.shaker_velocity_limit_mps / w, 0.5 * rig.shaker_acceleration_limit_mps2 / w**2)
    assert np.max(np.abs(drive.z_m)) == pytest.approx(amplitude, rel=1e-3)
    assert drive.distortion == pytest.approx(1 - amplitude / 0.20, abs=2e-3)
    carried = represent(LIGHT, rig)
    assert all(c.passed for c in drive_checks(drive, rig, plan, carried))
    weak = rig.replace(shaker_acceleration_limit_mps2=60.0)
    (held,) = plan.drives(LIGHT, weak)
    assert held.distortion == pytest.approx(plan.sine_drive_tolerance, abs=1e-6)
    checks = {c.name: c for c in drive_checks(held, weak, plan, carried)}
    assert checks["drive distortion (band RMS)"].passed
    assert not checks["drive acceleration"].passed and checks["drive acceleration"].margin < 0


@pytest.mark.slow
def test_the_real_time_targets_latency_is_checked():
    """A command delayed by the rig's real-time target (one of its samples): the plant
    applies the previous force until then, the blend over the step where the switch falls
    (the same impulse); the validation checks its effect on the objective. GPC explicit
    on the curb, identified with its own 0.02 m road and exact fit on 10 N guides
    (``RigSpec()``), identifies on the late rig itself, as a physical rig identifies through
    its target: its law takes the delay in, and the effect stays within the 10 % with the
    default 2 kHz target's 0.5 ms and with a 1 kHz target's 1 ms (measured 0.91 % and
    0.47 %). (It once read 67 x at 1 kHz: the late run had replayed the on-time rig's
    experiment, which the experiment key now tells apart.)"""
    from quartercar_mj.plants.rig import build_rig

    plant = build_rig(represent(LIGHT, RigSpec()), RigSpec())
    plant.command_delay_s = 1.5e-3  # 1.5 physics steps
    plant.reset()
    act = plant.model.actuator("actuator").id
    applied = []
    for force in (100.0, -40.0):
        plant.set_force(force)
        for _ in range(4):
            plant.set_road(0.0, 0.0)
            applied.append(float(plant.data.ctrl[act]))
            mujoco.mj_step(plant.model, plant.data)
    # 0, 0.5 of 0 + 0.5 of 100, then 100; the next command likewise from 100.
    assert applied == pytest.approx([0.0, 50.0, 100.0, 100.0, 100.0, 30.0, -40.0, -40.0])
    plan = ValidationPlan(
        controllers=("gpc-explicit",),
        roads=(RoadSpec("curb"),),
        duration_s=4.0,
        modal_test=False,
        identification_noise_m=None,
        identification_cutoff=None,
    )
    name = "real-time target latency effect on the objective"
    fast = {c.name: c for c in validate_rig(LIGHT, RigSpec(), plan).checks if c.name == name}[name]
    slow = {c.name: c for c in validate_rig(LIGHT, RigSpec(sample_rate_Hz=1000.0), plan).checks if c.name == name}
    assert fast.passed and "0.5 ms late" in fast.note
    assert slow[name].passed and "1 ms late" in slow[name].note
    assert 0.0 < fast.measured and 0.0 < slow[name].measured  # the delay acts: never the same run


@pytest.mark.slow
def test_heavy_gpc_explicit_needs_the_identification_drive_and_air_bearing_guides(tmp_path):
    """What heavy GPC explicit needs of the rig (docs/rig.md), measured. The controllers'
    0.02 m white-noise identification road asks the shaker for several times its velocity
    and acceleration (finite differences of the road at the physics step, an independent
    reference); identified on it through the shaker the model is tens of % off the car's
    and the sine does not reproduce the car. The default plan's 0.1 mm road is within half
    the envelope, the model within 1 % and the sine within 2 %. On the curb the law's
    lightly damped modes then need the configuration's 0.05 N guides: with 10 N rolling
    guides the chassis RMS is many times the car's."""
    from quartercar_mj.controllers import IdentificationRequest
    from quartercar_mj.identification import disturbance_road
    from quartercar_mj.rig.plan import RIG_ID_WHITE_NOISE_M
    from quartercar_mj.rig_spec import configuration

    heavy = params.vehicle("heavy")
    rig = configuration("heavy")
    plan = ValidationPlan(
        controllers=("gpc-explicit",),
        duration_s=6.0,
        mechanism_checks=False,
        modal_test=False,
        identification_noise_m=RIG_ID_WHITE_NOISE_M,
    )
    h = plan.physics_dt_s
    for amplitude in (0.02, RIG_ID_WHITE_NOISE_M):
        req = IdentificationRequest(n_samples=400, disturbance="white", frequency_Hz=10.0, amplitude_m=amplitude)
        z = disturbance_road(req, h * np.arange(4001), plan.control_dt_s, plan.seed)
        v, a = np.max(np.abs(np.diff(z))) / h, np.max(np.abs(np.diff(z, 2))) / h**2
        if amplitude == RIG_ID_WHITE_NOISE_M:
            assert v < 0.5 * rig.shaker_velocity_limit_mps and a < 0.5 * rig.shaker_acceleration_limit_mps2
        else:
            assert v > 4 * rig.shaker_velocity_limit_mps and a > 80 * rig.shaker_acceleration_limit_mps2

    def run(spec) -> tuple[float, np.ndarray]:
        r = simulate(spec)
        acc = np.asarray(r.trajectory["zdd_s_mps2"])
        return float(np.sqrt(np.mean(acc**2))), np.asarray(r.controller_info["markov_u_to_y"])

    drives = {d.label.split(" ")[0]: d for d in plan.drives(heavy, rig)}
    off, markov_off = {}, {}
    for road in ("sine", "curb"):
        d = drives[road]
        road_spec = RoadSpec("csv", csv_path=str(d.write_csv(tmp_path / d.file_name)))
        (spec,) = plan.specs(heavy, rig, road_spec, d.speed_mps)
        (own,) = dataclasses.replace(plan, identification_noise_m=None).specs(heavy, rig, road_spec, d.speed_mps)
        assert spec.controller.id_amplitude_m == RIG_ID_WHITE_NOISE_M and own.controller.id_amplitude_m == 0.02
        variants = {"0.02 m": own, "plan": spec}
        if road == "curb":
            variants = {"plan": spec, "10 N guides": dataclasses.replace(spec, rig=rig.replace(guide_friction_N=10.0))}
        car = {}
        for label, s in variants.items():
            key = s.controller.id_amplitude_m
            if key not in car:
                car[key] = run(dataclasses.replace(s, plant="car", rig=None))
            on_rig = run(s)
            off[road, label] = abs(on_rig[0] / car[key][0] - 1)
            m_car = car[key][1]
            markov_off[road, label] = float(np.max(np.abs(on_rig[1] - m_car).max(axis=0) / np.abs(m_car).max(axis=0)))
    assert markov_off["sine", "0.02 m"] > 0.1 and markov_off["sine", "plan"] < 0.01
    assert off["sine", "0.02 m"] > 2 * rig.response_tolerance and off["sine", "plan"] < 0.02
    assert off["curb", "plan"] < rig.response_tolerance and off["curb", "10 N guides"] > 1.0
    for bad in (0.0, -1e-4, math.inf, True):
        with pytest.raises(InputError, match="identification_noise_m"):
            ValidationPlan(identification_noise_m=bad)


@pytest.mark.slow
def test_heavy_gpc_implicit_sine_needs_the_identification_at_the_data_resolution(tmp_path):
    """Why heavy GPC implicit's sine tire load was off the car's on the rig (docs/rig.md),
    measured against the idealized car on the same drive (the independent reference). Its
    10 Hz sine identification data are exactly rank deficient on the car (13 of 24
    directions, the rest at rounding); the rig's shaker servo and guide friction add
    directions far below those, which the plain exact fit takes as data: the minimum tire
    load is then more than the 10 % tolerance off. Fitted at the rig data's resolution
    (RIG_ID_CUTOFF) the car's fit and run are unchanged and the rig's within the tolerance;
    the rest is the shaker's tracking under the tire load (its load feedforward 0.8): with
    a perfect one the rig reproduces the car's tire load within 1 %. The default plan then
    runs all the report's controllers on both vehicles, part (a) saying how they identify."""
    from quartercar_mj.rig.checks import response_checks
    from quartercar_mj.rig.plan import REPORT_CONTROLLERS, RIG_ID_CUTOFF, RIG_ID_WHITE_NOISE_M, default_controllers
    from quartercar_mj.rig_spec import configuration

    heavy = params.vehicle("heavy")
    rig = configuration("heavy")
    plan = ValidationPlan(
        controllers=("gpc-implicit",),
        roads=(RoadSpec("sine"),),
        mechanism_checks=False,
        modal_test=False,
        identification_noise_m=RIG_ID_WHITE_NOISE_M,
        identification_cutoff=RIG_ID_CUTOFF,
    )
    (d,) = plan.drives(heavy, rig)
    road = RoadSpec("csv", csv_path=str(d.write_csv(tmp_path / d.file_name)))
    (spec,) = plan.specs(heavy, rig, road, d.speed_mps)
    (plain,) = dataclasses.replace(plan, identification_cutoff=None).specs(heavy, rig, road, d.speed_mps)
    assert spec.controller.id_cutoff == RIG_ID_CUTOFF and plain.controller.id_cutoff == 0.0
    static = spec.vehicle.static_tire_load_N

    def tire_off(rig_spec, car_traj) -> float:
        r = simulate(rig_spec)
        (check,) = [c for c in response_checks("c", r.trajectory, car_traj, rig, static) if "tire" in c.name]
        # The check's number recomputed from the trajectories.
        expected = abs(np.min(r.trajectory["tire_force_N"]) - np.min(car_traj["tire_force_N"])) / static
        assert check.measured == pytest.approx(expected, rel=1e-12)
        return check.measured

    car = simulate(dataclasses.replace(spec, plant="car", rig=None))
    car_plain = simulate(dataclasses.replace(plain, plant="car", rig=None))
    assert car.controller_info["identifications"][0]["fit_rank"] == 13
    for column in ("zdd_s_mps2", "tire_force_N"):
        a, b = np.asarray(car.trajectory[column]), np.asarray(car_plain.trajectory[column])
        assert np.max(np.abs(a - b)) < 1e-8 * np.max(np.abs(b))
    # The rig's data: full rank, its smallest directions tens of thousands of times below the car's.
    r_plain = simulate(plain)
    (fit,) = r_plain.controller_info["identifications"]
    assert fit["fit_rank"] == 24 and fit["fit_condition"] > 1e8
    off_plain = tire_off(plain, car_plain.trajectory)
    off = tire_off(spec, car.trajectory)
    perfect = tire_off(dataclasses.replace(spec, rig=rig.replace(shaker_load_compensation=1.0)), car.trajectory)
    assert off_plain > 1.4 * rig.response_tolerance
    assert off < 0.9 * rig.response_tolerance and off_plain - off > 0.05
    assert perfect < 0.01
    assert default_controllers("heavy") == REPORT_CONTROLLERS == default_controllers("light")
    v = validate_rig(heavy, rig, dataclasses.replace(plan, duration_s=2.0, roads=(RoadSpec("perryman3"),)))
    part_a = validation_markdown(v).split("## (a)")[1].split("## (b)")[0]
    assert "leaves out" not in part_a
    assert "The GPCs (gpc-implicit) identify on the rig, and the car compared with alike" in part_a
    assert "resolution of 0.001" in part_a
    for bad in (-1e-3, 1.0, math.nan, True):
        with pytest.raises(InputError, match="identification_cutoff"):
            ValidationPlan(identification_cutoff=bad)


@pytest.mark.slow
def test_logged_runs_name_the_drive_they_played(tmp_path):
    """`validate-rig --logs` writes every run; each run's drive lived in a temporary folder while the
    validation ran, so run.json must name a copy that the output keeps (drives/, same SHA-256). It
    used to fail with "road CSV ... does not exist" after the temporary folder was gone."""
    import hashlib

    out = tmp_path / "v"
    args = ["validate-rig", "--controllers", "passive", "--roads", "curb", "--duration", "1"]
    assert main([*args, "--logs", "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    (run,) = (out / "runs").iterdir()
    record = json.loads((run / "run.json").read_text())
    drive = out / "drives" / Path(record["spec"]["road"]["csv_path"]).name
    assert record["input_sha256"]["road.csv_path"] == hashlib.sha256(drive.read_bytes()).hexdigest()
    assert main(["check", str(out)]) == 0


def test_a_flagged_identification_is_never_passed_silently(tmp_path):
    """With the guide friction off the rig is linear, so a GPC implicit identified on the report's
    sine has exact, noise-free data at its order-6 model's limit (docs/rig.md): fitted exactly
    (no identification cutoff: the controllers' own fit, not the default plan's), the friction
    effect's check says that variant's identification is flagged unsupported."""
    from quartercar_mj.rig.cases import CaseTask, run_case
    from quartercar_mj.rig.plan import ValidationPlan
    from quartercar_mj.rig_spec import configuration

    veh, rig = params.vehicle("light"), configuration("light")
    plan = ValidationPlan(
        controllers=("gpc-implicit",), duration_s=2.0, identification_noise_m=None, identification_cutoff=None
    )
    drive = next(d for d in plan.drives(veh, rig) if d.label.startswith("sine"))
    road = RoadSpec("csv", csv_path=str(drive.write_csv(tmp_path / drive.file_name)))
    (spec,) = plan.specs(veh, rig, road, drive.speed_mps)
    checks, _, _, _ = run_case(CaseTask("gpc-implicit / sine", spec, latency=False, travel_m=plan.travel_m(veh)))
    friction = next(c for c in checks if c.name == "guide friction effect on the objective")
    assert "identification is flagged unsupported" in friction.note
    assert not any(c.name == "identification supported by its data" for c in checks)  # the rig run itself is sound
