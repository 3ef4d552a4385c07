"""MJCF templates edited by name through MjSpec."""

import pytest

from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.plants import ideal


@pytest.mark.parametrize("name", ["light", "heavy"])
def test_parameters_applied_by_name(name):
    v = vehicle(name)
    p = ideal.build_ideal(v)
    m = p.model
    assert m.body("chassis").mass[0] == pytest.approx(v.sprung_mass_kg)
    assert m.body("hub").mass[0] == pytest.approx(v.unsprung_mass_kg)
    assert m.tendon_stiffness[m.tendon("suspension").id] == pytest.approx(v.k_s_Npm)
    assert m.tendon_damping[m.tendon("suspension").id] == pytest.approx(v.c_s_Nspm)
    assert m.tendon_stiffness[m.tendon("tire").id] == pytest.approx(v.k_u_Npm)
    assert m.tendon_damping[m.tendon("tire").id] == pytest.approx(v.c_u_Nspm)
    assert list(m.actuator("actuator").ctrlrange) == [-v.actuator_limit_N, v.actuator_limit_N]
    assert not m.opt.gravity.any()
    assert m.opt.timestep == 1e-3  # build_ideal's own default (RunSpec's is 2.5 ms)


def test_tire_spring_pulls_toward_road_reference():
    import mujoco

    v = vehicle("light", c_u_Nspm=300.0)
    p = ideal.build_ideal(v)
    p.set_road(0.01, 0.2)
    h = p.model.opt.timestep
    mujoco.mj_forward(p.model, p.data)
    # The road slide starts the step half a step's rise below the mean, moving at the rate.
    road = p.model.joint("road_z")
    assert p.data.qpos[road.qposadr[0]] == pytest.approx(0.01 - 0.1 * h)
    assert p.data.qvel[road.dofadr[0]] == pytest.approx(0.2)
    # Generalized tire force on the hub: k_u (z_r - z_u) + c_u (zd_r - zd_u) at rest.
    hub = p.model.joint("hub_z").dofadr[0]
    assert p.data.qfrc_passive[hub] == pytest.approx(v.k_u_Npm * (0.01 - 0.1 * h) + 300.0 * 0.2)
    # Over one step the slide moves along the line (its armature ignores the tire force).
    mujoco.mj_step(p.model, p.data)
    assert p.data.qpos[road.qposadr[0]] == pytest.approx(0.01 + 0.1 * h, abs=1e-12)


def test_road_slide_follows_the_parabola_and_the_jump_kicks_the_hub():
    import mujoco

    v = vehicle("light", c_u_Nspm=300.0)
    p = ideal.build_ideal(v)
    h = p.model.opt.timestep
    road = p.model.joint("road_z")
    p.set_road(0.0, 1.0, 400.0)
    mujoco.mj_step(p.model, p.data)
    # z(s) = z + zd s + zdd (s^2 - h^2 / 12) / 2 at s = h / 2.
    assert p.data.qpos[road.qposadr[0]] == pytest.approx(0.5 * h + 200.0 * (h * h / 4 - h * h / 12), rel=1e-9)
    assert p.data.qvel[road.dofadr[0]] == pytest.approx(1.0 + 200.0 * h, rel=1e-9)
    hub = p.model.joint("hub_z").dofadr[0]
    before = p.data.qvel[hub]
    p.road_jump(0.1)
    assert p.data.qvel[hub] - before == pytest.approx(300.0 * 0.1 / v.unsprung_mass_kg)


def test_actuator_acts_between_masses():
    import mujoco

    p = ideal.build_ideal(vehicle("light"))
    p.set_force(1000.0)
    mujoco.mj_forward(p.model, p.data)
    z_s, _, zdd_s, _, _, zdd_u, force = p.measure()
    assert force == pytest.approx(1000.0)
    assert zdd_s == pytest.approx(1000.0 / p.vehicle.sprung_mass_kg)
    assert zdd_u == pytest.approx(-1000.0 / p.vehicle.unsprung_mass_kg)


def test_missing_and_malformed_mjcf(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        ideal.build_ideal(vehicle("light"), mjcf_path=tmp_path / "none.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(InputError, match="malformed"):
        ideal.build_ideal(vehicle("light"), mjcf_path=bad)
    incomplete = tmp_path / "inc.xml"
    incomplete.write_text(
        "<mujoco><worldbody><body name='chassis'><joint name='chassis_z' type='slide'/>"
        "<geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(InputError, match="lacks the joint named 'hub_z'"):
        ideal.build_ideal(vehicle("light"), mjcf_path=incomplete)


def test_spec_round_trips_to_xml():
    p = ideal.build_ideal(vehicle("heavy"))
    xml = p.spec.to_xml()
    assert 'name="hub_z"' in xml and "6500000" in xml


def test_road_program_writes_what_set_road_writes_bit_for_bit():
    """The loop's precomputed road (one array write per entry and step) is set_road's."""
    import numpy as np

    p = ideal.build_ideal(vehicle("light"), 2.5e-3)
    rng = np.random.default_rng(3)
    z, zd, zdd = rng.normal(size=(3, 50)) * [[0.05], [0.5], [50.0]]
    program = p.road_program(z, zd, zdd)
    for i in range(z.size):
        p.set_road(z[i], zd[i], zdd[i])
        expected = [float(target[index]) for target, index in program.targets]
        for (target, index), values in zip(program.targets, program.values):
            target[index] = 0.0
            target[index] = values[i]
        assert [float(target[index]) for target, index in program.targets] == expected


def test_the_constraint_stage_is_skipped_only_where_nothing_can_constrain_and_changes_nothing():
    import mujoco
    import numpy as np

    from quartercar_mj import sim
    from quartercar_mj.plants.contact import build_contact
    from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

    off = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, controller=ControllerSpec("lqr"))
    plant = sim.build_plant(spec)
    assert plant.model.opt.disableflags & off
    skipped = sim.simulate(spec, plant=plant).trajectory
    plant.model.opt.disableflags &= ~off
    full = sim.simulate(spec, plant=plant).trajectory
    assert all(np.array_equal(skipped[n], full[n], equal_nan=True) for n in full.names)
    contact = build_contact(vehicle("light"), RoadSpec("curb").build(0), 5.0, 1.0)
    assert not ideal.constraint_free(contact.model)  # its tire collides with the road
