"""Every run states what was physically out of bounds (issue 20): quartercar_mj.limits."""

import json

import numpy as np
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import InputError
from quartercar_mj.limits import Crossing, crossing, summary
from quartercar_mj.params import PRESETS, SUSPENSION_STROKE_M, vehicle
from quartercar_mj.rig.plan import VEHICLE_SUSPENSION_TRAVEL_M
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RunSpec


def test_crossing_counts_time_and_spells():
    c = crossing("x", np.array([0.0, 3.0, -3.0, 1.0, 4.0, 0.0]), 2.0, "m", 0.01)
    assert (c.peak, c.limit, c.events, c.crossed) == (4.0, 2.0, 2, True)
    assert c.duration_s == pytest.approx(0.03)
    clamp = crossing("actuator clamp", np.array([5.0, 10.0, -10.0, 1.0]), 10.0, "N", 0.5, clamp=True)
    assert (clamp.events, clamp.duration_s) == (1, 1.0)
    low = crossing("tire tension", np.array([5.0, -1.0, 2.0, 0.0]), 0.0, "N", 0.1, lower=True)
    assert (low.peak, low.events, low.lower) == (-1.0, 2, True)
    within = crossing("x", np.array([1.0, -2.0]), 2.0, "m", 0.01)
    assert not within.crossed and within.duration_s == 0.0
    assert summary([within]) == "within all stated limits"
    assert summary([c, within]) == "beyond stated limits: x 4 m > 2 m for 0.03 s (2x)"
    liftoff = crossing("tire lift-off", np.array([100.0, 0.0, 0.0, 50.0]), 0.0, "N", 0.01, lower=True)
    assert summary([liftoff]) == "beyond stated limits: tire lift-off for 0.02 s (1x)"
    with pytest.raises(AttributeError):
        c.peak = 0.0  # frozen


def test_presets_state_their_stroke_once():
    assert PRESETS["light"].suspension_stroke_m == 0.15
    assert PRESETS["heavy"].suspension_stroke_m == 0.25
    assert VEHICLE_SUSPENSION_TRAVEL_M is SUSPENSION_STROKE_M
    assert vehicle("light", suspension_stroke_m=0.1).suspension_stroke_m == 0.1
    with pytest.raises(InputError):
        vehicle("light", suspension_stroke_m=0.0)


def test_new_options_at_their_defaults_keep_the_spec_and_key():
    spec = RunSpec(vehicle=vehicle("heavy"))
    d = spec.to_dict()
    assert "bump_stop" not in d and "suspension_stroke_m" not in d["vehicle"]
    other = RunSpec(vehicle=vehicle("heavy", suspension_stroke_m=0.3))
    assert other.to_dict()["vehicle"]["suspension_stroke_m"] == 0.3 and other.key() != spec.key()
    bumped = RunSpec(vehicle=vehicle("heavy"), bump_stop=True)
    assert bumped.to_dict()["bump_stop"] is True and bumped.key() != spec.key()
    with pytest.raises(InputError, match="bump_stop"):
        RunSpec(vehicle=vehicle("light"), plant="rig", bump_stop=True)
    with pytest.raises(InputError, match="bump_stop"):
        RunSpec(vehicle=vehicle("light"), tire="contact", bump_stop=True)


def _crossed(result) -> dict[str, Crossing]:
    return {c.name: c for c in result.limits if c.crossed}


def test_passive_light_curb_states_exactly_its_tire_tension():
    # Measured: the bilateral idealized tire pulls for 0.09 s in 3 spells (down to -12.5 kN)
    # as the wheel drops off the curb; travel 0.130 m stays inside the 0.15 m stroke.
    result = simulate(RunSpec(vehicle=vehicle("light"), speed_mps=10.0))
    crossed = _crossed(result)
    assert list(crossed) == ["tire tension"]
    tension = crossed["tire tension"]
    assert tension.events == 3 and tension.duration_s == pytest.approx(0.09)
    assert tension.peak == pytest.approx(-12480, rel=0.01)
    travel = next(c for c in result.limits if c.name == "suspension travel")
    assert travel.peak == pytest.approx(0.1303, abs=1e-3) and travel.limit == 0.15


def test_ideal_lqr_curb_reports_travel_beyond_the_stroke():
    result = simulate(RunSpec(vehicle=vehicle("light"), controller=ControllerSpec(name="lqr")))
    travel = _crossed(result)["suspension travel"]
    assert travel.peak > 1.0 and travel.limit == 0.15 and travel.duration_s > 1.0
    assert "actuator clamp" in _crossed(result)


def test_bump_stop_keeps_travel_near_the_stroke():
    spec = RunSpec(vehicle=vehicle("light"), controller=ControllerSpec(name="lqr"), bump_stop=True)
    result = simulate(spec)
    travel = next(c for c in result.limits if c.name == "suspension travel")
    assert travel.peak < 0.16  # the stop's penetration: under 10 mm at 0.15 m
    assert 'limited="true"' in result.model_xml


def test_run_rig_default_curb_reports_its_envelope(tmp_path, capsys):
    out = tmp_path / "rig"
    assert main(["run", "--plant", "rig", "--no-log", "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    record = json.loads((out / "run.json").read_text())
    limits = record["limits"]
    assert not limits["within_all"]
    assert {"shaker velocity", "shaker acceleration", "shaker force"} <= set(limits["crossed"])
    checked = {c["name"]: c for c in limits["checked"]}
    assert checked["shaker velocity"]["peak"] == pytest.approx(7.37, abs=0.05)
    assert checked["shaker velocity"]["limit"] == 2.0
    assert checked["shaker acceleration"]["peak"] == pytest.approx(635, rel=0.01)
    assert checked["shaker force"]["peak"] == pytest.approx(25000)
    assert "beyond stated limits: " in line and limits["summary"] in line
    assert "shaker velocity 7.366 m/s > 2 m/s" in line  # the light vehicle's default rig
    assert "shaker force at its 25000 N clamp" in line


def test_run_rig_lqr_reports_end_stop_impacts(tmp_path, capsys):
    out = tmp_path / "rig-lqr"
    assert main(["run", "--plant", "rig", "--controller", "lqr", "--no-log", "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    stops = next(c for c in json.loads((out / "run.json").read_text())["limits"]["checked"] if c["name"] == "end stops")
    # The light vehicle's default rig (rig_spec.configuration: 0.05 N guides); on RigSpec()'s
    # 10 N guides it was 15 impacts at up to 12.61 kN.
    assert stops["events"] == 22 and stops["peak"] == pytest.approx(12511, rel=0.01)
    assert "end stops hit 22x" in line
