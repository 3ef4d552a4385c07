"""Reading profiles: named choices, applied to specs without touching the literal reading."""

import dataclasses

import pytest

from quartercar_mj import profiles
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec


def spec(controller, road="perryman3"):
    return RunSpec(vehicle=vehicle("light"), road=RoadSpec(road), speed_mps=5.0, controller=controller)


def test_literal_changes_no_spec_and_keeps_its_key():
    for ctrl in (ControllerSpec("lqr"), ControllerSpec("gpc-implicit", reidentify_at_s=(1.0,))):
        s = spec(ctrl)
        assert profiles.apply(s, "literal") == s and profiles.apply(s, "literal").key() == s.key()
    # New options left at their defaults do not enter the key (stores made before them still resume).
    assert "id_fit" not in spec(ControllerSpec("gpc-explicit")).to_dict()["controller"]
    assert "id_cutoff" not in spec(ControllerSpec("gpc-explicit")).to_dict()["controller"]
    assert spec(ControllerSpec("gpc-explicit", id_cutoff=1e-3)).key() != spec(ControllerSpec("gpc-explicit")).key()
    assert "highpass_m" not in spec(ControllerSpec("lqr")).to_dict()["road"]


def test_reader_switches_every_documented_choice():
    reader = profiles.profile("reader")
    assert {c.field for c in reader.switched()} == {"lqr_state", "perryman3_highpass_m", "reidentify"}
    assert all(c.support for c in reader.switched())
    lqr = profiles.apply(spec(ControllerSpec("lqr-preview")), reader)
    assert lqr.controller.state_convention == "relative" and lqr.road.highpass_m == pytest.approx(18.288)
    reid = profiles.apply(spec(ControllerSpec("gpc-implicit", reidentify_at_s=(1.0,)), road="sine"), reader)
    assert reid.controller.reidentify_at_s == () and reid.controller.id_disturbance == "operating"
    assert reid.road.highpass_m is None
    # The plain implicit law (no re-identification) and the passive car are as in literal.
    plain = spec(ControllerSpec("gpc-implicit"), road="sine")
    assert profiles.apply(plain, reader) == plain


def test_explicit_options_win_over_the_profile():
    ctrl = ControllerSpec("lqr", state_convention="absolute")
    assert profiles.apply_controller(ctrl, profiles.profile("reader"), keep=("state_convention",)) == ctrl
    road = RoadSpec("perryman3", highpass_m=10.0)
    assert profiles.apply_road(road, profiles.profile("reader"), keep=("highpass_m",)).highpass_m == 10.0


def test_ablation_switches_one_choice_each():
    abl = profiles.ablation()
    assert [len(p.switched()) for p in abl] == [1] * len(profiles.CHOICES)
    assert [p.switched()[0] for p in abl] == list(profiles.CHOICES)
    assert [p.name for p in profiles.default_profiles()][:2] == ["literal", "reader"]
    assert profiles.profile("literal+id_fit").id_fit == "scaled"


def test_unknown_profile_is_bad_input():
    with pytest.raises(InputError, match="unknown profile 'nope'; choose from literal, reader"):
        profiles.profile("nope")


def test_operating_point_identification_needs_the_sine_road():
    ctrl = ControllerSpec("gpc-implicit", id_disturbance="operating")
    with pytest.raises(InputError, match="sine road"):
        spec(ctrl, road="curb")
    with pytest.raises(InputError, match="Nyquist"):
        dataclasses.replace(spec(ctrl, road="sine"), speed_mps=60.0)
