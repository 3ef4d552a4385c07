"""Contact-tire quarter cars (rigid wheel and radial-spring tire) against independent references.

References: the static load ``(m_s + m_u) g / k_u`` (Hooke); the idealized MuJoCo model,
itself checked against the exact ZOH discretization in test_sim; the analytic envelope
of a rigid circle over a step (domain notes section 4: ``z_c = h + sqrt(R^2 - (x_e - x)^2)``
once ``x_e - x < sqrt(2 R h - h^2)``); Davis's radial-spring tire on flat ground
(:func:`contact.flat_load_N`, whose tangent is ``k_r`` per compressed spring).
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.signal import find_peaks

from quartercar_mj import sim
from quartercar_mj.controllers import Observation
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.plants import contact, ideal
from quartercar_mj.roads import CurbRoad
from quartercar_mj.spec import RoadSpec, RunSpec

TIRES = contact.CONTACT_TIRES


def rigid_envelope_m(x_m, radius_m, step_m, edge_m):
    """Centre height of a rigid circle resting on a road with a step up at ``edge_m``."""
    gap = edge_m - np.asarray(x_m, float)
    reach = np.sqrt(2 * radius_m * step_m - step_m**2)
    rise = step_m + np.sqrt(np.maximum(radius_m**2 - gap**2, 0.0))
    return np.where(gap <= 0, radius_m + step_m, np.where(gap < reach, rise, radius_m))


def hub_free_response(plant, kick_mps, n_steps):
    """Hub height [m] at every physics step after a hub velocity kick on flat road."""
    plant.reset()
    m, d = plant.model, plant.data
    d.qvel[m.joint("hub_z").dofadr[0]] += kick_mps
    adr = m.joint("hub_z").qposadr[0]
    z0 = d.qpos[adr]
    out = np.empty(n_steps)
    for i in range(n_steps):
        plant.set_road(0.0, 0.0)
        mujoco.mj_step(m, d)
        out[i] = d.qpos[adr] - z0
    return out


def peak_frequency_Hz(z, dt_s):
    """Mean frequency from the spacing of the first maxima (parabolic interpolation)."""
    idx, _ = find_peaks(z)
    idx = idx[:5]
    y0, y1, y2 = z[idx - 1], z[idx], z[idx + 1]
    t = (idx + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) * dt_s
    return 1.0 / np.mean(np.diff(t))


@pytest.mark.parametrize("veh", ["light", "heavy"])
def test_rigid_static_deflection_is_load_over_ku(veh):
    v = vehicle(veh)
    p = contact.build_contact(v, CurbRoad(), 1.0, 0.5, "contact")
    want = v.static_tire_load_N / v.k_u_Npm
    assert p.static_deflection_m == pytest.approx(want, rel=0.01)
    # At rest the readings are zero: heights from equilibrium, gravity out of the accelerometers.
    y = p.measure()
    assert np.allclose(y[:7], 0.0, atol=1e-3)
    ring_kg = contact.RING_MASS_FRACTION * v.unsprung_mass_kg
    assert y[7] == pytest.approx(v.static_tire_load_N + ring_kg * 9.81, rel=1e-4)
    assert y[8] >= 1


@pytest.mark.parametrize("veh", ["light", "heavy"])
def test_envelope_tread_design(veh):
    v = vehicle(veh)
    load = v.static_tire_load_N
    tread = contact.design_tread(v, load)
    r = v.wheel_radius_m
    assert contact.flat_load_N(tread.angles_rad, tread.k_r_Npm, r, tread.static_deflection_m) == pytest.approx(
        load, rel=1e-9
    )
    h = 1e-5
    tangent = (
        contact.flat_load_N(tread.angles_rad, tread.k_r_Npm, r, tread.static_deflection_m + h)
        - contact.flat_load_N(tread.angles_rad, tread.k_r_Npm, r, tread.static_deflection_m - h)
    ) / (2 * h)
    assert tangent == pytest.approx(v.k_u_Npm, rel=1e-6)
    # A radial-spring tire stiffens with load: it sags more than load / k_u.
    assert tread.static_deflection_m > load / v.k_u_Npm
    p = contact.build_contact(v, CurbRoad(), 1.0, 0.5, "contact-envelope")
    y = p.measure()
    assert y[7] == pytest.approx(load, rel=1e-3)
    assert y[8] == tread.n_engaged
    assert np.allclose(y[:7], 0.0, atol=1e-6)


@pytest.mark.parametrize("veh", ["light", "heavy"])
@pytest.mark.parametrize("tire", TIRES)
def test_tire_mode_frequency_matches_ideal(veh, tire):
    v = vehicle(veh)
    ideal_plant = ideal.build_ideal(v)
    plant = contact.build_contact(v, CurbRoad(rise_at_m=5.0), 0.0, 0.5, tire)
    dt = ideal_plant.physics_dt_s
    f_ideal = peak_frequency_Hz(hub_free_response(ideal_plant, 0.01, 500), dt)
    f_contact = peak_frequency_Hz(hub_free_response(plant, 0.01, 500), dt)
    assert f_ideal == pytest.approx(v.modes()[1][0], rel=0.03)  # the wheel-hop mode
    assert f_contact == pytest.approx(f_ideal, rel=0.02)


@pytest.mark.parametrize("veh", ["light", "heavy"])
def test_rigid_wheel_follows_circle_envelope_over_step(veh):
    """0.2 m/s over the 0.10 m curb, passive, whole rise from first touch to the edge.

    The ring centre (the rigid wheel's centre) must follow the analytic envelope within
    3 mm (issue); the hub must follow the idealized model driven by that envelope as its
    road (the tire spring between ring and hub is the idealized tire) within 3 mm too.
    """
    v = vehicle(veh)
    r, h, edge, speed = v.wheel_radius_m, 0.10, 1.0, 0.2
    reach = np.sqrt(2 * r * h - h * h)
    duration = (edge + 0.05) / speed
    plant = contact.build_contact(v, CurbRoad(), speed, duration, "contact")
    ideal_plant = ideal.build_ideal(v)
    m, d = plant.model, plant.data
    hub_adr, ring_adr = m.joint("hub_z").qposadr[0], m.joint("tire_z").qposadr[0]
    hub0, spring_ref = m.body("hub").pos[2], m.qpos_spring[ring_adr]
    n = int(duration / plant.physics_dt_s)
    x = np.empty(n)
    ring_z = np.empty(n)
    hub_z = np.empty(n)
    hub_ideal = np.empty(n)
    for i in range(n):
        x[i] = d.qpos[m.joint("carriage_x").qposadr[0]]
        ring_z[i] = hub0 + d.qpos[hub_adr] + d.qpos[ring_adr]
        hub_z[i] = d.qpos[hub_adr] - plant.qpos_eq[hub_adr]
        hub_ideal[i] = ideal_plant.data.qpos[ideal_plant.model.joint("hub_z").qposadr[0]]
        mujoco.mj_step(m, d)
        z_road = rigid_envelope_m(speed * (i + 0.5) * plant.physics_dt_s, r, h, edge) - r
        ideal_plant.set_road(z_road, 0.0)
        mujoco.mj_step(ideal_plant.model, ideal_plant.data)
    rise = (x > edge - reach) & (x <= edge)
    assert np.count_nonzero(rise) > 1000
    ring_err = ring_z[rise] - rigid_envelope_m(x[rise], r, h, edge)
    # The ring's own contact penetration under the static load is part of the static deflection.
    penetration = plant.static_deflection_m - v.static_tire_load_N / v.k_u_Npm
    assert np.max(np.abs(ring_err + penetration)) < 3e-3
    assert np.max(np.abs(hub_z[rise] - hub_ideal[rise])) < 3e-3
    assert spring_ref < 0


@pytest.mark.parametrize("veh", ["light", "heavy"])
@pytest.mark.parametrize("tire", TIRES)
def test_slow_sine_matches_ideal(veh, tire):
    """Sine of 20 m wavelength at 5 m/s: contact and idealized responses within 2 % of peak."""
    road = RoadSpec("sine", sine_wavelength_m=20.0)
    runs = {
        t: sim.simulate(RunSpec(vehicle=vehicle(veh), road=road, speed_mps=5.0, duration_s=4.0, tire=t)).trajectory
        for t in ("ideal", tire)
    }
    cols = ("z_s_m", "z_u_m", "zdd_s_mps2") if tire == "contact" else ("z_s_m", "z_u_m")
    for col in cols:
        want, got = runs["ideal"][col], runs[tire][col]
        assert np.max(np.abs(got - want)) < 0.02 * np.max(np.abs(want)), col
    assert not runs[tire]["liftoff"].any()


def test_speed_held_through_curb_at_30mps():
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=30.0, duration_s=0.5, tire="contact")
    traj = sim.simulate(spec).trajectory
    assert np.max(np.abs(traj["speed_mps"] - 30.0)) < 0.005 * 30.0
    assert traj["tire_force_N"].max() > 3 * spec.vehicle.static_tire_load_N  # the impact happened


@pytest.mark.parametrize("tire", TIRES)
def test_liftoff_detected_dropping_off_curb(tire):
    v = vehicle("light")
    spec = RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=20.0, duration_s=2.75, tire=tire)
    result = sim.simulate(spec)
    traj = result.trajectory
    drop = CurbRoad().drop_at_m
    after = (traj["x_m"] > drop) & (traj["x_m"] < drop + 1.0)
    assert traj["liftoff"][after].any()
    lifted = traj["liftoff"] > 0
    assert np.all(traj["tire_force_N"][lifted] == 0.0)
    assert np.all(traj["n_contacts"][lifted] == 0)
    assert result.metrics["liftoff_time_s"] >= 0.01 * np.count_nonzero(after & lifted)
    slow = sim.simulate(RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=0.5, duration_s=3.0, tire=tire))
    assert slow.metrics["liftoff_time_s"] == 0.0


class ConstantForce:
    name = "constant"
    preview_samples = 3

    def reset(self):
        self.seen = []

    def __call__(self, obs: Observation) -> float:
        self.seen.append(obs.preview_m.size)
        return 500.0

    def internals(self):
        return {}

    def describe(self):
        return {"name": self.name}


@pytest.mark.parametrize("tire", TIRES)
def test_same_controller_interface(tire):
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, duration_s=0.3, tire=tire)
    ctrl = ConstantForce()
    result = sim.simulate(spec, controller=ctrl)
    assert set(ctrl.seen) == {3}
    assert np.allclose(result.trajectory["force_N"], 500.0)
    # +F lifts the chassis off its equilibrium.
    assert result.trajectory["z_s_m"][-1] > 0
    assert f'name="{"tire_ring" if tire == "contact" else "tread_00"}"' in result.model_xml


def test_random_road_is_a_heightfield():
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("perryman3", iso_class="C"),
        speed_mps=5.0,
        duration_s=0.5,
        tire="contact",
    )
    plant = sim.build_plant(spec)
    assert plant.road_info["geometry"] == "heightfield"
    assert plant.road_info["dx_m"] == contact.HFIELD_DX_M
    traj = sim.simulate(spec, plant=plant).trajectory
    assert np.isfinite(traj["z_u_m"]).all()


def test_bad_input():
    with pytest.raises(InputError, match="unknown tire"):
        RunSpec(vehicle=vehicle("light"), tire="pneumatic")
    with pytest.raises(InputError, match="unknown contact tire"):
        contact.build_contact(vehicle("light"), CurbRoad(), 1.0, 1.0, "ideal")
    with pytest.raises(InputError, match="static load"):
        contact.design_tread(vehicle("light", k_u_Npm=1000.0), vehicle("light").static_tire_load_N)


@pytest.mark.parametrize("veh", ["light", "heavy"])
def test_radial_spring_tire_touches_curb_early_and_rises_gradually(veh):
    """At 0.2 m/s the first spring reaches the curb when the corner comes within R of the hub.

    Geometry: with the hub at ``R - delta_s``, spring ``phi`` reaches the step's face at
    length ``R`` when ``R - delta_s - R cos(phi) <= h``; the outermost such spring touches
    at ``x = edge - R sin(phi)``, ahead of the rigid wheel's first touch at
    ``edge - sqrt(2 R h - h^2)``. The enveloped rise is slower than the rigid one.
    """
    v = vehicle(veh)
    r, h, edge, speed = v.wheel_radius_m, 0.10, 1.0, 0.2
    runs = {
        t: sim.simulate(
            RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=speed, duration_s=(edge + 0.1) / speed, tire=t)
        ).trajectory
        for t in TIRES
    }
    tread = contact.design_tread(v, v.static_tire_load_N)
    reach = tread.angles_rad[np.cos(tread.angles_rad) >= (r - tread.static_deflection_m - h) / r].max()
    onset = edge - r * np.sin(reach)
    env = runs["contact-envelope"]
    first = env["x_m"][np.argmax(env["n_contacts"] > tread.n_engaged)]
    assert first == pytest.approx(onset, abs=speed * 0.01 + 1e-9)
    assert first < edge - np.sqrt(2 * r * h - h * h) - 0.005
    rigid = runs["contact"]
    mid = np.argmin(np.abs(rigid["x_m"] - (edge - 0.5 * np.sqrt(2 * r * h - h * h))))
    assert env["z_u_m"][mid] < rigid["z_u_m"][mid]
    assert np.max(np.diff(env["z_u_m"])) < np.max(np.diff(rigid["z_u_m"]))


def test_a_model_without_the_contact_sensor_is_refused_naming_it(tmp_path):
    # The contact plant reads the tire's contact force by name; a model without it must be
    # refused before anything is built, naming the element and the plant it is for.
    src = Path(contact.CONTACT_SCENE).parent
    for f in ("scene_contact.xml", "quartercar_contact.xml"):
        text = (src / f).read_text()
        (tmp_path / f).write_text(text.replace('name="tire_contact"', 'name="contact_renamed"'))
    with pytest.raises(InputError, match=r"lacks the sensor named 'tire_contact' \(contact tire\)"):
        contact.build_contact(vehicle("light"), CurbRoad(), 5.0, 1.0, mjcf_path=tmp_path / "scene_contact.xml")
