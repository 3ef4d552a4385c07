"""Vehicle presets against ARL-TR-5524 tables 1 and 2."""

import math

import pytest

from quartercar_mj.errors import InputError
from quartercar_mj.params import PRESETS, vehicle


@pytest.mark.parametrize("name", ["light", "heavy"])
def test_modes_match_table_within_1_percent(name):
    veh = vehicle(name)
    (f_body, _), (f_wheel, _) = veh.modes()
    t_body, t_wheel = veh.table_modes_Hz
    assert abs(f_body / t_body - 1) < 0.01
    assert abs(f_wheel / t_wheel - 1) < 0.01


def test_quarter_mass_reading():
    light, heavy = vehicle("light"), vehicle("heavy")
    assert light.sprung_mass_kg == pytest.approx(1155.6 / 4)
    assert heavy.sprung_mass_kg == pytest.approx(34600 / 4)
    # Table 1 footnote: stiffness and damping "chosen to provide damping ratio of 0.17".
    zeta = light.c_s_Nspm / (2 * math.sqrt(light.k_s_Npm * light.sprung_mass_kg))
    assert zeta == pytest.approx(0.17, abs=0.005)
    # With the total mass the body mode would be far from the table's 1.237 Hz.
    total = light.replace(sprung_mass_kg=light.total_sprung_mass_kg)
    assert total.modes()[0][0] < 0.7


def test_override_and_validation():
    veh = vehicle("light", k_s_Npm=25000.0)
    assert veh.k_s_Npm == 25000.0 and PRESETS["light"].k_s_Npm == 19960.0
    for bad in ({"sprung_mass_kg": -1.0}, {"k_u_Npm": 0.0}, {"k_s_Npm": float("nan")}, {"c_s_Nspm": -2.0}):
        with pytest.raises(InputError):
            vehicle("light", **bad)
    with pytest.raises(InputError, match="unknown vehicle parameter"):
        vehicle("light", mass=3.0)
    with pytest.raises(InputError, match="unknown vehicle"):
        vehicle("medium")


def test_override_named_name_is_an_unknown_parameter():
    """``name`` is the preset argument, not an overridable parameter (one-line error, no TypeError)."""
    with pytest.raises(InputError, match="unknown vehicle parameter 'name'"):
        vehicle("light", name=5.0)
