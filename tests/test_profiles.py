"""Reading profiles: named choices classified by their support, applied to specs."""

import dataclasses

import pytest

from quartercar_mj import profiles
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec


def spec(controller, road="perryman3"):
    return RunSpec(vehicle=vehicle("light"), road=RoadSpec(road), speed_mps=5.0, controller=controller)


def test_literal_changes_no_lqr_spec_and_keeps_its_key():
    for ctrl in (ControllerSpec("lqr"), ControllerSpec("lqr-preview"), ControllerSpec("passive")):
        s = spec(ctrl)
        assert profiles.apply(s, "literal") == s and profiles.apply(s, "literal").key() == s.key()
    # New options left at their defaults do not enter the key (stores made before them still resume).
    assert "id_fit" not in spec(ControllerSpec("gpc-explicit")).to_dict()["controller"]
    assert "id_cutoff" not in spec(ControllerSpec("gpc-explicit")).to_dict()["controller"]
    assert spec(ControllerSpec("gpc-explicit", id_cutoff=1e-3)).key() != spec(ControllerSpec("gpc-explicit")).key()
    assert "highpass_m" not in spec(ControllerSpec("lqr")).to_dict()["road"]


@pytest.mark.parametrize("name", ["gpc-implicit", "gpc-explicit"])
@pytest.mark.parametrize("order", [6, 3, 11])
def test_literal_gpc_horizon_equals_the_arx_order(name, order):
    """Section 4.3: the law "calculate[s] the next p commands", p the ARX order (tables 3-4: 6)."""
    got = profiles.apply(spec(ControllerSpec(name, arx_order=order)), "literal").controller
    assert got.horizon == got.arx_order == order
    assert profiles.apply(spec(ControllerSpec(name)), "literal").controller.horizon == 6
    # The ablation's single switch restores the project's 20 ticks, whatever the order.
    switched = profiles.apply(spec(ControllerSpec(name, arx_order=order)), "literal+gpc_horizon").controller
    assert switched.horizon == profiles.PROJECT_GPC_HORIZON == 20
    # gpc-preview (beyond the report) keeps its own horizon, which its 20 preview samples need.
    assert profiles.apply(spec(ControllerSpec("gpc-preview")), "literal").controller == ControllerSpec("gpc-preview")


def test_a_stated_reading_quotes_the_report_whole():
    for dots in ("...", "\u2026"):
        for basis in ("stated", "critique"):
            with pytest.raises(ValueError, match="ellipsis"):
                profiles.Reading("x", basis, "a choice", f'section 6.1: "Several of these states {dots} skews"')
        # A convention names a source; its text is not a quote of the report.
        assert profiles.Reading("x", "convention", "a choice", f"ISO 8608 {dots}").basis == "convention"
    with pytest.raises(ValueError, match="basis"):
        profiles.Reading("x", "reading", "a choice", "words")
    for c in profiles.CHOICES:
        for r in (c.literal, c.other):
            assert r.basis in profiles.BASES and r.support
            if r.basis != "convention":
                assert not any(e in r.support for e in profiles.ELLIPSES), (c.field, r.value)


def test_literal_takes_every_stated_reading():
    """Where the report states a value, literal takes it; the other value of that choice is no statement."""
    for c, r in profiles.LITERAL.readings():
        assert r is c.literal
        assert not (c.other.basis == "stated" and c.literal.basis != "stated"), c.field
    stated = {c.field for c in profiles.CHOICES if c.literal.basis == "stated"}
    assert stated == {"lqr_state", "gpc_horizon", "reidentify", "id_fit"}


def test_corrected_takes_the_reports_own_remedy():
    corrected = profiles.profile("corrected")
    assert [(c.field, r.basis) for c, r in corrected.readings() if c in corrected.switched()] == [
        ("lqr_state", "critique")
    ]
    lqr = profiles.apply(spec(ControllerSpec("lqr-preview")), corrected)
    assert lqr.controller.state_convention == "relative" and lqr.road.highpass_m is None
    reid = profiles.apply(spec(ControllerSpec("gpc-implicit", reidentify_at_s=(1.0,)), road="sine"), corrected)
    assert reid.controller.reidentify_at_s == (1.0,) and reid.controller.horizon == 6


def test_the_conventions_stay_single_switches():
    op = profiles.apply(spec(ControllerSpec("gpc-implicit", reidentify_at_s=(1.0,)), road="sine"), "literal+reidentify")
    assert op.controller.reidentify_at_s == () and op.controller.id_disturbance == "operating"
    detrended = profiles.apply(spec(ControllerSpec("lqr")), "literal+perryman3_highpass_m")
    assert detrended.road.highpass_m == pytest.approx(18.288)
    plain = spec(ControllerSpec("gpc-implicit"), road="sine")
    assert profiles.apply(plain, "literal+reidentify") == profiles.apply(plain, "literal")


def test_explicit_options_win_over_the_profile():
    ctrl = ControllerSpec("lqr", state_convention="absolute")
    assert profiles.apply_controller(ctrl, profiles.profile("corrected"), keep=("state_convention",)) == ctrl
    gpc = ControllerSpec("gpc-explicit", horizon=9)
    assert profiles.apply_controller(gpc, profiles.LITERAL, keep=("horizon",)).horizon == 9
    road = RoadSpec("perryman3", highpass_m=10.0)
    assert (
        profiles.apply_road(road, profiles.profile("literal+perryman3_highpass_m"), keep=("highpass_m",)).highpass_m
        == 10.0
    )
    assert profiles.apply_controller(gpc, None) == gpc and profiles.apply_road(road, None) == road


def test_ablation_switches_one_choice_each():
    abl = profiles.ablation()
    assert [len(p.switched()) for p in abl] == [1] * len(profiles.CHOICES)
    assert [p.switched()[0] for p in abl] == list(profiles.CHOICES)
    assert [p.name for p in profiles.default_profiles()][:2] == ["literal", "corrected"]
    assert profiles.profile("literal+id_fit").id_fit == "scaled"
    assert profiles.profile("literal+gpc_horizon").gpc_horizon == 20


def test_unknown_profile_is_bad_input():
    with pytest.raises(InputError, match="unknown profile 'nope'; choose from literal, corrected"):
        profiles.profile("nope")
    with pytest.raises(InputError, match="unknown profile 'reader'"):
        profiles.profile("reader")


def test_operating_point_identification_needs_the_sine_road():
    ctrl = ControllerSpec("gpc-implicit", id_disturbance="operating")
    with pytest.raises(InputError, match="sine road"):
        spec(ctrl, road="curb")
    with pytest.raises(InputError, match="Nyquist"):
        dataclasses.replace(spec(ctrl, road="sine"), speed_mps=60.0)
