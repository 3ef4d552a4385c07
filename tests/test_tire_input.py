"""The curb input a tire passes on (quartercar_mj.tire_input, claim C24), against plain geometry.

The reference is written here: a rigid wheel of radius R climbing a sharp step of height h
pivots about the edge, so its centre rises along the circle z(d) = sqrt(R^2 - d^2) - (R - h)
while the horizontal distance d to the edge falls from L = sqrt(2 R h - h^2) to 0; at speed v
that takes L / v. The corner of that arc's transfer over the step is computed here by direct
numerical integration of its Fourier transform, independently of the module's DFT.
"""

import math

import numpy as np
import pytest

from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.reproduction.studies import TIRE_CURB, report_studies
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec
from quartercar_mj.studies.grid import PASSIVE, Study, Variant
from quartercar_mj.tire_input import CORNER_GAIN, curb_input_metrics, effective_road_m, input_history, rise_length_m

CURB_H_M = 0.10
CURB_AT_M = 1.0


def arc_corner_LperV(radius_m: float, height_m: float) -> float:
    """The -3 dB corner of the rigid wheel's arc, in units of v / L (geometry, numerically).

    ``|integral of dz/dtau exp(-2 pi i f tau) dtau| / h`` with ``tau = t v / L`` in [0, 1].
    """
    length = math.sqrt(2 * radius_m * height_m - height_m**2)
    s = np.linspace(0.0, 1.0, 20001)
    z = np.sqrt(radius_m**2 - (length * (1 - s)) ** 2) - (radius_m - height_m)
    dz, mid = np.diff(z) / height_m, 0.5 * (s[1:] + s[:-1])
    for f in np.arange(0.30, 1.0, 1e-4):
        if abs(np.sum(dz * np.exp(-2j * np.pi * f * mid))) < 1 / math.sqrt(2):
            return float(f)
    raise AssertionError("no corner")


def curb_run(veh_name: str, speed_mps: float, tire: str):
    spec = RunSpec(
        vehicle=vehicle(veh_name),
        road=RoadSpec("curb"),
        speed_mps=speed_mps,
        controller=ControllerSpec(name="passive"),
        tire=tire,
        duration_s=2.5,
    )
    return simulate(spec)


def test_rise_length_is_the_chord_geometry():
    # R = 0.30 m, h = 0.10 m: the edge meets the circle at sqrt(0.3^2 - 0.2^2) ahead of the centre.
    assert rise_length_m(0.30, 0.10) == pytest.approx(math.sqrt(0.3**2 - 0.2**2), rel=1e-12)


def test_rigid_wheel_rises_over_L_over_v_and_its_corner_is_the_arcs():
    """Light vehicle, rigid contact wheel, 2 m/s: the equivalent road leaves the flat road L / v
    before the hub passes the edge, and the corner is the arc's (geometry) to 3 %."""
    veh = vehicle("light")
    v = 2.0
    result = curb_run("light", v, "contact")
    traj = result.trajectory
    z = effective_road_m(traj, veh)
    t = traj["t_s"] - CURB_AT_M / v
    length = rise_length_m(veh.wheel_radius_m, CURB_H_M)  # 0.224 m: 0.112 s at 2 m/s, 11 ticks
    # The rise starts within a tick of -L/v and ends within a tick of the edge.
    start = t[np.flatnonzero(z > 0.002 * CURB_H_M)[0]]
    end = t[np.flatnonzero(z > 0.995 * CURB_H_M)[0]]
    assert start == pytest.approx(-length / v, abs=0.01)
    assert end == pytest.approx(0.0, abs=0.01)
    m = curb_input_metrics(result)
    expected = arc_corner_LperV(veh.wheel_radius_m, CURB_H_M) * v / length  # 0.568 v/L = 5.08 Hz
    assert m["curb_input_corner_Hz"] == pytest.approx(expected, rel=0.03)
    assert m["curb_input_gain0"] == pytest.approx(1.0, abs=1e-3)
    assert m["curb_rise_length_m"] == pytest.approx(length)


def test_idealized_tire_passes_the_step_itself():
    """On the point follower the equivalent road is the road (c_u = 0): gain 1 at every frequency."""
    veh = vehicle("heavy")
    result = curb_run("heavy", 5.0, "ideal")
    traj = result.trajectory
    np.testing.assert_allclose(effective_road_m(traj, veh), traj["road_m"], atol=1e-9 * CURB_H_M)
    h = input_history(traj, veh, RoadSpec("curb").build(0), 5.0)
    np.testing.assert_allclose(h["gain"], 1.0, atol=1e-6)
    m = curb_input_metrics(result)
    assert math.isnan(m["curb_input_corner_Hz"]) and m["curb_input_max_below_corner"] == pytest.approx(1.0)
    assert CORNER_GAIN == pytest.approx(10 ** (-3.0103 / 20), rel=1e-4)


def test_tire_curb_study_runs():
    """The study's runs: 2 vehicles x 3 tires x 2 speeds (quick) or 5 (full), the passive car only."""
    for quick, n_speeds in ((True, 2), (False, 5)):
        (st,) = [s for s in report_studies(quick) if s.name == TIRE_CURB]
        assert st.tires == ("ideal", "contact", "contact-envelope") and st.reference is None
        assert st.n_runs == 2 * 3 * n_speeds == len(st.groups())
        assert {g.variant_spec(g.variants[0]).tire for g in st.groups()} == set(st.tires)
        assert all(g.variant_spec(g.variants[0]).key() == g.passive_key() for g in st.groups())


def test_study_tires_are_checked():
    args = ("t", "t", (vehicle("light"),), (RoadSpec("curb"),), (2.0,), (Variant("passive", PASSIVE),))
    with pytest.raises(InputError, match="unknown tire 'slick'"):
        Study(*args, tires=("ideal", "slick"))
    with pytest.raises(InputError, match="tires listed once each"):
        Study(*args, tires=("contact", "contact"))
    with pytest.raises(InputError, match="test rig carries the idealized tire"):
        Study(*args, tires=("contact",), plant="rig")
