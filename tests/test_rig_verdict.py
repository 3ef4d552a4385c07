"""A verdict that says what it tested (issue 20): the cases played and not played (and
why), the amplitude each road was played at, the cases whose tire load went negative, and
PASS only with the plan's share of its cases played."""

from __future__ import annotations

import dataclasses

import pytest

from quartercar_mj import params
from quartercar_mj.errors import InputError
from quartercar_mj.rig.plan import MIN_PLAYED_FRACTION, ValidationPlan
from quartercar_mj.rig.report import summary_line, validation_markdown
from quartercar_mj.rig.validate import validate_rig
from quartercar_mj.spec import RoadSpec

PLAN = ValidationPlan(
    controllers=("passive", "lqr"),
    roads=(RoadSpec("curb"), RoadSpec("sine")),
    duration_s=2.0,
    mechanism_checks=False,
    modal_test=False,
)


@pytest.fixture(scope="module")
def validation():
    return validate_rig(params.vehicle("light"), plan=PLAN)


def test_the_cases_played_and_not_played(validation):
    v = validation
    assert v.cases == [
        "passive / curb @ 10 m/s",
        "lqr / curb @ 10 m/s",
        "passive / sine @ 10 m/s",
        "lqr / sine @ 10 m/s",
    ]
    # The table-weight LQR takes the car model itself beyond the light vehicle's 0.15 m on the curb.
    assert list(v.not_played) == ["lqr / curb @ 10 m/s"]
    assert "beyond the vehicle" in v.not_played["lqr / curb @ 10 m/s"]
    assert v.played_fraction == 0.75 >= MIN_PLAYED_FRACTION
    assert v.checks_passed and v.passed
    # The sine is played at a fraction of its amplitude (the shaker's envelope at 10 Hz).
    sine = next(d for d in v.drives if d.road == "sine")
    assert sine.amplitude_fraction == pytest.approx(0.127, abs=5e-4)
    # The report's 0.20 m sine, even at 0.127 of it, pulls the tire spring into tension.
    assert {d.case for d in v.tension()} == {"passive / sine @ 10 m/s", "lqr / sine @ 10 m/s"}
    assert all(d.rig_min_tire_N < 0 and d.car_min_tire_N < 0 for d in v.tension())


def test_the_first_lines_state_what_was_tested(validation):
    lines = validation_markdown(validation).splitlines()
    assert lines[2].startswith("**PASS**: ") and "3 of 4 cases played (75 %, the plan requires 67 %" in lines[2]
    head = "\n".join(lines[:12])
    assert "**Not played** (1 of 4 cases)" in head and "lqr / curb @ 10 m/s: beyond the vehicle" in head
    assert "sine @ 10 m/s 0.127" in head and "**Tire load negative in 2 of 3 played cases**" in head
    assert "both tire springs are bilateral" in head
    line = summary_line(validation)
    assert line.startswith("PASS, ") and "3 of 4 cases played" in line and "not played: lqr / curb @ 10 m/s" in line
    assert "sine @ 10 m/s 0.127 of their amplitude" in line and "negative" in line and "in 2 of 3 played" in line


def test_too_few_cases_played_fail(validation):
    v = dataclasses.replace(validation, plan=dataclasses.replace(PLAN, min_played_fraction=0.8))
    assert v.checks_passed and not v.passed
    assert summary_line(v).startswith("FAIL, ") and "too few" in summary_line(v)
    assert validation_markdown(v).splitlines()[2].startswith("**FAIL**: ")


@pytest.mark.parametrize("value", [-0.1, 1.5, True, "half"])
def test_min_played_fraction_is_checked(value):
    with pytest.raises(InputError, match="min_played_fraction"):
        ValidationPlan(min_played_fraction=value)
