"""Shaker drives (quartercar_mj.rig.drive): each drive within the envelope it was built for,
the plan's tolerance, the envelope's sine amplitude and force against hand-written physics.

References: demands recomputed here with numpy differences; the envelope's force per metre
from the two-mass equations solved here by hand; the tire load against python-control's
ZOH discretization of the passive quarter car; the rise against its closed form.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from quartercar_mj import params
from quartercar_mj.linear import discrete
from quartercar_mj.rig.drive import (
    ShakerEnvelope,
    band_rms_m,
    build_drive,
    response_band_Hz,
    rise_duration_s,
    rise_profile,
)
from quartercar_mj.rig_spec import RigSpec, represent
from quartercar_mj.spec import RoadSpec

LIGHT = params.vehicle("light")
RIG = RigSpec()
CARRIED = represent(LIGHT, RIG)
ENV = ShakerEnvelope.of(RIG, CARRIED)
BAND = response_band_Hz(LIGHT, RIG)
DT = 1e-3
USAGE, ACC_USAGE, TOL = 0.9, 0.5, 0.10


def _demand(z: np.ndarray) -> tuple[float, float, float]:
    """Peak height, rate and acceleration of a command that starts from rest."""
    z = np.concatenate([[0.0, 0.0], z])
    v = np.diff(z) / DT
    return float(np.max(np.abs(z))), float(np.max(np.abs(v))), float(np.max(np.abs(np.diff(v) / DT)))


@pytest.mark.parametrize(
    "road,speed",
    [
        (RoadSpec("curb"), 10.0),
        (RoadSpec("sine"), 10.0),
        (RoadSpec("sine", sine_amplitude_m=0.01), 10.0),
        (RoadSpec("perryman3"), 10.0),
        (RoadSpec("perryman3"), 3.0),
    ],
)
def test_each_drive_stays_within_the_envelope_it_was_built_for(road, speed):
    """A drive within the plan's tolerance stays within usage x the envelope (stroke and
    velocity at 0.9, acceleration and the force's dynamic part at 0.5); one that needs
    more distortion is held exactly at the tolerance and then exceeds the envelope."""
    drive = build_drive(road, road.kind, speed, 6.0, DT, 0, ENV, BAND, TOL, USAGE, acceleration_usage=ACC_USAGE)
    target = ENV.scaled(USAGE, ACC_USAGE)
    stroke, velocity, acceleration = _demand(drive.z_m)
    assert (drive.demand.stroke_m, drive.demand.velocity_mps) == pytest.approx((stroke, velocity), rel=1e-12)
    assert drive.demand.acceleration_mps2 == pytest.approx(acceleration, rel=1e-12)
    assert drive.distortion <= TOL + 1e-9
    within = (
        stroke <= target.stroke_m * (1 + 1e-9)
        and velocity <= target.velocity_mps * (1 + 1e-9)
        and acceleration <= target.acceleration_mps2 * (1 + 1e-9)
        and drive.demand.force_N <= target.force_N * (1 + 1e-9)
    )
    if not within:
        assert drive.distortion == pytest.approx(TOL, abs=1e-6), drive.detail
    # The report's sine at 10 Hz: 0.2 m held at 0.911 x (10 % less band RMS), 7 x the envelope.
    if road.kind == "sine" and road.sine_amplitude_m == 0.2:
        assert not within and drive.demand.stroke_m > ENV.stroke_m
    if road.kind == "curb":  # a 0.1 m curb fits the stroke: only its rise is shaped
        assert within and stroke == pytest.approx(0.1, rel=0.02)
    # The distortion is what the docstring says: the band RMS change (after a fade-in).
    skip = 0.0 if road.kind == "curb" else 0.5
    ratio = band_rms_m(drive.z_m, DT, BAND, skip) / band_rms_m(drive.road_z_m, DT, BAND, skip)
    assert drive.distortion == pytest.approx(abs(ratio - 1), abs=1e-12)


def test_least_demanding_drive_spends_the_whole_tolerance():
    """Least demanding: the slowest curb rise and the smallest sine the plan accepts."""
    for road in (RoadSpec("curb"), RoadSpec("sine", sine_amplitude_m=0.01)):
        least = build_drive(road, road.kind, 10.0, 6.0, DT, 0, ENV, BAND, TOL, USAGE, "least-demanding", ACC_USAGE)
        best = build_drive(road, road.kind, 10.0, 6.0, DT, 0, ENV, BAND, TOL, USAGE, "envelope", ACC_USAGE)
        assert least.distortion == pytest.approx(TOL, abs=1e-6)
        assert least.demand.velocity_mps < best.demand.velocity_mps


def test_envelope_sine_amplitude_and_force_against_the_two_mass_equations():
    """amplitude_m is min(stroke, v / w, a / w^2, dF / |F(w)|) with F(w) the platform's
    inertia plus the passive car's tire load, solved here from the two-mass equations."""
    v = CARRIED
    f = np.array([0.05, 1.0, 3.0, 12.0, 40.0])
    w = 2 * np.pi * f
    force = np.empty(f.size)
    for i, wi in enumerate(w):
        s = 1j * wi
        # [m_s s^2 + K_s, -K_s; -K_s, m_u s^2 + K_s + K_u] [z_s; z_u] = [0; K_u] per metre of platform,
        # K = c s + k
        kss, ku = v.c_s_Nspm * s + v.k_s_Npm, v.c_u_Nspm * s + v.k_u_Npm
        m = np.array([[v.sprung_mass_kg * s * s + kss, -kss], [-kss, v.unsprung_mass_kg * s * s + kss + ku]])
        zs, zu = np.linalg.solve(m, np.array([0.0, ku]))
        tire = ku * (1.0 - zu)
        force[i] = abs(RIG.shaker_moving_mass_kg * s * s + tire)
    np.testing.assert_allclose(ENV.force_per_m(f), force, rtol=1e-9)
    dyn = RIG.shaker_force_limit_N - ENV.static_load_N
    expected = np.minimum.reduce([np.full(f.size, RIG.shaker_stroke_m), 2.0 / w, 200.0 / w**2, dyn / force])
    np.testing.assert_allclose(ENV.amplitude_m(f), expected, rtol=1e-12)
    assert ENV.amplitude_m(0.05) == RIG.shaker_stroke_m


def test_force_demand_against_python_control():
    """force_N_of: static load + max |m_p zdd_p + tire load|, the tire load of the passive car
    under the command (python-control's ZOH discretization, the rate held per step)."""
    t = DT * np.arange(3000)
    z = 0.01 * np.sin(2 * np.pi * 4.0 * t) * np.minimum(t / 0.5, 1.0)
    zd = np.diff(z) / DT
    sysd = discrete(CARRIED, DT)
    u = np.vstack([np.zeros(zd.size), z[:-1], zd])
    x = ct.forced_response(sysd, U=u).states.T
    v = CARRIED
    tire = v.k_u_Npm * (z[:-1] - x[:, 2]) + v.c_u_Nspm * (zd - x[:, 3])
    acc = np.diff(zd) / DT
    expected = ENV.static_load_N + np.max(np.abs(RIG.shaker_moving_mass_kg * acc + tire[1:]))
    assert ENV.force_N_of(z, DT) == pytest.approx(expected, rel=1e-9)


def test_rise_profile_closed_form():
    """Bang-coast-bang: reaches h in h / v + v / a, never faster than v or a; triangular
    (2 sqrt(h / a)) when v is never reached."""
    for h, vmax, amax in ((0.1, 2.0, 100.0), (-0.05, 5.0, 20.0)):
        dur = rise_duration_s(h, vmax, amax)
        expected = abs(h) / vmax + vmax / amax if abs(h) > vmax**2 / amax else 2 * math.sqrt(abs(h) / amax)
        assert dur == pytest.approx(expected)
        t = 1e-5 * np.arange(int(1.2 * dur / 1e-5))
        z = rise_profile(t, h, vmax, amax)
        v = np.diff(z) / 1e-5
        assert z[0] == 0.0 and z[-1] == pytest.approx(h) and np.all(np.sign(h) * np.diff(z) >= -1e-15)
        assert np.max(np.abs(v)) <= vmax * (1 + 1e-9) and np.max(np.abs(np.diff(v) / 1e-5)) <= amax * 1.01
        assert z[np.searchsorted(t, dur) + 1] == pytest.approx(h)
